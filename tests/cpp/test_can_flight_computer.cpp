// The flight computer on the arm's CAN bus (firmware/fsw/can_flight_computer.*) against an
// in-memory scripted bus that plays the arm's nodes and EGSE as plant_sil/can_arm_nodes.cpp
// does: on SYNC k the heartbeats due, the six FD state frames of tick k (packed from samples of
// the paper scenario with the nodes' own E2E counters), then RUN_CONTROL TICK_DONE k. No
// sockets and no threads: the answer to SYNC k is queued inside send(), so the FC reads it in
// the same call sequence and every run is deterministic. A per-test script says, tick by tick,
// which frames are lost, corrupted, from the wrong tick, NaN, or whether the nodes stay silent.

#include <gtest/gtest.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "fsw/can_flight_computer.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "flexarm_can_dbc.hpp"
#include "support/frame_fifo.hpp"

namespace flexarm {
namespace {

constexpr can::Profile kFd = can::Profile::kFd;
constexpr double kRateHz = 1000.0;
constexpr std::uint32_t kSyncId = 0x080;
constexpr can::Node kNodes[kArmNodes] = {can::Node::kJd1,  can::Node::kJd2, can::Node::kJd3, can::Node::kBase,
                                         can::Node::kSgu,  can::Node::kPiezo, can::Node::kGrip};
// Index of a node in kNodes (and in the masks of TickPlan::mute_heartbeat).
constexpr int kSguNode = 4;
// Index of a state frame in the FD sample (sample_frame_id(kFd, i)).
constexpr std::size_t kJd2Frame = 1, kBaseFrame = 3, kSguFrame = 4, kGripFrame = 5;
// Every FD state frame carries TickLow at bytes 2..3 (little endian).
static_assert(can::dbc::fd::JD1_STATE::TickLow.start_bit == 16 && can::dbc::fd::SGU_STATE::TickLow.start_bit == 16 &&
                  can::dbc::fd::GRIP_STATE::TickLow.start_bit == 16 && can::dbc::fd::GRIP_STATE::TickLow.length == 16,
              "TickLow moved: update ScriptedArmBus::answer");

double f32(double v) { return static_cast<double>(static_cast<float>(v)); }
std::uint32_t bit(std::size_t i) { return std::uint32_t{1} << i; }

// What the nodes and EGSE do in answer to SYNC k (default: what the plant does).
struct TickPlan {
  bool answer = true;                // false: silence (no heartbeat, no state frame, no TICK_DONE)
  bool tick_done = true;             // RUN_CONTROL TICK_DONE k after the node frames
  bool stop = false;                 // RUN_CONTROL STOP k, last
  std::uint8_t stop_token = 0;       // the run token of that STOP (the FC's is 0)
  std::uint32_t drop = 0;            // bit i: state frame i lost on the wire (packed: its E2E counter advanced)
  std::uint32_t corrupt = 0;         // bit i: one data bit of state frame i flipped after E2E protection
  std::uint32_t wrong_tick = 0;      // bit i: state frame i carries the TickLow of tick k - 1 (E2E valid)
  std::uint32_t duplicate = 0;       // bit i: state frame i sent twice (same counter)
  std::uint32_t mute_heartbeat = 0;  // bit n: the heartbeat of kNodes[n] lost on the wire
  std::uint32_t stopped_heartbeat = 0;  // bit n: the heartbeat of kNodes[n] says NMT stopped
  bool nan = false;                  // joint_rate[2] of the sample is NaN
  bool lose_sync = false;            // SYNC k lost on the wire: the nodes answer only its copy (retransmission)
  bool lose_tick_done = false;       // TICK_DONE k lost on the wire: sent again (the same bytes) on SYNC k's copy
  // A forger's RUN_CONTROL before the node frames, with EGSE's next E2E counter and the run's
  // token: its command and tick (forge_tick < 0: none).
  can::RunCommand forge_command = can::RunCommand::kTickDone;
  std::int64_t forge_tick = -1;
  std::int64_t forge_sync_tick = -1; // a forger's SYNC of this tick, with the FC's next SYNC counter (-1: none)
};
using Script = std::function<void(std::int64_t k, TickPlan& plan)>;

// The arm's seven nodes and EGSE on an in-memory bus. Records what the FC sends.
class ScriptedArmBus final : public can::CanBus {
 public:
  ScriptedArmBus(const std::vector<SensorSample>& samples, Script script)
      : samples_(samples), script_(std::move(script)), tx_(kFd), rx_fc_(kFd), cmd_asm_(kFd, kRateHz) {
    const can::ProfileSpec& spec = can::profile_spec(kFd);
    for (int n = 0; n < kArmNodes; ++n) {
      const can::FrameSpec* hb = can::find_frame(spec, can::heartbeat_id(kNodes[n]));
      hb_period_[n] = hb != nullptr ? hb->period_ticks : 100;
      hb_slot_[n] = hb != nullptr ? hb->slot_ticks : 0;
    }
    commands_.reserve(4096);
    command_frames_.reserve(4096);
  }

  // The handshake: which boot heartbeats are sent in answer to the FC's first heartbeat, and START.
  std::uint32_t boot_mute = 0;  // bit n: kNodes[n] sends no boot heartbeat
  bool boot_start = true;
  // As the udp_multicast bus does: every SYNC the FC sends comes back to it (its own echo).
  bool echo_syncs = false;

  bool is_open() const override { return true; }
  bool send(const can::CanFrame& f) override {
    ++stats_.frames_sent;
    std::int64_t tick;
    can::Node node;
    can::NmtState st;
    std::uint8_t status;
    if (can::unpack_sync(kFd, f, tick)) {
      if (echo_syncs) push(f);
      if (syncs_ > 0 && tick == last_sync_) {  // a copy: the FC retransmits SYNC k
        ++sync_copies_;
        if (!answered_last_) {
          answered_last_ = true;
          answer(tick);  // its SYNC was lost: this copy is the first the nodes see
        } else if (tick_done_held_) {
          tick_done_held_ = false;
          push(held_tick_done_);  // TICK_DONE k again, the same bytes
        }
        return true;
      }
      if (syncs_ == 0) rx_fc_ = can::E2eRx(kFd);  // the FC's counters restart with the run
      if (rx_fc_.check(f, tick) != can::E2eVerdict::kOk) ++fc_e2e_errors_;
      ++syncs_;
      last_sync_ = tick;
      fc_sync_counter_ = can::e2e_counter_of(f.data);
      cmd_asm_.begin_tick(tick);
      TickPlan peek;
      if (script_) script_(tick, peek);
      answered_last_ = !peek.lose_sync;
      if (answered_last_) answer(tick);
    } else if (can::unpack_heartbeat(kFd, f, node, st, status) && node == can::Node::kFc) {
      if (syncs_ > 0 && rx_fc_.check(f, last_sync_) != can::E2eVerdict::kOk) ++fc_e2e_errors_;
      if (syncs_ > 0) fc_heartbeats_.push_back({last_sync_, status});
      if (!handshake_done_) handshake();
    } else if (f.id == can::command_frame_id(kFd, 0)) {
      command_frames_.push_back(f);
      if (cmd_asm_.accept(f) == can::RxResult::kAccepted && cmd_asm_.complete())
        commands_.push_back(cmd_asm_.command());
      else
        ++bad_commands_;
    } else {
      ++other_frames_;
    }
    return true;
  }

  can::RecvStatus recv(can::CanFrame& f, std::int64_t timeout_us) override {
    while (queue_.pop(f)) {
      if (ignored_.contains(f.id)) {
        ++stats_.filtered;
        continue;
      }
      ++stats_.frames_received;
      return can::RecvStatus::kFrame;
    }
    // Nothing can arrive while the FC waits (answers are queued by send()): wait like a bus.
    const std::int64_t us = timeout_us < 0 ? 1000000 : std::min<std::int64_t>(timeout_us, 1000000);
    const timespec ts{static_cast<time_t>(us / 1000000), static_cast<long>((us % 1000000) * 1000)};
    nanosleep(&ts, nullptr);
    return can::RecvStatus::kTimeout;
  }
  void ignore_id(std::uint32_t id) override { ignored_.insert(id); }
  int fileno() const override { return -1; }
  const can::CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return ""; }

  const std::vector<ActuatorCommand>& commands() const { return commands_; }        // decoded, in order
  const std::vector<can::CanFrame>& command_frames() const { return command_frames_; }
  struct FcHeartbeat {
    std::int64_t tick;
    std::uint8_t status;
  };
  const std::vector<FcHeartbeat>& fc_heartbeats() const { return fc_heartbeats_; }
  std::int64_t syncs() const { return syncs_; }
  std::int64_t fc_e2e_errors() const { return fc_e2e_errors_; }
  std::int64_t bad_commands() const { return bad_commands_; }
  std::int64_t other_frames() const { return other_frames_; }
  std::int64_t overflows() const { return queue_.overflows(); }
  std::int64_t sync_copies() const { return sync_copies_; }

 private:
  void push(const can::CanFrame& f) { queue_.push(f); }

  void handshake() {
    handshake_done_ = true;
    can::CanFrame f;
    for (int n = 0; n < kArmNodes; ++n)
      if ((boot_mute & bit(static_cast<std::size_t>(n))) == 0 &&
          can::pack_heartbeat(kFd, kNodes[n], can::NmtState::kBootUp, 0, tx_, f))
        push(f);
    if (boot_start && can::pack_run_control(kFd, can::RunCommand::kStart, 0, tx_, f)) push(f);
  }

  void answer(std::int64_t k) {
    TickPlan plan;
    if (script_) script_(k, plan);
    can::CanFrame f;
    if (plan.forge_tick >= 0) {  // with the counter EGSE's next RUN_CONTROL will have
      can::E2eTx forger = tx_;
      if (can::pack_run_control(kFd, plan.forge_command, plan.forge_tick, forger, f)) push(f);
    }
    if (plan.forge_sync_tick >= 0) {  // valid CRC, the FC's next SYNC counter, a far tick
      if (can::pack_sync(kFd, plan.forge_sync_tick, tx_, f)) {
        if (const can::FrameSpec* spec = can::find_frame(can::profile_spec(kFd), f.id))
          can::e2e_protect(spec->data_id, static_cast<std::uint8_t>((fc_sync_counter_ + 1u) & 0x0Fu), f.data, f.len);
        push(f);
      }
    }
    if (plan.answer) {
      for (int n = 0; n < kArmNodes; ++n)
        if (k % hb_period_[n] == hb_slot_[n] &&
            can::pack_heartbeat(kFd, kNodes[n],
                                (plan.stopped_heartbeat & bit(static_cast<std::size_t>(n))) != 0
                                    ? can::NmtState::kStopped
                                    : can::NmtState::kOperational,
                                0, tx_, f) &&
            (plan.mute_heartbeat & bit(static_cast<std::size_t>(n))) == 0)
          push(f);
      SensorSample s = samples_[static_cast<std::size_t>(k) % samples_.size()];
      s.tick = k;
      s.t_s = static_cast<double>(k) / kRateHz;
      if (plan.nan) s.joint_rate[2] = std::numeric_limits<double>::quiet_NaN();
      can::CanFrame frames[can::kMaxSampleFrames];
      const std::size_t n = can::pack_sample(kFd, s, tx_, frames, can::kMaxSampleFrames);
      for (std::size_t i = 0; i < n; ++i) {
        can::CanFrame& g = frames[i];
        if ((plan.wrong_tick & bit(i)) != 0) {  // the previous tick's TickLow, E2E re-protected (same counter)
          const auto low = static_cast<std::uint16_t>(static_cast<std::uint64_t>(k - 1) & 0xFFFFu);
          g.data[2] = static_cast<std::uint8_t>(low & 0xFFu);
          g.data[3] = static_cast<std::uint8_t>(low >> 8);
          if (const can::FrameSpec* spec = can::find_frame(can::profile_spec(kFd), g.id))
            can::e2e_protect(spec->data_id, can::e2e_counter_of(g.data), g.data, g.len);
        }
        if ((plan.corrupt & bit(i)) != 0) g.data[5] = static_cast<std::uint8_t>(g.data[5] ^ 0x08u);
        if ((plan.drop & bit(i)) == 0) push(g);
        if ((plan.duplicate & bit(i)) != 0) push(g);
      }
      if (plan.tick_done && can::pack_run_control(kFd, can::RunCommand::kTickDone, k, tx_, f)) {
        if (plan.lose_tick_done) {
          held_tick_done_ = f;
          tick_done_held_ = true;
        } else {
          push(f);
        }
      }
    }
    if (plan.stop && can::pack_run_control(kFd, can::RunCommand::kStop, k, tx_, f, plan.stop_token)) push(f);
  }

  const std::vector<SensorSample>& samples_;
  Script script_;
  can::E2eTx tx_;      // the nodes' and EGSE's transmit counters
  can::E2eRx rx_fc_;   // checks the FC's SYNC and heartbeats
  can::CommandAssembler cmd_asm_;
  can::StandardIdSet ignored_;
  can::CanBusStats stats_;
  std::int64_t hb_period_[kArmNodes] = {};
  std::int64_t hb_slot_[kArmNodes] = {};
  bool handshake_done_ = false;
  std::int64_t syncs_ = 0, last_sync_ = -1;
  std::int64_t fc_e2e_errors_ = 0, bad_commands_ = 0, other_frames_ = 0;
  std::int64_t sync_copies_ = 0;
  bool answered_last_ = true;      // the nodes answered the last SYNC (false: it was lost)
  bool tick_done_held_ = false;    // TICK_DONE of the last tick was lost: sent on the SYNC copy
  can::CanFrame held_tick_done_{};
  unsigned fc_sync_counter_ = 0;   // E2E counter of the FC's last SYNC
  std::vector<ActuatorCommand> commands_;
  std::vector<can::CanFrame> command_frames_;
  std::vector<FcHeartbeat> fc_heartbeats_;
  testing::FrameFifo<256> queue_;
};

// What a tick of the FC did.
struct TickLog {
  std::int64_t k = 0;
  bool ok = false;        // lockstep_tick returned true
  bool safe = false;      // the FC is in the safe state after the tick
  bool complete = false;  // every frame of the tick was used
  bool held = false;      // the controller ran with some frame's data held
  double wall_s = 0.0;
  ActuatorCommand cmd;    // last_command()
  SensorSample sample;    // the assembled sample of the tick (held data included)
};

class CanFlightComputerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ConfigErrors errors;
    ASSERT_TRUE(load_plant_config("", plant_cfg_, errors)) << errors.joined();
    ASSERT_TRUE(load_controller_config("", ctrl_, errors)) << errors.joined();
    ASSERT_EQ(ctrl_.scenario.rate_hz, kRateHz);
    // Samples of the paper scenario, in process: sample k is the state at t_k.
    ClosedLoop loop(plant_cfg_, ctrl_, compiled_avsc_gain());
    ASSERT_TRUE(loop.ok()) << loop.error();
    samples_ = new std::vector<SensorSample>();
    samples_->reserve(1000);
    for (int k = 0; k < 1000; ++k) {
      loop.step();
      samples_->push_back(loop.sample());
      ASSERT_EQ(loop.sample().tick, k);
    }
  }
  static void TearDownTestSuite() {
    delete samples_;
    samples_ = nullptr;
  }

  struct Rig {
    ScriptedArmBus bus;
    can::FaultInjectingBus wire;  // rates 0: a pass-through, as in an SIL run without faults
    CanFlightComputer fc;
    explicit Rig(Script script)
        : bus(*samples_, std::move(script)),
          wire(bus, can::FaultConfig{}, static_cast<std::uint64_t>(can::Node::kFc)),
          fc(ctrl_, compiled_avsc_gain(), wire, kFd, nullptr) {
      wire.follow_sync(kFd);  // as the firmware wires it
    }
  };

  static std::unique_ptr<Rig> started(Script script = nullptr) {
    auto r = std::make_unique<Rig>(std::move(script));
    r->fc.boot();
    EXPECT_TRUE(r->fc.wait_for_start(2.0));
    EXPECT_EQ(r->fc.start_tick(), 0);
    return r;
  }

  // Ticks [from, to) in lockstep; stops at the first failed tick (logged with ok = false).
  static std::vector<TickLog> run_ticks(Rig& r, std::int64_t from, std::int64_t to, const CanFcOptions& opts,
                                        std::int64_t timeout_us = 5000000) {
    std::vector<TickLog> log;
    for (std::int64_t k = from; k < to; ++k) {
      const CanFcStats before = r.fc.stats();
      TickLog t;
      t.k = k;
      const auto t0 = std::chrono::steady_clock::now();
      t.ok = r.fc.lockstep_tick(k, timeout_us, opts);
      t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t.safe = r.fc.in_safe_state();
      t.complete = r.fc.stats().complete_samples > before.complete_samples;
      t.held = r.fc.stats().held_ticks > before.held_ticks;
      t.cmd = r.fc.last_command();
      t.sample = r.fc.assembler().sample();
      log.push_back(t);
      if (!t.ok) break;
    }
    return log;
  }

  static const SensorSample& sample(std::int64_t k) { return (*samples_)[static_cast<std::size_t>(k)]; }

  static PlantConfig plant_cfg_;
  static ControllerParams ctrl_;
  static std::vector<SensorSample>* samples_;
};

PlantConfig CanFlightComputerTest::plant_cfg_;
ControllerParams CanFlightComputerTest::ctrl_;
std::vector<SensorSample>* CanFlightComputerTest::samples_ = nullptr;

bool same_bits(const ActuatorCommand& a, const ActuatorCommand& b) {
  return a.tick == b.tick && a.mode == b.mode && std::memcmp(&a.t_s, &b.t_s, sizeof a.t_s) == 0 &&
         std::memcmp(a.tau_Nm, b.tau_Nm, sizeof a.tau_Nm) == 0 && std::memcmp(a.fm_N, b.fm_N, sizeof a.fm_N) == 0 &&
         std::memcmp(&a.uj_N, &b.uj_N, sizeof a.uj_N) == 0;
}

bool same_frame(const can::CanFrame& a, const can::CanFrame& b) {
  return a.id == b.id && a.len == b.len && a.fd == b.fd && a.brs == b.brs && std::memcmp(a.data, b.data, a.len) == 0;
}

bool is_zero_safe(const ActuatorCommand& c) {
  return c.mode == ActuatorMode::kSafe && c.tau_Nm[0] == 0.0 && c.tau_Nm[1] == 0.0 && c.tau_Nm[2] == 0.0 &&
         c.fm_N[0] == 0.0 && c.fm_N[1] == 0.0;
}

TEST_F(CanFlightComputerTest, HandshakeNeedsEveryNodeAndStart) {
  {
    Rig r(nullptr);
    r.bus.boot_mute = bit(kSguNode);  // SGU's boot heartbeat missing
    r.fc.boot();
    EXPECT_FALSE(r.fc.wait_for_start(0.2));
  }
  {
    Rig r(nullptr);
    r.bus.boot_start = false;  // every node, no START
    r.fc.boot();
    EXPECT_FALSE(r.fc.wait_for_start(0.2));
  }
  {
    Rig r(nullptr);
    r.fc.boot();
    ASSERT_TRUE(r.fc.wait_for_start(2.0));
    EXPECT_EQ(r.fc.start_tick(), 0);
    EXPECT_EQ(r.fc.stats().heartbeats_received, kArmNodes);
    // The handshake is the simulation's: faults are armed from SYNC 0 on, not before.
    EXPECT_FALSE(r.wire.armed());
    EXPECT_TRUE(r.fc.lockstep_tick(0, 2000000, CanFcOptions{}));
    EXPECT_TRUE(r.wire.armed());
  }
}

TEST_F(CanFlightComputerTest, NormalTicksAreCompleteAndDeterministic) {
  CanFcOptions opts;
  auto a = started();
  const std::vector<TickLog> la = run_ticks(*a, 0, 200, opts);
  ASSERT_EQ(la.size(), 200u);
  for (const TickLog& t : la) {
    ASSERT_TRUE(t.ok) << "tick " << t.k;
    EXPECT_FALSE(t.safe) << "tick " << t.k;
    EXPECT_TRUE(t.complete) << "tick " << t.k;
    EXPECT_EQ(t.cmd.mode, ActuatorMode::kNormal) << "tick " << t.k;
    EXPECT_EQ(t.cmd.tick, t.k);
    EXPECT_EQ(t.cmd.t_s, static_cast<double>(t.k) / kRateHz);
    for (double v : t.cmd.tau_Nm) EXPECT_TRUE(std::isfinite(v));
    // The sample the controller saw is sample k, to float32.
    EXPECT_EQ(t.sample.tick, t.k);
    EXPECT_EQ(t.sample.joint_angle[0], f32(sample(t.k).joint_angle[0])) << "tick " << t.k;
    EXPECT_EQ(t.sample.modal_coord[1], f32(sample(t.k).modal_coord[1])) << "tick " << t.k;
  }
  const CanFcStats& s = a->fc.stats();
  EXPECT_EQ(s.syncs_sent, 200);
  EXPECT_EQ(s.cycles, 200);
  EXPECT_EQ(s.complete_samples, s.cycles);
  EXPECT_EQ(s.held_ticks, 0);
  EXPECT_EQ(s.safe_ticks, 0);
  EXPECT_EQ(s.safe_entries, 0);
  EXPECT_EQ(s.stale_data_ticks, 0);
  EXPECT_EQ(s.invalid_samples, 0);
  EXPECT_EQ(s.node_losses, 0);
  EXPECT_EQ(s.commands_sent, 200);
  EXPECT_EQ(s.send_failures, 0);
  EXPECT_EQ(s.e2e_rejected_other, 0);
  EXPECT_EQ(s.unknown_frames, 0);
  EXPECT_EQ(s.last_tick, 199);
  EXPECT_EQ(s.heartbeats_received, kArmNodes * 3);  // boot + the slots of ticks 0..99 and 100..199
  EXPECT_EQ(a->fc.assembler().counters().accepted, 200u * 6u);
  EXPECT_EQ(a->fc.assembler().counters().e2e_rejected, 0u);
  EXPECT_EQ(a->fc.assembler().counters().wrong_tick, 0u);
  EXPECT_FALSE(a->fc.stop_requested());
  // The nodes' view: 200 SYNCs and 200 complete commands passing E2E, the FC's heartbeat at 0, 100.
  EXPECT_EQ(a->bus.syncs(), 200);
  EXPECT_EQ(a->bus.fc_e2e_errors(), 0);
  EXPECT_EQ(a->bus.bad_commands(), 0);
  EXPECT_EQ(a->bus.overflows(), 0);
  ASSERT_EQ(a->bus.commands().size(), 200u);
  ASSERT_EQ(a->bus.fc_heartbeats().size(), 2u);
  EXPECT_EQ(a->bus.fc_heartbeats()[0].tick, 0);
  EXPECT_EQ(a->bus.fc_heartbeats()[0].status, 0);
  EXPECT_EQ(a->bus.fc_heartbeats()[1].tick, 100);
  for (std::size_t k = 0; k < 200; ++k) {
    const ActuatorCommand& w = a->bus.commands()[k];  // on the wire: float32
    const ActuatorCommand& c = la[k].cmd;
    EXPECT_EQ(w.tick, static_cast<std::int64_t>(k));
    EXPECT_EQ(w.mode, ActuatorMode::kNormal);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(w.tau_Nm[i], f32(c.tau_Nm[i])) << "tick " << k;
    for (int i = 0; i < 2; ++i) EXPECT_EQ(w.fm_N[i], f32(c.fm_N[i])) << "tick " << k;
    EXPECT_EQ(w.uj_N, f32(c.uj_N)) << "tick " << k;
  }

  // Determinism: a second FC fed the same frames commands the same bits.
  auto b = started();
  const std::vector<TickLog> lb = run_ticks(*b, 0, 200, opts);
  ASSERT_EQ(lb.size(), la.size());
  for (std::size_t k = 0; k < la.size(); ++k) EXPECT_TRUE(same_bits(la[k].cmd, lb[k].cmd)) << "tick " << k;
  ASSERT_EQ(b->bus.command_frames().size(), a->bus.command_frames().size());
  for (std::size_t i = 0; i < a->bus.command_frames().size(); ++i)
    EXPECT_TRUE(same_frame(a->bus.command_frames()[i], b->bus.command_frames()[i])) << "frame " << i;
}

TEST_F(CanFlightComputerTest, DeterministicUnderFaults) {
  const Script faults = [](std::int64_t k, TickPlan& p) {
    if (k % 7 == 3) p.drop = bit(static_cast<std::size_t>(k % 6));
    if (k % 11 == 5) p.corrupt = bit(kBaseFrame);
    if (k % 13 == 9) p.wrong_tick = bit(kGripFrame);
    if (k >= 120 && k < 140) p.drop |= bit(kSguFrame);  // a run of SAFE ticks
  };
  CanFcOptions opts;
  auto a = started(faults);
  auto b = started(faults);
  const std::vector<TickLog> la = run_ticks(*a, 0, 250, opts);
  const std::vector<TickLog> lb = run_ticks(*b, 0, 250, opts);
  ASSERT_EQ(la.size(), 250u);
  ASSERT_EQ(lb.size(), 250u);
  for (std::size_t k = 0; k < la.size(); ++k) {
    EXPECT_TRUE(la[k].ok && lb[k].ok);
    EXPECT_TRUE(same_bits(la[k].cmd, lb[k].cmd)) << "tick " << k;
  }
  EXPECT_GT(a->fc.stats().held_ticks, 30);
  EXPECT_GT(a->fc.stats().safe_ticks, 0);
  EXPECT_EQ(a->fc.stats().held_ticks, b->fc.stats().held_ticks);
  EXPECT_EQ(a->fc.stats().safe_ticks, b->fc.stats().safe_ticks);
  ASSERT_EQ(a->bus.command_frames().size(), b->bus.command_frames().size());
  for (std::size_t i = 0; i < a->bus.command_frames().size(); ++i)
    EXPECT_TRUE(same_frame(a->bus.command_frames()[i], b->bus.command_frames()[i])) << "frame " << i;
}

TEST_F(CanFlightComputerTest, TickDoneEndsATickWithAMissingFrameAtOnceAndTheFrameIsHeld) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 20) p.drop = bit(kJd2Frame);
  });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 30, opts, /*timeout_us=*/5000000);
  ASSERT_EQ(log.size(), 30u);
  for (const TickLog& t : log) {
    ASSERT_TRUE(t.ok) << "tick " << t.k;
    EXPECT_LT(t.wall_s, 0.5) << "tick " << t.k << " waited for the timeout instead of TICK_DONE";
    EXPECT_FALSE(t.safe) << "tick " << t.k;
    EXPECT_EQ(t.cmd.mode, ActuatorMode::kNormal);
  }
  // Tick 20: JD2_STATE lost; its data of tick 19 is used, the other frames are tick 20's.
  EXPECT_FALSE(log[20].complete);
  EXPECT_TRUE(log[20].held);
  EXPECT_EQ(log[20].sample.joint_angle[1], f32(sample(19).joint_angle[1]));
  EXPECT_EQ(log[20].sample.joint_rate[1], f32(sample(19).joint_rate[1]));
  EXPECT_NE(log[20].sample.joint_angle[1], f32(sample(20).joint_angle[1]));
  EXPECT_EQ(log[20].sample.joint_angle[0], f32(sample(20).joint_angle[0]));
  EXPECT_EQ(log[20].sample.modal_coord[0], f32(sample(20).modal_coord[0]));
  EXPECT_EQ(log[20].sample.tick, 20);
  // Tick 21: JD2_STATE arrives, but its E2E counter jumped by 2 over the lost frame (max delta
  // 1): rejected as "skipped" (the receiver re-synchronizes on it), so tick 19's data is held
  // once more. Tick 22 is complete again.
  EXPECT_FALSE(log[21].complete);
  EXPECT_TRUE(log[21].held);
  EXPECT_EQ(log[21].sample.joint_angle[1], f32(sample(19).joint_angle[1]));
  EXPECT_EQ(log[21].sample.joint_angle[0], f32(sample(21).joint_angle[0]));
  EXPECT_TRUE(log[22].complete);
  EXPECT_EQ(log[22].sample.joint_angle[1], f32(sample(22).joint_angle[1]));
  const can::E2eReceiver& jd2 = r->fc.assembler().receiver(kJd2Frame);
  EXPECT_EQ(jd2.counters().count(can::E2eVerdict::kSkipped), 1u);
  EXPECT_EQ(r->fc.stats().held_ticks, 2);
  EXPECT_EQ(r->fc.stats().complete_samples, 28);
  EXPECT_EQ(r->fc.stats().cycles, 30);
  EXPECT_EQ(r->fc.stats().safe_entries, 0);
  EXPECT_EQ(r->fc.assembler().counters().e2e_rejected, 1u);
}

TEST_F(CanFlightComputerTest, HoldForHoldTicksThenSafeThenNormalAgain) {
  // SGU_STATE (0x186) lost in ticks [50, 80).
  ASSERT_EQ(can::sample_frame_id(kFd, kSguFrame), 0x186u);
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k >= 50 && k < 80) p.drop = bit(kSguFrame);
  });
  CanFcOptions opts;
  opts.hold_ticks = 10;
  const std::vector<TickLog> log = run_ticks(*r, 0, 120, opts);
  ASSERT_EQ(log.size(), 120u);
  for (const TickLog& t : log) ASSERT_TRUE(t.ok) << "tick " << t.k;
  for (std::int64_t k = 0; k < 50; ++k) EXPECT_TRUE(log[k].complete && !log[k].safe) << "tick " << k;
  // Ticks 50..59: tick 49's SGU data held (k - 49 <= hold_ticks), the controller runs.
  for (std::int64_t k = 50; k < 60; ++k) {
    EXPECT_TRUE(log[k].held) << "tick " << k;
    EXPECT_FALSE(log[k].safe) << "tick " << k;
    EXPECT_EQ(log[k].cmd.mode, ActuatorMode::kNormal) << "tick " << k;
    EXPECT_EQ(log[k].sample.modal_coord[0], f32(sample(49).modal_coord[0])) << "tick " << k;
  }
  // Ticks 60..80: the data is older than hold_ticks: safe state. At tick 80 the frame is back,
  // but its E2E counter jumped over the 30 lost frames (30 + 1 = 15 mod 16 > max delta 1):
  // rejected as "skipped" and the receiver re-synchronizes, so tick 80 is still SAFE and NORMAL
  // resumes at tick 81 with the next frame in sequence.
  const double last_uj = log[59].cmd.uj_N;
  for (std::int64_t k = 60; k <= 80; ++k) {
    EXPECT_TRUE(log[k].safe) << "tick " << k;
    EXPECT_TRUE(is_zero_safe(log[k].cmd)) << "tick " << k;
    EXPECT_EQ(log[k].cmd.uj_N, last_uj) << "tick " << k << ": the squeeze is kept";
    EXPECT_EQ(log[k].cmd.tick, k);
    EXPECT_EQ(log[k].cmd.t_s, static_cast<double>(k) / kRateHz);
  }
  EXPECT_NE(last_uj, 0.0);
  for (std::int64_t k = 81; k < 120; ++k) {
    EXPECT_FALSE(log[k].safe) << "tick " << k;
    EXPECT_TRUE(log[k].complete) << "tick " << k;
    EXPECT_EQ(log[k].cmd.mode, ActuatorMode::kNormal) << "tick " << k;
  }
  EXPECT_EQ(log[81].sample.modal_coord[0], f32(sample(81).modal_coord[0]));
  const CanFcStats& s = r->fc.stats();
  EXPECT_EQ(s.held_ticks, opts.hold_ticks);
  EXPECT_EQ(s.safe_entries, 1);
  EXPECT_EQ(s.safe_ticks, 21);
  EXPECT_EQ(s.stale_data_ticks, 21);
  EXPECT_EQ(s.invalid_samples, 0);
  EXPECT_EQ(s.lost_node_ticks, 0);
  EXPECT_EQ(s.complete_samples, 120 - 31);
  EXPECT_EQ(r->fc.assembler().receiver(kSguFrame).counters().count(can::E2eVerdict::kSkipped), 1u);
  // The actuator nodes got the safe command on the wire: mode SAFE, zero torques and forces.
  ASSERT_EQ(r->bus.commands().size(), 120u);
  for (std::int64_t k = 0; k < 120; ++k) {
    const ActuatorCommand& w = r->bus.commands()[static_cast<std::size_t>(k)];
    const bool safe = k >= 60 && k <= 80;
    EXPECT_EQ(w.mode, safe ? ActuatorMode::kSafe : ActuatorMode::kNormal) << "tick " << k;
    if (safe) {
      EXPECT_TRUE(is_zero_safe(w)) << "tick " << k;
      EXPECT_EQ(w.uj_N, f32(last_uj));
    }
  }
  // The FC's heartbeat at tick 100 says it is no longer in the safe state (status bit 0 clear).
  ASSERT_EQ(r->bus.fc_heartbeats().size(), 2u);
  EXPECT_EQ(r->bus.fc_heartbeats()[1].status, 0);
}

TEST_F(CanFlightComputerTest, NanInAStateFrameIsImplausibleAndTheLastGoodSampleIsHeld) {
  auto r = started([](std::int64_t k, TickPlan& p) { p.nan = k == 30; });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 40, opts);
  ASSERT_EQ(log.size(), 40u);
  // FD carries the NaN as float32: the frame is valid for E2E, the sample is complete, and the
  // sample monitor refuses it: tick 30 runs on tick 29's sample (hold), never on the NaN.
  EXPECT_TRUE(log[30].complete);
  EXPECT_TRUE(std::isnan(log[30].sample.joint_rate[2]));
  for (std::int64_t k = 0; k < 40; ++k) EXPECT_FALSE(log[k].safe) << "tick " << k;
  EXPECT_FALSE(is_zero_safe(log[30].cmd));
  for (double t : log[30].cmd.tau_Nm) EXPECT_TRUE(std::isfinite(t));
  EXPECT_EQ(log[30].cmd.mode, ActuatorMode::kNormal);
  const CanFcStats& s = r->fc.stats();
  EXPECT_EQ(s.invalid_samples, 1);
  EXPECT_EQ(s.monitor.non_finite, 1);
  EXPECT_EQ(s.held_ticks, 1);
  EXPECT_EQ(s.safe_ticks, 0);
  EXPECT_EQ(s.safe_entries, 0);
  EXPECT_EQ(s.complete_samples, 40);
  EXPECT_EQ(r->bus.commands()[30].mode, ActuatorMode::kNormal);
}

TEST_F(CanFlightComputerTest, CorruptedCrcAndWrongTickLowAreNotUsed) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 40) p.corrupt = bit(kBaseFrame);
    if (k == 60) p.wrong_tick = bit(kGripFrame);
  });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 70, opts);
  ASSERT_EQ(log.size(), 70u);
  for (const TickLog& t : log) EXPECT_FALSE(t.safe) << "tick " << t.k;
  // Tick 40: BASE_STATE fails its CRC: tick 39's base data is held. Tick 41: the frame in
  // sequence has counter + 2 relative to the last accepted one (the corrupted frame's counter
  // was never accepted): "skipped", held once more. Tick 42: accepted.
  const can::E2eReceiver& base = r->fc.assembler().receiver(kBaseFrame);
  EXPECT_EQ(base.counters().count(can::E2eVerdict::kWrongCrc), 1u);
  EXPECT_EQ(base.counters().count(can::E2eVerdict::kSkipped), 1u);
  EXPECT_TRUE(log[40].held);
  EXPECT_TRUE(log[41].held);
  EXPECT_TRUE(log[42].complete);
  EXPECT_EQ(log[40].sample.base_pose[0], f32(sample(39).base_pose[0]));
  EXPECT_EQ(log[40].sample.base_rate[2], f32(sample(39).base_rate[2]));
  EXPECT_NE(log[40].sample.base_rate[2], f32(sample(40).base_rate[2]));
  EXPECT_EQ(log[41].sample.base_rate[2], f32(sample(39).base_rate[2]));
  EXPECT_EQ(log[42].sample.base_rate[2], f32(sample(42).base_rate[2]));
  // Tick 60: GRIP_STATE passes E2E but carries tick 59's TickLow: not used, tick 59's data held.
  // Its counter was in sequence, so tick 61's frame is accepted at once.
  EXPECT_EQ(r->fc.assembler().counters().wrong_tick, 1u);
  EXPECT_TRUE(log[60].held);
  EXPECT_EQ(log[60].sample.hook_pos_m, f32(sample(59).hook_pos_m));
  EXPECT_EQ(log[60].sample.grip_force_N, f32(sample(59).grip_force_N));
  EXPECT_EQ(log[60].sample.joint_angle[2], f32(sample(60).joint_angle[2]));
  EXPECT_TRUE(log[61].complete);
  EXPECT_EQ(log[61].sample.hook_pos_m, f32(sample(61).hook_pos_m));
  EXPECT_EQ(r->fc.stats().held_ticks, 3);
  EXPECT_EQ(r->fc.stats().complete_samples, 67);
  EXPECT_EQ(r->fc.stats().safe_entries, 0);
}

TEST_F(CanFlightComputerTest, DuplicatedFrameIsRejectedAndHarmless) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 10) p.duplicate = bit(kJd2Frame);
  });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 20, opts);
  ASSERT_EQ(log.size(), 20u);
  for (const TickLog& t : log) EXPECT_TRUE(t.complete && !t.held && !t.safe) << "tick " << t.k;
  EXPECT_EQ(r->fc.assembler().receiver(kJd2Frame).counters().count(can::E2eVerdict::kRepeated), 1u);
  EXPECT_EQ(r->fc.assembler().receiver(kJd2Frame).counters().count(can::E2eVerdict::kSkipped), 0u);
  EXPECT_EQ(log[11].sample.joint_angle[1], f32(sample(11).joint_angle[1]));
}

// A node whose frames keep arriving with another tick's TickLow passes E2E but gives no data
// of the tick: the age of the data held is that of the last frame the assembler used
// (SampleAssembler::data_tick), not of the last frame that passed E2E, so after hold_ticks the
// FC commands the safe state (found by this test: the E2E receiver's tick was used before).
TEST_F(CanFlightComputerTest, PersistentWrongTickLowIsStaleAfterHoldTicks) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k >= 50 && k < 80) p.wrong_tick = bit(kGripFrame);
  });
  CanFcOptions opts;
  opts.hold_ticks = 10;
  const std::vector<TickLog> log = run_ticks(*r, 0, 100, opts);
  ASSERT_EQ(log.size(), 100u);
  for (std::int64_t k = 50; k < 60; ++k) EXPECT_TRUE(log[k].held && !log[k].safe) << "tick " << k;
  // The assembler still holds tick 49's GRIP data at tick 79; the FC no longer uses it.
  EXPECT_EQ(log[79].sample.grip_force_N, f32(sample(49).grip_force_N));
  EXPECT_EQ(r->fc.assembler().counters().wrong_tick, 30u);
  for (std::int64_t k = 60; k < 80; ++k) EXPECT_TRUE(log[k].safe) << "tick " << k << ": GRIP data of tick 49 used";
  EXPECT_FALSE(log[80].safe);
  EXPECT_EQ(r->fc.stats().stale_data_ticks, 20);
  EXPECT_EQ(r->fc.stats().safe_entries, 1);
}

TEST_F(CanFlightComputerTest, LostHeartbeatPutsTheFcInTheSafeState) {
  // SGU's heartbeat (slot 62 of 100) lost from tick 100 to 299: last heard at tick 62.
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k >= 100 && k < 300) p.mute_heartbeat = bit(kSguNode);
  });
  CanFcOptions opts;
  opts.heartbeat_timeout_ticks = 150;
  const std::vector<TickLog> log = run_ticks(*r, 0, 520, opts);
  ASSERT_EQ(log.size(), 520u);
  const std::int64_t lost_at = 62 + opts.heartbeat_timeout_ticks + 1;  // 213
  for (std::int64_t k = 0; k < lost_at; ++k) EXPECT_FALSE(log[k].safe) << "tick " << k;
  // The heartbeat is back at tick 362, but its E2E counter jumped over the two lost ones:
  // rejected ("skipped"); the next one, at tick 462, is accepted and ends the loss.
  for (std::int64_t k = lost_at; k < 462; ++k) {
    EXPECT_TRUE(log[k].safe) << "tick " << k;
    EXPECT_TRUE(is_zero_safe(log[k].cmd)) << "tick " << k;
    EXPECT_EQ(log[k].cmd.uj_N, log[lost_at - 1].cmd.uj_N);
  }
  for (std::int64_t k = 462; k < 520; ++k) EXPECT_FALSE(log[k].safe) << "tick " << k;
  const CanFcStats& s = r->fc.stats();
  EXPECT_EQ(s.node_losses, 1);
  EXPECT_EQ(s.safe_entries, 1);
  EXPECT_EQ(s.lost_node_ticks, 462 - lost_at);
  EXPECT_EQ(s.safe_ticks, 462 - lost_at);
  EXPECT_EQ(s.stale_data_ticks, 0);
  EXPECT_EQ(s.e2e_rejected_other, 1);
  EXPECT_EQ(s.complete_samples, 520);  // the state frames never stopped
  // The FC's heartbeat carries the safe state in status bit 0 (ticks 300 and 400).
  for (const auto& hb : r->bus.fc_heartbeats())
    EXPECT_EQ(hb.status, (hb.tick >= lost_at && hb.tick < 462) ? 1 : 0) << "FC heartbeat at tick " << hb.tick;
}

TEST_F(CanFlightComputerTest, ANodeThatSaysItIsNotOperationalIsLostUntilItIsAgain) {
  // SGU's heartbeat (slot 62 of 100) at tick 162 says NMT stopped; the next one, at 262, operational.
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 162) p.stopped_heartbeat = bit(kSguNode);
  });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 320, opts);
  ASSERT_EQ(log.size(), 320u);
  for (std::int64_t k = 0; k < 162; ++k) EXPECT_FALSE(log[k].safe) << "tick " << k;
  for (std::int64_t k = 162; k < 262; ++k) {
    EXPECT_TRUE(log[k].safe) << "tick " << k;
    EXPECT_TRUE(is_zero_safe(log[k].cmd)) << "tick " << k;
  }
  for (std::int64_t k = 262; k < 320; ++k) EXPECT_FALSE(log[k].safe) << "tick " << k;
  const CanFcStats& s = r->fc.stats();
  EXPECT_EQ(s.nmt_not_operational, 1);
  EXPECT_EQ(s.node_losses, 1);
  EXPECT_EQ(s.safe_entries, 1);
  EXPECT_EQ(s.lost_node_ticks, 100);
  EXPECT_EQ(s.complete_samples, 320);  // the state frames never stopped: the NMT state alone
}

TEST_F(CanFlightComputerTest, StopEndsTheRun) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 150) {
      p.answer = false;
      p.stop = true;
    }
  });
  CanFcOptions opts;
  opts.peer_timeout_s = 5.0;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(r->fc.run(opts), ExecutiveExit::kStopped);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  EXPECT_TRUE(r->fc.stop_requested());
  EXPECT_EQ(r->fc.stats().cycles, 150);
  EXPECT_EQ(r->fc.stats().last_tick, 149);
  EXPECT_EQ(r->fc.stats().syncs_sent, 151);
  EXPECT_EQ(r->fc.stats().complete_samples, 150);
}

// A STOP of another run (its token) is counted and never obeyed; the run's own ends the run.
TEST_F(CanFlightComputerTest, AStopOfAnotherRunIsIgnored) {
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 100) {
      p.stop = true;
      p.stop_token = can::run_token(0x12345678);
    }
    if (k == 150) {
      p.answer = false;
      p.stop = true;
    }
  });
  ASSERT_NE(can::run_token(0x12345678), 0);
  CanFcOptions opts;
  opts.peer_timeout_s = 5.0;
  EXPECT_EQ(r->fc.run(opts), ExecutiveExit::kStopped);
  EXPECT_EQ(r->fc.stats().foreign_run_control, 1);
  EXPECT_EQ(r->fc.stats().cycles, 150);
}

TEST_F(CanFlightComputerTest, SilenceEndsALockstepTickWithinTheTimeout) {
  auto r = started([](std::int64_t k, TickPlan& p) { p.answer = k < 10; });
  CanFcOptions opts;
  ASSERT_EQ(run_ticks(*r, 0, 10, opts).size(), 10u);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(r->fc.lockstep_tick(10, 200000, opts));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.2);
  EXPECT_LT(wall, 1.0);
  EXPECT_FALSE(r->fc.stop_requested());
  EXPECT_EQ(r->fc.stats().cycles, 10);  // no command for the silent tick
  EXPECT_EQ(r->fc.stats().commands_sent, 10);
  EXPECT_EQ(r->bus.commands().size(), 10u);
  // run() reports the silence as a lost peer.
  auto q = started([](std::int64_t k, TickPlan& p) { p.answer = k < 10; });
  opts.peer_timeout_s = 0.2;
  EXPECT_EQ(q->fc.run(opts), ExecutiveExit::kPeerTimeout);
  EXPECT_FALSE(q->fc.stop_requested());
  EXPECT_EQ(q->fc.stats().cycles, 10);
  EXPECT_EQ(q->fc.stats().last_tick, 9);
}

// --- plausibility: SYNC and RUN_CONTROL the FC did not send or cannot be now ----------------

TEST_F(CanFlightComputerTest, ItsOwnSyncEchoIsNotForeignAndAForgedSyncIsCountedAndNeverActedOn) {
  auto clean = started();
  clean->bus.echo_syncs = true;  // as on the udp_multicast bus: its own SYNCs come back
  CanFcOptions opts;
  ASSERT_EQ(run_ticks(*clean, 0, 300, opts).size(), 300u);
  EXPECT_EQ(clean->fc.stats().foreign_syncs, 0);
  // A forger's SYNC, valid CRC, the FC's next counter, 5000 ticks ahead, at ticks 100 and 200.
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 100 || k == 200) p.forge_sync_tick = k + 5000;
  });
  r->bus.echo_syncs = true;
  const std::vector<TickLog> log = run_ticks(*r, 0, 300, opts);
  ASSERT_EQ(log.size(), 300u);
  EXPECT_EQ(r->fc.stats().foreign_syncs, 2);
  EXPECT_EQ(r->fc.stats().syncs_sent, 300);
  EXPECT_EQ(r->fc.stats().complete_samples, 300);
  ASSERT_EQ(r->bus.command_frames().size(), clean->bus.command_frames().size());
  for (std::size_t i = 0; i < r->bus.command_frames().size(); ++i)
    EXPECT_TRUE(same_frame(r->bus.command_frames()[i], clean->bus.command_frames()[i])) << "command " << i;
}

TEST_F(CanFlightComputerTest, ImplausibleRunControlIsCountedIgnoredAndLeavesTheE2eCountersInStep) {
  // Ticks 100, 150, 200: a forged TICK_DONE 5000 ticks ahead, a STOP 5000 ticks ahead, a START,
  // each with EGSE's next counter; in those ticks JD2_STATE is lost, so only the genuine
  // TICK_DONE (which has the counter the forger used) can end the tick at once.
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 100 || k == 150 || k == 200) {
      p.drop = bit(kJd2Frame);
      p.forge_tick = k == 200 ? 0 : k + 5000;
      p.forge_command = k == 100 ? can::RunCommand::kTickDone
                                 : k == 150 ? can::RunCommand::kStop : can::RunCommand::kStart;
    }
  });
  CanFcOptions opts;
  const std::vector<TickLog> log = run_ticks(*r, 0, 300, opts, /*timeout_us=*/2000000);
  ASSERT_EQ(log.size(), 300u);
  for (const TickLog& t : log) ASSERT_TRUE(t.ok) << "tick " << t.k;
  const CanFcStats& s = r->fc.stats();
  EXPECT_FALSE(r->fc.stop_requested());
  EXPECT_EQ(s.implausible_run_control, 3);
  EXPECT_EQ(s.e2e_rejected_other, 0);  // the genuine TICK_DONEs were accepted
  EXPECT_EQ(s.syncs_resent, 0);
  EXPECT_EQ(s.complete_samples, 300 - 6);  // the lost frames, and the frames after them (counter gap)
  EXPECT_EQ(s.cycles, 300);
}

TEST(CanRunControlPlausibility, WhatEachCommandMaySayAtTickK) {
  using can::RunCommand;
  struct Case {
    RunCommand rc;
    std::int64_t tick, k;
    bool plausible;
  };
  const Case cases[] = {
      {RunCommand::kStart, 0, -1, true},        {RunCommand::kStart, 1, -1, false},
      {RunCommand::kStart, 0, 0, false},        {RunCommand::kStart, 0, 500, false},
      {RunCommand::kTickDone, 7, 7, true},      {RunCommand::kTickDone, 6, 7, true},
      {RunCommand::kTickDone, 8, 7, false},     {RunCommand::kTickDone, 5, 7, false},
      {RunCommand::kTickDone, 0, -1, false},    {RunCommand::kTickDone, 5007, 7, false},
      {RunCommand::kStop, 7, 7, true},          {RunCommand::kStop, 8, 7, true},
      {RunCommand::kStop, 3, 7, true},          {RunCommand::kStop, 9, 7, false},
      {RunCommand::kStop, 5000, -1, true},      {RunCommand::kStop, -1, 7, false},
      {static_cast<RunCommand>(3), 7, 7, false},
  };
  for (const Case& c : cases)
    EXPECT_EQ(CanLink::run_control_plausible(c.rc, c.tick, c.k), c.plausible)
        << "command " << static_cast<int>(c.rc) << " tick " << c.tick << " at " << c.k;
}

// START by the rule of the moment (docs/sil.md, "Restart"): a flight computer started again
// joins at any tick the nodes name; in the run, only a restarted plant's START of tick 0, once
// it announced itself (resync); otherwise none.
TEST(CanRunControlPlausibility, StartFollowsTheRestartRule) {
  using can::RunCommand;
  using Rule = CanLink::StartRule;
  EXPECT_TRUE(CanLink::run_control_plausible(RunCommand::kStart, 1337, -1, Rule::kAnyTick));
  EXPECT_TRUE(CanLink::run_control_plausible(RunCommand::kStart, 0, -1, Rule::kAnyTick));
  EXPECT_FALSE(CanLink::run_control_plausible(RunCommand::kStart, -1, -1, Rule::kAnyTick));
  EXPECT_TRUE(CanLink::run_control_plausible(RunCommand::kStart, 0, 1200, Rule::kTickZero));
  EXPECT_FALSE(CanLink::run_control_plausible(RunCommand::kStart, 1201, 1200, Rule::kTickZero));
  EXPECT_FALSE(CanLink::run_control_plausible(RunCommand::kStart, 0, 1200, Rule::kNone));
  EXPECT_FALSE(CanLink::run_control_plausible(RunCommand::kStart, 0, -1, Rule::kNone));
  // The other commands do not depend on the rule.
  EXPECT_TRUE(CanLink::run_control_plausible(RunCommand::kTickDone, 7, 7, Rule::kNone));
  EXPECT_FALSE(CanLink::run_control_plausible(RunCommand::kTickDone, 8, 7, Rule::kAnyTick));
}

// --- lockstep retransmission: a lost SYNC, a lost TICK_DONE ------------------------------------

TEST_F(CanFlightComputerTest, ALostSyncIsSentAgainAndTheRunIsTheCleanRunBitForBit) {
  CanFcOptions opts;
  auto clean = started();
  ASSERT_EQ(run_ticks(*clean, 0, 300, opts).size(), 300u);
  auto r = started([](std::int64_t k, TickPlan& p) { p.lose_sync = k == 120 || k == 240; });
  const std::vector<TickLog> log = run_ticks(*r, 0, 300, opts, /*timeout_us=*/2000000);
  ASSERT_EQ(log.size(), 300u);
  for (const std::int64_t k : {120, 240}) {
    EXPECT_TRUE(log[k].ok);
    EXPECT_GE(log[k].wall_s, CanLink::kSyncResendNs * 1e-9) << "tick " << k;
    EXPECT_LT(log[k].wall_s, 0.2) << "tick " << k;
  }
  EXPECT_EQ(r->fc.stats().syncs_resent, 2);
  EXPECT_EQ(r->bus.sync_copies(), 2);
  EXPECT_EQ(r->fc.stats().syncs_sent, 300);  // a copy is no tick
  EXPECT_EQ(r->fc.stats().complete_samples, 300);
  EXPECT_EQ(r->bus.fc_e2e_errors(), 0);  // the copy is the same frame; the next SYNC in sequence
  ASSERT_EQ(r->bus.command_frames().size(), clean->bus.command_frames().size());
  for (std::size_t i = 0; i < r->bus.command_frames().size(); ++i)
    ASSERT_TRUE(same_frame(r->bus.command_frames()[i], clean->bus.command_frames()[i])) << "command " << i;
}

TEST_F(CanFlightComputerTest, ALostTickDoneIsRecoveredBySyncAgainAndTheRunIsTheSameBitForBit) {
  // Tick 150: JD2_STATE lost, so the tick ends on TICK_DONE; reference: TICK_DONE arrives.
  CanFcOptions opts;
  auto ref = started([](std::int64_t k, TickPlan& p) {
    if (k == 150) p.drop = bit(kJd2Frame);
  });
  ASSERT_EQ(run_ticks(*ref, 0, 300, opts).size(), 300u);
  // The same, and TICK_DONE 150 lost too: the FC sends SYNC 150 again, EGSE TICK_DONE 150 again.
  auto r = started([](std::int64_t k, TickPlan& p) {
    if (k == 150) {
      p.drop = bit(kJd2Frame);
      p.lose_tick_done = true;
    }
  });
  const std::vector<TickLog> log = run_ticks(*r, 0, 300, opts, /*timeout_us=*/2000000);
  ASSERT_EQ(log.size(), 300u);
  EXPECT_TRUE(log[150].ok && log[150].held);
  EXPECT_GE(log[150].wall_s, CanLink::kSyncResendNs * 1e-9);
  EXPECT_LT(log[150].wall_s, 0.2);
  EXPECT_EQ(r->fc.stats().syncs_resent, 1);
  EXPECT_EQ(r->fc.stats().held_ticks, ref->fc.stats().held_ticks);
  EXPECT_EQ(r->fc.stats().complete_samples, ref->fc.stats().complete_samples);
  EXPECT_EQ(r->fc.stats().e2e_rejected_other, 0);
  ASSERT_EQ(r->bus.command_frames().size(), ref->bus.command_frames().size());
  for (std::size_t i = 0; i < r->bus.command_frames().size(); ++i)
    ASSERT_TRUE(same_frame(r->bus.command_frames()[i], ref->bus.command_frames()[i])) << "command " << i;
}

}  // namespace
}  // namespace flexarm
