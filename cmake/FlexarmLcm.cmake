# FlexarmLcm.cmake: LCM from the project venv (the PyPI `lcm` wheel), included by the
# top-level CMakeLists.txt.
#
# The wheel installs a complete LCM prefix into the venv's site-packages (platlib):
#   bin/lcm-gen, include/lcm/*, lib/liblcm.a, lib/liblcm.so*, lib/lcm/cmake/lcmConfig.cmake
# `tools/flexarm` passes -DCMAKE_PREFIX_PATH=<platlib> so find_package(lcm) finds it.
# lcmConfig.cmake defines un-namespaced imported targets: lcm (shared), lcm-static,
# lcm-coretypes (headers only) and lcm-gen (executable).
#
# Exposes:
#   FLEXARM_PYTHON       venv interpreter (cache variable of the top-level CMakeLists)
#   FLEXARM_LCM_PREFIX   the wheel's prefix (venv platlib)
#   FLEXARM_LCM_GEN      path of the real lcm-gen executable (not the venv's Python wrapper)
#   FLEXARM_LCM_BIN_DIR  directory of the real lcm-logger, lcm-logplayer, ... binaries
#                        (venv/bin/lcm-logger is a Python wrapper that does not forward
#                        signals: run these instead)
#   flexarm_lcm          INTERFACE target to link for LCM (C API + header-only C++ API)

# --- the venv interpreter --------------------------------------------------------------
if(NOT FLEXARM_PYTHON AND EXISTS "${CMAKE_SOURCE_DIR}/.venv/bin/python")
  set(FLEXARM_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
      "Python interpreter of the project venv (tools, gain generation, pytest)" FORCE)
endif()
if(NOT FLEXARM_PYTHON OR NOT EXISTS "${FLEXARM_PYTHON}")
  message(FATAL_ERROR "FLEXARM_PYTHON ('${FLEXARM_PYTHON}') is not a Python interpreter. "
      "Configure through `tools/flexarm test` (it creates .venv), or pass "
      "-DFLEXARM_PYTHON=<repo>/.venv/bin/python.")
endif()

# The wheel's prefix, used as a search hint so a bare `cmake -DFLEXARM_PYTHON=...`
# works too (tools/flexarm sets CMAKE_PREFIX_PATH to the same directory).
execute_process(
  COMMAND "${FLEXARM_PYTHON}" -c "import sysconfig; print(sysconfig.get_paths()['platlib'])"
  OUTPUT_VARIABLE _flexarm_platlib OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _flexarm_rc)
if(NOT _flexarm_rc EQUAL 0)
  message(FATAL_ERROR "Cannot run ${FLEXARM_PYTHON}")
endif()

# --- GLib2::glib -------------------------------------------------------------------------
# lcm-static's INTERFACE_LINK_LIBRARIES names GLib2::glib, which lcmConfig.cmake never
# defines. Define it from pkg-config (libglib2.0-dev) before anything links lcm-static.
if(NOT TARGET GLib2::glib)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(FLEXARM_GLIB REQUIRED IMPORTED_TARGET GLOBAL glib-2.0)
  add_library(GLib2::glib ALIAS PkgConfig::FLEXARM_GLIB)
endif()

# --- LCM ---------------------------------------------------------------------------------
find_package(lcm 1.5 REQUIRED CONFIG HINTS "${_flexarm_platlib}")
get_filename_component(FLEXARM_LCM_PREFIX "${lcm_DIR}/../../.." ABSOLUTE)
message(STATUS "flexarm: LCM ${lcm_VERSION} from ${FLEXARM_LCM_PREFIX}")

# The imported lcm-gen target only has a RELEASE location; read it directly so the path
# is a plain string usable in add_custom_command for every build type.
get_target_property(FLEXARM_LCM_GEN lcm-gen IMPORTED_LOCATION_RELEASE)
if(NOT FLEXARM_LCM_GEN OR NOT EXISTS "${FLEXARM_LCM_GEN}")
  message(FATAL_ERROR "lcm-gen not found in ${FLEXARM_LCM_PREFIX} (got '${FLEXARM_LCM_GEN}')")
endif()
get_filename_component(FLEXARM_LCM_BIN_DIR "${FLEXARM_LCM_GEN}" DIRECTORY)

# Link choice: the static library lcm-static (liblcm.a), not the shared lcm.
#  - A binary linked against the wheel's liblcm.so gets a RUNPATH into the venv: it breaks
#    when the venv is recreated or moved, and without that RUNPATH the loader may silently
#    pick Debian's older liblcm.so.1 (same soname).
#  - liblcm.a is self-contained; the binaries then only need the system libglib-2.0.so.0.
# lcm-static carries the LCM_STATIC define and the glib + pthread link dependencies.
# The C++ API (lcm/lcm-cpp.hpp) is header-only on top of the C library.
add_library(flexarm_lcm INTERFACE)
target_link_libraries(flexarm_lcm INTERFACE lcm-static)

unset(_flexarm_platlib)
unset(_flexarm_rc)
