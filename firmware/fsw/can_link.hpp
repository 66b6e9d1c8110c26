#pragma once
// The control transport over the arm's CAN bus: the flight computer (FC, node 1), CANopen
// style (docs/can.md). Tick k: SYNC k (and the FC's heartbeat in its slot); the arm's nodes
// answer with their state at t_k, which the SampleAssembler collects; command k goes out in
// the profile's command frames and the actuator nodes hold it over [t_k, t_k+1).
//  - lockstep: tick k ends when the sample is complete, or when EGSE reports that the emulated
//    nodes have answered (RUN_CONTROL TICK_DONE k: whatever was lost stays lost, decided by
//    frame order, not by a timeout);
//  - real time: at the end of the collection window at the latest.
// A frame that did not arrive (lost, corrupted, late, of another tick) leaves the last good
// data of that frame in the sample, and its age is reported (DataAge); a node whose heartbeat
// is older than the heartbeat timeout is lost. What follows is the mode manager's decision.
// The bus is any CanBus (the SIL wraps its fault injector around it). After boot() nothing
// allocates, locks or throws.

#include <cstdint>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_messages.hpp"
#include "fsw/control_link.hpp"

namespace flexarm {

inline constexpr int kArmNodes = 7;  // JD1..3, BASE, SGU, PIEZO, GRIP (node ids 2..8)

struct CanLinkStats {
  std::int64_t syncs_sent = 0;
  std::int64_t complete_samples = 0;    // ticks with every node frame of the tick
  std::int64_t node_losses = 0;         // a node's heartbeat went missing (counted once per loss)
  std::int64_t commands_sent = 0;       // command frames sent
  std::int64_t send_failures = 0;
  std::int64_t heartbeats_received = 0; // valid node heartbeats
  std::int64_t foreign_run_control = 0; // RUN_CONTROL of another run (its token): ignored
  std::int64_t peer_restarts = 0;       // an arm node's boot-up heartbeat mid-run: the plant restarted
  std::int64_t nmt_not_operational = 0; // of them, during the run, with an NMT state other than operational
                                        // (stopped, pre-operational, boot-up): the node is lost until an
                                        // operational heartbeat comes
  std::int64_t foreign_syncs = 0;       // a SYNC the FC did not send (it is the only SYNC producer): never acted on
  std::int64_t implausible_run_control = 0;  // RUN_CONTROL of the run with a command or tick that cannot be now
                                        // (START in the run, TICK_DONE not of this tick or the one before,
                                        // STOP of a later tick): ignored (docs/can.md, "Plausibility")
  std::int64_t syncs_resent = 0;        // lockstep: SYNC k again after kSyncResendNs without the tick's end
  std::int64_t e2e_rejected_other = 0;  // SYNC-less frames (heartbeats, run control) failing E2E
  std::int64_t unknown_frames = 0;      // ids that are not the profile's

  // Each counter with its key in the stats files (the last two are the link's frame
  // counters: "frames", drivers/can/can_link_json.hpp), the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("syncs_sent", syncs_sent);
    f("complete_samples", complete_samples);
    f("node_losses", node_losses);
    f("commands_sent", commands_sent);
    f("send_failures", send_failures);
    f("heartbeats_received", heartbeats_received);
    f("foreign_run_control", foreign_run_control);
    f("peer_restarts", peer_restarts);
    f("nmt_not_operational", nmt_not_operational);
    f("foreign_syncs", foreign_syncs);
    f("implausible_run_control", implausible_run_control);
    f("syncs_resent", syncs_resent);
  }
};

class CanLink final : public ControlLink {
 public:
  CanLink(can::CanBus& bus, can::Profile p, double rate_hz);
  // Filters the FC's own ids (the udp_multicast bus returns a member's own frames) but SYNC:
  // a SYNC that is not the echo of one it sent is foreign (foreign_syncs).
  void boot();
  // Lockstep: SYNC k goes out again (the same bytes) after this long without the tick's end
  // (the sample complete or TICK_DONE k), as the LCM link heartbeats when quiet (docs/sil.md,
  // "Retransmission").
  static constexpr std::int64_t kSyncResendNs = 20000000;
  // Which START the FC may take: none (in the run), of tick 0 (before the run, and in the run
  // from a restarted plant that announced itself, with resync), of any tick (a flight computer
  // started again mid-run joins the running nodes at their next tick).
  enum class StartRule : std::uint8_t { kNone, kTickZero, kAnyTick };
  // What EGSE's RUN_CONTROL may say while the FC is at tick k (-1: before the run): START as
  // `start` says; TICK_DONE of k or k - 1; STOP of a tick up to k + 1 (any before the run).
  static bool run_control_plausible(can::RunCommand rc, std::int64_t tick, std::int64_t k, StartRule start);
  // The rule of a flight computer started once, not resynchronizing: START of tick 0 before the run.
  static bool run_control_plausible(can::RunCommand rc, std::int64_t tick, std::int64_t k) {
    return run_control_plausible(rc, tick, k, k < 0 ? StartRule::kTickZero : StartRule::kNone);
  }
  // [safety] on_peer_restart = "resync": a restarted plant (its nodes' boot-up heartbeats in the
  // run) is awaited, and its START of tick 0 begins the ticks again from 0; else (stop) the
  // restart is reported at once. Init time.
  void set_resync_on_restart(bool resync) { resync_ = resync; }
  // This flight computer was started again mid-run (--restarted): the running nodes' START
  // names the tick to go on from. Init time.
  void set_started_again(bool again) { started_again_ = again; }
  // The run's token (can::run_token of the run id): RUN_CONTROL with another is ignored.
  void set_run_token(std::uint8_t token) { run_token_ = token; }
  // Heartbeat PRE_OPERATIONAL every 20 ms until EGSE's START (with every node's heartbeat
  // heard) or the timeout; false on timeout, STOP or a bus error.
  bool wait_for_start(double timeout_s);
  // A node whose heartbeat is older than this is lost ([transport.can] heartbeat_timeout_s in
  // ticks of the run's rate, config/transport_config.hpp set_can_ticks). Init time.
  void set_heartbeat_timeout(std::int64_t ticks) { heartbeat_timeout_ticks_ = ticks; }
  // The default of [transport.can] heartbeat_timeout_s (0.35 s) at the profiles' 1 kHz.
  static constexpr std::int64_t kDefaultHeartbeatTimeoutTicks = 350;

  void begin_tick(std::int64_t k, bool safe) override;
  // Reads frames until the sample of tick k is complete, (lockstep) TICK_DONE k arrives, or
  // until_ns passes (lockstep: no data; real time: the held data is used).
  Collected collect(std::int64_t k, std::int64_t until_ns, bool lockstep) override;
  const SensorSample& sample() const { return asm_.sample(); }
  // The age of the sample's frames at tick k, and whether a node is lost (counted once per tick:
  // collect calls it for the tick's input).
  DataAge data_age(std::int64_t k);
  void send(const ActuatorCommand& c) override;
  LinkCounts counts(std::int64_t cycles) const override;

  bool stop_requested() const { return stop_; }
  std::int64_t start_tick() const { return start_tick_; }
  const CanLinkStats& stats() const { return stats_; }
  const can::SampleAssembler& assembler() const { return asm_; }
  const can::E2eRx& e2e_other() const { return rx_other_; }

 private:
  void handle(const can::CanFrame& f, std::int64_t k);
  // The kData result of tick k, with the restart to report if there is one.
  Collected data_of(std::int64_t k, std::int64_t ready_ns, bool heard);
  void handle_run_control(const can::CanFrame& f, std::int64_t k);
  // The echo of one of the last kSyncEchoTicks SYNCs sent (the udp_multicast bus returns a
  // member's frames; in real time an echo can be read ticks later, after late cycles).
  bool own_sync(const can::CanFrame& f) const;
  static constexpr int kSyncEchoTicks = 64;

  can::CanBus& bus_;
  can::Profile profile_;
  can::E2eTx tx_;
  can::E2eRx rx_other_;  // heartbeats and run control
  can::SampleAssembler asm_;
  CanLinkStats stats_;
  std::int64_t hb_period_ = 100, hb_slot_ = 0;
  std::int64_t heartbeat_timeout_ticks_ = kDefaultHeartbeatTimeoutTicks;
  std::int64_t node_heard_tick_[kArmNodes] = {};  // tick of the node's last valid heartbeat
  bool node_heard_[kArmNodes] = {};
  bool node_not_operational_[kArmNodes] = {};  // its last heartbeat of the run said stopped or pre-operational
  bool node_lost_[kArmNodes] = {};
  std::int64_t tick_done_ = -1;   // last TICK_DONE from EGSE
  std::int64_t start_tick_ = -1;  // from START
  bool stop_ = false;
  std::uint8_t run_token_ = 0;
  bool restarted_ = false;  // a restart to report (stop: the boot-up; resync: its START), until a collect does
  bool resync_ = false;
  bool started_again_ = false;
  bool rejoin_pending_ = false;     // resync: a restarted plant announced itself, its START is awaited
  std::int64_t restart_tick_ = -1;  // resync: the tick of the restarted plant's START, until a collect reports it
  // True for an arm node's boot-up heartbeat (CANopen: a node that (re)started) after the run
  // began: counted once per restart; resync: the nodes' receive state is forgotten.
  bool note_restart(const can::CanFrame& f, std::int64_t k);
  // The restarted plant's START of tick: the ticks count again from it.
  void rejoin(std::int64_t tick);
  StartRule start_rule(std::int64_t k) const;
  can::CanFrame frames_[can::kMaxCommandFrames];
  struct SentSync {
    std::int64_t tick = -1;  // -1: none
    can::CanFrame frame{};
  };
  SentSync sync_sent_[kSyncEchoTicks] = {};  // the SYNCs as sent, by tick modulo kSyncEchoTicks
  std::int64_t sync_sent_ns_ = 0;            // when SYNC of the current tick went out (last copy)
};

}  // namespace flexarm
