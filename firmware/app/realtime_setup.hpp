#pragma once
// Process-level real-time setup, each step optional: a failure is one clear warning on
// stderr, never an error (e.g. no permission, or fewer CPUs than configured).

#include <sched.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace flexarm {

// Pins the calling process (and the threads it creates afterwards, e.g. LCM's receive
// thread) to one CPU. On 2 cores, keeping plant and firmware on separate CPUs avoids
// migrations on every message wake-up. cpu < 0: leave the affinity alone.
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

}  // namespace flexarm
