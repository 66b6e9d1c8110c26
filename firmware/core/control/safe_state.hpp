#pragma once
// The safe actuator state (the design decision recorded in docs/model.md, "Safe state"):
// zero joint torques, zero modal actuator forces, and the gripper keeps its squeeze, so the
// payload is never released. One definition for the flight computer, the arm's actuator
// nodes and the SIL plant.

#include <cstdint>

#include "core/interfaces.hpp"

namespace flexarm {

// Command of tick k (t_s = k / rate_hz) in the safe state with the given squeeze [N].
inline ActuatorCommand safe_command(std::int64_t k, double rate_hz, double squeeze_N) {
  ActuatorCommand c;
  c.tick = k;
  c.t_s = static_cast<double>(k) / rate_hz;
  c.uj_N = squeeze_N;
  c.mode = ActuatorMode::kSafe;
  return c;
}

}  // namespace flexarm
