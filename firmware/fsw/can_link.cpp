#include "fsw/can_link.hpp"

#include <cstring>

#include "platform/clock.hpp"
#include "platform/signals.hpp"

namespace flexarm {
namespace {

int node_index(can::Node n) { return static_cast<int>(n) - static_cast<int>(can::Node::kJd1); }

}  // namespace

CanLink::CanLink(can::CanBus& bus, can::Profile p, double rate_hz)
    : bus_(bus), profile_(p), tx_(p), rx_other_(p), asm_(p, rate_hz) {
  const can::ProfileSpec& spec = can::profile_spec(p);
  if (const can::FrameSpec* hb = can::find_frame(spec, can::heartbeat_id(can::Node::kFc))) {
    hb_period_ = hb->period_ticks;
    hb_slot_ = hb->slot_ticks;
  }
}

void CanLink::boot() {
  bus_.ignore_id(can::heartbeat_id(can::Node::kFc));
  for (std::size_t i = 0; i < can::command_frame_count(profile_); ++i) bus_.ignore_id(can::command_frame_id(profile_, i));
}

bool CanLink::own_sync(const can::CanFrame& f) const {
  std::int64_t tick = 0;
  if (!can::unpack_sync(profile_, f, tick) || tick < 0) return false;
  const SentSync& s = sync_sent_[tick % kSyncEchoTicks];
  return s.tick == tick && f.len == s.frame.len && f.fd == s.frame.fd && f.brs == s.frame.brs &&
         f.extended == s.frame.extended && std::memcmp(f.data, s.frame.data, f.len) == 0;
}

void CanLink::handle(const can::CanFrame& f, std::int64_t k) {
  if (!f.extended && f.id == can::dbc::kSyncId) {
    // The FC is the bus's only SYNC producer: a SYNC that is not its own echo is someone
    // else's (a forger, a second master, a replay of an older tick), counted and never acted on.
    if (!own_sync(f)) ++stats_.foreign_syncs;
    return;
  }
  if (!f.extended && f.id == can::dbc::kRunControlId) {
    handle_run_control(f, k);
    return;
  }
  if (asm_.accept(f) != can::RxResult::kNotMine) return;
  bool known = false;
  const std::int64_t at = k < 0 ? 0 : k;
  can::E2eVerdict v = rx_other_.check(f, at, &known);
  if (!known) {
    ++stats_.unknown_frames;
    return;
  }
  // The CRC is good, the counter not: a restarted sender counts from the start again. With
  // resync its receive state was just forgotten, and this first frame of its new run is taken.
  if ((v == can::E2eVerdict::kSkipped || v == can::E2eVerdict::kRepeated) && note_restart(f, k) && resync_)
    v = rx_other_.check(f, at);
  if (v != can::E2eVerdict::kOk) {
    ++stats_.e2e_rejected_other;
    return;
  }
  can::Node node;
  can::NmtState st;
  std::uint8_t status;
  if (can::unpack_heartbeat(profile_, f, node, st, status)) {
    const int i = node_index(node);
    if (i >= 0 && i < kArmNodes) {
      ++stats_.heartbeats_received;
      node_heard_[i] = true;
      node_heard_tick_[i] = k < 0 ? 0 : k;
      // During the run (k >= 0) a node that says it is not operational (NMT stopped,
      // pre-operational, a reboot) has no valid data to give: lost until it is operational again.
      node_not_operational_[i] = k >= 0 && st != can::NmtState::kOperational;
      if (node_not_operational_[i]) ++stats_.nmt_not_operational;
    }
    note_restart(f, k);
  }
}

bool CanLink::run_control_plausible(can::RunCommand rc, std::int64_t tick, std::int64_t k, StartRule start) {
  switch (rc) {
    case can::RunCommand::kStart:  // EGSE starts the run at tick 0, once (and again, restarted)
      return start == StartRule::kAnyTick ? tick >= 0 : start == StartRule::kTickZero && tick == 0;
    // Lockstep: TICK_DONE k ends tick k; TICK_DONE k - 1 may come after tick k - 1 ended on its
    // complete sample. Anything else is no tick of this run.
    case can::RunCommand::kTickDone: return k >= 0 && (tick == k || tick == k - 1);
    // The nodes stop after the tick they answered last, which is never beyond the FC's; before
    // the run the FC has no tick to compare with (a running plant stops a restarted FC).
    case can::RunCommand::kStop: return tick >= 0 && (k < 0 || tick <= k + 1);
  }
  return false;
}

// Like a SYNC at the nodes, RUN_CONTROL is judged by its content before its E2E counter is
// taken (E2eReceiver::peek): a frame of another run or an implausible tick leaves the receiver
// as it was, so EGSE's genuine next frame, with the counter a forger copied, is accepted.
void CanLink::handle_run_control(const can::CanFrame& f, std::int64_t k) {
  can::E2eReceiver& rx = *rx_other_.receiver(can::dbc::kRunControlId);
  const std::int64_t at = k < 0 ? 0 : k;
  const can::E2eVerdict intact = rx.peek(f.data, f.len);
  can::RunCommand rc;
  std::int64_t tick = 0;
  std::uint8_t token = 0;
  if (intact == can::E2eVerdict::kWrongLength || intact == can::E2eVerdict::kWrongCrc ||
      !can::unpack_run_control(profile_, f, rc, tick, &token)) {
    rx.check(f.data, f.len, at);  // counted with its verdict
    ++stats_.e2e_rejected_other;
    return;
  }
  if (token != run_token_) {
    ++stats_.foreign_run_control;  // another run's START, STOP or TICK_DONE: never obeyed
    return;
  }
  if (!run_control_plausible(rc, tick, k, start_rule(k))) {
    ++stats_.implausible_run_control;
    return;
  }
  if (rx.check(f.data, f.len, at) != can::E2eVerdict::kOk) {
    ++stats_.e2e_rejected_other;  // a copy (repeated) or after a gap (skipped)
    return;
  }
  if (rc == can::RunCommand::kStop) stop_ = true;
  if (rc == can::RunCommand::kStart && k >= 0) rejoin(tick);  // plausible in the run: a restarted plant's
  if (rc == can::RunCommand::kStart && k < 0 && start_tick_ < 0) start_tick_ = tick;
  if (rc == can::RunCommand::kTickDone && tick > tick_done_) tick_done_ = tick;
}

CanLink::StartRule CanLink::start_rule(std::int64_t k) const {
  if (k < 0) return started_again_ ? StartRule::kAnyTick : StartRule::kTickZero;
  return rejoin_pending_ ? StartRule::kTickZero : StartRule::kNone;
}

bool CanLink::note_restart(const can::CanFrame& f, std::int64_t k) {
  can::Node node;
  can::NmtState st;
  std::uint8_t status;
  if (k < 0 || !can::unpack_heartbeat(profile_, f, node, st, status) || st != can::NmtState::kBootUp) return false;
  const int i = node_index(node);
  if (i < 0 || i >= kArmNodes) return false;
  if (restarted_ || rejoin_pending_) return true;  // this restart is known (another node's boot-up)
  ++stats_.peer_restarts;
  if (!resync_) {
    restarted_ = true;  // stop: reported now
    return true;
  }
  // Resync: the restarted plant's frames count from here (its E2E counters began again), and
  // nothing the old one sent is held. Its START of tick 0 is awaited.
  rejoin_pending_ = true;
  asm_.forget_sender();
  for (int n = 0; n < kArmNodes; ++n)
    rx_other_.receiver(can::heartbeat_id(static_cast<can::Node>(n + static_cast<int>(can::Node::kJd1))))->reset();
  rx_other_.receiver(can::dbc::kRunControlId)->reset();
  return true;
}

void CanLink::rejoin(std::int64_t tick) {
  rejoin_pending_ = false;
  restarted_ = true;
  restart_tick_ = tick;
  tick_done_ = -1;
  // EGSE starts the restarted nodes operational at tick: each is heard from there.
  for (int i = 0; i < kArmNodes; ++i) {
    node_heard_tick_[i] = tick;
    node_not_operational_[i] = false;
    node_lost_[i] = false;
  }
}

bool CanLink::wait_for_start(double timeout_s) {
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
      if (stop_ || stop_signalled()) return false;
      bool all = true;
      for (bool h : node_heard_) all = all && h;
      if (start_tick_ >= 0 && all) {
        for (std::int64_t& t : node_heard_tick_) t = start_tick_;  // heard before the run's first tick
        // The run's frames count from here: how many announcements went out depends on wall
        // time, and the run must not (the emulator re-synchronizes at SYNC 0).
        tx_ = can::E2eTx(profile_);
        return true;
      }
    }
  }
  return false;
}

void CanLink::begin_tick(std::int64_t k, bool safe) {
  can::CanFrame f;
  SentSync& sent = sync_sent_[k % kSyncEchoTicks];
  sent.tick = can::pack_sync(profile_, k, tx_, sent.frame) ? k : -1;
  if (sent.tick < 0 || !bus_.send(sent.frame)) ++stats_.send_failures;
  sync_sent_ns_ = monotonic_ns();
  if (k % hb_period_ == hb_slot_) {
    const std::uint8_t status = safe ? 1 : 0;  // error bit 0: the FC is in the safe state
    if (!can::pack_heartbeat(profile_, can::Node::kFc, can::NmtState::kOperational, status, tx_, f) || !bus_.send(f))
      ++stats_.send_failures;
  }
  ++stats_.syncs_sent;
  asm_.begin_tick(k, /*keep_values=*/true);
}

ControlLink::Collected CanLink::collect(std::int64_t k, std::int64_t until_ns, bool lockstep) {
  const std::uint64_t accepted_before = asm_.counters().accepted;
  can::CanFrame f;
  const SentSync& sent = sync_sent_[k % kSyncEchoTicks];
  const bool retransmit = lockstep && sent.tick == k;
  std::int64_t resend_ns = sync_sent_ns_ + kSyncResendNs;
  while (!asm_.complete() && !(lockstep && tick_done_ >= k) && !stop_) {
    if (stop_signalled()) return Collected{Status::kNoData, 0, false};  // the executive sees the signal
    std::int64_t now = monotonic_ns();
    if (retransmit && now >= resend_ns && !restarted_ && !rejoin_pending_) {
      // Quiet since SYNC k: it or EGSE's TICK_DONE k was lost. SYNC k again, the same bytes: a
      // node that has it takes the copy for a duplicate (and EGSE sends TICK_DONE k again).
      if (bus_.send(sent.frame))
        ++stats_.syncs_resent;
      else
        ++stats_.send_failures;
      now = monotonic_ns();
      resend_ns = now + kSyncResendNs;
    }
    const std::int64_t left_ns = until_ns - now;
    if (left_ns <= 0 || restarted_) {
      // Lockstep: the peer never ended the tick. Real time: the window closed; go with what is
      // held. A restarted plant: now (the executive stops on it, whatever the window).
      const bool heard = asm_.counters().accepted != accepted_before;
      if (lockstep && !restarted_) return Collected{Status::kNoData, until_ns, heard};
      return data_of(k, until_ns, heard);
    }
    const std::int64_t wait_ns = retransmit && resend_ns - now < left_ns ? resend_ns - now : left_ns;
    const can::RecvStatus r = bus_.recv(f, wait_ns / 1000 + 1);
    if (r == can::RecvStatus::kError) return Collected{Status::kError, 0, false};
    if (r == can::RecvStatus::kFrame) handle(f, k);
  }
  const bool heard = asm_.counters().accepted != accepted_before;
  if (stop_) return Collected{Status::kStop, 0, heard};
  return data_of(k, monotonic_ns(), heard);
}

ControlLink::Collected CanLink::data_of(std::int64_t k, std::int64_t ready_ns, bool heard) {
  Collected c{Status::kData, ready_ns, heard};
  if (restart_tick_ < 0) c = data(ready_ns, heard, k, true, asm_.sample(), data_age(k));  // the frames held where missing
  c.input.peer_restarted = restarted_;
  c.restart_tick = restart_tick_;
  restarted_ = false;
  restart_tick_ = -1;
  return c;
}

DataAge CanLink::data_age(std::int64_t k) {
  DataAge age;
  age.complete = asm_.complete();
  if (age.complete) ++stats_.complete_samples;
  asm_.check_fresh(k);  // counts the stale frames per receiver
  age.oldest_tick = k;
  for (std::size_t i = 0; i < asm_.frame_count(); ++i) {
    const std::int64_t t = asm_.data_tick(i);
    if (t < 0) {
      age.oldest_tick = -1;  // a frame that never arrived
      break;
    }
    if (t < age.oldest_tick) age.oldest_tick = t;
  }
  for (int i = 0; i < kArmNodes; ++i) {
    const bool lost =
        !node_heard_[i] || k - node_heard_tick_[i] > heartbeat_timeout_ticks_ || node_not_operational_[i];
    if (lost && !node_lost_[i]) ++stats_.node_losses;
    node_lost_[i] = lost;
    age.peer_lost = age.peer_lost || lost;
  }
  return age;
}

void CanLink::send(const ActuatorCommand& c) {
  const std::size_t n = can::pack_command(profile_, c, tx_, frames_, can::kMaxCommandFrames);
  if (n == 0) ++stats_.send_failures;
  for (std::size_t i = 0; i < n; ++i) {
    if (bus_.send(frames_[i]))
      ++stats_.commands_sent;
    else
      ++stats_.send_failures;
  }
}

LinkCounts CanLink::counts(std::int64_t cycles) const {
  LinkCounts c;
  c.rejected = static_cast<std::int64_t>(asm_.counters().e2e_rejected + asm_.counters().wrong_tick);
  c.lost = cycles + 1 - stats_.complete_samples;
  c.received = stats_.complete_samples;
  c.commands_sent = stats_.commands_sent;
  return c;
}

}  // namespace flexarm
