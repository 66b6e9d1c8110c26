// The one safety policy (docs/sil.md, "Safety"): the mode manager's transitions, the sample
// monitor on real samples of the paper scenario and on each kind of bad value, and the
// bumpless recovery of the executive with its torque-step bound.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "drivers/lcm/message_faults.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "core/cycle/command_check.hpp"
#include "fsw/executive.hpp"
#include "fsw/lcm_link.hpp"
#include "core/cycle/mode_manager.hpp"
#include "core/cycle/sample_monitor.hpp"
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
    SampleMonitor mon(SafetyPolicy{}, 1000.0);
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
  SampleMonitor mon(SafetyPolicy{}, 1000.0);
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
  const SafetyPolicy cfg;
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

TEST_F(SampleMonitorTest, AGripForceHeldAtItsSetPointIsNotFrozen) {
  // The grasp loop regulates it: a still payload over CAN repeats its float32 for seconds.
  const SafetyPolicy cfg;
  const int grip = 16;  // grip_force_N
  ASSERT_STREQ(kSampleChannelTable[grip].name, "grip_force_N");
  auto v = run(grip, 2000, [](double& x, int) { x = 10.0; });
  for (std::size_t k = 2000; k < v.size(); ++k) ASSERT_TRUE(v[k].good()) << k;
  ASSERT_GT(v.size(), static_cast<std::size_t>(2000 + 3 * cfg.freeze_ticks));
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
    return data(monotonic_ns(), true, k, !gap, s_[cur_], DataAge{s_[cur_].tick == k, s_[cur_].tick, false});
  }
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
  const SafetyPolicy safety;  // hold 10, recover 10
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

TEST(CommandCheck, NonFiniteOrBeyondTheLimitsIsRefused) {
  ControllerParams cp;
  ActuatorCommand c;
  c.uj_N = 10.0;
  EXPECT_TRUE(command_in_limits(c, cp));
  ActuatorCommand nan = c;
  nan.tau_Nm[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(command_in_limits(nan, cp));
  ActuatorCommand big = c;
  big.fm_N[0] = cp.fm_max_N(0) * 1.001;
  EXPECT_FALSE(command_in_limits(big, cp));
  ActuatorCommand push = c;
  push.uj_N = cp.grasp.uj_min_N - 1.0;  // the hook only pulls
  EXPECT_FALSE(command_in_limits(push, cp));
}

TEST(Identity, PeersForeignersOwnMessagesSuspectsAndAnnouncedRestarts) {
  PeerIdentity id(RunIdentity{42, 7});
  EXPECT_EQ(id.check(41, 9), PeerIdentity::Verdict::kForeign);
  EXPECT_EQ(id.check(42, 7), PeerIdentity::Verdict::kOwn);
  EXPECT_EQ(id.check(42, 9), PeerIdentity::Verdict::kPeer);  // the first peer epoch is learnt
  EXPECT_EQ(id.check(42, 9 ^ 0x100), PeerIdentity::Verdict::kSuspect);  // one flipped bit: no restart
  EXPECT_EQ(id.peer_epoch(), 9);
  EXPECT_EQ(id.check(42, 11, /*announces_start=*/true), PeerIdentity::Verdict::kRestarted);
  EXPECT_EQ(id.check(42, 11), PeerIdentity::Verdict::kPeer);
  EXPECT_EQ(id.check(42, 9), PeerIdentity::Verdict::kSuspect);  // the old one is gone
}

// A sample as the plant sends it: identity, encoded, sealed.
std::vector<std::uint8_t> sealed_sample(const SensorSample& s, std::int64_t run_id, std::int32_t epoch) {
  sensor_sample_t m{};
  to_lcm(s, m);
  m.run_id = run_id;
  m.epoch = epoch;
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  write_message_crc(b.data(), static_cast<int>(b.size()));
  return b;
}

TEST(LcmLinkInput, EachBadSampleIsRefusedAndCountedAsWhatItIs) {
  const std::vector<SensorSample> samples = paper_samples(5);
  static LcmBus bus;  // never opened: the handler only decodes and counts
  LcmLink link(bus, 1000.0, /*peer_timeout_s=*/0.5, RunIdentity{42, 7});
  auto feed = [&](std::vector<std::uint8_t> b) {
    LcmLink::on_sample(kChannelSample, b.data(), static_cast<std::uint32_t>(b.size()), &link);
  };
  feed(sealed_sample(samples[0], 42, 9));
  ASSERT_EQ(link.stats().last_tick, 0);
  ASSERT_EQ(link.stats().rejected_samples, 0);
  std::vector<std::uint8_t> corrupt = sealed_sample(samples[1], 42, 9);
  corrupt[40] ^= 0x10;  // a value bit: only the CRC sees it
  feed(corrupt);
  EXPECT_EQ(link.stats().crc_failures, 1);
  feed(sealed_sample(samples[1], 43, 9));  // another run
  EXPECT_EQ(link.stats().foreign_messages, 1);
  feed(sealed_sample(samples[1], 42, 10));  // an epoch that announces nothing (tick 1)
  EXPECT_EQ(link.stats().suspect_messages, 1);
  SensorSample ahead = samples[1];
  ahead.tick = 1 + 501;  // beyond 0.5 s of ticks after tick 0
  ahead.t_s = static_cast<double>(ahead.tick) / 1000.0;
  feed(sealed_sample(ahead, 42, 9));
  EXPECT_EQ(link.stats().future_samples, 1);
  EXPECT_EQ(link.stats().rejected_samples, 4);
  EXPECT_EQ(link.stats().last_tick, 0) << "nothing refused was taken";
  feed(sealed_sample(samples[1], 42, 9));
  EXPECT_EQ(link.stats().last_tick, 1);
  feed(sealed_sample(samples[0], 42, 11));  // a new epoch with tick 0: a restarted plant
  EXPECT_EQ(link.stats().peer_restarts, 1);
  EXPECT_EQ(link.stats().last_tick, 0) << "its ticks start again";
}

TEST(MessageFaults, ReproducibleAtTheirRatesAndPerStream) {
  MessageFaultConfig cfg;
  cfg.drop_rate = cfg.corrupt_rate = cfg.delay_rate = cfg.duplicate_rate = cfg.reorder_rate = 0.02;
  cfg.seed = 3;
  MessageFaults a(cfg, 1), b(cfg, 1), other(cfg, 2);
  int same = 0, same_other = 0;
  constexpr int kN = 100000;
  for (int i = 0; i < kN; ++i) {
    const MessageFate fa = a.next();
    same += fa == b.next();
    same_other += fa == other.next();
  }
  EXPECT_EQ(same, kN);
  EXPECT_LT(same_other, kN);
  for (int f = 1; f < kMessageFates; ++f)
    EXPECT_NEAR(static_cast<double>(a.counts()[f]) / kN, 0.02, 0.003) << to_string(static_cast<MessageFate>(f));
  cfg.drop_rate = 0.95;
  EXPECT_FALSE(check(cfg).empty());
  EXPECT_TRUE(check(MessageFaultConfig{}).empty());
}

}  // namespace
}  // namespace flexarm
