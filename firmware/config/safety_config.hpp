#pragma once
// [safety]: the one safe-state policy of the run (docs/sil.md, "Safety"), read by both
// processes: the flight software's mode manager and sample monitor, and the plant's actuators
// (LCM plant, CAN actuator nodes), which hold a missing command for the same hold_ticks.

#include <cstdint>
#include <string>

#include "platform/config_reader.hpp"

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace flexarm {

// Plausibility limits of one group of sensor channels: no |value| above max_abs, and no change
// between consecutive samples larger than max_step per tick between them (a jump).
struct ChannelLimit {
  double max_abs = 0.0;
  double max_step = 0.0;
};

// The sensor groups of a sample, in SensorSample's field order (sample_monitor.hpp).
enum class SensorGroup : std::uint8_t {
  kBasePosition, kBaseAttitude, kBaseSpeed, kBaseRate, kJointAngle, kJointRate, kModalCoord, kModalRate,
  kGripForce, kHookPos, kHookRate, kCount
};
constexpr int kSensorGroups = static_cast<int>(SensorGroup::kCount);
// Configuration key of each group, in enum order.
extern const char* const kSensorGroupKeys[kSensorGroups];

struct SafetyConfig {
  // Good data missing or implausible: the last good data is used this many ticks, then the
  // safe state (both processes: the actuators hold a missing command as long).
  std::int64_t hold_ticks = 10;
  // Consecutive good samples that end the safe state; over them the command ramps from the
  // safe state to the controller's (bumpless: the torque step is at most tau_max / recover_ticks
  // plus the controller's own change).
  std::int64_t recover_ticks = 10;
  // A channel bit-identical this many samples while it should move is frozen.
  std::int64_t freeze_ticks = 50;
  // The peer came back with a new boot epoch (a restart): "stop" the run naming the cause, or
  // "resync" (the flight software starts again from the new peer's first sample, through the
  // safe state and a recovery; the actuators stay safe until its commands come).
  std::string on_peer_restart = "stop";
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

// Reads [safety]. hold_ticks is also accepted as [transport.can] hold_ticks (its first home):
// both set and different is an error naming both.
void read_safety_config(const toml::table& root, SafetyConfig& out, ConfigErrors& errors);

}  // namespace flexarm
