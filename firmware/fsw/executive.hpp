#pragma once
// The flight software's executive: the scheduler and the link's I/O around the flight cycle
// (core/cycle/flight_cycle.hpp). One rate group at the control rate that, every tick, collects
// the tick's input from the control transport (a ControlLink: LCM or the arm's CAN bus), hands
// it to the cycle, sends the command it gives, and downlinks the mode events and the controller
// and timing records (F Prime rate-group style: cycle slips, deadline misses, worst execution
// time). Two clocks:
//  - lockstep: the ticks follow the data (deterministic): a tick ends when the transport has
//    its sample, or when the peer ends it without one (EGSE's TICK_DONE over CAN, the plant's
//    TICK marker over LCM under message faults);
//  - real time: absolute deadlines (platform/rate_group.hpp), overrun policy "skip".
// After construction nothing allocates, locks or throws.

#include <cstdint>
#include <optional>

#include "config/transport_config.hpp"
#include "fsw/control_link.hpp"
#include "fsw/cycle_runner.hpp"
#include "fsw/telemetry_link.hpp"
#include "platform/process_fault.hpp"
#include "platform/rate_group.hpp"

namespace flexarm {

struct ExecutiveOptions {
  bool realtime = false;
  double peer_timeout_s = kDefaultPeerTimeoutS;          // no data for this long: stop with an error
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

  // Each counter with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    RateGroupStats::visit_fields(f);
    f("cycles", cycles);
    f("cycles_without_sample", cycles_without_sample);
    f("last_tick", last_tick);
  }
};

// kInterrupted: SIGINT/SIGTERM (platform/signals.hpp), seen at a tick boundary.
// kPeerRestarted: the peer came back with a new boot epoch and the policy is to stop.
// kCycleFailed: the cycle cannot run (a remote one: CycleRunner::failure says why).
enum class ExecutiveExit { kStopped, kPeerTimeout, kBusError, kInterrupted, kPeerRestarted, kCycleFailed };

class FlightExecutive {
 public:
  // telemetry: the downlink of controller, timing and mode records, or nullptr. safety: the
  // hold / recovery policy and the plausibility limits (core/cycle/flight_cycle.hpp).
  FlightExecutive(const ControllerParams& params, const AvscGain& gain, ControlLink& link, TelemetryLink* telemetry,
                  const SafetyPolicy& safety);
  // The same over a cycle that runs elsewhere (fsw/cycle_runner.hpp), which outlives the executive.
  FlightExecutive(CycleRunner& cycle, ControlLink& link, TelemetryLink* telemetry);

  ExecutiveExit run(const ExecutiveOptions& opts);
  // One lockstep tick: begin, collect up to timeout_us, run the cycle. False if no cycle ran
  // (timeout, stop or a transport error: last_status() says which; or the cycle failed).
  bool lockstep_tick(std::int64_t k, std::int64_t timeout_us);
  ControlLink::Status last_status() const { return last_status_; }

  const ExecutiveStats& stats() const { return stats_; }
  const ModeStats& mode_stats() const { return cycle_.mode_stats(); }
  const MonitorStats& monitor_stats() const { return cycle_.monitor_stats(); }
  Mode mode() const { return cycle_.mode(); }
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) { cycle_.set_policy(hold_ticks, recover_ticks); }
  // A restarted peer: resynchronize (true) or stop (false, the default) ([safety] on_peer_restart).
  void set_resync_on_restart(bool resync) { resync_on_restart_ = resync; }
  // Boot in the safe state (a process started again mid-run): FlightCycle::boot_safe.
  void start_in_safe_state() { cycle_.boot_safe(); }
  bool in_safe_state() const { return cycle_.mode() == Mode::kSafe; }
  const ActuatorCommand& last_command() const { return cycle_.last_command(); }
  // The controller's own command of the last cycle that ran it (before the blend of recovering).
  const ActuatorCommand& controller_command() const { return cycle_.controller_command(); }
  const ControllerParams& params() const { return cycle_.params(); }

 private:
  // The cycle of a tick with data: the flight cycle's step, the command out, the records.
  void run_cycle(const CycleInput& in, std::int64_t ready_ns, double latency_us, double period_us);
  // Real time, a deadline without new data and no command (LCM: the plant's actuators hold):
  // the mode still follows the age of the data.
  void no_data_cycle();
  // What a collected tick's restart means: none; stop (the policy); resync with its sample (the
  // cycle forgets the old peer first); resync at the restarted run's tick, no cycle now.
  enum class Restart { kNone, kStop, kWithSample, kRenumbered };
  Restart on_collected_restart(const ControlLink::Collected& c);
  void downlink_events(const CycleOutput& out);
  ExecutiveExit run_lockstep(const ExecutiveOptions& opts);
  ExecutiveExit run_realtime(const ExecutiveOptions& opts);

  std::optional<InProcessCycle> own_;  // the cycle, when it runs in this process
  CycleRunner& cycle_;
  ControlLink& link_;
  TelemetryLink* telemetry_;
  bool resync_on_restart_ = false;
  bool peer_restarted_ = false;
  std::int64_t renumber_ = -1;  // lockstep: the next tick is this one (a restarted peer's first), -1: k + 1
  ExecutiveStats stats_;
  std::int64_t no_data_ticks_ = 0;      // real time: deadlines without data since the last cycle
  std::int64_t last_ready_ns_ = 0;     // lockstep: for the period between cycles
  ControlLink::Status last_status_ = ControlLink::Status::kNoData;
};

}  // namespace flexarm
