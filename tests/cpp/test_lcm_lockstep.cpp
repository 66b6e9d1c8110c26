// The LCM link's lockstep protocol on its own (firmware/fsw/lcm_lockstep.hpp), without sockets:
// which copies are answered again, which ticks end without their sample, when TICK_DONE goes
// again; real time has none of it. The protocol end to end, with a lossy peer:
// tests/py/test_retransmission.py.

#include <gtest/gtest.h>

#include <cstdint>

#include "fsw/lcm_lockstep.hpp"

namespace flexarm {
namespace {

using Arrival = LcmLockstep::Arrival;

TEST(LcmLockstep, ACopyOfTheAnsweredSampleIsAnsweredAgainOnce) {
  LcmLockstep p(/*lockstep=*/true, /*faulted=*/false);
  EXPECT_FALSE(p.markers());
  EXPECT_EQ(p.arrival(0, -1, false), Arrival::kNew);
  p.ran(0);
  EXPECT_FALSE(p.sent(0));  // no TICK_DONE without faults
  EXPECT_EQ(p.arrival(0, 0, false), Arrival::kCopy);  // its command was lost: the plant sent it again
  EXPECT_TRUE(p.take_resend());
  EXPECT_FALSE(p.take_resend());  // once per copy
  EXPECT_EQ(p.arrival(1, 0, false), Arrival::kNew);
}

TEST(LcmLockstep, ACopyOfASampleNotAnsweredYetIsOnlyACopy) {
  LcmLockstep p(true, false);
  p.sent(4);
  EXPECT_EQ(p.arrival(5, 5, /*waiting=*/true), Arrival::kCopy);  // 5 waits for its cycle
  EXPECT_FALSE(p.take_resend());
  EXPECT_EQ(p.arrival(5, 5, false), Arrival::kCopy);  // 5 used, but its command not sent yet
  EXPECT_FALSE(p.take_resend());
}

TEST(LcmLockstep, RealTimeHasNeitherRetransmissionNorMarkers) {
  LcmLockstep p(/*lockstep=*/false, /*faulted=*/true);
  EXPECT_FALSE(p.markers());
  p.sent(3);
  EXPECT_EQ(p.arrival(3, 3, false), Arrival::kNew);  // the sequence check refuses it as stale
  EXPECT_FALSE(p.take_resend());
  p.marker(3, 100);
  std::int64_t done = -1;
  EXPECT_FALSE(p.take_done_resend(done));
}

TEST(LcmLockstep, UnderFaultsMarkersEndTicksAndALostTickDoneGoesAgain) {
  LcmLockstep p(true, /*faulted=*/true);
  EXPECT_TRUE(p.markers());
  std::int64_t k = -1;
  EXPECT_FALSE(p.tick_without_sample(k));  // before the first sample no tick is known
  EXPECT_EQ(p.arrival(0, -1, false), Arrival::kNew);
  p.ran(0);
  EXPECT_TRUE(p.sent(0));  // TICK_DONE follows the command
  p.marker(0, 100);
  std::int64_t done = -1;
  EXPECT_FALSE(p.take_done_resend(done));  // the first marker of 0 came before (or with) its sample
  p.marker(0, 100);                        // again: our TICK_DONE of 0 was lost
  EXPECT_TRUE(p.take_done_resend(done));
  EXPECT_EQ(done, 0);
  EXPECT_FALSE(p.tick_without_sample(k));  // tick 1 not marked yet
  p.marker(1, 100);                        // the plant ended tick 1: its sample was lost
  ASSERT_TRUE(p.tick_without_sample(k));
  EXPECT_EQ(k, 1);
  EXPECT_FALSE(p.tick_without_sample(k));
  EXPECT_EQ(p.arrival(1, 0, false), Arrival::kLate);  // tick 1's sample, delayed: its tick ran without it
  EXPECT_EQ(p.arrival(2, 1, false), Arrival::kNew);
  EXPECT_EQ(p.arrival(0, 0, false), Arrival::kNew);  // no retransmission under faults: a stale copy
}

TEST(LcmLockstep, AMarkerBeyondThePeerTimeoutOrAForgottenPeerEndsNoTick) {
  LcmLockstep p(true, true);
  p.ran(9);
  p.marker(5000, /*newest=*/20);  // a forged far-future marker
  std::int64_t k = -1;
  EXPECT_FALSE(p.tick_without_sample(k));
  p.marker(10, 20);
  p.forget_peer();  // the plant restarted: its ticks count again
  EXPECT_FALSE(p.tick_without_sample(k));
  EXPECT_EQ(p.arrival(0, -1, false), Arrival::kNew);
}

}  // namespace
}  // namespace flexarm
