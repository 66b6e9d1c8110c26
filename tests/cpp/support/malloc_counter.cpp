#include "malloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}

namespace {
std::atomic<int> g_active{0};
std::atomic<std::size_t> g_allocs{0};
std::atomic<std::size_t> g_frees{0};
inline void count_alloc() {
  if (g_active.load(std::memory_order_relaxed) > 0) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  count_alloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  count_alloc();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  count_alloc();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t al, std::size_t n) {
  count_alloc();
  return __libc_memalign(al, n);
}
void* aligned_alloc(std::size_t al, std::size_t n) {
  count_alloc();
  return __libc_memalign(al, n);
}
int posix_memalign(void** out, std::size_t al, std::size_t n) {
  count_alloc();
  *out = __libc_memalign(al, n);
  return *out ? 0 : 12;  // ENOMEM
}
void free(void* p) {
  if (p && g_active.load(std::memory_order_relaxed) > 0) g_frees.fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
}

namespace flexarm::testing {

MallocCounter::MallocCounter() {
  g_allocs = 0;
  g_frees = 0;
  g_active.fetch_add(1);
}
MallocCounter::~MallocCounter() { g_active.fetch_sub(1); }
std::size_t MallocCounter::allocations() const { return g_allocs.load(); }
std::size_t MallocCounter::frees() const { return g_frees.load(); }

bool malloc_counter_works() {
  MallocCounter c;
  void* volatile p = std::malloc(64);
  std::free(p);
  int* volatile q = new int(3);
  delete q;
  return c.allocations() == 2 && c.frees() == 2;
}

}  // namespace flexarm::testing
