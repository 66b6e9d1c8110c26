#include "lcm_plant_node.hpp"

#include <cmath>

#include <flexarm/run_control_t.hpp>

#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "mode_event_log.hpp"
#include "platform/clock.hpp"
#include "platform/exit_codes.hpp"
#include "round_trip.hpp"
#include "truth_message.hpp"

namespace flexarm {

LcmPlantNode::LcmPlantNode(const Plant& plant, SensorModel& sensors, double rate_hz, bool lockstep,
                           std::int64_t hold_ticks, LcmBus& bus, EventLogWriter& log, const RunIdentity& id,
                           bool resync, const MessageFaultConfig& faults)
    : plant_(plant),
      sensors_(sensors),
      rate_hz_(rate_hz),
      period_ns_(static_cast<std::int64_t>(1e9 / rate_hz + 0.5)),
      lockstep_(lockstep),
      bus_(bus),
      log_(log),
      hold_(hold_ticks, rate_hz),
      peer_(id),
      resync_(resync),
      samples_(bus, kChannelSample, faults, /*stream=*/1),
      faults_active_(faults.any()),
      retransmit_(lockstep && !faults.any()) {
  stamp(m_sample_, id);
}

bool LcmPlantNode::boot(std::string& err) {
  return bus_.subscribe(kChannelCommand, &LcmPlantNode::on_command, this, LcmBus::kControlQueue, err) &&
         bus_.subscribe(kChannelRunControl, &LcmPlantNode::on_control, this, LcmBus::kControlQueue, err);
}

void LcmPlantNode::on_command(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* node = static_cast<LcmPlantNode*>(self);
  ++node->stats_.commands_received;
  const bool crc_ok = message_crc_ok(data, static_cast<int>(size));
  if (!crc_ok) ++node->stats_.crc_failures;
  if (!crc_ok || node->m_cmd_.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    // The run's own garbage (corrupted) stays where it came; another sender's bytes (a flood)
    // are kept off the run's channels, like a foreign message.
    const bool ours = carries_run_id(data, size, node->peer_.self().run_id);
    node->log_.write_raw(ours ? ch : kChannelForeign, data, size, wall_time_us());
    ++node->stats_.commands_rejected;
    return;
  }
  const PeerIdentity::Verdict who = node->peer_.check(node->m_cmd_.run_id, node->m_cmd_.epoch);
  if (node->retransmit_ && who == PeerIdentity::Verdict::kPeer && node->m_cmd_.tick >= 0 &&
      node->m_cmd_.tick <= node->latest_tick_) {
    // The firmware's answer to a retransmitted sample whose first answer came after all: a copy,
    // neither a second command nor the run's data (the log holds each command once).
    --node->stats_.commands_received;
    ++node->stats_.duplicate_commands;
    return;
  }
  // Another run's message is kept as evidence, off the run's channels (its metrics, digest).
  const bool foreign = who == PeerIdentity::Verdict::kForeign || who == PeerIdentity::Verdict::kOwn;
  node->log_.write_raw(foreign ? kChannelForeign : ch, data, size, wall_time_us());
  switch (who) {
    case PeerIdentity::Verdict::kPeer: break;
    case PeerIdentity::Verdict::kRestarted:
      ++node->stats_.peer_restarts;  // a new firmware: its commands are taken as they come (resync)
      if (!node->resync_) node->restarted_ = true;
      break;
    case PeerIdentity::Verdict::kSuspect:
      ++node->stats_.suspect_messages;  // an unknown epoch without a boot heartbeat: corrupted
      ++node->stats_.commands_rejected;
      return;
    case PeerIdentity::Verdict::kForeign:
    case PeerIdentity::Verdict::kOwn:
      ++node->stats_.foreign_messages;
      ++node->stats_.commands_rejected;
      return;
  }
  ActuatorCommand c;
  from_lcm(node->m_cmd_, c);
  // Garbage, a duplicate or reordered one, or one of a tick not yet sampled (from the future).
  const bool on_time = std::fabs(c.t_s - static_cast<double>(c.tick) / node->rate_hz_) <= 1e-6 / node->rate_hz_;
  if (!command_finite(c) || c.tick <= node->latest_tick_ || c.tick > node->published_tick_ || !on_time) {
    ++node->stats_.commands_rejected;
    return;
  }
  node->latest_ = c;
  node->latest_tick_ = c.tick;
}

bool LcmPlantNode::publish_sample(const PlantState& state, std::int64_t k, std::int64_t& t_pub_ns) {
  const double t = static_cast<double>(k) / rate_hz_;
  to_truth_message(plant_, state, k, t, m_truth_);
  log_.write(kChannelTruth, m_truth_, wall_time_us());  // truth goes to the log only
  sensors_.measure(plant_, state, k, t, sample_);
  to_lcm(sample_, m_sample_);
  t_pub_ns = monotonic_ns();
  const int n = bus_.encode(m_sample_);
  if (n <= 0) return false;
  write_message_crc(bus_.encoded(), n);
  published_tick_ = k;
  last_send_ns_ = t_pub_ns;
  // What goes on the wire goes to the log (after the message faults: as the firmware sees it).
  const FaultInjectingSender::Sent sent = samples_.send(bus_.last_encoded(), n, [&](const std::uint8_t* p, int size) {
    log_.write_raw(kChannelSample, p, static_cast<std::uint32_t>(size), wall_time_us());
  });
  if (!sent.ok) return false;
  ++stats_.samples_sent;
  // Under message faults every lockstep tick ends with a marker, after every copy of its sample:
  // the firmware's tick ends with or without the data, and the log's order is the wire's.
  if (lockstep_ && samples_.active()) send_control(run_control_t::CMD_TICK, k);
  return true;
}

bool LcmPlantNode::resend_sample() {
  const int n = bus_.encode(m_sample_);  // still the sample of published_tick_
  if (n <= 0) return false;
  write_message_crc(bus_.encoded(), n);
  const FaultInjectingSender::Sent sent = samples_.send(bus_.last_encoded(), n, [&](const std::uint8_t* p, int size) {
    log_.write_raw(kChannelSample, p, static_cast<std::uint32_t>(size), wall_time_us());
  });
  if (sent.ok) ++stats_.samples_resent;
  return sent.ok;
}

bool LcmPlantNode::retransmit_sample() {
  last_send_ns_ = monotonic_ns();
  const int n = bus_.encode(m_sample_);  // still the sample of published_tick_
  if (n <= 0) return false;
  write_message_crc(bus_.encoded(), n);
  if (!bus_.publish_raw(kChannelSample, bus_.encoded(), n)) return false;
  ++stats_.samples_retransmitted;
  return true;
}

void LcmPlantNode::resend_marker(std::int64_t tick) {
  last_send_ns_ = monotonic_ns();
  send_control(run_control_t::CMD_TICK, tick);
  ++stats_.markers_resent;
}

void LcmPlantNode::send_control(std::int32_t command, std::int64_t tick) {
  run_control_t m{};
  stamp(m, peer_.self());
  m.seq = ++control_seq_;
  m.command = command;
  m.tick = tick;
  bus_.publish(kChannelRunControl, m);
}

void LcmPlantNode::on_control(const char*, const std::uint8_t* data, std::uint32_t size, void* self) {
  auto* node = static_cast<LcmPlantNode*>(self);
  run_control_t m{};
  if (m.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    ++node->stats_.control_rejected;  // not a run_control_t (a flood of garbage)
    return;
  }
  // A boot heartbeat announces a (re)started firmware; TICK_DONE ends a tick whose command was lost.
  const PeerIdentity::Verdict v =
      node->peer_.check(m.run_id, m.epoch, m.command == run_control_t::CMD_HEARTBEAT);
  if (v == PeerIdentity::Verdict::kRestarted) {
    ++node->stats_.peer_restarts;
    if (!node->resync_) node->restarted_ = true;
    node->resend_ = node->resync_;  // lockstep: the new firmware waits for a sample, we for its command
  }
  if (v == PeerIdentity::Verdict::kForeign) ++node->stats_.control_foreign;
  if (v != PeerIdentity::Verdict::kPeer) return;
  if (m.command == run_control_t::CMD_TICK_DONE && m.tick > node->tick_done_) node->tick_done_ = m.tick;
  if (m.command == run_control_t::CMD_HEARTBEAT && node->lockstep_) node->firmware_quiet_ = true;
}

int LcmPlantNode::command_for(std::int64_t k, std::int64_t t_start, double timeout_s,
                              const volatile std::sig_atomic_t& stop, ActuatorCommand& out, std::string& msg) {
  const std::int64_t timeout_ns = static_cast<std::int64_t>(timeout_s * 1e9);
  if (lockstep_) {
    // Command k holds over [t_k, t_k+1). Under message faults the firmware's TICK_DONE ends the
    // tick (with or without the command), after every copy it sent: what is logged is the wire's.
    while (faults_active_ ? tick_done_ < k : latest_tick_ < k) {
      const std::int64_t waited = monotonic_ns() - last_cmd_ns_;
      if (stop) return (msg = "interrupted while waiting for the command of tick " + std::to_string(k)), kExitInterrupted;
      if (restarted_) return 0;  // run() names the restart ([safety] on_peer_restart = "stop")
      if (resend_) {  // a restarted firmware (resync): it starts from this tick's sample, sent again
        resend_ = false;
        if (!resend_sample()) return (msg = "publish failed"), kExitTransport;
      }
      if (firmware_quiet_) {  // it waits for a sample while we wait for its command: one was lost
        firmware_quiet_ = false;
        if (monotonic_ns() - last_send_ns_ >= kRetransmitAfterNs) {
          if (retransmit_ && !retransmit_sample()) return (msg = "publish failed"), kExitTransport;
          // Under message faults a sample's fate is the run's: only the tick's end is sent again,
          // after every copy of the sample like the first marker (wire order: nothing ends early).
          if (!retransmit_) resend_marker(k);
        }
      }
      if (waited > timeout_ns) {
        msg = "no command for tick " + std::to_string(k) + " within " + std::to_string(timeout_s) + " s: firmware lost";
        return kExitPeerLost;
      }
      if (bus_.wait_and_handle((timeout_ns - waited) / 1000 + 1) < 0) return (msg = "LCM transport error"), kExitTransport;
    }
    last_cmd_ns_ = monotonic_ns();
    out = hold_.apply(k, latest_tick_ >= 0 ? &latest_ : nullptr, latest_tick_, false);
  } else {
    sleep_until_ns(t_start + k * period_ns_ + period_ns_ - period_ns_ / 10, &stop);  // commands arrive within the tick
    if (bus_.drain() < 0) return (msg = "LCM transport error"), kExitTransport;
    const std::int64_t age = latest_tick_ < 0 ? k + 1 : k - latest_tick_;
    if (age > 0) ++stats_.stale_ticks;
    if (age > stats_.max_command_age_ticks) stats_.max_command_age_ticks = age;
    // The actuators' hold: the newest command while at most hold_ticks old, then the safe state.
    out = hold_.apply(k, latest_tick_ >= 0 ? &latest_ : nullptr, latest_tick_, false);
    if (age * period_ns_ > timeout_ns) {
      msg = "no command for " + std::to_string(timeout_s) + " s: firmware lost";
      return kExitPeerLost;
    }
  }
  if (hold_.changed()) log_mode_event(log_, k, hold_);
  return 0;
}

int LcmPlantNode::run(PlantState& state, std::int64_t n_ticks, double timeout_s,
                      const volatile std::sig_atomic_t& stop, ProgressReport& progress, std::string& msg) {
  reserve_round_trips(stats_.rtt_us, static_cast<std::size_t>(n_ticks));
  std::int64_t t_start = monotonic_ns() + period_ns_;
  last_cmd_ns_ = monotonic_ns();
  for (std::int64_t k = 0; k < n_ticks; ++k) {
    if (faults_ != nullptr) {
      if (const std::int64_t stopped = faults_->at_tick(k)) {  // a stall: the simulated world stopped with us,
        const std::int64_t shift = (stopped / period_ns_ + 1) * period_ns_;  // resumed on its old tick grid
        t_start += shift;                                                   // (the firmware's phase kept)
        last_cmd_ns_ += shift;
      }
    }
    if (stop) return (msg = "interrupted at tick " + std::to_string(k)), kExitInterrupted;
    if (!lockstep_) sleep_until_ns(t_start + k * period_ns_, &stop);
    std::int64_t t_pub = 0;
    if (!publish_sample(state, k, t_pub)) return (msg = "publish failed"), kExitTransport;
    ActuatorCommand applied;
    if (const int code = command_for(k, t_start, timeout_s, stop, applied, msg)) return code;
    resend_ = false;  // real time: the next tick's sample is the new firmware's first
    if (restarted_)
      return (msg = "the firmware restarted (a new boot epoch) at tick " + std::to_string(k) +
                    ": stopping ([safety] on_peer_restart = \"stop\")"),
             kExitPeerLost;
    if (lockstep_) keep_round_trip(stats_.rtt_us, static_cast<double>(last_cmd_ns_ - t_pub) * 1e-3);
    plant_.step(state, to_plant_input(applied), k);
    if (!state.q.allFinite())
      return (msg = "plant state became non-finite at tick " + std::to_string(k)), kExitPlantDiverged;
    if (k % 100 == 0 && !log_.flush()) return (msg = log_.error()), kExitIo;  // a killed run leaves a readable log
    progress.ticks_done(k + 1);
  }
  return 0;
}

void LcmPlantNode::send_stop(std::int64_t tick) {
  send_control(run_control_t::CMD_STOP, tick);
}

}  // namespace flexarm
