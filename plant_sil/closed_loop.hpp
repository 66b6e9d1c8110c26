#pragma once
// In-process closed loop: the flight software's cycle (core/cycle/flight_cycle.hpp: monitor,
// modes, controller step, output check) and the plant in one process, no transport, with the
// tick semantics of docs/model.md §8: sample k is the state at t_k, command k is computed from
// sample k and held over [t_k, t_k+1). Every sample arrives, complete and on time; what the
// cycle does with an implausible one is what the firmware does. This is the reference the SIL
// processes are compared against, bit for bit.

#include "core/cycle/flight_cycle.hpp"
#include "plant_config.hpp"

namespace flexarm {

class ClosedLoop {
 public:
  // Fails (ok() false, error() set) when the initial state is out of reach.
  // safety: the cycle's policy and limits ([safety]; the defaults when not given).
  ClosedLoop(const PlantConfig& plant_cfg, const ControllerParams& ctrl, const AvscGain& gain,
             const SafetyPolicy& safety = SafetyPolicy{});

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // One tick: measure sample k, run the flight cycle, advance the plant over [t_k, t_k+1).
  // The sample, the cycle's output and telemetry of tick k stay readable until the next call.
  void step();

  std::int64_t tick() const { return tick_; }  // ticks completed
  const PlantState& state() const { return state_; }
  const PlantState& state_at_sample() const { return state_k_; }
  const SensorSample& sample() const { return sample_; }
  const ActuatorCommand& command() const { return cycle_.output().command; }
  // The cycle's output of the last tick: its mode events, whether the controller ran.
  const CycleOutput& output() const { return cycle_.output(); }
  // The controller's record of the last tick that ran it (output().controller_ran).
  const ControllerTelemetry& telemetry() const { return cycle_.telemetry(); }
  const FlightCycle& cycle() const { return cycle_; }
  const Plant& plant() const { return plant_; }
  const PlantConfig& plant_config() const { return plant_cfg_; }

 private:
  PlantConfig plant_cfg_;
  Plant plant_;
  SensorModel sensors_;
  FlightCycle cycle_;
  CycleInput in_;
  PlantState state_, state_k_;
  SensorSample sample_;
  std::int64_t tick_ = 0;
  std::string error_;
};

}  // namespace flexarm
