// The flight software's cycle as one component (firmware/core/cycle/flight_cycle.hpp), on its
// own, with no link: on good samples it is the composite controller's step bit for bit; a bad
// sample is held, then safe, then a ramped recovery; a tick without data commands nothing; a
// restarted peer is forgotten (two events in one tick when its first sample comes with it);
// a process booted safe keeps the payload's squeeze.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "support/paper_samples.hpp"
#include "plant_config.hpp"

namespace flexarm {
namespace {

using test_support::sample_input;

struct Scenario {
  ControllerParams cp;
  std::vector<SensorSample> samples;
};

// Samples of the paper scenario's closed loop (the plant driven by the cycle itself).
Scenario paper(int n) {
  Scenario s;
  s.samples = test_support::paper_samples(n, s.cp);
  return s;
}

bool same_bits(const ActuatorCommand& a, const ActuatorCommand& b) {
  return std::memcmp(a.tau_Nm, b.tau_Nm, sizeof a.tau_Nm) == 0 && std::memcmp(a.fm_N, b.fm_N, sizeof a.fm_N) == 0 &&
         std::memcmp(&a.uj_N, &b.uj_N, sizeof a.uj_N) == 0 && a.tick == b.tick && a.mode == b.mode;
}

TEST(FlightCycle, OnGoodSamplesItIsTheControllerStepBitForBit) {
  const Scenario sc = paper(3000);
  FlightCycle cycle(sc.cp, compiled_avsc_gain(), SafetyPolicy{});
  CompositeController ctrl(sc.cp, compiled_avsc_gain());
  ControllerState st;
  ActuatorCommand direct;
  ControllerTelemetry tm;
  for (const SensorSample& s : sc.samples) {
    const CycleOutput& out = cycle.step(sample_input(s));
    ctrl.step(st, s, direct, tm);
    ASSERT_TRUE(out.command_out && out.controller_ran && out.mode == Mode::kNormal) << s.tick;
    ASSERT_EQ(out.event_count, 0) << s.tick;
    ASSERT_TRUE(same_bits(out.command, direct)) << "tick " << s.tick;
  }
  EXPECT_EQ(cycle.mode_stats().mode_changes, 0);
  EXPECT_EQ(cycle.monitor_stats().checked, 3000);
}

TEST(FlightCycle, ABadSampleIsHeldThenSafeThenRecoveredWithARamp) {
  const Scenario sc = paper(1500);
  SafetyPolicy policy;  // hold 10, recover 10
  FlightCycle cycle(sc.cp, compiled_avsc_gain(), policy);
  std::vector<Mode> modes;
  std::vector<ModeEvent> events;
  for (SensorSample s : sc.samples) {
    if (s.tick >= 800 && s.tick < 850) s.joint_rate[1] = std::numeric_limits<double>::quiet_NaN();
    const CycleOutput& out = cycle.step(sample_input(s));
    ASSERT_TRUE(out.command_out);
    ASSERT_TRUE(std::isfinite(out.command.tau_Nm[0]) && std::isfinite(out.command.uj_N)) << s.tick;
    if (out.mode == Mode::kSafe) {
      EXPECT_FALSE(out.controller_ran) << s.tick;
      EXPECT_EQ(out.command.mode, ActuatorMode::kSafe);
      EXPECT_EQ(out.command.tau_Nm[0], 0.0);
      EXPECT_GT(out.command.uj_N, 5.0) << "the safe state keeps the squeeze";
    }
    if (s.tick >= 800 && s.tick < 850) {
      EXPECT_EQ(out.verdict.what, Plausibility::kNonFinite);
    }
    modes.push_back(out.mode);
    for (int i = 0; i < out.event_count; ++i) events.push_back(out.events[i]);
  }
  for (int k = 800; k < 810; ++k) EXPECT_EQ(modes[k], Mode::kHold) << k;
  for (int k = 810; k < 850; ++k) EXPECT_EQ(modes[k], Mode::kSafe) << k;
  for (int k = 850; k < 859; ++k) EXPECT_EQ(modes[k], Mode::kRecovering) << k;
  EXPECT_EQ(modes[859], Mode::kNormal);
  ASSERT_EQ(events.size(), 4u);  // hold, safe, recovering, normal
  EXPECT_EQ(events[0].change.cause, ModeCause::kImplausible);
  EXPECT_EQ(events[0].verdict.what, Plausibility::kNonFinite);
  EXPECT_EQ(events[0].change.tick, 800);
  EXPECT_EQ(events[1].change.to, Mode::kSafe);
  EXPECT_EQ(events[3].change.to, Mode::kNormal);
  EXPECT_EQ(cycle.mode_stats().held_ticks, 10);
  EXPECT_EQ(cycle.mode_stats().safe_ticks, 40);
  EXPECT_EQ(cycle.mode_stats().recoveries, 1);
  EXPECT_EQ(cycle.monitor_stats().non_finite, 50);
}

TEST(FlightCycle, ATickWithoutDataCommandsNothingAndTheModeFollowsTheAge) {
  const Scenario sc = paper(100);
  FlightCycle cycle(sc.cp, compiled_avsc_gain(), SafetyPolicy{});
  for (int k = 0; k < 50; ++k) cycle.step(sample_input(sc.samples[static_cast<std::size_t>(k)]));
  CycleInput none;
  none.data = CycleInput::Data::kNoData;
  for (std::int64_t k = 50; k < 70; ++k) {
    none.tick = k;
    const CycleOutput& out = cycle.step(none);
    EXPECT_FALSE(out.command_out) << k;
    EXPECT_FALSE(out.controller_ran) << k;
    EXPECT_EQ(out.mode, k - 49 <= 10 ? Mode::kHold : Mode::kSafe) << k;
  }
}

TEST(FlightCycle, ARestartedPeerIsForgottenAndItsFirstTickHasBothEvents) {
  const Scenario sc = paper(400);
  FlightCycle cycle(sc.cp, compiled_avsc_gain(), SafetyPolicy{});
  for (int k = 0; k < 300; ++k) cycle.step(sample_input(sc.samples[static_cast<std::size_t>(k)]));
  // Over LCM the restarted plant's tick 0 comes with its restart: safe (peer_restart), then
  // recovering on the same tick, from its sample.
  CycleInput first = sample_input(sc.samples[0]);
  first.peer_restarted = true;
  const CycleOutput& out = cycle.step(first);
  ASSERT_EQ(out.event_count, 2);
  EXPECT_EQ(out.events[0].change.cause, ModeCause::kPeerRestart);
  EXPECT_EQ(out.events[0].change.to, Mode::kSafe);
  EXPECT_EQ(out.events[1].change.to, Mode::kRecovering);
  EXPECT_EQ(out.events[0].change.tick, 0);
  // The monitor forgot the old peer: tick 0 after tick 299 is no jump.
  EXPECT_TRUE(out.verdict.good());
  for (int k = 1; k < 20; ++k) cycle.step(sample_input(sc.samples[static_cast<std::size_t>(k)]));
  EXPECT_EQ(cycle.mode(), Mode::kNormal);
  // Over CAN the restart comes with no data (the restarted run's START): safe, nothing out.
  const CycleOutput& r = cycle.restart(0);
  EXPECT_FALSE(r.command_out);
  ASSERT_EQ(r.event_count, 1);
  EXPECT_EQ(r.events[0].change.from, Mode::kNormal);
  EXPECT_EQ(r.events[0].change.cause, ModeCause::kPeerRestart);
}

TEST(FlightCycle, BootedSafeItKeepsTheDesiredSqueezeUntilItRecovers) {
  const Scenario sc = paper(50);
  FlightCycle cycle(sc.cp, compiled_avsc_gain(), SafetyPolicy{});
  cycle.boot_safe();
  ASSERT_EQ(cycle.mode(), Mode::kSafe);
  CycleInput none;
  none.data = CycleInput::Data::kNoData;
  none.tick = 1000;
  cycle.step(none);
  // A held tick with no good data yet: safe, with the grasp loop's squeeze of zero integral.
  CycleInput held = sample_input(sc.samples[0]);
  held.data = CycleInput::Data::kHeld;
  held.tick = 1001;
  const CycleOutput& out = cycle.step(held);
  EXPECT_EQ(out.mode, Mode::kSafe);
  EXPECT_EQ(out.command.uj_N, sc.cp.grasp.force_desired_N);
}

TEST(FlightCycle, SameInputsGiveTheSameBits) {
  const Scenario sc = paper(1200);
  FlightCycle a(sc.cp, compiled_avsc_gain(), SafetyPolicy{}), b(sc.cp, compiled_avsc_gain(), SafetyPolicy{});
  for (SensorSample s : sc.samples) {
    if (s.tick % 97 == 5) s.modal_coord[0] = 1.0;  // out of range now and then: hold paths too
    const ActuatorCommand ca = a.step(sample_input(s)).command;
    const ActuatorCommand cb = b.step(sample_input(s)).command;
    ASSERT_TRUE(same_bits(ca, cb)) << s.tick;
  }
  EXPECT_GT(a.mode_stats().held_ticks, 0);
}

}  // namespace
}  // namespace flexarm
