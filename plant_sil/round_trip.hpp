#pragma once
// The round-trip times a SIL plant keeps for its percentiles (lockstep: its answer out to the
// command back). Preallocated for the first kMaxRttSamples ticks (2.3 h at 1 kHz, 64 MiB) so a
// long run's memory stays bounded and the loop never allocates; later ticks are not kept.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace flexarm {

inline constexpr std::size_t kMaxRttSamples = std::size_t{1} << 23;

inline void reserve_round_trips(std::vector<double>& v, std::size_t ticks) { v.reserve(std::min(ticks, kMaxRttSamples)); }

inline void keep_round_trip(std::vector<double>& v, double us) {
  if (v.size() < v.capacity()) v.push_back(us);
}

}  // namespace flexarm
