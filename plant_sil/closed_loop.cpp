#include "closed_loop.hpp"

namespace flexarm {

ClosedLoop::ClosedLoop(const PlantConfig& plant_cfg, const ControllerParams& ctrl, const AvscGain& gain)
    : plant_cfg_(plant_cfg), plant_(plant_cfg.params), sensors_(plant_cfg.sensors), controller_(ctrl, gain) {
  if (!make_initial_state(plant_cfg_, state_, error_) && error_.empty()) error_ = "initial state";
}

void ClosedLoop::step() {
  const std::int64_t k = tick_;
  state_k_ = state_;
  sensors_.measure(plant_, state_, k, plant_cfg_.scenario.tick_time(k), sample_);
  controller_.step(ctrl_state_, sample_, command_, telemetry_);
  plant_.step(state_, to_plant_input(command_), k);
  ++tick_;
}

}  // namespace flexarm
