#pragma once
// The process's clocks. Control logic never reads them (time comes from the tick); the
// executives use them for deadlines and timing records, the logger for event timestamps.

#include <csignal>
#include <cstdint>

namespace flexarm {

// CLOCK_MONOTONIC in nanoseconds: deadlines, timeouts, execution times.
std::int64_t monotonic_ns();
// Wall-clock time in microseconds since the epoch: LCM event-log timestamps only.
std::int64_t wall_time_us();
// Sleeps until the absolute CLOCK_MONOTONIC time t_ns (TIMER_ABSTIME). A signal restarts the
// sleep unless *interrupted is set (then it returns early).
void sleep_until_ns(std::int64_t t_ns, const volatile std::sig_atomic_t* interrupted = nullptr);

}  // namespace flexarm
