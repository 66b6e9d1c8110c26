#pragma once
// The CAN link's counters as JSON members, written the same way by both SIL processes into
// their --stats files (keys read by tools/flexarm_py/analysis/metrics.py):
//   "frames": {accepted, e2e_rejected, wrong_tick, other_e2e_rejected, unknown},
//   "e2e": {ok, wrong_crc, repeated, skipped, wrong_length, stale},
//   "injected": {passed, dropped, corrupted, delayed, duplicated, exempt, outage, tx_errors,
//                bus_off_frames, bus_off_events, bus_off_ticks, bus_off_recoveries, tec_max},
//   "bus": {frames_sent, frames_received, rejected, filtered, send_errors}
// Stop time only.

#include <cstdint>
#include <nlohmann/json.hpp>

#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"

namespace flexarm {

template <typename T, std::size_t N>
void add_can_link_json(nlohmann::json& out, const can::FrameAssembler<T, N>& assembler, const can::E2eRx& other,
                       std::int64_t other_rejected, std::int64_t unknown, const can::FaultInjectingBus& bus);

}  // namespace flexarm
