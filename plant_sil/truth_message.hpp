#pragma once
// The plant's ground truth at a tick as its LCM message (FLEXARM_TRUTH): logged by the
// in-process harness and by the SIL plant, never read by the firmware.

#include <flexarm/plant_truth_t.hpp>

#include "plant.hpp"

namespace flexarm {

inline void to_truth_message(const Plant& plant, const PlantState& s, std::int64_t tick, double t_s,
                             plant_truth_t& m) {
  PlantOutputs po;
  plant.outputs(s, po);
  m.tick = tick;
  m.t_s = t_s;
  for (int i = 0; i < kNqPlant; ++i) {
    m.q[i] = s.q(i);
    m.qd[i] = s.qd(i);
  }
  for (int i = 0; i < 3; ++i) {
    m.payload_pose[i] = po.payload_pose(i);
    m.momentum[i] = po.momentum(i);
  }
  m.contact_force_N = po.contact_force_N;
  m.energy_J = po.kinetic_energy_J + po.potential_energy_J;
  m.work_actuators_J = s.work_actuators_J;
  m.work_nonconservative_J = s.work_nonconservative_J;
}

}  // namespace flexarm
