// One controller step (onboard model + laws + AVSC + grasp loop) and one in-process
// closed-loop tick (sensors + controller + plant), on the paper scenario's trajectory.

#include <benchmark/benchmark.h>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/command_check.hpp"
#include "core/cycle/mode_manager.hpp"
#include "core/cycle/sample_monitor.hpp"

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

// The flight software's checks of one cycle around the step (docs/sil.md "Safety"): the
// sample monitor, the mode manager and the output check, on the same samples.
void BM_SafetyChecks(benchmark::State& state) {
  Setup s;
  if (!s.ok) {
    state.SkipWithError("config");
    return;
  }
  flexarm::ClosedLoop loop(s.pc, s.cp, flexarm::compiled_avsc_gain());
  std::vector<flexarm::SensorSample> samples;
  std::vector<flexarm::ActuatorCommand> commands;
  for (int k = 0; k < 2000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
    commands.push_back(loop.command());
  }
  const flexarm::SafetyPolicy safety;
  flexarm::SampleMonitor monitor(safety, s.cp.scenario.rate_hz);
  flexarm::ModeManager modes(safety.hold_ticks, safety.recover_ticks);
  std::int64_t k = 0;
  for (auto _ : state) {
    const std::size_t i = static_cast<std::size_t>(k % 2000);
    if (i == 0) monitor = flexarm::SampleMonitor(safety, s.cp.scenario.rate_hz);  // a new pass: no jump
    flexarm::SensorSample in = samples[i];
    in.tick = k;
    const flexarm::MonitorVerdict v = monitor.check(in);
    benchmark::DoNotOptimize(modes.update(k, flexarm::DataAge{true, k, false}, v.good(), !v.good()));
    benchmark::DoNotOptimize(flexarm::command_in_limits(commands[i], s.cp));
    ++k;
  }
}
BENCHMARK(BM_SafetyChecks)->Unit(benchmark::kMicrosecond);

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
