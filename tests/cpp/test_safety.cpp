// The one safety policy (docs/sil.md, "Safety"): the mode manager's transitions, the sample
// monitor on real samples of the paper scenario and on each kind of bad value, and the
// bumpless recovery of the executive with its torque-step bound.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "fsw/executive.hpp"
#include "fsw/mode_manager.hpp"
#include "fsw/sample_monitor.hpp"
#include "platform/clock.hpp"

namespace flexarm {
namespace {

const DataAge kFresh(std::int64_t k) { return DataAge{true, k, false}; }

TEST(ModeManager, HoldThenSafeThenARampedRecovery) {
  ModeManager m(/*hold_ticks=*/3, /*recover_ticks=*/4);
  EXPECT_EQ(m.update(0, kFresh(0), true, false), Mode::kNormal);
  EXPECT_FALSE(m.changed());
  // Ticks 1..3 without data: the data of tick 0 is held; tick 4 it is too old.
  for (std::int64_t k = 1; k <= 3; ++k) EXPECT_EQ(m.update(k, DataAge{false, 0, false}, false, false), Mode::kHold);
  EXPECT_EQ(m.update(4, DataAge{false, 0, false}, false, false), Mode::kSafe);
  EXPECT_TRUE(m.changed());
  EXPECT_EQ(m.last_change().from, Mode::kHold);
  EXPECT_EQ(m.last_change().cause, ModeCause::kStaleData);
  // Good data again: recovering with weights 1/4, 2/4, 3/4, then normal.
  for (std::int64_t k = 5; k <= 7; ++k) {
    EXPECT_EQ(m.update(k, kFresh(k), true, false), Mode::kRecovering) << k;
    EXPECT_DOUBLE_EQ(m.blend(), static_cast<double>(k - 4) / 4.0);
  }
  EXPECT_EQ(m.update(8, kFresh(8), true, false), Mode::kNormal);
  EXPECT_DOUBLE_EQ(m.blend(), 1.0);
  const ModeStats& s = m.stats();
  EXPECT_EQ(s.held_ticks, 3);
  EXPECT_EQ(s.safe_ticks, 1);
  EXPECT_EQ(s.safe_entries, 1);
  EXPECT_EQ(s.recoveries, 1);
  EXPECT_EQ(s.recovering_ticks, 3);
  EXPECT_EQ(s.stale_data_ticks, 1);
  EXPECT_EQ(s.mode_changes, 4);  // hold, safe, recovering, normal
}

TEST(ModeManager, ABadTickWhileRecoveringRestartsTheRecovery) {
  ModeManager m(0, 3);
  m.update(0, DataAge{false, -1, false}, false, false);  // nothing yet: safe
  ASSERT_EQ(m.mode(), Mode::kSafe);
  EXPECT_EQ(m.update(1, kFresh(1), true, false), Mode::kRecovering);
  EXPECT_EQ(m.update(2, kFresh(2), false, true), Mode::kSafe);  // implausible: back to safe
  EXPECT_EQ(m.last_change().cause, ModeCause::kImplausible);
  EXPECT_EQ(m.update(3, kFresh(3), true, false), Mode::kRecovering);
  EXPECT_DOUBLE_EQ(m.blend(), 1.0 / 3.0);  // the count started again
  EXPECT_EQ(m.stats().invalid_samples, 1);
}

TEST(ModeManager, ALostNodeIsSafeAtOnceAndABadOutputToo) {
  ModeManager m(10, 1);
  EXPECT_EQ(m.update(0, DataAge{true, 0, true}, true, false), Mode::kSafe);
  EXPECT_EQ(m.stats().lost_node_ticks, 1);
  EXPECT_EQ(m.update(1, kFresh(1), true, false), Mode::kNormal);  // recover_ticks 1: at once
  m.reject_output(1);
  EXPECT_EQ(m.mode(), Mode::kSafe);
  EXPECT_EQ(m.last_change().cause, ModeCause::kBadOutput);
  EXPECT_EQ(m.last_change().from, Mode::kSafe);  // one transition per tick: safe -> normal -> safe is safe -> safe
  EXPECT_EQ(m.stats().bad_outputs, 1);
}

// Samples of the paper scenario, in process (noise-free sensors, as configured).
std::vector<SensorSample> paper_samples(int n) {
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  EXPECT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  EXPECT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  std::vector<SensorSample> out(static_cast<std::size_t>(n));
  for (SensorSample& s : out) {
    loop.step();
    s = loop.sample();
  }
  return out;
}

class SampleMonitorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { samples_ = new std::vector<SensorSample>(paper_samples(6000)); }
  static void TearDownTestSuite() { delete samples_; }
  // The verdicts over the samples, the fault applied to channel c from tick k0 on by f.
  template <typename F>
  std::vector<MonitorVerdict> run(int c, int k0, F f) {
    SampleMonitor mon(SafetyConfig{}, 1000.0);
    std::vector<MonitorVerdict> v;
    for (std::size_t k = 0; k < samples_->size(); ++k) {
      SensorSample s = (*samples_)[k];
      if (static_cast<int>(k) >= k0) f(sample_channel(s, c), static_cast<int>(k));
      v.push_back(mon.check(s));
    }
    return v;
  }
  static std::vector<SensorSample>* samples_;
};
std::vector<SensorSample>* SampleMonitorTest::samples_ = nullptr;

TEST_F(SampleMonitorTest, TheNominalScenarioIsPlausibleThroughout) {
  SampleMonitor mon(SafetyConfig{}, 1000.0);
  for (const SensorSample& s : *samples_) ASSERT_TRUE(mon.check(s).good()) << "tick " << s.tick;
  EXPECT_EQ(mon.stats().checked, 6000);
}

TEST_F(SampleMonitorTest, EachBadValueIsRefusedAsWhatItIs) {
  const int kJoint2 = 7;  // joint_angle[1]
  ASSERT_STREQ(sample_channel_name(kJoint2), "joint_angle[1]");
  auto v = run(kJoint2, 3000, [](double& x, int k) { if (k == 3000) x = std::numeric_limits<double>::quiet_NaN(); });
  EXPECT_EQ(v[3000].what, Plausibility::kNonFinite);
  EXPECT_EQ(v[3000].channel, kJoint2);
  EXPECT_TRUE(v[3001].good());  // compared with the last finite sample, two ticks back
  v = run(kJoint2, 3000, [](double& x, int k) { if (k == 3000) x = 7.0; });
  EXPECT_EQ(v[3000].what, Plausibility::kOutOfRange);
  // A step of 0.05 rad: a jump when it comes; a constant offset after it is consistent.
  v = run(kJoint2, 3000, [](double& x, int) { x += 0.05; });
  EXPECT_EQ(v[3000].what, Plausibility::kJump);
  EXPECT_EQ(v[3000].channel, kJoint2);
  EXPECT_TRUE(v[3001].good());
  // A step below the limit per tick passes: what the limits cannot see, stated.
  v = run(kJoint2, 3000, [](double& x, int) { x += 0.005; });
  EXPECT_TRUE(v[3000].good());
}

TEST_F(SampleMonitorTest, AFrozenChannelIsRefusedAfterFreezeTicks) {
  const SafetyConfig cfg;
  for (int c : {7, 10, 12}) {  // joint_angle[1], joint_rate[1], modal_coord[0]
    double held = 0.0;
    auto v = run(c, 2000, [&](double& x, int k) {
      if (k == 2000) held = x;
      x = held;
    });
    for (int k = 2000; k < 2000 + cfg.freeze_ticks; ++k) ASSERT_TRUE(v[static_cast<std::size_t>(k)].good()) << c << " " << k;
    EXPECT_EQ(v[static_cast<std::size_t>(2000 + cfg.freeze_ticks)].what, Plausibility::kFrozen) << c;
    EXPECT_EQ(v[static_cast<std::size_t>(2000 + cfg.freeze_ticks)].channel, c);
    EXPECT_EQ(v.back().what, Plausibility::kFrozen) << c;  // and stays refused
  }
}

// A link replaying recorded samples; ticks in [gap_from, gap_to) come without their sample
// (as an LCM tick whose sample was lost).
class GapLink final : public ControlLink {
 public:
  GapLink(const std::vector<SensorSample>& s, std::int64_t from, std::int64_t to) : s_(s), from_(from), to_(to) {}
  std::vector<ActuatorCommand> sent;
  void begin_tick(std::int64_t, bool) override {}
  Collected collect(std::int64_t k, std::int64_t, bool) override {
    if (static_cast<std::size_t>(k) >= s_.size()) return Collected{Status::kStop, 0, false};
    const bool gap = k >= from_ && k < to_;
    if (!gap) cur_ = static_cast<std::size_t>(k);
    return Collected{Status::kData, monotonic_ns(), true, k, !gap};
  }
  const SensorSample& sample() const override { return s_[cur_]; }
  DataAge data_age(std::int64_t k) override { return DataAge{s_[cur_].tick == k, s_[cur_].tick, false}; }
  void send(const ActuatorCommand& c) override { sent.push_back(c); }
  LinkCounts counts(std::int64_t) const override { return LinkCounts{}; }

 private:
  const std::vector<SensorSample>& s_;
  std::int64_t from_, to_;
  std::size_t cur_ = 0;
};

TEST(Executive, SampleGapHoldsThenSafeThenABumplessRecovery) {
  const std::vector<SensorSample> samples = paper_samples(1200);
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_controller_config("", cp, errors));
  const SafetyConfig safety;  // hold 10, recover 10
  GapLink link(samples, 600, 640);
  FlightExecutive exec(cp, compiled_avsc_gain(), link, nullptr, safety);
  std::vector<ActuatorCommand> ctrl;
  std::vector<Mode> modes;
  for (std::int64_t k = 0; k < 1200; ++k) {
    ASSERT_TRUE(exec.lockstep_tick(k, 1000));
    ctrl.push_back(exec.controller_command());
    modes.push_back(exec.mode());
  }
  ASSERT_EQ(link.sent.size(), 1200u);
  // Tick 599's sample is held while at most hold_ticks old: ticks 600..609.
  for (std::int64_t k = 600; k <= 609; ++k) EXPECT_EQ(modes[k], Mode::kHold) << k;
  for (std::int64_t k = 610; k < 640; ++k) {
    EXPECT_EQ(modes[k], Mode::kSafe) << k;
    EXPECT_EQ(link.sent[k].mode, ActuatorMode::kSafe);
    EXPECT_EQ(link.sent[k].tau_Nm[0], 0.0);
    EXPECT_EQ(link.sent[k].uj_N, link.sent[609].uj_N) << "the squeeze is kept";
  }
  const std::int64_t R = safety.recover_ticks;
  for (std::int64_t k = 640; k < 640 + R - 1; ++k) {
    EXPECT_EQ(modes[k], Mode::kRecovering) << k;
    const double w = static_cast<double>(k - 639) / static_cast<double>(R);
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(link.sent[k].tau_Nm[i], w * ctrl[k].tau_Nm[i]) << k;
  }
  EXPECT_EQ(modes[640 + R - 1], Mode::kNormal);
  // The bound on the torque step (docs/sil.md): |tau(k) - tau(k-1)| <= tau_max / R + |ctrl(k) - ctrl(k-1)|.
  for (std::int64_t k = 640; k <= 640 + R; ++k)
    for (int i = 0; i < 3; ++i) {
      const double step = std::fabs(link.sent[k].tau_Nm[i] - link.sent[k - 1].tau_Nm[i]);
      const double own = k == 640 ? 0.0 : std::fabs(ctrl[k].tau_Nm[i] - ctrl[k - 1].tau_Nm[i]);
      EXPECT_LE(step, cp.tau_max_Nm(i) / static_cast<double>(R) + own + 1e-12) << "tick " << k << " joint " << i;
    }
  EXPECT_EQ(exec.mode_stats().recoveries, 1);
  EXPECT_EQ(exec.mode_stats().safe_entries, 1);
  EXPECT_EQ(exec.mode_stats().held_ticks, 10);
}

}  // namespace
}  // namespace flexarm
