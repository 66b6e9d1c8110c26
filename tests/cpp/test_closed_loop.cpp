// The paper scenario in process (controller + plant, no transport), 10 s: the bounds of
// the firmware-core issue, the SMC / NTSMC / AVSC comparisons, and bit-exact determinism.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"

namespace flexarm {
namespace {

struct RunSummary {
  double pos_err_max_after_0p6_mm = 0.0;
  double t_settle_1mm_s = 0.0;
  double fc_min_after_1s = 1e9, fc_max_after_1s = -1e9;
  double eta1_rms_2_10_mm = 0.0, eta1_max_2_10_mm = 0.0;
  double tau_tv_per_s = 0.0;
  double momentum_drift = 0.0;
  std::uint64_t digest = 0;  // FNV-1a over every sample and command, in order
};

void fnv(std::uint64_t& h, const void* p, std::size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 0x100000001b3ull;
  }
}

RunSummary run(TrackingLaw law, SwitchingKind sw, bool avsc, double duration = 10.0, bool regularized = true) {
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  EXPECT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  EXPECT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  cp.law = law;
  cp.switching.kind = sw;
  cp.avsc_enabled = avsc;
  cp.ntsmc.regularized = regularized;
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  EXPECT_TRUE(loop.ok());
  RunSummary r;
  r.digest = 0xcbf29ce484222325ull;
  const long long n = std::llround(duration * pc.scenario.rate_hz);
  double prev_tau[3] = {0, 0, 0};
  double eta_sq = 0.0;
  long eta_n = 0;
  PlantOutputs o;
  loop.plant().outputs(loop.state(), o);
  const Vec3 p0 = o.momentum;
  for (long long k = 0; k < n; ++k) {
    loop.step();
    const double t = pc.scenario.tick_time(k);
    const SensorSample& s = loop.sample();
    const ActuatorCommand& c = loop.command();
    fnv(r.digest, &s, sizeof s);
    fnv(r.digest, &c, sizeof c);
    loop.plant().outputs(loop.state_at_sample(), o);
    const Vec3 e = o.payload_pose - loop.telemetry().xc_des;  // truth, not the estimate
    const double pos_mm = 1e3 * std::hypot(e(0), e(1));
    if (t >= 0.6) r.pos_err_max_after_0p6_mm = std::max(r.pos_err_max_after_0p6_mm, pos_mm);
    if (pos_mm >= 1.0) r.t_settle_1mm_s = pc.scenario.tick_time(k + 1);
    if (t >= 1.0) {
      r.fc_min_after_1s = std::min(r.fc_min_after_1s, o.contact_force_N);
      r.fc_max_after_1s = std::max(r.fc_max_after_1s, o.contact_force_N);
    }
    if (t >= 2.0) {
      const double eta1_mm = 1e3 * loop.state_at_sample().q(kEta1);
      eta_sq += eta1_mm * eta1_mm;
      ++eta_n;
      r.eta1_max_2_10_mm = std::max(r.eta1_max_2_10_mm, std::abs(eta1_mm));
      for (int i = 0; i < 3; ++i) r.tau_tv_per_s += std::abs(c.tau_Nm[i] - prev_tau[i]);
    }
    r.momentum_drift = std::max(r.momentum_drift, (o.momentum - p0).cwiseAbs().maxCoeff());
    for (int i = 0; i < 3; ++i) prev_tau[i] = c.tau_Nm[i];
  }
  r.eta1_rms_2_10_mm = std::sqrt(eta_sq / static_cast<double>(std::max(1L, eta_n)));
  r.tau_tv_per_s /= (duration - 2.0);
  return r;
}

TEST(ClosedLoop, PaperScenarioMeetsTheBounds) {
  const RunSummary r = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true);
  EXPECT_LT(r.pos_err_max_after_0p6_mm, 1.0);
  EXPECT_GT(r.t_settle_1mm_s, 0.1);  // it did start off the trajectory (not vacuous)
  EXPECT_GT(r.fc_min_after_1s, 9.8);
  EXPECT_LT(r.fc_max_after_1s, 10.2);
  EXPECT_LT(r.momentum_drift, 1e-8);
}

TEST(ClosedLoop, AvscCutsFirstModeTenfold) {
  const RunSummary on = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true);
  const RunSummary off = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, false);
  EXPECT_GT(off.eta1_rms_2_10_mm, 10.0 * on.eta1_rms_2_10_mm);
  EXPECT_GT(off.eta1_max_2_10_mm, 10.0 * on.eta1_max_2_10_mm);
  EXPECT_LT(on.pos_err_max_after_0p6_mm, 1.0);  // tracking unchanged by the AVSC
  EXPECT_LT(off.pos_err_max_after_0p6_mm, 1.0);
}

TEST(ClosedLoop, NtsmcEffortWithinThreeTimesSmcSat) {
  const RunSummary ntsmc = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true);
  const RunSummary smc = run(TrackingLaw::kSmc, SwitchingKind::kSat, true);
  EXPECT_LT(ntsmc.tau_tv_per_s, 3.0 * smc.tau_tv_per_s);
  // NTSMC reaches 1 mm sooner than SMC (docs/model.md §5: ~0.45 s vs ~0.9 s).
  EXPECT_LT(ntsmc.t_settle_1mm_s, smc.t_settle_1mm_s);
  // The paper's law as written chatters at 1 kHz: far more torque variation.
  const RunSummary raw = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true, 10.0, false);
  EXPECT_GT(raw.tau_tv_per_s, 20.0 * ntsmc.tau_tv_per_s);
}

TEST(ClosedLoop, BitIdenticalAcrossRuns) {
  const RunSummary a = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true, 3.0);
  const RunSummary b = run(TrackingLaw::kNtsmc, SwitchingKind::kFuzzy, true, 3.0);
  EXPECT_EQ(a.digest, b.digest);
  const RunSummary c = run(TrackingLaw::kSmc, SwitchingKind::kSat, true, 3.0);
  EXPECT_NE(a.digest, c.digest);  // the digest sees the trajectory
}

TEST(ControllerConfig, ErrorsNameTheKey) {
  struct Case {
    const char* toml;
    const char* expect;
  } cases[] = {
      {"[controller]\nlaw = \"pid\"\n", "controller.law: 'pid' is not one of: ntsmc, smc"},
      {"[controller]\nswitching = \"tanh\"\n", "controller.switching: 'tanh' is not one of"},
      {"[controller.ntsmc]\np = 4\n", "p and q must be odd"},
      {"[controller.ntsmc]\np = 7\n", "q < p < 2q"},
      {"[controller.ntsmc]\nbeta = 1\n", "controller.ntsmc.beta: unknown key"},
      {"[controller.switching_term]\nfuzzy_centres = [0, 0, 0, 0, 0, 0, 0]\n", "strictly increasing"},
      {"[controller.grasp]\nuj_min_N = 50.0\n", "uj_min_N must be < uj_max_N"},
      {"[controller.limits]\ntau_max_Nm = [1, 2]\n", "expected an array of 3 numbers"},
      {"[controller]\nf1_hat_scale = -1\n", "controller.f1_hat_scale: value -1 out of range"},
  };
  for (const Case& c : cases) {
    ControllerParams cp;
    ConfigErrors errors;
    EXPECT_FALSE(load_controller_config_text(c.toml, cp, errors)) << c.toml;
    EXPECT_NE(errors.joined().find(c.expect), std::string::npos) << "got:\n" << errors.joined() << "for:\n" << c.toml;
  }
}

}  // namespace
}  // namespace flexarm
