#pragma once
// The executive's view of a control transport: one adapter each, LcmLink (lcm_link.hpp) and
// CanLink (can_link.hpp), so that one executive runs the flight cycle over either. Per tick k
// the executive calls begin_tick(k), then collect() (the tick's input, one value), then, if a
// command goes out, send().
// After boot nothing here allocates, locks or throws.

#include <cstdint>

#include "core/cycle/flight_cycle.hpp"
#include "core/interfaces.hpp"

namespace flexarm {

// The link's counters as the cycle's timing record carries them.
struct LinkCounts {
  std::int64_t rejected = 0;        // input refused (malformed, failed E2E, wrong tick)
  std::int64_t lost = 0;            // samples (or ticks) that never arrived complete
  std::int64_t received = 0;        // samples accepted (complete)
  std::int64_t commands_sent = 0;   // command messages (or frames) out
};

class ControlLink {
 public:
  enum class Status {
    kData,    // run the cycle on input
    kNoData,  // nothing to run: no new data by the deadline
    kStop,    // the peer ended the run
    kError,   // the transport failed
  };
  struct Collected {
    Collected() = default;
    Collected(Status s, std::int64_t ready, bool was_heard) : status(s), ready_ns(ready), heard(was_heard) {}
    Status status = Status::kNoData;
    std::int64_t ready_ns = 0;  // when the data was ready: the execution time counts from here
    bool heard = false;         // the peer was heard since the last collect (liveness)
    // kData: the tick's input of the flight cycle (core/cycle/flight_cycle.hpp), as one value:
    // the tick, the sample (new, or held: the tick came without it), the age of its parts, and
    // whether the peer restarted (new boot epoch; the sample is then the restarted peer's first).
    CycleInput input;
    // With input.peer_restarted, over a link whose ticks are its own (CAN: the flight computer
    // sends SYNC): the restarted peer starts its run again at this tick, so the tick counts again
    // from here and there is no sample yet (no cycle runs). -1: the ticks go on (LCM: they are
    // the samples').
    std::int64_t restart_tick = -1;
  };

  ControlLink() = default;
  ControlLink(const ControlLink&) = delete;
  ControlLink& operator=(const ControlLink&) = delete;
  virtual ~ControlLink() = default;

  // Start of tick k; safe: the flight software commands the safe state (for its status).
  virtual void begin_tick(std::int64_t k, bool safe) = 0;
  // Waits for the data of tick k until until_ns; lockstep: the peer may end the tick early.
  virtual Collected collect(std::int64_t k, std::int64_t until_ns, bool lockstep) = 0;
  virtual void send(const ActuatorCommand& c) = 0;
  // cycles: the cycles the executive has run so far.
  virtual LinkCounts counts(std::int64_t cycles) const = 0;

 protected:
  // A kData result: tick's input from sample s (new, or held) whose parts are as old as age.
  static Collected data(std::int64_t ready_ns, bool heard, std::int64_t tick, bool new_sample, const SensorSample& s,
                        const DataAge& age) {
    Collected c{Status::kData, ready_ns, heard};
    c.input.tick = tick;
    c.input.data = new_sample ? CycleInput::Data::kSample : CycleInput::Data::kHeld;
    c.input.sample = s;
    c.input.age = age;
    return c;
  }
};

}  // namespace flexarm
