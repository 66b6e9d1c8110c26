#include "fmu_instance.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace flexarm::fmu {
namespace {
const char* phase_name(Instance::Phase p) {
  switch (p) {
    case Instance::Phase::kInstantiated: return "instantiated";
    case Instance::Phase::kInitialization: return "initialization mode";
    case Instance::Phase::kStepping: return "step mode";
    case Instance::Phase::kTerminated: return "terminated";
    case Instance::Phase::kError: return "the error state";
  }
  return "?";
}
const char* type_name(VarType t) {
  switch (t) {
    case VarType::kFloat64: return "Float64";
    case VarType::kInt32: return "Int32";
    case VarType::kBoolean: return "Boolean";
    case VarType::kString: return "String";
  }
  return "?";
}
}  // namespace

Instance::Instance(int fmi_version, const char* name, std::string resources, LogSink sink, void* env,
                   bool logging_on)
    : version_(fmi_version),
      name_(name), resources_(std::move(resources)), sink_(sink), env_(env), logging_on_(logging_on) {
  for (bool& e : enabled_) e = logging_on;
  enabled_[static_cast<int>(LogCategory::kError)] = true;  // errors are reported unless switched off by name
}

std::unique_ptr<Instance> Instance::create(int fmi_version, const char* name, const char* token,
                                           const std::string& resources_dir, LogSink sink, void* env, bool logging_on,
                                           std::string& err) {
  std::unique_ptr<Instance> in(
      new Instance(fmi_version, name != nullptr ? name : "", resources_dir, sink, env, logging_on));
  in->unit_ = make_unit();
  if (!in->unit_->configure(resources_dir, err)) return nullptr;
  if (token == nullptr || in->unit_->token() != token) {
    err = std::string("instantiation token ") + (token != nullptr ? token : "(null)") + " is not this FMU's " +
          in->unit_->token() + " (the model description and the resources of one FMU carry the same)";
    return nullptr;
  }
  for (std::size_t i = 0; i < in->unit_->variables().size(); ++i) {
    const std::uint32_t vr = in->unit_->variables()[i].vr;
    if (vr >= in->by_vr_.size()) in->by_vr_.resize(vr + 1, -1);
    in->by_vr_[vr] = static_cast<int>(i);
  }
  in->unit_->set_logger(in.get());
  return in;
}

void Instance::log(LogCategory category, const char* message) {
  if (!enabled_[static_cast<int>(category)] || sink_ == nullptr) return;
  const Status st = category == LogCategory::kError ? Status::kError
                                                    : (category == LogCategory::kWarning ? Status::kWarning : Status::kOk);
  sink_(env_, name_.c_str(), st, kLogCategoryName[static_cast<int>(category)], message);
}

void Instance::function_name(char* out, std::size_t size) const {
  // The names FMI 2.0 spells otherwise; the rest only differ in their prefix.
  static constexpr const char* kFmi2[][2] = {
      {"GetFloat64", "GetReal"},       {"SetFloat64", "SetReal"},         {"GetInt32", "GetInteger"},
      {"SetInt32", "SetInteger"},      {"GetFMUState", "GetFMUstate"},    {"SetFMUState", "SetFMUstate"},
      {"FreeFMUState", "FreeFMUstate"}};
  const char* base = current_;
  if (version_ == 2) {
    for (const auto& m : kFmi2)
      if (std::strcmp(m[0], base) == 0) base = m[1];
  } else if (std::strcmp(base, "SetupExperiment") == 0) {
    base = "EnterInitializationMode";  // FMI 3.0 has no SetupExperiment: its arguments come there
  }
  std::snprintf(out, size, "fmi%d%s", version_, base);
}

void Instance::call(const char* function) {
  current_ = function;
  if (enabled_[static_cast<int>(LogCategory::kCalls)]) {
    char m[96];
    function_name(m, sizeof m);
    log(LogCategory::kCalls, m);
  }
}

Status Instance::error(const std::string& message) {
  char fn[96];
  function_name(fn, sizeof fn);
  const std::string m = std::string(fn) + ": " + message;
  log(LogCategory::kError, m.c_str());
  return Status::kError;
}

Status Instance::refuse(const char* function, const char* why) {
  current_ = function;
  return error(why);
}

Status Instance::unsupported(const char* function) {
  current_ = function;
  return error("not supported: this FMU is Co-Simulation only, without serialized states, clocks or derivatives");
}

bool Instance::allowed(const char* function, std::initializer_list<Phase> phases) {
  call(function);
  for (Phase p : phases)
    if (p == phase_) return true;
  error(std::string("not allowed in ") + phase_name(phase_));
  return false;
}

bool Instance::known(const char*, std::uint32_t vr, VarType type) {
  if (vr >= by_vr_.size() || by_vr_[vr] < 0) {
    error("unknown value reference " + std::to_string(vr));
    return false;
  }
  const Variable& v = unit_->variables()[static_cast<std::size_t>(by_vr_[vr])];
  if (v.type != type) {
    error("value reference " + std::to_string(vr) + " (" + v.name + ") is a " + type_name(v.type) + ", not a " +
          type_name(type));
    return false;
  }
  return true;
}

Status Instance::set_debug_logging(bool on, std::size_t n, const char* const categories[]) {
  call("SetDebugLogging");
  if (n > 0 && categories == nullptr) return error("categories is null with nCategories > 0");
  bool want[static_cast<int>(LogCategory::kCount)];
  for (bool& w : want) w = n == 0;
  for (std::size_t i = 0; i < n; ++i) {
    int found = -1;
    for (int c = 0; c < static_cast<int>(LogCategory::kCount); ++c)
      if (categories[i] != nullptr && std::strcmp(categories[i], kLogCategoryName[c]) == 0) found = c;
    if (found < 0) return error(std::string("unknown log category ") + (categories[i] ? categories[i] : "(null)"));
    want[found] = true;
  }
  logging_on_ = on;
  for (int c = 0; c < static_cast<int>(LogCategory::kCount); ++c) enabled_[c] = want[c] ? on : enabled_[c] && n > 0;
  if (n == 0 && !on) enabled_[static_cast<int>(LogCategory::kError)] = true;  // errors stay reported
  return Status::kOk;
}

Status Instance::setup_experiment(bool start_defined, double start_time) {
  if (!allowed("SetupExperiment", {Phase::kInstantiated})) return Status::kError;
  if (start_defined && !std::isfinite(start_time)) return error("startTime is not finite");
  start_time_ = start_defined ? start_time : 0.0;
  return Status::kOk;
}

Status Instance::enter_initialization() {
  if (!allowed("EnterInitializationMode", {Phase::kInstantiated})) return Status::kError;
  phase_ = Phase::kInitialization;
  return Status::kOk;
}

Status Instance::exit_initialization() {
  if (!allowed("ExitInitializationMode", {Phase::kInitialization})) return Status::kError;
  std::string err;
  if (!unit_->exit_initialization(start_time_, err)) return error(err);
  phase_ = Phase::kStepping;
  return Status::kOk;
}

Status Instance::terminate() {
  if (!allowed("Terminate", {Phase::kStepping, Phase::kInitialization})) return Status::kError;
  phase_ = Phase::kTerminated;
  return Status::kOk;
}

Status Instance::reset() {
  call("Reset");
  std::unique_ptr<Unit> fresh = make_unit();
  std::string err;
  if (!fresh->configure(resources_, err)) return error(err);
  fresh->set_logger(this);
  unit_ = std::move(fresh);
  phase_ = Phase::kInstantiated;
  start_time_ = 0.0;
  return Status::kOk;
}

#define FLEXARM_ALL_PHASES \
  { Phase::kInstantiated, Phase::kInitialization, Phase::kStepping, Phase::kTerminated, Phase::kError }

Status Instance::get_float64(const std::uint32_t vr[], std::size_t n, double values[]) {
  if (!allowed("GetFloat64", FLEXARM_ALL_PHASES)) return Status::kError;
  if (n > 0 && (vr == nullptr || values == nullptr)) return error("null array");
  for (std::size_t i = 0; i < n; ++i)
    if (!known(current_, vr[i], VarType::kFloat64) || !unit_->get_float64(vr[i], values[i]))
      return Status::kError;
  return Status::kOk;
}

Status Instance::get_int32(const std::uint32_t vr[], std::size_t n, std::int32_t values[]) {
  if (!allowed("GetInt32", FLEXARM_ALL_PHASES)) return Status::kError;
  if (n > 0 && (vr == nullptr || values == nullptr)) return error("null array");
  for (std::size_t i = 0; i < n; ++i)
    if (!known(current_, vr[i], VarType::kInt32) || !unit_->get_int32(vr[i], values[i])) return Status::kError;
  return Status::kOk;
}

Status Instance::get_boolean(const std::uint32_t vr[], std::size_t n, bool values[]) {
  if (!allowed("GetBoolean", FLEXARM_ALL_PHASES)) return Status::kError;
  if (n > 0 && (vr == nullptr || values == nullptr)) return error("null array");
  for (std::size_t i = 0; i < n; ++i)
    if (!known(current_, vr[i], VarType::kBoolean) || !unit_->get_boolean(vr[i], values[i])) return Status::kError;
  return Status::kOk;
}

Status Instance::get_string(const std::uint32_t vr[], std::size_t n, const char* values[]) {
  if (!allowed("GetString", FLEXARM_ALL_PHASES)) return Status::kError;
  if (n > 0 && (vr == nullptr || values == nullptr)) return error("null array");
  for (std::size_t i = 0; i < n; ++i)
    if (!known(current_, vr[i], VarType::kString) || !unit_->get_string(vr[i], values[i])) return Status::kError;
  return Status::kOk;
}

#define FLEXARM_SET_PHASES { Phase::kInstantiated, Phase::kInitialization, Phase::kStepping }

// The values are taken one by one up to the first refused (FMI leaves a refused call's values
// undefined).
#define FLEXARM_SET_BODY(fn, type, setter)                                                            \
  if (!allowed(fn, FLEXARM_SET_PHASES)) return Status::kError;                                        \
  if (n > 0 && (vr == nullptr || values == nullptr)) return error("null array");                      \
  const bool initializing = phase_ != Phase::kStepping;                                               \
  for (std::size_t i = 0; i < n; ++i) {                                                               \
    if (!known(current_, vr[i], type)) return Status::kError;                                         \
    std::string err;                                                                                  \
    if (!unit_->setter(vr[i], values[i], initializing, err)) return error(err);                       \
  }                                                                                                   \
  return Status::kOk;

Status Instance::set_float64(const std::uint32_t vr[], std::size_t n, const double values[]) {
  FLEXARM_SET_BODY("SetFloat64", VarType::kFloat64, set_float64)
}
Status Instance::set_int32(const std::uint32_t vr[], std::size_t n, const std::int32_t values[]) {
  FLEXARM_SET_BODY("SetInt32", VarType::kInt32, set_int32)
}
Status Instance::set_boolean(const std::uint32_t vr[], std::size_t n, const bool values[]) {
  FLEXARM_SET_BODY("SetBoolean", VarType::kBoolean, set_boolean)
}
Status Instance::set_string(const std::uint32_t vr[], std::size_t n, const char* const values[]) {
  FLEXARM_SET_BODY("SetString", VarType::kString, set_string)
}

Status Instance::do_step(double t, double h) {
  if (!allowed("DoStep", {Phase::kStepping})) return Status::kError;
  if (!std::isfinite(t) || !std::isfinite(h) || h <= 0.0) {
    char fn[96], m[200];
    function_name(fn, sizeof fn);
    std::snprintf(m, sizeof m, "%s: currentCommunicationPoint %g, communicationStepSize %g: finite, h > 0", fn, t, h);
    log(LogCategory::kError, m);
    return Status::kError;
  }
  const Status s = unit_->do_step(t, h, step_error_, sizeof step_error_);
  if (s == Status::kError) {
    char fn[96], m[360];
    function_name(fn, sizeof fn);
    std::snprintf(m, sizeof m, "%s: %s", fn, step_error_);
    log(LogCategory::kError, m);
    // A step refused for its time or length leaves the unit as it was; a diverged plant does not.
    if (std::strstr(step_error_, "diverged") != nullptr) phase_ = Phase::kError;
  }
  return s;
}

namespace {
struct StateBox {
  const void* owner;
  std::unique_ptr<UnitState> state;
};
}  // namespace

Status Instance::get_state(void** state) {
  if (!allowed("GetFMUState", {Phase::kInitialization, Phase::kStepping, Phase::kTerminated})) return Status::kError;
  if (state == nullptr) return error("FMUState pointer is null");
  if (*state != nullptr) {  // overwrite a state this instance gave before
    auto* box = static_cast<StateBox*>(*state);
    if (box->owner != this) return error("the given FMUState is not one of this instance's");
    box->state = unit_->save();
    return Status::kOk;
  }
  *state = new StateBox{this, unit_->save()};
  return Status::kOk;
}

Status Instance::set_state(const void* state) {
  if (!allowed("SetFMUState", {Phase::kInitialization, Phase::kStepping, Phase::kTerminated, Phase::kError}))
    return Status::kError;
  if (state == nullptr) return error("FMUState is null");
  const auto* box = static_cast<const StateBox*>(state);
  if (box->owner != this) return error("the FMUState is not one of this instance's");
  unit_->restore(*box->state);
  if (phase_ == Phase::kError) phase_ = Phase::kStepping;
  return Status::kOk;
}

Status Instance::free_state(void** state) {
  call("FreeFMUState");
  if (state == nullptr) return error("FMUState pointer is null");
  if (*state == nullptr) return Status::kOk;
  auto* box = static_cast<StateBox*>(*state);
  if (box->owner != this) return error("the FMUState is not one of this instance's");
  delete box;
  *state = nullptr;
  return Status::kOk;
}

}  // namespace flexarm::fmu
