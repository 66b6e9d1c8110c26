// Bus timing (firmware/drivers/can/bus_timing.*): frame bit counts with and without worst-case stuffing,
// the bus load of both profiles from their DBC metadata, and the pacer.

#include <gtest/gtest.h>

#include <cstdio>

#include "drivers/can/bus_timing.hpp"
#include "drivers/can/can_messages.hpp"
#include "flexarm_can_dbc.hpp"

namespace flexarm::can {
namespace {

FrameFormat classic(std::uint8_t n, bool ext = false) { return FrameFormat{n, false, false, ext}; }
FrameFormat fd(std::uint8_t n, bool brs = true) { return FrameFormat{n, true, brs, false}; }

TEST(CanBusTiming, ClassicalFrameBits) {
  // docs/can.md, "Bus timing and load": a classical 8-byte frame with an 11-bit id is 111 bits, 135 worst case.
  EXPECT_EQ(frame_bits(classic(8), Stuffing::kNone).total(), 111u);
  EXPECT_EQ(frame_bits(classic(8), Stuffing::kWorstCase).total(), 135u);
  EXPECT_EQ(frame_bits(classic(8), Stuffing::kWorstCase).data, 0u);
  EXPECT_EQ(frame_bits(classic(0), Stuffing::kNone).total(), 47u);
  EXPECT_EQ(frame_bits(classic(0), Stuffing::kWorstCase).total(), 55u);
  EXPECT_EQ(frame_bits(classic(6), Stuffing::kWorstCase).total(), 115u);
  // 29-bit id: 131 bits, 160 worst case (the textbook figures).
  EXPECT_EQ(frame_bits(classic(8, true), Stuffing::kNone).total(), 131u);
  EXPECT_EQ(frame_bits(classic(8, true), Stuffing::kWorstCase).total(), 160u);
  // At 1 Mbit/s: 135 us; at most 7 such frames fit in 1 ms.
  const BitRates one_mbit{1'000'000, 1'000'000};
  EXPECT_DOUBLE_EQ(frame_time_s(classic(8), one_mbit, Stuffing::kWorstCase), 135e-6);
  EXPECT_EQ(static_cast<int>(1e-3 / frame_time_s(classic(8), one_mbit, Stuffing::kWorstCase)), 7);
}

TEST(CanBusTiming, FdFrameBits) {
  // 64 bytes with BRS: 30 nominal bits (SOF..BRS 17, CRC delimiter..IFS 13); data phase ESI+DLC 5,
  // 512 data, stuff count 4, CRC-21 and 7 fixed stuff bits = 549.
  const FrameBits b64 = frame_bits(fd(64), Stuffing::kNone);
  EXPECT_EQ(b64.nominal, 30u);
  EXPECT_EQ(b64.data, 549u);
  // Worst case: floor((17 + 5 + 512 - 1) / 4) = 133 dynamic stuff bits, 4 of them in the nominal phase.
  const FrameBits w64 = frame_bits(fd(64), Stuffing::kWorstCase);
  EXPECT_EQ(w64.nominal, 34u);
  EXPECT_EQ(w64.data, 678u);
  // Up to 16 bytes the CRC is 17 bits with 6 fixed stuff bits.
  EXPECT_EQ(frame_bits(fd(8), Stuffing::kNone).data, 5u + 64u + 4u + 17u + 6u);
  EXPECT_EQ(frame_bits(fd(16), Stuffing::kNone).data, 5u + 128u + 4u + 17u + 6u);
  EXPECT_EQ(frame_bits(fd(20), Stuffing::kNone).data, 5u + 160u + 4u + 21u + 7u);
  // Without BRS every bit is nominal.
  const FrameBits nb = frame_bits(fd(64, false), Stuffing::kWorstCase);
  EXPECT_EQ(nb.data, 0u);
  EXPECT_EQ(nb.nominal, w64.nominal + w64.data);
  // 64 bytes at 1/8 Mbit/s worst case: 34 us + 678 * 0.125 us.
  EXPECT_DOUBLE_EQ(frame_time_s(fd(64), BitRates{1'000'000, 8'000'000}, Stuffing::kWorstCase), 34e-6 + 678 * 0.125e-6);
  EXPECT_EQ(frame_time_ns(fd(64), BitRates{1'000'000, 8'000'000}, Stuffing::kWorstCase), 34'000 + 84'750);
  EXPECT_EQ(frame_time_ns(fd(12), BitRates{1'000'000, 5'000'000}, Stuffing::kNone), 30'000 + (5 + 96 + 4 + 17 + 6) * 200);
}

TEST(CanBusTiming, FdProfileAt1kHzIsUnder60PercentWorstCase) {
  const ProfileSpec& p = dbc::fd::kProfile;
  EXPECT_EQ(p.tick_rate_hz, 1000u);
  EXPECT_EQ(p.nominal_bps, 1'000'000u);
  EXPECT_EQ(p.data_bps, 8'000'000u);
  const BusLoad worst = profile_bus_load(p, Stuffing::kWorstCase);
  const BusLoad plain = profile_bus_load(p, Stuffing::kNone);
  std::printf("FD profile: worst tick %.1f %% (%u frames, tick %u of %u), mean %.1f %%, no stuffing %.1f %%\n",
              100 * worst.worst_tick_load, worst.worst_tick_frames, worst.worst_tick, worst.hyperperiod_ticks,
              100 * worst.mean_load, 100 * plain.worst_tick_load);
  EXPECT_LT(worst.worst_tick_load, 0.60);
  EXPECT_LT(plain.worst_tick_load, worst.worst_tick_load);
  EXPECT_EQ(worst.hyperperiod_ticks, 100u);
  // Per tick: SYNC, 6 node frames, ACT_CMD, at most one heartbeat (staggered), run control (event, always counted).
  EXPECT_EQ(worst.worst_tick_frames, 1u + 6u + 1u + 1u + 1u);
}

TEST(CanBusTiming, FdProfileNeeds8MbitDataPhase) {
  // The same schedule at 1/5 Mbit/s exceeds the 60 % budget: the reason for 8 Mbit/s (docs/can.md).
  const BitRates five{1'000'000, 5'000'000};
  EXPECT_GT(profile_bus_load(dbc::fd::kProfile, Stuffing::kWorstCase, &five).worst_tick_load, 0.60);
}

TEST(CanBusTiming, ClassicProfileAtItsRateIsUnder60PercentWorstCase) {
  const ProfileSpec& p = dbc::classic::kProfile;
  EXPECT_EQ(p.tick_rate_hz, 250u);
  EXPECT_EQ(p.nominal_bps, 1'000'000u);
  const BusLoad worst = profile_bus_load(p, Stuffing::kWorstCase);
  std::printf("classical profile at %u Hz: worst tick %.1f %% (%u frames), mean %.1f %%\n", p.tick_rate_hz,
              100 * worst.worst_tick_load, worst.worst_tick_frames, 100 * worst.mean_load);
  EXPECT_LT(worst.worst_tick_load, 0.60);
  EXPECT_EQ(worst.worst_tick_frames, 1u + 10u + 3u + 1u + 1u);
}

TEST(CanBusTiming, FullStateAt1kHzDoesNotFitClassicalCanAt1Mbit) {
  // docs/can.md, "Bus timing and load": the arm's state at 1 kHz does not fit classical CAN at 1 Mbit/s.
  const BitRates one{1'000'000, 1'000'000};
  const BusLoad worst = profile_bus_load(dbc::classic::kProfile, Stuffing::kWorstCase, &one, 1000.0);
  const BusLoad plain = profile_bus_load(dbc::classic::kProfile, Stuffing::kNone, &one, 1000.0);
  std::printf("classical profile at 1 kHz: worst tick %.1f %%, without stuffing %.1f %%\n", 100 * worst.worst_tick_load,
              100 * plain.worst_tick_load);
  EXPECT_GT(worst.worst_tick_load, 1.0);
  EXPECT_GT(plain.worst_tick_load, 1.0);
}

TEST(CanBusTiming, HeartbeatsAreStaggered) {
  // At most one heartbeat per tick in both profiles.
  for (const ProfileSpec* p : {&dbc::fd::kProfile, &dbc::classic::kProfile}) {
    for (std::uint32_t k = 0; k < 100; ++k) {
      int hb = 0;
      for (std::size_t i = 0; i < p->frame_count; ++i) {
        const FrameSpec& f = p->frames[i];
        if (f.id >= 0x701 && f.id <= 0x708 && k % f.period_ticks == f.slot_ticks) ++hb;
      }
      EXPECT_LE(hb, 1) << p->name << " tick " << k;
    }
  }
}

TEST(CanBusTiming, BusLoadOfAHandMadeSchedule) {
  // Two 8-byte classical frames per tick and one every 4th tick at 1 Mbit/s, 1 kHz.
  const ScheduledFrame s[] = {{0x10, classic(8), 1, 0}, {0x11, classic(8), 1, 0}, {0x12, classic(8), 4, 2}};
  const BusLoad l = bus_load(s, 3, BitRates{1'000'000, 1'000'000}, 1000.0, Stuffing::kWorstCase);
  EXPECT_EQ(l.hyperperiod_ticks, 4u);
  EXPECT_EQ(l.worst_tick, 2u);
  EXPECT_EQ(l.worst_tick_frames, 3u);
  EXPECT_NEAR(l.worst_tick_load, 3 * 0.135, 1e-12);
  EXPECT_NEAR(l.mean_load, (2 * 0.135 * 4 + 0.135) / 4, 1e-12);
}

TEST(CanBusTiming, PacerSerializesFramesAtTheBitRate) {
  const BitRates r{1'000'000, 8'000'000};
  BusPacer pacer(r);
  const auto a = pacer.reserve(fd(12), 1'000);
  EXPECT_EQ(a.start_ns, 1'000);
  EXPECT_EQ(a.end_ns, 1'000 + frame_time_ns(fd(12), r, Stuffing::kWorstCase));
  const auto b = pacer.reserve(fd(32), 2'000);  // ready while the bus is busy: waits
  EXPECT_EQ(b.start_ns, a.end_ns);
  const auto c = pacer.reserve(classic(8), b.end_ns + 500'000);  // bus idle: starts when ready
  EXPECT_EQ(c.start_ns, b.end_ns + 500'000);
  EXPECT_EQ(pacer.frames(), 3u);
  EXPECT_EQ(pacer.busy_ns_total(), (a.end_ns - a.start_ns) + (b.end_ns - b.start_ns) + (c.end_ns - c.start_ns));
}

TEST(CanBusTiming, PaceTickOrdersByArbitrationAndFitsTheTick) {
  // The FD frames of one tick, all ready at t0: SYNC, the node frames, the command.
  CanFrame frames[8];
  E2eTx tx(Profile::kFd);
  SensorSample s;
  s.tick = 5;
  ActuatorCommand c;
  c.tick = 5;
  ASSERT_TRUE(pack_sync(Profile::kFd, 5, tx, frames[0]));
  ASSERT_EQ(pack_sample(Profile::kFd, s, tx, frames + 1, 6), 6u);
  ASSERT_EQ(pack_command(Profile::kFd, c, tx, frames + 7, 1), 1u);
  BusPacer::Slot slots[8];
  const BitRates r = rates_of(dbc::fd::kProfile);
  ASSERT_TRUE(pace_tick(frames, 8, 0, r, Stuffing::kWorstCase, slots));
  EXPECT_EQ(slots[0].start_ns, 0);                 // SYNC (0x080) wins arbitration
  EXPECT_EQ(slots[7].start_ns, slots[0].end_ns);   // ACT_CMD (0x181) next
  EXPECT_EQ(slots[1].start_ns, slots[7].end_ns);   // then JD1_STATE (0x182), ...
  for (int i = 2; i <= 6; ++i) EXPECT_EQ(slots[i].start_ns, slots[i - 1].end_ns);
  std::int64_t total = 0;
  for (const auto& sl : slots) total += sl.end_ns - sl.start_ns;
  EXPECT_EQ(slots[6].end_ns, total);
  EXPECT_LT(slots[6].end_ns, 600'000);  // within 60 % of the 1 ms tick
  CanFrame too_many[kMaxPacedFrames + 1];
  BusPacer::Slot out[kMaxPacedFrames + 1];
  EXPECT_FALSE(pace_tick(too_many, kMaxPacedFrames + 1, 0, r, Stuffing::kWorstCase, out));
}

}  // namespace
}  // namespace flexarm::can
