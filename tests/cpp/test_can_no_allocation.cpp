// The CAN paths of the control loop allocate nothing after init: datagram encode/decode, E2E,
// message packing and assembly, bus timing, the fault injector and the udp_multicast socket (where multicast works;
// tests/py/test_can_interop.py runs this binary inside a private network namespace too).

#include <net/if.h>

#include <gtest/gtest.h>

#include <cstring>

#include <string>

#include "drivers/can/bus_timing.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "drivers/can/udp_multicast_bus.hpp"
#include "support/malloc_counter.hpp"

namespace flexarm::can {
namespace {

using testing::MallocCounter;

TEST(CanNoAllocation, CounterSeesAllocations) { EXPECT_TRUE(flexarm::testing::malloc_counter_works()); }

// A bus that takes every frame (the fault injector's inner bus).
class NullBus final : public CanBus {
 public:
  bool is_open() const override { return true; }
  bool send(const CanFrame&) override { return ++stats_.frames_sent, true; }
  RecvStatus recv(CanFrame&, std::int64_t) override { return RecvStatus::kTimeout; }
  void ignore_id(std::uint32_t) override {}
  int fileno() const override { return -1; }
  const CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }

 private:
  CanBusStats stats_;
};

TEST(CanNoAllocation, FaultInjectorInSteadyState) {
  NullBus inner;
  FaultConfig cfg;
  cfg.drop_rate = cfg.corrupt_rate = cfg.delay_rate = cfg.duplicate_rate = 0.05;
  cfg.outage_node = 6;
  cfg.outage_start_tick = 100;
  cfg.outage_ticks = 50;
  cfg.error_node = 5;  // BASE: transmit errors, bus-off and recovery, again and again
  cfg.error_start_tick = 1000;
  cfg.error_ticks = 500;
  FaultInjectingBus bus(inner, cfg, 1);
  bus.exempt_id(0x080);
  E2eTx tx(Profile::kFd);
  SensorSample s;
  CanFrame f[kMaxSampleFrames];
  MallocCounter counter;
  for (std::int64_t k = 0; k < 20000; ++k) {
    bus.set_tick(k);
    bus.release_delayed();
    s.tick = k;
    const std::size_t n = pack_sample(Profile::kFd, s, tx, f, kMaxSampleFrames);
    for (std::size_t i = 0; i < n; ++i) ASSERT_TRUE(bus.send(f[i]));
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  const FaultCounters& c = bus.faults();
  EXPECT_GT(c.dropped * c.corrupted * c.delayed * c.duplicated * c.outage, 0u);  // every path ran
  EXPECT_GT(c.tx_errors * c.bus_off_frames * bus.error_confinement().counters().recoveries, 0u);
}

// One tick of both directions through the datagram format; returns frames handled.
int one_tick(Profile p, std::int64_t k, E2eTx& tx, SampleAssembler& sa, CommandAssembler& ca, E2eRx& rx) {
  CanFrame f[1 + kMaxSampleFrames + kMaxCommandFrames + 1];
  SensorSample s;
  s.tick = k;
  s.joint_angle[0] = 2.9 + 1e-4 * static_cast<double>(k % 100);
  s.hook_pos_m = 0.999;
  ActuatorCommand c;
  c.tick = k;
  c.tau_Nm[1] = 100.0;
  std::size_t n = 0;
  if (!pack_sync(p, k, tx, f[n++])) return -1;
  n += pack_sample(p, s, tx, f + n, kMaxSampleFrames);
  n += pack_command(p, c, tx, f + n, kMaxCommandFrames);
  if (!pack_heartbeat(p, Node::kJd2, NmtState::kOperational, 0, tx, f[n++])) return -1;
  sa.begin_tick(k);
  ca.begin_tick(k);
  int handled = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t buf[kMaxEncodedFrameSize];
    const std::size_t len = encode_datagram(f[i], 1.0, nullptr, buf, sizeof buf);
    CanFrame g;
    if (len == 0 || decode_datagram(buf, len, g) != DatagramError::kNone) return -1;
    std::int64_t tick;
    Node node;
    NmtState st;
    std::uint8_t status;
    if (unpack_sync(p, g, tick)) {
      if (rx.check(g, tick) != E2eVerdict::kOk) return -1;
    } else if (unpack_heartbeat(p, g, node, st, status)) {
      if (rx.check(g, k) != E2eVerdict::kOk) return -1;
    } else if (sa.accept(g) != RxResult::kAccepted && ca.accept(g) != RxResult::kAccepted) {
      return -1;
    }
    ++handled;
  }
  if (!sa.complete() || !ca.complete() || sa.check_fresh(k) != 0 || ca.check_fresh(k) != 0) return -1;
  BusPacer::Slot slots[16];
  if (!pace_tick(f, n, 0, rates_of(profile_spec(p)), Stuffing::kWorstCase, slots)) return -1;
  return handled;
}

TEST(CanNoAllocation, CodecE2eConversionsAndTimingInSteadyState) {
  for (Profile p : {Profile::kFd, Profile::kClassic}) {
    E2eTx tx(p);
    E2eRx rx(p);
    SampleAssembler sa(p, 1000.0);
    CommandAssembler ca(p, 1000.0);
    ASSERT_GT(one_tick(p, 0, tx, sa, ca, rx), 0);  // warm-up
    MallocCounter counter;
    int frames = 0;
    double load = 0;
    for (std::int64_t k = 1; k < 3001; ++k) {
      const int n = one_tick(p, k, tx, sa, ca, rx);
      ASSERT_GT(n, 0) << to_string(p) << " tick " << k;
      frames += n;
      if (k % 100 == 0) load += profile_bus_load(profile_spec(p), Stuffing::kWorstCase).worst_tick_load;
    }
    EXPECT_EQ(counter.allocations(), 0u) << to_string(p);
    EXPECT_EQ(counter.frees(), 0u) << to_string(p);
    EXPECT_GT(frames, 3000 * 8);
    EXPECT_GT(load, 0);
    EXPECT_EQ(sa.counters().completed, 3001u);
  }
}

// Socket traffic only inside a private network namespace whose sole interface is lo.
std::string not_private_netns() {
  struct if_nameindex* ifs = if_nameindex();
  std::string others;
  for (struct if_nameindex* i = ifs; i != nullptr && i->if_index != 0; ++i)
    if (std::strcmp(i->if_name, "lo") != 0) others += std::string(" ") + i->if_name;
  if (ifs != nullptr) if_freenameindex(ifs);
  return others.empty() ? "" : "not a private network namespace: interfaces" + others +
                                   " (tests/py/test_can_interop.py runs this inside `unshare -n`)";
}

TEST(CanNoAllocation, UdpMulticastSendAndReceiveInSteadyState) {
  const std::string why = not_private_netns();
  if (!why.empty()) GTEST_SKIP() << why;
  UdpMulticastConfig cfg;
  cfg.port = 43202;
  UdpMulticastCanBus a, b;
  std::string err;
  if (!a.open(cfg, err)) GTEST_SKIP() << "no IPv4 multicast here: " << err;
  ASSERT_TRUE(b.open(cfg, err)) << err;
  a.ignore_id(0x182);
  CanFrame f;
  f.id = 0x182;
  f.fd = true;
  f.brs = true;
  f.len = 12;
  if (!a.send(f)) GTEST_SKIP() << "no IPv4 multicast route here: " << a.last_error();
  CanFrame g;
  ASSERT_EQ(b.recv(g, 1'000'000), RecvStatus::kFrame);
  MallocCounter counter;
  int received = 0;
  for (int i = 0; i < 2000; ++i) {
    f.data[0] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE(a.send(f));
    if (b.recv(g, 1'000'000) == RecvStatus::kFrame) ++received;
    a.recv(g, 0);  // own frames are filtered without allocating
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_EQ(received, 2000);
}

}  // namespace
}  // namespace flexarm::can
