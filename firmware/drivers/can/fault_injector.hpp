#pragma once
// Reproducible bus faults for testing: FaultInjectingBus wraps a sender's CanBus and drops,
// corrupts (one data bit flipped, so the receiver's E2E CRC fails), delays (held back to the
// sender's next tick) or duplicates the frames it sends, with configured per-frame
// probabilities. It exists to exercise the receivers' E2E detection and the firmware's
// hold / safe-state logic under faults that a run can reproduce exactly. Two windows act on one
// node's frames by tick: an outage (silent) and transmit errors, through the node's CAN fault
// confinement (error_confinement.hpp: its error counter climbs to bus-off, it recovers, again).
//
// The fate of a frame is a pure function of (seed, stream, n), n = 0, 1, 2, ... counting the
// non-exempt frames passed to send() (exempt frames do not advance n, so exempting an id or
// sending an extra event frame such as RUN_CONTROL does not shift the faults of the others; the
// frames an outage or a transmit error or bus-off takes do not advance n either).
// No generator state is carried from frame to frame besides n: the same run reproduces the
// same faults whatever else happens in the process.
//
// Faults apply to the sending side only; recv() and the rest forward to the inner bus.
// send(), release_delayed() and recv() do not allocate, throw, lock, or do I/O other than the
// inner bus's.

#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_frame.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/error_confinement.hpp"

namespace flexarm::can {

struct FaultConfig {
  double drop_rate = 0.0;       // per-frame probabilities in [0, 1]; their sum must be <= 1
  double corrupt_rate = 0.0;    // one data bit flipped (so the receiver's E2E CRC fails)
  double delay_rate = 0.0;      // frame held back and sent at the next release_delayed()
  double duplicate_rate = 0.0;  // frame sent twice
  std::uint64_t seed = 1;
  // A node falls silent: every frame of node outage_node (CANopen id 1..8: its state or
  // command frames, function codes dbc::kPdoFunctionCodes + id, and its heartbeat
  // dbc::kHeartbeatBase + id; 0: none) is dropped
  // in the ticks [outage_start_tick, outage_start_tick + outage_ticks) of the sender's
  // set_tick(). Tests the hold and safe-state logic with an outage of known length.
  std::uint32_t outage_node = 0;
  std::int64_t outage_start_tick = 0;
  std::int64_t outage_ticks = 0;
  // Transmit errors and bus-off (docs/can.md, "Bus-off"): in the ticks [error_start_tick,
  // error_start_tick + error_ticks) of the sender's set_tick(), every frame node error_node
  // (CANopen id 2..8, the frames as for outage_node; 0: none) tries to send is a transmit error
  // (a broken transceiver, a shorted bus segment near it) and does not go out. The node's
  // ErrorConfinement counts them: its TEC climbs to bus-off, it is silent for
  // bus_off_recovery_ticks (bus_off_recovery_ticks() of the profile's nominal bit rate and the
  // tick rate: 2 for the FD profile at 1 kHz), tries again, and so on until the window ends.
  std::uint32_t error_node = 0;
  std::int64_t error_start_tick = 0;
  std::int64_t error_ticks = 0;
  std::int64_t bus_off_recovery_ticks = 2;
  bool any() const;             // some rate > 0, an outage or an error window
};

// Returns false and a message naming the offending key (e.g. "drop_rate must be in [0, 1]",
// "the rates sum to 1.2 > 1") if cfg is invalid (NaN rates included). May allocate: boot time only.
bool validate(const FaultConfig& cfg, std::string& error);

// What happened to a frame passed to send(). Every send() is counted in exactly one of
// FaultCounters' fields, so their sum is the number of send() calls.
enum class Fault : std::uint8_t {
  kPass, kDrop, kCorrupt, kDelay, kDuplicate, kExempt, kDelayOverflow, kTxError, kBusOff
};
const char* to_string(Fault f);

struct FaultCounters {
  std::uint64_t passed = 0;          // forwarded unchanged (includes "corrupt" frames of length 0)
  std::uint64_t dropped = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t delayed = 0;         // queued for release_delayed()
  std::uint64_t duplicated = 0;      // forwarded twice
  std::uint64_t exempt = 0;          // exempt ids: forwarded, not faulted, do not advance n
  std::uint64_t delay_overflow = 0;  // drawn "delay" with the queue full: forwarded at once
  std::uint64_t outage = 0;          // dropped by the configured node outage (do not advance n)
  std::uint64_t tx_errors = 0;       // error_node's frames in its error window: a transmit error, not sent (do not advance n)
  std::uint64_t bus_off_frames = 0;  // error_node's frames while it is bus-off: not sent (do not advance n)
};

class FaultInjectingBus final : public CanBus {
 public:
  // Frames held back at most (a sender holds far fewer per tick than this).
  static constexpr std::size_t kDelayCapacity = 16;

  // stream: a per-sender number (e.g. the node id) so that two senders with the same seed draw
  // independent faults. cfg must pass validate() (not re-checked here: no way to report it).
  FaultInjectingBus(CanBus& inner, const FaultConfig& cfg, std::uint64_t stream);

  // Frames with this standard id are never faulted (e.g. SYNC, RUN_CONTROL); counted as exempt.
  void exempt_id(std::uint32_t id) { exempt_.insert(id); }
  // Faults are injected only while armed (the default). Disarmed, send() forwards and counts
  // nothing and n does not advance: the SIL disarms it for the handshake before the run, whose
  // length depends on wall time, so that the faults of the run stay a function of the seed.
  void set_armed(bool armed) { armed_ = armed; }
  // The sender's current tick, for the outage and error windows and the bus-off recovery.
  void set_tick(std::int64_t tick) {
    tick_ = tick;
    confinement_.advance(tick);
  }
  bool armed() const { return armed_; }
  // The flight computer's side of the SIL: the injector follows the SYNC frames its sender
  // sends, so the flight software sees only a CanBus. Disarmed until the first SYNC (the
  // handshake before it is the simulation's, its length wall time); each SYNC sets the tick
  // of the outage window, and the frames an injected delay held back go out right after it
  // (late); SYNC and RUN_CONTROL, the simulation's lockstep handshake, are never faulted. A
  // SYNC of the tick it follows already (a retransmitted copy) sets nothing and releases nothing.
  void follow_sync(Profile profile);

  // Decides the frame's fate and forwards it to the inner bus. A dropped or delayed frame
  // returns true (a sender cannot know that the wire lost it); false if an inner send failed.
  bool send(const CanFrame& frame) override;

  // Sends the frames held back by "delay", oldest first (call at the start of each of the
  // sender's ticks). Returns the number the inner bus accepted; a frame it refuses is discarded
  // (counted in the inner bus's send_errors), not retried.
  std::size_t release_delayed();

  const FaultCounters& faults() const { return counters_; }
  // error_node's fault confinement (TEC, state, bus-off counters); all zero without an error node.
  const ErrorConfinement& error_confinement() const { return confinement_; }
  Fault last_fault() const { return last_; }                // fate of the last send()
  std::size_t delayed_pending() const { return queued_; }   // frames waiting for release_delayed()
  const FaultConfig& config() const { return cfg_; }

  bool is_open() const override { return inner_.is_open(); }
  RecvStatus recv(CanFrame& frame, std::int64_t timeout_us) override { return inner_.recv(frame, timeout_us); }
  void ignore_id(std::uint32_t id) override { inner_.ignore_id(id); }
  int fileno() const override { return inner_.fileno(); }
  const CanBusStats& stats() const override { return inner_.stats(); }
  const char* last_error() const override { return inner_.last_error(); }

 private:
  bool inject(const CanFrame& frame);
  // error_node's frame: through its fault confinement. True if it was consumed (a transmit
  // error, or the node is bus-off); false if it goes on to the seeded faults.
  bool confine();

  CanBus& inner_;
  FaultConfig cfg_;
  std::uint64_t key_;  // (seed, stream) folded into one key of the counter-based generator
  // Cumulative thresholds of the single uniform draw: drop, +corrupt, +delay, +duplicate.
  double t_drop_, t_corrupt_, t_delay_, t_duplicate_;
  std::uint64_t n_ = 0;  // index of the next non-exempt frame
  bool armed_ = true;
  bool follow_sync_ = false;
  Profile profile_ = Profile::kFd;
  std::int64_t tick_ = -1;
  StandardIdSet exempt_;
  FaultCounters counters_{};
  ErrorConfinement confinement_;
  Fault last_ = Fault::kPass;
  CanFrame queue_[kDelayCapacity];  // ring buffer of the delayed frames
  std::size_t head_ = 0;            // oldest
  std::size_t queued_ = 0;
};

}  // namespace flexarm::can
