// The fault-injecting CAN bus decorator (firmware/drivers/can/fault_injector.*): each fault alone, exempt
// ids, the observed rates of a mixed configuration, determinism in (seed, stream, n), the delay
// queue's overflow, inner send failures, forwarding, and validate().

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "drivers/can/e2e.hpp"
#include "drivers/can/fault_injector.hpp"

namespace flexarm::can {
namespace {

// In-memory CanBus: records what is sent, returns preloaded frames from recv().
class FakeBus final : public CanBus {
 public:
  bool is_open() const override { return open; }
  bool send(const CanFrame& f) override {
    if (fail_sends) {
      ++stats_.send_errors;
      return false;
    }
    sent.push_back(f);
    ++stats_.frames_sent;
    return true;
  }
  RecvStatus recv(CanFrame& f, std::int64_t timeout_us) override {
    last_timeout_us = timeout_us;
    if (rx_next >= rx.size()) return RecvStatus::kTimeout;
    f = rx[rx_next++];
    ++stats_.frames_received;
    return RecvStatus::kFrame;
  }
  void ignore_id(std::uint32_t id) override { ignored.push_back(id); }
  int fileno() const override { return 42; }
  const CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return "fake error"; }

  bool open = true;
  bool fail_sends = false;
  std::vector<CanFrame> sent;
  std::vector<CanFrame> rx;
  std::size_t rx_next = 0;
  std::vector<std::uint32_t> ignored;
  std::int64_t last_timeout_us = 0;

 private:
  CanBusStats stats_{};
};

bool same(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.extended == b.extended && a.fd == b.fd && a.brs == b.brs && a.esi == b.esi &&
         a.len == b.len && std::memcmp(a.data, b.data, a.len) == 0;
}

int differing_bits(const CanFrame& a, const CanFrame& b) {
  int n = 0;
  for (std::size_t i = 0; i < a.len; ++i)
    for (unsigned v = static_cast<unsigned>(a.data[i] ^ b.data[i]); v != 0; v &= v - 1) ++n;
  return n;
}

// Frame number i: distinct content, E2E-protected with data id 0x1000 + id when len >= 2.
CanFrame frame(std::uint32_t i, std::uint32_t id = 0x182, std::uint8_t len = 12) {
  CanFrame f;
  f.id = id;
  f.fd = len > 8;
  f.brs = f.fd;
  f.len = len;
  for (std::size_t b = 2; b < len; ++b) f.data[b] = static_cast<std::uint8_t>(i * 31u + b * 7u);
  if (len >= 2) e2e_protect(static_cast<std::uint16_t>(0x1000u + id), static_cast<std::uint8_t>(i), f.data, len);
  return f;
}

std::uint64_t total(const FaultCounters& c) {
  return c.passed + c.dropped + c.corrupted + c.delayed + c.duplicated + c.exempt + c.delay_overflow;
}

FaultConfig only(double FaultConfig::*rate, std::uint64_t seed = 1) {
  FaultConfig c;
  c.*rate = 1.0;
  c.seed = seed;
  return c;
}

TEST(CanFaults, AllRatesZeroPassEverythingUnchanged) {
  FakeBus inner;
  FaultConfig cfg;
  EXPECT_FALSE(cfg.any());
  FaultInjectingBus bus(inner, cfg, 2);
  std::vector<CanFrame> in;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    in.push_back(frame(i, 0x180u + i % 9u, static_cast<std::uint8_t>(i % 9u)));
    ASSERT_TRUE(bus.send(in.back()));
    EXPECT_EQ(bus.last_fault(), Fault::kPass);
  }
  EXPECT_EQ(bus.release_delayed(), 0u);
  ASSERT_EQ(inner.sent.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_TRUE(same(inner.sent[i], in[i])) << i;
  EXPECT_EQ(bus.faults().passed, 1000u);
  EXPECT_EQ(total(bus.faults()), 1000u);
}

TEST(CanFaults, DropAtRateOneLosesEveryFrameButReportsSuccess) {
  FakeBus inner;
  const FaultConfig cfg = only(&FaultConfig::drop_rate);
  EXPECT_TRUE(cfg.any());
  FaultInjectingBus bus(inner, cfg, 2);
  for (std::uint32_t i = 0; i < 100; ++i) {
    EXPECT_TRUE(bus.send(frame(i)));  // the sender cannot know
    EXPECT_EQ(bus.last_fault(), Fault::kDrop);
  }
  EXPECT_EQ(bus.release_delayed(), 0u);
  EXPECT_TRUE(inner.sent.empty());
  EXPECT_EQ(bus.faults().dropped, 100u);
  EXPECT_EQ(total(bus.faults()), 100u);
}

TEST(CanFaults, CorruptAtRateOneFlipsExactlyOneBitAndE2eRejectsIt) {
  for (const std::uint8_t len : {std::uint8_t{4}, std::uint8_t{8}, std::uint8_t{12}, std::uint8_t{64}}) {
    FakeBus inner;
    FaultInjectingBus bus(inner, only(&FaultConfig::corrupt_rate), 3);
    E2eConfig ec;
    ec.data_id = 0x1000u + 0x182u;
    ec.length = len;
    E2eReceiver rx(ec);
    std::vector<int> hits(len * 8u, 0);
    const std::uint32_t n = 200u * len;
    for (std::uint32_t i = 0; i < n; ++i) {
      const CanFrame f = frame(i, 0x182, len);
      const CanFrame before = f;
      ASSERT_TRUE(bus.send(f));
      EXPECT_TRUE(same(f, before));  // the caller's frame is not touched
      ASSERT_EQ(bus.last_fault(), Fault::kCorrupt);
      ASSERT_EQ(inner.sent.size(), i + 1u);
      const CanFrame& got = inner.sent.back();
      EXPECT_EQ(got.id, f.id);
      EXPECT_EQ(got.len, f.len);
      ASSERT_EQ(differing_bits(got, f), 1) << "len " << int{len} << " frame " << i;
      for (std::size_t b = 0; b < len; ++b)
        for (unsigned k = 0; k < 8; ++k)
          if (((got.data[b] ^ f.data[b]) >> k) & 1u) ++hits[b * 8 + k];
      EXPECT_NE(e2e_crc(ec.data_id, got.data, got.len), got.data[0]);
      EXPECT_EQ(rx.check(got.data, got.len, i), E2eVerdict::kWrongCrc);
      EXPECT_EQ(rx.check(f.data, f.len, i), E2eVerdict::kOk);  // the original was valid
    }
    for (std::size_t k = 0; k < hits.size(); ++k) EXPECT_GT(hits[k], 0) << "bit " << k << " never flipped";
    EXPECT_EQ(bus.faults().corrupted, n);
    EXPECT_EQ(rx.counters().count(E2eVerdict::kWrongCrc), n);
  }
}

TEST(CanFaults, CorruptOfAnEmptyFramePassesIt) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::corrupt_rate), 3);
  CanFrame f;
  f.id = 0x123;
  f.len = 0;
  ASSERT_TRUE(bus.send(f));
  EXPECT_EQ(bus.last_fault(), Fault::kPass);
  ASSERT_EQ(inner.sent.size(), 1u);
  EXPECT_TRUE(same(inner.sent[0], f));
  EXPECT_EQ(bus.faults().passed, 1u);
  EXPECT_EQ(bus.faults().corrupted, 0u);
}

TEST(CanFaults, DelayAtRateOneHoldsFramesUntilReleaseThenSendsThemInOrder) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::delay_rate), 4);
  std::vector<CanFrame> in;
  for (std::uint32_t tick = 0; tick < 3; ++tick) {
    EXPECT_EQ(bus.release_delayed(), tick == 0 ? 0u : 5u);
    ASSERT_EQ(inner.sent.size(), in.size());  // nothing of this tick yet
    for (std::uint32_t i = 0; i < 5; ++i) {
      in.push_back(frame(tick * 5 + i, 0x182 + i));
      ASSERT_TRUE(bus.send(in.back()));
      EXPECT_EQ(bus.last_fault(), Fault::kDelay);
    }
    EXPECT_EQ(inner.sent.size(), tick * 5u);
    EXPECT_EQ(bus.delayed_pending(), 5u);
  }
  EXPECT_EQ(bus.release_delayed(), 5u);
  EXPECT_EQ(bus.delayed_pending(), 0u);
  EXPECT_EQ(bus.release_delayed(), 0u);
  ASSERT_EQ(inner.sent.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_TRUE(same(inner.sent[i], in[i])) << i;
  EXPECT_EQ(bus.faults().delayed, 15u);
  EXPECT_EQ(bus.faults().delay_overflow, 0u);
}

// The flight computer's SIL wiring: the injector follows the SYNC frames sent through it, so
// the flight software needs no hook of the simulation (set_tick, release_delayed, arming).
TEST(CanFaults, FollowingSyncArmsAtTheFirstSyncTakesItsTickAndReleasesDelayedFramesAfterIt) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::delay_rate), 4);
  bus.follow_sync(Profile::kFd);
  EXPECT_FALSE(bus.armed());
  ASSERT_TRUE(bus.send(frame(0)));  // the handshake before SYNC 0: forwarded, not counted
  EXPECT_EQ(inner.sent.size(), 1u);
  EXPECT_EQ(total(bus.faults()), 0u);
  E2eTx tx(Profile::kFd);
  for (std::int64_t k = 0; k < 3; ++k) {
    CanFrame sync;
    ASSERT_TRUE(pack_sync(Profile::kFd, k, tx, sync));
    const std::size_t before = inner.sent.size();
    ASSERT_TRUE(bus.send(sync));
    EXPECT_TRUE(bus.armed());
    EXPECT_EQ(bus.last_fault(), Fault::kExempt);  // SYNC is the simulation's: never faulted
    // SYNC k first, then the frames delayed in tick k - 1 (late: after SYNC k).
    ASSERT_EQ(inner.sent.size(), before + 1 + (k == 0 ? 0u : 2u));
    EXPECT_TRUE(same(inner.sent[before], sync));
    for (std::uint32_t i = 0; i < 2; ++i) ASSERT_TRUE(bus.send(frame(static_cast<std::uint32_t>(k) * 2 + i)));
    EXPECT_EQ(bus.delayed_pending(), 2u);
  }
  EXPECT_EQ(bus.faults().delayed, 6u);
  EXPECT_EQ(bus.faults().exempt, 3u);
}

TEST(CanFaults, FollowingSyncTimesTheOutageWindowByTheSyncTick) {
  FakeBus inner;
  FaultConfig cfg;
  cfg.outage_node = 2;  // JD1: its state frame 0x182
  cfg.outage_start_tick = 5;
  cfg.outage_ticks = 2;
  FaultInjectingBus bus(inner, cfg, 4);
  bus.follow_sync(Profile::kFd);
  E2eTx tx(Profile::kFd);
  std::vector<std::int64_t> silent;
  for (std::int64_t k = 0; k < 10; ++k) {
    CanFrame sync;
    ASSERT_TRUE(pack_sync(Profile::kFd, k, tx, sync));
    ASSERT_TRUE(bus.send(sync));
    const std::size_t before = inner.sent.size();
    ASSERT_TRUE(bus.send(frame(static_cast<std::uint32_t>(k), 0x182)));
    if (inner.sent.size() == before) silent.push_back(k);
  }
  EXPECT_EQ(silent, (std::vector<std::int64_t>{5, 6}));
  EXPECT_EQ(bus.faults().outage, 2u);
}

TEST(CanFaults, DelayQueueOverflowSendsAtOnceAndCounts) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::delay_rate), 4);
  constexpr std::size_t kCap = FaultInjectingBus::kDelayCapacity;
  std::vector<CanFrame> in;
  for (std::uint32_t i = 0; i < kCap + 4; ++i) {
    in.push_back(frame(i));
    ASSERT_TRUE(bus.send(in.back()));
    EXPECT_EQ(bus.last_fault(), i < kCap ? Fault::kDelay : Fault::kDelayOverflow);
  }
  // The overflowing four went straight through, in order.
  ASSERT_EQ(inner.sent.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_TRUE(same(inner.sent[i], in[kCap + i]));
  EXPECT_EQ(bus.faults().delayed, kCap);
  EXPECT_EQ(bus.faults().delay_overflow, 4u);
  EXPECT_EQ(bus.delayed_pending(), kCap);
  // Then the held ones, oldest first.
  EXPECT_EQ(bus.release_delayed(), kCap);
  ASSERT_EQ(inner.sent.size(), kCap + 4);
  for (std::size_t i = 0; i < kCap; ++i) EXPECT_TRUE(same(inner.sent[4 + i], in[i]));
  // The queue is usable again (and wraps around its ring buffer).
  for (std::uint32_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(bus.send(frame(100 + i)));
    EXPECT_EQ(bus.last_fault(), Fault::kDelay);
  }
  EXPECT_EQ(bus.release_delayed(), 3u);
  EXPECT_TRUE(same(inner.sent.back(), frame(102)));
  EXPECT_EQ(total(bus.faults()), kCap + 4 + 3);
}

TEST(CanFaults, DuplicateAtRateOneSendsTwiceAndE2eSeesARepeat) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::duplicate_rate), 5);
  E2eConfig ec;
  ec.data_id = 0x1000u + 0x182u;
  ec.length = 12;
  E2eReceiver rx(ec);
  for (std::uint32_t i = 0; i < 50; ++i) {
    const CanFrame f = frame(i);
    ASSERT_TRUE(bus.send(f));
    EXPECT_EQ(bus.last_fault(), Fault::kDuplicate);
    ASSERT_EQ(inner.sent.size(), 2u * (i + 1));
    EXPECT_TRUE(same(inner.sent[2 * i], f));
    EXPECT_TRUE(same(inner.sent[2 * i + 1], f));
    EXPECT_EQ(rx.check(inner.sent[2 * i].data, 12, i), E2eVerdict::kOk);
    EXPECT_EQ(rx.check(inner.sent[2 * i + 1].data, 12, i), E2eVerdict::kRepeated);
  }
  EXPECT_EQ(bus.faults().duplicated, 50u);
}

TEST(CanFaults, ExemptIdsAreNeverFaulted) {
  FakeBus inner;
  FaultInjectingBus bus(inner, only(&FaultConfig::drop_rate), 1);
  bus.exempt_id(0x080);  // SYNC
  bus.exempt_id(0x000);  // RUN_CONTROL
  for (std::uint32_t i = 0; i < 30; ++i) {
    const std::uint32_t id = i % 3 == 0 ? 0x080u : i % 3 == 1 ? 0x000u : 0x182u;
    ASSERT_TRUE(bus.send(frame(i, id, 8)));
    EXPECT_EQ(bus.last_fault(), id == 0x182u ? Fault::kDrop : Fault::kExempt);
  }
  ASSERT_EQ(inner.sent.size(), 20u);
  for (const CanFrame& f : inner.sent) EXPECT_NE(f.id, 0x182u);
  EXPECT_EQ(bus.faults().exempt, 20u);
  EXPECT_EQ(bus.faults().dropped, 10u);
  // An extended id with the same number is a different frame: not exempt.
  CanFrame ext = frame(0, 0x080, 8);
  ext.extended = true;
  ASSERT_TRUE(bus.send(ext));
  EXPECT_EQ(bus.last_fault(), Fault::kDrop);
}

// Fates of `n` non-exempt frames through a fresh bus.
std::vector<Fault> fates(const FaultConfig& cfg, std::uint64_t stream, std::size_t n, bool interleave_exempt = false) {
  FakeBus inner;
  FaultInjectingBus bus(inner, cfg, stream);
  bus.exempt_id(0x080);
  std::vector<Fault> out;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (interleave_exempt && i % 3 == 0) bus.send(frame(i, 0x080, 6));
    if (i % 4 == 0) bus.release_delayed();
    // Content varies with interleave_exempt too: the fate must not depend on it.
    bus.send(frame(interleave_exempt ? i * 7u + 1u : i, 0x182, 12));
    out.push_back(bus.last_fault());
  }
  return out;
}

FaultConfig mixed(std::uint64_t seed) {
  FaultConfig c;
  c.drop_rate = c.corrupt_rate = c.delay_rate = c.duplicate_rate = 0.1;
  c.seed = seed;
  return c;
}

TEST(CanFaults, FateIsAPureFunctionOfSeedStreamAndIndex) {
  constexpr std::size_t kN = 20000;
  const std::vector<Fault> a = fates(mixed(7), 2, kN);
  EXPECT_EQ(fates(mixed(7), 2, kN), a);
  // Exempt frames do not advance n; frame content and releases do not matter.
  EXPECT_EQ(fates(mixed(7), 2, kN, true), a);

  // Another stream or another seed: another sequence, agreeing as often as independent draws
  // would (P = 0.6^2 + 4 * 0.1^2 = 0.4), within 4 sigma.
  const double p = 0.4;
  const double n = static_cast<double>(kN);
  const double sigma = std::sqrt(n * p * (1 - p));
  for (const auto& b : {fates(mixed(7), 3, kN), fates(mixed(8), 2, kN), fates(mixed(2), 7, kN)}) {
    ASSERT_NE(b, a);
    std::size_t agree = 0;
    for (std::size_t i = 0; i < kN; ++i) agree += a[i] == b[i] ? 1u : 0u;
    EXPECT_NEAR(static_cast<double>(agree), n * p, 4 * sigma);
  }
}

TEST(CanFaults, SameSeedAndStreamCorruptTheSameBits) {
  FakeBus x, y;
  FaultInjectingBus bx(x, only(&FaultConfig::corrupt_rate, 9), 6);
  FaultInjectingBus by(y, only(&FaultConfig::corrupt_rate, 9), 6);
  FakeBus z;
  FaultInjectingBus bz(z, only(&FaultConfig::corrupt_rate, 9), 7);
  for (std::uint32_t i = 0; i < 500; ++i) {
    bx.send(frame(i, 0x185, 32));
    by.send(frame(i, 0x185, 32));
    bz.send(frame(i, 0x185, 32));
  }
  ASSERT_EQ(x.sent.size(), 500u);
  std::size_t same_as_other_stream = 0;
  for (std::size_t i = 0; i < 500; ++i) {
    EXPECT_TRUE(same(x.sent[i], y.sent[i])) << i;
    same_as_other_stream += same(x.sent[i], z.sent[i]) ? 1u : 0u;
  }
  EXPECT_LT(same_as_other_stream, 20u);  // 1/256 each if independent
}

TEST(CanFaults, ObservedRatesMatchTheConfiguredOnesWithin4Sigma) {
  FakeBus inner;
  FaultConfig cfg;
  cfg.drop_rate = cfg.corrupt_rate = cfg.delay_rate = cfg.duplicate_rate = 0.01;
  cfg.seed = 12345;
  FaultInjectingBus bus(inner, cfg, 2);
  constexpr std::uint32_t kN = 100000;
  std::size_t expected_sent = 0;
  for (std::uint32_t i = 0; i < kN; ++i) {
    if (i % 7 == 0) expected_sent += bus.release_delayed();  // one sender tick = 7 frames
    const CanFrame f = frame(i);
    const std::size_t before = inner.sent.size();
    ASSERT_TRUE(bus.send(f));
    const std::size_t out = inner.sent.size() - before;
    switch (bus.last_fault()) {
      case Fault::kPass: ASSERT_EQ(out, 1u); EXPECT_TRUE(same(inner.sent.back(), f)); break;
      case Fault::kDrop: case Fault::kDelay: ASSERT_EQ(out, 0u); break;
      case Fault::kCorrupt: ASSERT_EQ(out, 1u); EXPECT_EQ(differing_bits(inner.sent.back(), f), 1); break;
      case Fault::kDuplicate: ASSERT_EQ(out, 2u); break;
      default: FAIL() << to_string(bus.last_fault());
    }
    expected_sent += out;
  }
  expected_sent += bus.release_delayed();
  EXPECT_EQ(inner.sent.size(), expected_sent);

  const FaultCounters& c = bus.faults();
  EXPECT_EQ(total(c), kN);
  EXPECT_EQ(c.delay_overflow, 0u);
  EXPECT_EQ(c.exempt, 0u);
  auto within = [&](std::uint64_t observed, double p, const char* what) {
    const double sigma = std::sqrt(kN * p * (1 - p));
    EXPECT_NEAR(static_cast<double>(observed), kN * p, 4 * sigma) << what;
  };
  within(c.dropped, 0.01, "dropped");
  within(c.corrupted, 0.01, "corrupted");
  within(c.delayed, 0.01, "delayed");
  within(c.duplicated, 0.01, "duplicated");
  within(c.passed, 0.96, "passed");
}

TEST(CanFaults, InnerSendFailureIsReportedExceptForDrops) {
  FakeBus inner;
  inner.fail_sends = true;
  {
    FaultInjectingBus bus(inner, FaultConfig{}, 1);
    EXPECT_FALSE(bus.send(frame(0)));
    bus.exempt_id(0x080);
    EXPECT_FALSE(bus.send(frame(0, 0x080, 6)));
  }
  {
    FaultInjectingBus bus(inner, only(&FaultConfig::corrupt_rate), 1);
    EXPECT_FALSE(bus.send(frame(0)));
  }
  {
    FaultInjectingBus bus(inner, only(&FaultConfig::duplicate_rate), 1);
    EXPECT_FALSE(bus.send(frame(0)));
  }
  {
    FaultInjectingBus bus(inner, only(&FaultConfig::drop_rate), 1);
    EXPECT_TRUE(bus.send(frame(0)));
  }
  {
    FaultInjectingBus bus(inner, only(&FaultConfig::delay_rate), 1);
    EXPECT_TRUE(bus.send(frame(0)));
    EXPECT_TRUE(bus.send(frame(1)));
    EXPECT_EQ(bus.release_delayed(), 0u);  // refused by the inner bus: discarded, not retried
    EXPECT_EQ(bus.delayed_pending(), 0u);
    inner.fail_sends = false;
    EXPECT_EQ(bus.release_delayed(), 0u);
    EXPECT_TRUE(inner.sent.empty());
  }
}

TEST(CanFaults, EverythingElseForwardsToTheInnerBus) {
  FakeBus inner;
  CanFrame f = frame(3);
  inner.rx.push_back(f);
  FaultInjectingBus bus(inner, only(&FaultConfig::drop_rate), 1);  // faults are on sends only
  CanBus& b = bus;
  EXPECT_TRUE(b.is_open());
  inner.open = false;
  EXPECT_FALSE(b.is_open());
  CanFrame got;
  EXPECT_EQ(b.recv(got, 1234), RecvStatus::kFrame);
  EXPECT_TRUE(same(got, f));
  EXPECT_EQ(inner.last_timeout_us, 1234);
  EXPECT_EQ(b.recv(got, 0), RecvStatus::kTimeout);
  b.ignore_id(0x181);
  ASSERT_EQ(inner.ignored.size(), 1u);
  EXPECT_EQ(inner.ignored[0], 0x181u);
  EXPECT_EQ(b.fileno(), 42);
  EXPECT_EQ(&b.stats(), &inner.stats());
  EXPECT_EQ(b.stats().frames_received, 1u);
  EXPECT_STREQ(b.last_error(), "fake error");
}

TEST(CanFaults, ValidateAcceptsRatesInRangeSummingToAtMostOne) {
  std::string err;
  EXPECT_TRUE(validate(FaultConfig{}, err)) << err;
  FaultConfig c;
  c.drop_rate = c.corrupt_rate = c.delay_rate = c.duplicate_rate = 0.25;
  EXPECT_TRUE(validate(c, err)) << err;
  c.drop_rate = 0.2;
  c.corrupt_rate = 0.4;
  c.delay_rate = 0.3;
  c.duplicate_rate = 0.1;
  ASSERT_GT(c.drop_rate + c.corrupt_rate + c.delay_rate + c.duplicate_rate, 1.0);  // 1 + 2^-52 in double
  EXPECT_TRUE(validate(c, err)) << err;
  EXPECT_TRUE(validate(only(&FaultConfig::duplicate_rate), err)) << err;
}

TEST(CanFaults, ValidateRejectsNegativeTooLargeAndNaNRatesNamingTheKey) {
  const struct {
    double FaultConfig::*rate;
    const char* key;
  } keys[] = {{&FaultConfig::drop_rate, "drop_rate"},
              {&FaultConfig::corrupt_rate, "corrupt_rate"},
              {&FaultConfig::delay_rate, "delay_rate"},
              {&FaultConfig::duplicate_rate, "duplicate_rate"}};
  const double bad[] = {-0.1, -1e-300, 1.0000001, 2.0, std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const auto& k : keys) {
    for (const double v : bad) {
      FaultConfig c;
      c.*k.rate = v;
      std::string err;
      EXPECT_FALSE(validate(c, err)) << k.key << " = " << v;
      EXPECT_NE(err.find(std::string(k.key) + " must be in [0, 1]"), std::string::npos) << err;
    }
  }
}

TEST(CanFaults, ValidateRejectsASumAboveOne) {
  FaultConfig c;
  c.drop_rate = 0.5;
  c.corrupt_rate = 0.7;
  std::string err;
  EXPECT_FALSE(validate(c, err));
  EXPECT_NE(err.find("the rates sum to 1.2 > 1"), std::string::npos) << err;
  c.corrupt_rate = 0.3;
  c.delay_rate = 0.1;
  c.duplicate_rate = 0.2;
  EXPECT_FALSE(validate(c, err));
  EXPECT_NE(err.find("sum to 1.1 > 1"), std::string::npos) << err;
}

}  // namespace
}  // namespace flexarm::can
