#include "config/scenario_config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/control/desired_trajectory.hpp"

namespace flexarm {

namespace {

const char* const kKindNames[] = {"hold", "min_jerk", "line", "sinusoid"};
constexpr double kMaxSegmentS = 3600.0;
constexpr double kMaxOmega = 100.0;
// A sinusoid's phase counts from its own start: w tau stays within the core's trig domain.
static_assert(kMaxOmega * kMaxSegmentS < reproducible::kTrigMax, "the sinusoid's phase within sincos' domain");
constexpr double kContinuityTol = 1e-9;  // [m, rad]: a pose written twice, as the reader would

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

void read_limits(TableReader& parent, ManeuverLimits& l, ConfigErrors& errors) {
  TableReader r(parent.subtable("limits"), parent.path() + ".limits", errors);
  l.speed_mps = r.number("speed_mps", l.speed_mps, 1e-6, 100.0);
  l.rate_rad_s = r.number("rate_rad_s", l.rate_rad_s, 1e-6, 100.0);
  l.accel_mps2 = r.number("accel_mps2", l.accel_mps2, 1e-6, 1000.0);
  l.angular_accel_rad_s2 = r.number("angular_accel_rad_s2", l.angular_accel_rad_s2, 1e-6, 1000.0);
  l.reach_margin_rad = r.number("reach_margin_rad", l.reach_margin_rad, 0.0, 1.5);
  r.finish();
}

// Peak speed and acceleration of a segment, (position [m/s, m/s^2], angle [rad/s, rad/s^2]),
// analytic: min_jerk 15/8 |d|/T and 10/sqrt(3) |d|/T^2; line |d|/(T-b) and that / b; sinusoid
// |a| w and |a| w^2 (per axis pair).
struct Peaks {
  double speed, rate, accel, angular_accel;
};
Peaks peaks(const Segment& g) {
  const double T = g.duration_s;
  const Eigen::Vector3d d = g.to - g.from;
  const double lin = d.head<2>().norm(), ang = std::fabs(d(2));
  switch (g.kind) {
    case SegmentKind::kHold: return {0, 0, 0, 0};
    case SegmentKind::kMinJerk: {
      const double v = 15.0 / 8.0 / T, a = 10.0 / std::sqrt(3.0) / (T * T);
      return {v * lin, v * ang, a * lin, a * ang};
    }
    case SegmentKind::kLine: {
      const double v = 1.0 / (T - g.blend_s), a = v / g.blend_s;
      return {v * lin, v * ang, a * lin, a * ang};
    }
    case SegmentKind::kSinusoid: {
      const double w = g.omega_rad_s, al = g.to.head<2>().norm(), aa = std::fabs(g.to(2));
      return {al * w, aa * w, al * w * w, aa * w * w};
    }
  }
  return {0, 0, 0, 0};
}

void read_segments(const toml::table& scenario, ScenarioConfig& s, ConfigErrors& errors) {
  const toml::node* list = scenario.get("segment");
  if (list == nullptr) return;
  const toml::array* arr = list->as_array();
  if (arr == nullptr) return errors.add("scenario.segment", "expected an array of tables [[scenario.segment]]");
  if (arr->empty()) return errors.add("scenario.segment", "a maneuver has at least one segment");
  if (arr->size() > static_cast<std::size_t>(kMaxSegments))
    return errors.add("scenario.segment", "at most " + std::to_string(kMaxSegments) + " segments, not " +
                                              std::to_string(arr->size()));
  Maneuver& m = s.maneuver;
  Eigen::Vector3d pose = s.start_pose;
  double t = 0.0;
  const std::vector<std::string> kinds(std::begin(kKindNames), std::end(kKindNames));
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string path = "scenario.segment[" + std::to_string(i) + "]";
    const toml::table* tt = (*arr)[i].as_table();
    if (tt == nullptr) {
      errors.add(path, "expected a table");
      continue;
    }
    TableReader r(tt, path, errors);
    Segment g;
    const std::string kind = r.choice("kind", "hold", kinds);
    for (std::size_t k = 0; k < kinds.size(); ++k)
      if (kind == kinds[k]) g.kind = static_cast<SegmentKind>(k);
    g.start_s = t;
    g.duration_s = r.number("duration_s", 1.0, 1.0 / s.rate_hz, kMaxSegmentS);
    g.from = pose;
    if (g.kind == SegmentKind::kMinJerk || g.kind == SegmentKind::kLine) {
      g.to = pose;
      r.numbers("to", g.to.data(), 3, -100.0, 100.0);
    }
    if (g.kind == SegmentKind::kLine) g.blend_s = r.number("blend_s", std::min(0.5, g.duration_s / 4.0), 1.0 / s.rate_hz, kMaxSegmentS);
    if (g.kind == SegmentKind::kSinusoid) {
      g.from = s.traj_center;
      g.to = s.traj_amplitude;
      r.numbers("center", g.from.data(), 3, -100.0, 100.0);
      r.numbers("amplitude", g.to.data(), 3, -10.0, 10.0);
      g.omega_rad_s = r.number("omega_rad_s", s.traj_omega_rad_s, 0.0, kMaxOmega);
    }
    r.finish();
    m.segments[m.count++] = g;
    const std::string where = segment_where(s, static_cast<int>(i));
    if (g.kind == SegmentKind::kLine && !(g.blend_s <= 0.5 * g.duration_s))
      errors.add(where, "blend_s " + fmt(g.blend_s) + " s: at most half the duration (" + fmt(g.duration_s) + " s)");
    if (g.kind == SegmentKind::kSinusoid) {
      const Eigen::Vector3d first = sinusoid_pose(g.from, g.to, g.omega_rad_s, 0.0).x;
      if ((first - pose).cwiseAbs().maxCoeff() > kContinuityTol)
        errors.add(where, "starts at (" + fmt(first(0)) + ", " + fmt(first(1)) + ", " + fmt(first(2)) +
                              "), not where the maneuver is at t = " + fmt(t) + " s (" + fmt(pose(0)) + ", " +
                              fmt(pose(1)) + ", " + fmt(pose(2)) + "): centre + amplitude (x, phi) must be it");
    }
    // A kind that starts at rest after one that ends moving: a velocity jump.
    if (g.kind != SegmentKind::kSinusoid && i > 0) {
      const Segment& prev = m.segments[i - 1];
      if (prev.kind == SegmentKind::kSinusoid) {
        const Eigen::Vector3d v = segment_pose(prev, prev.duration_s).xd;
        if (v.cwiseAbs().maxCoeff() > 1e-9)
          errors.add(where, std::string(kKindNames[static_cast<int>(g.kind)]) + " starts at rest at t = " + fmt(t) +
                                " s, but the sinusoid before it ends moving (" + fmt(v.head<2>().norm()) +
                                " m/s): end the sinusoid where its velocity is zero, or hold");
      }
    }
    const Peaks p = peaks(g);
    const ManeuverLimits& l = s.limits;
    const std::pair<double, double> checks[] = {{p.speed, l.speed_mps}, {p.rate, l.rate_rad_s},
                                                 {p.accel, l.accel_mps2}, {p.angular_accel, l.angular_accel_rad_s2}};
    const char* names[] = {"speed", "angular rate", "acceleration", "angular acceleration"};
    const char* units[] = {"m/s", "rad/s", "m/s^2", "rad/s^2"};
    const char* keys[] = {"speed_mps", "rate_rad_s", "accel_mps2", "angular_accel_rad_s2"};
    for (int c = 0; c < 4; ++c)
      if (checks[c].first > checks[c].second)
        errors.add(where, std::string("peak ") + names[c] + " " + fmt(checks[c].first) + " " + units[c] +
                              " above [scenario.limits] " + keys[c] + " = " + fmt(checks[c].second) +
                              " (a longer duration_s lowers it)");
    pose = segment_end(g);
    t += g.duration_s;
  }
}

}  // namespace

std::string segment_where(const ScenarioParams& s, int i) {
  const Segment& g = s.maneuver.segments[i];
  return "scenario.segment[" + std::to_string(i) + "] (" + kKindNames[static_cast<int>(g.kind)] + " from t = " +
         fmt(g.start_s) + " s)";
}

void read_scenario(const toml::table& root, ScenarioConfig& s, ConfigErrors& errors) {
  const toml::table* table = root["scenario"].as_table();
  TableReader r(table, "scenario", errors);
  s.name = r.text("name", s.name);
  s.rate_hz = r.number("rate_hz", s.rate_hz, 10.0, 10000.0);
  const bool segments = table != nullptr && table->get("segment") != nullptr;
  const bool circle = table != nullptr && (table->get("traj_center") || table->get("traj_amplitude") ||
                                           table->get("traj_omega_rad_s"));
  if (segments && circle)
    errors.add("scenario", "traj_center / traj_amplitude / traj_omega_rad_s (the paper's circle) and "
                           "[[scenario.segment]] (a maneuver) exclude each other: write the circle as one segment "
                           "kind = \"sinusoid\" with center, amplitude, omega_rad_s");
  r.numbers("traj_center", s.traj_center.data(), 3, -100.0, 100.0);
  r.numbers("traj_amplitude", s.traj_amplitude.data(), 3, -10.0, 10.0);
  s.traj_omega_rad_s = r.number("traj_omega_rad_s", s.traj_omega_rad_s, 0.0, 100.0);
  // A maneuver starts at start_pose (default: where the paper's circle starts, c + a (1, 0, 1)).
  s.start_pose = sinusoid_pose(s.traj_center, s.traj_amplitude, s.traj_omega_rad_s, 0.0).x;
  if (segments) {
    r.numbers("start_pose", s.start_pose.data(), 3, -100.0, 100.0);
  } else {  // not a key of the circle (config/paper.toml states every key the circle has)
    if (table != nullptr && table->get("start_pose") != nullptr)
      errors.add("scenario.start_pose", "only with [[scenario.segment]] (the circle starts where it starts)");
    r.elsewhere("start_pose");
  }
  read_limits(r, s.limits, errors);
  r.elsewhere("segment");
  r.finish();
  s.maneuver = Maneuver{};
  if (segments && !circle && table != nullptr) read_segments(*table, s, errors);
}

void read_arm_params(TableReader& parent, const char* key, ArmParams& a, ConfigErrors& errors) {
  TableReader r(parent.subtable(key), parent.path() + "." + key, errors);
  constexpr double kBig = 1e9;
  a.base_mass_kg = r.number("base_mass_kg", a.base_mass_kg, 1e-3, kBig);
  a.base_inertia_kgm2 = r.number("base_inertia_kgm2", a.base_inertia_kgm2, 1e-6, kBig);
  a.base_radius_m = r.number("base_radius_m", a.base_radius_m, 0.0, 100.0);
  r.numbers("link_mass_kg", a.link_mass_kg, 3, 1e-3, kBig);
  r.numbers("link_length_m", a.link_length_m, 3, 1e-2, 100.0);
  r.numbers("hub_inertia_kgm2", a.hub_inertia_kgm2, 3, 0.0, kBig);
  a.link3_EI_Nm2 = r.number("link3_EI_Nm2", a.link3_EI_Nm2, 1e-3, 1e12);
  a.payload_mass_kg = r.number("payload_mass_kg", a.payload_mass_kg, 1e-3, kBig);
  a.payload_inertia_kgm2 = r.number("payload_inertia_kgm2", a.payload_inertia_kgm2, 1e-6, kBig);
  a.payload_radius_m = r.number("payload_radius_m", a.payload_radius_m, 0.0, 100.0);
  r.finish();
}

}  // namespace flexarm
