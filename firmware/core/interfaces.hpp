#pragma once
// Plain data exchanged between plant and firmware, one per tick. The LCM types in
// lcm_types/ and the CAN frames carry exactly these fields.

#include <cstdint>

namespace flexarm {

// Sample k: the measured state at t_k.
struct SensorSample {
  std::int64_t tick = 0;
  double t_s = 0.0;
  double base_pose[3] = {0, 0, 0};   // xb [m], yb [m], thb [rad]
  double base_rate[3] = {0, 0, 0};
  double joint_angle[3] = {0, 0, 0}; // th1..th3 [rad], relative
  double joint_rate[3] = {0, 0, 0};
  double modal_coord[2] = {0, 0};    // eta1, eta2 [m] (strain-gauge estimate)
  double modal_rate[2] = {0, 0};
  double grip_force_N = 0.0;         // hook-payload contact force
  double hook_pos_m = 0.0;           // sj
  double hook_rate_mps = 0.0;
};

enum class ActuatorMode : std::int32_t { kNormal = 0, kSafe = 1 };

// Command k: computed from sample k, held over [t_k, t_k+1).
struct ActuatorCommand {
  std::int64_t tick = 0;
  double t_s = 0.0;
  double tau_Nm[3] = {0, 0, 0};  // joint torques
  double fm_N[2] = {0, 0};       // modal actuator forces
  double uj_N = 0.0;             // gripper squeeze command
  ActuatorMode mode = ActuatorMode::kNormal;
};

}  // namespace flexarm
