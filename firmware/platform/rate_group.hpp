#pragma once
// One rate group at a fixed rate, F Prime style (Svc/ActiveRateGroup on a POSIX clock):
// cycle k starts at the absolute deadline t0 + k T on CLOCK_MONOTONIC (clock_nanosleep
// TIMER_ABSTIME: no drift), and its timing is telemetry: the wake-up latency and execution
// time histograms, the worst execution time, deadline misses and cycle slips.
// Overrun policy "skip": a cycle that ends after the next deadline is one deadline miss, and
// the deadlines it overran are skipped (counted as cycle slips), never run late to catch up.
// Lockstep executives keep the same statistics without the clock. Allocation-free.

#include <csignal>
#include <cstdint>

#include "platform/timing_histogram.hpp"

namespace flexarm {

struct RateGroupStats {
  std::int64_t cycle_slips = 0;      // deadlines skipped after an overrun
  std::int64_t deadline_misses = 0;  // cycles that ended after the next deadline
  double max_exec_us = 0.0;
  TimingHistogram exec_us;           // per cycle, fixed buffers
  TimingHistogram wake_latency_us;   // real time only (0 in lockstep)

  // Each counter (the histograms: json_file.hpp histogram_json) with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("cycle_slips", cycle_slips);
    f("deadline_misses", deadline_misses);
    f("max_exec_us", max_exec_us);
  }

  // One cycle's execution time and wake-up latency.
  void record(double exec_time_us, double latency_us) {
    if (exec_time_us > max_exec_us) max_exec_us = exec_time_us;
    exec_us.add(exec_time_us);
    wake_latency_us.add(latency_us);
  }
};

class RateGroup {
 public:
  RateGroup(double rate_hz, RateGroupStats& stats);

  std::int64_t period_ns() const { return period_ns_; }
  // The first deadline is t0_ns, for cycle index k0.
  void start(std::int64_t t0_ns, std::int64_t k0);
  // Sleeps until the current cycle's deadline (returns early only if *interrupted is set).
  // Returns the wake-up time.
  std::int64_t wait(const volatile std::sig_atomic_t* interrupted = nullptr);
  std::int64_t cycle() const { return k_; }                       // index of the current cycle
  std::int64_t deadline_ns() const { return t0_ + (k_ - k0_) * period_ns_; }
  double latency_us() const { return static_cast<double>(wake_ - deadline_ns()) * 1e-3; }
  double period_us() const { return static_cast<double>(wake_ - last_wake_) * 1e-3; }  // since the last wake-up
  // Ends the current cycle at end_ns: a deadline miss skips the overrun deadlines; advances.
  void finish(std::int64_t end_ns);
  // The cycle after this one is numbered k (a restarted peer began its run again at k): the
  // deadlines keep their grid.
  void renumber_next(std::int64_t k) {
    t0_ = deadline_ns();
    k0_ = k - 1;
    k_ = k - 1;
  }

 private:
  RateGroupStats& stats_;
  std::int64_t period_ns_;
  std::int64_t t0_ = 0, k0_ = 0, k_ = 0;
  std::int64_t wake_ = 0, last_wake_ = 0;
};

}  // namespace flexarm
