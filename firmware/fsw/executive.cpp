#include "fsw/executive.hpp"

#include <time.h>

#include <cerrno>

#include "fsw/sample_validation.hpp"
#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm {

FirmwareExecutive::FirmwareExecutive(const ControllerParams& params, const AvscGain& gain, LcmBus& bus,
                                     int telemetry_batch)
    : controller_(params, gain),
      bus_(bus),
      telemetry_(bus, telemetry_batch) {}

bool FirmwareExecutive::boot(std::string& err) {
  return bus_.subscribe(kChannelSample, &FirmwareExecutive::on_sample, this, 64, err) &&
         bus_.subscribe(kChannelRunControl, &FirmwareExecutive::on_control, this, 16, err);
}

// Every sample is validated as it arrives, so a bad one can neither displace a good one
// nor go uncounted; the newest valid sample waits for the next cycle.
void FirmwareExecutive::on_sample(const char*, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* ex = static_cast<FirmwareExecutive*>(self);
  ++ex->stats_.samples_received;
  if (ex->m_sample_.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    ++ex->stats_.rejected_samples;  // wrong type, truncated or corrupted
    return;
  }
  from_lcm(ex->m_sample_, ex->incoming_);
  ex->accept(ex->incoming_);
}

void FirmwareExecutive::on_control(const char*, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* ex = static_cast<FirmwareExecutive*>(self);
  run_control_t m{};
  if (m.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size) && m.command == run_control_t::CMD_STOP &&
      m.seq >= 0)
    ex->stop_ = true;
}

void FirmwareExecutive::accept(const SensorSample& in) {
  const double rate = controller_.params().scenario.rate_hz;
  if (validate_sample(in, stats_.last_tick, rate) != SampleVerdict::kAccept) {
    ++stats_.rejected_samples;  // non-finite, stale (duplicate, reordered) or bad time stamp
    return;
  }
  if (stats_.last_tick >= 0 && in.tick > stats_.last_tick + 1) stats_.lost_samples += in.tick - stats_.last_tick - 1;
  if (current_new_) ++stats_.superseded_samples;  // a newer sample came before the cycle ran
  current_ = in;
  current_new_ = true;
  stats_.last_tick = in.tick;
}

bool FirmwareExecutive::wait_for_plant(double timeout_s) {
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  run_control_t hb;
  hb.seq = 0;
  hb.command = run_control_t::CMD_HEARTBEAT;
  hb.tick = -1;
  constexpr std::int64_t kHeartbeatPeriodNs = 20000000;  // 50 Hz until the plant answers
  while (monotonic_ns() < deadline) {
    if (!bus_.publish(kChannelRunControl, hb)) ++stats_.publish_failures;
    ++hb.seq;
    // Wait out the period: our own heartbeat comes back on the bus and must not speed us up.
    const std::int64_t next = monotonic_ns() + kHeartbeatPeriodNs;
    for (std::int64_t now = monotonic_ns(); now < next; now = monotonic_ns()) {
      if (bus_.wait_and_handle((next - now) / 1000 + 1) < 0) return false;
      if (current_new_ || stop_) return true;
    }
  }
  return false;
}

void FirmwareExecutive::cycle(const SensorSample& s, std::int64_t start_ns, double latency_us, double period_us) {
  controller_.step(state_, s, cmd_, tm_);
  if (inject_every_ > 0 && stats_.cycles % inject_every_ == inject_every_ - 1) {
    const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(inject_load_us_ * 1e3);
    while (monotonic_ns() < until) {
    }
  }
  to_lcm(cmd_, m_cmd_);
  if (bus_.publish(kChannelCommand, m_cmd_))
    ++stats_.commands_sent;
  else
    ++stats_.publish_failures;
  // Execution time: sample handling, controller step, command out. The telemetry batch
  // goes out after the record is complete, so its publishing time is not in the record.
  const double exec_us = static_cast<double>(monotonic_ns() - start_ns) * 1e-3;
  if (exec_us > stats_.max_exec_us) stats_.max_exec_us = exec_us;
  stats_.exec_us.add(exec_us);
  stats_.wake_latency_us.add(latency_us);
  ++stats_.cycles;
  timing_telemetry_t& tr = telemetry_.timing();
  tr.tick = s.tick;
  tr.exec_us = exec_us;
  tr.wake_latency_us = latency_us;
  tr.period_us = period_us;
  tr.cycle_slips = stats_.cycle_slips;
  tr.deadline_misses = stats_.deadline_misses;
  tr.rejected_samples = stats_.rejected_samples;
  tr.lost_samples = stats_.lost_samples;
  tr.samples_received = stats_.samples_received;
  tr.commands_sent = stats_.commands_sent;
  tr.max_exec_us = stats_.max_exec_us;
  telemetry_.add(controller_.params(), tm_);
}

ExecutiveExit FirmwareExecutive::run(const ExecutiveOptions& opts) {
  return opts.realtime ? run_realtime(opts) : run_lockstep(opts);
}

bool FirmwareExecutive::lockstep_step(std::int64_t timeout_us) {
  if (!current_new_) {
    if (bus_.wait_and_handle(timeout_us) < 0) {
      bus_error_ = true;
      return false;
    }
    if (!current_new_) return false;
  }
  current_new_ = false;
  const std::int64_t start = monotonic_ns();
  cycle(current_, start, 0.0, last_cycle_start_ns_ ? static_cast<double>(start - last_cycle_start_ns_) * 1e-3 : 0.0);
  last_cycle_start_ns_ = start;
  return true;
}

ExecutiveExit FirmwareExecutive::run_lockstep(const ExecutiveOptions& opts) {
  const std::int64_t timeout_ns = static_cast<std::int64_t>(opts.peer_timeout_s * 1e9);
  std::int64_t last_heard = monotonic_ns();
  for (;;) {
    const std::int64_t now = monotonic_ns();
    if (lockstep_step((timeout_ns - (now - last_heard)) / 1000 + 1)) {
      last_heard = monotonic_ns();
      if (opts.last_tick >= 0 && current_.tick >= opts.last_tick) return ExecutiveExit::kStopped;
    }
    if (stop_) return ExecutiveExit::kStopped;
    if (bus_error_) return ExecutiveExit::kBusError;
    if (monotonic_ns() - last_heard > timeout_ns) return ExecutiveExit::kPeerTimeout;
  }
}

ExecutiveExit FirmwareExecutive::run_realtime(const ExecutiveOptions& opts) {
  const double rate = controller_.params().scenario.rate_hz;
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / rate + 0.5);
  const std::int64_t timeout_ns = static_cast<std::int64_t>(opts.peer_timeout_s * 1e9);
  // Phase: we enter right after sample 0 arrived; the plant publishes sample k one period
  // later each time, so waking `phase` of a period after that leaves room for delivery
  // and still returns the command well before the plant applies it (at 0.9 period).
  const std::int64_t t0 = monotonic_ns() + static_cast<std::int64_t>(opts.phase * static_cast<double>(period_ns));
  std::int64_t k = 0;
  std::int64_t last_start = t0;
  std::int64_t last_heard = monotonic_ns();
  for (;;) {
    const std::int64_t deadline = t0 + k * period_ns;
    const timespec ts{static_cast<time_t>(deadline / 1000000000LL), static_cast<long>(deadline % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t start = monotonic_ns();
    if (bus_.drain() < 0) return ExecutiveExit::kBusError;
    if (stop_) return ExecutiveExit::kStopped;
    if (current_new_) {
      current_new_ = false;
      last_heard = start;
      cycle(current_, start, static_cast<double>(start - deadline) * 1e-3,
            static_cast<double>(start - last_start) * 1e-3);
      if (opts.last_tick >= 0 && current_.tick >= opts.last_tick) return ExecutiveExit::kStopped;
    } else {
      ++stats_.cycles_without_sample;  // the safe state is the plant's business on a silent bus
      if (start - last_heard > timeout_ns) return ExecutiveExit::kPeerTimeout;
    }
    last_start = start;
    const std::int64_t end = monotonic_ns();
    const std::int64_t next = deadline + period_ns;
    if (end > next) {
      ++stats_.deadline_misses;
      const std::int64_t skipped = (end - next) / period_ns + 1;  // policy: skip, do not catch up
      stats_.cycle_slips += skipped;
      k += skipped;
    }
    ++k;
  }
}

}  // namespace flexarm
