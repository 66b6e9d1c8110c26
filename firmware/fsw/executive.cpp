#include "fsw/executive.hpp"

#include "core/control/safe_state.hpp"
#include "fsw/sample_validation.hpp"
#include "platform/clock.hpp"
#include "platform/signals.hpp"

namespace flexarm {

FlightExecutive::FlightExecutive(const ControllerParams& params, const AvscGain& gain, ControlLink& link,
                                 TelemetryLink* telemetry, std::int64_t hold_ticks)
    : controller_(params, gain), link_(link), telemetry_(telemetry), modes_(hold_ticks) {}

void FlightExecutive::cycle(std::int64_t ready_ns, double latency_us, double period_us) {
  const SensorSample& s = link_.sample();
  const std::int64_t k = s.tick;
  const double rate = controller_.params().scenario.rate_hz;
  const DataAge age = link_.data_age(k);
  const bool valid =
      modes_.fresh_enough(k, age) && validate_sample(s, last_valid_tick_, rate) == SampleVerdict::kAccept;
  const Mode mode = modes_.update(k, age, valid);
  if (mode != Mode::kSafe) {
    last_valid_tick_ = k;
    controller_.step(state_, s, cmd_, tm_);
  } else {
    cmd_ = safe_command(k, rate, cmd_.uj_N);  // the gripper keeps its squeeze
  }
  link_.send(cmd_);
  ++stats_.cycles;
  stats_.last_tick = k;
  // Execution time: from the data being ready to the command on the transport. The telemetry
  // goes out after the record is complete, so its publishing time is not in the record.
  const double exec_us = static_cast<double>(monotonic_ns() - ready_ns) * 1e-3;
  stats_.record(exec_us, latency_us);
  if (telemetry_ != nullptr && mode != Mode::kSafe)  // controller records exist for the ticks that ran it
    telemetry_->add(controller_.params(), tm_, CycleTimes{exec_us, latency_us, period_us}, stats_,
                    link_.counts(stats_.cycles));
}

bool FlightExecutive::lockstep_tick(std::int64_t k, std::int64_t timeout_us) {
  link_.begin_tick(k, in_safe_state());
  const ControlLink::Collected c = link_.collect(k, monotonic_ns() + timeout_us * 1000, /*lockstep=*/true);
  last_status_ = c.status;
  if (c.status != ControlLink::Status::kData) return false;
  cycle(c.ready_ns, 0.0, last_ready_ns_ != 0 ? static_cast<double>(c.ready_ns - last_ready_ns_) * 1e-3 : 0.0);
  last_ready_ns_ = c.ready_ns;
  return true;
}

ExecutiveExit FlightExecutive::run(const ExecutiveOptions& opts) {
  return opts.realtime ? run_realtime(opts) : run_lockstep(opts);
}

ExecutiveExit FlightExecutive::run_lockstep(const ExecutiveOptions& opts) {
  const std::int64_t timeout_us = static_cast<std::int64_t>(opts.peer_timeout_s * 1e6);
  for (std::int64_t k = opts.first_tick;; ++k) {
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
    if (lockstep_tick(k, timeout_us)) continue;
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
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
    if (stop_signalled()) return ExecutiveExit::kInterrupted;
    link_.begin_tick(rate_group.cycle(), in_safe_state());
    const ControlLink::Collected c = link_.collect(rate_group.cycle(), rate_group.deadline_ns() + collect_ns, false);
    last_status_ = c.status;
    if (c.status == ControlLink::Status::kStop) return ExecutiveExit::kStopped;
    if (c.status == ControlLink::Status::kError) return ExecutiveExit::kBusError;
    if (c.heard) last_heard = monotonic_ns();
    if (monotonic_ns() - last_heard > timeout_ns) return ExecutiveExit::kPeerTimeout;
    if (c.status == ControlLink::Status::kData)
      cycle(c.ready_ns, rate_group.latency_us(), rate_group.period_us());
    else
      ++stats_.cycles_without_sample;  // nothing to compute: the transport's hold and safe state apply
    rate_group.finish(monotonic_ns());
  }
}

}  // namespace flexarm
