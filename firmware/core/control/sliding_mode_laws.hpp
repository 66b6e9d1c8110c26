#pragma once
// Payload-space sliding-mode laws (paper section 3, corrected per docs/model.md §5).
// Both give the commanded payload acceleration input u1 of x2_dot = f1 + u1 (eq. 20).
//   SMC   (eq. 22, 24): s = e_dot + K1 e,
//                        u1 = -f1_hat + Xd_dd - K1 e_dot + switching(s)
//   NTSMC (eq. 26, 28 corrected, Feng et al. 2002): s = e + Ke^-1 sig(e_dot)^(p/q),
//                        u1 = -f1_hat + Xd_dd - (q/p) Ke sig(e_dot)^(2 - p/q) + switching(s)
//   The regularized NTSMC replaces sig(e_dot)^(2-p/q) = e_dot |e_dot|^(1-p/q) by
//   e_dot (|e_dot| + eps)^(1-p/q): bounded gain at e_dot = 0, so no 500 Hz chatter at 1 kHz.

#include <Eigen/Core>
#include <cmath>

#include "core/control/switching_law.hpp"
#include "core/math/reproducible_math.hpp"

namespace flexarm {

// sig(x)^r = sign(x) |x|^r, real for negative x (the core's own power: the same bits on every target).
inline double sig_pow(double x, double r) { return std::copysign(reproducible::pow_pos(std::abs(x), r), x); }

struct SmcParams {
  Eigen::Vector3d K1 = Eigen::Vector3d::Constant(10.0 / 6.0);
};

struct NtsmcParams {
  int p = 5;
  int q = 3;
  Eigen::Vector3d Ke = Eigen::Vector3d::Constant(2.0);
  bool regularized = true;
  double eps = 1e-4;
};

struct SlidingModeOutput {
  Eigen::Vector3d s;   // sliding variable
  Eigen::Vector3d u1;  // commanded payload-space acceleration input
};

struct TrackingError {
  Eigen::Vector3d e, e_dot;
  Eigen::Vector3d xdd_des;
  Eigen::Vector3d f1_hat;
};

SlidingModeOutput smc_law(const TrackingError& te, const SmcParams& p, const SwitchingParams& sw);
SlidingModeOutput ntsmc_law(const TrackingError& te, const NtsmcParams& p, const SwitchingParams& sw);

}  // namespace flexarm
