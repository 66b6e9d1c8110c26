#include "closed_loop.hpp"

namespace flexarm {

ClosedLoop::ClosedLoop(const PlantConfig& plant_cfg, const ControllerParams& ctrl, const AvscGain& gain,
                       const SafetyPolicy& safety)
    : plant_cfg_(plant_cfg),
      plant_(plant_cfg.params),
      sensors_(plant_cfg.sensors),
      cycle_(ctrl, gain, safety) {
  if (!make_initial_state(plant_cfg_, state_, error_) && error_.empty()) error_ = "initial state";
}

void ClosedLoop::step() {
  const std::int64_t k = tick_;
  state_k_ = state_;
  sensors_.measure(plant_, state_, k, plant_cfg_.scenario.tick_time(k), sample_);
  in_.tick = k;
  in_.data = CycleInput::Data::kSample;
  in_.sample = sample_;
  in_.age = DataAge{true, k, false};  // in process every sample is whole and of its tick
  plant_.step(state_, to_plant_input(cycle_.step(in_).command), k);
  ++tick_;
}

}  // namespace flexarm
