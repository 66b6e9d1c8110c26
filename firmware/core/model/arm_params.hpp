#pragma once
// Physical parameters of the free-floating base + 3-link arm (link 3 flexible) + payload.
// Defaults are Table 1 of the paper with the decisions of docs/model.md §1:
// joint 1 on the base's +y rim, rods of uniform density, Table 1's I_i as extra hub inertia.
// SI units throughout.

namespace flexarm {

struct ArmParams {
  double base_mass_kg = 2000.0;
  double base_inertia_kgm2 = 100.0;
  double base_radius_m = 1.5;  // joint 1 sits at R(thb) * (0, base_radius)
  double link_mass_kg[3] = {2.0, 2.0, 2.0};
  double link_length_m[3] = {2.0, 2.0, 2.0};
  double hub_inertia_kgm2[3] = {1.2, 1.2, 0.2};  // Table 1 I_i, on top of the rod's m L^2 / 12
  double link3_EI_Nm2 = 200.0;
  double payload_mass_kg = 20.0;
  double payload_inertia_kgm2 = 15.0;
  double payload_radius_m = 0.5;  // payload centre = tip + radius * e3
};

// Damping ratio zeta of each assumed mode of link 3 (modal mass 1): the truth model's and,
// by default, the controller's nominal value.
inline constexpr double kModalDampingRatio = 0.005;

}  // namespace flexarm
