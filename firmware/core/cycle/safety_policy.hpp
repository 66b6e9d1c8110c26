#pragma once
// The flight software's safe-state policy and plausibility limits, as the cycle takes them
// (docs/sil.md, "Safety"): plain numbers, no parser. config/safety_config.hpp reads them from
// [safety]; the plant's actuators hold a missing command for the same hold_ticks.

#include <cstdint>

#include "core/sample_channels.hpp"  // SensorGroup

namespace flexarm {

// Plausibility limits of one group of sensor channels: no |value| above max_abs, and no change
// between consecutive samples larger than max_step per tick between them (a jump).
struct ChannelLimit {
  double max_abs = 0.0;
  double max_step = 0.0;
};

struct SafetyPolicy {
  // Good data missing or implausible: the last good data is used this many ticks, then the
  // safe state (both processes: the actuators hold a missing command as long).
  std::int64_t hold_ticks = 10;
  // Consecutive good samples that end the safe state; over them the command ramps from the
  // safe state to the controller's (bumpless: the torque step is at most tau_max / recover_ticks
  // plus the controller's own change).
  std::int64_t recover_ticks = 10;
  // A channel bit-identical this many samples while it should move is frozen.
  std::int64_t freeze_ticks = 50;
  ChannelLimit limits[kSensorGroups] = {
      {100.0, 0.01},   // base_position_m
      {3.2, 0.01},     // base_attitude_rad
      {1.0, 0.01},     // base_speed_mps
      {2.0, 0.05},     // base_rate_radps
      {6.3, 0.02},     // joint_angle_rad
      {5.0, 0.2},      // joint_rate_radps
      {0.05, 0.002},   // modal_coord_m
      {1.0, 0.05},     // modal_rate_mps
      {200.0, 20.0},   // grip_force_N
      {5.0, 0.01},     // hook_pos_m
      {1.0, 0.05},     // hook_rate_mps
  };
};

}  // namespace flexarm
