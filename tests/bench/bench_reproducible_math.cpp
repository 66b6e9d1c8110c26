// The core's deterministic elementary functions (firmware/core/math) against libm, per call,
// on the controller step's own arguments: angles of a few radians, w t, and |e_dot| + eps with
// the terminal law's exponents 5/3 and -2/3.

#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstddef>

#include "core/math/reproducible_math.hpp"

namespace {

constexpr std::size_t kN = 1024;

// Deterministic arguments in [lo, hi) (a Weyl sequence: no <random> state to copy).
std::array<double, kN> arguments(double lo, double hi) {
  std::array<double, kN> a{};
  double u = 0.5;
  for (double& v : a) {
    u += 0.6180339887498949;
    u -= static_cast<double>(static_cast<long>(u));
    v = lo + (hi - lo) * u;
  }
  return a;
}

const std::array<double, kN> kAngles = arguments(-4.0, 4.0);
const std::array<double, kN> kRates = arguments(1e-4, 2.0);

template <double (*F)(double)>
void trig(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(F(kAngles[i]));
    i = (i + 1) % kN;
  }
}

double std_sin(double x) { return std::sin(x); }
double std_cos(double x) { return std::cos(x); }
BENCHMARK_TEMPLATE(trig, flexarm::reproducible::sin)->Name("BM_ReproducibleSin");
BENCHMARK_TEMPLATE(trig, std_sin)->Name("BM_StdSin");
BENCHMARK_TEMPLATE(trig, flexarm::reproducible::cos)->Name("BM_ReproducibleCos");
BENCHMARK_TEMPLATE(trig, std_cos)->Name("BM_StdCos");

void BM_ReproducibleSinCos(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) {
    const flexarm::reproducible::SinCos sc = flexarm::reproducible::sincos(kAngles[i]);
    benchmark::DoNotOptimize(sc.s);
    benchmark::DoNotOptimize(sc.c);
    i = (i + 1) % kN;
  }
}
BENCHMARK(BM_ReproducibleSinCos);

void BM_StdSinAndCos(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(std::sin(kAngles[i]));
    benchmark::DoNotOptimize(std::cos(kAngles[i]));
    i = (i + 1) % kN;
  }
}
BENCHMARK(BM_StdSinAndCos);

template <double (*F)(double, double)>
void power(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(F(kRates[i], (i & 1) != 0 ? 5.0 / 3.0 : 1.0 - 5.0 / 3.0));
    i = (i + 1) % kN;
  }
}

double std_pow(double x, double r) { return std::pow(x, r); }
BENCHMARK_TEMPLATE(power, flexarm::reproducible::pow_pos)->Name("BM_ReproduciblePow");
BENCHMARK_TEMPLATE(power, std_pow)->Name("BM_StdPow");

}  // namespace
