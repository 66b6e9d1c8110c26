#pragma once
// CAN fault confinement of one sending node (ISO 11898-1, clause "fault confinement"),
// simplified to what a sender's transmit errors do, in the sender's ticks (docs/can.md,
// "Bus-off"):
//  - the transmit error counter TEC: +8 per transmit error, -1 per successful transmission
//    (never below 0);
//  - error-active while TEC < 128, error-passive from 128 (stated, not modelled beyond the
//    counter: no passive error flag, no suspend-transmission time), bus-off when TEC > 255;
//  - bus-off: the node sends nothing; it recovers (TEC = REC = 0, error-active) after 128
//    occurrences of 11 consecutive recessive bits at the nominal bit rate (1408 bit times,
//    1.408 ms at 1 Mbit/s), counted as bus time alone (as if the bus were idle: the shortest
//    recovery) and rounded up to whole ticks of the sender, since the bus has no wall clock in
//    lockstep and a node sends only in its ticks. A node that goes bus-off in tick b is silent
//    in the ticks [b, b + recovery_ticks) and may send again from tick b + recovery_ticks.
// Not modelled: the receive error counter REC (no receive errors are injected: it stays 0),
// automatic retransmission (the nodes' controllers run in one-shot mode, as SocketCAN's
// CAN_CTRLMODE_ONE_SHOT: a cyclic frame retried after its tick is stale anyway; with
// retransmission a failing frame would take the TEC to bus-off within its own retries).
//
// Pure arithmetic on integers: no clock, no allocation, no exceptions.

#include <cstdint>

namespace flexarm::can {

enum class ErrorState : std::uint8_t { kErrorActive, kErrorPassive, kBusOff };
const char* to_string(ErrorState s);

constexpr int kTecErrorStep = 8;        // TEC increment per transmit error
constexpr int kErrorPassiveTec = 128;   // error-passive from this TEC on
constexpr int kBusOffTec = 256;         // bus-off when TEC > 255
constexpr std::int64_t kBusOffRecoveryBits = 128 * 11;  // 128 occurrences of 11 recessive bits

// The recovery time in whole ticks: ceil(1408 / nominal_bps * tick_rate_hz), at least 1 (a node
// that went bus-off sends nothing more in that tick). 2 ticks for the FD profile at 1 kHz
// (1.408 ms), 1 for the classical profile at 250 Hz. Returns 0 for a bit rate or tick rate
// that is not positive (validate() refuses it).
std::int64_t bus_off_recovery_ticks(std::uint32_t nominal_bps, double tick_rate_hz);

struct ErrorConfinementCounters {
  std::uint64_t tx_errors = 0;        // transmit errors (+8 each)
  std::uint64_t bus_off_events = 0;   // transitions to bus-off
  std::uint64_t bus_off_ticks = 0;    // ticks spent bus-off, up to the current tick (the tick of bus-off counts)
  std::uint64_t recoveries = 0;       // bus-off -> error-active after the recovery time
  std::uint64_t tec_max = 0;          // the largest TEC reached (256 after a bus-off)
};

class ErrorConfinement {
 public:
  // recovery_ticks >= 1 (bus_off_recovery_ticks()); smaller values are taken as 1.
  explicit ErrorConfinement(std::int64_t recovery_ticks) : recovery_ticks_(recovery_ticks < 1 ? 1 : recovery_ticks) {}

  // The sender's tick (non-decreasing; an earlier one is ignored): counts the ticks spent
  // bus-off and recovers a bus-off node whose recovery time has passed.
  void advance(std::int64_t tick);
  // A frame's transmission in the current tick failed: TEC += 8; above 255 the node is bus-off
  // from this tick on. Ignored while bus-off (the node does not transmit).
  void on_tx_error();
  // A frame went out: TEC -= 1, not below 0. Ignored while bus-off.
  void on_tx_success();

  bool may_send() const { return state_ != ErrorState::kBusOff; }
  ErrorState state() const { return state_; }
  int tec() const { return tec_; }
  std::int64_t recovery_ticks() const { return recovery_ticks_; }
  std::int64_t bus_off_since() const { return bus_off_since_; }  // tick of the last bus-off (-1: never)
  const ErrorConfinementCounters& counters() const { return counters_; }

 private:
  std::int64_t recovery_ticks_;
  std::int64_t tick_ = 0;
  int tec_ = 0;
  ErrorState state_ = ErrorState::kErrorActive;
  std::int64_t bus_off_since_ = -1;
  std::int64_t counted_to_ = -1;  // last tick counted in bus_off_ticks
  ErrorConfinementCounters counters_{};
};

}  // namespace flexarm::can
