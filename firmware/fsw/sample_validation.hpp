#pragma once
// Acceptance checks of an incoming sensor sample, before the controller sees it.

#include <cmath>
#include <cstdint>

#include "core/interfaces.hpp"

namespace flexarm {

enum class SampleVerdict {
  kAccept,
  kNonFinite,  // NaN or Inf in any field
  kStale,      // tick older than or equal to the last accepted one (duplicate or reordered)
  kBadTime,    // t_s disagrees with tick / rate
};

inline bool all_finite(const SensorSample& s) {
  bool ok = std::isfinite(s.t_s) && std::isfinite(s.grip_force_N) && std::isfinite(s.hook_pos_m) &&
            std::isfinite(s.hook_rate_mps);
  for (int i = 0; i < 3; ++i)
    ok = ok && std::isfinite(s.base_pose[i]) && std::isfinite(s.base_rate[i]) && std::isfinite(s.joint_angle[i]) &&
         std::isfinite(s.joint_rate[i]);
  for (int i = 0; i < 2; ++i) ok = ok && std::isfinite(s.modal_coord[i]) && std::isfinite(s.modal_rate[i]);
  return ok;
}

// last_tick: the last accepted tick (-1 before the first).
inline SampleVerdict validate_sample(const SensorSample& s, std::int64_t last_tick, double rate_hz) {
  if (!all_finite(s)) return SampleVerdict::kNonFinite;
  if (s.tick <= last_tick) return SampleVerdict::kStale;
  if (std::abs(s.t_s - static_cast<double>(s.tick) / rate_hz) > 1e-6 / rate_hz) return SampleVerdict::kBadTime;
  return SampleVerdict::kAccept;
}

}  // namespace flexarm
