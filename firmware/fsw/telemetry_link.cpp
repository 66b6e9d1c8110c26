#include "fsw/telemetry_link.hpp"

#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm {

TelemetryLink::TelemetryLink(LcmBus& bus, int batch, const RunIdentity& id)
    : bus_(bus), batch_(batch < 1 ? 1 : (batch > kMaxTelemetryBatch ? kMaxTelemetryBatch : batch)), id_(id) {
  m_tm_batch_.count = 0;
  m_timing_batch_.count = 0;
  stamp(m_tm_batch_, id_);
  stamp(m_timing_batch_, id_);
  stamp(m_mode_, id_);
}

void TelemetryLink::add(const ControllerParams& params, const ControllerTelemetry& tm, const CycleTimes& times,
                        const RateGroupStats& rate, const LinkCounts& link) {
  const int n = m_tm_batch_.count;
  to_lcm(params, tm, m_tm_batch_.records[n]);
  timing_telemetry_t& tr = m_timing_batch_.records[n];
  tr.tick = tm.tick;
  tr.exec_us = times.exec_us;
  tr.wake_latency_us = times.wake_latency_us;
  tr.period_us = times.period_us;
  tr.cycle_slips = rate.cycle_slips;
  tr.deadline_misses = rate.deadline_misses;
  tr.rejected_samples = link.rejected;
  tr.lost_samples = link.lost;
  tr.samples_received = link.received;
  tr.commands_sent = link.commands_sent;
  tr.max_exec_us = rate.max_exec_us;
  m_tm_batch_.count = m_timing_batch_.count = n + 1;
  if (n + 1 == batch_) flush();
}

void TelemetryLink::mode_event(const ModeEvent& event) {
  to_lcm(event, m_mode_);
  if (!bus_.publish(kChannelMode, m_mode_)) ++publish_failures_;
}

void TelemetryLink::flush() {
  if (m_tm_batch_.count == 0) return;
  if (!bus_.publish(kChannelTelemetry, m_tm_batch_)) ++publish_failures_;
  if (!bus_.publish(kChannelTiming, m_timing_batch_)) ++publish_failures_;
  m_tm_batch_.count = 0;
  m_timing_batch_.count = 0;
}

}  // namespace flexarm
