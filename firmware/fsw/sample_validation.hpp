#pragma once
// Acceptance checks of an incoming sensor sample, before the controller sees it.

#include <cmath>
#include <cstdint>

#include "core/interfaces.hpp"
#include "core/sample_channels.hpp"

namespace flexarm {

enum class SampleVerdict {
  kAccept,
  kNonFinite,  // NaN or Inf in any field
  kStale,      // tick older than or equal to the last accepted one (duplicate or reordered)
  kBadTime,    // t_s disagrees with tick / rate
  kFuture,     // tick further ahead than the peer could have run unheard (a foreign or corrupt sender)
};

inline bool all_finite(const SensorSample& s) {
  bool ok = std::isfinite(s.t_s);
  for_each_sample_field(s, [&ok](SampleField, const double* values, int length) {
    for (int i = 0; i < length; ++i) ok = ok && std::isfinite(values[i]);
  });
  return ok;
}

// The transport's checks: the sample is the next one in sequence. last_tick: the last accepted
// tick (-1 before the first); max_gap: the most ticks the peer may run unheard. Its values are
// the sample monitor's (sample_monitor.hpp).
inline SampleVerdict check_sequence(const SensorSample& s, std::int64_t last_tick, double rate_hz,
                                    std::int64_t max_gap = INT64_MAX / 2) {
  if (s.tick <= last_tick) return SampleVerdict::kStale;
  if (last_tick >= 0 && s.tick > last_tick + max_gap) return SampleVerdict::kFuture;  // the first may be any
  if (!(std::abs(s.t_s - static_cast<double>(s.tick) / rate_hz) <= 1e-6 / rate_hz)) return SampleVerdict::kBadTime;
  return SampleVerdict::kAccept;
}

// Sequence and finiteness together (the CAN codec's round-trip tests).
inline SampleVerdict validate_sample(const SensorSample& s, std::int64_t last_tick, double rate_hz) {
  if (!all_finite(s)) return SampleVerdict::kNonFinite;
  return check_sequence(s, last_tick, rate_hz);
}

}  // namespace flexarm
