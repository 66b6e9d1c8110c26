#pragma once
// [scenario] section (read by every process) and the arm-parameter table shared by
// [plant.arm] (truth) and [controller.arm] (nominal).

#include <Eigen/Core>
#include <string>

#include "core/control/scenario.hpp"
#include "core/model/arm_params.hpp"
#include "platform/config_reader.hpp"

namespace flexarm {

// The scenario's parameters plus its name (the name is configuration, not flight data).
struct ScenarioConfig : ScenarioParams {
  std::string name = "paper";
};

void read_scenario(const toml::table& root, ScenarioConfig& out, ConfigErrors& errors);
// Reads the arm table `key` of `parent` into out (defaults on entry).
void read_arm_params(TableReader& parent, const char* key, ArmParams& out, ConfigErrors& errors);

}  // namespace flexarm
