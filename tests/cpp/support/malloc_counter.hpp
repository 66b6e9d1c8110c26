#pragma once
// Counts heap allocations made by every thread of the process between construction and count(),
// in the spirit of Drake's LimitMalloc: the test binary interposes malloc & co. (glibc
// symbol interposition), so operator new, Eigen and libstdc++ are all seen.
// Meaningless under ASan (it owns malloc): such tests carry the ctest label no_asan.

#include <cstddef>

namespace flexarm::testing {

class MallocCounter {
 public:
  MallocCounter();
  ~MallocCounter();
  MallocCounter(const MallocCounter&) = delete;
  MallocCounter& operator=(const MallocCounter&) = delete;
  std::size_t allocations() const;  // malloc, calloc, realloc, memalign family
  std::size_t frees() const;
};

// True when the interposer is live (sanity check: a deliberate allocation is counted).
bool malloc_counter_works();

}  // namespace flexarm::testing
