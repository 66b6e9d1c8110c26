#pragma once
// One instance of a flexarm FMU's FMI 3.0 shared library (<build>/fmu/fmi3), dlopened as an
// importer would, with a resources folder of the paper scenario (an empty config.toml), for the
// benchmark (bench_fmu.cpp) and the instruction counts (cost_main.cpp).

#include <dlfcn.h>
#include <stdlib.h>

#include <cstdint>
#include <fstream>
#include <string>

#include "controller_unit.hpp"
#include "fmi3FunctionTypes.h"
#include "plant_unit.hpp"

namespace flexarm::bench {

struct Fmu3 {
  void* lib = nullptr;
  fmi3Instance c = nullptr;
  fmi3FreeInstanceTYPE* free_instance = nullptr;
  fmi3EnterInitializationModeTYPE* enter = nullptr;
  fmi3ExitInitializationModeTYPE* exit = nullptr;
  fmi3SetFloat64TYPE* set = nullptr;
  fmi3DoStepTYPE* step = nullptr;
  fmi3ResetTYPE* reset = nullptr;

  Fmu3(const std::string& unit, const std::string& token, const std::string& resources) {
    lib = dlopen((std::string(FLEXARM_FMU_DIR) + "/fmi3/flexarm_" + unit + ".so").c_str(), RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) return;
    auto sym = [this](const char* n) { return dlsym(lib, n); };
    auto inst = reinterpret_cast<fmi3InstantiateCoSimulationTYPE*>(sym("fmi3InstantiateCoSimulation"));
    free_instance = reinterpret_cast<fmi3FreeInstanceTYPE*>(sym("fmi3FreeInstance"));
    enter = reinterpret_cast<fmi3EnterInitializationModeTYPE*>(sym("fmi3EnterInitializationMode"));
    exit = reinterpret_cast<fmi3ExitInitializationModeTYPE*>(sym("fmi3ExitInitializationMode"));
    set = reinterpret_cast<fmi3SetFloat64TYPE*>(sym("fmi3SetFloat64"));
    step = reinterpret_cast<fmi3DoStepTYPE*>(sym("fmi3DoStep"));
    reset = reinterpret_cast<fmi3ResetTYPE*>(sym("fmi3Reset"));
    c = inst(unit.c_str(), token.c_str(), resources.c_str(), false, false, false, false, nullptr, 0, nullptr, nullptr,
             nullptr);
  }
  ~Fmu3() {
    if (c != nullptr) free_instance(c);
    if (lib != nullptr) dlclose(lib);
  }
  bool init() { return enter(c, false, 0.0, 0.0, false, 0.0) == fmi3OK && exit(c) == fmi3OK; }
  bool do_step(double t, double h) {
    bool a, b, e;
    double last;
    return step(c, t, h, true, &a, &b, &e, &last) == fmi3OK;
  }
};

inline std::string resources() {
  char tmpl[] = "/tmp/flexarm-bench-fmu-XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (dir == nullptr) return "";
  std::ofstream(std::string(dir) + "/config.toml") << "";
  return std::string(dir) + "/";
}

template <class Unit>
std::string token(const std::string& res) {
  Unit u;
  std::string err;
  return u.configure(res, err) ? u.token() : "";
}

// A ready instance of unit ("plant" or "controller"), initialized; c == nullptr if it failed.
inline bool ready(Fmu3& f) { return f.c != nullptr && f.init(); }

inline std::string fmu_token(const std::string& unit, const std::string& res) {
  return unit == "plant" ? token<fmu::PlantUnit>(res) : token<fmu::ControllerUnit>(res);
}

}  // namespace flexarm::bench
