#include "platform/rate_group.hpp"

#include "platform/clock.hpp"

namespace flexarm {

RateGroup::RateGroup(double rate_hz, RateGroupStats& stats)
    : stats_(stats), period_ns_(static_cast<std::int64_t>(1e9 / rate_hz + 0.5)) {}

void RateGroup::start(std::int64_t t0_ns, std::int64_t k0) {
  t0_ = t0_ns;
  k0_ = k0;
  k_ = k0;
  wake_ = t0_ns;
}

std::int64_t RateGroup::wait(const volatile std::sig_atomic_t* interrupted) {
  sleep_until_ns(deadline_ns(), interrupted);
  last_wake_ = wake_;
  wake_ = monotonic_ns();
  return wake_;
}

void RateGroup::finish(std::int64_t end_ns) {
  const std::int64_t next = deadline_ns() + period_ns_;
  ++k_;
  if (end_ns > next) {
    ++stats_.deadline_misses;
    const std::int64_t skipped = (end_ns - next) / period_ns_ + 1;
    stats_.cycle_slips += skipped;
    k_ += skipped;
  }
}

}  // namespace flexarm
