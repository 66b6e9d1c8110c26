#pragma once
// The flight computer's telemetry downlink: per cycle, the controller's telemetry record and
// the cycle's timing record, batched (telemetry_batch cycles per message: fewer wake-ups of
// the logger) and published over LCM whatever the control transport (LCM or the arm's CAN
// bus). Fixed-size batches: nothing allocates.

#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/mode_event_t.hpp>
#include <flexarm/timing_batch_t.hpp>

#include "core/control/composite_controller.hpp"
#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "fsw/control_link.hpp"
#include "platform/rate_group.hpp"

namespace flexarm {

// The times of one cycle [us].
struct CycleTimes {
  double exec_us = 0.0;          // data ready to command sent
  double wake_latency_us = 0.0;  // wake-up after the deadline (real time; 0 in lockstep)
  double period_us = 0.0;        // since the previous cycle's start
};

class TelemetryLink {
 public:
  // batch: cycles per message, clamped to 1..kMaxTelemetryBatch; id: stamped on every message.
  TelemetryLink(LcmBus& bus, int batch, const RunIdentity& id = RunIdentity{});
  // Adds the cycle's controller record and its timing record (the cycle's times, the rate
  // group's and the link's counters); publishes a full batch.
  void add(const ControllerParams& params, const ControllerTelemetry& tm, const CycleTimes& times,
           const RateGroupStats& rate, const LinkCounts& link);
  // Publishes a mode change at once (rare: not batched), with the monitor's verdict of the tick.
  void mode_event(const ModeEvent& event);
  // Publishes the records not yet sent (at stop).
  void flush();
  std::int64_t publish_failures() const { return publish_failures_; }

 private:
  LcmBus& bus_;
  int batch_;
  RunIdentity id_;
  std::int64_t publish_failures_ = 0;
  ctrl_telemetry_batch_t m_tm_batch_;
  timing_batch_t m_timing_batch_;
  mode_event_t m_mode_;
};

}  // namespace flexarm
