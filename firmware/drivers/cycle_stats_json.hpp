#pragma once
// The flight cycle's counters as every host's stats file writes them (the firmware's
// firmware_stats.json "safety", flexarm_sim's sim_info.json and flexarm_native's result
// "safety"): one writer, so the keys cannot drift between hosts. Init and shutdown only.

#include <nlohmann/json.hpp>

#include "core/cycle/flight_cycle.hpp"
#include "platform/json_file.hpp"

namespace flexarm {

inline nlohmann::json safety_json(const ModeStats& m, const MonitorStats& mon) {
  nlohmann::json j = fields_json(m);
  j["hold_ticks"] = m.held_ticks;  // kept: held_ticks' key here in 0.6 (read by older tools)
  j["monitor"] = fields_json(mon);
  return j;
}

inline nlohmann::json safety_json(const FlightCycle& c) { return safety_json(c.mode_stats(), c.monitor_stats()); }

}  // namespace flexarm
