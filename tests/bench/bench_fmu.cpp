// The FMUs' doStep of one control period through their FMI 3.0 C interface (dlopen of the build
// tree's shared libraries, as an importer calls them), beside BM_PlantTick and BM_FlightCycle:
// the plant FMU's SetFloat64 of its 6 inputs + doStep, the controller FMU's SetFloat64 of the
// 19 sample channels + doStep (docs/fmi.md "Cost").

#include <benchmark/benchmark.h>

#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "fmu3_instance.hpp"

namespace {

using flexarm::bench::Fmu3;
using flexarm::bench::resources;
using flexarm::bench::token;

void BM_PlantFmuDoStep(benchmark::State& state) {
  const std::string res = resources();
  Fmu3 f("plant", token<flexarm::fmu::PlantUnit>(res), res);
  if (f.c == nullptr || !f.init()) {
    state.SkipWithError("the plant FMU (build/release/fmu/fmi3) did not instantiate");
    return;
  }
  const fmi3ValueReference vr[6] = {100, 101, 102, 103, 104, 105};
  const double u[6] = {0, 0, 0, 0, 0, 12.5};
  std::int64_t k = 0;
  for (auto _ : state) {
    f.set(f.c, vr, 6, u, 6);
    if (!f.do_step(static_cast<double>(k) / 1000.0, 1e-3)) state.SkipWithError("doStep");
    ++k;
  }
}
BENCHMARK(BM_PlantFmuDoStep)->Unit(benchmark::kMicrosecond);

void BM_ControllerFmuDoStep(benchmark::State& state) {
  flexarm::PlantConfig pc;
  flexarm::ControllerParams cp;
  flexarm::ConfigErrors errors;
  if (!flexarm::load_plant_config("", pc, errors) || !flexarm::load_controller_config("", cp, errors)) {
    state.SkipWithError("config");
    return;
  }
  flexarm::ClosedLoop loop(pc, cp, flexarm::compiled_avsc_gain());
  std::vector<flexarm::SensorSample> samples;
  for (int k = 0; k < 2000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  const std::string res = resources();
  Fmu3 f("controller", token<flexarm::fmu::ControllerUnit>(res), res);
  if (f.c == nullptr || !f.init()) {
    state.SkipWithError("the controller FMU (build/release/fmu/fmi3) did not instantiate");
    return;
  }
  fmi3ValueReference vr[19];
  for (fmi3ValueReference i = 0; i < 19; ++i) vr[i] = 1 + i;
  std::size_t i = 0;
  for (auto _ : state) {
    if (i == samples.size()) {  // a new pass from tick 0, as BM_FlightCycle's
      state.PauseTiming();
      f.reset(f.c);
      f.init();
      i = 0;
      state.ResumeTiming();
    }
    f.set(f.c, vr, 19, &samples[i].base_pose[0], 19);  // the sample's 19 channels are contiguous
    if (!f.do_step(static_cast<double>(i) / 1000.0, 1e-3)) state.SkipWithError("doStep");
    ++i;
  }
}
BENCHMARK(BM_ControllerFmuDoStep)->Unit(benchmark::kMicrosecond);

}  // namespace
