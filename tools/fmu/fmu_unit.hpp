#pragma once
// What the FMI adapters (fmi2_adapter.cpp, fmi3_adapter.cpp) see of a flexarm FMU: a unit with
// scalar variables by value reference, configured from the FMU's resources, stepped by whole
// control periods. Two units: the plant (plant_unit.hpp) and the flight controller
// (controller_unit.hpp). The adapters own the FMI state machine, argument checks and logging;
// a unit owns the physics or the flight software and refuses values it cannot take, saying why.
// docs/fmi.md has the variables, the stepping rule and what each output means at which time.
//
// Every unit keeps its state in itself (no globals: many instances in one process). After
// exit_initialization() nothing a step calls allocates.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace flexarm::fmu {

enum class VarType : std::uint8_t { kFloat64, kInt32, kBoolean, kString };
enum class Causality : std::uint8_t { kIndependent, kParameter, kInput, kOutput };
enum class Variability : std::uint8_t { kContinuous, kDiscrete, kFixed };

// One scalar variable of a unit, as its model description states it.
struct Variable {
  std::string name;  // structured naming: "base_pose[0]", "truth.q[6]", "plant.arm.payload_mass_kg"
  std::uint32_t vr;
  VarType type;
  Causality causality;
  Variability variability;
  std::string unit;  // "" for none
  std::string description;
};

// The units' own status: what the adapters map to fmi2Status / fmi3Status.
enum class Status : std::uint8_t { kOk, kWarning, kError };

// How a unit speaks to its FMU's logger (the adapter forwards to the FMI callback).
enum class LogCategory : std::uint8_t { kError, kWarning, kEvents, kCalls, kCount };
constexpr const char* kLogCategoryName[] = {"logStatusError", "logStatusWarning", "logEvents", "logCalls"};
constexpr const char* kLogCategoryText[] = {"errors: misuse, refused values, failed steps",
                                            "warnings: values clamped or ignored",
                                            "the flight software's mode changes and the plant's safe inputs",
                                            "every FMI call the instance receives"};

class Logger {
 public:
  virtual ~Logger() = default;
  virtual void log(LogCategory category, const char* message) = 0;
};

// A snapshot of a unit's dynamic state (FMI get/set FMU state).
class UnitState {
 public:
  virtual ~UnitState() = default;
};

class Unit {
 public:
  virtual ~Unit() = default;

  virtual const char* model_identifier() const = 0;
  // The unit's variables, in value-reference order.
  virtual const std::vector<Variable>& variables() const = 0;

  // Reads the configuration carried in the FMU's resources (config.toml, avsc_gain.json when
  // the design is not the compiled-in one); sets the parameters' start values. May allocate.
  virtual bool configure(const std::string& resources_dir, std::string& err) = 0;
  // The parameters are applied here: the plant or the flight software is built, outputs of
  // tick 0 computed. May allocate; nothing after it does.
  virtual bool exit_initialization(double start_time, std::string& err) = 0;

  // Values by value reference. set_* refuses an unknown reference, a variable of another type,
  // a value out of its domain, or a parameter after initialization (false, err says which).
  virtual bool get_float64(std::uint32_t vr, double& v) const = 0;
  virtual bool get_int32(std::uint32_t vr, std::int32_t& v) const = 0;
  virtual bool get_boolean(std::uint32_t vr, bool& v) const = 0;
  virtual bool get_string(std::uint32_t vr, const char*& v) const = 0;
  virtual bool set_float64(std::uint32_t vr, double v, bool initializing, std::string& err) = 0;
  virtual bool set_int32(std::uint32_t vr, std::int32_t v, bool initializing, std::string& err) = 0;
  virtual bool set_boolean(std::uint32_t vr, bool v, bool initializing, std::string& err) = 0;
  virtual bool set_string(std::uint32_t vr, const char* v, bool initializing, std::string& err) = 0;

  // One communication step from time t (the unit's current time) of length h. A step the unit
  // cannot take (a time that is not its own, a length that is not a whole number of its steps,
  // a plant that diverged) is kError with the reason in err (a fixed buffer: nothing allocates).
  virtual Status do_step(double t, double h, char* err, std::size_t err_size) = 0;
  virtual double time() const = 0;
  // After configure(): the control period, the default experiment's step (the controller's only
  // step, the plant's shortest).
  virtual double control_period() const = 0;

  virtual std::unique_ptr<UnitState> save() const = 0;
  virtual void restore(const UnitState& s) = 0;

  void set_logger(Logger* logger) { logger_ = logger; }
  // After configure(): the instantiation token of the configuration it read.
  const std::string& token() const { return token_; }

 protected:
  void log(LogCategory c, const char* message) const {
    if (logger_ != nullptr) logger_->log(c, message);
  }

  std::string token_;

 private:
  Logger* logger_ = nullptr;
};

// The FMU's unit; each FMU's shared library links exactly one of these.
std::unique_ptr<Unit> make_unit();

// The value references (the same in FMI 2.0 and 3.0 and in both units where they mean the same).
constexpr std::uint32_t kVrTime = 0;
constexpr std::uint32_t kVrSample = 1;       // + channel (core/sample_channels.hpp): 19 of them
constexpr std::uint32_t kVrCommand = 100;    // tau_Nm[0..2], fm_N[0..1], uj_N
constexpr std::uint32_t kVrCommandCount = 6;
constexpr std::uint32_t kVrTruth = 200;      // the plant's truth outputs
constexpr std::uint32_t kVrTelemetry = 200;  // the controller's telemetry outputs
constexpr std::uint32_t kVrParameter = 300;

// The default experiment of both units (docs/fmi.md).
constexpr double kDefaultStopTime = 10.0;

// FNV-1a 64 of text, continued from h (the instantiation token's hashes).
std::uint64_t fnv1a(const std::string& text, std::uint64_t h = 0xcbf29ce484222325ull);
// The instantiation token (FMI 3.0 instantiationToken, FMI 2.0 guid) of a unit configured from
// the given resources' texts: it names the unit, the configuration and the gain.
std::string instantiation_token(const char* model_identifier, const std::string& config_text,
                                const std::string& gain_text);
// Reads resources_dir/name ("" and true when absent and optional).
bool read_resource(const std::string& resources_dir, const char* name, bool optional, std::string& text,
                   std::string& err);
// The sample's 19 channels in table order: SensorSample holds them contiguous after tick and t_s
// (core/sample_channels.hpp asserts it), so channel c is element c, without the field lookup.
template <class Sample>
auto sample_channels(Sample& s) -> decltype(&s.base_pose[0]) {
  return &s.base_pose[0];
}

// The common variables: the command's six and the sample's nineteen, named as in the sample
// (core/sample_channels.hpp) and the command (core/interfaces.hpp).
void add_command_variables(std::vector<Variable>& v, Causality causality);
void add_sample_variables(std::vector<Variable>& v, Causality causality);

}  // namespace flexarm::fmu
