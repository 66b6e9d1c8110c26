// Physics validation of the plant against invariants and independent references
// (docs/model.md §7): an independent point-cloud kinetic energy, finite-difference
// Christoffel symbols, momentum and energy conservation, analytic modal frequencies.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <random>
#include <vector>

#include "core/model/inverse_kinematics.hpp"
#include "plant.hpp"

namespace flexarm {
namespace {

constexpr double kPi = 3.14159265358979323846;

PlantParams undamped_params() {
  PlantParams p;
  p.modal_damping_ratio = 0.0;
  p.disturbances.enabled = false;
  p.gripper.hook_damping_Ns_m = 0.0;
  p.gripper.contact_damping_Ns_m = 0.0;
  return p;
}

// Initial state of the paper scenario: base [1.5, 0, 0] at rest, payload at Xc^d(0).
PlantState paper_initial_state(const PlantParams& p, const Vec2& eta0) {
  PlantState s;
  const Vec3 base(1.5, 0.0, 0.0);
  const IkResult ik = payload_inverse_kinematics(p.arm, base, Vec3(2.6, 4.0, 0.1), -1);
  EXPECT_TRUE(ik.ok);
  s.q.head<3>() = base;
  s.q.segment<3>(kTh1) = ik.theta;
  s.q.segment<2>(kEta1) = eta0;
  s.q(kSj) = 1.0;
  return s;
}

Vec9 random_state_vector(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec9 v;
  for (int i = 0; i < kNqPlant; ++i) v(i) = scale * u(rng);
  return v;
}

// ---- Independent reference: every mass element as a point, from geometry alone ----------
struct MassPoint {
  Vec2 r;
  double m;
};
struct Rotor {
  double angle;
  double inertia;
};

// Positions of mass elements of the whole system (beam discretized by Simpson's rule).
void mass_elements(const PlantParams& p, const Vec9& q, std::vector<MassPoint>& pts, std::vector<Rotor>& rot) {
  const ArmParams& a = p.arm;
  pts.clear();
  rot.clear();
  double phi[4];
  phi[0] = q(kThb);
  for (int i = 1; i < 4; ++i) phi[i] = phi[i - 1] + q(kThb + i);
  auto e = [&](int i) { return Vec2(std::cos(phi[i]), std::sin(phi[i])); };
  auto n = [&](int i) { return Vec2(-std::sin(phi[i]), std::cos(phi[i])); };
  const Vec2 rb(q(kXb), q(kYb));
  pts.push_back({rb, a.base_mass_kg});
  rot.push_back({phi[0], a.base_inertia_kgm2});
  const Vec2 O1 = rb + a.base_radius_m * n(0);
  const Vec2 O2 = O1 + a.link_length_m[0] * e(1);
  const Vec2 O3 = O2 + a.link_length_m[1] * e(2);
  pts.push_back({O1 + 0.5 * a.link_length_m[0] * e(1), a.link_mass_kg[0]});
  pts.push_back({O2 + 0.5 * a.link_length_m[1] * e(2), a.link_mass_kg[1]});
  const double L3 = a.link_length_m[2];
  rot.push_back({phi[1], a.link_mass_kg[0] * a.link_length_m[0] * a.link_length_m[0] / 12.0 + a.hub_inertia_kgm2[0]});
  rot.push_back({phi[2], a.link_mass_kg[1] * a.link_length_m[1] * a.link_length_m[1] / 12.0 + a.hub_inertia_kgm2[1]});
  rot.push_back({phi[3], a.hub_inertia_kgm2[2] + a.payload_inertia_kgm2});
  const int N = 2000;  // Simpson intervals
  const double rho = a.link_mass_kg[2] / L3;
  for (int k = 0; k <= N; ++k) {
    const double x = L3 * k / N;
    const double wgt = (k == 0 || k == N) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    const double w = std::sin(kPi * x / L3) * q(kEta1) + std::sin(2 * kPi * x / L3) * q(kEta2);
    pts.push_back({O3 + x * e(3) + w * n(3), rho * wgt * L3 / (3.0 * N)});
  }
  pts.push_back({O3 + (L3 + a.payload_radius_m) * e(3), a.payload_mass_kg});
  pts.push_back({O3 + (L3 + q(kSj)) * e(3), p.gripper.hook_mass_kg});
}

struct ReferenceMomenta {
  double T;
  Vec2 linear;
  double angular_about_base;
};

// Velocities by central differences of positions along qd.
ReferenceMomenta reference_momenta(const PlantParams& p, const Vec9& q, const Vec9& qd) {
  const double eps = 1e-6;
  std::vector<MassPoint> a, b;
  std::vector<Rotor> ra, rb;
  mass_elements(p, q + eps * qd, a, ra);
  mass_elements(p, q - eps * qd, b, rb);
  std::vector<MassPoint> c;
  std::vector<Rotor> rc;
  mass_elements(p, q, c, rc);
  ReferenceMomenta out{0.0, Vec2::Zero(), 0.0};
  const Vec2 base(q(kXb), q(kYb));
  for (size_t i = 0; i < c.size(); ++i) {
    const Vec2 v = (a[i].r - b[i].r) / (2 * eps);
    out.T += 0.5 * c[i].m * v.squaredNorm();
    out.linear += c[i].m * v;
    const Vec2 d = c[i].r - base;
    out.angular_about_base += c[i].m * (d.x() * v.y() - d.y() * v.x());
  }
  for (size_t i = 0; i < rc.size(); ++i) {
    const double w = (ra[i].angle - rb[i].angle) / (2 * eps);
    out.T += 0.5 * rc[i].inertia * w * w;
    out.angular_about_base += rc[i].inertia * w;
  }
  return out;
}

TEST(PlantPhysics, MassMatrixSymmetricPositiveDefinite) {
  const Plant plant(PlantParams{});
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    Vec9 q = random_state_vector(rng, 3.0);
    q.segment<2>(kEta1) *= 0.01;
    q(kSj) = 1.0 + 0.1 * q(kSj);
    Mat9 M;
    Vec9 h;
    plant.mass_and_bias(q, Vec9::Zero(), M, h);
    EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
    Eigen::SelfAdjointEigenSolver<Mat9> es(M);
    EXPECT_GT(es.eigenvalues().minCoeff(), 1e-3) << "trial " << trial;
  }
}

TEST(PlantPhysics, KineticEnergyAndMomentaMatchIndependentPointCloud) {
  const PlantParams params;
  const Plant plant(params);
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    Vec9 q = random_state_vector(rng, 2.0);
    q.segment<2>(kEta1) *= 0.05;
    q(kSj) = 1.0 + 0.1 * q(kSj);
    const Vec9 qd = random_state_vector(rng, 0.5);
    Mat9 M;
    Vec9 h;
    plant.mass_and_bias(q, qd, M, h);
    const ReferenceMomenta ref = reference_momenta(params, q, qd);
    const double T = 0.5 * qd.dot(M * qd);
    EXPECT_NEAR(T, ref.T, 1e-7 * std::max(1.0, ref.T)) << "trial " << trial;
    const Vec9 p = M * qd;
    // Central differences of positions with step 1e-6 carry ~1e-10 relative error.
    const double tol = 1e-9 * std::max(1.0, p.head<3>().cwiseAbs().maxCoeff());
    EXPECT_NEAR(p(0), ref.linear.x(), tol);
    EXPECT_NEAR(p(1), ref.linear.y(), tol);
    EXPECT_NEAR(p(2), ref.angular_about_base, tol);
  }
}

TEST(PlantPhysics, BiasMatchesFiniteDifferenceChristoffelSymbols) {
  const Plant plant(PlantParams{});
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    Vec9 q = random_state_vector(rng, 2.0);
    q.segment<2>(kEta1) *= 0.05;
    q(kSj) = 1.0 + 0.1 * q(kSj);
    const Vec9 qd = random_state_vector(rng, 1.0);
    // dM/dq_k by central differences.
    Mat9 dM[kNqPlant];
    const double eps = 1e-6;
    for (int k = 0; k < kNqPlant; ++k) {
      Mat9 Mp, Mm;
      Vec9 hh;
      Vec9 qp = q, qm = q;
      qp(k) += eps;
      qm(k) -= eps;
      plant.mass_and_bias(qp, Vec9::Zero(), Mp, hh);
      plant.mass_and_bias(qm, Vec9::Zero(), Mm, hh);
      dM[k] = (Mp - Mm) / (2 * eps);
    }
    Vec9 h_ref = Vec9::Zero();
    for (int i = 0; i < kNqPlant; ++i)
      for (int j = 0; j < kNqPlant; ++j)
        for (int k = 0; k < kNqPlant; ++k) h_ref(i) += (dM[k](i, j) - 0.5 * dM[i](j, k)) * qd(j) * qd(k);
    Mat9 M;
    Vec9 h;
    plant.mass_and_bias(q, qd, M, h);
    EXPECT_LT((h - h_ref).cwiseAbs().maxCoeff(), 1e-6 * std::max(1.0, h_ref.cwiseAbs().maxCoeff()))
        << "h = " << h.transpose() << "\nref = " << h_ref.transpose();
  }
}

TEST(PlantPhysics, PayloadPoseAtInitialState) {
  const PlantParams params;
  const Plant plant(params);
  const PlantState s = paper_initial_state(params, Vec2::Zero());
  PlantOutputs out;
  plant.outputs(s, out);
  EXPECT_NEAR(out.payload_pose(0), 2.6, 1e-12);
  EXPECT_NEAR(out.payload_pose(1), 4.0, 1e-12);
  EXPECT_NEAR(out.payload_pose(2), 0.1, 1e-12);
  // The elbow branch of docs/model.md §5.
  EXPECT_NEAR(s.q(kTh1), 2.972021, 5e-6);
  EXPECT_NEAR(s.q(kTh2), -1.697440, 5e-6);
  EXPECT_NEAR(s.q(kTh3), -1.174582, 5e-6);
}

// omega^2 of the modes: eigenvalues of (M^-1)_ee K for the free coordinates `free`.
Eigen::Vector2d modal_frequencies(const Mat9& M, const ArmModel& model, const std::vector<int>& free) {
  const int n = static_cast<int>(free.size());
  Eigen::MatrixXd Mr(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Mr(i, j) = M(free[i], free[j]);
  const Eigen::MatrixXd Minv = Mr.inverse();
  Eigen::Matrix2d A;
  int e0 = -1;
  for (int i = 0; i < n; ++i)
    if (free[i] == kEta1) e0 = i;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) A(i, j) = Minv(e0 + i, e0 + j) * model.modal_stiffness(j);
  Eigen::EigenSolver<Eigen::Matrix2d> es(A);
  Eigen::Vector2d w(std::sqrt(es.eigenvalues()(0).real()), std::sqrt(es.eigenvalues()(1).real()));
  if (w(0) > w(1)) std::swap(w(0), w(1));
  return w;
}

TEST(PlantPhysics, ModalFrequenciesMatchReference) {
  const PlantParams params;
  const Plant plant(params);
  const PlantState s = paper_initial_state(params, Vec2::Zero());
  // The 8 arm coordinates alone (hook excluded), from the shared model.
  ArmKinematics kin;
  ArmDynamicsTerms dyn;
  plant.model().kinematics(s.q.head<kNq>(), Vec8::Zero(), kin);
  plant.model().dynamics(s.q.head<kNq>(), Vec8::Zero(), kin, dyn);
  Mat9 M8 = Mat9::Identity();
  M8.topLeftCorner<kNq, kNq>() = dyn.M;
  // Beam alone (pinned-pinned, analytic): omega_i = (i pi / L)^2 sqrt(EI / rho).
  EXPECT_NEAR(std::sqrt(plant.model().modal_stiffness(0) / 1.0), 34.894, 1e-3);
  EXPECT_NEAR(std::sqrt(plant.model().modal_stiffness(1) / 1.0), 139.577, 1e-3);
  const Eigen::Vector2d free8 = modal_frequencies(M8, plant.model(), {0, 1, 2, 3, 4, 5, 6, 7});
  EXPECT_NEAR(free8(0), 37.312, 1e-3);
  EXPECT_NEAR(free8(1), 140.499, 1e-3);
  const Eigen::Vector2d locked = modal_frequencies(M8, plant.model(), {0, 1, 2, 6, 7});
  EXPECT_NEAR(locked(0), 34.908, 1e-3);
  EXPECT_NEAR(locked(1), 139.632, 1e-3);
  // With the hook mass: the plant's 9 coordinates.
  Mat9 M;
  Vec9 h;
  plant.mass_and_bias(s.q, Vec9::Zero(), M, h);
  const Eigen::Vector2d with_hook = modal_frequencies(M, plant.model(), {0, 1, 2, 3, 4, 5, 6, 7, 8});
  EXPECT_NEAR(with_hook(0), 37.3105, 1e-3);
  EXPECT_NEAR(with_hook(1), 140.4937, 1e-3);
}

TEST(PlantPhysics, MomentumConservedWithRandomInputsAndDisturbances) {
  PlantParams params;  // disturbances on, damping on: all internal
  const Plant plant(params);
  PlantState s = paper_initial_state(params, Vec2(0.01, 0.002));
  PlantOutputs out;
  plant.outputs(s, out);
  const Vec3 p0 = out.momentum;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> grip(0.0, 20.0);
  double max_lin = 0.0, max_ang = 0.0;
  for (int k = 0; k < 5000; ++k) {
    PlantInput in;
    in.tau_Nm = 5.0 * Vec3(u(rng), u(rng), u(rng));
    in.fm_N = 0.5 * Vec2(u(rng), u(rng));
    in.uj_N = grip(rng);
    plant.step(s, in, k);
    plant.outputs(s, out);
    max_lin = std::max(max_lin, (out.momentum.head<2>() - p0.head<2>()).norm());
    max_ang = std::max(max_ang, std::abs(out.momentum(2) - p0(2)));
  }
  EXPECT_LT(max_lin, 1e-9);
  EXPECT_LT(max_ang, 1e-9);
  // The run actually moved the arm (the test is not vacuous).
  EXPECT_GT(std::abs(s.qd(kTh1)) + std::abs(s.qd(kTh2)) + std::abs(s.qd(kTh3)), 1e-3);
}

// Max relative energy drift over 5 s, undamped, tau = 0, from eta0 = [0.01, 0.002] m.
double free_energy_drift(int substeps) {
  PlantParams params = undamped_params();
  params.substeps = substeps;
  const Plant plant(params);
  PlantState s = paper_initial_state(params, Vec2(0.01, 0.002));
  PlantOutputs out;
  plant.outputs(s, out);
  const double E0 = out.kinetic_energy_J + out.potential_energy_J;
  double max_rel = 0.0;
  for (int k = 0; k < 5000; ++k) {
    plant.step(s, PlantInput{}, k);
    plant.outputs(s, out);
    max_rel = std::max(max_rel, std::abs(out.kinetic_energy_J + out.potential_energy_J - E0) / E0);
  }
  return max_rel;
}

// RK4 damps an oscillator by (omega h)^6 / 72 in energy per step, so for mode 2
// (140.5 rad/s, ~40 % of E0 here) the drift at h = 5e-4 is ~6.6e-6 and falls as h^5
// (docs/model.md, "Decisions flexarm took": energy-drift figure). A wrong EOM drifts at O(1) instead.
TEST(PlantPhysics, EnergyDriftUndampedIsRk4Truncation) {
  const double d2 = free_energy_drift(2);  // h = 5e-4
  const double d4 = free_energy_drift(4);  // h = 2.5e-4
  EXPECT_LT(d2, 1e-5);
  EXPECT_LT(d4, 1e-6);
  EXPECT_GT(d2 / d4, 25.0);  // fifth order: 2^5 = 32
  EXPECT_LT(d2 / d4, 40.0);
  // The analytic RK4 prediction for the energy held by the modes (within 20 %).
  const double w1 = 37.312, w2 = 140.499, h = 5e-4;
  const ArmModel model{ArmParams{}};
  const double e1 = 0.5 * model.modal_stiffness(0) * 1e-4, e2 = 0.5 * model.modal_stiffness(1) * 4e-6;
  const double predicted = (e1 * std::pow(w1 * h, 6) + e2 * std::pow(w2 * h, 6)) / 72.0 * 1e4 / (e1 + e2);
  EXPECT_NEAR(d2, predicted, 0.2 * predicted);
}

// Driven: E - E0 equals the work of the actuators, integrated independently as power.
double driven_energy_error(int substeps, double& energy_scale) {
  PlantParams params = undamped_params();
  params.substeps = substeps;
  const Plant plant(params);
  PlantState d = paper_initial_state(params, Vec2(0.01, 0.002));
  PlantOutputs out;
  plant.outputs(d, out);
  const double E0 = out.kinetic_energy_J + out.potential_energy_J;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double max_err = 0.0;
  energy_scale = E0;
  for (int k = 0; k < 5000; ++k) {
    PlantInput in;
    in.tau_Nm = 5.0 * Vec3(u(rng), u(rng), u(rng));
    in.fm_N = 0.5 * Vec2(u(rng), u(rng));
    in.uj_N = 10.0 + 2.0 * u(rng);
    plant.step(d, in, k);
    plant.outputs(d, out);
    const double E = out.kinetic_energy_J + out.potential_energy_J;
    energy_scale = std::max(energy_scale, E);
    max_err = std::max(max_err, std::abs(E - E0 - d.work_actuators_J));
  }
  EXPECT_GT(std::abs(d.work_actuators_J), 1e-2);  // the inputs did real work
  return max_err;
}

TEST(PlantPhysics, EnergyChangeEqualsActuatorWork) {
  double scale = 0.0;
  const double err2 = driven_energy_error(2, scale);
  EXPECT_LT(err2, 1e-3 * scale);
  const double err8 = driven_energy_error(8, scale);
  EXPECT_LT(err8, 1e-5 * scale);
}

TEST(PlantPhysics, DissipationAccountedWithDisturbancesAndDamping) {
  PlantParams params;  // everything on
  const Plant plant(params);
  PlantState s = paper_initial_state(params, Vec2(0.01, 0.002));
  PlantOutputs out;
  plant.outputs(s, out);
  const double E0 = out.kinetic_energy_J + out.potential_energy_J;
  for (int k = 0; k < 2000; ++k) {
    PlantInput in;
    in.uj_N = 10.0;
    in.tau_Nm = Vec3(0.3, -0.2, 0.1);
    plant.step(s, in, k);
  }
  plant.outputs(s, out);
  const double E = out.kinetic_energy_J + out.potential_energy_J;
  EXPECT_LT(s.work_nonconservative_J, 0.0);  // damping and friction only remove energy
  EXPECT_NEAR(E - E0, s.work_actuators_J + s.work_nonconservative_J, 1e-6 * std::max(1.0, E0));
}

TEST(PlantPhysics, ContactLaw) {
  const PlantParams params;
  const Plant plant(params);
  Vec9 q = Vec9::Zero(), qd = Vec9::Zero();
  q(kSj) = 1.0;
  EXPECT_EQ(plant.contact_force(q, qd), 0.0);  // just touching
  q(kSj) = 1.001;
  EXPECT_EQ(plant.contact_force(q, qd), 0.0);  // separated
  q(kSj) = 0.999;
  EXPECT_NEAR(plant.contact_force(q, qd), 10.0, 1e-9);  // kc * 1 mm
  qd(kSj) = -0.01;  // closing: damping adds
  EXPECT_NEAR(plant.contact_force(q, qd), 10.7, 1e-9);
  qd(kSj) = 0.2;  // opening fast: force clipped at zero, never pulls
  EXPECT_EQ(plant.contact_force(q, qd), 0.0);
}

TEST(PlantPhysics, SqueezeReachesCommandedForce) {
  PlantParams params;
  const Plant plant(params);
  PlantState s = paper_initial_state(params, Vec2::Zero());
  PlantInput in;
  in.uj_N = 12.5;  // kg = 0.8 -> 10 N squeeze at equilibrium
  for (int k = 0; k < 3000; ++k) plant.step(s, in, k);
  EXPECT_NEAR(plant.contact_force(s.q, s.qd), 10.0, 1e-3);
}

}  // namespace
}  // namespace flexarm
