#pragma once
// Closed-form inverse kinematics: the joint angles that put the payload at a desired pose
// for a given base pose and undeformed link 3 (the initial-state solver of the scenario).

#include "core/model/arm_model.hpp"

namespace flexarm {

struct IkResult {
  bool ok = false;  // false when the pose is out of reach
  Vec3 theta = Vec3::Zero();
};

// elbow = +1 or -1 selects the branch of th2 (sign of sin th2). The paper scenario uses -1.
IkResult payload_inverse_kinematics(const ArmParams& p, const Vec3& base_pose, const Vec3& payload_pose, int elbow);

}  // namespace flexarm
