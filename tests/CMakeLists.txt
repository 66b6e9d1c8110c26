# Tests: C++ unit and physics tests (tests/cpp), benchmarks (tests/bench), the fuzz harnesses'
# seed checks (tests/fuzz; the fuzzers themselves run in the clang tree), and the Python
# tests (tests/py) that run as one ctest test through the venv's pytest.

add_subdirectory(cpp)
add_subdirectory(bench)
add_subdirectory(fuzz)

# Labelled no_asan: the Python tests drive the release binaries, so running them again in
# the sanitizer tree would only duplicate them (tools/flexarm runs that tree with -LE no_asan).
add_test(NAME pytest
  # -p no:cacheprovider: keep the source tree free of .pytest_cache. -rs: every skip's reason in
  # the log (a real-time test the machine could not judge says so, README "Tests of real time").
  # --durations: the slowest tests, so that the suite's time is seen where it goes.
  COMMAND "${FLEXARM_PYTHON}" -m pytest -q -rs --durations=25 -p no:cacheprovider "${CMAKE_SOURCE_DIR}/tests/py"
  WORKING_DIRECTORY "${CMAKE_BINARY_DIR}")
# Its own timeout: the whole Python suite (SIL runs, campaigns on Dask, the Cortex-M7 image
# under QEMU, every command the docs show) takes ~30 min here, past ctest's default for one test
# (tools/flexarm_py/commands/test.py).
set_tests_properties(pytest PROPERTIES
  TIMEOUT 3600
  LABELS "python;no_asan"
  ENVIRONMENT "FLEXARM_BUILD_DIR=${CMAKE_BINARY_DIR};FLEXARM_LCM_PY=${FLEXARM_LCM_PY_DIR};FLEXARM_REPO=${CMAKE_SOURCE_DIR}")
