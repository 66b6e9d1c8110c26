// CAN fault confinement and bus-off (firmware/drivers/can/error_confinement.*, the error window of
// firmware/drivers/can/fault_injector.*; docs/can.md, "Bus-off"): the TEC's steps, the
// error-passive and bus-off thresholds, the recovery time from the bit rate in whole ticks,
// recovery, repeated bus-off within a long window, a bus-off that outlasts its window, the
// other nodes untouched, determinism, and validate().

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "drivers/can/e2e.hpp"
#include "drivers/can/error_confinement.hpp"
#include "drivers/can/fault_injector.hpp"

namespace flexarm::can {
namespace {

// Records what is sent, tick by tick.
class RecordingBus final : public CanBus {
 public:
  bool is_open() const override { return true; }
  bool send(const CanFrame& f) override {
    sent.push_back(f);
    ++stats_.frames_sent;
    return true;
  }
  RecvStatus recv(CanFrame&, std::int64_t) override { return RecvStatus::kTimeout; }
  void ignore_id(std::uint32_t) override {}
  int fileno() const override { return -1; }
  const CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }
  std::vector<CanFrame> sent;

 private:
  CanBusStats stats_{};
};

constexpr std::uint32_t kSgu = 6;
constexpr std::uint32_t kSguState = 0x186;  // its state frame (TPDO1 0x180 + 6)
constexpr std::uint32_t kSguHeartbeat = 0x706;
constexpr std::uint32_t kBaseState = 0x185;

CanFrame frame(std::uint32_t id, std::uint8_t counter) {
  CanFrame f;
  f.id = id;
  f.fd = true;
  f.len = 8;
  for (std::size_t b = 2; b < f.len; ++b) f.data[b] = static_cast<std::uint8_t>(counter * 3u + b);
  e2e_protect(static_cast<std::uint16_t>(0x1000u + id), counter, f.data, f.len);
  return f;
}

FaultConfig error_window(std::int64_t start, std::int64_t ticks, std::int64_t recovery = 2) {
  FaultConfig c;
  c.error_node = kSgu;
  c.error_start_tick = start;
  c.error_ticks = ticks;
  c.bus_off_recovery_ticks = recovery;
  return c;
}

// Ticks 0 .. n-1: the SGU's and BASE's state frames once per tick; the ticks on which an SGU
// frame went out.
std::vector<std::int64_t> run_ticks(FaultInjectingBus& bus, RecordingBus& inner, std::int64_t n) {
  std::vector<std::int64_t> sgu_out;
  for (std::int64_t k = 0; k < n; ++k) {
    bus.set_tick(k);
    const std::size_t before = inner.sent.size();
    EXPECT_TRUE(bus.send(frame(kSguState, static_cast<std::uint8_t>(k & 15))));  // the node is not told
    EXPECT_TRUE(bus.send(frame(kBaseState, static_cast<std::uint8_t>(k & 15))));
    for (std::size_t i = before; i < inner.sent.size(); ++i)
      if (inner.sent[i].id == kSguState) sgu_out.push_back(k);
  }
  return sgu_out;
}

// ---- the counter arithmetic ------------------------------------------------------------------

TEST(CanBusOff, EachTransmitErrorAddsEightUpToBusOffAboveTwoFiftyFive) {
  ErrorConfinement ec(2);
  ec.advance(10);
  for (int i = 1; i <= 31; ++i) {
    ec.on_tx_error();
    EXPECT_EQ(ec.tec(), 8 * i);
    // error-active below 128, error-passive from 128 (the 16th error) to 255
    EXPECT_EQ(ec.state(), 8 * i < 128 ? ErrorState::kErrorActive : ErrorState::kErrorPassive) << i;
    EXPECT_TRUE(ec.may_send());
  }
  EXPECT_EQ(ec.tec(), 248);
  ec.on_tx_error();  // the 32nd: 256 > 255
  EXPECT_EQ(ec.tec(), 256);
  EXPECT_EQ(ec.state(), ErrorState::kBusOff);
  EXPECT_FALSE(ec.may_send());
  EXPECT_EQ(ec.bus_off_since(), 10);
  const ErrorConfinementCounters& c = ec.counters();
  EXPECT_EQ(c.tx_errors, 32u);
  EXPECT_EQ(c.bus_off_events, 1u);
  EXPECT_EQ(c.tec_max, 256u);
  EXPECT_EQ(c.bus_off_ticks, 1u);  // the tick it went bus-off in
  ec.on_tx_error();                // bus-off: it does not transmit, so no more errors
  ec.on_tx_success();
  EXPECT_EQ(ec.tec(), 256);
  EXPECT_EQ(c.tx_errors, 32u);
}

TEST(CanBusOff, EachSuccessfulTransmissionTakesOneNotBelowZero) {
  ErrorConfinement ec(2);
  ec.on_tx_success();
  EXPECT_EQ(ec.tec(), 0);
  for (int i = 0; i < 17; ++i) ec.on_tx_error();  // 136: error-passive
  EXPECT_EQ(ec.state(), ErrorState::kErrorPassive);
  for (int i = 0; i < 8; ++i) ec.on_tx_success();
  EXPECT_EQ(ec.tec(), 128);
  EXPECT_EQ(ec.state(), ErrorState::kErrorPassive);
  ec.on_tx_success();
  EXPECT_EQ(ec.tec(), 127);
  EXPECT_EQ(ec.state(), ErrorState::kErrorActive);
  for (int i = 0; i < 500; ++i) ec.on_tx_success();
  EXPECT_EQ(ec.tec(), 0);
  EXPECT_EQ(ec.counters().tec_max, 136u);
  EXPECT_EQ(ec.counters().bus_off_events, 0u);
}

TEST(CanBusOff, TheRecoveryTimeIs128Times11BitsRoundedUpToWholeTicks) {
  EXPECT_EQ(kBusOffRecoveryBits, 1408);
  EXPECT_EQ(bus_off_recovery_ticks(1'000'000, 1000.0), 2);  // FD profile: 1.408 ms at 1 kHz
  EXPECT_EQ(bus_off_recovery_ticks(1'000'000, 250.0), 1);   // classical: 1.408 ms of a 4 ms tick
  EXPECT_EQ(bus_off_recovery_ticks(500'000, 1000.0), 3);    // 2.816 ms
  EXPECT_EQ(bus_off_recovery_ticks(125'000, 1000.0), 12);   // 11.264 ms
  EXPECT_EQ(bus_off_recovery_ticks(1408, 1.0), 1);          // exactly one tick: not rounded up to 2
  EXPECT_EQ(bus_off_recovery_ticks(1408, 2.0), 2);
  EXPECT_EQ(bus_off_recovery_ticks(1'000'000, 2500.5), 4);  // 3.5207: a rate that is not whole
  EXPECT_EQ(bus_off_recovery_ticks(0, 1000.0), 0);          // refused by validate()
  EXPECT_EQ(bus_off_recovery_ticks(1'000'000, 0.0), 0);
}

TEST(CanBusOff, ABusOffNodeRecoversAfterTheRecoveryTicksWithBothCountersReset) {
  ErrorConfinement ec(2);
  ec.advance(100);
  for (int i = 0; i < 32; ++i) ec.on_tx_error();
  ASSERT_FALSE(ec.may_send());
  ec.advance(101);
  EXPECT_FALSE(ec.may_send()) << "1.408 ms have not passed by the start of the next tick";
  EXPECT_EQ(ec.counters().bus_off_ticks, 2u);
  ec.advance(102);
  EXPECT_TRUE(ec.may_send());
  EXPECT_EQ(ec.state(), ErrorState::kErrorActive);
  EXPECT_EQ(ec.tec(), 0);
  EXPECT_EQ(ec.counters().recoveries, 1u);
  EXPECT_EQ(ec.counters().bus_off_ticks, 2u);  // ticks 100 and 101
  ec.advance(200);
  EXPECT_EQ(ec.counters().bus_off_ticks, 2u);
  ec.advance(150);  // an earlier tick is ignored
  EXPECT_EQ(ec.counters().recoveries, 1u);
}

TEST(CanBusOff, TicksSkippedWhileBusOffAreCountedOnceAndRecoverAtOnce) {
  ErrorConfinement ec(12);
  ec.advance(5);
  for (int i = 0; i < 32; ++i) ec.on_tx_error();
  ec.advance(9);
  EXPECT_EQ(ec.counters().bus_off_ticks, 5u);  // 5..9
  ec.advance(40);                              // a jump past the recovery (real time: SYNCs late)
  EXPECT_TRUE(ec.may_send());
  EXPECT_EQ(ec.counters().bus_off_ticks, 12u);  // 5..16, no more
  EXPECT_EQ(ec.counters().recoveries, 1u);
}

// ---- the error window of the fault injector --------------------------------------------------

TEST(CanBusOff, InALongWindowTheNodeGoesBusOffRecoversAndGoesBusOffAgain) {
  RecordingBus inner;
  // One SGU frame per tick: transmit errors in 32 ticks (bus-off at the 32nd), silent in the
  // next one (bus-off for 2 ticks: that of the 32nd error and this one), again: a 33-tick cycle.
  const std::int64_t start = 100, cycles = 10, window = 33 * cycles;
  FaultInjectingBus bus(inner, error_window(start, window), 6);
  const std::vector<std::int64_t> out = run_ticks(bus, inner, start + window + 300);
  const FaultCounters& f = bus.faults();
  const ErrorConfinementCounters& c = bus.error_confinement().counters();
  EXPECT_EQ(f.tx_errors, static_cast<std::uint64_t>(32 * cycles));
  EXPECT_EQ(c.tx_errors, f.tx_errors);
  EXPECT_EQ(f.bus_off_frames, static_cast<std::uint64_t>(cycles));
  EXPECT_EQ(c.bus_off_events, static_cast<std::uint64_t>(cycles));
  EXPECT_EQ(c.bus_off_ticks, static_cast<std::uint64_t>(2 * cycles));
  EXPECT_EQ(c.recoveries, static_cast<std::uint64_t>(cycles));
  EXPECT_EQ(c.tec_max, 256u);
  EXPECT_EQ(f.passed, static_cast<std::uint64_t>(2 * (start + window + 300) - 33 * cycles));
  // The SGU is silent exactly in the window; BASE never.
  for (std::int64_t k : out) EXPECT_TRUE(k < start || k >= start + window) << k;
  EXPECT_EQ(out.size(), static_cast<std::size_t>(start + 300));
  EXPECT_EQ(bus.error_confinement().tec(), 0);  // it recovered in the first tick after the window
  std::size_t base = 0;
  for (const CanFrame& fr : inner.sent) base += fr.id == kBaseState;
  EXPECT_EQ(base, static_cast<std::size_t>(start + window + 300));
}

TEST(CanBusOff, AShortWindowGivesTransmitErrorsButNoBusOffAndTheCounterDecays) {
  RecordingBus inner;
  FaultInjectingBus bus(inner, error_window(10, 5), 6);
  const std::vector<std::int64_t> out = run_ticks(bus, inner, 100);
  EXPECT_EQ(bus.faults().tx_errors, 5u);
  EXPECT_EQ(bus.error_confinement().counters().tec_max, 40u);
  EXPECT_EQ(bus.error_confinement().counters().bus_off_events, 0u);
  EXPECT_EQ(bus.error_confinement().tec(), 0);  // 40 successful frames after it
  EXPECT_EQ(out.size(), 95u);
}

TEST(CanBusOff, ABusOffThatOutlastsItsWindowWaitsOutTheRecoveryTime) {
  RecordingBus inner;
  // 32 errors in ticks 0..31, bus-off in 31 (the 32nd error), the window ends after tick 31:
  // ticks 32.. are outside it, but the node waits for its recovery (12 ticks: 125 kbit/s).
  FaultInjectingBus bus(inner, error_window(0, 32, 12), 6);
  const std::vector<std::int64_t> out = run_ticks(bus, inner, 60);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.front(), 31 + 12);
  EXPECT_EQ(bus.faults().bus_off_frames, 11u);  // ticks 32..42
  EXPECT_EQ(bus.error_confinement().counters().bus_off_ticks, 12u);
  EXPECT_EQ(bus.error_confinement().counters().recoveries, 1u);
}

TEST(CanBusOff, EveryFrameOfTheNodeCountsAndTheOthersAreUntouched) {
  RecordingBus inner;
  FaultInjectingBus bus(inner, error_window(0, 1000), 6);
  bus.set_tick(0);
  for (int i = 0; i < 16; ++i) {
    bus.send(frame(kSguHeartbeat, 0));
    bus.send(frame(kSguState, 0));
  }
  EXPECT_EQ(bus.error_confinement().state(), ErrorState::kBusOff);  // 32 frames, one tick
  bus.send(frame(0x080, 0));  // SYNC, RUN_CONTROL: no node's frames
  bus.send(frame(0x000, 0));
  bus.send(frame(0x707, 0));  // PIEZO's heartbeat
  ASSERT_EQ(inner.sent.size(), 3u);
  EXPECT_EQ(bus.faults().bus_off_frames, 0u);
}

TEST(CanBusOff, TheWindowWithSeededFaultsIsDeterministic) {
  FaultConfig with = error_window(50, 400);
  with.drop_rate = 0.1;
  with.corrupt_rate = 0.1;
  with.seed = 7;
  RecordingBus a, b;
  FaultInjectingBus bus_a(a, with, 3), bus_b(b, with, 3);
  run_ticks(bus_a, a, 1000);
  run_ticks(bus_b, b, 1000);
  ASSERT_EQ(a.sent.size(), b.sent.size());
  for (std::size_t i = 0; i < a.sent.size(); ++i) {
    ASSERT_EQ(a.sent[i].id, b.sent[i].id) << i;
    ASSERT_EQ(std::memcmp(a.sent[i].data, b.sent[i].data, a.sent[i].len), 0) << i;
  }
  const ErrorConfinementCounters& ca = bus_a.error_confinement().counters();
  const ErrorConfinementCounters& cb = bus_b.error_confinement().counters();
  EXPECT_EQ(ca.tx_errors, cb.tx_errors);
  EXPECT_EQ(ca.bus_off_ticks, cb.bus_off_ticks);
  // A dropped or corrupted frame was on the wire (the sender's controller saw it acknowledged):
  // the window is all errors whatever the seeded faults, 400 ticks = 12 cycles of 33 and 4 errors.
  EXPECT_EQ(ca.bus_off_events, 12u);
  EXPECT_EQ(ca.tx_errors, 12u * 32u + 4u);
  EXPECT_GT(bus_a.faults().dropped, 0u);
  EXPECT_GT(bus_a.faults().corrupted, 0u);
}

TEST(CanBusOff, TheSuccessfulFramesAfterTheWindowBringTheCounterDown) {
  RecordingBus inner;
  FaultConfig cfg = error_window(0, 20);  // 20 errors: TEC 160, error-passive, no bus-off
  FaultInjectingBus bus(inner, cfg, 6);
  run_ticks(bus, inner, 20);
  EXPECT_EQ(bus.error_confinement().tec(), 160);
  EXPECT_EQ(bus.error_confinement().state(), ErrorState::kErrorPassive);
  for (std::int64_t k = 20; k < 53; ++k) {
    bus.set_tick(k);
    bus.send(frame(kSguState, 0));
  }
  EXPECT_EQ(bus.error_confinement().tec(), 127);
  EXPECT_EQ(bus.error_confinement().state(), ErrorState::kErrorActive);
}

TEST(CanBusOff, ValidateRefusesTheFlightComputerAndBadWindows) {
  std::string why;
  FaultConfig ok = error_window(0, 10);
  EXPECT_TRUE(validate(ok, why)) << why;
  EXPECT_TRUE(ok.any());
  FaultConfig none;
  none.error_ticks = 10;  // no node: nothing
  EXPECT_FALSE(none.any());
  FaultConfig fc = ok;
  fc.error_node = 1;
  EXPECT_FALSE(validate(fc, why));
  EXPECT_NE(why.find("flight computer"), std::string::npos) << why;
  FaultConfig bad = ok;
  bad.error_node = 9;
  EXPECT_FALSE(validate(bad, why));
  bad = ok;
  bad.error_ticks = -1;
  EXPECT_FALSE(validate(bad, why));
  bad = ok;
  bad.error_start_tick = -1;
  EXPECT_FALSE(validate(bad, why));
  bad = ok;
  bad.bus_off_recovery_ticks = 0;
  EXPECT_FALSE(validate(bad, why));
  EXPECT_NE(why.find("bus_off_recovery_ticks"), std::string::npos) << why;
}

}  // namespace
}  // namespace flexarm::can
