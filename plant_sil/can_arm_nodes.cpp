#include "can_arm_nodes.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/control/safe_state.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "mode_event_log.hpp"
#include "platform/clock.hpp"
#include "platform/exit_codes.hpp"
#include "round_trip.hpp"
#include "truth_message.hpp"

namespace flexarm {
namespace {

constexpr std::uint32_t kSyncId = can::dbc::kSyncId;  // SYNC in both profiles
constexpr std::uint32_t kRunControlId = can::dbc::kRunControlId;
constexpr can::Node kArmNodes[] = {can::Node::kJd1, can::Node::kJd2,   can::Node::kJd3, can::Node::kBase,
                                   can::Node::kSgu, can::Node::kPiezo, can::Node::kGrip};

}  // namespace

// ---- recorder --------------------------------------------------------------------------------

RecordingCanBus::RecordingCanBus(can::CanBus& inner, EventLogWriter& log, can::Profile profile, double period_s)
    : inner_(inner), log_(log), profile_(profile), rates_(can::rates_of(can::profile_spec(profile))), period_s_(period_s) {}

void RecordingCanBus::record(const can::CanFrame& f, std::int8_t direction) {
  // A SYNC opens the next period of the bus-load meter.
  std::int64_t sync_tick;
  // A SYNC of the tick already open (a retransmitted copy) opens nothing.
  opened_by_last_ = can::unpack_sync(profile_, f, sync_tick) && sync_tick != tick_;
  if (opened_by_last_) {
    before_ = Meter{tick_, in_period_, period_busy_ns_, periods_, load_sum_, max_load_};
    tick_ = sync_tick;
    if (in_period_) {
      const double load = static_cast<double>(period_busy_ns_) * 1e-9 / period_s_;
      load_sum_ += load;
      if (load > max_load_) max_load_ = load;
      ++periods_;
    }
    in_period_ = true;
    period_busy_ns_ = 0;
  }
  const std::int64_t busy = can::frame_time_ns(can::format_of(f), rates_, can::Stuffing::kWorstCase);
  period_busy_ns_ += busy;
  ++frames_;
  m_frame_.tick = tick_;
  m_frame_.direction = direction;
  m_frame_.id = static_cast<std::int32_t>(f.id);
  m_frame_.extended = f.extended;
  m_frame_.fd = f.fd;
  m_frame_.brs = f.brs;
  m_frame_.len = static_cast<std::int8_t>(f.len);
  std::memset(m_frame_.data, 0, sizeof m_frame_.data);  // bytes past len are not the frame's
  std::memcpy(m_frame_.data, f.data, f.len);
  m_frame_.frame_time_ns = static_cast<std::int32_t>(busy);
  log_.write("FLEXARM_CAN", m_frame_, wall_time_us());
}

void RecordingCanBus::refuse_last_sync() {
  if (!opened_by_last_) return;  // the last frame opened nothing
  opened_by_last_ = false;
  // The meter as before that SYNC, its bus time added to the period it did not end.
  const std::int64_t busy = period_busy_ns_;
  tick_ = before_.tick;
  in_period_ = before_.in_period;
  period_busy_ns_ = before_.period_busy_ns + busy;
  periods_ = before_.periods;
  load_sum_ = before_.load_sum;
  max_load_ = before_.max_load;
}

bool RecordingCanBus::send(const can::CanFrame& f) {
  if (!inner_.send(f)) return false;
  record(f, can_frame_t::DIR_TX);
  return true;
}

can::RecvStatus RecordingCanBus::recv(can::CanFrame& f, std::int64_t timeout_us) {
  const can::RecvStatus r = inner_.recv(f, timeout_us);
  if (r == can::RecvStatus::kFrame) record(f, can_frame_t::DIR_RX);
  return r;
}

// ---- the nodes -------------------------------------------------------------------------------

CanArmNodes::CanArmNodes(const Plant& plant, SensorModel& sensors, double rate_hz, can::Profile profile,
                         std::int64_t hold_ticks, std::int64_t heartbeat_timeout_ticks, bool lockstep,
                         can::FaultInjectingBus& wire, EventLogWriter& log)
    : plant_(plant),
      sensors_(sensors),
      rate_hz_(rate_hz),
      profile_(profile),
      hold_(hold_ticks, rate_hz),
      heartbeat_timeout_ticks_(heartbeat_timeout_ticks),
      lockstep_(lockstep),
      wire_(wire),
      log_(log),
      tx_(profile),
      rx_other_(profile),
      cmd_asm_(profile, rate_hz),
      view_(profile, rate_hz),
      period_ns_(std::max<std::int64_t>(1, std::llround(1e9 / rate_hz))) {
  const can::ProfileSpec& spec = can::profile_spec(profile);
  for (can::Node n : kArmNodes) {
    const can::FrameSpec* hb = can::find_frame(spec, can::heartbeat_id(n));
    const int i = static_cast<int>(n) - 1;
    hb_period_[i] = hb != nullptr ? hb->period_ticks : 100;
    hb_slot_[i] = hb != nullptr ? hb->slot_ticks : 0;
  }
  // Each node ignores what the emulator itself sends (multicast loopback returns it).
  for (std::size_t i = 0; i < can::sample_frame_count(profile); ++i) wire_.ignore_id(can::sample_frame_id(profile, i));
  for (can::Node n : kArmNodes) wire_.ignore_id(can::heartbeat_id(n));
  wire_.ignore_id(kRunControlId);
  wire_.exempt_id(kSyncId);
  wire_.exempt_id(kRunControlId);
  wire_.set_armed(false);  // until SYNC 0: the handshake is the simulation's
}

void CanArmNodes::send(const can::CanFrame& f) {
  if (!wire_.send(f)) ++send_failures_;
}

void CanArmNodes::send_stop(std::int64_t tick) {
  can::CanFrame f;
  if (can::pack_run_control(profile_, can::RunCommand::kStop, tick, tx_, f, run_token_)) send(f);
}

bool CanArmNodes::handshake(double timeout_s, const volatile std::sig_atomic_t& stop, std::string& err) {
  const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  can::CanFrame f;
  for (;;) {
    if (stop) {
      err = "interrupted before the flight computer appeared";
      return false;
    }
    const std::int64_t left = until - monotonic_ns();
    if (left <= 0) {
      err = "no flight computer heartbeat on the CAN bus within " + std::to_string(timeout_s) + " s";
      return false;
    }
    const can::RecvStatus r = wire_.recv(f, std::min<std::int64_t>(left / 1000 + 1, 100000));
    if (r == can::RecvStatus::kError) {
      err = std::string("CAN bus error: ") + wire_.last_error();
      return false;
    }
    can::Node node;
    can::NmtState st;
    std::uint8_t status;
    // The flight computer's heartbeat, or its SYNC: a flight computer in lockstep that lost its
    // plant (this one restarted) sends SYNC again while it waits, and no heartbeat.
    std::int64_t tick = 0;
    if (r == can::RecvStatus::kFrame && rx_other_.check(f, 0) == can::E2eVerdict::kOk &&
        ((can::unpack_heartbeat(profile_, f, node, st, status) && node == can::Node::kFc) ||
         (!f.extended && can::unpack_sync(profile_, f, tick))))
      break;
  }
  for (can::Node n : kArmNodes)
    if (can::pack_heartbeat(profile_, n, can::NmtState::kBootUp, 0, tx_, f)) send(f);
  start_ns_ = monotonic_ns();  // before START: a genuine SYNC j comes (j + 1) periods after it at the earliest
  if (can::pack_run_control(profile_, can::RunCommand::kStart, 0, tx_, f, run_token_)) send(f);
  return true;
}

void CanArmNodes::handle(const can::CanFrame& f, bool& got_sync, std::int64_t& sync_tick) {
  const can::RxResult r = cmd_asm_.accept(f);
  if (r != can::RxResult::kNotMine) {
    if (r == can::RxResult::kAccepted && cmd_asm_.complete() && rtt_pending_) {
      keep_round_trip(stats_.rtt_us, static_cast<double>(monotonic_ns() - t_answer_ns_) * 1e-3);
      rtt_pending_ = false;
    }
    return;
  }
  if (!f.extended && f.id == kSyncId) {
    handle_sync(f, got_sync, sync_tick);
    if (!got_sync && recorder_ != nullptr) recorder_->refuse_last_sync();
    return;
  }
  bool known = false;
  const std::int64_t at = answered_ < 0 ? 0 : answered_;
  can::E2eVerdict v = rx_other_.check(f, at, &known);
  if ((v == can::E2eVerdict::kSkipped || v == can::E2eVerdict::kRepeated) && resync_ && fc_booting(f)) {
    // A restarted flight computer counts from zero again: with resync, its first frame is taken.
    rx_other_.receiver(can::heartbeat_id(can::Node::kFc))->reset();
    v = rx_other_.check(f, at);
  }
  if (v != can::E2eVerdict::kOk) {
    if (known)
      ++stats_.e2e_rejected_other;
    else
      ++stats_.unknown_frames;
    // The CRC is good, the counter not: a restarted sender counts from the start again.
    if (v == can::E2eVerdict::kSkipped || v == can::E2eVerdict::kRepeated) note_restart(f);
    return;
  }
  can::Node node;
  can::NmtState st;
  std::uint8_t status;
  if (can::unpack_heartbeat(profile_, f, node, st, status) && node == can::Node::kFc) {
    ++stats_.fc_heartbeats;
    fc_heard_tick_ = answered_ < 0 ? 0 : answered_;
    note_restart(f);
  }
}

// A SYNC is judged by its tick before its E2E counter is taken (E2eReceiver::peek): one that
// is refused for its tick leaves the receiver as it was, so the genuine next SYNC, which has
// the counter a forger copied, is still accepted.
void CanArmNodes::handle_sync(const can::CanFrame& f, bool& got_sync, std::int64_t& sync_tick) {
  can::E2eReceiver& rx = *rx_other_.receiver(kSyncId);
  const std::int64_t at = answered_ < 0 ? 0 : answered_;
  const can::E2eVerdict intact = rx.peek(f.data, f.len);
  std::int64_t j = 0;
  if (intact == can::E2eVerdict::kWrongLength || intact == can::E2eVerdict::kWrongCrc ||
      !can::unpack_sync(profile_, f, j)) {
    rx.check(f.data, f.len, at);  // counted with its verdict
    ++stats_.e2e_rejected_other;
    return;
  }
  const SyncVerdict verdict = judge(j);
  if (verdict == SyncVerdict::kDuplicate) {
    ++stats_.duplicate_syncs;
    // Lockstep: the flight computer, quiet since SYNC j, sent it again: our TICK_DONE j (or its
    // SYNC) was lost. TICK_DONE j again, the same bytes, while command j is still awaited.
    if (lockstep_ && tick_done_sent_ && !cmd_asm_.complete() && monotonic_ns() - t_answer_ns_ >= kCopyAfterNs) {
      send(tick_done_);
      ++stats_.tick_done_resent;
    }
    return;
  }
  if (verdict == SyncVerdict::kStale) {
    ++stats_.stale_syncs;
    return;
  }
  if (verdict == SyncVerdict::kImplausible) {
    ++stats_.implausible_syncs;  // in the log (the recorder has it), never a step
    return;
  }
  if (rx.check(f.data, f.len, at) != can::E2eVerdict::kOk) {
    ++stats_.e2e_rejected_other;
    return;
  }
  got_sync = true;
  sync_tick = j;
}

CanArmNodes::SyncVerdict CanArmNodes::judge_sync(std::int64_t j, std::int64_t answered, bool lockstep,
                                                 std::int64_t elapsed_ticks) {
  if (answered >= 0 && j == answered) return SyncVerdict::kDuplicate;
  if (j < answered || j < 0) return SyncVerdict::kStale;
  if (lockstep) return j == answered + 1 ? SyncVerdict::kNext : SyncVerdict::kImplausible;
  return j <= elapsed_ticks + kRealtimeSyncLeadTicks ? SyncVerdict::kNext : SyncVerdict::kImplausible;
}

CanArmNodes::SyncVerdict CanArmNodes::judge(std::int64_t j) const {
  const std::int64_t elapsed_ticks = lockstep_ ? 0 : (monotonic_ns() - start_ns_) / period_ns_;
  return judge_sync(j, answered_, lockstep_, elapsed_ticks);
}

bool CanArmNodes::fc_booting(const can::CanFrame& f) const {
  can::Node node;
  can::NmtState st;
  std::uint8_t status;
  return answered_ >= 0 && can::unpack_heartbeat(profile_, f, node, st, status) && node == can::Node::kFc &&
         st == can::NmtState::kPreOperational;
}

void CanArmNodes::note_restart(const can::CanFrame& f) {
  if (!fc_booting(f)) return;
  if (!resync_) {
    if (!fc_restarted_) ++stats_.peer_restarts;
    fc_restarted_ = true;
    return;
  }
  if (!fc_rejoining_) {
    ++stats_.peer_restarts;
    fc_rejoining_ = true;
    rx_other_.receiver(kSyncId)->reset();  // its SYNCs count from zero
  }
  answer_rejoin();  // every heartbeat it sends until it has START (one may be lost)
}

void CanArmNodes::answer_rejoin() {
  std::int64_t next = answered_ + 1;
  if (!lockstep_) next = std::max(next, (monotonic_ns() - start_ns_) / period_ns_ + 1);
  can::CanFrame f;
  for (can::Node n : kArmNodes)
    if (can::pack_heartbeat(profile_, n, can::NmtState::kOperational, 0, tx_, f)) send(f);
  if (can::pack_run_control(profile_, can::RunCommand::kStart, next, tx_, f, run_token_)) send(f);
  ++stats_.rejoin_starts;
}

void CanArmNodes::complete_rejoin(std::int64_t j) {
  fc_rejoining_ = false;
  stats_.rejoined_at_tick = j;
  // The restarted flight computer's counters began again at START: its heartbeats and commands
  // are taken from here, and it was heard now.
  rx_other_.receiver(can::heartbeat_id(can::Node::kFc))->reset();
  cmd_asm_.forget_sender();
  fc_heard_tick_ = j;
}

void CanArmNodes::answer(const PlantState& state, std::int64_t j) {
  const double t = static_cast<double>(j) / rate_hz_;
  to_truth_message(plant_, state, j, t, m_truth_);
  log_.write(kChannelTruth, m_truth_, wall_time_us());
  sensors_.measure(plant_, state, j, t, sample_);
  wire_.set_tick(j);
  wire_.release_delayed();  // held back by an injected delay: now late, after SYNC j
  can::CanFrame f;
  for (can::Node n : kArmNodes) {
    const int i = static_cast<int>(n) - 1;
    if (j % hb_period_[i] == hb_slot_[i] && can::pack_heartbeat(profile_, n, can::NmtState::kOperational, 0, tx_, f))
      send(f);
  }
  const std::size_t n = can::pack_sample(profile_, sample_, tx_, frames_, can::kMaxSampleFrames);
  view_.begin_tick(j);
  for (std::size_t i = 0; i < n; ++i) {
    view_.accept(frames_[i]);
    send(frames_[i]);
  }
  if (lockstep_ && can::pack_run_control(profile_, can::RunCommand::kTickDone, j, tx_, tick_done_, run_token_)) {
    send(tick_done_);
    tick_done_sent_ = true;
  }
  t_answer_ns_ = monotonic_ns();
  rtt_pending_ = lockstep_;
  to_lcm(view_.sample(), m_sample_);
  log_.write(kChannelSample, m_sample_, wall_time_us());
  cmd_asm_.begin_tick(j);
  answered_ = j;
  ++stats_.syncs;
}

void CanArmNodes::apply_and_step(PlantState& state, std::int64_t k) {
  if (k != answered_) {  // a tick without SYNC (real time: the flight computer slipped): truth still logged
    to_truth_message(plant_, state, k, static_cast<double>(k) / rate_hz_, m_truth_);
    log_.write(kChannelTruth, m_truth_, wall_time_us());
  }
  // Heartbeat consumer (CANopen): a flight computer silent for the timeout is lost, and the
  // actuators apply the safe state until its heartbeat is back, whatever commands still arrive.
  const bool fc_lost = k - fc_heard_tick_ > heartbeat_timeout_ticks_;
  if (fc_lost && !fc_lost_) ++stats_.fc_heartbeat_losses;
  fc_lost_ = fc_lost;
  bool complete = k == answered_ && cmd_asm_.complete();
  if (complete && !command_finite(cmd_asm_.command())) {
    ++stats_.non_finite_commands;  // valid frames, values no actuator may apply: as if missing
    complete = false;
  }
  if (complete) ++stats_.commands_complete;
  if (complete && !fc_lost && cmd_asm_.command().mode == ActuatorMode::kSafe) ++stats_.fc_safe_ticks;
  const ActuatorCommand applied = hold_.apply(k, complete ? &cmd_asm_.command() : nullptr, k, fc_lost);
  if (hold_.changed()) log_mode_event(log_, k, hold_);
  to_lcm(applied, m_cmd_);
  log_.write(kChannelCommand, m_cmd_, wall_time_us());
  plant_.step(state, to_plant_input(applied), k);
  ++plant_tick_;
  ++stats_.ticks;
}

int CanArmNodes::run(PlantState& state, std::int64_t n_ticks, double timeout_s, const volatile std::sig_atomic_t& stop,
                     void (*idle)(void*), void* user, ProgressReport& progress, std::string& msg) {
  reserve_round_trips(stats_.rtt_us, static_cast<std::size_t>(n_ticks) + 1);
  const std::int64_t timeout_ns = static_cast<std::int64_t>(timeout_s * 1e9);
  std::int64_t last_sync_ns = monotonic_ns();
  can::CanFrame f;
  for (;;) {
    if (stop) {
      send_stop(answered_ < 0 ? 0 : answered_);
      msg = "interrupted at tick " + std::to_string(plant_tick_);
      return kExitInterrupted;
    }
    const std::int64_t waited = monotonic_ns() - last_sync_ns;
    if (waited > timeout_ns) {
      msg = "no SYNC from the flight computer for " + std::to_string(timeout_s) + " s after tick " +
            std::to_string(answered_) + ": flight computer lost";
      return kExitPeerLost;
    }
    // Bounded waits, so that a signal is seen within 100 ms.
    const can::RecvStatus r = wire_.recv(f, std::min<std::int64_t>((timeout_ns - waited) / 1000 + 1, 100000));
    if (r == can::RecvStatus::kError) {
      msg = std::string("CAN bus error: ") + wire_.last_error();
      return kExitTransport;
    }
    if (r != can::RecvStatus::kFrame) continue;
    bool got_sync = false;
    std::int64_t j = 0;
    handle(f, got_sync, j);
    if (fc_restarted_) {  // [safety] on_peer_restart = "stop" (docs/sil.md, "Restart")
      send_stop(answered_);
      msg = "the flight computer restarted (its pre-operational heartbeat after tick " + std::to_string(answered_) +
            "): stopping ([safety] on_peer_restart = \"stop\")";
      return kExitPeerLost;
    }
    if (!got_sync) continue;  // handle_sync took only the next tick's SYNC
    const std::int64_t now = monotonic_ns();
    if (answered_ >= 0) stats_.sync_interval_us.add(static_cast<double>(now - last_sync_ns) * 1e-3);
    last_sync_ns = now;
    if (answered_ < 0) {
      // The flight computer's counters restart with the run (its announcements before it
      // are as many as wall time made them).
      rx_other_.receiver(can::heartbeat_id(can::Node::kFc))->reset();
      rx_other_.receiver(kSyncId)->reset();
      wire_.set_armed(true);
    }
    // Advance to t_j: the command of each tick held over its tick. The ticks skipped are those
    // of the run (a flight computer that slipped past the end skipped no tick after it).
    if (answered_ >= 0) stats_.skipped_sync_ticks += std::min(j, n_ticks) - answered_ - 1;
    while (plant_tick_ < j && plant_tick_ < n_ticks) {
      apply_and_step(state, plant_tick_);
      if (!state.q.allFinite()) {
        send_stop(plant_tick_);
        msg = "plant state became non-finite at tick " + std::to_string(plant_tick_);
        return kExitPlantDiverged;
      }
    }
    progress.ticks_done(plant_tick_);
    if (plant_tick_ >= n_ticks) {
      send_stop(n_ticks);
      return 0;
    }
    if (fc_rejoining_) complete_rejoin(j);  // after the steps: the old flight computer's last command applied
    // A stall before the answer of SYNC j: the flight computer waits (lockstep) or holds;
    // the wait for the next SYNC starts when we are back.
    if (faults_ != nullptr && faults_->at_tick(j) > 0) last_sync_ns = monotonic_ns();
    answer(state, j);
    if (idle != nullptr) idle(user);
    if (j % 100 == 0 && !log_.flush()) {  // a killed run leaves a readable log
      send_stop(plant_tick_);
      msg = log_.error();
      return kExitIo;
    }
  }
}

}  // namespace flexarm
