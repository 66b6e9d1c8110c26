// flexarm_cost: deterministic cost of the loop code, for callgrind. Runs N steps of the
// controller or N plant ticks between CALLGRIND_START/STOP_INSTRUMENTATION, so
//   valgrind --tool=callgrind --instr-atstart=no flexarm_cost WHAT N
// counts only the loop. Instruction counts are repeatable, unlike seconds.
//   WHAT: controller | plant | cycle (the flight cycle's step, core/cycle/flight_cycle.hpp: the
//   sample monitor, the mode manager, the controller step, the output check; docs/sil.md "Safety")
//   | plant_fmu | controller_fmu (the FMUs' SetFloat64 of their inputs + doStep of one control
//   period through the FMI 3.0 C interface, docs/fmi.md "Cost"; when the FMUs are built)

#include <valgrind/callgrind.h>

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <cstdlib>
#include <string>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/flight_cycle.hpp"
#ifdef FLEXARM_FMU_DIR
#include "fmu3_instance.hpp"
#endif

int main(int argc, char** argv) {
  const std::string modes[] = {"controller", "plant", "cycle", "plant_fmu", "controller_fmu"};
  if (argc != 3 || std::find(std::begin(modes), std::end(modes), std::string(argv[1])) == std::end(modes)) {
    std::fprintf(stderr, "usage: flexarm_cost controller|plant|cycle|plant_fmu|controller_fmu N\n");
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
  } else if (what == "plant_fmu" || what == "controller_fmu") {
#ifdef FLEXARM_FMU_DIR
    const std::string unit = what == "plant_fmu" ? "plant" : "controller";
    const std::string res = flexarm::bench::resources();
    flexarm::bench::Fmu3 f(unit, flexarm::bench::fmu_token(unit, res), res);
    if (!flexarm::bench::ready(f)) {
      std::fprintf(stderr, "flexarm_cost: the %s FMU did not instantiate\n", unit.c_str());
      return 1;
    }
    fmi3ValueReference vr[19];
    for (fmi3ValueReference i = 0; i < 19; ++i) vr[i] = (unit == "plant" ? 100 : 1) + i;
    bool ok = true;
    CALLGRIND_START_INSTRUMENTATION;
    for (long k = 0; k < n; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      if (unit == "plant") {
        const flexarm::PlantInput& u = inputs[i];
        const double v[6] = {u.tau_Nm(0), u.tau_Nm(1), u.tau_Nm(2), u.fm_N(0), u.fm_N(1), u.uj_N};
        f.set(f.c, vr, 6, v, 6);
      } else {
        f.set(f.c, vr, 19, &samples[i].base_pose[0], 19);
      }
      ok = ok && f.do_step(static_cast<double>(k) / 1000.0, 1e-3);
    }
    CALLGRIND_STOP_INSTRUMENTATION;
    if (!ok) {
      std::fprintf(stderr, "flexarm_cost: a doStep failed\n");
      return 1;
    }
#else
    std::fprintf(stderr, "flexarm_cost: built without the FMUs\n");
    return 2;
#endif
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
