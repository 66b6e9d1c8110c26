#pragma once
// [plant] section of the configuration: truth parameters, initial state, sensors.

#include <string>

#include "config/scenario_config.hpp"
#include "plant.hpp"
#include "sensors.hpp"

namespace flexarm {

struct PlantConfig {
  ScenarioConfig scenario;
  PlantParams params;
  SensorParams sensors;
  Vec3 base_pose0 = Vec3(1.5, 0.0, 0.0);
  Vec2 eta0 = Vec2::Zero();
  int elbow = -1;
  double sj0_m = 1.0;
};

// Reads [scenario] and [plant] of root (other sections are left to their readers).
void read_plant_config(const toml::table& root, PlantConfig& out, ConfigErrors& errors);

// Loads a file ("" = built-in defaults, the `paper` scenario). False with errors filled on failure.
bool load_plant_config(const std::string& path, PlantConfig& out, ConfigErrors& errors);

// Initial state of the scenario: base at rest at base_pose0, joints from the closed-form IK
// of the desired payload pose at t = 0, eta0, hook at sj0. False if out of reach.
bool make_initial_state(const PlantConfig& cfg, PlantState& s, std::string& error);

}  // namespace flexarm
