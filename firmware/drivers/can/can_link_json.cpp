#include "drivers/can/can_link_json.hpp"

#include <cinttypes>

namespace flexarm {

template <typename T, std::size_t N>
void write_can_link_json(std::FILE* f, const can::FrameAssembler<T, N>& assembler, const can::E2eRx& other,
                         std::int64_t other_rejected, std::int64_t unknown, const can::FaultInjectingBus& bus) {
  const can::AssemblerCounters& a = assembler.counters();
  can::E2eCounters e2e = other.totals();
  for (std::size_t i = 0; i < assembler.frame_count(); ++i)
    for (int v = 0; v < can::kE2eVerdictCount; ++v) e2e.by_verdict[v] += assembler.receiver(i).counters().by_verdict[v];
  std::fprintf(f,
               ", \"frames\": {\"accepted\": %" PRIu64 ", \"e2e_rejected\": %" PRIu64 ", \"wrong_tick\": %" PRIu64
               ", \"other_e2e_rejected\": %" PRId64 ", \"unknown\": %" PRId64 "}, \"e2e\": {",
               a.accepted, a.e2e_rejected, a.wrong_tick, other_rejected, unknown);
  for (int v = 0; v < can::kE2eVerdictCount; ++v)
    std::fprintf(f, "%s\"%s\": %" PRIu64, v ? ", " : "", can::to_string(static_cast<can::E2eVerdict>(v)), e2e.by_verdict[v]);
  const can::FaultCounters& fl = bus.faults();
  const can::CanBusStats& bs = bus.stats();
  std::fprintf(f,
               "}, \"injected\": {\"passed\": %" PRIu64 ", \"dropped\": %" PRIu64 ", \"corrupted\": %" PRIu64
               ", \"delayed\": %" PRIu64 ", \"duplicated\": %" PRIu64 ", \"exempt\": %" PRIu64 ", \"outage\": %" PRIu64
               "}, \"bus\": {\"frames_sent\": %" PRIu64 ", \"frames_received\": %" PRIu64 ", \"rejected\": %" PRIu64
               ", \"filtered\": %" PRIu64 ", \"send_errors\": %" PRIu64 "}",
               fl.passed, fl.dropped, fl.corrupted, fl.delayed, fl.duplicated, fl.exempt, fl.outage, bs.frames_sent,
               bs.frames_received, bs.rejected, bs.filtered, bs.send_errors);
}

template void write_can_link_json(std::FILE*, const can::FrameAssembler<SensorSample, can::kMaxSampleFrames>&,
                                  const can::E2eRx&, std::int64_t, std::int64_t, const can::FaultInjectingBus&);
template void write_can_link_json(std::FILE*, const can::FrameAssembler<ActuatorCommand, can::kMaxCommandFrames>&,
                                  const can::E2eRx&, std::int64_t, std::int64_t, const can::FaultInjectingBus&);

}  // namespace flexarm
