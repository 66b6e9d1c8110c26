// flexarm_cost: deterministic cost of the loop code, for callgrind. Runs N steps of the
// controller or N plant ticks between CALLGRIND_START/STOP_INSTRUMENTATION, so
//   valgrind --tool=callgrind --instr-atstart=no flexarm_cost WHAT N
// counts only the loop. Instruction counts are repeatable, unlike seconds.
//   WHAT: controller | plant | cycle (the flight cycle's step, core/cycle/flight_cycle.hpp: the
//   sample monitor, the mode manager, the controller step, the output check; docs/sil.md "Safety")

#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/flight_cycle.hpp"

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "controller" && std::string(argv[1]) != "plant" &&
                    std::string(argv[1]) != "cycle")) {
    std::fprintf(stderr, "usage: flexarm_cost controller|plant|cycle N\n");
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
  } else if (what == "cycle") {
    flexarm::FlightCycle cycle(cp, flexarm::compiled_avsc_gain(), flexarm::SafetyPolicy{});
    flexarm::CycleInput in;
    CALLGRIND_START_INSTRUMENTATION;
    for (long k = 0; k < n; ++k) {
      in.tick = k;
      in.sample = samples[static_cast<size_t>(k)];
      in.age = flexarm::DataAge{true, k, false};
      sink += cycle.step(in).command.tau_Nm[0];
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
