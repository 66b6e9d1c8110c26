#pragma once
// Desired payload pose of the scenario (paper section 5):
// Xc^d = [c0 + a0 cos(w t), c1 + a1 sin(w t), c2 + a2 cos(w t)] and its derivatives.

#include "core/control/scenario.hpp"
#include "core/math/reproducible_math.hpp"

namespace flexarm {

struct DesiredPose {
  Eigen::Vector3d x, xd, xdd;
};

inline DesiredPose desired_pose(const ScenarioParams& s, double t) {
  const double w = s.traj_omega_rad_s;
  const reproducible::SinCos sc = reproducible::sincos(w * t);  // w t <= reproducible::kTrigMax: t up to 8e5 s at w = 2 rad/s
  const double c = sc.c, sn = sc.s;
  const Eigen::Vector3d& a = s.traj_amplitude;
  DesiredPose d;
  d.x = s.traj_center + Eigen::Vector3d(a(0) * c, a(1) * sn, a(2) * c);
  d.xd = Eigen::Vector3d(-a(0) * w * sn, a(1) * w * c, -a(2) * w * sn);
  d.xdd = Eigen::Vector3d(-a(0) * w * w * c, -a(1) * w * w * sn, -a(2) * w * w * c);
  return d;
}

}  // namespace flexarm
