#include "fsw/sample_monitor.hpp"

#include <cmath>

namespace flexarm {
namespace {

// Group and rate channel of each sample channel (core/sample_channels.hpp's order).
struct Channel {
  SensorGroup group;
  int rate;  // the channel measuring this one's rate of change, -1 if none
};

constexpr Channel kChannels[kSampleChannels] = {
    {SensorGroup::kBasePosition, 3},  {SensorGroup::kBasePosition, 4},
    {SensorGroup::kBaseAttitude, 5},  {SensorGroup::kBaseSpeed, -1},
    {SensorGroup::kBaseSpeed, -1},    {SensorGroup::kBaseRate, -1},
    {SensorGroup::kJointAngle, 9},  {SensorGroup::kJointAngle, 10},
    {SensorGroup::kJointAngle, 11}, {SensorGroup::kJointRate, -1},
    {SensorGroup::kJointRate, -1},   {SensorGroup::kJointRate, -1},
    {SensorGroup::kModalCoord, 14}, {SensorGroup::kModalCoord, 15},
    {SensorGroup::kModalRate, -1},   {SensorGroup::kModalRate, -1},
    {SensorGroup::kGripForce, -1},    {SensorGroup::kHookPos, 18},
    {SensorGroup::kHookRate, -1},
};

}  // namespace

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

SampleMonitor::SampleMonitor(const SafetyConfig& cfg, double rate_hz)
    : freeze_ticks_(cfg.freeze_ticks), dt_(1.0 / rate_hz) {
  for (int c = 0; c < kSampleChannels; ++c) limit_[c] = cfg.limits[static_cast<int>(kChannels[c].group)];
}

MonitorVerdict SampleMonitor::check(const SensorSample& s) {
  ++stats_.checked;
  MonitorVerdict v;
  double x[kSampleChannels];
  for (int c = 0; c < kSampleChannels; ++c) x[c] = sample_channel(s, c);
  for (int c = 0; c < kSampleChannels && v.good(); ++c)
    if (!std::isfinite(x[c])) v = MonitorVerdict{Plausibility::kNonFinite, c};
  if (!v.good()) {
    ++stats_.non_finite;
    return v;  // prev_ keeps the last finite sample
  }
  const double gap = prev_tick_ < 0 ? 0.0 : static_cast<double>(s.tick - prev_tick_);
  for (int c = 0; c < kSampleChannels; ++c) {
    if (v.good() && std::fabs(x[c]) > limit_[c].max_abs) v = MonitorVerdict{Plausibility::kOutOfRange, c};
    if (v.good() && prev_tick_ >= 0 && std::fabs(x[c] - prev_[c]) > limit_[c].max_step * gap)
      v = MonitorVerdict{Plausibility::kJump, c};
  }
  // Frozen: repeats while its rate channel says it moved (positions), or while non-zero (the
  // rest). The counts run on every finite sample, so a frozen channel stays refused.
  for (int c = 0; c < kSampleChannels; ++c) {
    if (prev_tick_ >= 0 && x[c] == prev_[c]) {
      ++same_[c];
      if (kChannels[c].rate >= 0) moved_[c] += std::fabs(x[kChannels[c].rate]) * dt_ * gap;
    } else {
      same_[c] = 0;
      moved_[c] = 0.0;
    }
    // Moved: by more than a few float32 steps of the value (CAN carries float32: a slow channel
    // repeats there while it moves less than one step).
    const bool should_move = kChannels[c].rate >= 0 ? moved_[c] > 1e-6 * std::fabs(x[c]) + 1e-15 : x[c] != 0.0;
    if (v.good() && same_[c] >= freeze_ticks_ && should_move) v = MonitorVerdict{Plausibility::kFrozen, c};
  }
  for (int c = 0; c < kSampleChannels; ++c) prev_[c] = x[c];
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
