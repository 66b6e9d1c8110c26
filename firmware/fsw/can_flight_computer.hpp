#pragma once
// The flight computer (FC, node 1) on the arm's CAN bus (docs/can.md): one rate group at the
// control rate, CANopen style. Tick k: SYNC k; the arm's nodes answer with their state at t_k
// (SampleAssembler); command k goes out (pack_command) and the actuator nodes hold it over
// [t_k, t_k+1).
//  - lockstep: tick k ends when the sample is complete, or when EGSE reports that the emulated
//    nodes have answered (RUN_CONTROL TICK_DONE k: whatever was lost stays lost, decided by
//    frame order, not by a timeout); SYNC k+1 follows command k at once. Deterministic.
//  - real time: SYNC k at the absolute deadline t0 + k T; the command is computed when the
//    sample is complete or at collect_phase T after SYNC, whichever comes first; overrun
//    policy "skip" as in the LCM executive.
// Fault handling: a node frame that did not arrive (lost, corrupted, late, from another tick)
// leaves the last good data of that frame in the sample; data older than hold_ticks, an
// invalid sample or a node whose heartbeat is older than the heartbeat timeout put the FC in
// the safe state: it commands mode SAFE, zero joint torques, zero modal forces and the last
// squeeze (plant-model.md section 8; the payload is never released), and leaves it when fresh
// data returns. After boot() nothing allocates, locks or throws.

#include <cstdint>

#include "fsw/executive.hpp"
#include "fsw/telemetry_link.hpp"
#include "platform/timing_histogram.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "core/control/composite_controller.hpp"

namespace flexarm {

struct CanFcOptions {
  bool realtime = false;
  double peer_timeout_s = 2.0;            // no node frame for this long: stop with an error
  double collect_phase = 0.6;             // real time: compute at the latest this fraction of a period after SYNC
  std::int64_t hold_ticks = 10;           // a missing frame's last good data is used this many ticks at most
  std::int64_t heartbeat_timeout_ticks = 350;
};

inline constexpr int kArmNodes = 7;  // JD1..3, BASE, SGU, PIEZO, GRIP (node ids 2..8)

struct CanFcStats {
  std::int64_t syncs_sent = 0;
  std::int64_t cycles = 0;              // ticks that ended in a command
  std::int64_t complete_samples = 0;    // ticks with every node frame of the tick
  std::int64_t held_ticks = 0;          // computed with some frame's data held from an earlier tick
  std::int64_t safe_ticks = 0;          // ticks that commanded the safe state
  std::int64_t safe_entries = 0;        // transitions into the safe state
  std::int64_t stale_data_ticks = 0;    // safe because a frame's data was older than hold_ticks
  std::int64_t invalid_samples = 0;     // safe because the sample failed validation (e.g. NaN)
  std::int64_t node_losses = 0;         // a node's heartbeat went missing (counted once per loss)
  std::int64_t lost_node_ticks = 0;     // safe because a node was lost
  std::int64_t commands_sent = 0;       // command frames sent
  std::int64_t send_failures = 0;
  std::int64_t heartbeats_received = 0; // valid node heartbeats
  std::int64_t e2e_rejected_other = 0;  // SYNC-less frames (heartbeats, run control) failing E2E
  std::int64_t unknown_frames = 0;      // ids that are not the profile's
  std::int64_t cycle_slips = 0;
  std::int64_t deadline_misses = 0;
  double max_exec_us = 0.0;
  std::int64_t last_tick = -1;
  TimingHistogram exec_us;
  TimingHistogram wake_latency_us;
};

class CanFlightComputer {
 public:
  // bus: the FC's view of the arm's bus, through the fault injector (rates 0: a pass-through).
  // telemetry: the downlink of controller and timing records, or nullptr.
  CanFlightComputer(const ControllerParams& params, const AvscGain& gain, can::FaultInjectingBus& bus, can::Profile p,
                    TelemetryLink* telemetry);
  // Filters the FC's own ids and exempts SYNC and RUN_CONTROL from injected faults.
  void boot();
  // Heartbeat PRE_OPERATIONAL every 20 ms until EGSE's START (with every node's heartbeat
  // heard) or the timeout; false on timeout, STOP or a bus error.
  bool wait_for_start(double timeout_s);
  ExecutiveExit run(const CanFcOptions& opts);

  // One lockstep tick (exposed for tests): SYNC k, collect until complete or TICK_DONE k (or
  // timeout_us), compute, send. False on timeout, STOP or a bus error (see stop_requested()).
  bool lockstep_tick(std::int64_t k, std::int64_t timeout_us, const CanFcOptions& opts);
  bool stop_requested() const { return stop_; }
  bool in_safe_state() const { return safe_; }
  const CanFcStats& stats() const { return stats_; }
  const can::SampleAssembler& assembler() const { return asm_; }
  const can::E2eRx& e2e_other() const { return rx_other_; }
  std::int64_t start_tick() const { return start_tick_; }
  const ActuatorCommand& last_command() const { return cmd_; }

 private:
  enum class Collect { kDone, kTimeout, kStop, kError };
  void begin_tick(std::int64_t k);
  // Reads frames until the sample of tick k is complete, (lockstep) TICK_DONE k arrives, or
  // until_ns passes.
  Collect collect(std::int64_t k, std::int64_t until_ns, bool lockstep);
  void handle(const can::CanFrame& f, std::int64_t k);
  void finish_tick(std::int64_t k, std::int64_t start_ns, double latency_us, double period_us, const CanFcOptions& opts);
  void send_command(const ActuatorCommand& c);
  ExecutiveExit run_lockstep(const CanFcOptions& opts);
  ExecutiveExit run_realtime(const CanFcOptions& opts);

  CompositeController controller_;
  ControllerState state_;
  can::FaultInjectingBus& bus_;
  can::Profile profile_;
  TelemetryLink* telemetry_;
  can::E2eTx tx_;
  can::E2eRx rx_other_;  // heartbeats and run control
  can::SampleAssembler asm_;
  CanFcStats stats_;
  std::int64_t hb_period_ = 100, hb_slot_ = 0;
  std::int64_t node_heard_tick_[kArmNodes] = {};  // tick of the node's last valid heartbeat
  bool node_heard_[kArmNodes] = {};
  bool node_lost_[kArmNodes] = {};
  std::int64_t last_valid_tick_ = -1;
  std::int64_t tick_done_ = -1;     // last TICK_DONE from EGSE
  std::int64_t start_tick_ = -1;    // from START
  std::int64_t last_tick_start_ns_ = 0;
  bool stop_ = false;
  bool bus_error_ = false;
  bool safe_ = false;
  ActuatorCommand cmd_;
  ControllerTelemetry tm_;
  can::CanFrame frames_[can::kMaxCommandFrames];
};

}  // namespace flexarm
