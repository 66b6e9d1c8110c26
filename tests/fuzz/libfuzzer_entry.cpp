// libFuzzer's entry point for a harness (fuzz_target.hpp): built only in the clang tree.

#include "fuzz_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  flexarm::fuzz::fuzz_one(data, size);
  return 0;
}
