/* FMI 3.0 interface over the model instance (instance.c): Co-Simulation (without event mode,
   intermediate update or early return) and Model Exchange (no event indicators, no clocks).
   Each function checks its arguments, maps the call onto the instance and returns the
   instance's status. Scalar variables only: nValues must equal nValueReferences. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"
#include "model_kernel.h"

#ifndef MODEL_GUID
#include "model_guid.h"  /* written by the build next to the generated kernel */
#endif

#define CHUNK 64  /* Int32 and Boolean values pass through a buffer of doubles this long */

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Callbacks;

static void log_fmi3(void *environment, const char *instance_name, Status status, const char *category, const char *message)
{
    (void)instance_name;
    const Callbacks *callbacks = (const Callbacks *)environment;
    callbacks->log_message(callbacks->environment, (fmi3Status)status, category, message);
}

static fmi3Instance instantiate(fmi3String instanceName, fmi3String instantiationToken, Interface interface,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                fmi3LogMessageCallback logMessage)
{
    if (!logMessage) return NULL;
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3Instantiate: the instantiation token does not match the model's " MODEL_GUID);
        return NULL;
    }
    Callbacks *callbacks = malloc(sizeof *callbacks);
    if (!callbacks) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "fmi3Instantiate: out of memory");
        return NULL;
    }
    callbacks->environment = instanceEnvironment;
    callbacks->log_message = logMessage;
    Instance *m = instance_new(instanceName, interface, log_fmi3, callbacks, loggingOn);
    if (!m) free(callbacks);
    return m;
}

static fmi3Status reject(fmi3Instance instance, const char *function, const char *what)
{
    return (fmi3Status)instance_reject((Instance *)instance, function, what);
}

/* ---- common functions ---- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{
    Instance *m = (Instance *)instance;
    (void)nCategories; (void)categories;
    if (!instance_check(m, "fmi3SetDebugLogging", ANY_LIVE | IN(STATE_ERROR))) return fmi3Error;
    m->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                          fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath; (void)visible;
    return instantiate(instanceName, instantiationToken, INTERFACE_MODEL_EXCHANGE, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                         fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "fmi3InstantiateCoSimulation: event mode and intermediate variables are not supported");
        return NULL;
    }
    return instantiate(instanceName, instantiationToken, INTERFACE_CO_SIMULATION, loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "fmi3InstantiateScheduledExecution: Scheduled Execution is not supported");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Instance *m = (Instance *)instance;
    if (!m) return;
    void *callbacks = m->environment;
    instance_free(m);
    free(callbacks);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *m = (Instance *)instance;
    Status status = instance_setup(m, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime,
                                   stopTimeDefined, stopTime);
    if (status > STATUS_WARNING) return (fmi3Status)status;
    return (fmi3Status)instance_enter_initialization(m, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return (fmi3Status)instance_exit_initialization((Instance *)instance, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    Instance *m = (Instance *)instance;
    if (!instance_check(m, "fmi3EnterEventMode", IN(STATE_STEP))) return fmi3Error;
    return m->interface == INTERFACE_MODEL_EXCHANGE ? fmi3OK
        : reject(instance, "fmi3EnterEventMode", "a Co-Simulation instance without event mode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)instance_terminate((Instance *)instance, "fmi3Terminate"); }
fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)instance_reset((Instance *)instance, "fmi3Reset"); }

/* ---- values ---- */

static int counts_match(fmi3Instance instance, const char *function, size_t nValueReferences, size_t nValues)
{
    if (nValues == nValueReferences) return 1;
    reject(instance, function, "nValues differs from nValueReferences (the model has no array variables)");
    return 0;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues)
{
    if (!counts_match(instance, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)instance_get((Instance *)instance, "fmi3GetFloat64", TYPE_REAL, valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues)
{
    if (!counts_match(instance, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)instance_set((Instance *)instance, "fmi3SetFloat64", TYPE_REAL, valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues)
{
    double buffer[CHUNK];
    if (!counts_match(instance, "fmi3GetInt32", nValueReferences, nValues)) return fmi3Error;
    if (nValues > 0 && (!valueReferences || !values)) return reject(instance, "fmi3GetInt32", "null argument");
    for (size_t at = 0; at < nValues; at += CHUNK) {
        size_t n = nValues - at < CHUNK ? nValues - at : CHUNK;
        Status status = instance_get((Instance *)instance, "fmi3GetInt32", TYPE_INTEGER, valueReferences + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi3Status)status;
        for (size_t i = 0; i < n; ++i) values[at + i] = (fmi3Int32)lround(buffer[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues)
{
    double buffer[CHUNK];
    if (!counts_match(instance, "fmi3SetInt32", nValueReferences, nValues)) return fmi3Error;
    if (nValues > 0 && (!valueReferences || !values)) return reject(instance, "fmi3SetInt32", "null argument");
    for (size_t at = 0; at < nValues; at += CHUNK) {
        size_t n = nValues - at < CHUNK ? nValues - at : CHUNK;
        for (size_t i = 0; i < n; ++i) buffer[i] = (double)values[at + i];
        Status status = instance_set((Instance *)instance, "fmi3SetInt32", TYPE_INTEGER, valueReferences + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi3Status)status;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues)
{
    double buffer[CHUNK];
    if (!counts_match(instance, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (nValues > 0 && (!valueReferences || !values)) return reject(instance, "fmi3GetBoolean", "null argument");
    for (size_t at = 0; at < nValues; at += CHUNK) {
        size_t n = nValues - at < CHUNK ? nValues - at : CHUNK;
        Status status = instance_get((Instance *)instance, "fmi3GetBoolean", TYPE_BOOLEAN, valueReferences + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi3Status)status;
        for (size_t i = 0; i < n; ++i) values[at + i] = buffer[i] != 0.0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues)
{
    double buffer[CHUNK];
    if (!counts_match(instance, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    if (nValues > 0 && (!valueReferences || !values)) return reject(instance, "fmi3SetBoolean", "null argument");
    for (size_t at = 0; at < nValues; at += CHUNK) {
        size_t n = nValues - at < CHUNK ? nValues - at : CHUNK;
        for (size_t i = 0; i < n; ++i) buffer[i] = values[at + i] ? 1.0 : 0.0;
        Status status = instance_set((Instance *)instance, "fmi3SetBoolean", TYPE_BOOLEAN, valueReferences + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi3Status)status;
    }
    return fmi3OK;
}

/* The types the model has no variables of: an empty call is fine, any other an error. */
#define NO_VARIABLES_OF(function, type, qualifier)                                                              \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                        qualifier type values[], size_t nValues)                                                 \
    {                                                                                                            \
        (void)valueReferences; (void)values; (void)nValues;                                                      \
        return nValueReferences == 0 ? fmi3OK : reject(instance, #function, "the model has no " #type " variables"); \
    }

NO_VARIABLES_OF(fmi3GetFloat32, fmi3Float32, )
NO_VARIABLES_OF(fmi3GetInt8, fmi3Int8, )
NO_VARIABLES_OF(fmi3GetUInt8, fmi3UInt8, )
NO_VARIABLES_OF(fmi3GetInt16, fmi3Int16, )
NO_VARIABLES_OF(fmi3GetUInt16, fmi3UInt16, )
NO_VARIABLES_OF(fmi3GetUInt32, fmi3UInt32, )
NO_VARIABLES_OF(fmi3GetInt64, fmi3Int64, )
NO_VARIABLES_OF(fmi3GetUInt64, fmi3UInt64, )
NO_VARIABLES_OF(fmi3GetString, fmi3String, )
NO_VARIABLES_OF(fmi3SetFloat32, fmi3Float32, const)
NO_VARIABLES_OF(fmi3SetInt8, fmi3Int8, const)
NO_VARIABLES_OF(fmi3SetUInt8, fmi3UInt8, const)
NO_VARIABLES_OF(fmi3SetInt16, fmi3Int16, const)
NO_VARIABLES_OF(fmi3SetUInt16, fmi3UInt16, const)
NO_VARIABLES_OF(fmi3SetUInt32, fmi3UInt32, const)
NO_VARIABLES_OF(fmi3SetInt64, fmi3Int64, const)
NO_VARIABLES_OF(fmi3SetUInt64, fmi3UInt64, const)
NO_VARIABLES_OF(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : reject(instance, "fmi3GetBinary", "the model has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : reject(instance, "fmi3SetBinary", "the model has no Binary variables");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[])
{
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : reject(instance, "fmi3GetClock", "the model has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[])
{
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : reject(instance, "fmi3SetClock", "the model has no clocks");
}

/* ---- dependencies and derivatives ---- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return reject(instance, "fmi3GetNumberOfVariableDependencies", "the dependencies are in the modelDescription");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return reject(instance, "fmi3GetVariableDependencies", "the dependencies are in the modelDescription");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
    return reject(instance, "fmi3GetDirectionalDerivative", "not provided by this FMU");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
    return reject(instance, "fmi3GetAdjointDerivative", "not provided by this FMU");
}

/* ---- FMU state ---- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)instance_get_state((Instance *)instance, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return (fmi3Status)instance_set_state((Instance *)instance, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)instance;
    if (FMUState && *FMUState) { free(*FMUState); *FMUState = NULL; }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    return (fmi3Status)instance_serialized_size((Instance *)instance, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    return (fmi3Status)instance_serialize((Instance *)instance, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState)
{
    return (fmi3Status)instance_deserialize((Instance *)instance, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ---- configuration, clocks, discrete states (none in this model) ---- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return reject(instance, "fmi3EnterConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return reject(instance, "fmi3ExitConfigurationMode", "the model has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return reject(instance, "fmi3GetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return reject(instance, "fmi3GetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                               fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return reject(instance, "fmi3GetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return reject(instance, "fmi3GetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                  const fmi3Float64 intervals[])
{
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return reject(instance, "fmi3SetIntervalDecimal", "the model has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return reject(instance, "fmi3SetIntervalFraction", "the model has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                               const fmi3Float64 shifts[])
{
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return reject(instance, "fmi3SetShiftDecimal", "the model has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return reject(instance, "fmi3SetShiftFraction", "the model has no clocks");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return instance_check((Instance *)instance, "fmi3EvaluateDiscreteStates", IN(STATE_STEP)) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged, fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    if (!instance_check((Instance *)instance, "fmi3UpdateDiscreteStates", IN(STATE_STEP))) return fmi3Error;
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged
        || !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return reject(instance, "fmi3UpdateDiscreteStates", "null argument");
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}

/* ---- Model Exchange ---- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Instance *m = (Instance *)instance;
    if (!instance_check(m, "fmi3EnterContinuousTimeMode", IN(STATE_STEP))) return fmi3Error;
    return m->interface == INTERFACE_MODEL_EXCHANGE ? fmi3OK
        : reject(instance, "fmi3EnterContinuousTimeMode", "a Co-Simulation instance: the FMU integrates itself (fmi3DoStep)");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    if (fmi3EnterContinuousTimeMode(instance) != fmi3OK) return fmi3Error;
    if (!enterEventMode || !terminateSimulation) return reject(instance, "fmi3CompletedIntegratorStep", "null argument");
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    return (fmi3Status)instance_set_time((Instance *)instance, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    return (fmi3Status)instance_set_states((Instance *)instance, "fmi3SetContinuousStates", continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates)
{
    return (fmi3Status)instance_get_derivatives((Instance *)instance, "fmi3GetContinuousStateDerivatives", derivatives,
                                                nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators;
    return nEventIndicators == 0 ? fmi3OK : reject(instance, "fmi3GetEventIndicators", "the model has no event indicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    return (fmi3Status)instance_get_states((Instance *)instance, "fmi3GetContinuousStates", continuousStates, nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{
    return (fmi3Status)instance_get_nominals((Instance *)instance, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    if (!instance_check((Instance *)instance, "fmi3GetNumberOfEventIndicators", ANY_LIVE)) return fmi3Error;
    if (!nEventIndicators) return reject(instance, "fmi3GetNumberOfEventIndicators", "null argument");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    if (!instance_check((Instance *)instance, "fmi3GetNumberOfContinuousStates", ANY_LIVE)) return fmi3Error;
    if (!nContinuousStates) return reject(instance, "fmi3GetNumberOfContinuousStates", "null argument");
    *nContinuousStates = (size_t)MODEL_NX;
    return fmi3OK;
}

/* ---- Co-Simulation ---- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return reject(instance, "fmi3EnterStepMode", "a Co-Simulation instance without event mode is in step mode already");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return reject(instance, "fmi3GetOutputDerivatives", "output derivatives are not provided");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *m = (Instance *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return reject(instance, "fmi3DoStep", "null argument");
    Status status = instance_do_step(m, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = m->solver.time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return reject(instance, "fmi3ActivateModelPartition", "Scheduled Execution is not supported");
}
