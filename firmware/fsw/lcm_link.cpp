#include "fsw/lcm_link.hpp"

#include <flexarm/run_control_t.hpp>

#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "fsw/sample_validation.hpp"
#include "platform/clock.hpp"
#include "platform/signals.hpp"

namespace flexarm {

bool LcmLink::boot(std::string& err) {
  return bus_.subscribe(kChannelSample, &LcmLink::on_sample, this, LcmBus::kControlQueue, err) &&
         bus_.subscribe(kChannelRunControl, &LcmLink::on_control, this, LcmBus::kControlQueue, err);
}

void LcmLink::on_sample(const char*, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* link = static_cast<LcmLink*>(self);
  ++link->stats_.samples_received;
  if (!message_crc_ok(data, static_cast<int>(size))) {
    ++link->stats_.crc_failures;  // corrupted (or not a sample at all)
    ++link->stats_.rejected_samples;
    return;
  }
  if (link->m_sample_.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    ++link->stats_.rejected_samples;  // wrong type, truncated or corrupted
    return;
  }
  switch (link->peer_.check(link->m_sample_.run_id, link->m_sample_.epoch, link->m_sample_.tick == 0)) {
    case PeerIdentity::Verdict::kPeer: break;
    case PeerIdentity::Verdict::kSuspect:
      ++link->stats_.suspect_messages;  // an unknown epoch that announces nothing: corrupted
      ++link->stats_.rejected_samples;
      return;
    case PeerIdentity::Verdict::kRestarted:
      ++link->stats_.peer_restarts;  // a new plant: its ticks start again, from this sample
      link->forget_peer();
      break;
    case PeerIdentity::Verdict::kForeign:
    case PeerIdentity::Verdict::kOwn:
      ++link->stats_.foreign_messages;
      ++link->stats_.rejected_samples;
      return;
  }
  from_lcm(link->m_sample_, link->incoming_);
  link->accept(link->incoming_);
}

void LcmLink::on_control(const char*, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* link = static_cast<LcmLink*>(self);
  run_control_t m{};
  if (m.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    ++link->stats_.control_rejected;  // not a run_control_t (a flood of garbage)
    return;
  }
  const PeerIdentity::Verdict v = link->peer_.check(m.run_id, m.epoch);
  if (v == PeerIdentity::Verdict::kOwn) return;  // our heartbeat, looped back
  if (v == PeerIdentity::Verdict::kForeign || v == PeerIdentity::Verdict::kSuspect) {
    ++(v == PeerIdentity::Verdict::kForeign ? link->stats_.foreign_messages : link->stats_.suspect_messages);
    return;  // another run's (or a corrupted) STOP is never obeyed
  }
  if (m.command == run_control_t::CMD_STOP && m.seq >= 0) link->stop_ = true;
  if (m.command == run_control_t::CMD_TICK) link->lockstep_.marker(m.tick, link->stats_.last_tick + link->max_gap_);
}

void LcmLink::forget_peer() {
  restarted_ = true;
  stats_.last_tick = -1;
  current_new_ = false;
  lockstep_.forget_peer();
}

void LcmLink::accept(const SensorSample& in) {
  switch (lockstep_.arrival(in.tick, stats_.last_tick, current_new_)) {
    case LcmLockstep::Arrival::kNew: break;
    case LcmLockstep::Arrival::kCopy:  // the plant sent it again: not a second sample
      --stats_.samples_received;
      ++stats_.duplicate_samples;
      return;
    case LcmLockstep::Arrival::kLate:  // its tick already ran without it (a delayed sample)
      ++stats_.late_samples;
      stats_.last_tick = in.tick;
      return;
  }
  const SampleVerdict v = check_sequence(in, stats_.last_tick, rate_hz_, max_gap_);
  if (v != SampleVerdict::kAccept) {
    ++stats_.rejected_samples;  // stale (duplicate, reordered), bad time stamp or from the future
    if (v == SampleVerdict::kFuture) ++stats_.future_samples;
    return;
  }
  if (stats_.last_tick >= 0 && in.tick > stats_.last_tick + 1) stats_.lost_samples += in.tick - stats_.last_tick - 1;
  if (current_new_) ++stats_.superseded_samples;  // a newer sample came before the cycle ran
  current_ = in;
  current_new_ = true;
  stats_.last_tick = in.tick;
  last_sample_ns_ = monotonic_ns();
}

void LcmLink::heartbeat_if_quiet() {
  const std::int64_t now = monotonic_ns();
  if (now - last_sample_ns_ < kHeartbeatPeriodNs || now - last_heartbeat_ns_ < kHeartbeatPeriodNs) return;
  last_heartbeat_ns_ = now;
  run_control_t hb{};
  stamp(hb, peer_.self());
  hb.seq = ++control_seq_;
  hb.command = run_control_t::CMD_HEARTBEAT;
  hb.tick = stats_.last_tick;
  if (bus_.publish(kChannelRunControl, hb))
    ++stats_.quiet_heartbeats;
  else
    ++stats_.publish_failures;
}

bool LcmLink::wait_for_plant(double timeout_s) {
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  run_control_t hb{};
  stamp(hb, peer_.self());
  hb.seq = 0;
  hb.command = run_control_t::CMD_HEARTBEAT;
  hb.tick = -1;
  while (monotonic_ns() < deadline) {
    if (!bus_.publish(kChannelRunControl, hb)) ++stats_.publish_failures;
    ++hb.seq;
    // Wait out the period: our own heartbeat comes back on the bus and must not speed us up.
    const std::int64_t next = monotonic_ns() + kHeartbeatPeriodNs;
    for (std::int64_t now = monotonic_ns(); now < next; now = monotonic_ns()) {
      if (bus_.wait_and_handle((next - now) / 1000 + 1) < 0) return false;
      if (current_new_ || stop_) return true;
      if (stop_signalled()) return false;
    }
  }
  return false;
}

ControlLink::Collected LcmLink::collect(std::int64_t, std::int64_t until_ns, bool lockstep) {
  if (!lockstep) {
    // Real time: the cycle's sample handling (the drain) counts in its execution time.
    const std::int64_t entry = monotonic_ns();
    if (bus_.drain() < 0) return Collected{Status::kError, entry, false};
    if (stop_) return Collected{Status::kStop, entry, false};
    if (!current_new_) {
      heartbeat_if_quiet();
      return Collected{Status::kNoData, entry, false};
    }
    current_new_ = false;
    Collected c = data(entry, true, current_.tick, true, current_, age_at(current_.tick));
    c.input.peer_restarted = restarted_;
    restarted_ = false;
    return c;
  }
  // Lockstep: a sample that arrived with the STOP is still computed (the plant waits for it).
  // Ticks follow the samples; a TICK marker ends a tick whose sample was lost (message faults).
  for (;;) {
    if (lockstep_.take_resend()) resend_command();
    std::int64_t done = -1;
    if (lockstep_.take_done_resend(done)) {
      send_tick_done(done);
      ++stats_.tick_done_resent;
    }
    if (current_new_) {
      current_new_ = false;
      lockstep_.ran(current_.tick);
      Collected c = data(monotonic_ns(), true, current_.tick, true, current_, age_at(current_.tick));
      c.input.peer_restarted = restarted_;
      restarted_ = false;
      return c;
    }
    std::int64_t k = -1;
    if (lockstep_.tick_without_sample(k)) {
      ++stats_.ticks_without_sample;
      return data(monotonic_ns(), true, k, false, current_, age_at(k));  // the cycle holds the last good one
    }
    if (stop_) return Collected{Status::kStop, 0, false};
    if (stop_signalled()) return Collected{Status::kNoData, 0, false};  // the executive sees the signal
    heartbeat_if_quiet();
    const std::int64_t left_ns = until_ns - monotonic_ns();
    if (left_ns <= 0) return Collected{Status::kNoData, 0, false};
    const std::int64_t wait_ns = left_ns < kHeartbeatPeriodNs ? left_ns : kHeartbeatPeriodNs;
    if (bus_.wait_and_handle(wait_ns / 1000 + 1) < 0) return Collected{Status::kError, 0, false};
  }
}

void LcmLink::send(const ActuatorCommand& c) {
  to_lcm(c, m_cmd_);
  stamp(m_cmd_, peer_.self());
  const int n = bus_.encode(m_cmd_);
  if (n > 0) write_message_crc(bus_.encoded(), n);
  if (commands_.send(bus_.last_encoded(), n))
    ++stats_.commands_sent;
  else
    ++stats_.publish_failures;
  if (lockstep_.sent(c.tick)) send_tick_done(c.tick);  // markers: TICK_DONE ends the tick, after every copy
}

void LcmLink::send_tick_done(std::int64_t tick) {
  run_control_t done{};
  stamp(done, peer_.self());
  done.seq = ++control_seq_;
  done.command = run_control_t::CMD_TICK_DONE;
  done.tick = tick;
  if (!bus_.publish(kChannelRunControl, done)) ++stats_.publish_failures;
}

void LcmLink::resend_command() {
  const int n = bus_.encode(m_cmd_);  // still the command of sent_tick_, stamped and sealed alike
  if (n > 0) write_message_crc(bus_.encoded(), n);
  if (n > 0 && bus_.publish_raw(kChannelCommand, bus_.encoded(), n))
    ++stats_.commands_resent;
  else
    ++stats_.publish_failures;
}

}  // namespace flexarm
