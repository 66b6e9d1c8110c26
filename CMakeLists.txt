cmake_minimum_required(VERSION 3.22)
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/VERSION" FLEXARM_VERSION LIMIT_COUNT 1)  # the one version (CHANGELOG.md)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/VERSION")
project(flexarm VERSION ${FLEXARM_VERSION} LANGUAGES C CXX)

# flexarm: composite sliding-mode control firmware for a free-floating rigid-flexible
# manipulator, with a software-in-the-loop plant. See README.md.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FLEXARM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FLEXARM_FUZZ "Build only the libFuzzer harnesses (tests/fuzz) and what they test, with clang: -fsanitize=fuzzer,address,undefined" OFF)
set(FLEXARM_PYTHON "" CACHE FILEPATH "Python interpreter of the project venv (tools, gain generation, pytest)")
set(FLEXARM_GAINS_CONFIG "${CMAKE_SOURCE_DIR}/config/paper.toml" CACHE FILEPATH
    "Configuration whose [controller] AVSC weights and modal model are compiled into the firmware")

# Strict floating point and the warnings, the same for the Cortex-M7 tree (firmware/target).
include(cmake/FlexarmOptions.cmake)
if(FLEXARM_SANITIZE)
  target_compile_options(flexarm_options INTERFACE -fsanitize=address,undefined
      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(flexarm_options INTERFACE -fsanitize=address,undefined)
  target_compile_definitions(flexarm_options INTERFACE FLEXARM_SANITIZE=1)
endif()
if(FLEXARM_FUZZ)
  # docs/fuzzing.md: libFuzzer ships with clang only; every library is instrumented for
  # coverage (fuzzer-no-link), the harness executables link libFuzzer's main (tests/fuzz).
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FLEXARM_FUZZ needs clang (libFuzzer): configure with "
        "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ (Debian packages clang, libclang-rt-dev)")
  endif()
  target_compile_options(flexarm_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(flexarm_options INTERFACE -fsanitize=address,undefined)
  target_compile_definitions(flexarm_options INTERFACE FLEXARM_SANITIZE=1 FLEXARM_FUZZ=1)
endif()

if(NOT FLEXARM_FUZZ)
  # The static libraries link into shared objects too: the Python module flexarm_native and the FMUs.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
include(cmake/FlexarmLcm.cmake)

enable_testing()

if(FLEXARM_FUZZ)
  # The fuzz tree: the harnesses and the libraries they link, nothing else.
  add_subdirectory(lcm_types EXCLUDE_FROM_ALL)
  add_subdirectory(firmware EXCLUDE_FROM_ALL)
  add_subdirectory(plant_sil EXCLUDE_FROM_ALL)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

add_subdirectory(lcm_types)
add_subdirectory(firmware)
add_subdirectory(plant_sil)
add_subdirectory(tools/ground)
add_subdirectory(tools/fmu)
add_subdirectory(tests)
