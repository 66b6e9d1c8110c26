#include "fsw/telemetry_link.hpp"

#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm {

TelemetryLink::TelemetryLink(LcmBus& bus, int batch)
    : bus_(bus), batch_(batch < 1 ? 1 : (batch > kMaxTelemetryBatch ? kMaxTelemetryBatch : batch)) {
  m_tm_batch_.count = 0;
  m_timing_batch_.count = 0;
}

void TelemetryLink::add(const ControllerParams& params, const ControllerTelemetry& tm) {
  const int n = m_tm_batch_.count;
  to_lcm(params, tm, m_tm_batch_.records[n]);
  m_tm_batch_.count = m_timing_batch_.count = n + 1;
  if (n + 1 == batch_) flush();
}

void TelemetryLink::flush() {
  if (m_tm_batch_.count == 0) return;
  if (!bus_.publish(kChannelTelemetry, m_tm_batch_)) ++publish_failures_;
  if (!bus_.publish(kChannelTiming, m_timing_batch_)) ++publish_failures_;
  m_tm_batch_.count = 0;
  m_timing_batch_.count = 0;
}

}  // namespace flexarm
