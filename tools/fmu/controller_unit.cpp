#include "controller_unit.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "config/controller_config.hpp"
#include "core/sample_channels.hpp"
#include "platform/config_reader.hpp"

namespace flexarm::fmu {
namespace {

constexpr std::uint32_t kVrMode = kVrCommand + kVrCommandCount;  // Int32: core/cycle/mode_manager.hpp Mode
constexpr std::uint32_t kVrXcDes = kVrTelemetry;                  // 3
constexpr std::uint32_t kVrErr = kVrTelemetry + 3;                // 3
constexpr std::uint32_t kVrS = kVrTelemetry + 6;                  // 3
constexpr std::uint32_t kVrTauAvsc = kVrTelemetry + 9;            // 3
constexpr std::uint32_t kVrSaturated = kVrTelemetry + 12;         // Int32
constexpr std::uint32_t kVrControllerRan = kVrTelemetry + 13;     // Boolean
enum : std::uint32_t { kPLaw = kVrParameter, kPSwitching, kPAvsc };

std::vector<Variable> controller_variables() {
  std::vector<Variable> v;
  v.push_back(Variable{"time", kVrTime, VarType::kFloat64, Causality::kIndependent, Variability::kContinuous, "s",
                       "simulation time"});
  add_sample_variables(v, Causality::kInput);
  add_command_variables(v, Causality::kOutput);
  v.push_back(Variable{"mode", kVrMode, VarType::kInt32, Causality::kOutput, Variability::kDiscrete, "",
                       "the flight software's mode after tick k: 0 normal, 1 hold, 2 safe, 3 recovering"});
  auto out3 = [&v](const char* field, std::uint32_t vr, const char* what) {
    const char* units[3] = {"m", "m", "rad"};
    for (std::uint32_t i = 0; i < 3; ++i)
      v.push_back(Variable{std::string("telemetry.") + field + "[" + std::to_string(i) + "]", vr + i,
                           VarType::kFloat64, Causality::kOutput, Variability::kDiscrete,
                           std::strcmp(field, "tau_avsc") == 0 ? "N.m" : (std::strcmp(field, "s") == 0 ? "" : units[i]),
                           std::string(what) + ", of the last tick the controller ran"});
  };
  out3("xc_des", kVrXcDes, "the desired payload pose");
  out3("err", kVrErr, "the payload pose error (estimate minus desired)");
  out3("s", kVrS, "the sliding variable");
  out3("tau_avsc", kVrTauAvsc, "the AVSC part of the joint torques");
  v.push_back(Variable{"telemetry.saturated", kVrSaturated, VarType::kInt32, Causality::kOutput,
                       Variability::kDiscrete, "", "saturated outputs, bit i: tau_i (0-2), fm_i (3-4), uj (5)"});
  v.push_back(Variable{"telemetry.controller_ran", kVrControllerRan, VarType::kBoolean, Causality::kOutput,
                       Variability::kDiscrete, "", "the controller stepped at tick k (else held or safe)"});
  v.push_back(Variable{"controller.law", kPLaw, VarType::kString, Causality::kParameter, Variability::kFixed, "",
                       "tracking law: ntsmc | smc"});
  v.push_back(Variable{"controller.switching", kPSwitching, VarType::kString, Causality::kParameter,
                       Variability::kFixed, "", "switching term: fuzzy | sat | sgn"});
  v.push_back(Variable{"controller.avsc", kPAvsc, VarType::kBoolean, Causality::kParameter, Variability::kFixed, "",
                       "active vibration suppression on (the carried gain) or off"});
  return v;
}

class ControllerSnapshot final : public UnitState {
 public:
  std::optional<FlightCycle> cycle;
  CycleInput in;
  CycleOutput out;
  ControllerTelemetry tm;
  std::int64_t tick;
};

const char* law_name(TrackingLaw l) { return l == TrackingLaw::kSmc ? "smc" : "ntsmc"; }
const char* switching_name(SwitchingKind k) {
  return k == SwitchingKind::kSgn ? "sgn" : (k == SwitchingKind::kSat ? "sat" : "fuzzy");
}
const char* mode_name(Mode m) { return to_string(m); }

}  // namespace

ControllerUnit::ControllerUnit() : vars_(controller_variables()) {}

bool ControllerUnit::configure(const std::string& resources_dir, std::string& err) {
  std::string config, gain;
  if (!read_resource(resources_dir, "config.toml", false, config, err)) return false;
  if (!read_resource(resources_dir, "avsc_gain.json", true, gain, err)) return false;
  return configure_text(config, gain, err);
}

bool ControllerUnit::configure_text(const std::string& config_text, const std::string& gain_text, std::string& err) {
  ConfigDocument doc;
  ConfigErrors errors;
  if (doc.load_string(config_text, errors, "resources/config.toml")) {
    read_controller_config(doc.root(), params_, errors);
    read_safety_config(doc.root(), safety_, errors);
    if (errors.ok()) {
      if (gain_text.empty()) resolve_avsc_gain(params_, "", gain_, errors);
      else resolve_avsc_gain_text(params_, gain_text, "resources/avsc_gain.json", gain_, errors);
    }
  }
  if (!errors.ok()) {
    err = "the FMU's configuration (resources/config.toml, avsc_gain.json):\n" + errors.joined();
    return false;
  }
  law_ = law_name(params_.law);
  switching_ = switching_name(params_.switching.kind);
  token_ = instantiation_token(model_identifier(), config_text, gain_text);
  return true;
}

bool ControllerUnit::exit_initialization(double start_time, std::string& err) {
  if (start_time != 0.0) {
    err = "the flight software starts at tick 0 (t = 0); startTime " + std::to_string(start_time);
    return false;
  }
  if (!apply_controller_override(params_, "controller", law_) ||
      !apply_controller_override(params_, "switching", switching_)) {
    err = "controller.law / controller.switching: not a choice";  // set_string refuses them first
    return false;
  }
  cycle_.emplace(params_, gain_.gain, safety_);
  tick_ = 0;
  out_ = CycleOutput{};
  tm_ = ControllerTelemetry{};
  in_ = CycleInput{};
  return true;
}

bool ControllerUnit::get_float64(std::uint32_t vr, double& v) const {
  if (vr == kVrTime) {
    v = time();
  } else if (vr >= kVrSample && vr < kVrSample + kSampleChannels) {
    v = sample_channels(in_.sample)[vr - kVrSample];
  } else if (vr >= kVrCommand && vr < kVrCommand + kVrCommandCount) {
    const std::uint32_t i = vr - kVrCommand;
    const ActuatorCommand& c = out_.command;
    v = i < 3 ? c.tau_Nm[i] : (i < 5 ? c.fm_N[i - 3] : c.uj_N);
  } else if (vr >= kVrXcDes && vr < kVrErr) {
    v = tm_.xc_des(vr - kVrXcDes);
  } else if (vr >= kVrErr && vr < kVrS) {
    v = tm_.err(vr - kVrErr);
  } else if (vr >= kVrS && vr < kVrTauAvsc) {
    v = tm_.s(vr - kVrS);
  } else if (vr >= kVrTauAvsc && vr < kVrSaturated) {
    v = tm_.tau_avsc(vr - kVrTauAvsc);
  } else {
    return false;
  }
  return true;
}

bool ControllerUnit::get_int32(std::uint32_t vr, std::int32_t& v) const {
  if (vr == kVrMode) v = static_cast<std::int32_t>(out_.mode);
  else if (vr == kVrSaturated) v = tm_.saturated;
  else return false;
  return true;
}

bool ControllerUnit::get_boolean(std::uint32_t vr, bool& v) const {
  if (vr == kVrControllerRan) v = out_.controller_ran;
  else if (vr == kPAvsc) v = params_.avsc_enabled;
  else return false;
  return true;
}

bool ControllerUnit::get_string(std::uint32_t vr, const char*& v) const {
  if (vr == kPLaw) v = law_.c_str();
  else if (vr == kPSwitching) v = switching_.c_str();
  else return false;
  return true;
}

namespace {
bool fixed_settable(std::uint32_t vr, bool initializing, std::string& err) {
  if (initializing) return true;
  err = "value reference " + std::to_string(vr) + " is a fixed parameter: set it before exitInitializationMode";
  return false;
}
}  // namespace

bool ControllerUnit::set_float64(std::uint32_t vr, double v, bool, std::string& err) {
  if (vr < kVrSample || vr >= kVrSample + kSampleChannels) {
    err = "value reference " + std::to_string(vr) + " is no Float64 input of " + model_identifier();
    return false;
  }
  // Any value, NaN too: what the flight software does with it is its sample monitor's call.
  sample_channels(in_.sample)[vr - kVrSample] = v;
  return true;
}

bool ControllerUnit::set_int32(std::uint32_t vr, std::int32_t, bool, std::string& err) {
  err = "value reference " + std::to_string(vr) + ": " + model_identifier() + " has no Int32 input or parameter";
  return false;
}

bool ControllerUnit::set_boolean(std::uint32_t vr, bool v, bool initializing, std::string& err) {
  if (vr != kPAvsc) {
    err = "value reference " + std::to_string(vr) + " is no Boolean parameter of " + model_identifier();
    return false;
  }
  if (!fixed_settable(vr, initializing, err)) return false;
  params_.avsc_enabled = v;
  return true;
}

bool ControllerUnit::set_string(std::uint32_t vr, const char* v, bool initializing, std::string& err) {
  if (vr != kPLaw && vr != kPSwitching) {
    err = "value reference " + std::to_string(vr) + " is no String parameter of " + model_identifier();
    return false;
  }
  if (!fixed_settable(vr, initializing, err)) return false;
  const std::string value = v == nullptr ? "" : v;
  ControllerParams probe = params_;
  if (!apply_controller_override(probe, vr == kPLaw ? "controller" : "switching", value)) {
    err = std::string(vr == kPLaw ? "controller.law" : "controller.switching") + " = \"" + value +
          "\": not a choice (" + (vr == kPLaw ? "ntsmc | smc" : "fuzzy | sat | sgn") + ")";
    return false;
  }
  (vr == kPLaw ? law_ : switching_) = value;
  return true;
}

Status ControllerUnit::do_step(double t, double h, char* err, std::size_t err_size) {
  const double period = params_.scenario.tick_s();
  if (!(std::fabs(h - period) <= 1e-6 * period)) {
    std::snprintf(err, err_size,
                  "communication step %.17g s: the flight software steps one control period, %.17g s, per doStep", h,
                  period);
    return Status::kError;
  }
  if (!(std::fabs(t - time()) <= 1e-6 * period)) {
    std::snprintf(err, err_size, "doStep at t = %.17g s: the flight software is at tick %lld (t = %.17g s)", t,
                  static_cast<long long>(tick_), time());
    return Status::kError;
  }
  in_.tick = tick_;
  in_.sample.tick = tick_;
  in_.sample.t_s = params_.scenario.tick_time(tick_);
  in_.data = CycleInput::Data::kSample;
  in_.age = DataAge{true, tick_, false};  // a master hands over each sample whole, of its tick
  out_ = cycle_->step(in_);
  if (out_.controller_ran) tm_ = cycle_->telemetry();
  for (int i = 0; i < out_.event_count; ++i) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "tick %lld: mode %s -> %s (%s)", static_cast<long long>(tick_),
                  mode_name(out_.events[i].change.from), mode_name(out_.events[i].change.to),
                  to_string(out_.events[i].change.cause));
    log(LogCategory::kEvents, msg);
  }
  ++tick_;
  return Status::kOk;
}

std::unique_ptr<UnitState> ControllerUnit::save() const {
  auto s = std::make_unique<ControllerSnapshot>();
  s->cycle = cycle_;
  s->in = in_;
  s->out = out_;
  s->tm = tm_;
  s->tick = tick_;
  return s;
}

void ControllerUnit::restore(const UnitState& u) {
  const auto& s = static_cast<const ControllerSnapshot&>(u);
  cycle_ = s.cycle;
  in_ = s.in;
  out_ = s.out;
  tm_ = s.tm;
  tick_ = s.tick;
}

}  // namespace flexarm::fmu
