#include "drivers/can/error_confinement.hpp"

#include <cmath>

namespace flexarm::can {

const char* to_string(ErrorState s) {
  switch (s) {
    case ErrorState::kErrorActive: return "error_active";
    case ErrorState::kErrorPassive: return "error_passive";
    case ErrorState::kBusOff: return "bus_off";
  }
  return "?";
}

std::int64_t bus_off_recovery_ticks(std::uint32_t nominal_bps, double tick_rate_hz) {
  if (nominal_bps == 0 || !(tick_rate_hz > 0.0) || !std::isfinite(tick_rate_hz)) return 0;
  // ticks = 1408 bits / nominal_bps * rate. Computed in integers where the rate is whole (both
  // profiles' are), so that 1408 * 1000 / 1e6 = 1.408 rounds up to 2 with no floating-point doubt.
  const double whole = std::floor(tick_rate_hz);
  if (whole == tick_rate_hz && tick_rate_hz < 1e9) {
    const std::int64_t num = kBusOffRecoveryBits * static_cast<std::int64_t>(whole);
    const std::int64_t ticks = (num + nominal_bps - 1) / nominal_bps;
    return ticks < 1 ? 1 : ticks;
  }
  const double ticks = std::ceil(static_cast<double>(kBusOffRecoveryBits) * tick_rate_hz / nominal_bps);
  return ticks < 1.0 ? 1 : static_cast<std::int64_t>(ticks);
}

void ErrorConfinement::advance(std::int64_t tick) {
  if (tick <= tick_) return;
  tick_ = tick;
  if (state_ != ErrorState::kBusOff) return;
  const std::int64_t back = bus_off_since_ + recovery_ticks_;  // the first tick it may send again
  const std::int64_t last_off = tick < back ? tick : back - 1;
  if (last_off > counted_to_) {
    counters_.bus_off_ticks += static_cast<std::uint64_t>(last_off - counted_to_);
    counted_to_ = last_off;
  }
  if (tick >= back) {  // 128 x 11 recessive bits seen: error-active, both counters reset
    state_ = ErrorState::kErrorActive;
    tec_ = 0;
    ++counters_.recoveries;
  }
}

void ErrorConfinement::on_tx_error() {
  if (state_ == ErrorState::kBusOff) return;
  ++counters_.tx_errors;
  tec_ += kTecErrorStep;
  if (static_cast<std::uint64_t>(tec_) > counters_.tec_max) counters_.tec_max = static_cast<std::uint64_t>(tec_);
  if (tec_ >= kBusOffTec) {
    state_ = ErrorState::kBusOff;
    bus_off_since_ = tick_;
    counted_to_ = tick_;
    ++counters_.bus_off_events;
    ++counters_.bus_off_ticks;  // this tick: nothing more goes out in it
  } else if (tec_ >= kErrorPassiveTec) {
    state_ = ErrorState::kErrorPassive;
  }
}

void ErrorConfinement::on_tx_success() {
  if (state_ == ErrorState::kBusOff) return;
  if (tec_ > 0) --tec_;
  state_ = tec_ >= kErrorPassiveTec ? ErrorState::kErrorPassive : ErrorState::kErrorActive;
}

}  // namespace flexarm::can
