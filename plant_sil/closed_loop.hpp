#pragma once
// In-process closed loop: the firmware's controller step and the plant in one process, no
// transport, with the tick semantics of docs/model.md §8: sample k is the state at
// t_k, command k is computed from sample k and held over [t_k, t_k+1). This is the
// reference the SIL processes are compared against, bit for bit.

#include "core/control/composite_controller.hpp"
#include "plant_config.hpp"

namespace flexarm {

class ClosedLoop {
 public:
  // Fails (ok() false, error() set) when the initial state is out of reach.
  ClosedLoop(const PlantConfig& plant_cfg, const ControllerParams& ctrl, const AvscGain& gain);

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // One tick: measure sample k, run the controller, advance the plant over [t_k, t_k+1).
  // The sample, command and telemetry of tick k stay readable until the next call.
  void step();

  std::int64_t tick() const { return tick_; }  // ticks completed
  const PlantState& state() const { return state_; }
  const PlantState& state_at_sample() const { return state_k_; }
  const SensorSample& sample() const { return sample_; }
  const ActuatorCommand& command() const { return command_; }
  const ControllerTelemetry& telemetry() const { return telemetry_; }
  const Plant& plant() const { return plant_; }
  const CompositeController& controller() const { return controller_; }
  const PlantConfig& plant_config() const { return plant_cfg_; }

 private:
  PlantConfig plant_cfg_;
  Plant plant_;
  SensorModel sensors_;
  CompositeController controller_;
  ControllerState ctrl_state_;
  PlantState state_, state_k_;
  SensorSample sample_;
  ActuatorCommand command_;
  ControllerTelemetry telemetry_;
  std::int64_t tick_ = 0;
  std::string error_;
};

}  // namespace flexarm
