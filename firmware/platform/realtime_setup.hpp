#pragma once
// Process-level real-time setup, each step optional and configured ([transport.realtime]):
// a refusal by the system (no permission, fewer CPUs than configured) is one clear warning
// on stderr, never an error. Call before LCM starts its receive thread, which inherits
// the scheduling class and the affinity of the thread that creates it.

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace flexarm {

struct RealtimeSetup {
  int cpu = -1;             // pin to this CPU (-1: leave alone)
  int fifo_priority = 0;    // SCHED_FIFO priority 1..99 (0: normal scheduling)
  bool lock_memory = false; // mlockall(MCL_CURRENT | MCL_FUTURE): no page faults later
  int prefault_stack_kb = 0;  // touch this much stack now, so the loop never faults it in
};

// On 2 cores, keeping plant and firmware on separate CPUs avoids migrations on every
// message wake-up.
inline bool pin_to_cpu(int cpu, const char* who) {
  if (cpu < 0) return true;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    std::fprintf(stderr, "%s: warning: cannot pin to CPU %d (%s); running unpinned\n", who, cpu, std::strerror(errno));
    return false;
  }
  return true;
}

__attribute__((noinline)) inline void prefault_stack(int kb) {
  constexpr int kMaxKb = 1024;
  unsigned char buf[kMaxKb * 1024];
  const int n = (kb < kMaxKb ? kb : kMaxKb) * 1024;
  for (int i = 0; i < n; i += 4096) buf[i] = 0;
  asm volatile("" : : "r"(buf) : "memory");  // keep the stores: the pages must be touched
}

// Returns the number of steps the system refused (each already warned about).
inline int apply_realtime_setup(const RealtimeSetup& rt, const char* who) {
  int refused = 0;
  if (!pin_to_cpu(rt.cpu, who)) ++refused;
  if (rt.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "%s: warning: SCHED_FIFO priority %d refused (%s); normal scheduling\n", who,
                   rt.fifo_priority, std::strerror(errno));
      ++refused;
    }
  }
  if (rt.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    std::fprintf(stderr, "%s: warning: mlockall refused (%s); memory may page\n", who, std::strerror(errno));
    ++refused;
  }
  if (rt.prefault_stack_kb > 0) prefault_stack(rt.prefault_stack_kb);
  return refused;
}

}  // namespace flexarm
