#pragma once
// Sensor model of the arm's electronics: ideal by default; optional seeded Gaussian noise
// and quantization per channel group, and injected sensor faults ([faults] sensor: freeze,
// stick, bias, step, NaN, noise burst of one channel over a window). Deterministic: the noise
// of sample k depends only on the seed and k (a counter-based generator); a freeze holds the
// value of its first tick, so samples are measured once each, in tick order.

#include <cstdint>

#include "core/interfaces.hpp"
#include "plant.hpp"

namespace flexarm {

enum class SensorFaultKind : std::uint8_t { kFreeze, kStick, kBias, kStep, kNan, kNoise, kCount };
constexpr int kSensorFaultKinds = static_cast<int>(SensorFaultKind::kCount);
extern const char* const kSensorFaultKindNames[kSensorFaultKinds];  // "freeze", ... (the config's kind)

// One injected sensor fault: channel (core/sample_channels.hpp) over ticks [start, end).
//  freeze: the value of tick start; stick: value; bias: + value * (t - t_start) (a drift, per
//  second); step: + value; nan: NaN; noise: + Gaussian of sigma value (a noise burst).
struct SensorFault {
  SensorFaultKind kind = SensorFaultKind::kFreeze;
  int channel = 0;
  std::int64_t start_tick = 0;
  std::int64_t end_tick = 0;
  double start_s = 0.0;  // t of start_tick
  double value = 0.0;
};
constexpr int kMaxSensorFaults = 16;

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
  SensorFault faults[kMaxSensorFaults];  // [faults] sensor, the first n_faults
  int n_faults = 0;
};

class SensorModel {
 public:
  explicit SensorModel(const SensorParams& p) : p_(p) {}
  // Measures state s at tick k (time t_s) into out, faults applied.
  void measure(const Plant& plant, const PlantState& s, std::int64_t tick, double t_s, SensorSample& out);
  // Samples altered, per fault kind.
  const std::int64_t* injected() const { return injected_; }

 private:
  double gaussian(std::int64_t tick, int channel) const;
  void apply_faults(std::int64_t tick, SensorSample& out);
  SensorParams p_;
  double frozen_[kMaxSensorFaults] = {};
  std::int64_t injected_[kSensorFaultKinds] = {};
};

}  // namespace flexarm
