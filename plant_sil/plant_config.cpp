#include "plant_config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/control/desired_trajectory.hpp"
#include "config/message_fault_config.hpp"
#include "core/sample_channels.hpp"
#include "core/model/inverse_kinematics.hpp"

namespace flexarm {
namespace {

// [[faults.sensor]]: channel, kind, start_s, duration_s, value (sensors.hpp, docs/sil.md "Faults").
void read_sensor_faults(const toml::table& root, PlantConfig& c, ConfigErrors& errors) {
  const toml::node* faults = root.get("faults");
  if (faults == nullptr) return;
  if (!faults->is_table()) return;  // check_sections reports it
  // [faults]' other keys: config/message_fault_config.hpp; read here too for its checks, so that
  // the plant's configuration alone refuses a mistake in them.
  TransportConfig transport;
  MessageFaultConfig messages;
  read_message_faults(root, transport, messages, errors);
  const toml::node* list = faults->as_table()->get("sensor");
  if (list == nullptr) return;
  const toml::array* arr = list->as_array();
  if (arr == nullptr) return errors.add("faults.sensor", "expected an array of tables [[faults.sensor]]");
  const double rate = c.scenario.rate_hz;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string path = "faults.sensor[" + std::to_string(i) + "]";
    const toml::table* t = (*arr)[i].as_table();
    if (t == nullptr) {
      errors.add(path, "expected a table");
      continue;
    }
    TableReader f(t, path, errors);
    std::vector<std::string> channels;
    for (const SampleChannel& ch : kSampleChannelTable) channels.emplace_back(ch.name);
    const std::string channel = f.choice("channel", channels[0], channels);
    std::vector<std::string> kinds(std::begin(kSensorFaultKindNames), std::end(kSensorFaultKindNames));
    const std::string kind = f.choice("kind", kinds[0], kinds);
    const double start = f.number("start_s", 0.0, 0.0, 1e6);
    const double duration = f.number("duration_s", 1e6, 1.0 / rate, 1e6);
    const double value = f.number("value", 0.0, -1e6, 1e6);
    f.finish();
    if (c.sensors.n_faults == kMaxSensorFaults) {
      errors.add(path, "at most " + std::to_string(kMaxSensorFaults) + " sensor faults");
      continue;
    }
    SensorFault& sf = c.sensors.faults[c.sensors.n_faults++];
    for (int k = 0; k < kSensorFaultKinds; ++k)
      if (kind == kinds[static_cast<std::size_t>(k)]) sf.kind = static_cast<SensorFaultKind>(k);
    for (int k = 0; k < kSampleChannels; ++k)
      if (channel == channels[static_cast<std::size_t>(k)]) sf.channel = k;
    sf.start_tick = std::llround(start * rate);
    sf.end_tick = std::llround((start + duration) * rate);
    sf.start_s = static_cast<double>(sf.start_tick) / rate;
    sf.value = value;
  }
}

// Every desired pose of a maneuver within the arm's reach (docs/model.md §9): the closed-form IK
// from the base's initial pose on the configured elbow branch, with th2 at least
// [scenario.limits] reach_margin_rad from stretched (0) or folded (pi), sampled every 10 ms and at
// each segment's ends. The base drifts a few mm in a maneuver: the margin covers it.
void check_maneuver_reach(const PlantConfig& c, ConfigErrors& errors) {
  const Maneuver& m = c.scenario.maneuver;
  const double margin = c.scenario.limits.reach_margin_rad;
  for (int i = 0; i < m.count; ++i) {
    const Segment& g = m.segments[i];
    const int n = static_cast<int>(std::ceil(g.duration_s / 0.01));
    for (int j = 0; j <= n; ++j) {
      const double t = g.start_s + std::min(g.duration_s, 0.01 * j);
      const Vec3 x = segment_pose(g, t - g.start_s).x;
      const IkResult ik = payload_inverse_kinematics(c.params.arm, c.base_pose0, x, c.elbow);
      const double th2 = ik.ok ? std::fabs(ik.theta(1)) : 0.0;
      if (ik.ok && th2 >= margin && th2 <= M_PI - margin) continue;
      char buf[200];
      std::snprintf(buf, sizeof buf, "at t = %.3f s the payload pose (%.4g, %.4g, %.4g) is %s", t, x(0), x(1), x(2),
                    ik.ok ? "within reach_margin_rad of the arm's stretched or folded limit (|th2| = " : "out of the arm's reach");
      std::string what = buf;
      if (ik.ok) what += std::to_string(th2) + " rad)";
      errors.add(segment_where(c.scenario, i), what);
      break;  // one message per segment
    }
  }
}

}  // namespace

void read_plant_config(const toml::table& root, PlantConfig& c, ConfigErrors& errors) {
  check_sections(root, errors);
  read_scenario(root, c.scenario, errors);
  c.params.tick_s = c.scenario.tick_s();
  TableReader r(root["plant"].as_table(), "plant", errors);
  c.params.substeps = static_cast<int>(r.integer("substeps", c.params.substeps, 1, 100));
  c.params.modal_damping_ratio = r.number("modal_damping_ratio", c.params.modal_damping_ratio, 0.0, 1.0);
  r.numbers("base_pose0", c.base_pose0.data(), 3, -1e3, 1e3);
  r.numbers("eta0_m", c.eta0.data(), 2, -0.5, 0.5);
  c.elbow = static_cast<int>(r.integer("elbow", c.elbow, -1, 1));
  if (c.elbow == 0) errors.add("plant.elbow", "must be -1 or +1");
  c.sj0_m = r.number("sj0_m", c.sj0_m, 0.0, 10.0);
  read_arm_params(r, "arm", c.params.arm, errors);
  {
    GripperParams& g = c.params.gripper;
    TableReader t(r.subtable("gripper"), "plant.gripper", errors);
    g.hook_mass_kg = t.number("hook_mass_kg", g.hook_mass_kg, 1e-4, 1e3);
    g.contact_gap_m = t.number("contact_gap_m", g.contact_gap_m, 0.0, 10.0);
    g.contact_stiffness_N_m = t.number("contact_stiffness_N_m", g.contact_stiffness_N_m, 0.0, 1e8);
    g.contact_damping_Ns_m = t.number("contact_damping_Ns_m", g.contact_damping_Ns_m, 0.0, 1e6);
    g.hook_damping_Ns_m = t.number("hook_damping_Ns_m", g.hook_damping_Ns_m, 0.0, 1e6);
    g.actuator_gain = t.number("actuator_gain", g.actuator_gain, 0.0, 100.0);
    t.finish();
  }
  {
    DisturbanceParams& d = c.params.disturbances;
    TableReader t(r.subtable("disturbances"), "plant.disturbances", errors);
    d.enabled = t.boolean("enabled", d.enabled);
    d.joint_friction_Nm = t.number("joint_friction_Nm", d.joint_friction_Nm, 0.0, 1e3);
    d.joint_harmonic_Nm = t.number("joint_harmonic_Nm", d.joint_harmonic_Nm, 0.0, 1e3);
    d.joint_harmonic_rad_s = t.number("joint_harmonic_rad_s", d.joint_harmonic_rad_s, 0.0, 1e4);
    d.modal_friction_N = t.number("modal_friction_N", d.modal_friction_N, 0.0, 1e3);
    d.sgn_smoothing = t.number("sgn_smoothing", d.sgn_smoothing, 1e-9, 1.0);
    t.finish();
  }
  {
    SensorParams& s = c.sensors;
    TableReader t(r.subtable("sensors"), "plant.sensors", errors);
    s.seed = static_cast<std::uint64_t>(t.integer("seed", static_cast<long>(s.seed), 0, 0x7fffffffffffffffL));
    s.base_pose_noise = t.number("base_pose_noise", s.base_pose_noise, 0.0, 1.0);
    s.base_rate_noise = t.number("base_rate_noise", s.base_rate_noise, 0.0, 1.0);
    s.joint_angle_noise = t.number("joint_angle_noise", s.joint_angle_noise, 0.0, 1.0);
    s.joint_rate_noise = t.number("joint_rate_noise", s.joint_rate_noise, 0.0, 1.0);
    s.modal_noise = t.number("modal_noise", s.modal_noise, 0.0, 1.0);
    s.modal_rate_noise = t.number("modal_rate_noise", s.modal_rate_noise, 0.0, 1.0);
    s.grip_force_noise_N = t.number("grip_force_noise_N", s.grip_force_noise_N, 0.0, 100.0);
    s.hook_noise_m = t.number("hook_noise_m", s.hook_noise_m, 0.0, 1.0);
    s.joint_angle_quantum_rad = t.number("joint_angle_quantum_rad", s.joint_angle_quantum_rad, 0.0, 1.0);
    s.modal_quantum_m = t.number("modal_quantum_m", s.modal_quantum_m, 0.0, 1.0);
    s.grip_force_quantum_N = t.number("grip_force_quantum_N", s.grip_force_quantum_N, 0.0, 100.0);
    t.finish();
  }
  r.finish();
  read_sensor_faults(root, c, errors);
  if (errors.ok()) check_maneuver_reach(c, errors);
  // Stability of the explicit integrator: omega h <= ~0.3 for the stiffest mode (hook contact).
  const double h = c.params.tick_s / c.params.substeps;
  const double w_contact = std::sqrt(c.params.gripper.contact_stiffness_N_m / c.params.gripper.hook_mass_kg);
  if (w_contact * h > 0.5)
    errors.add("plant.substeps", "RK4 step " + std::to_string(h) + " s too long for the contact mode at " +
                                     std::to_string(w_contact) + " rad/s (need omega h <= 0.5)");
}

bool load_plant_config(const std::string& path, PlantConfig& out, ConfigErrors& errors) {
  ConfigDocument doc;
  if (path.empty()) {
    if (!doc.load_string("", errors)) return false;
  } else if (!doc.load_file(path, errors)) {
    return false;
  }
  read_plant_config(doc.root(), out, errors);
  return errors.ok();
}

bool make_initial_state(const PlantConfig& cfg, PlantState& s, std::string& error) {
  const DesiredPose d = desired_pose(cfg.scenario, 0.0);
  const IkResult ik = payload_inverse_kinematics(cfg.params.arm, cfg.base_pose0, d.x, cfg.elbow);
  if (!ik.ok) {
    error = "initial payload pose is out of the arm's reach";
    return false;
  }
  s = PlantState{};
  s.q.head<3>() = cfg.base_pose0;
  s.q.segment<3>(kTh1) = ik.theta;
  s.q.segment<2>(kEta1) = cfg.eta0;
  s.q(kSj) = cfg.sj0_m;
  return true;
}

}  // namespace flexarm
