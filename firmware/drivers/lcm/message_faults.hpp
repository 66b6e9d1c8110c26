#pragma once
// Reproducible faults of a sender's LCM messages ([faults] drop_rate, corrupt_rate, delay_rate,
// duplicate_rate, reorder_rate, seed; docs/sil.md "Message faults"), for the control channels
// (samples, commands). The fate of a sender's n-th message is a function of (seed, stream, n)
// alone (platform/counter_rng.hpp), so a lockstep run's faults are a function of its
// configuration. What each fate means is the sender's (LcmPlantNode, LcmLink):
//  drop: not sent; corrupt: one bit of it flipped; duplicate: sent twice; delay: held back and
//  sent just before the sender's next message (a tick late, still in order); reorder: held back
//  and sent just after the next message (after a newer one: out of order).
// In lockstep the sender follows a faulted message with a tick marker (RUN_CONTROL TICK /
// TICK_DONE, never faulted), so the receiver's tick ends with or without the data.

#include <cstdint>
#include <string>

namespace flexarm {

struct MessageFaultConfig {
  double drop_rate = 0.0;
  double corrupt_rate = 0.0;
  double delay_rate = 0.0;
  double duplicate_rate = 0.0;
  double reorder_rate = 0.0;
  std::uint64_t seed = 1;
  bool any() const {
    return drop_rate > 0.0 || corrupt_rate > 0.0 || delay_rate > 0.0 || duplicate_rate > 0.0 || reorder_rate > 0.0;
  }
};

// "" if the rates are each in [0, 1] and sum to at most 1, else why not.
std::string check(const MessageFaultConfig& c);

enum class MessageFate : std::uint8_t { kPass, kDrop, kCorrupt, kDelay, kDuplicate, kReorder, kCount };
constexpr int kMessageFates = static_cast<int>(MessageFate::kCount);
const char* to_string(MessageFate f);  // "pass", "drop", ...

class MessageFaults {
 public:
  // stream: one per sender, so that two senders with one seed get independent faults.
  MessageFaults(const MessageFaultConfig& cfg, std::uint64_t stream);
  // The fate of the next message; counted.
  MessageFate next();
  // The bit to flip in a corrupted message of size bytes (of the draw that corrupted it).
  std::uint32_t corrupt_bit(std::uint32_t size) const;
  const std::int64_t* counts() const { return counts_; }  // per MessageFate
  bool active() const { return cfg_.any(); }

 private:
  MessageFaultConfig cfg_;
  std::uint64_t key_;
  std::uint64_t n_ = 0;
  std::uint64_t last_ = 0;
  std::int64_t counts_[kMessageFates] = {};
};

}  // namespace flexarm
