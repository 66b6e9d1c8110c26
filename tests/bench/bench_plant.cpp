// One plant tick: 2 RK4 substeps (8 evaluations of M, h and a 9x9 LDL^T solve).

#include <benchmark/benchmark.h>

#include "plant_config.hpp"

namespace {

void BM_PlantTick(benchmark::State& state) {
  flexarm::PlantConfig cfg;
  flexarm::ConfigErrors errors;
  if (!flexarm::load_plant_config("", cfg, errors)) {
    state.SkipWithError("config");
    return;
  }
  const flexarm::Plant plant(cfg.params);
  flexarm::PlantState s;
  std::string err;
  flexarm::make_initial_state(cfg, s, err);
  flexarm::PlantInput in;
  in.uj_N = 12.5;
  std::int64_t k = 0;
  for (auto _ : state) {
    plant.step(s, in, k++);
    benchmark::DoNotOptimize(s.q.data());
  }
}
BENCHMARK(BM_PlantTick)->Unit(benchmark::kMicrosecond);

}  // namespace
