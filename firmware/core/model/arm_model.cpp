#include "core/model/arm_model.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/math/reproducible_math.hpp"

namespace flexarm {
namespace {

constexpr double kPi = 3.14159265358979323846;

inline Vec2 perp(const Vec2& v) { return Vec2(-v.y(), v.x()); }

// Index of (i, j), j <= i, in a packed row-major lower triangle. The first n (n + 1) / 2
// entries are the leading n x n block.
constexpr int tri(int i, int j) { return i * (i + 1) / 2 + j; }
constexpr int kTri = kNq * (kNq + 1) / 2;

// Adds (or, kAssign, writes) the Gram terms of one row pair of the stacked Jacobian whose
// nonzero columns are the first N: P(i, j) += a_i .* a_j and ph(i) += a_i .* b, where a_i
// is column i of the pair. The x and y products are kept apart (one SIMD packet each) and
// summed once at the end.
template <int N, bool kAssign>
inline void add_gram(Vec2* P, Vec2* ph, const Vec2* a, const Vec2& b) {
#pragma GCC unroll 8
  for (int i = 0; i < N; ++i) {
#pragma GCC unroll 8
    for (int j = 0; j <= i; ++j) {
      if (kAssign)
        P[tri(i, j)] = a[i].cwiseProduct(a[j]);
      else
        P[tri(i, j)] += a[i].cwiseProduct(a[j]);
    }
    if (kAssign)
      ph[i] = a[i].cwiseProduct(b);
    else
      ph[i] += a[i].cwiseProduct(b);
  }
}

}  // namespace

ArmModel::ArmModel(const ArmParams& params) : p_(params) {
  const double L = p_.link_length_m[2];
  const double rho = p_.link_mass_kg[2] / L;
  for (int i = 0; i < kNModes; ++i) {
    const double beta = (i + 1) * kPi / L;
    k_modal_[i] = p_.link3_EI_Nm2 * beta * beta * beta * beta * L / 2.0;
  }
  // Exact integrals of the basis products (docs/model.md §2, the beam integral S).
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
  sqrt_mass_[0] = std::sqrt(p_.link_mass_kg[0]);
  sqrt_mass_[1] = std::sqrt(p_.link_mass_kg[1]);
  sqrt_mass_[2] = std::sqrt(p_.payload_mass_kg);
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
    const reproducible::SinCos sc = reproducible::sincos(k.phi[i]);  // the core's own: the same bits on every target
    k.e[i] = Vec2(sc.c, sc.s);
    k.n[i] = Vec2(-sc.s, sc.c);
  }
  const double* L = p_.link_length_m;
  const double R0 = p_.base_radius_m;

  // Joint 1 on the base rim: O1 = rb + R0 n0; then O2 = O1 + L1 e1, O3 = O2 + L2 e2.
  // A point on body b moves with every angle up to b, so the angle columns of its Jacobian
  // are suffix sums of the segment vectors perp(R0 n0), L1 n1, L2 n2, ...
  const Vec2 s0 = perp(R0 * k.n[0]);
  const Vec2 s1 = L[0] * k.n[1];
  const Vec2 s2 = L[1] * k.n[2];
  const Vec2 c2 = (s0 + s1) + s2;  // columns thb, th1, th2 of O3 (th3: 0)
  const Vec2 c3 = s1 + s2;
  const Vec2& c4 = s2;
  Vec2 beta = -k.omega[0] * k.omega[0] * R0 * k.n[0];
  beta -= k.omega[1] * k.omega[1] * L[0] * k.e[1];
  beta -= k.omega[2] * k.omega[2] * L[1] * k.e[2];
  k.O3 = (Vec2(q(kXb), q(kYb)) + R0 * k.n[0] + L[0] * k.e[1]) + L[1] * k.e[2];
  k.J_O3.col(kXb) = Vec2(1.0, 0.0);
  k.J_O3.col(kYb) = Vec2(0.0, 1.0);
  k.J_O3.col(kThb) = c2;
  k.J_O3.col(kTh1) = c3;
  k.J_O3.col(kTh2) = c4;
  k.J_O3.rightCols<3>().setZero();
  k.beta_O3 = beta;

  const double w3sq = k.omega[3] * k.omega[3];
  const Vec2 s3 = L[2] * k.n[3];
  k.P3 = k.O3 + L[2] * k.e[3];
  k.J_P3.leftCols<2>() = k.J_O3.leftCols<2>();
  k.J_P3.col(kThb) = c2 + s3;
  k.J_P3.col(kTh1) = c3 + s3;
  k.J_P3.col(kTh2) = c4 + s3;
  k.J_P3.col(kTh3) = s3;
  k.J_P3.rightCols<2>().setZero();
  k.beta_P3 = k.beta_O3 - w3sq * L[2] * k.e[3];

  // Payload fixed to the chord frame of link 3 (model P): centre on the e3 axis beyond the tip.
  const double dc = L[2] + p_.payload_radius_m;
  const Vec2 sc = dc * k.n[3];
  k.Xc << k.O3 + dc * k.e[3], k.phi[3];
  k.Jc.setZero();
  k.Jc(0, kXb) = 1.0;
  k.Jc(1, kYb) = 1.0;
  k.Jc.block<2, 1>(0, kThb) = c2 + sc;
  k.Jc.block<2, 1>(0, kTh1) = c3 + sc;
  k.Jc.block<2, 1>(0, kTh2) = c4 + sc;
  k.Jc.block<2, 1>(0, kTh3) = sc;
  k.Jc.row(2).segment<4>(kThb).setOnes();
  k.Jc_dot_qd << k.beta_O3 - w3sq * dc * k.e[3], 0.0;
}

// Both parts are inlined into mass_and_bias_lower so that the Gram arrays stay in registers
// (out of line they cost the plant tick 0.7 % more instructions).
__attribute__((always_inline)) inline void ArmModel::beam_gram(const Vec8& q, const Vec8& qd, const ArmKinematics& k, Vec2* P, Vec2* ph) const {
  // Assigns (first) every Gram term of the beam's rows; the bodies add to them.
  Vec2 a[kNq];
  const Vec2 ex(1.0, 0.0), ey(0.0, 1.0);
  const Eigen::Matrix4d& U = S_chol_upper_;
  // Beam: velocity = sum_k b_k(x) c_k with c_k = Gamma_k qd + gbeta_k, weighted by chol(S):
  // rows 2r of A are sum_{c >= r} U(r, c) Gamma_c. Gamma_0 = J_O3, Gamma_1 = n3 on the angle
  // columns, Gamma_{2+i} = n3 on eta_i and -eta_i e3 on the angle columns.
  const double w3 = k.omega[3];
  const Vec2& e3 = k.e[3];
  const Vec2& n3 = k.n[3];
  const Vec2 g2 = -q(kEta1) * e3;  // angle columns of Gamma_2, Gamma_3
  const Vec2 g3 = -q(kEta2) * e3;
  const Vec2 gb1 = -w3 * w3 * e3;
  const Vec2 gb2 = -2.0 * qd(kEta1) * w3 * e3 - q(kEta1) * w3 * w3 * n3;
  const Vec2 gb3 = -2.0 * qd(kEta2) * w3 * e3 - q(kEta2) * w3 * w3 * n3;
  {
    // r = 0: all 8 columns.
    const Vec2 common = (U(0, 1) * n3 + U(0, 2) * g2) + U(0, 3) * g3;
    a[kXb] = U(0, 0) * ex;
    a[kYb] = U(0, 0) * ey;
    a[kThb] = U(0, 0) * k.J_O3.col(kThb) + common;
    a[kTh1] = U(0, 0) * k.J_O3.col(kTh1) + common;
    a[kTh2] = U(0, 0) * k.J_O3.col(kTh2) + common;
    a[kTh3] = common;
    a[kEta1] = U(0, 2) * n3;
    a[kEta2] = U(0, 3) * n3;
    const Vec2 b = ((U(0, 0) * k.beta_O3 + U(0, 1) * gb1) + U(0, 2) * gb2) + U(0, 3) * gb3;
    add_gram<8, true>(P, ph, a, b);
  }
  {
    // r = 1, 2, 3: the four angle columns are equal (cr); eta columns E1, E2.
    const Vec2 c1 = (U(1, 1) * n3 + U(1, 2) * g2) + U(1, 3) * g3;
    const Vec2 E11 = U(1, 2) * n3, E21 = U(1, 3) * n3;
    const Vec2 b1 = (U(1, 1) * gb1 + U(1, 2) * gb2) + U(1, 3) * gb3;
    const Vec2 c2 = U(2, 2) * g2 + U(2, 3) * g3;
    const Vec2 E12 = U(2, 2) * n3, E22 = U(2, 3) * n3;
    const Vec2 b2 = U(2, 2) * gb2 + U(2, 3) * gb3;
    const Vec2 c3 = U(3, 3) * g3;
    const Vec2 E23 = U(3, 3) * n3;
    const Vec2 b3 = U(3, 3) * gb3;
    const Vec2 Pcc = (c1.cwiseProduct(c1) + c2.cwiseProduct(c2)) + c3.cwiseProduct(c3);
    const Vec2 P1c = E11.cwiseProduct(c1) + E12.cwiseProduct(c2);
    const Vec2 P2c = (E21.cwiseProduct(c1) + E22.cwiseProduct(c2)) + E23.cwiseProduct(c3);
    const Vec2 P11 = E11.cwiseProduct(E11) + E12.cwiseProduct(E12);
    const Vec2 P21 = E21.cwiseProduct(E11) + E22.cwiseProduct(E12);
    const Vec2 P22 = (E21.cwiseProduct(E21) + E22.cwiseProduct(E22)) + E23.cwiseProduct(E23);
    const Vec2 phc = (c1.cwiseProduct(b1) + c2.cwiseProduct(b2)) + c3.cwiseProduct(b3);
    const Vec2 ph1 = E11.cwiseProduct(b1) + E12.cwiseProduct(b2);
    const Vec2 ph2 = (E21.cwiseProduct(b1) + E22.cwiseProduct(b2)) + E23.cwiseProduct(b3);
#pragma GCC unroll 4
    for (int i = kThb; i <= kTh3; ++i) {
#pragma GCC unroll 4
      for (int j = kThb; j <= i; ++j) P[tri(i, j)] += Pcc;
      P[tri(kEta1, i)] += P1c;
      P[tri(kEta2, i)] += P2c;
      ph[i] += phc;
    }
    P[tri(kEta1, kEta1)] += P11;
    P[tri(kEta2, kEta1)] += P21;
    P[tri(kEta2, kEta2)] += P22;
    ph[kEta1] += ph1;
    ph[kEta2] += ph2;
  }
}

__attribute__((always_inline)) inline void ArmModel::body_gram(const ArmKinematics& k, Vec2* P, Vec2* ph) const {
  Vec2 a[kNq];
  const Vec2 ex(1.0, 0.0), ey(0.0, 1.0);
  const double* L = p_.link_length_m;
  const double R0 = p_.base_radius_m;
  {
    // Payload centre: columns xb .. th3.
    const double sm = sqrt_mass_[2];
    a[kXb] = sm * ex;
    a[kYb] = sm * ey;
#pragma GCC unroll 4
    for (int c = kThb; c <= kTh3; ++c) a[c] = sm * k.Jc.block<2, 1>(0, c);
    add_gram<6, false>(P, ph, a, sm * k.Jc_dot_qd.head<2>());
  }
  {
    // Rigid link centres G1 = O1 + L1/2 e1 (columns xb .. th1), G2 = O2 + L2/2 e2 (xb .. th2).
    const Vec2 s0 = perp(R0 * k.n[0]);
    const Vec2 s1 = L[0] * k.n[1];
    const Vec2 beta1 = -k.omega[0] * k.omega[0] * R0 * k.n[0];
    const double half1 = 0.5 * L[0];
    const double half2 = 0.5 * L[1];
    const Vec2 t1 = half1 * k.n[1];
    const Vec2 t2 = half2 * k.n[2];
    double sm = sqrt_mass_[0];
    a[kXb] = sm * ex;
    a[kYb] = sm * ey;
    a[kThb] = sm * (s0 + t1);
    a[kTh1] = sm * t1;
    add_gram<4, false>(P, ph, a, sm * (beta1 - k.omega[1] * k.omega[1] * half1 * k.e[1]));
    const Vec2 beta2 = beta1 - k.omega[1] * k.omega[1] * L[0] * k.e[1];
    sm = sqrt_mass_[1];
    a[kXb] = sm * ex;
    a[kYb] = sm * ey;
    a[kThb] = sm * ((s0 + s1) + t2);
    a[kTh1] = sm * (s1 + t2);
    a[kTh2] = sm * t2;
    add_gram<5, false>(P, ph, a, sm * (beta2 - k.omega[2] * k.omega[2] * half2 * k.e[2]));
  }
}

template <int N>
void ArmModel::mass_and_bias_lower(const Vec8& q, const Vec8& qd, const ArmKinematics& k,
                                   Eigen::Matrix<double, N, N>& M, Eigen::Matrix<double, N, 1>& h) const {
  static_assert(N >= kNq, "the arm coordinates lead");
  // M = M_const + A^T A and h = A^T b with A the stacked weighted Jacobian (14 x 8): the
  // centres of links 1, 2 and of the payload weighted by sqrt(mass), and the beam. Each row
  // pair of A is nonzero only on its first columns; P and ph accumulate its Gram terms
  // (beam first: it assigns them).
  Vec2 P[kTri];
  Vec2 ph[kNq];
  beam_gram(q, qd, k, P, ph);
  body_gram(k, P, ph);

#pragma GCC unroll 8
  for (int i = 0; i < kNq; ++i) {
#pragma GCC unroll 8
    for (int j = 0; j <= i; ++j) M(i, j) = P[tri(i, j)].sum() + M_const_(i, j);
    h(i) = ph[i].sum();
  }
}

template void ArmModel::mass_and_bias_lower<kNq>(const Vec8&, const Vec8&, const ArmKinematics&,
                                                 Eigen::Matrix<double, kNq, kNq>&,
                                                 Eigen::Matrix<double, kNq, 1>&) const;
template void ArmModel::mass_and_bias_lower<kNq + 1>(const Vec8&, const Vec8&, const ArmKinematics&,
                                                     Eigen::Matrix<double, kNq + 1, kNq + 1>&,
                                                     Eigen::Matrix<double, kNq + 1, 1>&) const;

void ArmModel::dynamics(const Vec8& q, const Vec8& qd, const ArmKinematics& k, ArmDynamicsTerms& out) const {
  mass_and_bias_lower<kNq>(q, qd, k, out.M, out.h);
  for (int c = 1; c < kNq; ++c)
    for (int r = 0; r < c; ++r) out.M(r, c) = out.M(c, r);
}

}  // namespace flexarm
