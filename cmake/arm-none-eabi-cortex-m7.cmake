# CMake toolchain file: Arm Cortex-M7 with the double-precision FPv5-D16 FPU, Thumb-2, hard
# float, bare metal (arm-none-eabi GCC, newlib-nano). Used by the target tree
# (firmware/target, built into build/m7; docs/target.md):
#
#   cmake -S firmware/target -B build/m7 -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi-cortex-m7.cmake -DFLEXARM_PYTHON=.venv/bin/python
#
# C++ without exceptions, RTTI, thread-safe statics or atexit registration: nothing of the
# C++ runtime the step does not need. FP contraction stays off (cmake/FlexarmOptions.cmake):
# the M7's VFMA would round differently from the host's separate multiply and add.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "arm-none-eabi-size")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "arm-none-eabi-nm")
# The compiler checks compile, not link: an executable needs the target's startup and linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(FLEXARM_M7_CPU "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb")
set(CMAKE_C_FLAGS_INIT "${FLEXARM_M7_CPU} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT
    "${FLEXARM_M7_CPU} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${FLEXARM_M7_CPU} --specs=nano.specs -nostartfiles -Wl,--gc-sections")

# Libraries and headers of the target only; programs (python, the generators) of the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
