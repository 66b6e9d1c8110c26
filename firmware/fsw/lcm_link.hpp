#pragma once
// The control transport over LCM (docs/sil.md): the plant publishes sample k on
// FLEXARM_SAMPLE, the flight software answers with command k on FLEXARM_COMMAND; the plant's
// RUN_CONTROL STOP ends the run. Every sample is validated as it arrives, so a bad one can
// neither displace a good one nor go uncounted; the newest valid sample waits for the next
// cycle. A sample is one message: it is complete and of its own tick, never held.
// While no sample comes (a plant stalled, killed or restarting), the link publishes a heartbeat
// on RUN_CONTROL every 20 ms, as at boot: a restarted plant starts its run when it hears the
// firmware (docs/sil.md, "Restart"); its first sample, of tick 0 with a new epoch, is the restart.
// In lockstep that heartbeat is also the plant's cue that a datagram was lost (UDP drops under
// load); the protocol that recovers it (retransmission, or markers under message faults) is
// LcmLockstep's (lcm_lockstep.hpp): this link does its I/O. The commands go out through a
// MessageSender: the bus itself, or the fault injector of [faults] decorating it
// (drivers/lcm/message_sender.hpp).
// After boot() nothing allocates.

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include <string>

#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_sender.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "config/transport_config.hpp"
#include "fsw/control_link.hpp"
#include "fsw/lcm_lockstep.hpp"

namespace flexarm {

struct LcmLinkStats {
  std::int64_t samples_received = 0;
  std::int64_t rejected_samples = 0;    // malformed, stale (duplicate, reordered), bad time, future
  std::int64_t future_samples = 0;      // of them: a tick further ahead than the peer timeout allows
  std::int64_t foreign_messages = 0;    // samples or run control of another run (ignored)
  std::int64_t peer_restarts = 0;       // the plant came back with a new boot epoch
  std::int64_t suspect_messages = 0;    // an unknown epoch without a restart's announcement (ignored)
  std::int64_t crc_failures = 0;        // failed the E2E CRC (message_crc.hpp): corrupted
  std::int64_t control_rejected = 0;    // RUN_CONTROL messages that do not decode (ignored)
  std::int64_t late_samples = 0;        // lockstep: arrived after their tick ran without them
  std::int64_t ticks_without_sample = 0;  // lockstep: ended by the plant's TICK marker (sample lost)
  std::int64_t lost_samples = 0;        // gaps in the accepted ticks
  std::int64_t superseded_samples = 0;  // accepted, then replaced by a newer one before a cycle used it
  std::int64_t commands_sent = 0;
  std::int64_t publish_failures = 0;
  std::int64_t quiet_heartbeats = 0;    // heartbeats sent while no sample came (after boot)
  std::int64_t duplicate_samples = 0;   // lockstep: copies of the last sample (a retransmission; not received)
  std::int64_t commands_resent = 0;     // lockstep: the last command again, for a copy of its sample
  std::int64_t tick_done_resent = 0;    // lockstep, message faults: TICK_DONE again, for a copy of its marker
  std::int64_t last_tick = -1;          // last accepted sample

  // Each counter with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("samples_received", samples_received);
    f("rejected_samples", rejected_samples);
    f("future_samples", future_samples);
    f("foreign_messages", foreign_messages);
    f("peer_restarts", peer_restarts);
    f("suspect_messages", suspect_messages);
    f("crc_failures", crc_failures);
    f("control_rejected", control_rejected);
    f("late_samples", late_samples);
    f("ticks_without_sample", ticks_without_sample);
    f("lost_samples", lost_samples);
    f("superseded_samples", superseded_samples);
    f("commands_sent", commands_sent);
    f("publish_failures", publish_failures);
    f("quiet_heartbeats", quiet_heartbeats);
    f("duplicate_samples", duplicate_samples);
    f("commands_resent", commands_resent);
    f("tick_done_resent", tick_done_resent);
    f("last_tick", last_tick);
  }
};

class LcmLink final : public ControlLink {
 public:
  // peer_timeout_s: the plant cannot run further ahead unheard (ticks beyond are refused).
  // id: this process's identity (run_identity.hpp). lockstep: the run's clock.
  // commands: where the commands go (a faulted sender: the markers protocol in lockstep); by
  // default straight to the bus.
  LcmLink(LcmBus& bus, double rate_hz, double peer_timeout_s = kDefaultPeerTimeoutS, const RunIdentity& id = RunIdentity{},
          bool lockstep = true, MessageSender* commands = nullptr)
      : bus_(bus),
        rate_hz_(rate_hz),
        max_gap_(static_cast<std::int64_t>(peer_timeout_s * rate_hz) + 1),
        peer_(id),
        to_bus_(bus, kChannelCommand),
        commands_(commands != nullptr ? *commands : to_bus_),
        lockstep_(lockstep, commands_.faulted()) {}
  bool boot(std::string& err);  // subscribes; may allocate
  // Publishes heartbeats until the first sample arrives (or timeout_s passes).
  bool wait_for_plant(double timeout_s);
  bool stop_requested() const { return stop_; }
  const LcmLinkStats& stats() const { return stats_; }

  void begin_tick(std::int64_t, bool) override {}
  // Lockstep: waits for a new sample until until_ns. Real time: takes what has arrived.
  Collected collect(std::int64_t k, std::int64_t until_ns, bool lockstep) override;
  const SensorSample& sample() const { return current_; }
  void send(const ActuatorCommand& c) override;
  LinkCounts counts(std::int64_t) const override {
    return LinkCounts{stats_.rejected_samples, stats_.lost_samples, stats_.samples_received, stats_.commands_sent};
  }

  // The receive handlers LCM calls with each message's bytes (subscribed by boot()); public so
  // that the fuzz harnesses (tests/fuzz) feed them bytes exactly as LCM would.
  static void on_sample(const char*, const std::uint8_t* data, std::uint32_t size, void* self);
  static void on_control(const char*, const std::uint8_t* data, std::uint32_t size, void* self);

 private:
  // The age of the held sample at tick k: one message, so all of it is its tick's.
  DataAge age_at(std::int64_t k) const { return DataAge{current_.tick == k, current_.tick, false}; }
  void accept(const SensorSample& in);
  // A heartbeat when no sample was accepted for kHeartbeatPeriodNs (at most one per period).
  void heartbeat_if_quiet();
  // The last command's message again, as sent (retransmission: its sample came twice).
  void resend_command();
  void send_tick_done(std::int64_t tick);
  void forget_peer();
  static constexpr std::int64_t kHeartbeatPeriodNs = 20000000;  // 50 Hz, as at boot

  LcmBus& bus_;
  double rate_hz_;
  std::int64_t max_gap_;
  PeerIdentity peer_;
  LcmLinkStats stats_;
  sensor_sample_t m_sample_{};  // decode buffer of the receive handler
  actuator_cmd_t m_cmd_{};      // encode buffer of send()
  SensorSample incoming_;
  SensorSample current_;       // the newest accepted sample
  bool current_new_ = false;
  bool stop_ = false;
  bool restarted_ = false;  // the peer's new epoch, until a collect reports it
  ChannelSender to_bus_;
  MessageSender& commands_;
  LcmLockstep lockstep_;
  std::int64_t control_seq_ = 0;
  std::int64_t last_sample_ns_ = 0;     // when a sample was last accepted (monotonic)
  std::int64_t last_heartbeat_ns_ = 0;  // when the last quiet heartbeat went out
};

}  // namespace flexarm
