#pragma once
// The spacecraft arm on LCM, as the SIL plant runs it (docs/sil.md): it publishes sample k on
// FLEXARM_SAMPLE and applies the flight software's command k over [t_k, t_k+1), with the tick
// semantics of docs/model.md §8:
//  - lockstep: publish sample k, wait for command k, advance;
//  - real time: paced to wall time (absolute deadlines); over [t_k, t_k+1) it applies the
//    latest command received by 0.9 of the period (the age is counted, not assumed) while it is
//    at most [safety] hold_ticks old; with no command yet, or an older one, the safe actuator
//    state (actuator_hold.hpp, the CAN actuator nodes' policy too); none for the peer timeout:
//    the firmware is lost.
// It is the run's logger: every message of the run goes to the event log as it arrives
// (truth, samples, commands, the firmware's telemetry and run info), so that no extra process
// wakes for each message. A restarted firmware (its boot heartbeat with a new epoch): with
// [safety] on_peer_restart = "stop" the run ends (exit 3, naming it); with "resync" the new
// firmware's commands are taken as they come, the actuators holding, then safe, until then (in
// lockstep the sample the plant waits on is sent again, since the new firmware waits for one).
// Same shape as CanArmNodes (can_arm_nodes.hpp), its CAN sibling.

#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/plant_truth_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include "actuator_hold.hpp"
#include "drivers/lcm/fault_injecting_sender.hpp"
#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "event_log.hpp"
#include "platform/process_fault.hpp"
#include "platform/progress.hpp"
#include "plant.hpp"
#include "sensors.hpp"

namespace flexarm {

struct LcmPlantStats {
  std::int64_t samples_sent = 0;
  std::int64_t samples_resent = 0;         // lockstep: the sample a restarted firmware waits for, sent again
  std::int64_t samples_retransmitted = 0;  // lockstep: the sample again, the firmware quiet (a datagram lost)
  std::int64_t markers_resent = 0;         // lockstep, message faults: the TICK marker again, the same way
  std::int64_t commands_received = 0;      // every command message (the bad ones also count as rejected)
  std::int64_t duplicate_commands = 0;     // lockstep: copies of an answered tick's command (not received)
  std::int64_t commands_rejected = 0;      // malformed, non-finite, duplicate, reordered or foreign
  std::int64_t foreign_messages = 0;       // of them: another run's (ignored)
  std::int64_t peer_restarts = 0;          // the firmware came back with a new boot epoch
  std::int64_t suspect_messages = 0;       // an unknown epoch without a restart's announcement (ignored)
  std::int64_t crc_failures = 0;           // failed the E2E CRC (message_crc.hpp): corrupted
  std::int64_t control_rejected = 0;       // RUN_CONTROL messages that do not decode (ignored)
  std::int64_t control_foreign = 0;        // RUN_CONTROL messages of another run (ignored)
  std::int64_t stale_ticks = 0;            // real time: ticks that applied an older command
  std::int64_t max_command_age_ticks = 0;
  std::vector<double> rtt_us;              // lockstep: sample published -> command k received (preallocated)

  // Each counter with its key in the stats files (rtt_us: its percentiles,
  // json_file.hpp add_percentiles), the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("samples_sent", samples_sent);
    f("samples_resent", samples_resent);
    f("samples_retransmitted", samples_retransmitted);
    f("markers_resent", markers_resent);
    f("commands_received", commands_received);
    f("duplicate_commands", duplicate_commands);
    f("commands_rejected", commands_rejected);
    f("foreign_messages", foreign_messages);
    f("peer_restarts", peer_restarts);
    f("suspect_messages", suspect_messages);
    f("crc_failures", crc_failures);
    f("control_rejected", control_rejected);
    f("control_foreign", control_foreign);
    f("stale_ticks", stale_ticks);
    f("max_command_age_ticks", max_command_age_ticks);
  }
};

class LcmPlantNode {
 public:
  // id: this process's identity; resync: go on with a restarted firmware's commands (else stop).
  LcmPlantNode(const Plant& plant, SensorModel& sensors, double rate_hz, bool lockstep, std::int64_t hold_ticks,
               LcmBus& bus, EventLogWriter& log, const RunIdentity& id = RunIdentity{}, bool resync = false,
               const MessageFaultConfig& faults = MessageFaultConfig{});
  // Subscribes to the commands (init time; may allocate).
  bool boot(std::string& err);
  // Ticks 0 .. n_ticks - 1. Exit code (platform/exit_codes.hpp): 0, kExitPeerLost,
  // kExitInterrupted (stop set), kExitPlantDiverged, kExitTransport, kExitIo (the log), with
  // msg saying why.
  int run(PlantState& state, std::int64_t n_ticks, double timeout_s, const volatile std::sig_atomic_t& stop,
          ProgressReport& progress, std::string& msg);
  // Tells the firmware to stop (RUN_CONTROL STOP at tick).
  void send_stop(std::int64_t tick);
  const LcmPlantStats& stats() const { return stats_; }
  const ActuatorHoldStats& hold() const { return hold_.stats(); }
  const MessageFaults& sample_faults() const { return samples_.faults(); }
  // [[faults.process]] of the plant, checked at every tick boundary (init time; nullptr: none).
  void set_process_faults(ProcessFaultInjector* faults) { faults_ = faults; }

  // The receive handler LCM calls with each command's bytes (subscribed by boot()); public so
  // that the fuzz harnesses (tests/fuzz) feed it bytes exactly as LCM would.
  static void on_command(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self);
  static void on_control(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self);
  void send_control(std::int32_t command, std::int64_t tick);
  // As if samples up to tick had been sent (the fuzz harness: commands of any tick may come).
  void assume_published(std::int64_t tick) { published_tick_ = tick; }

 private:
  bool publish_sample(const PlantState& state, std::int64_t k, std::int64_t& t_pub_ns);
  bool resend_sample();  // the last sample again (its tick's), for a restarted firmware
  // The last sample again, off the log (the link's recovery, not the run's data): retransmission.
  bool retransmit_sample();
  void resend_marker(std::int64_t tick);  // message faults: the TICK marker of tick again
  // The command to apply over [t_k, t_k+1); 0 or an exit code with msg.
  int command_for(std::int64_t k, std::int64_t t_start, double timeout_s, const volatile std::sig_atomic_t& stop,
                  ActuatorCommand& out, std::string& msg);

  const Plant& plant_;
  SensorModel& sensors_;
  double rate_hz_;
  std::int64_t period_ns_;
  bool lockstep_;
  LcmBus& bus_;
  EventLogWriter& log_;
  LcmPlantStats stats_;
  actuator_cmd_t m_cmd_{};
  sensor_sample_t m_sample_{};
  plant_truth_t m_truth_;
  SensorSample sample_;
  ActuatorCommand latest_;           // newest accepted command
  std::int64_t latest_tick_ = -1;
  std::int64_t last_cmd_ns_ = 0;     // lockstep: when the last command arrived
  ActuatorHold hold_;
  PeerIdentity peer_;
  bool resync_;
  bool restarted_ = false;  // the firmware restarted and the policy is to stop
  bool resend_ = false;     // the firmware restarted (resync): lockstep sends the current sample again
  FaultInjectingSender samples_;    // the sample channel, through the [faults] message faults
  bool faults_active_;      // [faults] message faults in the run: both sides mark every tick's end
  bool retransmit_;         // lockstep without message faults: a quiet firmware gets the sample again
                            // (with them: the TICK marker again)
  bool firmware_quiet_ = false;      // its heartbeat came while we waited for a command
  std::int64_t last_send_ns_ = 0;    // when the current sample last went out
  // A heartbeat this long after the sample went out means it or its command was lost (the
  // firmware's come every 20 ms of silence; older ones may still be queued from before it).
  static constexpr std::int64_t kRetransmitAfterNs = 5000000;
  std::int64_t tick_done_ = -1;       // lockstep: the firmware's last TICK_DONE (its command may be lost)
  std::int64_t published_tick_ = -1;  // the last sample sent: no command can answer a later one
  std::int64_t control_seq_ = 0;
  ProcessFaultInjector* faults_ = nullptr;
};

}  // namespace flexarm
