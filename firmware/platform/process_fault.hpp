#pragma once
// Process faults ([[faults.process]], docs/sil.md "Process faults"): the process itself stalls
// or dies at the tick boundary of a given scenario time, so that in lockstep the fault point
// is a function of the configuration alone.
//  - stall: raise(SIGSTOP) stops the whole process (every thread) until a SIGCONT; the SIL's
//    supervisor (tools/flexarm_py/supervisor/supervise.py) sends it after the stall's duration of wall time.
//    at_tick() then returns how long the process was stopped, so that a real-time caller can
//    carry on (the firmware's rate group skips the missed deadlines; the plant re-bases its
//    pacing: its simulated world was stopped with it).
//  - kill: raise(SIGKILL), no cleanup: no stats file, the log as far as it was flushed.
//  - restart: the same kill; the supervisor starts the same command line again after the
//    restart's duration (wall time), with --restarted, so that the new process does not
//    inject the restart again (arm(..., restarted = true) leaves the restarts out).
// The message naming the fault goes to stderr first (formatted at arm(), written with
// write(2)). At every other tick at_tick() is one comparison: no allocation, no system call.

#include <cstdint>

namespace flexarm {

enum class ProcessFaultKind : std::uint8_t { kStall, kKill, kRestart };
constexpr int kMaxProcessFaults = 4;

struct ProcessFault {
  ProcessFaultKind kind = ProcessFaultKind::kStall;
  std::int64_t tick = 0;    // the tick boundary: before tick `tick` runs
  double at_s = 0.0;        // tick / rate (scenario time)
  double duration_s = 0.0;  // stall: wall time until the supervisor continues the process; restart: the downtime
};

// One process's faults, in tick order.
struct ProcessFaultPlan {
  ProcessFault faults[kMaxProcessFaults];
  int n = 0;
};

class ProcessFaultInjector {
 public:
  ProcessFaultInjector() = default;
  // Init time: the plan (sorted by tick here) and the process's name in the messages;
  // restarted: this process is the restart of one an injected restart killed (its restarts
  // are not injected again; counted as restarts()).
  void arm(const ProcessFaultPlan& plan, const char* who, bool restarted = false);

  // At the boundary of tick k, before its work: fires the faults due (tick <= k). A kill does
  // not return; a stall returns the nanoseconds the process was stopped (> 0); else 0.
  std::int64_t at_tick(std::int64_t k) { return k < next_tick_ ? 0 : fire(k); }

  std::int64_t stalls() const { return stalls_; }     // stalls injected (and continued)
  double stalled_s() const { return stalled_s_; }     // wall time stopped, summed
  std::int64_t last_stall_tick() const { return last_stall_tick_; }
  std::int64_t restarts() const { return restarts_; }  // 1: this process is a restart
  // The counters with their keys in the stats files ("process_faults").
  template <class F> void visit_fields(F&& f) const {
    f("stalls", stalls_);
    f("stalled_s", stalled_s_);
    f("last_stall_tick", last_stall_tick_);
    f("restarts", restarts_);
  }

 private:
  std::int64_t fire(std::int64_t k);
  ProcessFaultPlan plan_;
  int next_ = 0;
  std::int64_t next_tick_ = INT64_MAX;
  char who_[16] = {};
  std::int64_t stalls_ = 0;
  double stalled_s_ = 0.0;
  std::int64_t last_stall_tick_ = -1;
  std::int64_t restarts_ = 0;
};

}  // namespace flexarm
