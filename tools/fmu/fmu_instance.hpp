#pragma once
// One FMU instance, whatever the FMI version: the state machine of a Co-Simulation FMU, the
// checks of every call's state and arguments, and the logger with its categories. The FMI 2.0
// and 3.0 adapters (fmi2_adapter.cpp, fmi3_adapter.cpp) map their functions onto it one to one.
//
// Misuse (a call in the wrong state, an unknown value reference, a refused value, a null
// pointer) is an error status with a message through the logger, and the instance stays as it
// was; a step that fails (docs/fmi.md) puts it in the error state, where only getters, Reset
// and FreeInstance work. Nothing here aborts.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fmu_unit.hpp"

namespace flexarm::fmu {

// What the adapter's logger callback gets: the FMI status to report and the category's name.
using LogSink = void (*)(void* env, const char* instance_name, Status status, const char* category,
                         const char* message);

class Instance final : public Logger {
 public:
  enum class Phase : std::uint8_t { kInstantiated, kInitialization, kStepping, kTerminated, kError };

  // The unit configured from resources_dir, its token checked; nullptr with err otherwise.
  // fmi_version (2 or 3) names the functions in messages as that version's header does.
  static std::unique_ptr<Instance> create(int fmi_version, const char* name, const char* token,
                                          const std::string& resources_dir, LogSink sink, void* env, bool logging_on,
                                          std::string& err);

  Status set_debug_logging(bool on, std::size_t n, const char* const categories[]);
  Status setup_experiment(bool start_defined, double start_time);
  Status enter_initialization();
  Status exit_initialization();
  Status terminate();
  Status reset();

  Status get_float64(const std::uint32_t vr[], std::size_t n, double values[]);
  Status get_int32(const std::uint32_t vr[], std::size_t n, std::int32_t values[]);
  Status get_boolean(const std::uint32_t vr[], std::size_t n, bool values[]);
  Status get_string(const std::uint32_t vr[], std::size_t n, const char* values[]);
  Status set_float64(const std::uint32_t vr[], std::size_t n, const double values[]);
  Status set_int32(const std::uint32_t vr[], std::size_t n, const std::int32_t values[]);
  Status set_boolean(const std::uint32_t vr[], std::size_t n, const bool values[]);
  Status set_string(const std::uint32_t vr[], std::size_t n, const char* const values[]);

  Status do_step(double t, double h);
  double time() const { return unit_->time(); }

  Status get_state(void** state);
  Status set_state(const void* state);
  Status free_state(void** state);

  // A function this FMU does not offer (Model Exchange, serialization, clocks, ...).
  Status unsupported(const char* function);
  // A call with a null instance or pointer argument: an error named for the function.
  Status refuse(const char* function, const char* why);
  // Logged in category logCalls when it is on.
  void call(const char* function);
  void log(LogCategory category, const char* message) override;
  Phase phase() const { return phase_; }
  Unit& unit() { return *unit_; }

 private:
  Instance(int fmi_version, const char* name, std::string resources, LogSink sink, void* env, bool logging_on);
  // The FMI function's name for a message ("GetFloat64" -> "fmi2GetReal" or "fmi3GetFloat64").
  void function_name(char* out, std::size_t size) const;
  bool allowed(const char* function, std::initializer_list<Phase> phases);
  // Checks a variable of the unit's: exists, of that type; logs otherwise.
  bool known(const char* function, std::uint32_t vr, VarType type);
  Status error(const std::string& message);

  int version_;
  std::string name_;
  std::string resources_;
  LogSink sink_;
  void* env_;
  bool logging_on_;
  bool enabled_[static_cast<int>(LogCategory::kCount)];
  Phase phase_ = Phase::kInstantiated;
  double start_time_ = 0.0;
  std::unique_ptr<Unit> unit_;
  std::vector<int> by_vr_;  // value reference -> index in unit_->variables(), -1: none
  char step_error_[256] = {};
  const char* current_ = "";  // the FMI function being served (log messages name it)
};

}  // namespace flexarm::fmu
