// The nodes' verdict on a SYNC (plant_sil/can_arm_nodes.hpp, CanArmNodes::judge_sync;
// docs/can.md, "Plausibility"): the next tick is taken, the tick answered is a duplicate, an
// earlier one stale, and one that cannot be the next implausible (lockstep: not answered + 1;
// real time: beyond the ticks elapsed since START plus kRealtimeSyncLeadTicks).

#include <gtest/gtest.h>

#include "can_arm_nodes.hpp"

namespace flexarm {
namespace {

using V = CanArmNodes::SyncVerdict;
constexpr std::int64_t kLead = CanArmNodes::kRealtimeSyncLeadTicks;

V lockstep(std::int64_t j, std::int64_t answered) { return CanArmNodes::judge_sync(j, answered, true, 0); }
V realtime(std::int64_t j, std::int64_t answered, std::int64_t elapsed) {
  return CanArmNodes::judge_sync(j, answered, false, elapsed);
}

TEST(CanSyncPlausibility, LockstepTakesExactlyTheNextTick) {
  EXPECT_EQ(lockstep(0, -1), V::kNext);  // SYNC 0 first
  EXPECT_EQ(lockstep(1, -1), V::kImplausible);
  EXPECT_EQ(lockstep(101, 100), V::kNext);
  EXPECT_EQ(lockstep(100, 100), V::kDuplicate);  // a retransmitted copy, or a forged one of that tick
  EXPECT_EQ(lockstep(99, 100), V::kStale);
  EXPECT_EQ(lockstep(102, 100), V::kImplausible);
  EXPECT_EQ(lockstep(5100, 100), V::kImplausible);  // the forger's tick from the future
  EXPECT_EQ(lockstep(-1, -1), V::kStale);
}

TEST(CanSyncPlausibility, RealTimeTakesATickWithinTheClocksWindow) {
  // 500 whole periods since START: a genuine SYNC is at most 499; the window allows 2 more.
  EXPECT_EQ(realtime(499, 498, 500), V::kNext);
  EXPECT_EQ(realtime(499, 300, 500), V::kNext);  // the flight computer slipped or stalled: stepped through
  EXPECT_EQ(realtime(500 + kLead, 498, 500), V::kNext);
  EXPECT_EQ(realtime(501 + kLead, 498, 500), V::kImplausible);
  EXPECT_EQ(realtime(5500, 498, 500), V::kImplausible);
  EXPECT_EQ(realtime(498, 498, 500), V::kDuplicate);
  EXPECT_EQ(realtime(497, 498, 500), V::kStale);
  EXPECT_EQ(realtime(0, -1, 0), V::kNext);  // SYNC 0 before a whole period passed: within the lead
  EXPECT_EQ(realtime(kLead + 1, -1, 0), V::kImplausible);
}

}  // namespace
}  // namespace flexarm
