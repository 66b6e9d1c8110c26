# FlexarmOptions.cmake: the compile options every flexarm target builds with, host or
# cross (included by the top-level CMakeLists.txt and by firmware/target/CMakeLists.txt).
#
# Floating point is deliberately strict so that Release and sanitizer builds, every process
# and every target (with the core's own sin, cos, pow: docs/determinism.md) compute
# bit-identical trajectories: no FMA contraction, no fast-math, for every target of the tree
# (tests/py/test_reproducible_math.py checks the compile commands).
set(FLEXARM_FP_FLAGS -ffp-contract=off -fno-fast-math)
add_compile_options(${FLEXARM_FP_FLAGS})
# Eigen's SIMD kernels sum products in another order than its scalar code, the only code a
# Cortex-M7 (no double SIMD) runs: scalar everywhere, so the host computes the target's bits.
add_compile_definitions(EIGEN_DONT_VECTORIZE)
set(FLEXARM_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference
    -Werror)

add_library(flexarm_options INTERFACE)
target_compile_options(flexarm_options INTERFACE ${FLEXARM_FP_FLAGS}
    $<$<COMPILE_LANGUAGE:CXX>:${FLEXARM_WARNINGS}>)
