// The actuators' hold (plant_sil/actuator_hold.hpp): fresh command -> normal, a late one within
// hold_ticks -> hold, none -> safe, and a recovery counted whenever normal comes back after the
// safe state, whichever way it came back.

#include <gtest/gtest.h>

#include <cstdint>

#include "actuator_hold.hpp"

namespace flexarm {
namespace {

constexpr std::int64_t kHold = 3;
constexpr double kRate = 1000.0;

ActuatorCommand command(std::int64_t k) {
  ActuatorCommand c;
  c.tick = k;
  c.t_s = static_cast<double>(k) / kRate;
  c.tau_Nm[0] = 0.1;
  c.tau_Nm[1] = 0.2;
  c.tau_Nm[2] = 0.3;
  c.fm_N[0] = 1.0;
  c.fm_N[1] = 2.0;
  c.uj_N = 5.0;
  return c;
}

// Runs ticks [from, to) with the command of tick k - lag each tick (lag < 0: none).
void fly(ActuatorHold& h, std::int64_t from, std::int64_t to, std::int64_t lag) {
  for (std::int64_t k = from; k < to; ++k) {
    if (lag < 0) {
      h.apply(k, nullptr, -1, false);
    } else {
      const ActuatorCommand c = command(k - lag);
      h.apply(k, &c, k - lag, false);
    }
  }
}

TEST(ActuatorHold, HoldsThenGoesSafeAfterHoldTicks) {
  ActuatorHold h(kHold, kRate);
  fly(h, 0, 10, 0);
  EXPECT_EQ(h.state(), ActuatorState::kNormal);
  fly(h, 10, 10 + kHold, -1);
  EXPECT_EQ(h.state(), ActuatorState::kHold);
  fly(h, 10 + kHold, 20, -1);
  EXPECT_EQ(h.state(), ActuatorState::kSafe);
  EXPECT_EQ(h.stats().held_ticks, kHold);
  EXPECT_EQ(h.stats().safe_ticks, 20 - 10 - kHold);
  EXPECT_EQ(h.stats().safe_entries, 1);
  EXPECT_EQ(h.stats().recoveries, 0);
}

TEST(ActuatorHold, ARecoveryIsCountedDirectFromSafe) {
  ActuatorHold h(kHold, kRate);
  fly(h, 0, 5, 0);
  fly(h, 5, 20, -1);
  fly(h, 20, 25, 0);
  EXPECT_EQ(h.state(), ActuatorState::kNormal);
  EXPECT_EQ(h.stats().recoveries, 1);
}

TEST(ActuatorHold, ARecoveryThroughHoldIsCountedOnceWhenNormalComesBack) {
  // A firmware back from a stall: its first command is late (hold), then it catches up.
  ActuatorHold h(kHold, kRate);
  fly(h, 0, 5, 0);
  fly(h, 5, 20, -1);
  ASSERT_EQ(h.state(), ActuatorState::kSafe);
  fly(h, 20, 22, 1);
  EXPECT_EQ(h.state(), ActuatorState::kHold);
  EXPECT_EQ(h.stats().recoveries, 0);
  fly(h, 22, 30, 0);
  EXPECT_EQ(h.state(), ActuatorState::kNormal);
  EXPECT_EQ(h.stats().recoveries, 1);
  EXPECT_EQ(h.stats().safe_entries, 1);
}

TEST(ActuatorHold, AHoldThatNeverWentSafeIsNoRecovery) {
  ActuatorHold h(kHold, kRate);
  fly(h, 0, 5, 0);
  fly(h, 5, 7, -1);
  fly(h, 7, 12, 0);
  EXPECT_EQ(h.stats().held_ticks, 2);
  EXPECT_EQ(h.stats().recoveries, 0);
  EXPECT_EQ(h.stats().safe_entries, 0);
}

TEST(ActuatorHold, TheSafeCommandIsFiniteAndStampedWithTheTick) {
  ActuatorHold h(kHold, kRate);
  const ActuatorCommand& c = h.apply(7, nullptr, -1, true);
  EXPECT_EQ(h.state(), ActuatorState::kSafe);
  EXPECT_TRUE(command_finite(c));
  EXPECT_EQ(c.tick, 7);
  EXPECT_EQ(h.stats().lost_fc_ticks, 1);
}

}  // namespace
}  // namespace flexarm
