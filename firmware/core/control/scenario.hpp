#pragma once
// The scenario's timing and desired trajectory (paper section 5), as the control laws see
// them: a plain struct, no name, no parser (config/scenario_config.hpp reads it).

#include <Eigen/Core>

namespace flexarm {

struct ScenarioParams {
  double rate_hz = 1000.0;                        // control rate [Hz]
  Eigen::Vector3d traj_center{2.5, 4.0, 0.0};     // c [m, m, rad]
  Eigen::Vector3d traj_amplitude{0.1, 0.1, 0.1};  // a [m, m, rad]
  double traj_omega_rad_s = 2.0;                  // w [rad/s]
  double tick_s() const { return 1.0 / rate_hz; }
  // t_k = k / rate, from the integer tick, never accumulated.
  double tick_time(long long k) const { return static_cast<double>(k) / rate_hz; }
};

}  // namespace flexarm
