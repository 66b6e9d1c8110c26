#pragma once
// Desired payload pose of the scenario and its derivatives, from the time alone (no state):
// - no maneuver: the paper's circle (section 5),
//   Xc^d = [c0 + a0 cos(w t), c1 + a1 sin(w t), c2 + a2 cos(w t)];
// - a maneuver (core/control/scenario.hpp): the segment whose window holds t, evaluated at
//   tau = t - start_s; after the last segment, its end pose held at rest. Kinds (docs/model.md §9):
//   hold      the start pose, at rest;
//   min_jerk  from -> to along the quintic 10 s^3 - 15 s^4 + 6 s^5 of s = tau / T: pose, velocity
//             and acceleration continuous, zero velocity and acceleration at both ends;
//   line      from -> to at constant speed and angular rate between two ramps of blend_s whose
//             acceleration is constant (bounded): pose and velocity continuous, at rest at both ends;
//   sinusoid  the paper's law with the phase w tau (one sinusoid from 0 is the circle, bit for bit).
// Bounded work: at most kMaxSegments comparisons; no allocation.

#include "core/control/scenario.hpp"
#include "core/math/reproducible_math.hpp"

namespace flexarm {

struct DesiredPose {
  Eigen::Vector3d x, xd, xdd;
};

inline DesiredPose sinusoid_pose(const Eigen::Vector3d& c, const Eigen::Vector3d& a, double w, double t) {
  const reproducible::SinCos sc = reproducible::sincos(w * t);  // w t <= reproducible::kTrigMax (checked at configuration)
  const double co = sc.c, sn = sc.s;
  DesiredPose d;
  d.x = c + Eigen::Vector3d(a(0) * co, a(1) * sn, a(2) * co);
  d.xd = Eigen::Vector3d(-a(0) * w * sn, a(1) * w * co, -a(2) * w * sn);
  d.xdd = Eigen::Vector3d(-a(0) * w * w * co, -a(1) * w * w * sn, -a(2) * w * w * co);
  return d;
}

// The path parameter of a line, s in [0, 1], and its first two derivatives, at tau of T with
// ramps of b at each end (b <= T / 2): acceleration +A over [0, b], 0, -A over [T - b, T].
struct PathParameter {
  double s, sd, sdd;
};
inline PathParameter line_parameter(double tau, double T, double b) {
  const double v = 1.0 / (T - b);  // the cruise rate of s: the ramps together lose one b
  const double A = v / b;
  PathParameter p;
  if (tau < b) {
    p = {0.5 * A * tau * tau, A * tau, A};
  } else if (tau < T - b) {
    p = {0.5 * A * b * b + v * (tau - b), v, 0.0};
  } else {
    const double r = T - tau;
    p = {1.0 - 0.5 * A * r * r, A * r, -A};
  }
  return p;
}

inline DesiredPose segment_pose(const Segment& g, double tau) {
  DesiredPose d;
  d.xd = Eigen::Vector3d::Zero();
  d.xdd = Eigen::Vector3d::Zero();
  switch (g.kind) {
    case SegmentKind::kHold:
      d.x = g.from;
      return d;
    case SegmentKind::kSinusoid:
      return sinusoid_pose(g.from, g.to, g.omega_rad_s, tau);
    case SegmentKind::kMinJerk: {
      const double T = g.duration_s, s = tau / T;
      const double s2 = s * s, s3 = s2 * s;
      const double p = s3 * (10.0 + s * (-15.0 + 6.0 * s));
      const double pd = 30.0 * s2 * (1.0 - s) * (1.0 - s) / T;
      const double pdd = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T);
      const Eigen::Vector3d delta = g.to - g.from;
      d.x = g.from + p * delta;
      d.xd = pd * delta;
      d.xdd = pdd * delta;
      return d;
    }
    case SegmentKind::kLine: {
      const PathParameter p = line_parameter(tau, g.duration_s, g.blend_s);
      const Eigen::Vector3d delta = g.to - g.from;
      d.x = g.from + p.s * delta;
      d.xd = p.sd * delta;
      d.xdd = p.sdd * delta;
      return d;
    }
  }
  d.x = g.from;
  return d;
}

// The pose a segment ends in (what the next one starts from, and what is held after the last).
inline Eigen::Vector3d segment_end(const Segment& g) {
  if (g.kind == SegmentKind::kHold) return g.from;
  if (g.kind == SegmentKind::kSinusoid) return sinusoid_pose(g.from, g.to, g.omega_rad_s, g.duration_s).x;
  return g.to;
}

inline DesiredPose desired_pose(const ScenarioParams& s, double t) {
  const Maneuver& m = s.maneuver;
  if (m.count == 0) return sinusoid_pose(s.traj_center, s.traj_amplitude, s.traj_omega_rad_s, t);
  for (int i = 0; i < m.count && i < kMaxSegments; ++i) {
    const Segment& g = m.segments[i];
    if (t < g.start_s + g.duration_s) return segment_pose(g, t < g.start_s ? 0.0 : t - g.start_s);
  }
  DesiredPose d;
  d.x = segment_end(m.segments[m.count - 1]);
  d.xd = Eigen::Vector3d::Zero();
  d.xdd = Eigen::Vector3d::Zero();
  return d;
}

}  // namespace flexarm
