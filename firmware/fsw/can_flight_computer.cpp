#include "fsw/can_flight_computer.hpp"

#include <time.h>

#include <cerrno>

#include "fsw/sample_validation.hpp"

namespace flexarm {
namespace {

constexpr std::uint32_t kSyncId = can::dbc::kSyncId;
constexpr std::uint32_t kRunControlId = can::dbc::kRunControlId;

int node_index(can::Node n) { return static_cast<int>(n) - static_cast<int>(can::Node::kJd1); }

}  // namespace

CanFlightComputer::CanFlightComputer(const ControllerParams& params, const AvscGain& gain, can::FaultInjectingBus& bus,
                                     can::Profile p, TelemetryLink* telemetry)
    : controller_(params, gain),
      bus_(bus),
      profile_(p),
      telemetry_(telemetry),
      tx_(p),
      rx_other_(p),
      asm_(p, params.scenario.rate_hz) {
  const can::ProfileSpec& spec = can::profile_spec(p);
  if (const can::FrameSpec* hb = can::find_frame(spec, can::heartbeat_id(can::Node::kFc))) {
    hb_period_ = hb->period_ticks;
    hb_slot_ = hb->slot_ticks;
  }
}

void CanFlightComputer::boot() {
  bus_.ignore_id(kSyncId);
  bus_.ignore_id(can::heartbeat_id(can::Node::kFc));
  for (std::size_t i = 0; i < can::command_frame_count(profile_); ++i) bus_.ignore_id(can::command_frame_id(profile_, i));
  // The lockstep handshake (SYNC, TICK_DONE) and run control are the simulation's, not the
  // arm's traffic: a lost SYNC would stall lockstep, so faults are never injected into them.
  bus_.exempt_id(kSyncId);
  bus_.exempt_id(kRunControlId);
  bus_.set_armed(false);  // until the run starts: the handshake is the simulation's
}

void CanFlightComputer::handle(const can::CanFrame& f, std::int64_t k) {
  if (asm_.accept(f) != can::RxResult::kNotMine) return;
  bool known = false;
  const can::E2eVerdict v = rx_other_.check(f, k < 0 ? 0 : k, &known);
  if (!known) {
    ++stats_.unknown_frames;
    return;
  }
  if (v != can::E2eVerdict::kOk) {
    ++stats_.e2e_rejected_other;
    return;
  }
  can::Node node;
  can::NmtState st;
  std::uint8_t status;
  can::RunCommand rc;
  std::int64_t tick;
  if (can::unpack_heartbeat(profile_, f, node, st, status)) {
    const int i = node_index(node);
    if (i >= 0 && i < kArmNodes) {
      ++stats_.heartbeats_received;
      node_heard_[i] = true;
      node_heard_tick_[i] = k < 0 ? 0 : k;
    }
  } else if (can::unpack_run_control(profile_, f, rc, tick)) {
    if (rc == can::RunCommand::kStop) stop_ = true;
    if (rc == can::RunCommand::kStart && start_tick_ < 0) start_tick_ = tick;
    if (rc == can::RunCommand::kTickDone) tick_done_ = tick;
  }
}

bool CanFlightComputer::wait_for_start(double timeout_s) {
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  constexpr std::int64_t kAnnounceNs = 20000000;  // 50 Hz until EGSE starts the run
  can::CanFrame f;
  while (monotonic_ns() < deadline) {
    if (can::pack_heartbeat(profile_, can::Node::kFc, can::NmtState::kPreOperational, 0, tx_, f) && !bus_.send(f))
      ++stats_.send_failures;
    const std::int64_t next = monotonic_ns() + kAnnounceNs;
    for (std::int64_t now = monotonic_ns(); now < next; now = monotonic_ns()) {
      const can::RecvStatus r = bus_.recv(f, (next - now) / 1000 + 1);
      if (r == can::RecvStatus::kError) return false;
      if (r == can::RecvStatus::kFrame) handle(f, -1);
      if (stop_) return false;
      bool all = true;
      for (bool h : node_heard_) all = all && h;
      if (start_tick_ >= 0 && all) {
        // The run's frames count from here: how many announcements went out depends on wall
        // time, and the run must not (the emulator re-synchronizes at SYNC 0).
        tx_ = can::E2eTx(profile_);
        bus_.set_armed(true);
        return true;
      }
    }
  }
  return false;
}

void CanFlightComputer::begin_tick(std::int64_t k) {
  bus_.set_tick(k);
  can::CanFrame f;
  if (!can::pack_sync(profile_, k, tx_, f) || !bus_.send(f)) ++stats_.send_failures;
  bus_.release_delayed();  // frames held back by an injected delay arrive after SYNC k: late
  if (k % hb_period_ == hb_slot_) {
    const std::uint8_t status = safe_ ? 1 : 0;  // error bit 0: the FC is in the safe state
    if (!can::pack_heartbeat(profile_, can::Node::kFc, can::NmtState::kOperational, status, tx_, f) || !bus_.send(f))
      ++stats_.send_failures;
  }
  ++stats_.syncs_sent;
  asm_.begin_tick(k, /*keep_values=*/true);
}

CanFlightComputer::Collect CanFlightComputer::collect(std::int64_t k, std::int64_t until_ns, bool lockstep) {
  can::CanFrame f;
  while (!asm_.complete() && !(lockstep && tick_done_ >= k) && !stop_) {
    const std::int64_t left_ns = until_ns - monotonic_ns();
    if (left_ns <= 0) return Collect::kTimeout;
    const can::RecvStatus r = bus_.recv(f, left_ns / 1000 + 1);
    if (r == can::RecvStatus::kError) {
      bus_error_ = true;
      return Collect::kError;
    }
    if (r == can::RecvStatus::kFrame) handle(f, k);
  }
  return stop_ ? Collect::kStop : Collect::kDone;
}

void CanFlightComputer::send_command(const ActuatorCommand& c) {
  const std::size_t n = can::pack_command(profile_, c, tx_, frames_, can::kMaxCommandFrames);
  if (n == 0) ++stats_.send_failures;
  for (std::size_t i = 0; i < n; ++i) {
    if (bus_.send(frames_[i]))
      ++stats_.commands_sent;
    else
      ++stats_.send_failures;
  }
}

void CanFlightComputer::finish_tick(std::int64_t k, std::int64_t start_ns, double latency_us, double period_us,
                                    const CanFcOptions& opts) {
  const bool complete = asm_.complete();
  if (complete) ++stats_.complete_samples;
  asm_.check_fresh(k);  // counts the stale frames per receiver
  bool too_old = false;
  for (std::size_t i = 0; i < asm_.frame_count(); ++i)
    if (asm_.data_tick(i) < 0 || k - asm_.data_tick(i) > opts.hold_ticks) too_old = true;
  bool node_lost = false;
  for (int i = 0; i < kArmNodes; ++i) {
    const bool lost = !node_heard_[i] || k - node_heard_tick_[i] > opts.heartbeat_timeout_ticks;
    if (lost && !node_lost_[i]) ++stats_.node_losses;
    node_lost_[i] = lost;
    node_lost = node_lost || lost;
  }
  const SensorSample& s = asm_.sample();
  const bool valid = !too_old && validate_sample(s, last_valid_tick_, controller_.params().scenario.rate_hz) ==
                                     SampleVerdict::kAccept;
  if (valid && !node_lost) {
    if (!complete) ++stats_.held_ticks;
    last_valid_tick_ = k;
    safe_ = false;
    controller_.step(state_, s, cmd_, tm_);
  } else {
    if (too_old)
      ++stats_.stale_data_ticks;
    else if (!valid)
      ++stats_.invalid_samples;
    else
      ++stats_.lost_node_ticks;
    if (!safe_) ++stats_.safe_entries;
    safe_ = true;
    ++stats_.safe_ticks;
    // The safe actuator state: zero torques and modal forces, the gripper keeps its squeeze.
    const double squeeze = cmd_.uj_N;
    cmd_ = ActuatorCommand{};
    cmd_.tick = k;
    cmd_.t_s = static_cast<double>(k) / controller_.params().scenario.rate_hz;
    cmd_.uj_N = squeeze;
    cmd_.mode = ActuatorMode::kSafe;
  }
  send_command(cmd_);
  ++stats_.cycles;
  stats_.last_tick = k;
  const double exec_us = static_cast<double>(monotonic_ns() - start_ns) * 1e-3;
  if (exec_us > stats_.max_exec_us) stats_.max_exec_us = exec_us;
  stats_.exec_us.add(exec_us);
  stats_.wake_latency_us.add(latency_us);
  if (telemetry_ != nullptr && !safe_) {  // controller records exist for the ticks that ran the controller
    timing_telemetry_t& tr = telemetry_->timing();
    tr.tick = k;
    tr.exec_us = exec_us;
    tr.wake_latency_us = latency_us;
    tr.period_us = period_us;
    tr.cycle_slips = stats_.cycle_slips;
    tr.deadline_misses = stats_.deadline_misses;
    tr.rejected_samples = static_cast<std::int64_t>(asm_.counters().e2e_rejected + asm_.counters().wrong_tick);
    tr.lost_samples = stats_.cycles + 1 - stats_.complete_samples;
    tr.samples_received = stats_.complete_samples;
    tr.commands_sent = stats_.commands_sent;
    tr.max_exec_us = stats_.max_exec_us;
    telemetry_->add(controller_.params(), tm_);
  }
}

bool CanFlightComputer::lockstep_tick(std::int64_t k, std::int64_t timeout_us, const CanFcOptions& opts) {
  const std::int64_t start = monotonic_ns();
  begin_tick(k);
  const Collect c = collect(k, start + timeout_us * 1000, /*lockstep=*/true);
  if (c != Collect::kDone) return false;
  finish_tick(k, monotonic_ns(), 0.0, last_tick_start_ns_ ? static_cast<double>(start - last_tick_start_ns_) * 1e-3 : 0.0, opts);
  last_tick_start_ns_ = start;
  return true;
}

ExecutiveExit CanFlightComputer::run(const CanFcOptions& opts) {
  return opts.realtime ? run_realtime(opts) : run_lockstep(opts);
}

ExecutiveExit CanFlightComputer::run_lockstep(const CanFcOptions& opts) {
  const std::int64_t timeout_us = static_cast<std::int64_t>(opts.peer_timeout_s * 1e6);
  for (std::int64_t k = start_tick_ < 0 ? 0 : start_tick_;; ++k) {
    if (!lockstep_tick(k, timeout_us, opts)) {
      if (stop_) return ExecutiveExit::kStopped;
      return bus_error_ ? ExecutiveExit::kBusError : ExecutiveExit::kPeerTimeout;
    }
  }
}

ExecutiveExit CanFlightComputer::run_realtime(const CanFcOptions& opts) {
  const double rate = controller_.params().scenario.rate_hz;
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / rate + 0.5);
  const std::int64_t collect_ns = static_cast<std::int64_t>(opts.collect_phase * static_cast<double>(period_ns));
  const std::int64_t timeout_ns = static_cast<std::int64_t>(opts.peer_timeout_s * 1e9);
  const std::int64_t t0 = monotonic_ns() + period_ns;
  const std::int64_t k0 = start_tick_ < 0 ? 0 : start_tick_;
  std::int64_t last_start = t0;
  std::int64_t last_heard = t0;
  for (std::int64_t k = k0;;) {
    const std::int64_t deadline = t0 + (k - k0) * period_ns;
    const timespec ts{static_cast<time_t>(deadline / 1000000000LL), static_cast<long>(deadline % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t start = monotonic_ns();
    const std::uint64_t accepted_before = asm_.counters().accepted;
    begin_tick(k);
    const Collect c = collect(k, deadline + collect_ns, /*lockstep=*/false);
    if (c == Collect::kStop) return ExecutiveExit::kStopped;
    if (c == Collect::kError) return ExecutiveExit::kBusError;
    if (asm_.counters().accepted != accepted_before) last_heard = monotonic_ns();
    if (monotonic_ns() - last_heard > timeout_ns) return ExecutiveExit::kPeerTimeout;
    // Execution time of the cycle proper: from the end of the collection window (or the
    // complete sample) to the command on the bus.
    finish_tick(k, c == Collect::kDone ? monotonic_ns() : deadline + collect_ns, static_cast<double>(start - deadline) * 1e-3,
                static_cast<double>(start - last_start) * 1e-3, opts);
    last_start = start;
    const std::int64_t end = monotonic_ns();
    const std::int64_t next = deadline + period_ns;
    ++k;
    if (end > next) {
      ++stats_.deadline_misses;
      const std::int64_t skipped = (end - next) / period_ns + 1;  // policy: skip, do not catch up
      stats_.cycle_slips += skipped;
      k += skipped;
    }
  }
}

}  // namespace flexarm
