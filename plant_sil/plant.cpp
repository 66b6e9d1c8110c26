#include "plant.hpp"

#include <cmath>

namespace flexarm {
namespace {

// Solves A x = b in place (x holds b on entry) for SPD A given by its lower triangle, by
// the square-root-free Cholesky A = L D L^T without pivoting. The strict lower triangle of A
// is overwritten by L D (column j scaled by D_j); the upper triangle is neither read nor
// written. Fixed size and fully unrolled: the sequential chain of the factorization (one
// division per column) sets the cost, there is no sqrt on it.
inline void ldlt_solve(Mat9& A, Vec9& x) {
  constexpr int n = kNqPlant;
  double inv_d[n];
#pragma GCC unroll 9
  for (int j = 0; j < n; ++j) {
    const double r = 1.0 / A(j, j);
    inv_d[j] = r;
#pragma GCC unroll 9
    for (int c = j + 1; c < n; ++c) {
      const double l = A(c, j) * r;  // L(c, j); A(i, j) keeps (L D)(i, j)
#pragma GCC unroll 9
      for (int i = c; i < n; ++i) A(i, c) -= A(i, j) * l;
    }
  }
#pragma GCC unroll 9
  for (int j = 0; j < n; ++j) {  // L z = b, with L(i, j) = A(i, j) / D_j
    const double z = x(j) * inv_d[j];
#pragma GCC unroll 9
    for (int i = j + 1; i < n; ++i) x(i) -= A(i, j) * z;
    x(j) = z;  // z = D^-1 (L^-1 b)_j
  }
#pragma GCC unroll 9
  for (int j = n - 1; j >= 0; --j) {  // L^T x = z
    double s = 0.0;
#pragma GCC unroll 9
    for (int i = j + 1; i < n; ++i) s += A(i, j) * x(i);
    x(j) -= s * inv_d[j];
  }
}

}  // namespace

Plant::Plant(const PlantParams& params) : p_(params), model_(params.arm), h_(params.tick_s / params.substeps) {
  for (int i = 0; i < kNModes; ++i)
    modal_damping_[i] = model_.modal_damping(i, p_.modal_damping_ratio);
}

void Plant::mass_and_bias_lower(const Vec9& q, const Vec9& qd, Mat9& M, Vec9& h) const {
  const Vec8 q8 = q.head<kNq>();
  const Vec8 qd8 = qd.head<kNq>();
  ArmKinematics kin;
  model_.kinematics(q8, qd8, kin);
  model_.mass_and_bias_lower<kNqPlant>(q8, qd8, kin, M, h);

  // Hook point mass at r_j = P3 + sj e3 (it slides along the end-effector axis). Its
  // Jacobian is nonzero on xb .. th3 (those of P3 plus sj n3 on the angles) and on sj (e3).
  const double sj = q(kSj);
  const double sjd = qd(kSj);
  const double w3 = kin.omega[3];
  const Vec2 sn3 = sj * kin.n[3];
  Vec2 Jj[kTh3 + 1];
  Jj[kXb] = kin.J_P3.col(kXb);
  Jj[kYb] = kin.J_P3.col(kYb);
#pragma GCC unroll 4
  for (int c = kThb; c <= kTh3; ++c) Jj[c] = kin.J_P3.col(c) + sn3;
  const Vec2& Js = kin.e[3];
  const Vec2 beta_j = kin.beta_P3 + 2.0 * sjd * w3 * kin.n[3] - sj * w3 * w3 * kin.e[3];
  const double mj = p_.gripper.hook_mass_kg;

#pragma GCC unroll 6
  for (int i = 0; i <= kTh3; ++i) {
#pragma GCC unroll 6
    for (int j = 0; j <= i; ++j) M(i, j) += mj * Jj[i].dot(Jj[j]);
    h(i) += mj * Jj[i].dot(beta_j);
  }
  M(kSj, kEta1) = 0.0;
  M(kSj, kEta2) = 0.0;
#pragma GCC unroll 6
  for (int j = 0; j <= kTh3; ++j) M(kSj, j) = mj * Js.dot(Jj[j]);
  M(kSj, kSj) = mj * Js.dot(Js);
  h(kSj) = mj * Js.dot(beta_j);
}

void Plant::mass_and_bias(const Vec9& q, const Vec9& qd, Mat9& M, Vec9& h) const {
  mass_and_bias_lower(q, qd, M, h);
  for (int c = 1; c < kNqPlant; ++c)
    for (int r = 0; r < c; ++r) M(r, c) = M(c, r);
}

double Plant::contact_force(const Vec9& q, const Vec9& qd) const {
  const double delta = p_.gripper.contact_gap_m - q(kSj);
  if (delta <= 0.0) return 0.0;
  const double f = p_.gripper.contact_stiffness_N_m * delta - p_.gripper.contact_damping_Ns_m * qd(kSj);
  return f > 0.0 ? f : 0.0;
}

void Plant::derivative(const Vec9& q, const Vec9& qd, const PlantInput& u, double t, Derivative& out) const {
  Mat9 M;
  Vec9 h;
  mass_and_bias_lower(q, qd, M, h);

  // Generalized forces. Joint torques, modal forces and the gripper pair are internal, so
  // the base rows carry none (free floating).
  Vec9 Q = Vec9::Zero();
  Vec9 Qnc = Vec9::Zero();  // non-conservative internal forces (disturbances, damping)
  const DisturbanceParams& d = p_.disturbances;
  if (d.enabled) {
    const double harmonic = d.joint_harmonic_Nm * std::cos(d.joint_harmonic_rad_s * t);
    for (int j = 0; j < 3; ++j)
      Qnc(kTh1 + j) = -d.joint_friction_Nm * std::tanh(qd(kTh1 + j) / d.sgn_smoothing) - harmonic;
    for (int i = 0; i < kNModes; ++i)
      Qnc(kEta1 + i) = -d.modal_friction_N * std::tanh(qd(kEta1 + i) / d.sgn_smoothing);
  }
  for (int i = 0; i < kNModes; ++i) {
    Q(kEta1 + i) = u.fm_N(i) - model_.modal_stiffness(i) * q(kEta1 + i);
    Qnc(kEta1 + i) -= modal_damping_[i] * qd(kEta1 + i);
  }
  Q.segment<3>(kTh1) = u.tau_Nm;

  // Contact: spring part conservative (its energy is counted), damping part non-conservative.
  const GripperParams& g = p_.gripper;
  const double fc = contact_force(q, qd);
  const double delta = g.contact_gap_m - q(kSj);
  const double fc_spring = delta > 0.0 ? g.contact_stiffness_N_m * delta : 0.0;
  Q(kSj) = fc_spring - g.actuator_gain * u.uj_N;
  Qnc(kSj) = (fc - fc_spring) - g.hook_damping_Ns_m * qd(kSj);

  out.qdd = Q + Qnc - h;
  ldlt_solve(M, out.qdd);  // M is SPD
  out.power_actuators_W = u.tau_Nm.dot(qd.segment<3>(kTh1)) + u.fm_N.dot(qd.segment<2>(kEta1)) -
                          g.actuator_gain * u.uj_N * qd(kSj);
  out.power_nonconservative_W = Qnc.dot(qd);
}

void Plant::step(PlantState& s, const PlantInput& u, std::int64_t tick) const {
  const double h = h_;
  for (int sub = 0; sub < p_.substeps; ++sub) {
    // Time from integers, never accumulated.
    const double t0 = p_.tick_s * static_cast<double>(tick) + h * sub;
    Derivative k1, k2, k3, k4;
    derivative(s.q, s.qd, u, t0, k1);
    const Vec9 q2 = s.q + 0.5 * h * s.qd, qd2 = s.qd + 0.5 * h * k1.qdd;
    derivative(q2, qd2, u, t0 + 0.5 * h, k2);
    const Vec9 q3 = s.q + 0.5 * h * qd2, qd3 = s.qd + 0.5 * h * k2.qdd;
    derivative(q3, qd3, u, t0 + 0.5 * h, k3);
    const Vec9 q4 = s.q + h * qd3, qd4 = s.qd + h * k3.qdd;
    derivative(q4, qd4, u, t0 + h, k4);
    s.q += (h / 6.0) * (s.qd + 2.0 * qd2 + 2.0 * qd3 + qd4);
    s.qd += (h / 6.0) * (k1.qdd + 2.0 * k2.qdd + 2.0 * k3.qdd + k4.qdd);
    s.work_actuators_J += (h / 6.0) * (k1.power_actuators_W + 2.0 * k2.power_actuators_W +
                                       2.0 * k3.power_actuators_W + k4.power_actuators_W);
    s.work_nonconservative_J += (h / 6.0) * (k1.power_nonconservative_W + 2.0 * k2.power_nonconservative_W +
                                             2.0 * k3.power_nonconservative_W + k4.power_nonconservative_W);
  }
}

void Plant::outputs(const PlantState& s, PlantOutputs& out) const {
  Mat9 M;
  Vec9 h;
  mass_and_bias(s.q, s.qd, M, h);
  ArmKinematics kin;
  model_.kinematics(s.q.head<kNq>(), s.qd.head<kNq>(), kin);
  out.payload_pose = kin.Xc;
  out.contact_force_N = contact_force(s.q, s.qd);
  out.kinetic_energy_J = 0.5 * s.qd.dot(M * s.qd);
  const double delta = p_.gripper.contact_gap_m - s.q(kSj);
  out.potential_energy_J = model_.elastic_energy(s.q.head<kNq>()) +
                           (delta > 0.0 ? 0.5 * p_.gripper.contact_stiffness_N_m * delta * delta : 0.0);
  out.momentum = (M * s.qd).head<3>();
}

}  // namespace flexarm
