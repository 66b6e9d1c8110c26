#include "fsw/executive.hpp"

#include "core/control/safe_state.hpp"
#include "fsw/command_check.hpp"
#include "platform/clock.hpp"
#include "platform/signals.hpp"

namespace flexarm {

FlightExecutive::FlightExecutive(const ControllerParams& params, const AvscGain& gain, ControlLink& link,
                                 TelemetryLink* telemetry, const SafetyConfig& safety)
    : controller_(params, gain),
      link_(link),
      telemetry_(telemetry),
      modes_(safety.hold_ticks, safety.recover_ticks),
      monitor_(safety, params.scenario.rate_hz),
      safety_(safety) {}

void FlightExecutive::cycle(std::int64_t k, bool new_sample, std::int64_t ready_ns, double latency_us,
                            double period_us) {
  const SensorSample& s = link_.sample();
  const double rate = controller_.params().scenario.rate_hz;
  const DataAge age = link_.data_age(k);
  const MonitorVerdict v = new_sample ? monitor_.check(s) : MonitorVerdict{};
  const bool good = new_sample && v.good();
  if (good) {
    last_good_ = s;
    last_good_oldest_ = age.oldest_tick;
  }
  // Judged on the data the controller would use: the new sample if good, else the last good one.
  const DataAge used = good ? age : DataAge{false, last_good_oldest_, age.peer_lost};
  Mode mode = modes_.update(k, used, good && age.complete, new_sample && !v.good());
  if (mode != Mode::kSafe) {
    SensorSample& in = last_good_;  // the held sample runs as tick k: time and integrators advance
    in.tick = k;
    in.t_s = static_cast<double>(k) / rate;
    controller_.step(state_, in, ctrl_cmd_, tm_);
    if (!command_in_limits(ctrl_cmd_, controller_.params())) {
      modes_.reject_output(k);
      mode = Mode::kSafe;
    }
  }
  if (mode == Mode::kSafe) {
    cmd_ = safe_command(k, rate, cmd_.uj_N);  // the gripper keeps its squeeze
  } else if (mode == Mode::kRecovering) {
    const double w = modes_.blend();  // bumpless: from the safe state's zeros to the controller's
    cmd_ = ctrl_cmd_;
    for (double& t : cmd_.tau_Nm) t *= w;
    for (double& f : cmd_.fm_N) f *= w;
  } else {
    cmd_ = ctrl_cmd_;
  }
  link_.send(cmd_);
  ++stats_.cycles;
  stats_.last_tick = k;
  // Execution time: from the data being ready to the command on the transport. The telemetry
  // goes out after the record is complete, so its publishing time is not in the record.
  const double exec_us = static_cast<double>(monotonic_ns() - ready_ns) * 1e-3;
  stats_.record(exec_us, latency_us);
  if (telemetry_ == nullptr) return;
  if (modes_.changed()) telemetry_->mode_event(modes_.last_change(), v);
  if (mode != Mode::kSafe)  // controller records exist for the ticks that ran it
    telemetry_->add(controller_.params(), tm_, CycleTimes{exec_us, latency_us, period_us}, stats_,
                    link_.counts(stats_.cycles));
}

bool FlightExecutive::on_peer_restart(std::int64_t k) {
  if (!resync_on_restart_) {
    peer_restarted_ = true;
    return false;
  }
  // Resynchronize: the controller starts again from the new peer's first sample, from the safe
  // state through a recovery; nothing of the old peer's data is held.
  state_ = ControllerState{};
  monitor_ = SampleMonitor(safety_, controller_.params().scenario.rate_hz);
  last_good_oldest_ = -1;
  no_data_ticks_ = 0;
  modes_.force_safe(k, ModeCause::kPeerRestart);
  if (telemetry_ != nullptr && modes_.changed()) telemetry_->mode_event(modes_.last_change(), MonitorVerdict{});
  return true;
}

void FlightExecutive::no_data_cycle() {
  ++stats_.cycles_without_sample;
  ++no_data_ticks_;
  const std::int64_t k = stats_.last_tick + no_data_ticks_;
  modes_.update(k, DataAge{false, last_good_oldest_, false}, false, false);
  if (telemetry_ != nullptr && modes_.changed()) telemetry_->mode_event(modes_.last_change(), MonitorVerdict{});
}

bool FlightExecutive::lockstep_tick(std::int64_t k, std::int64_t timeout_us) {
  link_.begin_tick(k, in_safe_state());
  const ControlLink::Collected c = link_.collect(k, monotonic_ns() + timeout_us * 1000, /*lockstep=*/true);
  last_status_ = c.status;
  if (c.status != ControlLink::Status::kData) return false;
  if (c.peer_restarted && c.restart_tick >= 0) {
    // The restarted peer's run starts again at restart_tick: no data yet, the next tick is that.
    if (!on_peer_restart(c.restart_tick)) return false;
    renumber_ = c.restart_tick;
    return true;
  }
  if (c.peer_restarted && !on_peer_restart(c.tick >= 0 ? c.tick : link_.sample().tick)) return false;
  cycle(c.tick >= 0 ? c.tick : link_.sample().tick, c.new_sample, c.ready_ns, 0.0,
        last_ready_ns_ != 0 ? static_cast<double>(c.ready_ns - last_ready_ns_) * 1e-3 : 0.0);
  last_ready_ns_ = c.ready_ns;
  return true;
}

ExecutiveExit FlightExecutive::run(const ExecutiveOptions& opts) {
  return opts.realtime ? run_realtime(opts) : run_lockstep(opts);
}

ExecutiveExit FlightExecutive::run_lockstep(const ExecutiveOptions& opts) {
  const std::int64_t timeout_us = static_cast<std::int64_t>(opts.peer_timeout_s * 1e6);
  for (std::int64_t k = opts.first_tick;; ++k) {
    if (opts.faults != nullptr) opts.faults->at_tick(k);  // a stall: the peer waits for this tick
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
    if (lockstep_tick(k, timeout_us)) {
      if (renumber_ >= 0) k = renumber_ - 1;  // the loop's ++k makes it the restart's tick
      renumber_ = -1;
      continue;
    }
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
    if (peer_restarted_) return ExecutiveExit::kPeerRestarted;
    switch (last_status_) {
      case ControlLink::Status::kStop: return ExecutiveExit::kStopped;
      case ControlLink::Status::kError: return ExecutiveExit::kBusError;
      case ControlLink::Status::kData:
      case ControlLink::Status::kNoData: return ExecutiveExit::kPeerTimeout;
    }
  }
}

ExecutiveExit FlightExecutive::run_realtime(const ExecutiveOptions& opts) {
  RateGroup rate_group(controller_.params().scenario.rate_hz, stats_);
  const double period = static_cast<double>(rate_group.period_ns());
  const std::int64_t collect_ns = static_cast<std::int64_t>(opts.collect_periods * period);
  const std::int64_t timeout_ns = static_cast<std::int64_t>(opts.peer_timeout_s * 1e9);
  std::int64_t last_heard = monotonic_ns();
  rate_group.start(last_heard + static_cast<std::int64_t>(opts.first_deadline_periods * period), opts.first_tick);
  for (;;) {
    rate_group.wait();
    // A stall: this cycle runs late (a deadline miss, the missed deadlines skipped); the peer
    // was not the one away, so it gets a fresh timeout.
    if (opts.faults != nullptr && opts.faults->at_tick(rate_group.cycle()) > 0) last_heard = monotonic_ns();
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
    link_.begin_tick(rate_group.cycle(), in_safe_state());
    const ControlLink::Collected c = link_.collect(rate_group.cycle(), rate_group.deadline_ns() + collect_ns, false);
    last_status_ = c.status;
    if (c.status == ControlLink::Status::kStop) return ExecutiveExit::kStopped;
    if (c.status == ControlLink::Status::kError) return ExecutiveExit::kBusError;
    if (c.heard) last_heard = monotonic_ns();
    if (monotonic_ns() - last_heard > timeout_ns) return ExecutiveExit::kPeerTimeout;
    if (c.status == ControlLink::Status::kData) {
      no_data_ticks_ = 0;
      if (c.peer_restarted && c.restart_tick >= 0) {
        // The restarted peer's run starts again at restart_tick: no data yet, and the next
        // deadline is that tick's.
        if (!on_peer_restart(c.restart_tick)) return ExecutiveExit::kPeerRestarted;
        rate_group.renumber_next(c.restart_tick);
        rate_group.finish(monotonic_ns());
        continue;
      }
      if (c.peer_restarted && !on_peer_restart(c.tick >= 0 ? c.tick : link_.sample().tick))
        return ExecutiveExit::kPeerRestarted;
      cycle(c.tick >= 0 ? c.tick : link_.sample().tick, c.new_sample, c.ready_ns, rate_group.latency_us(),
            rate_group.period_us());
    } else {
      no_data_cycle();  // nothing to command: the actuators' hold and safe state apply
    }
    rate_group.finish(monotonic_ns());
  }
}

}  // namespace flexarm
