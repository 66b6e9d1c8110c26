#pragma once
// Physical plausibility of each new sensor sample, before the controller may use it
// (docs/sil.md, "Safety"): every channel finite, within its group's range, not jumping by more
// than its group's step limit per tick since the previous sample, and not frozen (bit-identical
// for freeze_ticks samples while its own rate says it moved, or while non-zero for a rate; a
// grip force regulated to its set point may hold steady). The same checks over LCM and CAN;
// the transport's own checks (decode, E2E, sequence) come first. No allocation, no clock.

#include <cstdint>

#include "core/cycle/safety_policy.hpp"
#include "core/interfaces.hpp"
#include "core/sample_channels.hpp"

namespace flexarm {


enum class Plausibility : std::uint8_t { kGood, kNonFinite, kOutOfRange, kJump, kFrozen };
const char* to_string(Plausibility p);

struct MonitorVerdict {
  Plausibility what = Plausibility::kGood;
  int channel = -1;  // the first channel that failed (core/sample_channels.hpp), -1 when good
  bool good() const { return what == Plausibility::kGood; }
};

struct MonitorStats {
  std::int64_t checked = 0;
  std::int64_t non_finite = 0;    // samples refused, by their first failing check
  std::int64_t out_of_range = 0;
  std::int64_t jumps = 0;
  std::int64_t frozen = 0;

  // Each counter with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("checked", checked);
    f("non_finite", non_finite);
    f("out_of_range", out_of_range);
    f("jump", jumps);
    f("frozen", frozen);
  }
};


class SampleMonitor {
 public:
  SampleMonitor(const SafetyPolicy& cfg, double rate_hz);
  // Each new sample once, in tick order.
  MonitorVerdict check(const SensorSample& s);
  const MonitorStats& stats() const { return stats_; }

 private:
  ChannelLimit limit_[kSampleChannels];
  std::int64_t freeze_ticks_;
  double dt_;
  double prev_[kSampleChannels] = {};
  std::int64_t prev_tick_ = -1;            // tick of the last finite sample (prev_)
  std::int64_t same_[kSampleChannels] = {};  // consecutive samples equal to the previous
  double moved_[kSampleChannels] = {};       // what the channel's rate integrates to over them
  MonitorStats stats_;
};

}  // namespace flexarm
