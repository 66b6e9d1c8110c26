#include "core/control/sliding_mode_laws.hpp"

#include <cmath>

namespace flexarm {

SlidingModeOutput smc_law(const TrackingError& te, const SmcParams& p, const SwitchingParams& sw) {
  SlidingModeOutput o;
  o.s = te.e_dot + p.K1.cwiseProduct(te.e);
  o.u1 = -te.f1_hat + te.xdd_des - p.K1.cwiseProduct(te.e_dot) + switching_term(sw, o.s);
  return o;
}

SlidingModeOutput ntsmc_law(const TrackingError& te, const NtsmcParams& p, const SwitchingParams& sw) {
  SlidingModeOutput o;
  const double r = static_cast<double>(p.p) / p.q;  // 5/3
  Eigen::Vector3d F2;
  for (int i = 0; i < 3; ++i) {
    const double ed = te.e_dot(i);
    o.s(i) = te.e(i) + sig_pow(ed, r) / p.Ke(i);
    // sig(ed)^(2 - r) = ed |ed|^(1 - r); the regularized form bounds the gain near 0.
    const double mag = p.regularized ? std::abs(ed) + p.eps : std::abs(ed);
    const double term = mag > 0.0 ? ed * reproducible::pow_pos(mag, 1.0 - r) : 0.0;
    F2(i) = (1.0 / r) * p.Ke(i) * term;
  }
  o.u1 = -te.f1_hat + te.xdd_des - F2 + switching_term(sw, o.s);
  return o;
}

}  // namespace flexarm
