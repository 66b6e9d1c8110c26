#pragma once
// Grasp-force loop on the gripper (paper eq. 33 with the gripper's unit Jacobian,
// docs/model.md §4): uj = F_d - K_I int (Fc - F_d) dt, output limited to
// [uj_min, uj_max] with conditional-integration anti-windup (the integral freezes while
// the output is saturated and the error would drive it further).

namespace flexarm {

struct GraspParams {
  double force_desired_N = 10.0;
  double KI = 5.0;        // 1/s
  double uj_min_N = 0.0;  // the hook only pulls
  double uj_max_N = 40.0;
};

struct GraspState {
  double integral_Ns = 0.0;  // int (Fc - F_d) dt
};

// One step with measured contact force fc over period dt; returns uj.
double grasp_force_step(const GraspParams& p, GraspState& st, double fc_N, double dt);

}  // namespace flexarm
