#include "fsw/executive.hpp"

#include "platform/clock.hpp"
#include "platform/signals.hpp"

namespace flexarm {

FlightExecutive::FlightExecutive(const ControllerParams& params, const AvscGain& gain, ControlLink& link,
                                 TelemetryLink* telemetry, const SafetyPolicy& safety)
    : own_(std::in_place, params, gain, safety), cycle_(*own_), link_(link), telemetry_(telemetry) {}

FlightExecutive::FlightExecutive(CycleRunner& cycle, ControlLink& link, TelemetryLink* telemetry)
    : cycle_(cycle), link_(link), telemetry_(telemetry) {}

void FlightExecutive::downlink_events(const CycleOutput& out) {
  if (telemetry_ == nullptr) return;
  for (int i = 0; i < out.event_count; ++i) telemetry_->mode_event(out.events[i]);
}

void FlightExecutive::run_cycle(const CycleInput& in, std::int64_t ready_ns, double latency_us, double period_us) {
  const CycleOutput& out = cycle_.step(in);
  if (cycle_.failure() != nullptr) return;  // no output: the run ends (kCycleFailed)
  no_data_ticks_ = 0;
  link_.send(out.command);
  ++stats_.cycles;
  stats_.last_tick = in.tick;
  // Execution time: from the data being ready to the command on the transport. The telemetry
  // goes out after the record is complete, so its publishing time is not in the record.
  const double exec_us = static_cast<double>(monotonic_ns() - ready_ns) * 1e-3;
  stats_.record(exec_us, latency_us);
  downlink_events(out);
  if (telemetry_ != nullptr && out.controller_ran)  // controller records exist for the ticks that ran it
    telemetry_->add(cycle_.params(), cycle_.telemetry(), CycleTimes{exec_us, latency_us, period_us}, stats_,
                    link_.counts(stats_.cycles));
}

FlightExecutive::Restart FlightExecutive::on_collected_restart(const ControlLink::Collected& c) {
  if (!c.input.peer_restarted) return Restart::kNone;
  if (!resync_on_restart_) {
    peer_restarted_ = true;
    return Restart::kStop;
  }
  if (c.restart_tick < 0) return Restart::kWithSample;  // the cycle forgets the old peer, then runs
  // The restarted peer's run starts again at restart_tick, no data yet: forgotten and safe now.
  no_data_ticks_ = 0;
  downlink_events(cycle_.restart(c.restart_tick));
  return Restart::kRenumbered;
}

void FlightExecutive::no_data_cycle() {
  ++stats_.cycles_without_sample;
  ++no_data_ticks_;
  CycleInput in;
  in.tick = stats_.last_tick + no_data_ticks_;
  in.data = CycleInput::Data::kNoData;
  downlink_events(cycle_.step(in));
}

bool FlightExecutive::lockstep_tick(std::int64_t k, std::int64_t timeout_us) {
  link_.begin_tick(k, in_safe_state());
  const ControlLink::Collected c = link_.collect(k, monotonic_ns() + timeout_us * 1000, /*lockstep=*/true);
  last_status_ = c.status;
  if (c.status != ControlLink::Status::kData) return false;
  switch (on_collected_restart(c)) {
    case Restart::kStop: return false;
    case Restart::kRenumbered: renumber_ = c.restart_tick; return true;  // the next tick is that
    case Restart::kNone:
    case Restart::kWithSample: break;
  }
  run_cycle(c.input, c.ready_ns, 0.0,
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
    const bool ran = lockstep_tick(k, timeout_us);
    if (cycle_.failure() != nullptr) return ExecutiveExit::kCycleFailed;
    if (ran) {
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
  RateGroup rate_group(cycle_.params().scenario.rate_hz, stats_);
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
      const Restart restart = on_collected_restart(c);
      if (restart == Restart::kStop) return ExecutiveExit::kPeerRestarted;
      if (restart == Restart::kRenumbered) {
        rate_group.renumber_next(c.restart_tick);  // the next deadline is the restarted run's tick
        rate_group.finish(monotonic_ns());
        continue;
      }
      run_cycle(c.input, c.ready_ns, rate_group.latency_us(), rate_group.period_us());
    } else {
      no_data_cycle();  // nothing to command: the actuators' hold and safe state apply
    }
    if (cycle_.failure() != nullptr) return ExecutiveExit::kCycleFailed;
    rate_group.finish(monotonic_ns());
  }
}

}  // namespace flexarm
