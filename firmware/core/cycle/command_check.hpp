#pragma once
// The controller's command is checked before it leaves the flight software: every value
// finite and within the limits the controller saturates to. A command that fails can only come
// from a fault in the computation (or its inputs); the mode manager then commands the safe state.

#include <cmath>

#include "core/control/composite_controller.hpp"

namespace flexarm {

inline bool within(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

inline bool command_in_limits(const ActuatorCommand& c, const ControllerParams& p) {
  bool ok = within(c.uj_N, p.grasp.uj_min_N, p.grasp.uj_max_N);
  for (int i = 0; i < 3; ++i) ok = ok && within(c.tau_Nm[i], -p.tau_max_Nm(i), p.tau_max_Nm(i));
  for (int i = 0; i < 2; ++i) ok = ok && within(c.fm_N[i], -p.fm_max_N(i), p.fm_max_N(i));
  return ok;
}

}  // namespace flexarm
