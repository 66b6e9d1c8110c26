#pragma once
// [scenario] section (read by every process) and the arm-parameter table shared by
// [plant.arm] (truth) and [controller.arm] (nominal).

#include <Eigen/Core>
#include <string>

#include "config/config_reader.hpp"
#include "model/arm_params.hpp"

namespace flexarm {

struct ScenarioParams {
  std::string name = "paper";
  double rate_hz = 1000.0;
  Eigen::Vector3d traj_center{2.5, 4.0, 0.0};
  Eigen::Vector3d traj_amplitude{0.1, 0.1, 0.1};
  double traj_omega_rad_s = 2.0;
  double tick_s() const { return 1.0 / rate_hz; }
  // t_k = k / rate, from the integer tick, never accumulated.
  double tick_time(long long k) const { return static_cast<double>(k) / rate_hz; }
};

void read_scenario(const toml::table& root, ScenarioParams& out, ConfigErrors& errors);
// Reads the arm table `key` of `parent` into out (defaults on entry).
void read_arm_params(TableReader& parent, const char* key, ArmParams& out, ConfigErrors& errors);

}  // namespace flexarm
