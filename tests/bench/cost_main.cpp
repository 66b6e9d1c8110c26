// flexarm_cost: deterministic cost of the loop code, for callgrind. Runs N steps of the
// controller or N plant ticks between CALLGRIND_START/STOP_INSTRUMENTATION, so
//   valgrind --tool=callgrind --instr-atstart=no flexarm_cost WHAT N
// counts only the loop. Instruction counts are repeatable, unlike seconds.
//   WHAT: controller | plant | checks (the flight software's checks of one cycle around the
//   step: the sample monitor, the mode manager, the output check; docs/sil.md "Safety")

#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/command_check.hpp"
#include "core/cycle/mode_manager.hpp"
#include "core/cycle/sample_monitor.hpp"

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "controller" && std::string(argv[1]) != "plant" &&
                    std::string(argv[1]) != "checks")) {
    std::fprintf(stderr, "usage: flexarm_cost controller|plant|checks N\n");
    return 2;
  }
  const std::string what = argv[1];
  const long n = std::strtol(argv[2], nullptr, 10);
  if (n <= 0 || n > 10000000) {
    std::fprintf(stderr, "flexarm_cost: N must be in 1..1e7\n");
    return 2;
  }
  flexarm::PlantConfig pc;
  flexarm::ControllerParams cp;
  flexarm::ConfigErrors errors;
  if (!flexarm::load_plant_config("", pc, errors) || !flexarm::load_controller_config("", cp, errors)) {
    std::fprintf(stderr, "flexarm_cost: %s", errors.joined().c_str());
    return 2;
  }
  flexarm::ClosedLoop loop(pc, cp, flexarm::compiled_avsc_gain());
  std::vector<flexarm::SensorSample> samples;
  std::vector<flexarm::PlantInput> inputs;
  std::vector<flexarm::PlantState> states;
  std::vector<flexarm::ActuatorCommand> commands;
  for (long k = 0; k < n; ++k) {  // record the trajectory first (not counted)
    loop.step();
    samples.push_back(loop.sample());
    states.push_back(loop.state_at_sample());
    flexarm::PlantInput in;
    const flexarm::ActuatorCommand& c = loop.command();
    in.tau_Nm = flexarm::Vec3(c.tau_Nm[0], c.tau_Nm[1], c.tau_Nm[2]);
    in.fm_N = flexarm::Vec2(c.fm_N[0], c.fm_N[1]);
    in.uj_N = c.uj_N;
    inputs.push_back(in);
    commands.push_back(c);
  }
  const flexarm::CompositeController ctrl(cp, flexarm::compiled_avsc_gain());
  flexarm::ControllerState cs;
  flexarm::ActuatorCommand cmd;
  flexarm::ControllerTelemetry tm;
  double sink = 0.0;
  if (what == "controller") {
    CALLGRIND_START_INSTRUMENTATION;
    for (long k = 0; k < n; ++k) {
      ctrl.step(cs, samples[static_cast<size_t>(k)], cmd, tm);
      sink += cmd.tau_Nm[0];
    }
    CALLGRIND_STOP_INSTRUMENTATION;
  } else if (what == "checks") {
    const flexarm::SafetyPolicy safety;
    flexarm::SampleMonitor monitor(safety, cp.scenario.rate_hz);
    flexarm::ModeManager modes(safety.hold_ticks, safety.recover_ticks);
    CALLGRIND_START_INSTRUMENTATION;
    for (long k = 0; k < n; ++k) {
      const flexarm::MonitorVerdict v = monitor.check(samples[static_cast<size_t>(k)]);
      const flexarm::Mode m = modes.update(k, flexarm::DataAge{true, k, false}, v.good(), !v.good());
      sink += flexarm::command_in_limits(commands[static_cast<size_t>(k)], cp) ? static_cast<double>(m) : 1.0;
    }
    CALLGRIND_STOP_INSTRUMENTATION;
  } else {
    CALLGRIND_START_INSTRUMENTATION;
    for (long k = 0; k < n; ++k) {
      flexarm::PlantState s = states[static_cast<size_t>(k)];
      loop.plant().step(s, inputs[static_cast<size_t>(k)], k);
      sink += s.q(0);
    }
    CALLGRIND_STOP_INSTRUMENTATION;
  }
  std::printf("%s %ld steps done (checksum %.6g)\n", what.c_str(), n, sink);
  return 0;
}
