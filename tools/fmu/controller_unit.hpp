#pragma once
// The controller FMU's unit: the flight software's cycle (core/cycle/flight_cycle.hpp: sample
// monitor, modes, controller step, output check and blend), the fourth host of the one cycle
// beside the firmware, the in-process sim and the Cortex-M7 image. doStep(t_k, h) is one tick
// at the control rate: it reads the sample of t_k from the inputs and gives command k, which
// holds over [t_k, t_k+1).

#include <optional>

#include "config/gain_table.hpp"
#include "config/safety_config.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "fmu_unit.hpp"

namespace flexarm::fmu {

class ControllerUnit final : public Unit {
 public:
  ControllerUnit();
  const char* model_identifier() const override { return "flexarm_controller"; }
  const std::vector<Variable>& variables() const override { return vars_; }
  bool configure(const std::string& resources_dir, std::string& err) override;
  // The same from the texts themselves ("" gain: the compiled-in gain, which must be the design's).
  bool configure_text(const std::string& config_text, const std::string& gain_text, std::string& err);
  bool exit_initialization(double start_time, std::string& err) override;
  bool get_float64(std::uint32_t vr, double& v) const override;
  bool get_int32(std::uint32_t vr, std::int32_t& v) const override;
  bool get_boolean(std::uint32_t vr, bool& v) const override;
  bool get_string(std::uint32_t vr, const char*& v) const override;
  bool set_float64(std::uint32_t vr, double v, bool initializing, std::string& err) override;
  bool set_int32(std::uint32_t vr, std::int32_t v, bool initializing, std::string& err) override;
  bool set_boolean(std::uint32_t vr, bool v, bool initializing, std::string& err) override;
  bool set_string(std::uint32_t vr, const char* v, bool initializing, std::string& err) override;
  Status do_step(double t, double h, char* err, std::size_t err_size) override;
  double time() const override { return params_.scenario.tick_time(tick_); }
  double control_period() const override { return params_.scenario.tick_s(); }
  std::unique_ptr<UnitState> save() const override;
  void restore(const UnitState& s) override;

  const CycleOutput& output() const { return out_; }
  const FlightCycle& cycle() const { return *cycle_; }

 private:
  std::vector<Variable> vars_;
  ControllerParams params_;
  SafetyConfig safety_;
  ResolvedGain gain_;
  std::optional<FlightCycle> cycle_;
  CycleInput in_;
  CycleOutput out_;
  ControllerTelemetry tm_;
  std::int64_t tick_ = 0;
  std::string law_, switching_;  // the String parameters' values
};

}  // namespace flexarm::fmu
