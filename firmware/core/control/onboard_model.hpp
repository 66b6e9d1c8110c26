#pragma once
// The controller's model of the arm in payload space (paper eq. 14-20, docs/model.md
// §3), evaluated once per control step from a sensor sample with nominal
// parameters. Fixed-size, allocation-free.

#include <Eigen/Core>
#include <Eigen/LU>

#include "core/interfaces.hpp"
#include "core/model/arm_model.hpp"

namespace flexarm {

using Mat3 = Eigen::Matrix3d;
using Mat2 = Eigen::Matrix2d;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat23 = Eigen::Matrix<double, 2, 3>;

struct PayloadSpaceModel {
  Vec8 q, qd;
  Vec3 Xc, Xc_dot;  // payload pose and rate
  Mat3 A_k;         // (Jc M^-1 B)^-1: payload-space inertia seen by the joint torques
  Vec3 f1;          // payload acceleration with tau = 0 and F_m = 0 (eq. 20)
  // Base-eliminated partition (section 6): theta rows H1 Xc_dd + H2 eta_dd + ... = tau,
  // eta rows N1 Xc_dd + N2 eta_dd + v_eta + C eta_d + K eta = F_m.
  Mat3 H1;
  Mat32 H2;
  Mat23 N1;
  Mat2 N2;
  Vec2 eta_ddot0;   // modal accelerations with tau = 0 and F_m = 0
  Vec2 v_eta;       // velocity terms of the eta rows
};

class OnboardModel {
 public:
  // modal_damping_ratio: nominal zeta of both modes (modal mass 1).
  OnboardModel(const ArmParams& nominal, double modal_damping_ratio);

  const ArmModel& arm() const { return arm_; }
  double modal_damping(int i) const { return c_modal_[i]; }

  void evaluate(const SensorSample& s, PayloadSpaceModel& out) const;

  // The paper's partitioned form A_k = H1 - H2 N2^-1 N1 (for cross-checking A_k).
  static Mat3 partitioned_A_k(const PayloadSpaceModel& m) { return m.H1 - m.H2 * m.N2.inverse() * m.N1; }

 private:
  ArmModel arm_;
  double c_modal_[kNModes];
};

}  // namespace flexarm
