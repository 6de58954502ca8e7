/* FMI 2.0 interface over the model instance (instance.c): Co-Simulation (the FMU integrates
   with its own solver) and Model Exchange (the importer integrates the states; the model is
   event-free, so event mode has nothing to iterate). Each function checks its arguments,
   maps the call onto the instance and returns the instance's status. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"
#include "model_kernel.h"

#ifndef MODEL_GUID
#include "model_guid.h"  /* written by the build next to the generated kernel */
#endif

#define CHUNK 64  /* Integer and Boolean values pass through a buffer of doubles this long */

static void log_fmi2(void *environment, const char *instance_name, Status status, const char *category, const char *message)
{
    const fmi2CallbackFunctions *callbacks = (const fmi2CallbackFunctions *)environment;
    callbacks->logger(callbacks->componentEnvironment, instance_name, (fmi2Status)status, category, "%s", message);
}

/* ---- common functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    Instance *m = (Instance *)c;
    (void)nCategories; (void)categories;
    if (!instance_check(m, "fmi2SetDebugLogging", ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
    m->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->logger) return NULL;
    const char *name = instanceName ? instanceName : "";
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "fmi2Instantiate: unknown FMU type %d (Model Exchange 0, Co-Simulation 1)", (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "fmi2Instantiate: GUID '%s' does not match the model's '%s'", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    fmi2CallbackFunctions *callbacks = malloc(sizeof *callbacks);
    if (!callbacks) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    *callbacks = *functions;
    Instance *m = instance_new(name, fmuType == fmi2CoSimulation ? INTERFACE_CO_SIMULATION : INTERFACE_MODEL_EXCHANGE,
                               log_fmi2, callbacks, loggingOn);
    if (!m) free(callbacks);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!m) return;
    void *callbacks = m->environment;
    instance_free(m);
    free(callbacks);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    return (fmi2Status)instance_setup((Instance *)c, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                                      stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return (fmi2Status)instance_enter_initialization((Instance *)c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return (fmi2Status)instance_exit_initialization((Instance *)c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)instance_terminate((Instance *)c, "fmi2Terminate"); }
fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)instance_reset((Instance *)c, "fmi2Reset"); }

/* ---- values ---- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return (fmi2Status)instance_get((Instance *)c, "fmi2GetReal", TYPE_REAL, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return (fmi2Status)instance_set((Instance *)c, "fmi2SetReal", TYPE_REAL, vr, nvr, value);
}

/* Integer and Boolean values, chunk by chunk through doubles (every value is held as one). */
static fmi2Status get_ints(fmi2Component c, const char *function, int type, const fmi2ValueReference vr[], size_t nvr,
                           int value[])
{
    double buffer[CHUNK];
    if (nvr > 0 && (!vr || !value)) return (fmi2Status)instance_reject((Instance *)c, function, "null argument");
    for (size_t at = 0; at < nvr; at += CHUNK) {
        size_t n = nvr - at < CHUNK ? nvr - at : CHUNK;
        Status status = instance_get((Instance *)c, function, type, vr + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi2Status)status;
        for (size_t i = 0; i < n; ++i) value[at + i] = type == TYPE_BOOLEAN ? buffer[i] != 0.0 : (int)lround(buffer[i]);
    }
    return fmi2OK;
}

static fmi2Status set_ints(fmi2Component c, const char *function, int type, const fmi2ValueReference vr[], size_t nvr,
                           const int value[])
{
    double buffer[CHUNK];
    if (nvr > 0 && (!vr || !value)) return (fmi2Status)instance_reject((Instance *)c, function, "null argument");
    for (size_t at = 0; at < nvr; at += CHUNK) {
        size_t n = nvr - at < CHUNK ? nvr - at : CHUNK;
        for (size_t i = 0; i < n; ++i) buffer[i] = type == TYPE_BOOLEAN ? (value[at + i] ? 1.0 : 0.0) : (double)value[at + i];
        Status status = instance_set((Instance *)c, function, type, vr + at, n, buffer);
        if (status > STATUS_WARNING) return (fmi2Status)status;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_ints(c, "fmi2GetInteger", TYPE_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_ints(c, "fmi2GetBoolean", TYPE_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_ints(c, "fmi2SetInteger", TYPE_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_ints(c, "fmi2SetBoolean", TYPE_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)instance_reject((Instance *)c, "fmi2GetString", "the model has no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : (fmi2Status)instance_reject((Instance *)c, "fmi2SetString", "the model has no String variables");
}

/* ---- FMU state ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)instance_get_state((Instance *)c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    return (fmi2Status)instance_set_state((Instance *)c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    if (FMUstate && *FMUstate) { free(*FMUstate); *FMUstate = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    return (fmi2Status)instance_serialized_size((Instance *)c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    return (fmi2Status)instance_serialize((Instance *)c, "fmi2SerializeFMUstate", FMUstate,
                                          (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)instance_deserialize((Instance *)c, "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serializedState, size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2GetDirectionalDerivative", "not provided by this FMU");
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2SetRealInputDerivatives", "input derivatives are not supported (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2GetRealOutputDerivatives", "output derivatives are not provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)instance_do_step((Instance *)c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return (fmi2Status)instance_reject((Instance *)c, "fmi2CancelStep", "steps are synchronous and cannot be cancelled");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2GetStatus", "no asynchronous status");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = m->solver.time; return fmi2OK; }
    return (fmi2Status)instance_reject(m, "fmi2GetRealStatus", "unsupported status kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2GetIntegerStatus", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return (fmi2Status)instance_reject(m, "fmi2GetBooleanStatus", "unsupported status kind");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return (fmi2Status)instance_reject((Instance *)c, "fmi2GetStringStatus", "no string status");
}

/* ---- Model Exchange (the event and continuous-time modes are one: the model has no events) ---- */

static fmi2Status exchange_only(fmi2Component c, const char *function)
{
    Instance *m = (Instance *)c;
    if (!instance_check(m, function, IN(STATE_STEP))) return fmi2Error;
    if (m->interface != INTERFACE_MODEL_EXCHANGE)
        return (fmi2Status)instance_reject(m, function, "a Co-Simulation instance: the FMU integrates itself (fmi2DoStep)");
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { return exchange_only(c, "fmi2EnterEventMode"); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return exchange_only(c, "fmi2EnterContinuousTimeMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    if (exchange_only(c, "fmi2NewDiscreteStates") != fmi2OK) return fmi2Error;
    if (!info) return (fmi2Status)instance_reject((Instance *)c, "fmi2NewDiscreteStates", "null argument");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    if (exchange_only(c, "fmi2CompletedIntegratorStep") != fmi2OK) return fmi2Error;
    if (!enterEventMode || !terminateSimulation)
        return (fmi2Status)instance_reject((Instance *)c, "fmi2CompletedIntegratorStep", "null argument");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    return (fmi2Status)instance_set_time((Instance *)c, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    return (fmi2Status)instance_set_states((Instance *)c, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    return (fmi2Status)instance_get_derivatives((Instance *)c, "fmi2GetDerivatives", dx, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni)
{
    (void)z;
    Instance *m = (Instance *)c;
    if (!instance_check(m, "fmi2GetEventIndicators", ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
    return ni == 0 ? fmi2OK : (fmi2Status)instance_reject(m, "fmi2GetEventIndicators", "the model has no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return (fmi2Status)instance_get_states((Instance *)c, "fmi2GetContinuousStates", x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    return (fmi2Status)instance_get_nominals((Instance *)c, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}
