#pragma once
// The flight cycle's counters as every host's stats file writes them (the firmware's
// firmware_stats.json "safety", flexarm_sim's sim_info.json and flexarm_native's result
// "safety"): one writer, so the keys cannot drift between hosts. Init and shutdown only.

#include <nlohmann/json.hpp>

#include "core/cycle/flight_cycle.hpp"

namespace flexarm {

inline nlohmann::json safety_json(const ModeStats& m, const MonitorStats& mon) {
  return {{"hold_ticks", m.held_ticks},
          {"safe_ticks", m.safe_ticks},
          {"safe_entries", m.safe_entries},
          {"recoveries", m.recoveries},
          {"recovering_ticks", m.recovering_ticks},
          {"stale_data_ticks", m.stale_data_ticks},
          {"invalid_samples", m.invalid_samples},
          {"lost_node_ticks", m.lost_node_ticks},
          {"bad_outputs", m.bad_outputs},
          {"mode_changes", m.mode_changes},
          {"monitor",
           {{"checked", mon.checked},
            {"non_finite", mon.non_finite},
            {"out_of_range", mon.out_of_range},
            {"jump", mon.jumps},
            {"frozen", mon.frozen}}}};
}

inline nlohmann::json safety_json(const FlightCycle& c) { return safety_json(c.mode_stats(), c.monitor_stats()); }

}  // namespace flexarm
