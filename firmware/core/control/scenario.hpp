#pragma once
// The scenario's timing and desired trajectory (paper section 5), as the control laws see
// them: a plain struct, no name, no parser (config/scenario_config.hpp reads it).
//
// The desired trajectory is either the paper's circle (traj_*: c + a cos(w t), for all t), or a
// maneuver: a fixed table of up to kMaxSegments segments flown one after the other from t = 0
// (core/control/desired_trajectory.hpp evaluates it; docs/model.md §9 "Maneuvers").

#include <Eigen/Core>
#include <cstdint>

namespace flexarm {

enum class SegmentKind : std::uint8_t { kHold, kMinJerk, kLine, kSinusoid };
constexpr int kMaxSegments = 16;

// One segment over [start_s, start_s + duration_s). Poses are [x m, y m, phi rad].
struct Segment {
  SegmentKind kind = SegmentKind::kHold;
  double start_s = 0.0;
  double duration_s = 0.0;
  Eigen::Vector3d from = Eigen::Vector3d::Zero();  // hold, min_jerk, line: the start pose; sinusoid: the centre c
  Eigen::Vector3d to = Eigen::Vector3d::Zero();    // min_jerk, line: the end pose; sinusoid: the amplitude a
  double omega_rad_s = 0.0;                        // sinusoid: w (its phase counts from start_s)
  double blend_s = 0.0;                            // line: the acceleration ramp at each end
};

struct Maneuver {
  Segment segments[kMaxSegments];
  int count = 0;  // 0: no maneuver, the paper's circle of traj_*
};

struct ScenarioParams {
  double rate_hz = 1000.0;                        // control rate [Hz]
  Eigen::Vector3d traj_center{2.5, 4.0, 0.0};     // c [m, m, rad]
  Eigen::Vector3d traj_amplitude{0.1, 0.1, 0.1};  // a [m, m, rad]
  double traj_omega_rad_s = 2.0;                  // w [rad/s]
  Maneuver maneuver;
  double tick_s() const { return 1.0 / rate_hz; }
  // t_k = k / rate, from the integer tick, never accumulated.
  double tick_time(long long k) const { return static_cast<double>(k) / rate_hz; }
};

}  // namespace flexarm
