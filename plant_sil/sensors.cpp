#include "sensors.hpp"

#include <cmath>
#include <limits>

#include "core/sample_channels.hpp"
#include "platform/counter_rng.hpp"

namespace flexarm {
namespace {

inline double unit_open(std::uint64_t bits) {  // (0, 1)
  return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

inline double quantize(double v, double q) { return q > 0.0 ? q * std::nearbyint(v / q) : v; }

}  // namespace

double SensorModel::gaussian(std::int64_t tick, int channel) const {
  const std::uint64_t key = mix64(p_.seed ^ mix64(static_cast<std::uint64_t>(tick) * 64u + static_cast<std::uint64_t>(channel)));
  const double u1 = unit_open(key);
  const double u2 = unit_open(mix64(key));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);  // Box-Muller
}

const char* const kSensorFaultKindNames[kSensorFaultKinds] = {"freeze", "stick", "bias", "step", "nan", "noise"};

void SensorModel::apply_faults(std::int64_t tick, SensorSample& o) {
  for (int i = 0; i < p_.n_faults; ++i) {
    const SensorFault& f = p_.faults[i];
    if (tick < f.start_tick || tick >= f.end_tick) continue;
    double& v = sample_channel(o, f.channel);
    switch (f.kind) {
      case SensorFaultKind::kFreeze:
        if (tick == f.start_tick) frozen_[i] = v;
        v = frozen_[i];
        break;
      case SensorFaultKind::kStick: v = f.value; break;
      case SensorFaultKind::kBias: v += f.value * (o.t_s - f.start_s); break;
      case SensorFaultKind::kStep: v += f.value; break;
      case SensorFaultKind::kNan: v = std::numeric_limits<double>::quiet_NaN(); break;
      case SensorFaultKind::kNoise: v += f.value * gaussian(tick, 32 + i); break;  // channels 32+: the faults' own streams
      case SensorFaultKind::kCount: break;
    }
    ++injected_[static_cast<int>(f.kind)];
  }
}

void SensorModel::measure(const Plant& plant, const PlantState& s, std::int64_t tick, double t_s, SensorSample& o) {
  o.tick = tick;
  o.t_s = t_s;
  int ch = 0;
  auto noisy = [&](double v, double sigma) { return sigma > 0.0 ? v + sigma * gaussian(tick, ch++) : (ch++, v); };
  for (int i = 0; i < 3; ++i) o.base_pose[i] = noisy(s.q(kXb + i), p_.base_pose_noise);
  for (int i = 0; i < 3; ++i) o.base_rate[i] = noisy(s.qd(kXb + i), p_.base_rate_noise);
  for (int i = 0; i < 3; ++i) o.joint_angle[i] = quantize(noisy(s.q(kTh1 + i), p_.joint_angle_noise), p_.joint_angle_quantum_rad);
  for (int i = 0; i < 3; ++i) o.joint_rate[i] = noisy(s.qd(kTh1 + i), p_.joint_rate_noise);
  for (int i = 0; i < 2; ++i) o.modal_coord[i] = quantize(noisy(s.q(kEta1 + i), p_.modal_noise), p_.modal_quantum_m);
  for (int i = 0; i < 2; ++i) o.modal_rate[i] = noisy(s.qd(kEta1 + i), p_.modal_rate_noise);
  o.grip_force_N = quantize(noisy(plant.contact_force(s.q, s.qd), p_.grip_force_noise_N), p_.grip_force_quantum_N);
  o.hook_pos_m = noisy(s.q(kSj), p_.hook_noise_m);
  o.hook_rate_mps = s.qd(kSj);
  apply_faults(tick, o);
}

}  // namespace flexarm
