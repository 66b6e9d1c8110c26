#pragma once
// The flight software's cycle, one component for every host (the firmware over LCM and over CAN,
// the in-process sim and flexarm_native, the Cortex-M7 image, an FMU): one tick's input in, that
// tick's output out, nothing about sockets, clocks or files (docs/sil.md, "Safety").
//
//   input:  the tick, its sample (new, or the tick came without one, or no data at all by the
//           deadline), the age of the sample's parts, and link events (the peer restarted);
//   output: the command (when one goes out), the mode and its change, the monitor's verdict,
//           and whether the controller ran (its telemetry record is valid).
//
// Inside, in this order: the sample monitor (plausibility), the mode manager (normal, hold,
// safe, recovering), the composite controller's step on the new or the held sample, the output
// check, and the blend of a recovery. The mode logic is here and nowhere else: the hosts only
// move values. Freestanding (it builds for the Cortex-M7 like the rest of firmware/core): after
// construction nothing allocates, throws or reads a clock; the output is a function of the inputs
// so far (same inputs, same bits).

#include <cstdint>

#include "core/control/composite_controller.hpp"
#include "core/cycle/data_age.hpp"
#include "core/cycle/mode_manager.hpp"
#include "core/cycle/safety_policy.hpp"
#include "core/cycle/sample_monitor.hpp"

namespace flexarm {

struct CycleInput {
  std::int64_t tick = 0;
  // What the link has for this tick:
  //  kSample:   sample is new, of this tick (its parts as old as age says);
  //  kHeld:     the tick came without its sample (over CAN: the node frames held from earlier
  //             ticks, age says how old); the monitor does not judge it again;
  //  kNoData:   nothing by the deadline (real time over LCM): no command goes out, the mode
  //             still follows the age of the last good data.
  enum class Data : std::uint8_t { kSample, kHeld, kNoData };
  Data data = Data::kSample;
  SensorSample sample;
  DataAge age;
  // The peer restarted and the host resynchronizes: everything learnt from the old peer is
  // forgotten first, and the tick is safe with cause peer_restart (then a recovery).
  bool peer_restarted = false;
};

// A change of mode, and the verdict on the sample that made it (good when no sample did).
struct ModeEvent {
  ModeChange change;
  MonitorVerdict verdict;
};

struct CycleOutput {
  bool command_out = false;  // a command to send this tick (not for kNoData)
  ActuatorCommand command;
  Mode mode = Mode::kNormal;
  // The mode changes of this tick, in order: at most a restart's (safe, cause peer_restart) and
  // the tick's own.
  ModeEvent events[2];
  int event_count = 0;
  MonitorVerdict verdict;       // of this tick's new sample (good for kHeld and kNoData)
  bool controller_ran = false;  // the controller stepped this tick: telemetry() is this tick's
};

class FlightCycle {
 public:
  FlightCycle(const ControllerParams& params, const AvscGain& gain, const SafetyPolicy& safety);

  // One tick. The output stays valid until the next call.
  const CycleOutput& step(const CycleInput& in);
  // The peer restarted at tick k with no data yet (over CAN the restarted plant starts its run
  // again at k): forgotten, safe with cause peer_restart. The output's change says so.
  const CycleOutput& restart(std::int64_t k);
  // Booted in the safe state (a process started again mid-run): its first good samples recover.
  // Its squeeze, with no command before it, is the grasp loop's own with nothing integrated:
  // the desired grasp force (zero would let the payload go).
  void boot_safe();
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) { modes_.set_policy(hold_ticks, recover_ticks); }

  Mode mode() const { return modes_.mode(); }
  const ModeStats& mode_stats() const { return modes_.stats(); }
  const MonitorStats& monitor_stats() const { return monitor_.stats(); }
  const ControllerParams& params() const { return controller_.params(); }
  // The controller's record of the last tick it ran.
  const ControllerTelemetry& telemetry() const { return tm_; }
  // The controller's own command of the last tick it ran (before the blend of a recovery).
  const ActuatorCommand& controller_command() const { return ctrl_cmd_; }
  const ActuatorCommand& last_command() const { return out_.command; }
  // The output of the last step (or restart); before the first, no command and no event.
  const CycleOutput& output() const { return out_; }

 private:
  void forget_peer();

  CompositeController controller_;
  ControllerState state_;
  ModeManager modes_;
  SampleMonitor monitor_;
  SafetyPolicy safety_;
  SensorSample last_good_;              // the newest plausible sample: what hold runs on
  std::int64_t last_good_oldest_ = -1;  // tick of its oldest part (-1: none yet)
  ActuatorCommand ctrl_cmd_;
  ControllerTelemetry tm_;
  CycleOutput out_;
};

}  // namespace flexarm
