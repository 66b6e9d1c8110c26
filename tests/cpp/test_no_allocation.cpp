// The real-time paths allocate nothing after init: counted, not read from the code.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "support/malloc_counter.hpp"
#include "closed_loop.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "config/controller_config.hpp"
#include "plant_config.hpp"
#include "sim_run.hpp"

namespace flexarm {
namespace {

using testing::MallocCounter;

TEST(NoAllocation, CounterSeesAllocations) { EXPECT_TRUE(testing::malloc_counter_works()); }

TEST(NoAllocation, PlantStepAndSensorsInSteadyState) {
  PlantConfig cfg;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", cfg, errors)) << errors.joined();
  cfg.sensors.joint_angle_noise = 1e-6;  // exercise the noise path too
  cfg.sensors.modal_quantum_m = 1e-7;
  const Plant plant(cfg.params);
  SensorModel sensors(cfg.sensors);
  PlantState s;
  std::string err;
  ASSERT_TRUE(make_initial_state(cfg, s, err));
  SensorSample sample;
  PlantInput in;
  in.uj_N = 12.0;
  for (int k = 0; k < 10; ++k) plant.step(s, in, k);  // warm up
  MallocCounter counter;
  for (int k = 10; k < 10010; ++k) {
    in.tau_Nm(0) = 0.1 * std::sin(0.01 * k);
    plant.step(s, in, k);
    sensors.measure(plant, s, k, cfg.scenario.tick_time(k), sample);
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_TRUE(s.q.allFinite());
}

}  // namespace
}  // namespace flexarm

namespace flexarm {
namespace {

TEST(NoAllocation, ControllerStepAndClosedLoopInSteadyState) {
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  ASSERT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  for (TrackingLaw law : {TrackingLaw::kNtsmc, TrackingLaw::kSmc}) {
    cp.law = law;
    ClosedLoop loop(pc, cp, compiled_avsc_gain());
    ASSERT_TRUE(loop.ok());
    for (int k = 0; k < 100; ++k) loop.step();  // init and warm-up may allocate
    MallocCounter counter;
    for (int k = 0; k < 10000; ++k) loop.step();  // controller step + plant tick + sensors
    EXPECT_EQ(counter.allocations(), 0u);
    EXPECT_EQ(counter.frees(), 0u);
    EXPECT_EQ(loop.tick(), 10100);
  }
}

// The flight cycle through every mode: implausible samples (hold, safe, a recovery), ticks
// without data, a restarted peer (forgotten: the monitor rebuilt in place).
TEST(NoAllocation, FlightCycleThroughEveryMode) {
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  ASSERT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  std::vector<SensorSample> samples;
  for (int k = 0; k < 3000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  FlightCycle cycle(cp, compiled_avsc_gain(), SafetyPolicy{});
  CycleInput in;
  for (int k = 0; k < 100; ++k) {  // warm-up
    in.tick = k;
    in.sample = samples[static_cast<std::size_t>(k)];
    in.age = DataAge{true, k, false};
    cycle.step(in);
  }
  MallocCounter counter;
  for (int k = 100; k < 3000; ++k) {
    in.tick = k;
    in.sample = samples[static_cast<std::size_t>(k)];
    in.age = DataAge{true, k, false};
    in.data = k % 500 < 40 ? CycleInput::Data::kNoData : CycleInput::Data::kSample;
    if (k % 700 < 30) in.sample.joint_rate[0] = 1e9;  // out of range
    in.peer_restarted = k == 2500;
    cycle.step(in);
  }
  cycle.restart(3000);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_GT(cycle.mode_stats().safe_entries, 3);
  EXPECT_GT(cycle.mode_stats().recoveries, 3);
}

// A maneuver of every segment kind (docs/model.md §9): the closed loop flies hold, min_jerk,
// line and sinusoid, crossing each boundary, with no allocation; the desired pose comes from
// the segment table, evaluated from the tick's time alone.
TEST(NoAllocation, ClosedLoopFliesAManeuverOfEverySegmentKind) {
  SimRequest r;
  r.config_text = R"([scenario]
name = "all_kinds"
[[scenario.segment]]
kind = "hold"
duration_s = 0.3
[[scenario.segment]]
kind = "min_jerk"
to = [2.4, 3.8, 0.2]
duration_s = 1.5
[[scenario.segment]]
kind = "line"
to = [2.4, 3.6, 0.2]
duration_s = 1.0
blend_s = 0.4
[[scenario.segment]]
kind = "sinusoid"
center = [2.35, 3.6, 0.15]
amplitude = [0.05, 0.05, 0.05]
omega_rad_s = 2.0
duration_s = 60.0
)";
  SimSetup setup;
  ASSERT_EQ(configure_sim(r, setup), "");
  ASSERT_EQ(setup.ctrl.scenario.maneuver.count, 4);
  ClosedLoop loop(setup.plant, setup.ctrl, setup.gain.gain, setup.safety);
  ASSERT_TRUE(loop.ok());
  for (int k = 0; k < 100; ++k) loop.step();  // init and warm-up may allocate
  MallocCounter counter;
  for (int k = 100; k < 4500; ++k) loop.step();  // through t = 0.3, 1.8 and 2.8 s, into the sinusoid
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_EQ(loop.tick(), 4500);
  EXPECT_EQ(loop.cycle().mode_stats().safe_entries, 0);
}

// The run of flexarm_sim and flexarm_native (sim_run.hpp): the loop with its per-tick messages
// into the payload buffers, reserved once before it, allocates nothing; the reservation is exact.
TEST(NoAllocation, SimLoopIntoReservedPayloads) {
  SimSetup setup;
  ASSERT_EQ(configure_sim(SimRequest{}, setup), "");
  ClosedLoop loop(setup.plant, setup.ctrl, setup.gain.gain, setup.safety);
  ASSERT_TRUE(loop.ok());
  for (int k = 0; k < 100; ++k) loop.step();  // init and warm-up may allocate
  const long long n_ticks = 2005;
  PayloadBuffers out;
  out.reserve(n_ticks);
  ProgressReport quiet("sim", n_ticks, setup.plant.scenario.rate_hz, -1, true);
  MallocCounter counter;
  const SimStop stop = run_sim_loop(loop, setup.ctrl, setup.plant.scenario, n_ticks, quiet, out);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_EQ(stop.code, kExitOk) << stop.why;
  EXPECT_EQ(out.error(), "");
  // Every channel fills its reservation exactly, but the mode events', which is their bound (two a
  // tick) and empty in a nominal run.
  for (std::size_t i = 0; i < PayloadBuffers::kChannels.size(); ++i) {
    if (std::string(PayloadBuffers::kChannels[i]) == kChannelMode)
      EXPECT_EQ(out.payloads(i).size(), 0u) << "a nominal run changed mode";
    else
      EXPECT_EQ(out.payloads(i).size(), out.payloads(i).capacity()) << PayloadBuffers::kChannels[i];
  }
}

}  // namespace
}  // namespace flexarm
