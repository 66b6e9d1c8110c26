#include "core/model/inverse_kinematics.hpp"

#include <cmath>

namespace flexarm {

IkResult payload_inverse_kinematics(const ArmParams& p, const Vec3& base_pose, const Vec3& payload_pose, int elbow) {
  IkResult r;
  const double thb = base_pose(2);
  const double phi3 = payload_pose(2);
  const Vec2 O1 = base_pose.head<2>() + p.base_radius_m * Vec2(-std::sin(thb), std::cos(thb));
  const double dc = p.link_length_m[2] + p.payload_radius_m;
  const Vec2 O3 = payload_pose.head<2>() - dc * Vec2(std::cos(phi3), std::sin(phi3));
  const Vec2 d = O3 - O1;
  const double L1 = p.link_length_m[0];
  const double L2 = p.link_length_m[1];
  const double c2 = (d.squaredNorm() - L1 * L1 - L2 * L2) / (2.0 * L1 * L2);
  if (!(c2 >= -1.0 && c2 <= 1.0)) return r;
  const double th2 = (elbow >= 0 ? 1.0 : -1.0) * std::acos(c2);
  const double phi1 = std::atan2(d.y(), d.x()) - std::atan2(L2 * std::sin(th2), L1 + L2 * std::cos(th2));
  const double th1 = phi1 - thb;
  const double th3 = phi3 - (phi1 + th2);
  r.theta = Vec3(th1, th2, th3);
  r.ok = true;
  return r;
}

}  // namespace flexarm
