#pragma once
// The executive's view of a control transport: one adapter each, LcmLink (lcm_link.hpp) and
// CanLink (can_link.hpp), so that one executive runs the controller over either. Per tick k
// the executive calls begin_tick(k), then collect(), then, if it runs the cycle, send().
// After boot nothing here allocates, locks or throws.

#include <cstdint>

#include "core/interfaces.hpp"

namespace flexarm {

// How old the parts of the tick's sample are (a transport that assembles a sample from
// several frames may hold a part from an earlier tick).
struct DataAge {
  bool complete = true;             // every part is of this tick
  std::int64_t oldest_tick = 0;     // tick of the oldest part; -1 if a part never arrived
  bool peer_lost = false;           // a node the sample depends on stopped its heartbeat
};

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
    kData,    // run the cycle on sample()
    kNoData,  // nothing to run: no new data by the deadline
    kStop,    // the peer ended the run
    kError,   // the transport failed
  };
  struct Collected {
    Status status = Status::kNoData;
    std::int64_t ready_ns = 0;  // when the data was ready: the execution time counts from here
    bool heard = false;         // the peer was heard since the last collect (liveness)
    std::int64_t tick = -1;     // kData: the tick to compute (-1: the sample's)
    bool new_sample = true;     // kData: sample() is new (false: the tick came without its sample)
    bool peer_restarted = false;  // kData: the peer restarted (new boot epoch); sample() is its first
    // With peer_restarted, over a link whose ticks are its own (CAN: the flight computer sends
    // SYNC): the restarted peer starts its run again at this tick, so the tick counts again from
    // here and there is no sample yet (no cycle runs). -1: the ticks go on (LCM: they are the
    // samples').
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
  // The newest sample, and the age of its parts at tick k.
  virtual const SensorSample& sample() const = 0;
  virtual DataAge data_age(std::int64_t k) = 0;
  virtual void send(const ActuatorCommand& c) = 0;
  // cycles: the cycles the executive has run so far.
  virtual LinkCounts counts(std::int64_t cycles) const = 0;
};

}  // namespace flexarm
