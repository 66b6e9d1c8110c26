#include "drivers/can/can_link_json.hpp"

namespace flexarm {

template <typename T, std::size_t N>
void add_can_link_json(nlohmann::json& out, const can::FrameAssembler<T, N>& assembler, const can::E2eRx& other,
                       std::int64_t other_rejected, std::int64_t unknown, const can::FaultInjectingBus& bus) {
  const can::AssemblerCounters& a = assembler.counters();
  out["frames"] = {{"accepted", a.accepted}, {"e2e_rejected", a.e2e_rejected}, {"wrong_tick", a.wrong_tick},
                   {"other_e2e_rejected", other_rejected}, {"unknown", unknown}};
  can::E2eCounters e2e = other.totals();
  for (std::size_t i = 0; i < assembler.frame_count(); ++i)
    for (int v = 0; v < can::kE2eVerdictCount; ++v) e2e.by_verdict[v] += assembler.receiver(i).counters().by_verdict[v];
  nlohmann::json& verdicts = out["e2e"] = nlohmann::json::object();
  for (int v = 0; v < can::kE2eVerdictCount; ++v)
    verdicts[can::to_string(static_cast<can::E2eVerdict>(v))] = e2e.by_verdict[v];
  const can::FaultCounters& fl = bus.faults();
  out["injected"] = {{"passed", fl.passed},       {"dropped", fl.dropped}, {"corrupted", fl.corrupted},
                     {"delayed", fl.delayed},     {"duplicated", fl.duplicated}, {"exempt", fl.exempt},
                     {"outage", fl.outage}, {"tx_errors", fl.tx_errors}, {"bus_off_frames", fl.bus_off_frames}};
  const can::ErrorConfinementCounters& ec = bus.error_confinement().counters();  // the error window's node
  out["injected"]["bus_off_events"] = ec.bus_off_events;
  out["injected"]["bus_off_ticks"] = ec.bus_off_ticks;
  out["injected"]["bus_off_recoveries"] = ec.recoveries;
  out["injected"]["tec_max"] = ec.tec_max;
  const can::CanBusStats& bs = bus.stats();
  out["bus"] = {{"frames_sent", bs.frames_sent}, {"frames_received", bs.frames_received}, {"rejected", bs.rejected},
                {"filtered", bs.filtered},       {"send_errors", bs.send_errors}};
}

template void add_can_link_json(nlohmann::json&, const can::FrameAssembler<SensorSample, can::kMaxSampleFrames>&,
                                const can::E2eRx&, std::int64_t, std::int64_t, const can::FaultInjectingBus&);
template void add_can_link_json(nlohmann::json&, const can::FrameAssembler<ActuatorCommand, can::kMaxCommandFrames>&,
                                const can::E2eRx&, std::int64_t, std::int64_t, const can::FaultInjectingBus&);

}  // namespace flexarm
