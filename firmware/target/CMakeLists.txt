# The Cortex-M7 tree: the core (firmware/core), the MPS2+ AN500 board support and the
# processor-in-the-loop image, nothing else (docs/target.md). Configure with the toolchain file:
#
#   cmake -S firmware/target -B build/m7 -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi-cortex-m7.cmake -DFLEXARM_PYTHON=.venv/bin/python
#
# (`tools/flexarm pil replay` does this). The link fails if the image references the heap,
# exceptions or RTTI (check_image.cmake, after the link).
cmake_minimum_required(VERSION 3.22)
get_filename_component(FLEXARM_REPO "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
file(STRINGS "${FLEXARM_REPO}/VERSION" FLEXARM_VERSION LIMIT_COUNT 1)
project(flexarm_m7 VERSION ${FLEXARM_VERSION} LANGUAGES C CXX)

if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "firmware/target is the Cortex-M7 tree: configure it with "
      "-DCMAKE_TOOLCHAIN_FILE=${FLEXARM_REPO}/cmake/arm-none-eabi-cortex-m7.cmake")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(FLEXARM_PYTHON "" CACHE FILEPATH "Python interpreter of the project venv (the AVSC gain's generation)")
if(NOT FLEXARM_PYTHON OR NOT EXISTS "${FLEXARM_PYTHON}")
  message(FATAL_ERROR "FLEXARM_PYTHON ('${FLEXARM_PYTHON}') is not a Python interpreter: pass "
      "-DFLEXARM_PYTHON=<repo>/.venv/bin/python")
endif()
# The image flies the paper scenario: ControllerParams' defaults, and the gain of their design.
set(FLEXARM_GAINS_CONFIG "${FLEXARM_REPO}/config/paper.toml")

# Eigen is headers only: the host's copy serves the target.
find_package(Eigen3 3.4 REQUIRED NO_MODULE NO_CMAKE_FIND_ROOT_PATH)

include("${FLEXARM_REPO}/cmake/FlexarmOptions.cmake")
# -O2 rather than -Os: the step is arithmetic and its instructions are its cost; -Os keeps
# Eigen's small functions out of line and loses on both counts (docs/target.md: 2.4 times the
# instructions per step, a larger .text). The stack usage of every function (.su) and the
# call graph (.ci) next to each object file.
target_compile_options(flexarm_options INTERFACE -O2 -fstack-usage -fcallgraph-info=su)
# Eigen without I/O, and never the heap: a temporary Eigen cannot size at compile time goes on
# the stack (alloca, any size). Eigen's blocked triangular solve (LLT::solve of a matrix) keeps
# a malloc fallback for such temporaries; the step's are all fixed-size, so it is never taken,
# but the image would reference malloc. With these two the fallback folds away. The
# arithmetic is untouched.
target_compile_definitions(flexarm_options INTERFACE NDEBUG EIGEN_NO_IO EIGEN_ALLOCA=__builtin_alloca
    EIGEN_STACK_ALLOCATION_LIMIT=0xFFFFFFFFu)

add_subdirectory("${FLEXARM_REPO}/firmware/core" core)

add_executable(flexarm_m7_pil startup.cpp board.cpp pil_main.cpp)
set_target_properties(flexarm_m7_pil PROPERTIES SUFFIX ".elf")
target_include_directories(flexarm_m7_pil PRIVATE "${FLEXARM_REPO}/firmware")
target_link_libraries(flexarm_m7_pil PRIVATE flexarm_cycle)
set(_ld "${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld")
target_link_options(flexarm_m7_pil PRIVATE "-T${_ld}" "-Wl,-Map=$<TARGET_FILE_DIR:flexarm_m7_pil>/flexarm_m7_pil.map")
set_target_properties(flexarm_m7_pil PROPERTIES LINK_DEPENDS "${_ld}")
add_custom_command(TARGET flexarm_m7_pil POST_BUILD
  COMMAND "${CMAKE_COMMAND}" -DNM=${CMAKE_NM} -DIMAGE=$<TARGET_FILE:flexarm_m7_pil>
          -P "${CMAKE_CURRENT_SOURCE_DIR}/check_image.cmake"
  VERBATIM)
