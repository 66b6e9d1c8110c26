// Each control law against hand-derived values (docs/model.md §4-§6).

#include <gtest/gtest.h>

#include <cmath>

#include "core/control/avsc.hpp"
#include "core/control/grasp_force_loop.hpp"
#include "core/control/sliding_mode_laws.hpp"
#include "core/control/switching_law.hpp"

namespace flexarm {
namespace {

TEST(Sig, NegativeArgumentsKeepTheirSign) {
  EXPECT_NEAR(sig_pow(-8.0, 1.0 / 3.0), -2.0, 1e-15);
  EXPECT_NEAR(sig_pow(8.0, 1.0 / 3.0), 2.0, 1e-15);
  EXPECT_NEAR(sig_pow(-0.125, 5.0 / 3.0), -std::pow(0.125, 5.0 / 3.0), 1e-16);
  EXPECT_EQ(sig_pow(0.0, 1.0 / 3.0), 0.0);
  EXPECT_FALSE(std::isnan(sig_pow(-1e-300, 1.0 / 3.0)));
}

TEST(Switching, SatAndSgn) {
  EXPECT_EQ(sat(0.5), 0.5);
  EXPECT_EQ(sat(2.0), 1.0);
  EXPECT_EQ(sat(-7.0), -1.0);
  EXPECT_EQ(sgn(0.0), 0.0);
  EXPECT_EQ(sgn(-3.0), -1.0);
}

TEST(Fuzzy, UniformRuleBaseEqualsMinusSat) {
  const FuzzyRuleBase uniform;
  for (int i = -3000; i <= 3000; ++i) {
    const double x = i * 1e-3;
    EXPECT_NEAR(fuzzy_switching(uniform, x), -sat(x), 1e-15) << "s_hat = " << x;
  }
}

TEST(Fuzzy, MembershipsAreTrianglesWithShoulders) {
  const FuzzyRuleBase r;
  EXPECT_EQ(fuzzy_membership(r, 3, 0.0), 1.0);              // ZO peak
  EXPECT_NEAR(fuzzy_membership(r, 3, 1.0 / 6.0), 0.5, 1e-15);
  EXPECT_EQ(fuzzy_membership(r, 3, 0.5), 0.0);
  EXPECT_EQ(fuzzy_membership(r, 0, -5.0), 1.0);              // NB shoulder
  EXPECT_EQ(fuzzy_membership(r, 6, 5.0), 1.0);               // PB shoulder
  EXPECT_EQ(fuzzy_membership(r, 6, -5.0), 0.0);
}

TEST(Fuzzy, ReshapedRuleBaseDiffersAsIntended) {
  // Stronger small-error action: NS/PS singletons at +-0.6 instead of +-1/3.
  FuzzyRuleBase r;
  r.output[2] = 0.6;
  r.output[4] = -0.6;
  EXPECT_NEAR(fuzzy_switching(r, 1.0 / 3.0), -0.6, 1e-15);   // at the PS centre
  EXPECT_NEAR(fuzzy_switching(r, 1.0 / 6.0), -0.3, 1e-15);   // halfway ZO-PS: mean of 0 and -0.6
  EXPECT_NEAR(fuzzy_switching(r, -1.0 / 3.0), 0.6, 1e-15);
  EXPECT_NEAR(fuzzy_switching(r, 2.0), -1.0, 1e-15);         // saturation kept
  EXPECT_LT(fuzzy_switching(r, 0.2), -sat(0.2));             // more aggressive than sat
  // Narrower ZO set: a dead-zone-free but steeper centre.
  FuzzyRuleBase narrow;
  const char* why = nullptr;
  EXPECT_TRUE(fuzzy_rule_base_valid(narrow, &why));
  narrow.half_width[3] = 0.01;  // ZO no longer reaches NS/PS: a gap with no rule firing
  narrow.half_width[2] = narrow.half_width[4] = 0.1;
  EXPECT_FALSE(fuzzy_rule_base_valid(narrow, &why));
}

TEST(Switching, TermSignsAndScaling) {
  SwitchingParams p;
  p.Ks = 5.0;
  p.delta = 0.05;
  const Eigen::Vector3d s(0.01, -0.2, 0.0);
  p.kind = SwitchingKind::kSgn;
  EXPECT_TRUE(switching_term(p, s).isApprox(Eigen::Vector3d(-5.0, 5.0, 0.0)));
  p.kind = SwitchingKind::kSat;
  EXPECT_NEAR(switching_term(p, s)(0), -5.0 * 0.2, 1e-14);
  EXPECT_NEAR(switching_term(p, s)(1), 5.0, 1e-14);
  p.kind = SwitchingKind::kFuzzy;
  EXPECT_NEAR(switching_term(p, s)(0), -1.0, 1e-14);
}

TrackingError sample_error() {
  TrackingError te;
  te.e = Eigen::Vector3d(0.002, -0.001, 0.0005);
  te.e_dot = Eigen::Vector3d(0.008, -0.027, 0.0);
  te.xdd_des = Eigen::Vector3d(-0.4, 0.1, 0.2);
  te.f1_hat = Eigen::Vector3d(1.0, -2.0, 0.5);
  return te;
}

TEST(Smc, HandDerived) {
  const TrackingError te = sample_error();
  SmcParams p;  // K1 = 10/6
  SwitchingParams sw;
  sw.kind = SwitchingKind::kSat;
  const SlidingModeOutput o = smc_law(te, p, sw);
  const double k1 = 10.0 / 6.0;
  const double s0 = 0.008 + k1 * 0.002;  // 0.011333...
  EXPECT_NEAR(o.s(0), s0, 1e-15);
  // u1 = -f1_hat + xdd - K1 e_dot - Ks sat(s / delta); s0 / 0.05 = 0.2267 -> linear
  EXPECT_NEAR(o.u1(0), -1.0 - 0.4 - k1 * 0.008 - 5.0 * s0 / 0.05, 1e-13);
  const double s1 = -0.027 - k1 * 0.001;
  EXPECT_NEAR(o.u1(1), 2.0 + 0.1 + k1 * 0.027 - 5.0 * sat(s1 / 0.05), 1e-13);
}

TEST(Ntsmc, CorrectedLawHandDerived) {
  const TrackingError te = sample_error();
  NtsmcParams p;  // p = 5, q = 3, Ke = 2
  p.regularized = false;
  SwitchingParams sw;
  sw.kind = SwitchingKind::kSat;
  const SlidingModeOutput o = ntsmc_law(te, p, sw);
  // s = e + Ke^-1 sig(e_dot)^(5/3): 0.008^(5/3) = 0.00032, (-0.027)^(5/3) = -0.00243
  EXPECT_NEAR(o.s(0), 0.002 + 0.5 * 0.00032, 1e-15);
  EXPECT_NEAR(o.s(1), -0.001 - 0.5 * 0.00243, 1e-15);
  // F2 = (q/p) Ke sig(e_dot)^(1/3) = 1.2 * [0.2, -0.3, 0]
  const Eigen::Vector3d F2(1.2 * 0.2, -1.2 * 0.3, 0.0);
  const Eigen::Vector3d sw_term = switching_term(sw, o.s);
  const Eigen::Vector3d expect = -te.f1_hat + te.xdd_des - F2 + sw_term;
  EXPECT_LT((o.u1 - expect).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_EQ(o.u1(2), -0.5 + 0.2 + sw_term(2));  // e_dot = 0: F2 is 0, not NaN
}

TEST(Ntsmc, RegularizedLawBoundsTheGainNearZero) {
  NtsmcParams p;  // regularized, eps = 1e-4
  SwitchingParams sw;
  sw.Ks = 0.0;  // isolate F2
  TrackingError te;
  te.e.setZero();
  te.xdd_des.setZero();
  te.f1_hat.setZero();
  te.e_dot = Eigen::Vector3d(1e-6, 0.008, -1e-9);
  const SlidingModeOutput o = ntsmc_law(te, p, sw);
  // F2 = 1.2 e_dot (|e_dot| + eps)^(-2/3)
  EXPECT_NEAR(o.u1(0), -1.2 * 1e-6 * std::pow(1e-6 + 1e-4, -2.0 / 3.0), 1e-18);
  EXPECT_NEAR(o.u1(1), -1.2 * 0.008 * std::pow(0.008 + 1e-4, -2.0 / 3.0), 1e-15);
  // Gain dF2/de_dot at 0 is 1.2 eps^(-2/3) ~ 557, finite; the unregularized one diverges.
  NtsmcParams raw = p;
  raw.regularized = false;
  const double g_reg = -ntsmc_law(te, p, sw).u1(2) / te.e_dot(2);
  const double g_raw = -ntsmc_law(te, raw, sw).u1(2) / te.e_dot(2);
  EXPECT_NEAR(g_reg, 1.2 * std::pow(1e-4, -2.0 / 3.0), 1.0);
  EXPECT_GT(g_raw, 100.0 * g_reg);
}

TEST(GraspForceLoop, IntegratesAndSaturatesWithoutWindup) {
  GraspParams p;  // Fd = 10, KI = 5, [0, 40]
  GraspState st;
  const double dt = 1e-3;
  // No contact yet: Fc = 0, error -10 per step -> uj = 10 + 5 * 10 * k dt.
  double uj = 0.0;
  for (int k = 1; k <= 100; ++k) uj = grasp_force_step(p, st, 0.0, dt);
  EXPECT_NEAR(uj, 10.0 + 5.0 * 10.0 * 0.1, 1e-12);
  // Long without contact: output saturates at 40 and the integral stops growing.
  for (int k = 0; k < 5000; ++k) uj = grasp_force_step(p, st, 0.0, dt);
  EXPECT_EQ(uj, 40.0);
  const double frozen = st.integral_Ns;
  EXPECT_NEAR(frozen, -(40.0 - 10.0) / 5.0, 0.05);
  // Contact force now above target: the output must leave saturation immediately.
  uj = grasp_force_step(p, st, 12.0, dt);
  EXPECT_LT(uj, 40.0);
  EXPECT_NEAR(uj, 10.0 - 5.0 * (frozen + 2.0 * dt), 1e-9);
  // At the target, the output holds.
  const double held = grasp_force_step(p, st, 10.0, dt);
  EXPECT_EQ(held, grasp_force_step(p, st, 10.0, dt));
}

TEST(Avsc, ModalForceAndJointFeedForwardHandDerived) {
  AvscGain G;
  G << 0.1, 0.0, 2.0, 0.0, 0.0, 0.2, 0.0, 1.0;
  PayloadSpaceModel m;
  m.q.setZero();
  m.qd.setZero();
  m.q(kEta1) = 0.01;
  m.q(kEta2) = -0.002;
  m.qd(kEta1) = 0.3;
  m.qd(kEta2) = 0.1;
  m.N1 << 1.0, 0.0, 0.5, 0.0, 2.0, 0.0;
  m.N2 << 2.0, 0.0, 0.0, 4.0;
  m.v_eta = Vec2(0.1, -0.2);
  m.H2 << 1.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  const Vec3 xdd(0.4, -0.1, 0.2);
  const AvscOutput o = avsc_step(G, m, xdd);
  const Vec2 u2(-(0.1 * 0.01 + 2.0 * 0.3), -(0.2 * -0.002 + 1.0 * 0.1));
  EXPECT_NEAR(o.u2(0), u2(0), 1e-15);
  EXPECT_NEAR(o.u2(1), u2(1), 1e-15);
  // F_m = u2 + N2^-1 (N1 xdd + v_eta) = u2 + [(0.4 + 0.1 + 0.1)/2, (-0.2 - 0.2)/4]
  EXPECT_NEAR(o.fm(0), u2(0) + 0.3, 1e-15);
  EXPECT_NEAR(o.fm(1), u2(1) - 0.1, 1e-15);
  // tau = H2 N2^-1 F_m
  const Vec2 y(o.fm(0) / 2.0, o.fm(1) / 4.0);
  EXPECT_NEAR(o.tau(0), y(0), 1e-15);
  EXPECT_NEAR(o.tau(1), y(1), 1e-15);
  EXPECT_NEAR(o.tau(2), y(0) + y(1), 1e-15);
}

TEST(Avsc, DesignHashIsSensitiveToEveryInput) {
  const AvscDesign base;
  const std::uint64_t h0 = avsc_design_hash(base);
  double AvscDesign::*scalars[] = {&AvscDesign::modal_damping_ratio, &AvscDesign::link3_EI_Nm2,
                                   &AvscDesign::link3_mass_kg, &AvscDesign::link3_length_m};
  for (auto member : scalars) {
    AvscDesign d = base;
    d.*member *= 1.0000001;
    EXPECT_NE(avsc_design_hash(d), h0);
  }
  AvscDesign w = base;
  w.W_diag[3] = 6.5;
  EXPECT_NE(avsc_design_hash(w), h0);
  AvscDesign r = base;
  r.R_diag[0] = 1.0;
  EXPECT_NE(avsc_design_hash(r), h0);
}

}  // namespace
}  // namespace flexarm
