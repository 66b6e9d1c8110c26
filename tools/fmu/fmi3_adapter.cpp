// The FMI 3.0 Co-Simulation interface of a flexarm FMU (fmu_instance.hpp does the work). Every
// function of fmi3Functions.h is exported; those of Model Exchange, Scheduled Execution, clocks,
// event mode and the variable types this FMU does not have return fmi3Error with a logged
// reason.

#include <cstdint>
#include <memory>
#include <string>

#include "fmi3Functions.h"
#include "fmu_instance.hpp"

using flexarm::fmu::Instance;
using flexarm::fmu::Status;

namespace {

struct Component {
  fmi3InstanceEnvironment env;
  fmi3LogMessageCallback log;
  std::unique_ptr<Instance> in;
};

fmi3Status to_fmi3(Status s) {
  return s == Status::kOk ? fmi3OK : (s == Status::kWarning ? fmi3Warning : fmi3Error);
}

void sink(void* env, const char*, Status status, const char* category, const char* message) {
  const auto* c = static_cast<const Component*>(env);
  if (c->log != nullptr) c->log(c->env, to_fmi3(status), category, message);
}

Instance* instance(fmi3Instance c) { return c == nullptr ? nullptr : static_cast<Component*>(c)->in.get(); }

// FMI 3.0 arrays: as many values as references (all of this FMU's variables are scalars).
bool sizes(Instance* in, const char* fn, size_t n_refs, size_t n_values) {
  if (n_refs == n_values) return true;
  in->refuse(fn, ("nValues " + std::to_string(n_values) + " != nValueReferences " + std::to_string(n_refs) +
                  " (every variable is a scalar)").c_str());
  return false;
}

}  // namespace

#define FLEXARM_INSTANCE(c) \
  Instance* in = instance(c); \
  if (in == nullptr) return fmi3Error;

// A variable type this FMU has none of: any reference is unknown.
#define FLEXARM_NO_TYPE(Get, T, ConstT)                                                                       \
  fmi3Status fmi3##Get(fmi3Instance c, const fmi3ValueReference[], size_t n, ConstT values[], size_t) {        \
    FLEXARM_INSTANCE(c)                                                                                       \
    (void)values;                                                                                             \
    return n == 0 ? fmi3OK : to_fmi3(in->refuse(#Get, "this FMU has no variable of type " #T));               \
  }

extern "C" {

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->set_debug_logging(loggingOn, nCategories, categories));
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage) {
  if (logMessage != nullptr)
    logMessage(env, fmi3Error, "logStatusError",
               (std::string("fmi3InstantiateModelExchange (") + (instanceName ? instanceName : "") +
                "): this FMU is Co-Simulation only")
                   .c_str());
  return nullptr;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean, fmi3Boolean loggingOn, fmi3Boolean,
                                         fmi3Boolean, const fmi3ValueReference[], size_t,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback) {
  auto comp = std::make_unique<Component>();
  comp->env = instanceEnvironment;
  comp->log = logMessage;
  auto fail = [&](const std::string& why) -> fmi3Instance {
    if (logMessage != nullptr)
      logMessage(instanceEnvironment, fmi3Error, "logStatusError", ("fmi3InstantiateCoSimulation: " + why).c_str());
    return nullptr;
  };
  if (instanceName == nullptr || *instanceName == '\0') return fail("instanceName is null or empty");
  if (resourcePath == nullptr || *resourcePath != '/')
    return fail(std::string("resourcePath ") + (resourcePath ? resourcePath : "(null)") +
                ": not the absolute path of the FMU's resources folder");
  std::string err;
  comp->in = Instance::create(3, instanceName, instantiationToken, resourcePath, sink, comp.get(), loggingOn, err);
  if (comp->in == nullptr) return fail(err);
  return comp.release();
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String, fmi3String, fmi3Boolean,
                                               fmi3Boolean, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback,
                                               fmi3LockPreemptionCallback, fmi3UnlockPreemptionCallback) {
  if (logMessage != nullptr)
    logMessage(env, fmi3Error, "logStatusError",
               (std::string("fmi3InstantiateScheduledExecution (") + (instanceName ? instanceName : "") +
                "): this FMU is Co-Simulation only")
                   .c_str());
  return nullptr;
}

void fmi3FreeInstance(fmi3Instance c) { delete static_cast<Component*>(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean, fmi3Float64, fmi3Float64 startTime, fmi3Boolean,
                                       fmi3Float64) {
  FLEXARM_INSTANCE(c)
  if (in->phase() == Instance::Phase::kInstantiated && in->setup_experiment(true, startTime) != Status::kOk)
    return fmi3Error;
  return to_fmi3(in->enter_initialization());
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->exit_initialization());
}
fmi3Status fmi3EnterEventMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("EnterEventMode (no event mode)"));
}
fmi3Status fmi3Terminate(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->terminate());
}
fmi3Status fmi3Reset(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->reset());
}

FLEXARM_NO_TYPE(GetFloat32, Float32, fmi3Float32)
FLEXARM_NO_TYPE(GetInt8, Int8, fmi3Int8)
FLEXARM_NO_TYPE(GetUInt8, UInt8, fmi3UInt8)
FLEXARM_NO_TYPE(GetInt16, Int16, fmi3Int16)
FLEXARM_NO_TYPE(GetUInt16, UInt16, fmi3UInt16)
FLEXARM_NO_TYPE(GetUInt32, UInt32, fmi3UInt32)
FLEXARM_NO_TYPE(GetInt64, Int64, fmi3Int64)
FLEXARM_NO_TYPE(GetUInt64, UInt64, fmi3UInt64)
FLEXARM_NO_TYPE(SetFloat32, Float32, const fmi3Float32)
FLEXARM_NO_TYPE(SetInt8, Int8, const fmi3Int8)
FLEXARM_NO_TYPE(SetUInt8, UInt8, const fmi3UInt8)
FLEXARM_NO_TYPE(SetInt16, Int16, const fmi3Int16)
FLEXARM_NO_TYPE(SetUInt16, UInt16, const fmi3UInt16)
FLEXARM_NO_TYPE(SetUInt32, UInt32, const fmi3UInt32)
FLEXARM_NO_TYPE(SetInt64, Int64, const fmi3Int64)
FLEXARM_NO_TYPE(SetUInt64, UInt64, const fmi3UInt64)

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "GetFloat64", n, nValues)) return fmi3Error;
  return to_fmi3(in->get_float64(vr, n, values));
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 values[], size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "GetInt32", n, nValues)) return fmi3Error;
  return to_fmi3(in->get_int32(vr, n, values));
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean values[],
                          size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "GetBoolean", n, nValues)) return fmi3Error;
  return to_fmi3(in->get_boolean(vr, n, values));  // fmi3Boolean is bool
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String values[],
                         size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "GetString", n, nValues)) return fmi3Error;
  return to_fmi3(in->get_string(vr, n, values));
}
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference[], size_t n, size_t[], fmi3Binary[], size_t) {
  FLEXARM_INSTANCE(c)
  return n == 0 ? fmi3OK : to_fmi3(in->refuse("GetBinary", "this FMU has no variable of type Binary"));
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference[], size_t n, fmi3Clock[]) {
  FLEXARM_INSTANCE(c)
  return n == 0 ? fmi3OK : to_fmi3(in->refuse("GetClock", "this FMU has no clock"));
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "SetFloat64", n, nValues)) return fmi3Error;
  return to_fmi3(in->set_float64(vr, n, values));
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 values[],
                        size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "SetInt32", n, nValues)) return fmi3Error;
  return to_fmi3(in->set_int32(vr, n, values));
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean values[],
                          size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "SetBoolean", n, nValues)) return fmi3Error;
  return to_fmi3(in->set_boolean(vr, n, values));
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String values[],
                         size_t nValues) {
  FLEXARM_INSTANCE(c)
  if (!sizes(in, "SetString", n, nValues)) return fmi3Error;
  return to_fmi3(in->set_string(vr, n, values));
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference[], size_t n, const size_t[], const fmi3Binary[],
                         size_t) {
  FLEXARM_INSTANCE(c)
  return n == 0 ? fmi3OK : to_fmi3(in->refuse("SetBinary", "this FMU has no variable of type Binary"));
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference[], size_t n, const fmi3Clock[]) {
  FLEXARM_INSTANCE(c)
  return n == 0 ? fmi3OK : to_fmi3(in->refuse("SetClock", "this FMU has no clock"));
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference, size_t*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetNumberOfVariableDependencies"));
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference, size_t[], fmi3ValueReference[], size_t[],
                                       fmi3DependencyKind[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetVariableDependencies"));
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* FMUState) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->get_state(FMUState));
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->set_state(FMUState));
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* FMUState) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->free_state(FMUState));
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState, size_t*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SerializedFMUStateSize"));
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState, fmi3Byte[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SerializeFMUState"));
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte[], size_t, fmi3FMUState*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("DeserializeFMUState"));
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3ValueReference[],
                                        size_t, const fmi3Float64[], size_t, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetDirectionalDerivative"));
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3ValueReference[],
                                    size_t, const fmi3Float64[], size_t, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetAdjointDerivative"));
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("EnterConfigurationMode (no structural parameters)"));
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("ExitConfigurationMode (no structural parameters)"));
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3Float64[],
                                  fmi3IntervalQualifier[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetIntervalDecimal (no clocks)"));
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3UInt64[], fmi3UInt64[],
                                   fmi3IntervalQualifier[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetIntervalFraction (no clocks)"));
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3Float64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetShiftDecimal (no clocks)"));
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference[], size_t, fmi3UInt64[], fmi3UInt64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetShiftFraction (no clocks)"));
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Float64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetIntervalDecimal (no clocks)"));
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3UInt64[],
                                   const fmi3UInt64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetIntervalFraction (no clocks)"));
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Float64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetShiftDecimal (no clocks)"));
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3UInt64[],
                                const fmi3UInt64[]) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetShiftFraction (no clocks)"));
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("EvaluateDiscreteStates (no event mode)"));
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean*, fmi3Boolean*, fmi3Boolean*, fmi3Boolean*,
                                    fmi3Boolean*, fmi3Float64*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("UpdateDiscreteStates (no event mode)"));
}

// Model Exchange: not offered.
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("EnterContinuousTimeMode"));
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean, fmi3Boolean*, fmi3Boolean*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("CompletedIntegratorStep"));
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetTime"));
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("SetContinuousStates"));
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetContinuousStateDerivatives"));
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetEventIndicators"));
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetContinuousStates"));
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetNominalsOfContinuousStates"));
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetNumberOfEventIndicators"));
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t*) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetNumberOfContinuousStates"));
}

// Co-Simulation.
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("EnterStepMode (no event mode: step mode follows initialization)"));
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference[], size_t, const fmi3Int32[],
                                    fmi3Float64[], size_t) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("GetOutputDerivatives"));
}
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean, fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation,
                      fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
  FLEXARM_INSTANCE(c)
  if (eventHandlingNeeded == nullptr || terminateSimulation == nullptr || earlyReturn == nullptr ||
      lastSuccessfulTime == nullptr)
    return to_fmi3(in->refuse("DoStep", "a null output argument"));
  const Status s = in->do_step(currentCommunicationPoint, communicationStepSize);
  *eventHandlingNeeded = fmi3False;
  *terminateSimulation = fmi3False;
  *earlyReturn = fmi3False;
  *lastSuccessfulTime = in->time();
  return to_fmi3(s);
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference, fmi3Float64) {
  FLEXARM_INSTANCE(c)
  return to_fmi3(in->unsupported("ActivateModelPartition (no Scheduled Execution)"));
}

}  // extern "C"
