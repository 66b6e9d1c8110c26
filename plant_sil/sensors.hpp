#pragma once
// Sensor model of the arm's electronics: ideal by default; optional seeded Gaussian noise
// and quantization per channel group. Deterministic: the noise of sample k depends only on
// the seed and k (a counter-based generator), so any sample can be reproduced alone.

#include <cstdint>

#include "core/interfaces.hpp"
#include "plant.hpp"

namespace flexarm {

struct SensorParams {
  std::uint64_t seed = 1;
  double base_pose_noise = 0.0;   // m and rad (1 sigma)
  double base_rate_noise = 0.0;
  double joint_angle_noise = 0.0;
  double joint_rate_noise = 0.0;
  double modal_noise = 0.0;       // m
  double modal_rate_noise = 0.0;
  double grip_force_noise_N = 0.0;
  double hook_noise_m = 0.0;
  double joint_angle_quantum_rad = 0.0;  // 0 = no quantization
  double modal_quantum_m = 0.0;
  double grip_force_quantum_N = 0.0;
};

class SensorModel {
 public:
  explicit SensorModel(const SensorParams& p) : p_(p) {}
  // Measures state s at tick k (time t_s) into out.
  void measure(const Plant& plant, const PlantState& s, std::int64_t tick, double t_s, SensorSample& out) const;

 private:
  double gaussian(std::int64_t tick, int channel) const;
  SensorParams p_;
};

}  // namespace flexarm
