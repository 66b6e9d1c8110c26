#include "core/cycle/flight_cycle.hpp"

#include "core/control/safe_state.hpp"
#include "core/cycle/command_check.hpp"

namespace flexarm {

FlightCycle::FlightCycle(const ControllerParams& params, const AvscGain& gain, const SafetyPolicy& safety)
    : controller_(params, gain),
      modes_(safety.hold_ticks, safety.recover_ticks),
      monitor_(safety, params.scenario.rate_hz),
      safety_(safety) {}

void FlightCycle::boot_safe() {
  modes_.force_safe(-1, ModeCause::kRestarted);
  out_.command.uj_N = controller_.params().grasp.force_desired_N;
}

void FlightCycle::forget_peer() {
  state_ = ControllerState{};
  monitor_ = SampleMonitor(safety_, controller_.params().scenario.rate_hz);
  last_good_oldest_ = -1;
}

const CycleOutput& FlightCycle::restart(std::int64_t k) {
  out_.event_count = 0;
  out_.command_out = false;
  out_.controller_ran = false;
  out_.verdict = MonitorVerdict{};
  forget_peer();
  modes_.force_safe(k, ModeCause::kPeerRestart);
  if (modes_.changed()) out_.events[out_.event_count++] = ModeEvent{modes_.last_change(), MonitorVerdict{}};
  out_.mode = modes_.mode();
  return out_;
}

const CycleOutput& FlightCycle::step(const CycleInput& in) {
  const std::int64_t k = in.tick;
  if (in.peer_restarted) {
    restart(k);  // then this tick, from the new peer's data
  } else {
    out_.event_count = 0;
  }
  out_.controller_ran = false;
  out_.verdict = MonitorVerdict{};
  if (in.data == CycleInput::Data::kNoData) {
    // Nothing to command (over LCM the plant's actuators hold): the mode still follows the age
    // of the last good data.
    out_.command_out = false;
    out_.mode = modes_.update(k, DataAge{false, last_good_oldest_, false}, false, false);
    if (modes_.changed()) out_.events[out_.event_count++] = ModeEvent{modes_.last_change(), MonitorVerdict{}};
    return out_;
  }
  const double rate = controller_.params().scenario.rate_hz;
  const bool new_sample = in.data == CycleInput::Data::kSample;
  const MonitorVerdict v = new_sample ? monitor_.check(in.sample) : MonitorVerdict{};
  const bool good = new_sample && v.good();
  if (good) {
    last_good_ = in.sample;
    last_good_oldest_ = in.age.oldest_tick;
  }
  // Judged on the data the controller would use: the new sample if good, else the last good one.
  const DataAge used = good ? in.age : DataAge{false, last_good_oldest_, in.age.peer_lost};
  Mode mode = modes_.update(k, used, good && in.age.complete, new_sample && !v.good());
  if (mode != Mode::kSafe) {
    SensorSample& s = last_good_;  // the held sample runs as tick k: time and integrators advance
    s.tick = k;
    s.t_s = static_cast<double>(k) / rate;
    controller_.step(state_, s, ctrl_cmd_, tm_);
    out_.controller_ran = true;
    if (!command_in_limits(ctrl_cmd_, controller_.params())) {
      modes_.reject_output(k);
      mode = Mode::kSafe;
      out_.controller_ran = false;  // no record of a command that did not go out
    }
  }
  ActuatorCommand& cmd = out_.command;
  if (mode == Mode::kSafe) {
    cmd = safe_command(k, rate, cmd.uj_N);  // the gripper keeps its squeeze
  } else if (mode == Mode::kRecovering) {
    const double w = modes_.blend();  // bumpless: from the safe state's zeros to the controller's
    cmd = ctrl_cmd_;
    for (double& t : cmd.tau_Nm) t *= w;
    for (double& f : cmd.fm_N) f *= w;
  } else {
    cmd = ctrl_cmd_;
  }
  out_.command_out = true;
  out_.mode = mode;
  out_.verdict = v;
  if (modes_.changed()) out_.events[out_.event_count++] = ModeEvent{modes_.last_change(), v};
  return out_;
}

}  // namespace flexarm
