#pragma once
// The sensor channels of a SensorSample by index, in field order after t_s: base_pose[0] = 0
// .. hook_rate_mps = 18. One naming for the flight software's sample monitor, the plant's
// sensor faults, the mode events and the configuration ("joint_angle[1]").

#include "core/interfaces.hpp"

namespace flexarm {

constexpr int kSampleChannels = 19;

constexpr const char* kSampleChannelNames[kSampleChannels] = {
    "base_pose[0]",   "base_pose[1]",   "base_pose[2]",   "base_rate[0]",   "base_rate[1]",
    "base_rate[2]",   "joint_angle[0]", "joint_angle[1]", "joint_angle[2]", "joint_rate[0]",
    "joint_rate[1]",  "joint_rate[2]",  "modal_coord[0]", "modal_coord[1]", "modal_rate[0]",
    "modal_rate[1]",  "grip_force_N",   "hook_pos_m",     "hook_rate_mps"};

inline const char* sample_channel_name(int c) { return c >= 0 && c < kSampleChannels ? kSampleChannelNames[c] : "none"; }

inline double& sample_channel(SensorSample& s, int c) {
  if (c < 3) return s.base_pose[c];
  if (c < 6) return s.base_rate[c - 3];
  if (c < 9) return s.joint_angle[c - 6];
  if (c < 12) return s.joint_rate[c - 9];
  if (c < 14) return s.modal_coord[c - 12];
  if (c < 16) return s.modal_rate[c - 14];
  if (c == 16) return s.grip_force_N;
  if (c == 17) return s.hook_pos_m;
  return s.hook_rate_mps;
}

inline double sample_channel(const SensorSample& s, int c) { return sample_channel(const_cast<SensorSample&>(s), c); }

}  // namespace flexarm
