#pragma once
// flexarm_replay's second pass: the logged samples through the controller step (and, for a
// run over the arm's CAN bus, through the CAN codec as the actuator nodes decode it), each
// replayed command compared byte for byte with the recorded ones of its tick.

#include <cstdint>
#include <flexarm/actuator_cmd_t.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "replay_config.hpp"
#include "replay_log.hpp"

namespace flexarm::replay {

// One differing field of a command: name, recorded and replayed value as text and JSON.
struct FieldDiff {
  std::string name, recorded, replayed;
  nlohmann::ordered_json recorded_json, replayed_json;
};

std::vector<FieldDiff> diff_commands(const actuator_cmd_t& rec, const actuator_cmd_t& rep);

struct ReplayTally {
  std::int64_t compared_ticks = 0;     // replayed ticks that have recorded commands
  std::int64_t compared_payloads = 0;  // the recorded commands of those ticks
  std::int64_t first_tick = -1, last_tick = -1;
  std::int64_t skipped_samples = 0;          // not processed by the firmware
  std::int64_t stepped_without_command = 0;  // processed (telemetry says so), command not logged
  std::int64_t stale_samples = 0;            // repeated or reordered: the firmware rejects them
  std::int64_t undecodable_samples = 0;
  std::int64_t mismatching = 0, first_mismatch = -1, last_mismatch = -1;
  std::int64_t unverified = 0;  // recorded commands whose sample is not in the log
  std::vector<FieldDiff> first_diff;
  std::int64_t repeated() const { return compared_payloads - compared_ticks; }
};

// Replays the samples of the first scan.events events of the log at log_path, in log order,
// from a fresh controller state: "" or the error (also when no command could be compared).
std::string replay_samples(const std::string& log_path, const LogScan& scan, const ReplayConfig& cfg, ReplayTally& t);

}  // namespace flexarm::replay
