// E2E protection (firmware/drivers/can/e2e.*): CRC-8 SAE J1850 against the AUTOSAR test vectors, the
// data id folded into the CRC, and every receiver verdict with its counter.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "drivers/can/e2e.hpp"

namespace flexarm::can {
namespace {

std::uint8_t crc(const std::vector<std::uint8_t>& v) { return crc8_sae_j1850(v.data(), v.size()); }

TEST(CanE2e, Crc8SaeJ1850AutosarVectors) {
  // AUTOSAR SWS CRC Library, Crc_CalculateCRC8 (SAE J1850: poly 0x1D, init 0xFF, XOR out 0xFF).
  EXPECT_EQ(crc({0x00, 0x00, 0x00, 0x00}), 0x59);
  EXPECT_EQ(crc({0xF2, 0x01, 0x83}), 0x37);
  EXPECT_EQ(crc({0x0F, 0xAA, 0x00, 0x55}), 0x79);
  EXPECT_EQ(crc({0x00, 0xFF, 0x55, 0x11}), 0xB8);
  EXPECT_EQ(crc({0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
  EXPECT_EQ(crc({0x92, 0x6B, 0x55}), 0x8C);
  EXPECT_EQ(crc({0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
  EXPECT_EQ(crc({}), 0x00);  // empty input: init XOR out
}

TEST(CanE2e, CrcCoversDataIdLowHighThenBytesAfterTheCrcByte) {
  std::uint8_t frame[6] = {0xEE, 0x03, 0x10, 0x20, 0x30, 0x40};
  const std::uint16_t id = 0x1182;
  EXPECT_EQ(e2e_crc(id, frame, sizeof frame), crc({0x82, 0x11, 0x03, 0x10, 0x20, 0x30, 0x40}));
  frame[0] = 0x00;  // byte 0 is not covered
  EXPECT_EQ(e2e_crc(id, frame, sizeof frame), crc({0x82, 0x11, 0x03, 0x10, 0x20, 0x30, 0x40}));
  EXPECT_NE(e2e_crc(0x2182, frame, sizeof frame), e2e_crc(id, frame, sizeof frame));  // the other profile's id
}

TEST(CanE2e, ProtectWritesCounterNibbleAndCrcKeepsHighNibble) {
  std::uint8_t f[8] = {0, 0xA0, 1, 2, 3, 4, 5, 6};
  e2e_protect(0x1080, 0x1B, f, sizeof f);  // counter is taken mod 16
  EXPECT_EQ(f[1], 0xAB);
  EXPECT_EQ(f[0], e2e_crc(0x1080, f, sizeof f));
  EXPECT_EQ(e2e_counter_of(f), 0x0B);
}

TEST(CanE2e, SenderCountsModulo16) {
  E2eSender tx(0x1234);
  std::uint8_t f[4] = {};
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(tx.protect(f, sizeof f), i % 16);
    EXPECT_EQ(e2e_counter_of(f), i % 16);
    EXPECT_EQ(f[0], e2e_crc(0x1234, f, sizeof f));
  }
}

class Receiver : public ::testing::Test {
 protected:
  void SetUp() override {
    E2eConfig c;
    c.data_id = kId;
    c.length = 8;
    c.max_age_ticks = 3;
    rx.configure(c);
  }
  // A protected frame with this counter and payload byte.
  std::vector<std::uint8_t> frame(std::uint8_t counter, std::uint8_t payload = 0x55) const {
    std::vector<std::uint8_t> f(8, payload);
    f[1] = 0;
    e2e_protect(kId, counter, f.data(), f.size());
    return f;
  }
  E2eVerdict check(const std::vector<std::uint8_t>& f, std::int64_t tick) { return rx.check(f.data(), f.size(), tick); }
  static constexpr std::uint16_t kId = 0x1185;
  E2eReceiver rx;
};

TEST_F(Receiver, AcceptsASequenceAcrossTheWrap) {
  for (int k = 0; k < 40; ++k) EXPECT_EQ(check(frame(static_cast<std::uint8_t>(k & 15)), k), E2eVerdict::kOk) << k;
  EXPECT_EQ(rx.counters().ok(), 40u);
  EXPECT_EQ(rx.counters().rejected(), 0u);
}

TEST_F(Receiver, FirstFrameIsAcceptedWhateverItsCounter) {
  EXPECT_EQ(check(frame(9), 0), E2eVerdict::kOk);
  EXPECT_EQ(check(frame(10), 1), E2eVerdict::kOk);
}

TEST_F(Receiver, WrongCrcIsRejectedAndLeavesTheState) {
  EXPECT_EQ(check(frame(0), 0), E2eVerdict::kOk);
  auto bad = frame(1);
  bad[5] ^= 0x01;  // one bit flipped in the payload
  EXPECT_EQ(check(bad, 1), E2eVerdict::kWrongCrc);
  auto wrong_id = frame(1);
  e2e_protect(0x2185, 1, wrong_id.data(), wrong_id.size());  // same frame under the other profile's data id
  EXPECT_EQ(check(wrong_id, 1), E2eVerdict::kWrongCrc);
  EXPECT_EQ(check(frame(1), 1), E2eVerdict::kOk);  // the sequence continues
  EXPECT_EQ(rx.counters().count(E2eVerdict::kWrongCrc), 2u);
}

TEST_F(Receiver, RepeatedCounterIsRejected) {
  EXPECT_EQ(check(frame(4), 0), E2eVerdict::kOk);
  EXPECT_EQ(check(frame(4), 0), E2eVerdict::kRepeated);
  EXPECT_EQ(check(frame(4, 0x66), 1), E2eVerdict::kRepeated);  // new data, same counter
  EXPECT_EQ(check(frame(5), 1), E2eVerdict::kOk);
  EXPECT_EQ(rx.counters().count(E2eVerdict::kRepeated), 2u);
}

TEST_F(Receiver, SkippedCounterIsRejectedThenResynchronizes) {
  EXPECT_EQ(check(frame(14), 0), E2eVerdict::kOk);
  EXPECT_EQ(check(frame(1), 1), E2eVerdict::kSkipped);  // 15 and 0 lost (across the wrap)
  EXPECT_EQ(check(frame(2), 2), E2eVerdict::kOk);
  EXPECT_EQ(rx.counters().count(E2eVerdict::kSkipped), 1u);
}

TEST_F(Receiver, MaxDeltaCounterToleratesLosses) {
  E2eConfig c = rx.config();
  c.max_delta_counter = 3;
  rx.configure(c);
  EXPECT_EQ(check(frame(0), 0), E2eVerdict::kOk);
  EXPECT_EQ(check(frame(3), 1), E2eVerdict::kOk);       // two lost: tolerated
  EXPECT_EQ(check(frame(7), 2), E2eVerdict::kSkipped);  // three lost
}

TEST_F(Receiver, WrongLengthIsRejected) {
  auto f = frame(0);
  EXPECT_EQ(rx.check(f.data(), 7, 0), E2eVerdict::kWrongLength);
  f.push_back(0);
  EXPECT_EQ(check(f, 0), E2eVerdict::kWrongLength);
  EXPECT_EQ(rx.check(f.data(), 0, 0), E2eVerdict::kWrongLength);
  EXPECT_EQ(rx.counters().count(E2eVerdict::kWrongLength), 3u);
  EXPECT_FALSE(rx.has_data());
}

TEST_F(Receiver, StaleWithoutANewFrameWithinMaxAge) {
  EXPECT_EQ(rx.check_fresh(0), E2eVerdict::kStale);  // nothing received yet
  EXPECT_EQ(check(frame(0), 10), E2eVerdict::kOk);
  EXPECT_EQ(rx.check_fresh(10), E2eVerdict::kOk);
  EXPECT_EQ(rx.check_fresh(13), E2eVerdict::kOk);     // 3 ticks old: max_age_ticks = 3
  EXPECT_EQ(rx.check_fresh(14), E2eVerdict::kStale);
  EXPECT_EQ(check(frame(0), 14), E2eVerdict::kRepeated);  // a repeat does not refresh
  EXPECT_EQ(rx.check_fresh(14), E2eVerdict::kStale);
  EXPECT_EQ(check(frame(1), 14), E2eVerdict::kOk);
  EXPECT_EQ(rx.check_fresh(14), E2eVerdict::kOk);
  EXPECT_EQ(rx.counters().count(E2eVerdict::kStale), 3u);
  EXPECT_EQ(rx.last_ok_tick(), 14);
}

TEST_F(Receiver, ResetAcceptsARestartedSender) {
  EXPECT_EQ(check(frame(7), 0), E2eVerdict::kOk);
  rx.reset();
  EXPECT_EQ(check(frame(7), 1), E2eVerdict::kOk);  // would be "repeated" without the reset
}

// peek gives check's verdict and changes nothing: a frame refused for its content (a forged
// SYNC with the next counter) leaves the genuine next frame, with that counter, acceptable.
TEST_F(Receiver, PeekIsTheVerdictOfCheckWithoutCountingOrTakingTheCounter) {
  EXPECT_EQ(rx.peek(frame(3).data(), 8), E2eVerdict::kOk);  // first frame: any counter
  EXPECT_EQ(check(frame(3), 0), E2eVerdict::kOk);
  auto bad = frame(4);
  bad[6] ^= 0x10;
  EXPECT_EQ(rx.peek(bad.data(), bad.size()), E2eVerdict::kWrongCrc);
  EXPECT_EQ(rx.peek(frame(4).data(), 7), E2eVerdict::kWrongLength);
  EXPECT_EQ(rx.peek(frame(3).data(), 8), E2eVerdict::kRepeated);
  EXPECT_EQ(rx.peek(frame(6).data(), 8), E2eVerdict::kSkipped);
  const auto forged = frame(4, 0x77);  // the next counter, other content
  EXPECT_EQ(rx.peek(forged.data(), forged.size()), E2eVerdict::kOk);
  EXPECT_EQ(rx.peek(forged.data(), forged.size()), E2eVerdict::kOk);  // still: nothing was taken
  EXPECT_EQ(rx.counters().ok(), 1u);
  EXPECT_EQ(rx.counters().rejected(), 0u);
  EXPECT_EQ(check(frame(4), 1), E2eVerdict::kOk);  // the genuine frame with that counter
  EXPECT_EQ(rx.last_ok_tick(), 1);
}

TEST(CanE2e, VerdictNames) {
  EXPECT_STREQ(to_string(E2eVerdict::kOk), "ok");
  EXPECT_STREQ(to_string(E2eVerdict::kWrongCrc), "wrong_crc");
  EXPECT_STREQ(to_string(E2eVerdict::kRepeated), "repeated");
  EXPECT_STREQ(to_string(E2eVerdict::kSkipped), "skipped");
  EXPECT_STREQ(to_string(E2eVerdict::kWrongLength), "wrong_length");
  EXPECT_STREQ(to_string(E2eVerdict::kStale), "stale");
}

}  // namespace
}  // namespace flexarm::can
