#pragma once
// The flight computer's telemetry downlink: per cycle, the controller's telemetry record and
// the cycle's timing record, batched (telemetry_batch cycles per message: fewer wake-ups of
// the logger) and published over LCM whatever the control transport (LCM or the arm's CAN
// bus). Fixed-size batches: nothing allocates.

#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/timing_batch_t.hpp>

#include "core/control/composite_controller.hpp"
#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm {

class TelemetryLink {
 public:
  // batch: cycles per message, clamped to 1..kMaxTelemetryBatch.
  TelemetryLink(LcmBus& bus, int batch);
  // The timing record of the cycle being added (fill it, then add()).
  timing_telemetry_t& timing() { return m_timing_batch_.records[m_tm_batch_.count]; }
  // Adds the cycle's controller record (and the timing record filled in timing()); publishes a full batch.
  void add(const ControllerParams& params, const ControllerTelemetry& tm);
  // Publishes the records not yet sent (at stop).
  void flush();
  std::int64_t publish_failures() const { return publish_failures_; }

 private:
  LcmBus& bus_;
  int batch_;
  std::int64_t publish_failures_ = 0;
  ctrl_telemetry_batch_t m_tm_batch_;
  timing_batch_t m_timing_batch_;
};

}  // namespace flexarm
