// The FMI 2.0 Co-Simulation interface of a flexarm FMU (fmu_instance.hpp does the work). Every
// function of fmi2Functions.h is exported; those of Model Exchange and the ones this FMU does
// not offer return fmi2Error with a logged reason.

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "fmi2Functions.h"
#include "fmu_instance.hpp"

using flexarm::fmu::Instance;
using flexarm::fmu::Status;

namespace {

struct Component {
  fmi2CallbackFunctions cb;
  std::unique_ptr<Instance> in;
};

fmi2Status to_fmi2(Status s) {
  return s == Status::kOk ? fmi2OK : (s == Status::kWarning ? fmi2Warning : fmi2Error);
}

void sink(void* env, const char* name, Status status, const char* category, const char* message) {
  const auto* c = static_cast<const Component*>(env);
  if (c->cb.logger != nullptr) c->cb.logger(c->cb.componentEnvironment, name, to_fmi2(status), category, "%s", message);
}

int hex(char ch) {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  return -1;
}

// file:///abs/path, file:/abs/path or file://localhost/abs/path, percent-decoded; false otherwise.
bool resource_dir(const char* uri, std::string& dir) {
  if (uri == nullptr) return false;
  std::string u = uri;
  if (u.rfind("file://localhost/", 0) == 0) u = u.substr(16);
  else if (u.rfind("file:///", 0) == 0) u = u.substr(7);
  else if (u.rfind("file:/", 0) == 0) u = u.substr(5);
  else return false;
  dir.clear();
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (u[i] == '%' && i + 2 < u.size() && hex(u[i + 1]) >= 0 && hex(u[i + 2]) >= 0) {
      dir += static_cast<char>(hex(u[i + 1]) * 16 + hex(u[i + 2]));
      i += 2;
    } else {
      dir += u[i];
    }
  }
  return true;
}

Instance* instance(fmi2Component c) { return c == nullptr ? nullptr : static_cast<Component*>(c)->in.get(); }

}  // namespace

// Each function with an instance: null is refused without a logger to tell (nothing to call).
#define FLEXARM_INSTANCE(c) \
  Instance* in = instance(c); \
  if (in == nullptr) return fmi2Error;

extern "C" {

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->set_debug_logging(loggingOn != fmi2False, nCategories, categories));
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean, fmi2Boolean loggingOn) {
  if (functions == nullptr || functions->logger == nullptr) return nullptr;  // no way to say why
  auto comp = std::make_unique<Component>();
  comp->cb = *functions;
  auto fail = [&](const std::string& why) -> fmi2Component {
    functions->logger(functions->componentEnvironment, instanceName != nullptr ? instanceName : "", fmi2Error,
                      "logStatusError", "fmi2Instantiate: %s", why.c_str());
    return nullptr;
  };
  if (instanceName == nullptr || *instanceName == '\0') return fail("instanceName is null or empty");
  if (fmuType != fmi2CoSimulation) return fail("this FMU is Co-Simulation only (fmuType fmi2ModelExchange refused)");
  std::string dir, err;
  if (!resource_dir(fmuResourceLocation, dir))
    return fail(std::string("fmuResourceLocation ") + (fmuResourceLocation ? fmuResourceLocation : "(null)") +
                ": not a file: URI of the FMU's resources folder");
  comp->in = Instance::create(2, instanceName, fmuGUID, dir, sink, comp.get(), loggingOn != fmi2False, err);
  if (comp->in == nullptr) return fail(err);
  return comp.release();
}

void fmi2FreeInstance(fmi2Component c) { delete static_cast<Component*>(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean, fmi2Real, fmi2Real startTime, fmi2Boolean,
                               fmi2Real) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->setup_experiment(true, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->enter_initialization());
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->exit_initialization());
}
fmi2Status fmi2Terminate(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->terminate());
}
fmi2Status fmi2Reset(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->reset());
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->get_float64(vr, nvr, value));
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  FLEXARM_INSTANCE(c)
  static_assert(sizeof(fmi2Integer) == sizeof(std::int32_t), "fmi2Integer is 32 bits");
  return to_fmi2(in->get_int32(vr, nvr, reinterpret_cast<std::int32_t*>(value)));
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  FLEXARM_INSTANCE(c)
  if (nvr > 0 && (vr == nullptr || value == nullptr)) return to_fmi2(in->refuse("GetBoolean", "null array"));
  for (size_t i = 0; i < nvr; ++i) {
    bool b = false;
    if (in->get_boolean(&vr[i], 1, &b) != Status::kOk) return fmi2Error;
    value[i] = b ? fmi2True : fmi2False;
  }
  return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->get_string(vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->set_float64(vr, nvr, value));
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->set_int32(vr, nvr, reinterpret_cast<const std::int32_t*>(value)));
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  FLEXARM_INSTANCE(c)
  if (nvr > 0 && (vr == nullptr || value == nullptr)) return to_fmi2(in->refuse("SetBoolean", "null array"));
  for (size_t i = 0; i < nvr; ++i) {
    const bool b = value[i] != fmi2False;
    if (in->set_boolean(&vr[i], 1, &b) != Status::kOk) return fmi2Error;
  }
  return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->set_string(vr, nvr, value));
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->get_state(FMUstate));
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->set_state(FMUstate));
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->free_state(FMUstate));
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate, size_t*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("SerializedFMUstateSize"));
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate, fmi2Byte[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("SerializeFMUstate"));
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte[], size_t, fmi2FMUstate*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("DeSerializeFMUstate"));
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetDirectionalDerivative"));
}

// Model Exchange: not offered.
fmi2Status fmi2EnterEventMode(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("EnterEventMode"));
}
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("NewDiscreteStates"));
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("EnterContinuousTimeMode"));
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean, fmi2Boolean*, fmi2Boolean*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("CompletedIntegratorStep"));
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("SetTime"));
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("SetContinuousStates"));
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetDerivatives"));
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetEventIndicators"));
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetContinuousStates"));
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetNominalsOfContinuousStates"));
}

// Co-Simulation.
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                       const fmi2Real[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("SetRealInputDerivatives"));
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                        fmi2Real[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetRealOutputDerivatives"));
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->do_step(currentCommunicationPoint, communicationStepSize));
}
fmi2Status fmi2CancelStep(fmi2Component c) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("CancelStep (doStep always completes)"));
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind, fmi2Status*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetStatus (doStep is synchronous)"));
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  FLEXARM_INSTANCE(c)
  if (s == fmi2LastSuccessfulTime && value != nullptr) {
    *value = in->time();
    return fmi2OK;
  }
  return to_fmi2(in->unsupported("GetRealStatus (only fmi2LastSuccessfulTime)"));
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind, fmi2Integer*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetIntegerStatus"));
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind, fmi2Boolean*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetBooleanStatus"));
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind, fmi2String*) {
  FLEXARM_INSTANCE(c)
  return to_fmi2(in->unsupported("GetStringStatus"));
}

}  // extern "C"
