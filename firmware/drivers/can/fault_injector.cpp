#include "drivers/can/fault_injector.hpp"

#include <cmath>
#include <cstdio>

#include "drivers/can/can_messages.hpp"
#include "flexarm_can_dbc.hpp"  // generated from the DBC files: the CANopen-style ids
#include "platform/counter_rng.hpp"

namespace flexarm::can {
namespace {

// A heartbeat, state or command frame (function code + node id) of some node: its function code.
bool is_node_function_code(std::uint32_t code) {
  if (code == dbc::kHeartbeatBase) return true;
  for (std::uint32_t pdo : dbc::kPdoFunctionCodes)
    if (code == pdo) return true;
  return false;
}

// A heartbeat, state or command frame of node id `node`.
bool is_frame_of(const CanFrame& frame, std::uint32_t node) {
  return !frame.extended && (frame.id & dbc::kNodeIdMask) == node && is_node_function_code(frame.id & ~dbc::kNodeIdMask);
}

bool in_window(std::int64_t tick, std::int64_t start, std::int64_t length) {
  return tick >= start && tick - start < length;
}

// A frame's draw depends on its index alone (platform/counter_rng.hpp).
double unit(std::uint64_t bits) { return unit_interval(bits); }

// Slack for the sum: 0.2 + 0.4 + 0.3 + 0.1 must pass although it rounds above 1. Harmless: the
// last fault's effective rate is then short by at most this much.
constexpr double kSumTolerance = 1e-9;

bool check_rate(const char* key, double v, std::string& error) {
  if (v >= 0.0 && v <= 1.0) return true;  // false for NaN too
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s must be in [0, 1], got %g", key, v);
  error = buf;
  return false;
}

}  // namespace

bool FaultConfig::any() const {
  return drop_rate > 0.0 || corrupt_rate > 0.0 || delay_rate > 0.0 || duplicate_rate > 0.0 ||
         (outage_node != 0 && outage_ticks > 0) || (error_node != 0 && error_ticks > 0);
}

bool validate(const FaultConfig& cfg, std::string& error) {
  if (cfg.outage_node > 8 || cfg.outage_start_tick < 0 || cfg.outage_ticks < 0) {
    error = "outage: node id 0..8, start and length >= 0";
    return false;
  }
  if (cfg.error_node == 1 || cfg.error_node > 8 || cfg.error_start_tick < 0 || cfg.error_ticks < 0) {
    error = "error window: node id 2..8 (the flight computer's bus-off is not modelled), start and length >= 0";
    return false;
  }
  if (cfg.bus_off_recovery_ticks < 1) {
    error = "bus_off_recovery_ticks must be >= 1 (the profile's bit rate and the tick rate must be positive)";
    return false;
  }
  if (!check_rate("drop_rate", cfg.drop_rate, error) || !check_rate("corrupt_rate", cfg.corrupt_rate, error) ||
      !check_rate("delay_rate", cfg.delay_rate, error) || !check_rate("duplicate_rate", cfg.duplicate_rate, error))
    return false;
  const double sum = cfg.drop_rate + cfg.corrupt_rate + cfg.delay_rate + cfg.duplicate_rate;
  if (sum > 1.0 + kSumTolerance) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "the rates sum to %g > 1 (drop_rate + corrupt_rate + delay_rate + duplicate_rate: "
                  "one fault per frame at most)",
                  sum);
    error = buf;
    return false;
  }
  return true;
}

const char* to_string(Fault f) {
  switch (f) {
    case Fault::kPass: return "pass";
    case Fault::kDrop: return "drop";
    case Fault::kCorrupt: return "corrupt";
    case Fault::kDelay: return "delay";
    case Fault::kDuplicate: return "duplicate";
    case Fault::kExempt: return "exempt";
    case Fault::kDelayOverflow: return "delay_overflow";
    case Fault::kTxError: return "tx_error";
    case Fault::kBusOff: return "bus_off";
  }
  return "?";
}

FaultInjectingBus::FaultInjectingBus(CanBus& inner, const FaultConfig& cfg, std::uint64_t stream)
    : inner_(inner),
      cfg_(cfg),
      // Both halves mixed before they meet, so (seed, stream) pairs do not alias by a simple XOR.
      key_(mix64(mix64(cfg.seed) ^ mix64(stream ^ 0x5DEECE66Dull))),
      t_drop_(cfg.drop_rate),
      t_corrupt_(t_drop_ + cfg.corrupt_rate),
      t_delay_(t_corrupt_ + cfg.delay_rate),
      t_duplicate_(t_delay_ + cfg.duplicate_rate),
      confinement_(cfg.bus_off_recovery_ticks) {}

void FaultInjectingBus::follow_sync(Profile profile) {
  follow_sync_ = true;
  profile_ = profile;
  armed_ = false;
  exempt_id(dbc::kSyncId);
  exempt_id(dbc::kRunControlId);
}

bool FaultInjectingBus::send(const CanFrame& frame) {
  std::int64_t sync_tick = 0;
  // The id first: only SYNC is decoded, every other frame goes straight to the injection.
  if (!follow_sync_ || frame.id != dbc::kSyncId || !unpack_sync(profile_, frame, sync_tick)) return inject(frame);
  // SYNC k again (lockstep retransmission, docs/sil.md): the tick has begun already, so what an
  // injected delay held back waits for SYNC k + 1 as it would without the copy.
  if (armed_ && sync_tick == tick_) return inject(frame);
  tick_ = sync_tick;
  confinement_.advance(sync_tick);
  armed_ = true;
  const bool ok = inject(frame);
  release_delayed();  // held back by an injected delay: they arrive after SYNC k, late
  return ok;
}

bool FaultInjectingBus::inject(const CanFrame& frame) {
  if (!armed_) return inner_.send(frame);
  if (cfg_.outage_node != 0 && !frame.extended && tick_ >= cfg_.outage_start_tick &&
      tick_ - cfg_.outage_start_tick < cfg_.outage_ticks) {
    const std::uint32_t node = frame.id & dbc::kNodeIdMask;
    if (node == cfg_.outage_node && is_node_function_code(frame.id & ~dbc::kNodeIdMask)) {
      ++counters_.outage;
      return true;  // the node is silent
    }
  }
  if (cfg_.error_node != 0 && is_frame_of(frame, cfg_.error_node) && confine()) return true;
  if (!frame.extended && exempt_.contains(frame.id)) {
    last_ = Fault::kExempt;
    ++counters_.exempt;
    return inner_.send(frame);
  }
  // Mixing n before the key keeps the sequences of different keys from being shifted copies.
  const std::uint64_t h = mix64(key_ ^ mix64(n_++));
  const double u = unit(h);

  if (u < t_drop_) {
    last_ = Fault::kDrop;
    ++counters_.dropped;
    return true;  // lost on the wire: the sender's controller saw a successful transmission
  }
  if (u < t_corrupt_) {
    const std::size_t len = frame.len <= kFdMaxLen ? frame.len : kFdMaxLen;
    if (len == 0) {  // no data bit to flip
      last_ = Fault::kPass;
      ++counters_.passed;
      return inner_.send(frame);
    }
    // Second draw: the bit, uniform over len * 8 by multiply-shift of 32 random bits.
    const std::uint64_t nbits = static_cast<std::uint64_t>(len) * 8u;
    const std::uint64_t bit = ((mix64(h) >> 32) * nbits) >> 32;
    CanFrame bad = frame;  // a copy on the stack: the caller's frame stays intact
    bad.data[bit >> 3] = static_cast<std::uint8_t>(bad.data[bit >> 3] ^ (1u << (bit & 7u)));
    last_ = Fault::kCorrupt;
    ++counters_.corrupted;
    return inner_.send(bad);
  }
  if (u < t_delay_) {
    if (queued_ == kDelayCapacity) {  // never block and never lose it silently: send now, counted
      last_ = Fault::kDelayOverflow;
      ++counters_.delay_overflow;
      return inner_.send(frame);
    }
    queue_[(head_ + queued_) % kDelayCapacity] = frame;
    ++queued_;
    last_ = Fault::kDelay;
    ++counters_.delayed;
    return true;
  }
  if (u < t_duplicate_) {
    last_ = Fault::kDuplicate;
    ++counters_.duplicated;
    if (!inner_.send(frame)) return false;  // the first copy failed: no second attempt
    return inner_.send(frame);
  }
  last_ = Fault::kPass;
  ++counters_.passed;
  return inner_.send(frame);
}

bool FaultInjectingBus::confine() {
  confinement_.advance(tick_);
  if (!confinement_.may_send()) {  // bus-off: the node's controller sends nothing
    last_ = Fault::kBusOff;
    ++counters_.bus_off_frames;
    return true;
  }
  if (in_window(tick_, cfg_.error_start_tick, cfg_.error_ticks)) {
    confinement_.on_tx_error();  // the frame does not go out (one-shot: no retransmission)
    last_ = Fault::kTxError;
    ++counters_.tx_errors;
    return true;
  }
  // It goes on the wire (whatever the seeded faults then do to it: a drop or a flipped bit is
  // the wire's, the sender's controller saw its frame acknowledged): one successful transmission.
  confinement_.on_tx_success();
  return false;
}

std::size_t FaultInjectingBus::release_delayed() {
  std::size_t sent = 0;
  while (queued_ > 0) {
    if (inner_.send(queue_[head_])) ++sent;
    head_ = (head_ + 1) % kDelayCapacity;
    --queued_;
  }
  return sent;
}

}  // namespace flexarm::can
