#include "config/scenario_config.hpp"

#include <toml++/toml.h>

namespace flexarm {

void read_scenario(const toml::table& root, ScenarioConfig& s, ConfigErrors& errors) {
  TableReader r(root["scenario"].as_table(), "scenario", errors);
  s.name = r.text("name", s.name);
  s.rate_hz = r.number("rate_hz", s.rate_hz, 10.0, 10000.0);
  r.numbers("traj_center", s.traj_center.data(), 3, -100.0, 100.0);
  r.numbers("traj_amplitude", s.traj_amplitude.data(), 3, -10.0, 10.0);
  s.traj_omega_rad_s = r.number("traj_omega_rad_s", s.traj_omega_rad_s, 0.0, 100.0);
  r.finish();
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
