// The core's own elementary functions (firmware/core/math) on the controller step's real
// arguments, along the paper scenario: each agrees with libm to 2 ulp (both are within 1 ulp
// of the exact value: tests/py/test_reproducible_math.py measures ours), so the step computes the same
// law as before, only reproducibly. The closed-loop bounds are test_closed_loop's.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/math/reproducible_math.hpp"

namespace flexarm {
namespace {

// Distance in ulps between two finite doubles of the same sign region (ordered bit patterns).
std::int64_t ulps_apart(double a, double b) {
  auto ordered = [](double x) {
    std::int64_t i;
    std::memcpy(&i, &x, sizeof i);
    return i < 0 ? std::numeric_limits<std::int64_t>::min() - i : i;
  };
  const std::int64_t d = ordered(a) - ordered(b);
  return d < 0 ? -d : d;
}

TEST(ReproducibleMath, AgreesWithLibmOnTheStepsArgumentsAlongThePaperScenario) {
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  ASSERT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  ASSERT_TRUE(loop.ok()) << loop.error();
  const double r = static_cast<double>(cp.ntsmc.p) / cp.ntsmc.q;
  std::int64_t worst_trig = 0, worst_pow = 0;
  int nonzero_rates = 0;
  for (int k = 0; k < 3000; ++k) {
    loop.step();
    const SensorSample& s = loop.sample();
    double phi = s.base_pose[2];
    double angles[5] = {phi, 0, 0, 0, cp.scenario.traj_omega_rad_s * s.t_s};
    for (int i = 0; i < 3; ++i) angles[i + 1] = phi += s.joint_angle[i];
    for (const double a : angles) {
      const reproducible::SinCos sc = reproducible::sincos(a);
      worst_trig = std::max({worst_trig, ulps_apart(sc.s, std::sin(a)), ulps_apart(sc.c, std::cos(a))});
    }
    for (int i = 0; i < 3; ++i) {
      const double ed = std::abs(loop.telemetry().err_dot(i));
      nonzero_rates += ed > 0.0;
      worst_pow = std::max({worst_pow, ulps_apart(reproducible::pow_pos(ed, r), std::pow(ed, r)),
                            ulps_apart(reproducible::pow_pos(ed + cp.ntsmc.eps, 1.0 - r), std::pow(ed + cp.ntsmc.eps, 1.0 - r))});
    }
  }
  EXPECT_GT(nonzero_rates, 8000);
  EXPECT_LE(worst_trig, 2);
  EXPECT_LE(worst_pow, 2);
}

TEST(ReproducibleMath, SigPowKeepsTheSignAndIsThePowerOfTheMagnitude) {
  EXPECT_EQ(sig_pow(-0.25, 5.0 / 3.0), -reproducible::pow_pos(0.25, 5.0 / 3.0));
  EXPECT_EQ(sig_pow(0.25, 5.0 / 3.0), reproducible::pow_pos(0.25, 5.0 / 3.0));
  EXPECT_EQ(sig_pow(0.0, 5.0 / 3.0), 0.0);
  EXPECT_EQ(reproducible::pow_pos(8.0, 1.0 / 3.0), 2.0);  // exact results come out exact
  EXPECT_EQ(reproducible::pow_pos(4.0, 1.5), 8.0);
  EXPECT_EQ(reproducible::pow_pos(0.25, -0.5), 2.0);
}

}  // namespace
}  // namespace flexarm
