#pragma once
// [scenario] section (read by every process) and the arm-parameter table shared by
// [plant.arm] (truth) and [controller.arm] (nominal).

#include <Eigen/Core>
#include <string>

#include "core/control/scenario.hpp"
#include "core/model/arm_params.hpp"
#include "platform/config_reader.hpp"

namespace flexarm {

// What a maneuver may ask of the arm ([scenario.limits]; docs/model.md §9), checked before it
// flies: the payload's speed, angular rate and accelerations at their peaks (analytic, per
// segment), and (plant_sil/plant_config.cpp, which knows the arm) every desired pose reachable on
// the configured elbow branch with th2 at least reach_margin_rad from stretched or folded.
struct ManeuverLimits {
  double speed_mps = 0.5;
  double rate_rad_s = 1.0;
  double accel_mps2 = 1.0;
  double angular_accel_rad_s2 = 2.0;
  double reach_margin_rad = 0.15;
};

// The scenario's parameters plus its name (the name is configuration, not flight data).
struct ScenarioConfig : ScenarioParams {
  std::string name = "paper";
  ManeuverLimits limits;
  Eigen::Vector3d start_pose = Eigen::Vector3d::Zero();  // a maneuver's first pose ([scenario] start_pose)
};

// Reads [scenario]: the rate, and either the paper's circle (traj_*) or a maneuver
// ([[scenario.segment]], checked: kinds, durations, count, continuity, peaks within
// [scenario.limits]; every error names the segment and its start time; a sinusoid's phase stays
// within the core's trig domain by the bounds of omega_rad_s and duration_s).
void read_scenario(const toml::table& root, ScenarioConfig& out, ConfigErrors& errors);
// The segment's name in messages: "scenario.segment[i] (min_jerk from t = 0.5 s)".
std::string segment_where(const ScenarioParams& s, int i);
// Reads the arm table `key` of `parent` into out (defaults on entry).
void read_arm_params(TableReader& parent, const char* key, ArmParams& out, ConfigErrors& errors);

}  // namespace flexarm
