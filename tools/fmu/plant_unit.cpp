#include "plant_unit.hpp"

#include <cmath>
#include <cstdio>

#include "core/control/desired_trajectory.hpp"
#include "core/sample_channels.hpp"
#include "platform/config_reader.hpp"

namespace flexarm::fmu {
namespace {

// The truth outputs: plant_truth_t's fields (lcm_types/plant_truth_t.lcm) and the payload's error.
constexpr std::uint32_t kVrQ = kVrTruth;                 // 9
constexpr std::uint32_t kVrQd = kVrTruth + 9;            // 9
constexpr std::uint32_t kVrPayloadPose = kVrTruth + 18;  // 3
constexpr std::uint32_t kVrPayloadError = kVrTruth + 21; // 3
constexpr std::uint32_t kVrModal = kVrTruth + 24;        // 2
constexpr std::uint32_t kVrContact = kVrTruth + 26;
constexpr std::uint32_t kVrEnergy = kVrTruth + 27;
constexpr std::uint32_t kVrMomentum = kVrTruth + 28;     // 3
constexpr std::uint32_t kVrTruthEnd = kVrTruth + 31;

// The parameters: the carried configuration's values are their start values.
enum : std::uint32_t {
  kPBaseMass = kVrParameter, kPLinkMass0, kPLinkMass1, kPLinkMass2, kPPayloadMass, kPPayloadInertia, kPEI,
  kPDamping, kPDisturbances, kPSeed, kPEnd
};

const char* const kQName[kNqPlant] = {"xb", "yb", "thb", "th1", "th2", "th3", "eta1", "eta2", "sj"};
const char* const kQUnit[kNqPlant] = {"m", "m", "rad", "rad", "rad", "rad", "m", "m", "m"};
const char* const kQdUnit[kNqPlant] = {"m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "m/s", "m/s", "m/s"};

std::vector<Variable> plant_variables() {
  std::vector<Variable> v;
  v.push_back(Variable{"time", kVrTime, VarType::kFloat64, Causality::kIndependent, Variability::kContinuous, "s",
                       "simulation time"});
  add_sample_variables(v, Causality::kOutput);
  add_command_variables(v, Causality::kInput);
  auto out = [&v](std::string name, std::uint32_t vr, const char* unit, std::string what) {
    v.push_back(Variable{std::move(name), vr, VarType::kFloat64, Causality::kOutput, Variability::kContinuous, unit,
                         std::move(what)});
  };
  for (int i = 0; i < kNqPlant; ++i)
    out("truth.q[" + std::to_string(i) + "]", kVrQ + i, kQUnit[i], std::string("true ") + kQName[i] + " at t_k");
  for (int i = 0; i < kNqPlant; ++i)
    out("truth.qd[" + std::to_string(i) + "]", kVrQd + i, kQdUnit[i],
        std::string("true rate of ") + kQName[i] + " at t_k");
  const char* pose_unit[3] = {"m", "m", "rad"};
  const char* pose_name[3] = {"xc", "yc", "thc"};
  for (int i = 0; i < 3; ++i)
    out("truth.payload_pose[" + std::to_string(i) + "]", kVrPayloadPose + i, pose_unit[i],
        std::string("true payload ") + pose_name[i] + " at t_k");
  for (int i = 0; i < 3; ++i)
    out("truth.payload_error[" + std::to_string(i) + "]", kVrPayloadError + i, pose_unit[i],
        std::string("true payload ") + pose_name[i] + " minus the scenario's desired one at t_k");
  for (int i = 0; i < 2; ++i)
    out("truth.modal_coord[" + std::to_string(i) + "]", kVrModal + i, "m",
        std::string("true modal coordinate eta") + std::to_string(i + 1) + " of link 3 at t_k");
  out("truth.contact_force_N", kVrContact, "N", "true hook-payload contact force at t_k");
  out("truth.energy_J", kVrEnergy, "J", "kinetic + elastic + contact-spring energy at t_k");
  const char* mom[3] = {"linear momentum x", "linear momentum y", "angular momentum about the base centre"};
  const char* mom_unit[3] = {"kg.m/s", "kg.m/s", "kg.m2/s"};
  for (int i = 0; i < 3; ++i)
    out("truth.momentum[" + std::to_string(i) + "]", kVrMomentum + i, mom_unit[i], std::string(mom[i]) + " at t_k");
  auto par = [&v](const char* name, std::uint32_t vr, VarType type, const char* unit, const char* what) {
    v.push_back(Variable{name, vr, type, Causality::kParameter, Variability::kFixed, unit, what});
  };
  par("plant.arm.base_mass_kg", kPBaseMass, VarType::kFloat64, "kg", "base mass, > 0");
  par("plant.arm.link_mass_kg[0]", kPLinkMass0, VarType::kFloat64, "kg", "link 1 mass, > 0");
  par("plant.arm.link_mass_kg[1]", kPLinkMass1, VarType::kFloat64, "kg", "link 2 mass, > 0");
  par("plant.arm.link_mass_kg[2]", kPLinkMass2, VarType::kFloat64, "kg", "link 3 (flexible) mass, > 0");
  par("plant.arm.payload_mass_kg", kPPayloadMass, VarType::kFloat64, "kg", "payload mass, > 0");
  par("plant.arm.payload_inertia_kgm2", kPPayloadInertia, VarType::kFloat64, "kg.m2", "payload inertia, > 0");
  par("plant.arm.link3_EI_Nm2", kPEI, VarType::kFloat64, "N.m2", "bending stiffness of link 3, > 0");
  par("plant.modal_damping_ratio", kPDamping, VarType::kFloat64, "", "damping ratio of both modes, in [0, 1)");
  par("plant.disturbances.enabled", kPDisturbances, VarType::kBoolean, "", "joint and modal disturbances on");
  par("plant.sensors.seed", kPSeed, VarType::kInt32, "", "sensor noise seed, >= 0");
  return v;
}

class PlantSnapshot final : public UnitState {
 public:
  PlantState state;
  PlantInput input;
  SensorSample sample;
  std::int64_t tick;
  std::optional<SensorModel> sensors;
};

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

PlantUnit::PlantUnit() : vars_(plant_variables()) {}

bool PlantUnit::configure(const std::string& resources_dir, std::string& err) {
  std::string text;
  if (!read_resource(resources_dir, "config.toml", false, text, err)) return false;
  return configure_text(text, err);
}

bool PlantUnit::configure_text(const std::string& config_text, std::string& err) {
  ConfigDocument doc;
  ConfigErrors errors;
  if (doc.load_string(config_text, errors, "resources/config.toml")) read_plant_config(doc.root(), cfg_, errors);
  if (!errors.ok()) {
    err = "the FMU's configuration (resources/config.toml):\n" + errors.joined();
    return false;
  }
  seed_ = static_cast<std::int32_t>(cfg_.sensors.seed);
  if (cfg_.sensors.seed > 0x7fffffffu) {
    err = "plant.sensors.seed: the FMU's parameter is an Int32; the configuration's seed is larger";
    return false;
  }
  token_ = instantiation_token(model_identifier(), config_text, "");
  return true;
}

double* PlantUnit::parameter(std::uint32_t vr) {
  ArmParams& a = cfg_.params.arm;
  switch (vr) {
    case kPBaseMass: return &a.base_mass_kg;
    case kPLinkMass0: return &a.link_mass_kg[0];
    case kPLinkMass1: return &a.link_mass_kg[1];
    case kPLinkMass2: return &a.link_mass_kg[2];
    case kPPayloadMass: return &a.payload_mass_kg;
    case kPPayloadInertia: return &a.payload_inertia_kgm2;
    case kPEI: return &a.link3_EI_Nm2;
    case kPDamping: return &cfg_.params.modal_damping_ratio;
    default: return nullptr;
  }
}

bool PlantUnit::exit_initialization(double start_time, std::string& err) {
  if (start_time != 0.0) {
    err = "the plant starts at t = 0 (the scenario's initial state); startTime " + std::to_string(start_time);
    return false;
  }
  cfg_.sensors.seed = static_cast<std::uint64_t>(seed_);
  plant_.emplace(cfg_.params);
  sensors_.emplace(cfg_.sensors);
  if (!make_initial_state(cfg_, state_, err)) return false;
  tick_ = 0;
  input_ = PlantInput{};
  measure();
  initialized_ = true;
  return true;
}

void PlantUnit::measure() {
  sensors_->measure(*plant_, state_, tick_, cfg_.scenario.tick_time(tick_), sample_);
  outputs_fresh_ = false;
}

const PlantOutputs& PlantUnit::outputs() const {
  if (!outputs_fresh_ && plant_) {
    plant_->outputs(state_, outputs_);  // energy and momentum need the mass matrix: only when read
    outputs_fresh_ = true;
  }
  return outputs_;
}

bool PlantUnit::get_float64(std::uint32_t vr, double& v) const {
  if (vr == kVrTime) {
    v = time();
  } else if (vr >= kVrSample && vr < kVrSample + kSampleChannels) {
    v = sample_channels(sample_)[vr - kVrSample];
  } else if (vr >= kVrCommand && vr < kVrCommand + kVrCommandCount) {
    const std::uint32_t i = vr - kVrCommand;
    v = i < 3 ? input_.tau_Nm(i) : (i < 5 ? input_.fm_N(i - 3) : input_.uj_N);
  } else if (vr >= kVrQ && vr < kVrQd) {
    v = state_.q(vr - kVrQ);
  } else if (vr >= kVrQd && vr < kVrPayloadPose) {
    v = state_.qd(vr - kVrQd);
  } else if (vr >= kVrPayloadPose && vr < kVrPayloadError) {
    v = outputs().payload_pose(vr - kVrPayloadPose);
  } else if (vr >= kVrPayloadError && vr < kVrModal) {
    const int i = static_cast<int>(vr - kVrPayloadError);
    v = outputs().payload_pose(i) - desired_pose(cfg_.scenario, time()).x(i);
  } else if (vr >= kVrModal && vr < kVrContact) {
    v = state_.q(6 + static_cast<int>(vr - kVrModal));
  } else if (vr == kVrContact) {
    v = outputs().contact_force_N;
  } else if (vr == kVrEnergy) {
    v = outputs().kinetic_energy_J + outputs().potential_energy_J;
  } else if (vr >= kVrMomentum && vr < kVrTruthEnd) {
    v = outputs().momentum(vr - kVrMomentum);
  } else if (const double* p = const_cast<PlantUnit*>(this)->parameter(vr)) {
    v = *p;
  } else {
    return false;
  }
  return true;
}

bool PlantUnit::get_int32(std::uint32_t vr, std::int32_t& v) const {
  if (vr != kPSeed) return false;
  v = seed_;
  return true;
}

bool PlantUnit::get_boolean(std::uint32_t vr, bool& v) const {
  if (vr != kPDisturbances) return false;
  v = cfg_.params.disturbances.enabled;
  return true;
}

namespace {
bool parameter_settable(std::uint32_t vr, bool initializing, std::string& err) {
  if (initializing) return true;
  err = "value reference " + std::to_string(vr) + " is a fixed parameter: set it before exitInitializationMode";
  return false;
}
}  // namespace

bool PlantUnit::set_float64(std::uint32_t vr, double v, bool initializing, std::string& err) {
  if (vr >= kVrCommand && vr < kVrCommand + kVrCommandCount) {
    const std::uint32_t i = vr - kVrCommand;
    if (!std::isfinite(v)) {
      err = "input " + vars_[0].name;  // replaced below with the variable's own name
      for (const Variable& x : vars_)
        if (x.vr == vr) err = "input " + x.name + " = " + std::to_string(v) + ": the actuators apply finite inputs only";
      return false;
    }
    if (i < 3) input_.tau_Nm(i) = v;
    else if (i < 5) input_.fm_N(i - 3) = v;
    else input_.uj_N = v;
    return true;
  }
  double* p = parameter(vr);
  if (p == nullptr) {
    err = "value reference " + std::to_string(vr) + " is no Float64 input or parameter of " + model_identifier();
    return false;
  }
  if (!parameter_settable(vr, initializing, err)) return false;
  const bool ok = vr == kPDamping ? (std::isfinite(v) && v >= 0.0 && v < 1.0) : finite_positive(v);
  if (!ok) {
    for (const Variable& x : vars_)
      if (x.vr == vr) err = x.name + " = " + std::to_string(v) + ": out of its domain (" + x.description + ")";
    return false;
  }
  *p = v;
  return true;
}

bool PlantUnit::set_int32(std::uint32_t vr, std::int32_t v, bool initializing, std::string& err) {
  if (vr != kPSeed) {
    err = "value reference " + std::to_string(vr) + " is no Int32 parameter of " + model_identifier();
    return false;
  }
  if (!parameter_settable(vr, initializing, err)) return false;
  if (v < 0) {
    err = "plant.sensors.seed = " + std::to_string(v) + ": must be >= 0";
    return false;
  }
  seed_ = v;
  return true;
}

bool PlantUnit::set_boolean(std::uint32_t vr, bool v, bool initializing, std::string& err) {
  if (vr != kPDisturbances) {
    err = "value reference " + std::to_string(vr) + " is no Boolean parameter of " + model_identifier();
    return false;
  }
  if (!parameter_settable(vr, initializing, err)) return false;
  cfg_.params.disturbances.enabled = v;
  return true;
}

bool PlantUnit::set_string(std::uint32_t vr, const char*, bool, std::string& err) {
  err = "value reference " + std::to_string(vr) + ": " + model_identifier() + " has no String variable";
  return false;
}

Status PlantUnit::do_step(double t, double h, char* err, std::size_t err_size) {
  const double period = cfg_.scenario.tick_s();
  const double ticks = h / period;
  const long long n = std::llround(ticks);
  if (!(n >= 1 && std::fabs(ticks - static_cast<double>(n)) <= 1e-6)) {
    std::snprintf(err, err_size, "communication step %.17g s is not a whole number of plant steps of %.17g s", h,
                  period);
    return Status::kError;
  }
  if (!(std::fabs(t - time()) <= 1e-6 * period)) {
    std::snprintf(err, err_size, "doStep at t = %.17g s: the plant is at t = %.17g s", t, time());
    return Status::kError;
  }
  for (long long i = 0; i < n; ++i) {
    plant_->step(state_, input_, tick_);
    ++tick_;
    measure();
  }
  for (int i = 0; i < kNqPlant; ++i) {
    if (!std::isfinite(state_.q(i)) || !std::isfinite(state_.qd(i))) {
      std::snprintf(err, err_size, "the plant diverged at t = %.17g s (%s not finite)", time(), kQName[i]);
      return Status::kError;
    }
  }
  return Status::kOk;
}

std::unique_ptr<UnitState> PlantUnit::save() const {
  auto s = std::make_unique<PlantSnapshot>();
  s->state = state_;
  s->input = input_;
  s->sample = sample_;
  s->tick = tick_;
  s->sensors = sensors_;
  return s;
}

void PlantUnit::restore(const UnitState& u) {
  const auto& s = static_cast<const PlantSnapshot&>(u);
  state_ = s.state;
  input_ = s.input;
  sample_ = s.sample;
  outputs_fresh_ = false;
  tick_ = s.tick;
  sensors_ = s.sensors;
}

}  // namespace flexarm::fmu
