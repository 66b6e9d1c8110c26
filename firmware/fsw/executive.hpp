#pragma once
// The flight software's executive: one rate group at the control rate that, every tick,
// collects the tick's sample from the control transport (a ControlLink: LCM or the arm's CAN
// bus), lets the mode manager judge it, runs the composite controller's step (or commands the
// safe state), sends the command, and downlinks the controller and timing records
// (F Prime rate-group style: cycle slips, deadline misses, worst execution time). Two clocks:
//  - lockstep: the ticks follow the data (deterministic): a tick ends when the transport has
//    its sample (or, over CAN, when EGSE ends it);
//  - real time: absolute deadlines (platform/rate_group.hpp), overrun policy "skip".
// After construction nothing allocates, locks or throws.

#include <cstdint>

#include "config/safety_config.hpp"
#include "core/control/composite_controller.hpp"
#include "fsw/control_link.hpp"
#include "fsw/mode_manager.hpp"
#include "fsw/sample_monitor.hpp"
#include "fsw/telemetry_link.hpp"
#include "platform/process_fault.hpp"
#include "platform/rate_group.hpp"

namespace flexarm {

struct ExecutiveOptions {
  bool realtime = false;
  double peer_timeout_s = 2.0;          // no data for this long: stop with an error
  std::int64_t first_tick = 0;          // tick of the first cycle
  // Real time: the first deadline, in periods after run() starts, and the end of each tick's
  // collection window, in periods after its deadline.
  double first_deadline_periods = 1.0;
  double collect_periods = 0.0;
  // [[faults.process]] of the firmware (platform/process_fault.hpp): checked at every tick
  // boundary, before the tick's work; nullptr: none.
  ProcessFaultInjector* faults = nullptr;
};

struct ExecutiveStats : RateGroupStats {
  std::int64_t cycles = 0;                 // ticks that ended in a command
  std::int64_t cycles_without_sample = 0;  // real time: deadlines with no new data (no command)
  std::int64_t last_tick = -1;             // tick of the last command
};

// kInterrupted: SIGINT/SIGTERM (platform/signals.hpp), seen at a tick boundary.
// kPeerRestarted: the peer came back with a new boot epoch and the policy is to stop.
enum class ExecutiveExit { kStopped, kPeerTimeout, kBusError, kInterrupted, kPeerRestarted };

class FlightExecutive {
 public:
  // telemetry: the downlink of controller, timing and mode records, or nullptr. safety: the
  // hold / recovery policy and the plausibility limits (mode_manager.hpp, sample_monitor.hpp).
  FlightExecutive(const ControllerParams& params, const AvscGain& gain, ControlLink& link, TelemetryLink* telemetry,
                  const SafetyConfig& safety);

  ExecutiveExit run(const ExecutiveOptions& opts);
  // One lockstep tick: begin, collect up to timeout_us, run the cycle. False if no cycle ran
  // (timeout, stop or a transport error: last_status() says which).
  bool lockstep_tick(std::int64_t k, std::int64_t timeout_us);
  ControlLink::Status last_status() const { return last_status_; }

  const ExecutiveStats& stats() const { return stats_; }
  const ModeStats& mode_stats() const { return modes_.stats(); }
  const MonitorStats& monitor_stats() const { return monitor_.stats(); }
  Mode mode() const { return modes_.mode(); }
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) { modes_.set_policy(hold_ticks, recover_ticks); }
  // A restarted peer: resynchronize (true) or stop (false, the default) ([safety] on_peer_restart).
  void set_resync_on_restart(bool resync) { resync_on_restart_ = resync; }
  // Boot in the safe state (a process started again mid-run): the first good samples recover.
  // Its squeeze, with no command before it, is the grasp loop's own with nothing integrated:
  // the desired grasp force (zero would let the payload go).
  void start_in_safe_state() {
    modes_.force_safe(-1, ModeCause::kRestarted);
    cmd_.uj_N = controller_.params().grasp.force_desired_N;
  }
  bool in_safe_state() const { return modes_.mode() == Mode::kSafe; }
  const ActuatorCommand& last_command() const { return cmd_; }
  // The controller's own command of the last cycle that ran it (before the blend of recovering).
  const ActuatorCommand& controller_command() const { return ctrl_cmd_; }
  const ControllerParams& params() const { return controller_.params(); }

 private:
  // The cycle of tick k: plausibility, mode, step (on the new or the held sample) or safe
  // state, output check, command, records.
  void cycle(std::int64_t k, bool new_sample, std::int64_t ready_ns, double latency_us, double period_us);
  // Real time, a deadline without new data and no command (LCM: the plant's actuators hold):
  // the mode still follows the age of the data.
  void no_data_cycle();
  // The peer restarted before tick k: false to stop, else the state is reset and safe.
  bool on_peer_restart(std::int64_t k);
  ExecutiveExit run_lockstep(const ExecutiveOptions& opts);
  ExecutiveExit run_realtime(const ExecutiveOptions& opts);

  CompositeController controller_;
  ControllerState state_;
  ControlLink& link_;
  TelemetryLink* telemetry_;
  ModeManager modes_;
  SampleMonitor monitor_;
  SafetyConfig safety_;
  bool resync_on_restart_ = false;
  bool peer_restarted_ = false;
  std::int64_t renumber_ = -1;  // lockstep: the next tick is this one (a restarted peer's first), -1: k + 1
  ExecutiveStats stats_;
  SensorSample last_good_;              // the newest plausible sample: what hold runs on
  std::int64_t last_good_oldest_ = -1;  // tick of its oldest part (-1: none yet)
  std::int64_t no_data_ticks_ = 0;      // real time: deadlines without data since the last cycle
  std::int64_t last_ready_ns_ = 0;     // lockstep: for the period between cycles
  ControlLink::Status last_status_ = ControlLink::Status::kNoData;
  ActuatorCommand cmd_;
  ActuatorCommand ctrl_cmd_;  // the controller's, before the output check and the blend
  ControllerTelemetry tm_;
};

}  // namespace flexarm
