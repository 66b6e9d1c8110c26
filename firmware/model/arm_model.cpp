#include "model/arm_model.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace flexarm {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Adds v to the angle columns thb .. th_frame: a vector attached to body `frame` moves with
// every angle up to it (phi_frame = thb + th1 + ... + th_frame).
inline void add_to_angle_columns(Jac2& J, int frame, const Vec2& v) {
  for (int c = kThb; c <= kThb + frame; ++c) J.col(c) += v;
}

inline Vec2 perp(const Vec2& v) { return Vec2(-v.y(), v.x()); }

}  // namespace

ArmModel::ArmModel(const ArmParams& params) : p_(params) {
  const double L = p_.link_length_m[2];
  const double rho = p_.link_mass_kg[2] / L;
  for (int i = 0; i < kNModes; ++i) {
    const double beta = (i + 1) * kPi / L;
    k_modal_[i] = p_.link3_EI_Nm2 * beta * beta * beta * beta * L / 2.0;
  }
  // Exact integrals of the basis products (docs/model.md section "beam").
  const double int_s[2] = {2.0 * L / kPi, 0.0};                    // int sin(i pi x/L)
  const double int_xs[2] = {L * L / kPi, -L * L / (2.0 * kPi)};    // int x sin(i pi x/L)
  S_ << L, L * L / 2.0, int_s[0], int_s[1],
        L * L / 2.0, L * L * L / 3.0, int_xs[0], int_xs[1],
        int_s[0], int_xs[0], L / 2.0, 0.0,
        int_s[1], int_xs[1], 0.0, L / 2.0;
  S_ *= rho;
  S_chol_upper_ = S_.llt().matrixU();

  // Constant part: base translation and the rotors. Rigid links 1-2 rotate with their rod
  // inertia m L^2 / 12 plus the hub; link 3's rod inertia is inside the beam integral.
  M_const_.setZero();
  M_const_(kXb, kXb) = p_.base_mass_kg;
  M_const_(kYb, kYb) = p_.base_mass_kg;
  const double rotor[4] = {
      p_.base_inertia_kgm2,
      p_.link_mass_kg[0] * p_.link_length_m[0] * p_.link_length_m[0] / 12.0 + p_.hub_inertia_kgm2[0],
      p_.link_mass_kg[1] * p_.link_length_m[1] * p_.link_length_m[1] / 12.0 + p_.hub_inertia_kgm2[1],
      p_.hub_inertia_kgm2[2] + p_.payload_inertia_kgm2};
  for (int body = 0; body < 4; ++body) {
    // a_body = d phi_body / d q has ones on columns thb .. th_body.
    for (int r = kThb; r <= kThb + body; ++r)
      for (int c = kThb; c <= kThb + body; ++c) M_const_(r, c) += rotor[body];
  }
}

double ArmModel::elastic_energy(const Vec8& q) const {
  return 0.5 * (k_modal_[0] * q(kEta1) * q(kEta1) + k_modal_[1] * q(kEta2) * q(kEta2));
}

void ArmModel::kinematics(const Vec8& q, const Vec8& qd, ArmKinematics& k) const {
  k.phi[0] = q(kThb);
  k.omega[0] = qd(kThb);
  for (int i = 1; i < 4; ++i) {
    k.phi[i] = k.phi[i - 1] + q(kThb + i);
    k.omega[i] = k.omega[i - 1] + qd(kThb + i);
  }
  for (int i = 0; i < 4; ++i) {
    const double c = std::cos(k.phi[i]);
    const double s = std::sin(k.phi[i]);
    k.e[i] = Vec2(c, s);
    k.n[i] = Vec2(-s, c);
  }
  const double* L = p_.link_length_m;
  const double R0 = p_.base_radius_m;

  // Joint 1 on the base rim: O1 = rb + R0 n0; then O2 = O1 + L1 e1, O3 = O2 + L2 e2.
  Jac2 J = Jac2::Zero();
  J(0, kXb) = 1.0;
  J(1, kYb) = 1.0;
  add_to_angle_columns(J, 0, perp(R0 * k.n[0]));
  Vec2 beta = -k.omega[0] * k.omega[0] * R0 * k.n[0];
  Vec2 pos = Vec2(q(kXb), q(kYb)) + R0 * k.n[0];
  for (int link = 1; link <= 2; ++link) {
    add_to_angle_columns(J, link, L[link - 1] * k.n[link]);
    beta -= k.omega[link] * k.omega[link] * L[link - 1] * k.e[link];
    pos += L[link - 1] * k.e[link];
  }
  k.O3 = pos;
  k.J_O3 = J;
  k.beta_O3 = beta;

  const double w3sq = k.omega[3] * k.omega[3];
  k.P3 = k.O3 + L[2] * k.e[3];
  k.J_P3 = k.J_O3;
  add_to_angle_columns(k.J_P3, 3, L[2] * k.n[3]);
  k.beta_P3 = k.beta_O3 - w3sq * L[2] * k.e[3];

  // Payload fixed to the chord frame of link 3 (model P): centre on the e3 axis beyond the tip.
  const double dc = L[2] + p_.payload_radius_m;
  Jac2 J_C = k.J_O3;
  add_to_angle_columns(J_C, 3, dc * k.n[3]);
  k.Xc << k.O3 + dc * k.e[3], k.phi[3];
  k.Jc.topRows<2>() = J_C;
  k.Jc.row(2).setZero();
  k.Jc.row(2).segment<4>(kThb).setOnes();
  k.Jc_dot_qd << k.beta_O3 - w3sq * dc * k.e[3], 0.0;
}

void ArmModel::dynamics(const Vec8& q, const Vec8& qd, const ArmKinematics& k, ArmDynamicsTerms& out) const {
  // Stacked weighted Jacobian A (14 x 8) and weighted bias b, so that
  // M = M_const + A^T A and h = A^T b.
  Eigen::Matrix<double, 14, kNq> A;
  Eigen::Matrix<double, 14, 1> b;

  // Rigid link centres G1 = O1 + L1/2 e1, G2 = O2 + L2/2 e2, and the payload centre.
  const double* L = p_.link_length_m;
  const double R0 = p_.base_radius_m;
  {
    Jac2 J = Jac2::Zero();
    J(0, kXb) = 1.0;
    J(1, kYb) = 1.0;
    add_to_angle_columns(J, 0, perp(R0 * k.n[0]));
    Vec2 beta = -k.omega[0] * k.omega[0] * R0 * k.n[0];
    for (int link = 1; link <= 2; ++link) {
      const double half = 0.5 * L[link - 1];
      Jac2 JG = J;
      add_to_angle_columns(JG, link, half * k.n[link]);
      const Vec2 betaG = beta - k.omega[link] * k.omega[link] * half * k.e[link];
      const double sm = std::sqrt(p_.link_mass_kg[link - 1]);
      A.middleRows<2>(2 * (link - 1)) = sm * JG;
      b.segment<2>(2 * (link - 1)) = sm * betaG;
      add_to_angle_columns(J, link, L[link - 1] * k.n[link]);
      beta -= k.omega[link] * k.omega[link] * L[link - 1] * k.e[link];
    }
    const double smc = std::sqrt(p_.payload_mass_kg);
    A.middleRows<2>(4) = smc * k.Jc.topRows<2>();
    b.segment<2>(4) = smc * k.Jc_dot_qd.head<2>();
  }

  // Beam velocity = sum_k b_k(x) c_k, c_k = Gamma_k qd + (bias), weighted by chol(S).
  const double w3 = k.omega[3];
  Eigen::Matrix<double, 8, kNq> Gamma = Eigen::Matrix<double, 8, kNq>::Zero();
  Eigen::Matrix<double, 8, 1> gbeta;
  Gamma.middleRows<2>(0) = k.J_O3;
  gbeta.segment<2>(0) = k.beta_O3;
  Jac2 G1 = Jac2::Zero();
  add_to_angle_columns(G1, 3, k.n[3]);
  Gamma.middleRows<2>(2) = G1;
  gbeta.segment<2>(2) = -w3 * w3 * k.e[3];
  for (int i = 0; i < kNModes; ++i) {
    Jac2 Gi = Jac2::Zero();
    Gi.col(kEta1 + i) = k.n[3];
    add_to_angle_columns(Gi, 3, -q(kEta1 + i) * k.e[3]);
    Gamma.middleRows<2>(4 + 2 * i) = Gi;
    gbeta.segment<2>(4 + 2 * i) = -2.0 * qd(kEta1 + i) * w3 * k.e[3] - q(kEta1 + i) * w3 * w3 * k.n[3];
  }
  for (int r = 0; r < 4; ++r) {
    A.middleRows<2>(6 + 2 * r).setZero();
    b.segment<2>(6 + 2 * r).setZero();
    for (int c = r; c < 4; ++c) {
      const double u = S_chol_upper_(r, c);
      A.middleRows<2>(6 + 2 * r) += u * Gamma.middleRows<2>(2 * c);
      b.segment<2>(6 + 2 * r) += u * gbeta.segment<2>(2 * c);
    }
  }

  out.M.noalias() = A.transpose().lazyProduct(A);
  out.M += M_const_;
  out.h.noalias() = A.transpose() * b;
}

}  // namespace flexarm
