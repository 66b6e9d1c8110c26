#pragma once
// The arm's electronics on the CAN bus, emulated by the SIL plant (docs/can.md): the joint
// drives JD1..3, the base unit, the strain-gauge unit, the piezo drive and the gripper, plus
// EGSE's run control. The cycle is SYNC-driven, as on a CANopen bus: SYNC k from the flight
// computer makes the plant advance to t_k (one step per tick, with the command of each tick
// held over [t_k, t_k+1)) and every sensor node answer with its state at t_k. So the plant
// needs no clock of its own: lockstep or real time is the flight computer's choice, and in
// lockstep the trajectory semantics are those over LCM (docs/model.md §8).
//
// The actuator nodes apply the command frames of tick k when they are complete and valid
// (E2E); otherwise they hold the last good command for at most hold_ticks, then apply the safe
// actuator state (zero torques, zero modal forces, the gripper keeps its last squeeze). A
// command in mode SAFE is applied as the safe state with its squeeze, and so is every command
// while the flight computer's heartbeat is older than the heartbeat timeout.
//
// Recording: every frame the plant sends (after injected faults: what went on the wire) and
// receives goes to the run log (channel FLEXARM_CAN), with its bit time at the profile's bit
// rates (worst-case stuffing) summed per SYNC period: the measured bus load. The log also gets
// per tick the truth, the sample as the flight computer decodes it (FLEXARM_SAMPLE) and the
// command applied (FLEXARM_COMMAND), so that the LCM tools (metrics, digest) read a CAN run
// as they read an LCM run.

#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/can_frame_t.hpp>
#include <flexarm/plant_truth_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include "platform/progress.hpp"
#include "platform/timing_histogram.hpp"
#include "drivers/can/bus_timing.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "actuator_hold.hpp"
#include "config/transport_config.hpp"
#include "event_log.hpp"
#include "platform/process_fault.hpp"
#include "plant.hpp"
#include "sensors.hpp"

namespace flexarm {

// Logs every frame that passes, stamped with the tick of the last SYNC (-1 before the first:
// the handshake, whose length depends on wall time), and meters the bus time per SYNC period.
class RecordingCanBus final : public can::CanBus {
 public:
  // period_s: the SYNC period over which the load is metered, at the profile's bit rates.
  RecordingCanBus(can::CanBus& inner, EventLogWriter& log, can::Profile profile, double period_s);
  bool is_open() const override { return inner_.is_open(); }
  bool send(const can::CanFrame& f) override;
  can::RecvStatus recv(can::CanFrame& f, std::int64_t timeout_us) override;
  void ignore_id(std::uint32_t id) override { inner_.ignore_id(id); }
  int fileno() const override { return inner_.fileno(); }
  const can::CanBusStats& stats() const override { return inner_.stats(); }
  const char* last_error() const override { return inner_.last_error(); }

  // Bus time of the SYNC periods completed so far (worst-case stuffing).
  double max_period_load() const { return max_load_; }
  double mean_period_load() const { return periods_ ? load_sum_ / static_cast<double>(periods_) : 0.0; }
  std::int64_t frames_recorded() const { return frames_; }
  // The nodes refused the SYNC recorded last (an implausible tick): it stays in the log, but
  // the frames after it keep the tick before it, and it opens no period of the load meter.
  void refuse_last_sync();

 private:
  void record(const can::CanFrame& f, std::int8_t direction);
  can::CanBus& inner_;
  EventLogWriter& log_;
  can::Profile profile_;
  can::BitRates rates_;
  double period_s_;
  std::int64_t tick_ = -1;
  std::int64_t frames_ = 0;
  std::int64_t period_busy_ns_ = 0;
  bool in_period_ = false;
  std::int64_t periods_ = 0;
  double load_sum_ = 0.0, max_load_ = 0.0;
  struct Meter {  // the stamp and the meter before the last SYNC (refuse_last_sync)
    std::int64_t tick = -1;
    bool in_period = false;
    std::int64_t period_busy_ns = 0, periods = 0;
    double load_sum = 0.0, max_load = 0.0;
  } before_;
  bool opened_by_last_ = false;  // the last frame recorded was a SYNC that opened a tick
  can_frame_t m_frame_;
};

struct CanPlantStats {
  std::int64_t ticks = 0;              // plant steps taken
  std::int64_t syncs = 0;              // valid SYNCs answered
  std::int64_t stale_syncs = 0;        // SYNC of a tick before the one answered last (ignored)
  std::int64_t duplicate_syncs = 0;    // SYNC of the tick answered last (a retransmitted copy, or another
                                       // frame of that tick): ignored, never a step
  std::int64_t implausible_syncs = 0;  // SYNC of a tick that cannot be the next: lockstep not answered + 1,
                                       // real time beyond the window (docs/can.md, "Plausibility"): refused
  std::int64_t tick_done_resent = 0;   // lockstep: TICK_DONE k again, for a copy of SYNC k while command k is awaited
  std::int64_t skipped_sync_ticks = 0; // ticks without a SYNC (real time: lost or late), stepped through
  std::int64_t commands_complete = 0;  // ticks whose command frames all arrived valid
  std::int64_t fc_safe_ticks = 0;      // the flight computer commanded SAFE
  std::int64_t non_finite_commands = 0; // complete and valid on the bus, but not finite: refused
  std::int64_t fc_heartbeats = 0;
  std::int64_t peer_restarts = 0;       // the flight computer's pre-operational heartbeat mid-run: it restarted
  std::int64_t rejoin_starts = 0;       // resync: START sent to a restarted flight computer (one per heartbeat it sent)
  std::int64_t rejoined_at_tick = -1;   // resync: the tick a restarted flight computer went on from (its first SYNC)
  std::int64_t fc_heartbeat_losses = 0; // the flight computer's heartbeat went missing (once per loss)
  std::int64_t e2e_rejected_other = 0; // SYNC / heartbeat frames failing E2E
  std::int64_t unknown_frames = 0;
  std::vector<double> rtt_us;          // lockstep: answer sent -> command complete (preallocated)
  TimingHistogram sync_interval_us;    // between consecutive SYNCs as the nodes receive them (real time: the jitter)

  // Each counter with its key in the stats files (the frame counters:
  // "frames", can_link_json.hpp; rtt_us and sync_interval_us: their percentiles), the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("steps", ticks);
    f("syncs", syncs);
    f("stale_syncs", stale_syncs);
    f("duplicate_syncs", duplicate_syncs);
    f("implausible_syncs", implausible_syncs);
    f("tick_done_resent", tick_done_resent);
    f("skipped_sync_ticks", skipped_sync_ticks);
    f("commands_complete", commands_complete);
    f("fc_safe_ticks", fc_safe_ticks);
    f("non_finite_commands", non_finite_commands);
    f("fc_heartbeats", fc_heartbeats);
    f("peer_restarts", peer_restarts);
    f("rejoin_starts", rejoin_starts);
    f("rejoined_at_tick", rejoined_at_tick);
    f("fc_heartbeat_losses", fc_heartbeat_losses);
  }
};

class CanArmNodes {
 public:
  // wire: the plant's bus through the fault injector (rates 0: a pass-through).
  CanArmNodes(const Plant& plant, SensorModel& sensors, double rate_hz, can::Profile profile,
              std::int64_t hold_ticks, std::int64_t heartbeat_timeout_ticks, bool lockstep,
              can::FaultInjectingBus& wire, EventLogWriter& log);
  // Waits for the flight computer's heartbeat, then announces the nodes (boot-up heartbeats)
  // and starts the run (EGSE: RUN_CONTROL START at tick 0). False with err on timeout or signal.
  bool handshake(double timeout_s, const volatile std::sig_atomic_t& stop, std::string& err);
  // Answers SYNC 0 .. n_ticks - 1 and steps the plant between them; at SYNC n_ticks (or on a
  // signal) sends STOP. idle(user) runs once per tick (the telemetry downlink's log).
  // Exit code (platform/exit_codes.hpp): 0, kExitPeerLost, kExitInterrupted (stop set),
  // kExitPlantDiverged, kExitTransport, kExitIo (the log).
  int run(PlantState& state, std::int64_t n_ticks, double timeout_s, const volatile std::sig_atomic_t& stop,
          void (*idle)(void*), void* user, ProgressReport& progress, std::string& msg);
  const CanPlantStats& stats() const { return stats_; }
  // The run's identity on the sample and command messages it logs.
  void set_identity(const RunIdentity& id) {
    stamp(m_sample_, id);
    stamp(m_cmd_, id);
    run_token_ = can::run_token(id.run_id);  // on its RUN_CONTROL: the run's identity in the handshake
  }
  // held_ticks, safe_ticks, safe_entries, recoveries, lost_fc_ticks: the actuators' hold.
  const ActuatorHoldStats& hold() const { return hold_.stats(); }
  const can::CommandAssembler& commands() const { return cmd_asm_; }
  const can::E2eRx& e2e_other() const { return rx_other_; }
  std::int64_t send_failures() const { return send_failures_; }
  void send_stop(std::int64_t tick);
  // [[faults.process]] of the plant, checked before each SYNC's answer (init time; nullptr: none).
  void set_process_faults(ProcessFaultInjector* faults) { faults_ = faults; }
  // The recorder of the bus (init time; nullptr: none), told of every SYNC the nodes refuse.
  void set_recorder(RecordingCanBus* recorder) { recorder_ = recorder; }
  // [safety] on_peer_restart = "resync": a restarted flight computer (its pre-operational
  // heartbeat mid-run) gets the nodes' heartbeats and START of the next tick, as at boot, and
  // the run goes on from its first SYNC; else (stop) the run ends. Init time.
  void set_resync_on_restart(bool resync) { resync_ = resync; }

  // Real time: how far a SYNC may be ahead of the tick the plant's clock says the flight
  // computer can have reached (ticks since START; docs/can.md, "Plausibility").
  static constexpr std::int64_t kRealtimeSyncLeadTicks = 2;
  // Lockstep: a copy of SYNC k asks for TICK_DONE k again only this long after the answer (a
  // copy that was queued before the answer went out asks for nothing).
  static constexpr std::int64_t kCopyAfterNs = 5000000;

  // What SYNC j is to nodes that answered `answered` last (-1: none yet): the next tick (taken),
  // a duplicate of the tick answered, stale (earlier), or implausible (lockstep: not answered + 1;
  // real time: beyond elapsed_ticks + kRealtimeSyncLeadTicks, elapsed_ticks being the whole
  // periods since START). docs/can.md, "Plausibility".
  enum class SyncVerdict : std::uint8_t { kNext, kDuplicate, kStale, kImplausible };
  static SyncVerdict judge_sync(std::int64_t j, std::int64_t answered, bool lockstep, std::int64_t elapsed_ticks);

 private:
  void handle(const can::CanFrame& f, bool& got_sync, std::int64_t& sync_tick);
  void handle_sync(const can::CanFrame& f, bool& got_sync, std::int64_t& sync_tick);
  // judge_sync with the nodes' state and clock.
  SyncVerdict judge(std::int64_t j) const;
  // The flight computer's pre-operational heartbeat (it boots and asks for START) mid-run.
  bool fc_booting(const can::CanFrame& f) const;
  // Such a heartbeat, E2E-valid: stop (fc_restarted_), or resync (answer it with START).
  void note_restart(const can::CanFrame& f);
  // Resync: the nodes' operational heartbeats and START of the tick the restarted flight
  // computer goes on from (lockstep: the next; real time: the next by the clock).
  void answer_rejoin();
  // Resync, at its first SYNC: the restarted flight computer's counters begin here.
  void complete_rejoin(std::int64_t j);
  bool fc_restarted_ = false;
  bool resync_ = false;
  bool fc_rejoining_ = false;  // resync: a restarted flight computer asked for START, its first SYNC is awaited
  void answer(const PlantState& state, std::int64_t j);
  void apply_and_step(PlantState& state, std::int64_t k);
  void send(const can::CanFrame& f);

  const Plant& plant_;
  SensorModel& sensors_;
  double rate_hz_;
  can::Profile profile_;
  ActuatorHold hold_;
  std::int64_t heartbeat_timeout_ticks_;
  std::int64_t fc_heard_tick_ = 0;  // tick of the flight computer's last valid heartbeat
  bool fc_lost_ = false;
  bool lockstep_;
  can::FaultInjectingBus& wire_;
  EventLogWriter& log_;
  can::E2eTx tx_;
  can::E2eRx rx_other_;
  can::CommandAssembler cmd_asm_;
  can::SampleAssembler view_;  // the sample as a fault-free flight computer decodes it
  CanPlantStats stats_;
  std::int64_t hb_period_[8] = {}, hb_slot_[8] = {};
  std::int64_t answered_ = -1;        // last tick answered
  std::int64_t plant_tick_ = 0;       // the state is at t_plant_tick
  std::int64_t t_answer_ns_ = 0;
  std::int64_t start_ns_ = 0;         // when START went out (real time: the SYNC window's origin)
  std::int64_t period_ns_;
  can::CanFrame tick_done_{};         // lockstep: the last TICK_DONE as sent (resent as is)
  bool tick_done_sent_ = false;
  RecordingCanBus* recorder_ = nullptr;
  bool rtt_pending_ = false;
  std::int64_t send_failures_ = 0;
  std::uint8_t run_token_ = 0;
  can::CanFrame frames_[can::kMaxSampleFrames];
  SensorSample sample_;
  sensor_sample_t m_sample_{};
  actuator_cmd_t m_cmd_{};
  plant_truth_t m_truth_;
  ProcessFaultInjector* faults_ = nullptr;
};

}  // namespace flexarm
