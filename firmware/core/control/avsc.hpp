#pragma once
// Active vibration suppression (paper eq. 34-41, corrected per docs/model.md §6).
// Modal model x = [eta, eta_dot], x_dot = A x + B u2 with A = [[0, I], [-K, -C]], B = [0; I];
// u2 = -G x with the LQR gain G = R^-1 B^T P computed offline (tools/flexarm gains): compiled
// in for one design, or loaded at boot from a gain table for any other (config/gain_table.hpp);
// the step takes the matrix either way. The modal actuators apply
//   F_m = u2 + N2^-1 (N1 Xc_dd_est + v_eta)      (cancels the modal excitation f2)
// and the joints add H2 N2^-1 F_m to cancel its reaction on the payload (eq. 43).

#include <Eigen/Core>
#include <cstdint>

#include "core/control/onboard_model.hpp"

namespace flexarm {

using AvscGain = Eigen::Matrix<double, 2, 4>;

// What an AVSC gain was designed from. Its hash identifies the design (the compiled-in gain's,
// or a gain table's).
struct AvscDesign {
  double W_diag[4] = {6.0, 6.0, 6.0, 6.0};
  double R_diag[2] = {1.5, 1.5};
  double modal_damping_ratio = kModalDampingRatio;
  double link3_EI_Nm2 = ArmParams{}.link3_EI_Nm2;  // the nominal link 3 (set from [controller.arm])
  double link3_mass_kg = ArmParams{}.link_mass_kg[2];
  double link3_length_m = ArmParams{}.link_length_m[2];
};

// FNV-1a 64 over the IEEE-754 bit patterns of the design inputs, in the order of the
// struct (tools/flexarm_py/analysis/gains.py computes the same).
std::uint64_t avsc_design_hash(const AvscDesign& d);

// The gain compiled into this firmware and the hash of the design it came from.
AvscGain compiled_avsc_gain();
std::uint64_t compiled_avsc_design_hash();

struct AvscOutput {
  Vec2 u2;     // LQR modal control
  Vec2 fm;     // modal actuator force F_m
  Vec3 tau;    // joint feed-forward H2 N2^-1 F_m
};

// xc_dd_est: the commanded payload acceleration f1_hat + u1.
AvscOutput avsc_step(const AvscGain& G, const PayloadSpaceModel& m, const Vec3& xc_dd_est);

}  // namespace flexarm
