#pragma once
// flexarm_replay's configuration: the run info it replays with (the firmware's, else the
// sim's), its config_toml read as the firmware reads it, then the role's controller= /
// switching= / avsc= overrides applied as the firmware and sim apply their command line.

#include <string>
#include <utility>
#include <vector>

#include "config/controller_config.hpp"
#include "drivers/can/can_messages.hpp"
#include "replay_log.hpp"

namespace flexarm::replay {

// "firmware clock=lockstep controller=ntsmc ..." -> first word, key=value pairs.
struct Role {
  std::string kind;
  std::vector<std::pair<std::string, std::string>> kv;
  const std::string* get(const std::string& key) const;
};

Role parse_role(const std::string& role);

// The run info to replay with: the firmware's, else the sim's; null with err set if none.
const RunInfo* choose_run_info(const std::vector<RunInfo>& infos, const std::string& log_path, std::string& err);

struct ReplayConfig {
  ControllerParams params;
  AvscGain gain = AvscGain::Zero();  // the run info's avsc_gain: the gain the run's controller ran with
  bool over_can = false;  // role transport=can: the commands went through the CAN codec
  can::Profile profile = can::Profile::kFd;
};

// The configuration of the run of info: "" or why this build cannot reproduce it.
std::string configure(const RunInfo& info, ReplayConfig& cfg);

}  // namespace flexarm::replay
