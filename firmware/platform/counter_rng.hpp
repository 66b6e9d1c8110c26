#pragma once
// A counter-based generator (SplitMix64's finalizer): draw n of a stream is mix64 of a key made
// of (seed, stream, n), so it depends on nothing that came before: a fault or a noise sample
// is reproducible alone, whatever else happened in the run. Freestanding, no state.

#include <cstdint>

namespace flexarm {

constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// [0, 1) from the top 53 bits: a rate of 1 always fires, a rate of 0 never.
constexpr double unit_interval(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace flexarm
