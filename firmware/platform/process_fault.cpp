#include "platform/process_fault.hpp"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstring>

#include "platform/clock.hpp"

namespace flexarm {
namespace {

void say(const char* who, const char* what, const ProcessFault& f, std::int64_t k) {
  char line[200];
  const int n = f.kind == ProcessFaultKind::kStall
                    ? std::snprintf(line, sizeof line,
                                    "flexarm %s: fault: stall at tick %lld (at_s %g) for %g s: SIGSTOP %s\n", who,
                                    static_cast<long long>(k), f.at_s, f.duration_s, what)
                : f.kind == ProcessFaultKind::kKill
                    ? std::snprintf(line, sizeof line, "flexarm %s: fault: kill at tick %lld (at_s %g): SIGKILL\n",
                                    who, static_cast<long long>(k), f.at_s)
                    : std::snprintf(line, sizeof line,
                                    "flexarm %s: fault: restart at tick %lld (at_s %g): SIGKILL, started again "
                                    "after %g s\n",
                                    who, static_cast<long long>(k), f.at_s, f.duration_s);
  if (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, line, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof line - 1));
    (void)w;  // a message on the way to a fault: nothing to do if stderr is gone
  }
}

}  // namespace

void ProcessFaultInjector::arm(const ProcessFaultPlan& plan, const char* who, bool restarted) {
  plan_ = ProcessFaultPlan{};
  for (int i = 0; i < plan.n; ++i)
    if (!restarted || plan.faults[i].kind != ProcessFaultKind::kRestart) plan_.faults[plan_.n++] = plan.faults[i];
  restarts_ = restarted ? 1 : 0;
  std::stable_sort(plan_.faults, plan_.faults + plan_.n,
                   [](const ProcessFault& a, const ProcessFault& b) { return a.tick < b.tick; });
  std::snprintf(who_, sizeof who_, "%s", who);
  next_ = 0;
  next_tick_ = plan_.n > 0 ? plan_.faults[0].tick : INT64_MAX;
}

std::int64_t ProcessFaultInjector::fire(std::int64_t k) {
  std::int64_t stopped_ns = 0;
  while (next_ < plan_.n && plan_.faults[next_].tick <= k) {
    const ProcessFault& f = plan_.faults[next_++];
    if (f.kind != ProcessFaultKind::kStall) {  // a kill, or a restart (the supervisor starts us again)
      say(who_, "", f, k);
      std::raise(SIGKILL);
    }
    say(who_, "(continued by SIGCONT)", f, k);
    const std::int64_t t0 = monotonic_ns();
    std::raise(SIGSTOP);  // every thread stops here until SIGCONT
    const std::int64_t dt = monotonic_ns() - t0;
    stopped_ns += dt > 0 ? dt : 1;
    ++stalls_;
    stalled_s_ += static_cast<double>(dt) * 1e-9;
    last_stall_tick_ = k;
  }
  next_tick_ = next_ < plan_.n ? plan_.faults[next_].tick : INT64_MAX;
  return stopped_ns;
}

}  // namespace flexarm
