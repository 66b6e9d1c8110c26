// The controller's payload-space model against independent references: finite
// differences of the payload pose, the paper's partitioned A_k, and the composite law's
// exact cancellation (Xc_dd = f1 + u1) evaluated through the full equations of motion.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "core/control/onboard_model.hpp"
#include "plant_config.hpp"

namespace flexarm {
namespace {

struct Fixture {
  PlantConfig cfg;
  PlantState state;
  SensorSample sample;
  Fixture(std::uint64_t seed) {
    ConfigErrors errors;
    EXPECT_TRUE(load_plant_config("", cfg, errors));
    std::string err;
    EXPECT_TRUE(make_initial_state(cfg, state, err));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < kNq; ++i) {
      state.q(i) += (i >= kEta1 ? 0.01 : 0.2) * u(rng);
      state.qd(i) = (i >= kEta1 ? 0.05 : 0.3) * u(rng);
    }
    const Plant plant(cfg.params);
    SensorModel(cfg.sensors).measure(plant, state, 0, 0.0, sample);
  }
};

Vec8 accelerations(const ArmModel& arm, const OnboardModel& om, const Vec8& q, const Vec8& qd, const Vec3& tau,
                   const Vec2& fm) {
  ArmKinematics kin;
  ArmDynamicsTerms dyn;
  arm.kinematics(q, qd, kin);
  arm.dynamics(q, qd, kin, dyn);
  Vec8 Q = Vec8::Zero();
  Q.segment<3>(kTh1) = tau;
  for (int i = 0; i < 2; ++i)
    Q(kEta1 + i) = fm(i) - arm.modal_stiffness(i) * q(kEta1 + i) - om.modal_damping(i) * qd(kEta1 + i);
  return dyn.M.llt().solve(Q - dyn.h);
}

Vec3 payload_pose(const ArmModel& arm, const Vec8& q) {
  ArmKinematics kin;
  arm.kinematics(q, Vec8::Zero(), kin);
  return kin.Xc;
}

TEST(OnboardModel, F1MatchesFiniteDifferenceOfPayloadPose) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Fixture f(seed);
    const OnboardModel om(f.cfg.params.arm, 0.005);
    PayloadSpaceModel m;
    om.evaluate(f.sample, m);
    const Vec8 qdd = accelerations(om.arm(), om, m.q, m.qd, Vec3::Zero(), Vec2::Zero());
    const double h = 1e-4;
    auto q_at = [&](double t) { return Vec8(m.q + t * m.qd + 0.5 * t * t * qdd); };
    const Vec3 xdd_fd = (payload_pose(om.arm(), q_at(h)) - 2.0 * payload_pose(om.arm(), q_at(0.0)) +
                         payload_pose(om.arm(), q_at(-h))) / (h * h);
    EXPECT_LT((m.f1 - xdd_fd).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, m.f1.norm())) << m.f1.transpose();
    const Vec3 xd_fd = (payload_pose(om.arm(), m.q + h * m.qd) - payload_pose(om.arm(), m.q - h * m.qd)) / (2 * h);
    EXPECT_LT((m.Xc_dot - xd_fd).cwiseAbs().maxCoeff(), 1e-7);
  }
}

TEST(OnboardModel, AkTwoWaysAgreeAndN2IsIdentity) {
  for (std::uint64_t seed : {4u, 5u, 6u}) {
    Fixture f(seed);
    const OnboardModel om(f.cfg.params.arm, 0.005);
    PayloadSpaceModel m;
    om.evaluate(f.sample, m);
    const Mat3 Ak_part = OnboardModel::partitioned_A_k(m);
    EXPECT_LT((m.A_k - Ak_part).cwiseAbs().maxCoeff(), 1e-9 * m.A_k.cwiseAbs().maxCoeff());
    // Model P: the modal rows carry unit modal mass after base elimination.
    EXPECT_LT((m.N2 - Mat2::Identity()).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(OnboardModel, CompositeLawCancelsExactly) {
  // tau = A_k u1 + H2 N2^-1 F_m with F_m on the eta rows gives Xc_dd = f1 + u1 for any
  // u1, F_m, and the eta rows follow N1 Xc_dd + N2 eta_dd + v_eta + C eta_d + K eta = F_m.
  Fixture f(7);
  const OnboardModel om(f.cfg.params.arm, 0.005);
  PayloadSpaceModel m;
  om.evaluate(f.sample, m);
  const Vec3 u1(0.3, -0.7, 0.2);
  const Vec2 fm(1.5, -0.4);
  const Vec3 tau = m.A_k * u1 + m.H2 * (m.N2.inverse() * fm);
  const Vec8 qdd = accelerations(om.arm(), om, m.q, m.qd, tau, fm);
  ArmKinematics kin;
  om.arm().kinematics(m.q, m.qd, kin);
  const Vec3 xdd = kin.Jc * qdd + kin.Jc_dot_qd;
  EXPECT_LT((xdd - (m.f1 + u1)).cwiseAbs().maxCoeff(), 1e-9);
  Vec2 Keta, Ceta;
  for (int i = 0; i < 2; ++i) {
    Keta(i) = om.arm().modal_stiffness(i) * m.q(kEta1 + i);
    Ceta(i) = om.modal_damping(i) * m.qd(kEta1 + i);
  }
  const Vec2 residual = m.N1 * xdd + m.N2 * qdd.segment<2>(kEta1) + m.v_eta + Ceta + Keta - fm;
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-8);
  // With the paper's sign (tau = A_k u1 - H2 F_m) the payload would be disturbed.
  const Vec3 tau_wrong = m.A_k * u1 - m.H2 * (m.N2.inverse() * fm);
  const Vec8 qdd_wrong = accelerations(om.arm(), om, m.q, m.qd, tau_wrong, fm);
  EXPECT_GT((kin.Jc * qdd_wrong + kin.Jc_dot_qd - (m.f1 + u1)).norm(), 1e-3);
}

}  // namespace
}  // namespace flexarm
