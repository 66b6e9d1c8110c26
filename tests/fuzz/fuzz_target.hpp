#pragma once
// The contract of a fuzz harness (docs/fuzzing.md). Each harness_*.cpp defines fuzz_one():
// it runs one input through the code under test as the firmware or the plant runs it, checks
// the properties that must hold whatever the input (FUZZ_CHECK: a violation aborts, which the
// fuzzer reports as a crash), and says whether the input was accepted (decoded and valid).
//
// Two mains link the same harness:
//  - libfuzzer_entry.cpp: LLVMFuzzerTestOneInput for libFuzzer (the clang tree, build/fuzz);
//  - seed_check_main.cpp: runs the committed corpus once (every tree; gcc is enough) and fails
//    if a seed is no longer accepted (the message format changed: regenerate the corpus).

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace flexarm::fuzz {

// True if the input was accepted by the code under test. Must not leak or keep state that
// changes the next call's result (each call starts from a fresh object).
bool fuzz_one(const std::uint8_t* data, std::size_t size);

[[noreturn]] inline void check_failed(const char* what, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: fuzz property violated: %s\n", file, line, what);
  std::abort();
}

}  // namespace flexarm::fuzz

// A property of the code under test that holds for every input.
#define FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::flexarm::fuzz::check_failed(#cond, __FILE__, __LINE__))
