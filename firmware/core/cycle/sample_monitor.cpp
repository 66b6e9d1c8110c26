#include "core/cycle/sample_monitor.hpp"

#include <cmath>

namespace flexarm {

const char* to_string(Plausibility p) {
  switch (p) {
    case Plausibility::kGood: return "good";
    case Plausibility::kNonFinite: return "non_finite";
    case Plausibility::kOutOfRange: return "out_of_range";
    case Plausibility::kJump: return "jump";
    case Plausibility::kFrozen: return "frozen";
  }
  return "?";
}

SampleMonitor::SampleMonitor(const SafetyPolicy& cfg, double rate_hz)
    : freeze_ticks_(cfg.freeze_ticks), dt_(1.0 / rate_hz) {
  for (int c = 0; c < kSampleChannels; ++c) limit_[c] = cfg.limits[static_cast<int>(kSampleChannelTable[c].group)];
}

MonitorVerdict SampleMonitor::check(const SensorSample& s) {
  ++stats_.checked;
  // The channels in order (core/sample_channels.hpp), copied field by field: one pass below.
  double x[kSampleChannels];
  for_each_sample_field(s, [&x](SampleField f, const double* values, int length) {
    for (int i = 0; i < length; ++i) x[first_channel(f) + i] = values[i];
  });
  bool finite = true;
  for (double v : x) finite = finite && std::isfinite(v);
  if (!finite) {
    for (int c = 0; c < kSampleChannels; ++c)
      if (!std::isfinite(x[c])) {
        ++stats_.non_finite;
        return MonitorVerdict{Plausibility::kNonFinite, c};  // prev_ keeps the last finite sample
      }
  }
  MonitorVerdict v;
  const bool first = prev_tick_ < 0;
  const double gap = first ? 0.0 : static_cast<double>(s.tick - prev_tick_);
  for (int c = 0; c < kSampleChannels; ++c) {
    const double d = x[c] - prev_[c];
    if (v.good()) {
      if (std::fabs(x[c]) > limit_[c].max_abs)
        v = MonitorVerdict{Plausibility::kOutOfRange, c};
      else if (!first && std::fabs(d) > limit_[c].max_step * gap)
        v = MonitorVerdict{Plausibility::kJump, c};
    }
    // Frozen: repeats while its rate channel says it moved (positions; by more than a few
    // float32 steps of the value: CAN carries float32, where a slow channel repeats while it
    // moves less than one step), or while non-zero (rates). Not the grip force: the grasp loop
    // holds it at its set point, and a payload held still (station keeping) gives the same
    // float32 for seconds over CAN. The counts run on every finite sample, so a frozen channel
    // stays refused.
    if (!first && d == 0.0) {
      ++same_[c];
      const int r = kSampleChannelTable[c].rate;
      if (r >= 0) moved_[c] += std::fabs(x[r]) * dt_ * gap;
      if (v.good() && same_[c] >= freeze_ticks_ &&
          (r >= 0 ? moved_[c] > 1e-6 * std::fabs(x[c]) + 1e-15
                  : x[c] != 0.0 && kSampleChannelTable[c].group != SensorGroup::kGripForce))
        v = MonitorVerdict{Plausibility::kFrozen, c};
    } else {
      same_[c] = 0;
      moved_[c] = 0.0;
    }
    prev_[c] = x[c];
  }
  prev_tick_ = s.tick;
  switch (v.what) {
    case Plausibility::kOutOfRange: ++stats_.out_of_range; break;
    case Plausibility::kJump: ++stats_.jumps; break;
    case Plausibility::kFrozen: ++stats_.frozen; break;
    case Plausibility::kGood:
    case Plausibility::kNonFinite: break;
  }
  return v;
}

}  // namespace flexarm
