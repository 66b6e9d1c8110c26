// One controller step (onboard model + laws + AVSC + grasp loop) and one in-process
// closed-loop tick (sensors + controller + plant), on the paper scenario's trajectory.

#include <benchmark/benchmark.h>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/flight_cycle.hpp"

namespace {

struct Setup {
  flexarm::PlantConfig pc;
  flexarm::ControllerParams cp;
  bool ok = false;
  Setup() {
    flexarm::ConfigErrors errors;
    ok = flexarm::load_plant_config("", pc, errors) && flexarm::load_controller_config("", cp, errors);
  }
};

// Samples recorded from the closed loop, replayed into the controller step.
void BM_ControllerStep(benchmark::State& state) {
  Setup s;
  if (!s.ok) {
    state.SkipWithError("config");
    return;
  }
  flexarm::ClosedLoop loop(s.pc, s.cp, flexarm::compiled_avsc_gain());
  std::vector<flexarm::SensorSample> samples;
  for (int k = 0; k < 2000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  const flexarm::CompositeController ctrl(s.cp, flexarm::compiled_avsc_gain());
  flexarm::ControllerState cs;
  flexarm::ActuatorCommand cmd;
  flexarm::ControllerTelemetry tm;
  size_t i = 0;
  for (auto _ : state) {
    ctrl.step(cs, samples[i], cmd, tm);
    benchmark::DoNotOptimize(cmd.tau_Nm);
    i = (i + 1) % samples.size();
  }
}
BENCHMARK(BM_ControllerStep)->Unit(benchmark::kMicrosecond);

// The flight cycle (core/cycle/flight_cycle.hpp: the sample monitor, the mode manager, the
// controller step, the output check) on the same samples: the step plus the safety layer.
void BM_FlightCycle(benchmark::State& state) {
  Setup s;
  if (!s.ok) {
    state.SkipWithError("config");
    return;
  }
  flexarm::ClosedLoop loop(s.pc, s.cp, flexarm::compiled_avsc_gain());
  std::vector<flexarm::SensorSample> samples;
  for (int k = 0; k < 2000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  flexarm::FlightCycle cycle(s.cp, flexarm::compiled_avsc_gain(), flexarm::SafetyPolicy{});
  flexarm::CycleInput in;
  std::size_t i = 0;
  for (auto _ : state) {
    if (i == 0) cycle = flexarm::FlightCycle(s.cp, flexarm::compiled_avsc_gain(), flexarm::SafetyPolicy{});  // a new pass
    in.tick = static_cast<std::int64_t>(i);
    in.sample = samples[i];
    in.age = flexarm::DataAge{true, in.tick, false};
    benchmark::DoNotOptimize(cycle.step(in).command.tau_Nm[0]);
    i = (i + 1) % samples.size();
  }
}
BENCHMARK(BM_FlightCycle)->Unit(benchmark::kMicrosecond);

void BM_InProcessTick(benchmark::State& state) {
  Setup s;
  if (!s.ok) {
    state.SkipWithError("config");
    return;
  }
  flexarm::ClosedLoop loop(s.pc, s.cp, flexarm::compiled_avsc_gain());
  for (auto _ : state) {
    loop.step();
    benchmark::DoNotOptimize(loop.command().tau_Nm);
    if (loop.tick() >= 20000) {  // stay on the scenario's trajectory
      state.PauseTiming();
      loop = flexarm::ClosedLoop(s.pc, s.cp, flexarm::compiled_avsc_gain());
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_InProcessTick)->Unit(benchmark::kMicrosecond);

}  // namespace
