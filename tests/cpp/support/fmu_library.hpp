#pragma once
// The flexarm FMUs' shared libraries as an importer sees them (dlopen, dlsym of the standard's
// function names), FMI 2.0 or 3.0 behind one small interface, for the gtests that call them
// (test_fmu_api, test_fmu_no_allocation). The libraries are the build tree's
// (<build>/fmu/fmi{2,3}/flexarm_{plant,controller}.so); the resources folder is written here:
// an empty config.toml (the paper scenario) and the token the unit derives from it.

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "controller_unit.hpp"
#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "plant_unit.hpp"

namespace flexarm::test_support {

// Messages the FMU logged, and whether any was an error.
struct FmuLog {
  std::vector<std::string> messages;
  int errors = 0;
};

inline std::string resources_dir(const std::string& config_text = "") {
  char tmpl[] = "/tmp/flexarm-fmu-test-XXXXXX";
  const char* dir = mkdtemp(tmpl);
  EXPECT_NE(dir, nullptr);
  std::ofstream(std::string(dir) + "/config.toml") << config_text;
  return std::string(dir) + "/";
}

inline std::string token_of(const std::string& unit, const std::string& resources) {
  std::string err;
  if (unit == "plant") {
    fmu::PlantUnit u;
    EXPECT_TRUE(u.configure(resources, err)) << err;
    return u.token();
  }
  fmu::ControllerUnit u;
  EXPECT_TRUE(u.configure(resources, err)) << err;
  return u.token();
}

// One instance of one FMU through its C interface.
class FmuInstance {
 public:
  virtual ~FmuInstance() = default;
  virtual bool ok() const = 0;
  virtual int enter_init() = 0;  // the FMI status: 0 OK, 1 warning, 3 error
  virtual int exit_init() = 0;
  virtual int set_real(std::uint32_t vr, double v) = 0;
  virtual int get_real(std::uint32_t vr, double& v) = 0;
  virtual int get_int(std::uint32_t vr, std::int32_t& v) = 0;
  virtual int do_step(double t, double h) = 0;
  virtual int get_state(void** s) = 0;
  virtual int set_state(void* s) = 0;
  virtual int free_state(void** s) = 0;
  virtual int set_logging(bool on) = 0;
  FmuLog log;
};

inline void* open_library(const std::string& path) {
  void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  EXPECT_NE(h, nullptr) << dlerror();
  return h;
}

template <class F>
F symbol(void* lib, const char* name) {
  void* p = dlsym(lib, name);
  EXPECT_NE(p, nullptr) << name;
  return reinterpret_cast<F>(p);
}

class Fmi3Instance final : public FmuInstance {
 public:
  Fmi3Instance(void* lib, const char* name, const std::string& token, const std::string& resources) : lib_(lib) {
    auto inst = symbol<fmi3InstantiateCoSimulationTYPE*>(lib, "fmi3InstantiateCoSimulation");
    free_ = symbol<fmi3FreeInstanceTYPE*>(lib, "fmi3FreeInstance");
    enter_ = symbol<fmi3EnterInitializationModeTYPE*>(lib, "fmi3EnterInitializationMode");
    exit_ = symbol<fmi3ExitInitializationModeTYPE*>(lib, "fmi3ExitInitializationMode");
    set_ = symbol<fmi3SetFloat64TYPE*>(lib, "fmi3SetFloat64");
    get_ = symbol<fmi3GetFloat64TYPE*>(lib, "fmi3GetFloat64");
    geti_ = symbol<fmi3GetInt32TYPE*>(lib, "fmi3GetInt32");
    step_ = symbol<fmi3DoStepTYPE*>(lib, "fmi3DoStep");
    gs_ = symbol<fmi3GetFMUStateTYPE*>(lib, "fmi3GetFMUState");
    ss_ = symbol<fmi3SetFMUStateTYPE*>(lib, "fmi3SetFMUState");
    fs_ = symbol<fmi3FreeFMUStateTYPE*>(lib, "fmi3FreeFMUState");
    dl_ = symbol<fmi3SetDebugLoggingTYPE*>(lib, "fmi3SetDebugLogging");
    c_ = inst(name, token.c_str(), resources.c_str(), fmi3False, fmi3False, fmi3False, fmi3False, nullptr, 0, &log,
              &Fmi3Instance::logger, nullptr);
  }
  ~Fmi3Instance() override { free_(c_); }
  static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String, fmi3String message) {
    auto* l = static_cast<FmuLog*>(env);
    if (l->messages.size() < 1000) l->messages.emplace_back(message);
    if (status == fmi3Error) ++l->errors;
  }
  bool ok() const override { return c_ != nullptr; }
  int enter_init() override { return enter_(c_, fmi3False, 0.0, 0.0, fmi3False, 0.0); }
  int exit_init() override { return exit_(c_); }
  int set_real(std::uint32_t vr, double v) override { return set_(c_, &vr, 1, &v, 1); }
  int get_real(std::uint32_t vr, double& v) override { return get_(c_, &vr, 1, &v, 1); }
  int get_int(std::uint32_t vr, std::int32_t& v) override { return geti_(c_, &vr, 1, &v, 1); }
  int do_step(double t, double h) override {
    fmi3Boolean a, b, e;
    fmi3Float64 last;
    return step_(c_, t, h, fmi3True, &a, &b, &e, &last);
  }
  int get_state(void** s) override { return gs_(c_, s); }
  int set_state(void* s) override { return ss_(c_, s); }
  int free_state(void** s) override { return fs_(c_, s); }
  int set_logging(bool on) override { return dl_(c_, on, 0, nullptr); }
  fmi3Instance raw() const { return c_; }
  void* lib() const { return lib_; }

 private:
  void* lib_;
  fmi3Instance c_ = nullptr;
  fmi3FreeInstanceTYPE* free_;
  fmi3EnterInitializationModeTYPE* enter_;
  fmi3ExitInitializationModeTYPE* exit_;
  fmi3SetFloat64TYPE* set_;
  fmi3GetFloat64TYPE* get_;
  fmi3GetInt32TYPE* geti_;
  fmi3DoStepTYPE* step_;
  fmi3GetFMUStateTYPE* gs_;
  fmi3SetFMUStateTYPE* ss_;
  fmi3FreeFMUStateTYPE* fs_;
  fmi3SetDebugLoggingTYPE* dl_;
};

class Fmi2Instance final : public FmuInstance {
 public:
  Fmi2Instance(void* lib, const char* name, const std::string& token, const std::string& resources) {
    auto inst = symbol<fmi2InstantiateTYPE*>(lib, "fmi2Instantiate");
    free_ = symbol<fmi2FreeInstanceTYPE*>(lib, "fmi2FreeInstance");
    setup_ = symbol<fmi2SetupExperimentTYPE*>(lib, "fmi2SetupExperiment");
    enter_ = symbol<fmi2EnterInitializationModeTYPE*>(lib, "fmi2EnterInitializationMode");
    exit_ = symbol<fmi2ExitInitializationModeTYPE*>(lib, "fmi2ExitInitializationMode");
    set_ = symbol<fmi2SetRealTYPE*>(lib, "fmi2SetReal");
    get_ = symbol<fmi2GetRealTYPE*>(lib, "fmi2GetReal");
    geti_ = symbol<fmi2GetIntegerTYPE*>(lib, "fmi2GetInteger");
    step_ = symbol<fmi2DoStepTYPE*>(lib, "fmi2DoStep");
    gs_ = symbol<fmi2GetFMUstateTYPE*>(lib, "fmi2GetFMUstate");
    ss_ = symbol<fmi2SetFMUstateTYPE*>(lib, "fmi2SetFMUstate");
    fs_ = symbol<fmi2FreeFMUstateTYPE*>(lib, "fmi2FreeFMUstate");
    dl_ = symbol<fmi2SetDebugLoggingTYPE*>(lib, "fmi2SetDebugLogging");
    cb_.logger = &Fmi2Instance::logger;
    cb_.allocateMemory = std::calloc;
    cb_.freeMemory = std::free;
    cb_.stepFinished = nullptr;
    cb_.componentEnvironment = &log;
    const std::string uri = "file://" + resources;
    c_ = inst(name, fmi2CoSimulation, token.c_str(), uri.c_str(), &cb_, fmi2False, fmi2False);
  }
  ~Fmi2Instance() override { free_(c_); }
  static void logger(fmi2ComponentEnvironment env, fmi2String, fmi2Status status, fmi2String, fmi2String fmt, ...) {
    auto* l = static_cast<FmuLog*>(env);
    va_list ap;
    va_start(ap, fmt);
    char buf[1024];
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (l->messages.size() < 1000) l->messages.emplace_back(buf);
    if (status == fmi2Error) ++l->errors;
  }
  bool ok() const override { return c_ != nullptr; }
  int enter_init() override {
    const int s = setup_(c_, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    return s != fmi2OK ? s : enter_(c_);
  }
  int exit_init() override { return exit_(c_); }
  int set_real(std::uint32_t vr, double v) override { return set_(c_, &vr, 1, &v); }
  int get_real(std::uint32_t vr, double& v) override { return get_(c_, &vr, 1, &v); }
  int get_int(std::uint32_t vr, std::int32_t& v) override { return geti_(c_, &vr, 1, &v); }
  int do_step(double t, double h) override { return step_(c_, t, h, fmi2True); }
  int get_state(void** s) override { return gs_(c_, s); }
  int set_state(void* s) override { return ss_(c_, s); }
  int free_state(void** s) override { return fs_(c_, s); }
  int set_logging(bool on) override { return dl_(c_, on ? fmi2True : fmi2False, 0, nullptr); }

 private:
  fmi2CallbackFunctions cb_{};
  fmi2Component c_ = nullptr;
  fmi2FreeInstanceTYPE* free_;
  fmi2SetupExperimentTYPE* setup_;
  fmi2EnterInitializationModeTYPE* enter_;
  fmi2ExitInitializationModeTYPE* exit_;
  fmi2SetRealTYPE* set_;
  fmi2GetRealTYPE* get_;
  fmi2GetIntegerTYPE* geti_;
  fmi2DoStepTYPE* step_;
  fmi2GetFMUstateTYPE* gs_;
  fmi2SetFMUstateTYPE* ss_;
  fmi2FreeFMUstateTYPE* fs_;
  fmi2SetDebugLoggingTYPE* dl_;
};

inline std::string fmu_library(int version, const std::string& unit) {
  return std::string(FLEXARM_FMU_DIR) + "/fmi" + std::to_string(version) + "/flexarm_" + unit + ".so";
}

inline std::unique_ptr<FmuInstance> instantiate(int version, void* lib, const char* name, const std::string& unit,
                                                const std::string& resources) {
  const std::string token = token_of(unit, resources);
  if (version == 3) return std::make_unique<Fmi3Instance>(lib, name, token, resources);
  return std::make_unique<Fmi2Instance>(lib, name, token, resources);
}

}  // namespace flexarm::test_support
