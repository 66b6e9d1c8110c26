#pragma once
// The lockstep protocol of the LCM link (docs/sil.md, "Lockstep" and "Retransmission"), apart
// from the link's I/O (lcm_link.hpp): the ticks follow the samples, and a datagram lost to UDP
// is recovered, in one of two ways:
//  - without message faults (retransmission): the plant, hearing the link's quiet heartbeat,
//    sends its sample again; a copy of the sample last answered is not a second sample, and its
//    command goes again;
//  - under message faults (markers): every tick ends with a marker on RUN_CONTROL, the plant's
//    TICK after its sample, the link's TICK_DONE after its command, so a tick ends with or
//    without its data; a TICK again for the tick last ended makes the link send TICK_DONE again.
// Real time has neither: the deadlines are the clock. Decisions only: nothing here sends,
// reads a clock or allocates.

#include <cstdint>

namespace flexarm {

class LcmLockstep {
 public:
  // lockstep: the run's clock; faulted: its commands are faulted (the markers protocol).
  LcmLockstep(bool lockstep, bool faulted) : markers_(lockstep && faulted), retransmit_(lockstep && !faulted) {}

  bool markers() const { return markers_; }

  // What a valid sample of tick t is to the protocol; last: the last tick accepted, waiting: a
  // sample accepted and not yet used.
  enum class Arrival {
    kNew,   // a sample to check and take
    kCopy,  // the plant sent the answered sample again: its command goes again (resend())
    kLate,  // its tick already ran without it (a delayed sample, markers)
  };
  Arrival arrival(std::int64_t t, std::int64_t last, bool waiting) {
    if (retransmit_ && last >= 0 && t == last) {
      if (!waiting && sent_tick_ == t) resend_ = true;  // a copy of one unanswered yet is just a copy
      return Arrival::kCopy;
    }
    if (next_tick_ >= 0 && t < next_tick_ && t > last) return Arrival::kLate;
    return Arrival::kNew;
  }
  // The plant's TICK marker of tick t; newest: the furthest tick the peer timeout lets it be.
  void marker(std::int64_t t, std::int64_t newest) {
    if (t > tick_marker_ && t <= newest)
      tick_marker_ = t;
    else if (markers_ && t == tick_marker_ && t == done_tick_)
      resend_done_ = true;  // the plant sent it again: our TICK_DONE was lost
  }
  // The plant restarted: its ticks count again from its first sample.
  void forget_peer() {
    next_tick_ = -1;
    tick_marker_ = -1;
  }
  // The command of tick t went out; true if TICK_DONE must follow it (markers).
  bool sent(std::int64_t t) {
    sent_tick_ = t;
    if (markers_) done_tick_ = t;
    return markers_;
  }
  // A cycle ran on the sample of tick t.
  void ran(std::int64_t t) { next_tick_ = t + 1; }
  // The next tick ended without its sample (the plant's marker came first): true with its tick.
  bool tick_without_sample(std::int64_t& k) {
    if (next_tick_ < 0 || tick_marker_ < next_tick_) return false;
    k = next_tick_++;
    return true;
  }
  // Pending answers to copies: the last command again, TICK_DONE again (with its tick).
  bool take_resend() {
    const bool r = resend_;
    resend_ = false;
    return r;
  }
  bool take_done_resend(std::int64_t& tick) {
    const bool r = resend_done_;
    resend_done_ = false;
    tick = done_tick_;
    return r;
  }

 private:
  bool markers_;
  bool retransmit_;
  bool resend_ = false;            // a copy of the answered sample came: send its command again
  bool resend_done_ = false;       // a copy of that tick's marker came: send TICK_DONE again
  std::int64_t sent_tick_ = -1;    // the tick of the last command sent
  std::int64_t done_tick_ = -1;    // markers: the tick of the last TICK_DONE sent
  std::int64_t next_tick_ = -1;    // the tick to compute next (-1: the first sample's)
  std::int64_t tick_marker_ = -1;  // the plant's last TICK marker
};

}  // namespace flexarm
