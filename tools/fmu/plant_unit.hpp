#pragma once
// The plant FMU's unit: the SIL's truth model (plant_sil/plant.hpp, RK4 with its substeps per
// control period), its sensors (plant_sil/sensors.hpp, the carried [plant.sensors] and
// [[faults.sensor]]) and the truth outputs, stepped by whole control periods with the inputs
// held: doStep(t_k, n h) is n plant ticks, each as Plant::step of flexarm sim.

#include <optional>

#include "fmu_unit.hpp"
#include "plant.hpp"
#include "plant_config.hpp"
#include "sensors.hpp"

namespace flexarm::fmu {

class PlantUnit final : public Unit {
 public:
  PlantUnit();
  const char* model_identifier() const override { return "flexarm_plant"; }
  const std::vector<Variable>& variables() const override { return vars_; }
  bool configure(const std::string& resources_dir, std::string& err) override;
  // The same from the texts themselves (tests, the model description writer).
  bool configure_text(const std::string& config_text, std::string& err);
  bool exit_initialization(double start_time, std::string& err) override;
  bool get_float64(std::uint32_t vr, double& v) const override;
  bool get_int32(std::uint32_t vr, std::int32_t& v) const override;
  bool get_boolean(std::uint32_t vr, bool& v) const override;
  bool get_string(std::uint32_t, const char*&) const override { return false; }
  bool set_float64(std::uint32_t vr, double v, bool initializing, std::string& err) override;
  bool set_int32(std::uint32_t vr, std::int32_t v, bool initializing, std::string& err) override;
  bool set_boolean(std::uint32_t vr, bool v, bool initializing, std::string& err) override;
  bool set_string(std::uint32_t vr, const char*, bool, std::string& err) override;
  Status do_step(double t, double h, char* err, std::size_t err_size) override;
  double time() const override { return cfg_.scenario.tick_time(tick_); }
  double control_period() const override { return cfg_.scenario.tick_s(); }
  std::unique_ptr<UnitState> save() const override;
  void restore(const UnitState& s) override;

  const PlantState& state() const { return state_; }
  std::int64_t tick() const { return tick_; }

 private:
  void measure();
  const PlantOutputs& outputs() const;
  double* parameter(std::uint32_t vr);

  std::vector<Variable> vars_;
  PlantConfig cfg_;
  std::optional<Plant> plant_;
  std::optional<SensorModel> sensors_;
  PlantState state_;
  PlantInput input_;
  SensorSample sample_;
  mutable PlantOutputs outputs_{};  // of tick_, computed when a truth output is first read
  mutable bool outputs_fresh_ = false;
  std::int64_t tick_ = 0;
  bool initialized_ = false;
  std::int32_t seed_ = 1;
};

}  // namespace flexarm::fmu
