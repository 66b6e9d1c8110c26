#pragma once
// Rigid-flexible arm model shared by the plant (truth) and the controller (nominal):
// kinematics of every body, the payload pose and Jacobian, the mass matrix M(q) and the
// bias vector h(q, qd) of the 8 coordinates q = [xb, yb, thb, th1, th2, th3, eta1, eta2].
// See docs/model.md for the derivation. Everything is fixed-size; no allocation.

#include <Eigen/Core>

#include "core/model/arm_params.hpp"

namespace flexarm {

constexpr int kNq = 8;      // generalized coordinates of the arm (hook excluded)
constexpr int kNModes = 2;  // assumed modes of link 3

using Vec2 = Eigen::Matrix<double, 2, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec8 = Eigen::Matrix<double, kNq, 1>;
using Mat8 = Eigen::Matrix<double, kNq, kNq>;
using Jac2 = Eigen::Matrix<double, 2, kNq>;
using Jac3 = Eigen::Matrix<double, 3, kNq>;

// Indices into q.
enum : int { kXb = 0, kYb = 1, kThb = 2, kTh1 = 3, kTh2 = 4, kTh3 = 5, kEta1 = 6, kEta2 = 7 };

// Kinematic quantities of one configuration; J* are position Jacobians (2 x 8), beta* the
// velocity-product accelerations Jdot * qd of the same points.
struct ArmKinematics {
  double phi[4];       // absolute angles of base, link 1, 2, 3 [rad]
  double omega[4];     // their rates [rad/s]
  Vec2 e[4], n[4];     // axis and normal unit vectors of each body
  Vec2 O3, P3;         // link-3 root and tip (tip = O3 + L3 e3: w(L) = 0)
  Jac2 J_O3, J_P3;     // Jacobians of root and tip
  Vec2 beta_O3, beta_P3;
  Vec3 Xc;             // payload pose [xc, yc, thc] (thc = phi3, model P)
  Jac3 Jc;             // payload Jacobian
  Vec3 Jc_dot_qd;      // payload bias acceleration
};

// Mass matrix and bias vector. M = M_const + A^T A, with A the stacked mass-weighted
// Jacobians of the moving bodies (6 rows) and of the beam (8 rows, weighted by chol(S)).
struct ArmDynamicsTerms {
  Mat8 M;
  Vec8 h;  // Coriolis and centrifugal terms: M qdd + h + K q = Q
};

class ArmModel {
 public:
  explicit ArmModel(const ArmParams& params);

  const ArmParams& params() const { return p_; }

  // Modal stiffness K_ii = EI (i pi / L)^4 L / 2 [N/m], modal mass rho L / 2.
  double modal_stiffness(int i) const { return k_modal_[i]; }
  // Viscous modal damping c_i = 2 zeta sqrt(k_i) for damping ratio zeta (modal mass 1).
  double modal_damping(int i, double zeta) const { return 2.0 * zeta * std::sqrt(k_modal_[i]); }

  // Beam mass-moment matrix S_kl = int rho b_k b_l dx over the basis
  // b = [1, x, sin(pi x / L), sin(2 pi x / L)].
  const Eigen::Matrix4d& beam_moments() const { return S_; }

  void kinematics(const Vec8& q, const Vec8& qd, ArmKinematics& kin) const;
  // Requires kin from kinematics(q, qd, kin) with the same q, qd.
  void dynamics(const Vec8& q, const Vec8& qd, const ArmKinematics& kin, ArmDynamicsTerms& out) const;

  // The same M and h as dynamics(), written into the leading 8 x 8 block of M (lower
  // triangle only: entries above the diagonal are not touched) and the leading 8 entries of
  // h. N = kNq (the arm alone) or kNq + 1 (a host model with one extra coordinate, e.g. the
  // plant's hook, which adds its own terms). Same requirement on kin as dynamics().
  template <int N>
  void mass_and_bias_lower(const Vec8& q, const Vec8& qd, const ArmKinematics& kin,
                           Eigen::Matrix<double, N, N>& M, Eigen::Matrix<double, N, 1>& h) const;

  // Kinetic energy 1/2 qd^T M qd and elastic energy 1/2 eta^T K eta.
  double kinetic_energy(const Vec8& qd, const ArmDynamicsTerms& dyn) const { return 0.5 * qd.dot(dyn.M * qd); }
  double elastic_energy(const Vec8& q) const;

 private:
  // The Gram terms of mass_and_bias_lower: the beam's rows (assigned), the rigid bodies' (added).
  void beam_gram(const Vec8& q, const Vec8& qd, const ArmKinematics& k, Vec2* P, Vec2* ph) const;
  void body_gram(const ArmKinematics& k, Vec2* P, Vec2* ph) const;

  ArmParams p_;
  double k_modal_[kNModes];
  Eigen::Matrix4d S_;
  Eigen::Matrix4d S_chol_upper_;  // S = U^T U
  Mat8 M_const_;                  // base translation and all rotor inertias (constant)
  double sqrt_mass_[3];           // sqrt of link 1, link 2 and payload masses (rows of A)
};

}  // namespace flexarm
