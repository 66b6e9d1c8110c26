// The flight computer's lockstep tick on the arm's CAN bus allocates nothing in steady state:
// SYNC and heartbeat out, collection and E2E checks of the node frames, hold of lost frames,
// the safe state (stale data, invalid sample, lost node), the controller step and the command
// frames. First over an in-memory scripted bus that plays the arm's nodes and allocates nothing
// either; then over the real udp_multicast bus in a private network namespace, the nodes
// answered by a second thread (MallocCounter counts the whole process, so both threads must
// stay allocation-free).

#include <gtest/gtest.h>
#include <sched.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "fsw/can_flight_computer.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "drivers/can/udp_multicast_bus.hpp"
#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "support/frame_fifo.hpp"
#include "support/malloc_counter.hpp"

namespace flexarm {
namespace {

constexpr can::Profile kFd = can::Profile::kFd;
constexpr double kRateHz = 1000.0;
constexpr std::uint32_t kSyncId = 0x080;
constexpr std::uint32_t kRunControlId = 0x000;
constexpr can::Node kNodes[kArmNodes] = {can::Node::kJd1,  can::Node::kJd2, can::Node::kJd3, can::Node::kBase,
                                         can::Node::kSgu,  can::Node::kPiezo, can::Node::kGrip};
constexpr int kSguNode = 4;
constexpr std::size_t kBaseFrame = 3, kSguFrame = 4;
constexpr std::int64_t kWarmup = 1000, kTicks = 10000;
constexpr std::size_t kMaxAnswer = kArmNodes + can::kMaxSampleFrames + 4;

std::uint32_t bit(std::size_t i) { return std::uint32_t{1} << i; }

// The faults of tick k: a lost frame every 250 ticks (hold), a corrupted one every 333 (hold),
// SGU_STATE lost for 40 ticks (hold, then stale: SAFE), a NaN (invalid: SAFE), SGU's heartbeat
// lost for 400 ticks (lost node: SAFE). Every 2000 ticks a lost SYNC (sent again after the
// FC's quiet time) and a forger's SYNC and TICK_DONE 5000 ticks ahead with the next E2E
// counters (foreign, implausible). All of them after the warm-up too.
struct Plan {
  std::uint32_t drop = 0, corrupt = 0, mute_heartbeat = 0;
  bool nan = false;
  bool lose_sync = false, forge = false;
};
constexpr std::int64_t kLostSyncs = 5, kForgeries = 6;  // in [0, kWarmup + kTicks)
Plan plan_of(std::int64_t k) {
  Plan p;
  if (k % 250 == 100) p.drop |= bit(static_cast<std::size_t>((k / 250) % 6));
  if (k % 333 == 7) p.corrupt |= bit(kBaseFrame);
  if (k >= 5000 && k < 5040) p.drop |= bit(kSguFrame);
  if (k == 8000) p.nan = true;
  if (k >= 9000 && k < 9400) p.mute_heartbeat |= bit(kSguNode);
  p.lose_sync = k % 2000 == 1500;
  p.forge = k % 2000 == 700;
  return p;
}

// The arm's nodes and EGSE (as plant_sil/can_arm_nodes.cpp): what they send in answer to the
// FC's first heartbeat and to SYNC k, and what they make of the FC's commands. No allocation.
class NodeEmulator {
 public:
  explicit NodeEmulator(const std::vector<SensorSample>& samples) : samples_(samples), tx_(kFd), cmd_asm_(kFd, kRateHz) {
    const can::ProfileSpec& spec = can::profile_spec(kFd);
    for (int n = 0; n < kArmNodes; ++n) {
      const can::FrameSpec* hb = can::find_frame(spec, can::heartbeat_id(kNodes[n]));
      hb_period_[n] = hb != nullptr ? hb->period_ticks : 100;
      hb_slot_[n] = hb != nullptr ? hb->slot_ticks : 0;
    }
  }

  std::size_t handshake(can::CanFrame* out) {
    std::size_t m = 0;
    for (can::Node n : kNodes)
      if (can::pack_heartbeat(kFd, n, can::NmtState::kBootUp, 0, tx_, out[m])) ++m;
    if (can::pack_run_control(kFd, can::RunCommand::kStart, 0, tx_, out[m])) ++m;
    return m;
  }

  // The answer to SYNC k (sync: the frame). A SYNC that is not the next tick's is no tick (the
  // forger's, looped back); the first copy of a lost SYNC is answered, a copy after that not.
  std::size_t answer(const can::CanFrame& sync, std::int64_t k, can::CanFrame* out) {
    const Plan plan = plan_of(k);
    if (k == last_k_) {
      if (answered_) return 0;
    } else {
      if (k != last_k_ + 1) return 0;
      last_k_ = k;
      answered_ = false;
      if (plan.lose_sync) return 0;  // lost on the wire: the FC sends it again
    }
    answered_ = true;
    std::size_t m = 0;
    if (plan.forge) {
      if (can::pack_sync(kFd, k + 5000, tx_, out[m])) {  // the FC's next SYNC counter, valid CRC
        const can::FrameSpec* spec = can::find_frame(can::profile_spec(kFd), out[m].id);
        if (spec != nullptr)
          can::e2e_protect(spec->data_id, static_cast<std::uint8_t>((can::e2e_counter_of(sync.data) + 1u) & 0x0Fu),
                           out[m].data, out[m].len);
        ++m;
      }
      can::E2eTx forger = tx_;  // EGSE's next RUN_CONTROL counter
      if (can::pack_run_control(kFd, can::RunCommand::kTickDone, k + 5000, forger, out[m])) ++m;
    }
    for (int n = 0; n < kArmNodes; ++n)
      if (k % hb_period_[n] == hb_slot_[n] &&
          can::pack_heartbeat(kFd, kNodes[n], can::NmtState::kOperational, 0, tx_, out[m]) &&
          (plan.mute_heartbeat & bit(static_cast<std::size_t>(n))) == 0)
        ++m;
    SensorSample s = samples_[static_cast<std::size_t>(k) % samples_.size()];
    s.tick = k;
    s.t_s = static_cast<double>(k) / kRateHz;
    if (plan.nan) s.hook_rate_mps = std::numeric_limits<double>::quiet_NaN();
    can::CanFrame frames[can::kMaxSampleFrames];
    const std::size_t n = can::pack_sample(kFd, s, tx_, frames, can::kMaxSampleFrames);
    for (std::size_t i = 0; i < n; ++i) {
      if ((plan.corrupt & bit(i)) != 0) frames[i].data[5] = static_cast<std::uint8_t>(frames[i].data[5] ^ 0x10u);
      if ((plan.drop & bit(i)) == 0) out[m++] = frames[i];
    }
    if (can::pack_run_control(kFd, can::RunCommand::kTickDone, k, tx_, out[m])) ++m;
    cmd_asm_.begin_tick(k);
    return m;
  }

  // A frame from the FC that is not SYNC or its heartbeat.
  void observe(const can::CanFrame& f) {
    if (cmd_asm_.accept(f) != can::RxResult::kAccepted || !cmd_asm_.complete()) {
      ++bad_commands_;
      return;
    }
    ++commands_;
    if (cmd_asm_.command().mode == ActuatorMode::kSafe) ++safe_commands_;
  }

  std::int64_t commands() const { return commands_.load(); }
  std::int64_t safe_commands() const { return safe_commands_.load(); }
  std::int64_t bad_commands() const { return bad_commands_.load(); }

 private:
  const std::vector<SensorSample>& samples_;
  can::E2eTx tx_;
  can::CommandAssembler cmd_asm_;
  std::int64_t hb_period_[kArmNodes] = {};
  std::int64_t hb_slot_[kArmNodes] = {};
  std::int64_t last_k_ = -1;
  bool answered_ = false;
  // Read by the test's thread while the nodes' thread runs.
  std::atomic<std::int64_t> commands_{0}, safe_commands_{0}, bad_commands_{0};
};

// The nodes on an in-memory bus: their answer to SYNC k is queued inside the FC's send(), in a
// fixed ring buffer.
class ScriptedArmBus final : public can::CanBus {
 public:
  explicit ScriptedArmBus(NodeEmulator& nodes) : nodes_(nodes) {}

  bool is_open() const override { return true; }
  bool send(const can::CanFrame& f) override {
    ++stats_.frames_sent;
    std::int64_t tick;
    can::Node node;
    can::NmtState st;
    std::uint8_t status;
    can::CanFrame out[kMaxAnswer];
    std::size_t n = 0;
    if (can::unpack_sync(kFd, f, tick))
      n = nodes_.answer(f, tick, out);
    else if (can::unpack_heartbeat(kFd, f, node, st, status)) {
      if (!started_) n = nodes_.handshake(out);
      started_ = true;
    } else {
      nodes_.observe(f);
    }
    for (std::size_t i = 0; i < n; ++i) push(out[i]);
    return true;
  }
  can::RecvStatus recv(can::CanFrame& f, std::int64_t timeout_us) override {
    if (queue_.size() == 0) {
      const std::int64_t us = timeout_us < 0 ? 1000000 : std::min<std::int64_t>(timeout_us, 1000000);
      const timespec ts{static_cast<time_t>(us / 1000000), static_cast<long>((us % 1000000) * 1000)};
      nanosleep(&ts, nullptr);
      return can::RecvStatus::kTimeout;
    }
    queue_.pop(f);
    ++stats_.frames_received;
    return can::RecvStatus::kFrame;
  }
  void ignore_id(std::uint32_t) override {}
  int fileno() const override { return -1; }
  const can::CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }
  std::int64_t overflows() const { return queue_.overflows(); }

 private:
  void push(const can::CanFrame& f) { queue_.push(f); }
  NodeEmulator& nodes_;
  can::CanBusStats stats_;
  bool started_ = false;
  testing::FrameFifo<64> queue_;
};

class CanFcNoAllocation : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ConfigErrors errors;
    ASSERT_TRUE(load_plant_config("", plant_cfg_, errors)) << errors.joined();
    ASSERT_TRUE(load_controller_config("", ctrl_, errors)) << errors.joined();
    ASSERT_EQ(ctrl_.scenario.rate_hz, kRateHz);
    ClosedLoop loop(plant_cfg_, ctrl_, compiled_avsc_gain());
    ASSERT_TRUE(loop.ok()) << loop.error();
    samples_ = new std::vector<SensorSample>(static_cast<std::size_t>(kWarmup + kTicks));
    for (SensorSample& s : *samples_) {
      loop.step();
      s = loop.sample();
    }
  }
  static void TearDownTestSuite() {
    delete samples_;
    samples_ = nullptr;
  }

  // What the fault plan makes of the run (every counter must have seen its path).
  static void expect_every_path(const CanFcStats& s, bool over_socket) {
    EXPECT_EQ(s.cycles, kWarmup + kTicks);
    EXPECT_EQ(s.send_failures, 0);
    EXPECT_GE(s.held_ticks, 80);  // the single losses and corruptions, and the SGU gap before it is stale
    // SGU_STATE lost in [5000, 5040): last accepted at 4999, stale from 5010 (> hold_ticks 10)
    // until 5040 (the first frame back fails E2E as "skipped"); recovering from 5041, NORMAL
    // after recover_ticks good ticks.
    EXPECT_EQ(s.stale_data_ticks, 31);
    EXPECT_EQ(s.invalid_samples, 1);  // the NaN of tick 8000: held, not safe
    EXPECT_EQ(s.monitor.non_finite, 1);
    // SGU's heartbeat (slot 62) lost in [9000, 9400): last heard at 8962, lost from 8962 + 350 + 1;
    // the one of 9462 fails E2E ("skipped"), the one of 9562 ends the loss.
    EXPECT_EQ(s.node_losses, 1);
    EXPECT_EQ(s.lost_node_ticks, 9562 - 9313);
    EXPECT_EQ(s.safe_entries, 2);
    EXPECT_EQ(s.safe_ticks, s.stale_data_ticks + s.lost_node_ticks);
    EXPECT_EQ(s.recoveries, 2);
    EXPECT_EQ(s.recovering_ticks, 2 * (SafetyPolicy{}.recover_ticks - 1));
    EXPECT_EQ(s.bad_outputs, 0);
    // Every lost SYNC is sent again; over a real socket a copy more is sent when the nodes are
    // late by the resend time (20 ms: a loaded machine), and it changes nothing but this count.
    if (over_socket) {
      EXPECT_GE(s.syncs_resent, kLostSyncs);
    } else {
      EXPECT_EQ(s.syncs_resent, kLostSyncs);
    }
    EXPECT_EQ(s.foreign_syncs, kForgeries);
    EXPECT_EQ(s.implausible_run_control, kForgeries);
  }

  static PlantConfig plant_cfg_;
  static ControllerParams ctrl_;
  static std::vector<SensorSample>* samples_;
};

PlantConfig CanFcNoAllocation::plant_cfg_;
ControllerParams CanFcNoAllocation::ctrl_;
std::vector<SensorSample>* CanFcNoAllocation::samples_ = nullptr;

TEST_F(CanFcNoAllocation, CounterSeesAllocations) { EXPECT_TRUE(flexarm::testing::malloc_counter_works()); }

TEST_F(CanFcNoAllocation, LockstepTicksOverAScriptedBus) {
  NodeEmulator nodes(*samples_);
  ScriptedArmBus bus(nodes);
  can::FaultInjectingBus wire(bus, can::FaultConfig{}, static_cast<std::uint64_t>(can::Node::kFc));
  wire.follow_sync(kFd);  // as the firmware wires it: the SYNC-following path is counted too
  auto fc = std::make_unique<CanFlightComputer>(ctrl_, compiled_avsc_gain(), wire, kFd, nullptr);
  fc->boot();
  ASSERT_TRUE(fc->wait_for_start(2.0));
  CanFcOptions opts;
  for (std::int64_t k = 0; k < kWarmup; ++k) ASSERT_TRUE(fc->lockstep_tick(k, 5000000, opts)) << "warm-up tick " << k;
  std::int64_t failed = -1;
  {
    testing::MallocCounter counter;
    for (std::int64_t k = kWarmup; k < kWarmup + kTicks && failed < 0; ++k)
      if (!fc->lockstep_tick(k, 5000000, opts)) failed = k;
    EXPECT_EQ(counter.allocations(), 0u);
    EXPECT_EQ(counter.frees(), 0u);
  }
  ASSERT_EQ(failed, -1) << "lockstep tick " << failed << " failed";
  expect_every_path(fc->stats(), /*over_socket=*/false);
  EXPECT_EQ(nodes.commands(), kWarmup + kTicks);
  EXPECT_EQ(nodes.safe_commands(), fc->stats().safe_ticks);
  EXPECT_EQ(nodes.bad_commands(), 0);
  EXPECT_EQ(bus.overflows(), 0);
}

bool enter_private_netns() {
  if (unshare(CLONE_NEWNET) != 0) return false;
  return std::system("ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo") == 0;
}

// The nodes' thread on the udp_multicast bus: answers the FC's first heartbeat and every SYNC.
void serve(can::UdpMulticastCanBus& bus, NodeEmulator& nodes, const std::atomic<bool>& quit,
           std::atomic<std::int64_t>& send_errors) {
  can::CanFrame f;
  can::CanFrame out[kMaxAnswer];
  bool started = false;
  while (!quit.load(std::memory_order_relaxed)) {
    if (bus.recv(f, 20000) != can::RecvStatus::kFrame) continue;
    std::int64_t tick;
    can::Node node;
    can::NmtState st;
    std::uint8_t status;
    std::size_t n = 0;
    if (can::unpack_sync(kFd, f, tick)) {
      n = nodes.answer(f, tick, out);
    } else if (can::unpack_heartbeat(kFd, f, node, st, status)) {
      if (!started && node == can::Node::kFc) n = nodes.handshake(out);
      started = true;
    } else {
      nodes.observe(f);
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!bus.send(out[i])) send_errors.fetch_add(1, std::memory_order_relaxed);
  }
}

TEST_F(CanFcNoAllocation, LockstepTicksOverUdpMulticastInAPrivateNetworkNamespace) {
  if (!enter_private_netns()) GTEST_SKIP() << "cannot create a private network namespace (needs root or CAP_SYS_ADMIN)";
  can::UdpMulticastConfig cfg;
  cfg.port = 43217;
  cfg.receive_buffer_bytes = 1 << 20;
  std::string err;
  auto fc_bus = std::make_unique<can::UdpMulticastCanBus>();
  auto node_bus = std::make_unique<can::UdpMulticastCanBus>();
  ASSERT_TRUE(fc_bus->open(cfg, err)) << err;
  ASSERT_TRUE(node_bus->open(cfg, err)) << err;
  // Each side ignores what it sends itself (multicast loopback returns it).
  for (std::size_t i = 0; i < can::sample_frame_count(kFd); ++i) node_bus->ignore_id(can::sample_frame_id(kFd, i));
  for (can::Node n : kNodes) node_bus->ignore_id(can::heartbeat_id(n));
  node_bus->ignore_id(kRunControlId);
  NodeEmulator nodes(*samples_);
  can::FaultInjectingBus wire(*fc_bus, can::FaultConfig{}, static_cast<std::uint64_t>(can::Node::kFc));
  wire.follow_sync(kFd);
  auto fc = std::make_unique<CanFlightComputer>(ctrl_, compiled_avsc_gain(), wire, kFd, nullptr);
  fc->boot();
  std::atomic<bool> quit{false};
  std::atomic<std::int64_t> send_errors{0};
  std::thread server(serve, std::ref(*node_bus), std::ref(nodes), std::cref(quit), std::ref(send_errors));
  struct Join {
    std::atomic<bool>& quit;
    std::thread& t;
    ~Join() {
      quit = true;
      if (t.joinable()) t.join();
    }
  } join{quit, server};
  ASSERT_TRUE(fc->wait_for_start(5.0));
  CanFcOptions opts;
  for (std::int64_t k = 0; k < kWarmup; ++k) ASSERT_TRUE(fc->lockstep_tick(k, 5000000, opts)) << "warm-up tick " << k;
  std::int64_t failed = -1;
  std::size_t allocations = 0, frees = 0;
  {
    testing::MallocCounter counter;
    for (std::int64_t k = kWarmup; k < kWarmup + kTicks && failed < 0; ++k)
      if (!fc->lockstep_tick(k, 5000000, opts)) failed = k;
    allocations = counter.allocations();
    frees = counter.frees();
  }
  ASSERT_EQ(failed, -1) << "lockstep tick " << failed << " failed";
  // The last command reaches the nodes' thread shortly after the last tick.
  for (int i = 0; i < 200 && nodes.commands() < kWarmup + kTicks; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  quit = true;
  server.join();
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(frees, 0u);
  expect_every_path(fc->stats(), /*over_socket=*/true);
  EXPECT_EQ(send_errors.load(), 0);
  EXPECT_EQ(nodes.commands(), kWarmup + kTicks);
  EXPECT_EQ(nodes.safe_commands(), fc->stats().safe_ticks);
  EXPECT_EQ(nodes.bad_commands(), 0);
  EXPECT_EQ(fc->stats().e2e_rejected_other, 1);  // SGU's first heartbeat after its gap only
  EXPECT_EQ(fc->stats().unknown_frames, 0);
}

}  // namespace
}  // namespace flexarm
