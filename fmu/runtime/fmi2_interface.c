/* FMI 2.0 interface over a generated model kernel and the solver: Co-Simulation (the FMU
   integrates with its own solver) and Model Exchange (the importer integrates the states;
   the model is event-free, so event mode has nothing to iterate).
   Every call checks the instance state and its arguments and logs through the callback
   before it returns fmi2Error. There is no global state: all data lives in the instance. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_kernel.h"
#include "solver.h"

#ifndef MODEL_GUID
#include "model_guid.h"  /* written by the build next to the generated kernel */
#endif

typedef enum { STATE_INSTANTIATED, STATE_INITIALIZATION, STATE_STEP, STATE_TERMINATED, STATE_ERROR } InstanceState;

typedef struct {
    fmi2CallbackFunctions callbacks;
    fmi2Type type;            /* Co-Simulation or Model Exchange */
    char *name;
    int logging_on;
    InstanceState state;
    Solver solver;
    unsigned char *kind_of;   /* variable kind by value reference */
    unsigned char *type_of;   /* value type (TYPE_*) by value reference */
    int *variable_of;         /* row of MODEL_VARIABLES by value reference, -1 if none */
    double *warned_value;     /* per input check: the value last warned about (NAN: none) */
    int outputs_valid;        /* algebraics agree with the current inputs and parameters */
    double *derivatives;      /* Model Exchange: the state derivatives at the current point */
    int derivatives_valid;
    double stop_time;
} Instance;

/* An FMU state holds everything a step depends on, the solver's Jacobian and cached
   derivative included, so that a restored state continues bit for bit as the original. */
typedef struct {
    unsigned int magic;
    int ny, np, nx;
    InstanceState state;
    double time, h, span;
    int outputs_valid, jac_valid, jac_age, derivative_valid;
} StateHeader;

#define STATE_MAGIC 0x44435432u /* "DCT2" */

static void log_message(Instance *m, fmi2Status status, const char *category, const char *format, ...)
{
    if (!m || !m->callbacks.logger) return;
    if (status == fmi2OK && !m->logging_on) return;
    char buffer[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    m->callbacks.logger(m->callbacks.componentEnvironment, m->name, status, category, "%s", buffer);
}

static fmi2Status fail(Instance *m, const char *function, const char *what)
{
    log_message(m, fmi2Error, "logStatusError", "%s: %s", function, what);
    m->state = STATE_ERROR;
    return fmi2Error;
}

/* Argument errors that leave the instance usable. */
static fmi2Status reject(Instance *m, const char *function, const char *what)
{
    log_message(m, fmi2Error, "logStatusError", "%s: %s", function, what);
    return fmi2Error;
}

static int check_instance(Instance *m, const char *function, unsigned allowed)
{
    if (!m) return 0;
    if (!(allowed & (1u << m->state))) {
        log_message(m, fmi2Error, "logStatusError", "%s: not allowed in the current state (%d)", function, (int)m->state);
        return 0;
    }
    return 1;
}

#define IN(state) (1u << (state))
#define ANY_LIVE (IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP) | IN(STATE_TERMINATED))

/* Name of the variable behind a value reference, for messages. */
static const char *variable_name(fmi2ValueReference vr)
{
    for (int v = 0; v < MODEL_NVARIABLES; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        if ((fmi2ValueReference)((var->column == COLUMN_Y ? 0 : MODEL_NY) + var->index) == vr) return var->name;
    }
    return "?";
}

static void load_start_values(Instance *m)
{
    Solver *s = &m->solver;
    memset(s->y, 0, (size_t)s->ny * sizeof(double));
    memset(s->p, 0, (size_t)s->np * sizeof(double));
    for (int v = 0; v < MODEL_NVARIABLES; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        (var->column == COLUMN_Y ? s->y : s->p)[var->index] = var->start;
    }
    model_update_parameters(s->p);
    s->time = 0.0;
    s->h = 0.0;
    s->span = 0.0;
    s->steps = s->rejected = s->jacobians = s->evaluations = 0;
    solver_touch(s, 1);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    for (int k = 0; k < MODEL_NINPUT_CHECKS; ++k) m->warned_value[k] = NAN;
}

/* Parameters within their declared min/max, and finite. */
static int parameters_valid(Instance *m, const char *function)
{
    const Solver *s = &m->solver;
    for (int v = 0; v < MODEL_NVARIABLES; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        if (var->column != COLUMN_P || var->kind == KIND_INPUT) continue;
        double value = s->p[var->index];
        if (!isfinite(value)) {
            log_message(m, fmi2Error, "logStatusError", "%s: parameter '%s' is not finite", function, var->name);
            return 0;
        }
        if ((var->has_min && value < var->min) || (var->has_max && value > var->max)) {
            log_message(m, fmi2Error, "logStatusError", "%s: parameter '%s' = %g is outside [%g, %g]", function,
                        var->name, value, var->has_min ? var->min : -INFINITY, var->has_max ? var->max : INFINITY);
            return 0;
        }
    }
    return 1;
}

static int refresh_derivatives(Instance *m, const char *function)
{
    if (m->derivatives_valid) return 1;
    Solver *s = &m->solver;
    s->message[0] = '\0';
    if (solver_derivatives(s, m->derivatives) != 0) {
        fail(m, function, s->message);
        return 0;
    }
    m->derivatives_valid = 1;
    return 1;
}

static int refresh_outputs(Instance *m, const char *function)
{
    if (m->outputs_valid) return 1;
    Solver *s = &m->solver;
    s->message[0] = '\0';
    if (solver_project(s, s->time, s->y) != 0) {
        fail(m, function, s->message);
        return 0;
    }
    m->outputs_valid = 1;
    return 1;
}

/* ---- common functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    Instance *m = (Instance *)c;
    (void)nCategories; (void)categories;
    if (!check_instance(m, "fmi2SetDebugLogging", ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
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
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->callbacks = *functions;
    m->name = malloc(strlen(name) + 1);
    m->kind_of = calloc((size_t)(MODEL_NY + MODEL_NP), 1);
    m->type_of = calloc((size_t)(MODEL_NY + MODEL_NP), 1);
    m->variable_of = malloc((size_t)(MODEL_NY + MODEL_NP) * sizeof(int));
    m->warned_value = malloc((size_t)(MODEL_NINPUT_CHECKS + 1) * sizeof(double));
    m->derivatives = calloc((size_t)MODEL_NX + 1, sizeof(double));
    if (!m->name || !m->kind_of || !m->type_of || !m->variable_of || !m->warned_value || !m->derivatives
        || solver_init(&m->solver, MODEL_NY, MODEL_NP, MODEL_NX) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        free(m->name); free(m->kind_of); free(m->type_of); free(m->variable_of); free(m->warned_value);
        free(m->derivatives); free(m);
        return NULL;
    }
    m->type = fmuType;
    strcpy(m->name, name);
    memset(m->kind_of, KIND_LOCAL, (size_t)(MODEL_NY + MODEL_NP));
    for (int vr = 0; vr < MODEL_NY + MODEL_NP; ++vr) m->variable_of[vr] = -1;
    for (int v = 0; v < MODEL_NVARIABLES; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        int vr = (var->column == COLUMN_Y ? 0 : MODEL_NY) + var->index;
        m->kind_of[vr] = (unsigned char)var->kind;
        m->type_of[vr] = (unsigned char)var->type;
        m->variable_of[vr] = v;
    }
    m->logging_on = loggingOn ? 1 : 0;
    m->state = STATE_INSTANTIATED;
    load_start_values(m);
    log_message(m, fmi2OK, "logAll", "instantiated %s: %d states, %d algebraic slots, %d blocks",
                MODEL_NAME, MODEL_NX, MODEL_NY - MODEL_NX, MODEL_NBLOCKS);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!m) return;
    solver_free(&m->solver);
    free(m->kind_of);
    free(m->type_of);
    free(m->variable_of);
    free(m->warned_value);
    free(m->derivatives);
    free(m->name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2SetupExperiment", IN(STATE_INSTANTIATED))) return fmi2Error;
    if (toleranceDefined) {
        if (!(tolerance > 0.0) || !isfinite(tolerance)) return reject(m, "fmi2SetupExperiment", "tolerance must be positive");
        m->solver.rtol = tolerance;
        m->solver.atol = tolerance;
    }
    if (!isfinite(startTime)) return reject(m, "fmi2SetupExperiment", "start time is not finite");
    m->solver.time = startTime;
    m->stop_time = stopTimeDefined ? stopTime : INFINITY;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2EnterInitializationMode", IN(STATE_INSTANTIATED))) return fmi2Error;
    m->state = STATE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2ExitInitializationMode", IN(STATE_INITIALIZATION))) return fmi2Error;
    model_update_parameters(m->solver.p);
    if (!parameters_valid(m, "fmi2ExitInitializationMode")) {
        m->state = STATE_ERROR;
        return fmi2Error;
    }
    solver_touch(&m->solver, 1);
    m->outputs_valid = 0;
    if (!refresh_outputs(m, "fmi2ExitInitializationMode")) return fmi2Error;
    m->state = STATE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2Terminate", IN(STATE_STEP))) return fmi2Error;
    const Solver *s = &m->solver;
    log_message(m, fmi2OK, "logAll", "terminated at t=%g: %ld internal steps (%ld rejected), %ld Jacobians, %ld model evaluations",
                s->time, s->steps, s->rejected, s->jacobians, s->evaluations);
    m->state = STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2Reset", ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
    /* back to the state right after fmi2Instantiate: start values, default tolerance */
    load_start_values(m);
    m->solver.rtol = m->solver.atol = SOLVER_DEFAULT_TOLERANCE;
    m->state = STATE_INSTANTIATED;
    return fmi2OK;
}

/* ---- values ---- */

static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean"};

/* A value reference the model has, of the type the call is for. */
static int is_derivative(fmi2ValueReference vr)
{
    return vr >= (fmi2ValueReference)(MODEL_NY + MODEL_NP) && vr < (fmi2ValueReference)(MODEL_NY + MODEL_NP + MODEL_NX);
}

static int reference_valid(Instance *m, const char *function, int type, fmi2ValueReference vr)
{
    if (is_derivative(vr) && type == TYPE_REAL) return 1;
    if (vr >= (fmi2ValueReference)(MODEL_NY + MODEL_NP)) {
        log_message(m, fmi2Error, "logStatusError", "%s: unknown value reference %u", function, vr);
        return 0;
    }
    if (m->type_of[vr] != type) {
        log_message(m, fmi2Error, "logStatusError", "%s: '%s' (value reference %u) is of type %s", function,
                    variable_name(vr), vr, TYPE_NAME[m->type_of[vr]]);
        return 0;
    }
    return 1;
}

/* One reader for the three value types: every value is held as a double. */
static fmi2Status get_values(Instance *m, const char *function, int type, const fmi2ValueReference vr[], size_t nvr,
                             fmi2Real reals[], fmi2Integer integers[], fmi2Boolean booleans[])
{
    if (!check_instance(m, function, ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
    if (nvr > 0 && (!vr || !(reals || integers || booleans))) return reject(m, function, "null argument");
    for (size_t i = 0; i < nvr; ++i) {
        if (!reference_valid(m, function, type, vr[i])) return fmi2Error;
    }
    if (m->state == STATE_STEP || m->state == STATE_INITIALIZATION) {
        if (!refresh_outputs(m, function)) return fmi2Error;
        for (size_t i = 0; i < nvr; ++i) {
            if (is_derivative(vr[i]) && !refresh_derivatives(m, function)) return fmi2Error;
        }
    }
    const Solver *s = &m->solver;
    for (size_t i = 0; i < nvr; ++i) {
        double value = is_derivative(vr[i]) ? m->derivatives[vr[i] - MODEL_NY - MODEL_NP]
            : vr[i] < (fmi2ValueReference)MODEL_NY ? s->y[vr[i]] : s->p[vr[i] - MODEL_NY];
        if (type == TYPE_REAL) reals[i] = value;
        else if (type == TYPE_INTEGER) integers[i] = (fmi2Integer)lround(value);
        else booleans[i] = value != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

/* One writer for the three value types. Everything is checked first, so that a rejected
   call changes nothing. */
static fmi2Status set_values(Instance *m, const char *function, int type, const fmi2ValueReference vr[], size_t nvr,
                             const fmi2Real reals[], const fmi2Integer integers[], const fmi2Boolean booleans[])
{
    if (!check_instance(m, function, IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP))) return fmi2Error;
    if (nvr > 0 && (!vr || !(reals || integers || booleans))) return reject(m, function, "null argument");
    Solver *s = &m->solver;
    int parameters_changed = 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (!reference_valid(m, function, type, vr[i])) return fmi2Error;
        if (is_derivative(vr[i])) {
            log_message(m, fmi2Error, "logStatusError", "%s: value reference %u is a state derivative: it cannot be set", function, vr[i]);
            return fmi2Error;
        }
        int kind = m->kind_of[vr[i]];
        /* Integer and Boolean parameters may size arrays: they are fixed after initialization */
        int settable = kind == KIND_INPUT
            || (kind == KIND_PARAMETER && (type == TYPE_REAL || m->state != STATE_STEP))
            || (kind == KIND_STATE && m->state != STATE_STEP);
        if (!settable) {
            log_message(m, fmi2Error, "logStatusError", "%s: '%s' (value reference %u) cannot be set in this state", function, variable_name(vr[i]), vr[i]);
            return fmi2Error;
        }
        if (type == TYPE_REAL && !isfinite(reals[i])) {
            log_message(m, fmi2Error, "logStatusError", "%s: value for '%s' is not finite (%g)", function, variable_name(vr[i]), reals[i]);
            return fmi2Error;
        }
        /* inputs are checked against their declared range at once (parameters at initialization) */
        const ModelVariable *var = m->variable_of[vr[i]] >= 0 ? &MODEL_VARIABLES[m->variable_of[vr[i]]] : NULL;
        double value = type == TYPE_REAL ? reals[i] : type == TYPE_INTEGER ? (double)integers[i] : (booleans[i] ? 1.0 : 0.0);
        if (kind == KIND_INPUT && var && ((var->has_min && value < var->min) || (var->has_max && value > var->max))) {
            log_message(m, fmi2Error, "logStatusError", "%s: input '%s' = %g is outside [%g, %g]", function, var->name,
                        value, var->has_min ? var->min : -INFINITY, var->has_max ? var->max : INFINITY);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; ++i) {
        double value = type == TYPE_REAL ? reals[i] : type == TYPE_INTEGER ? (double)integers[i] : (booleans[i] ? 1.0 : 0.0);
        if (vr[i] < (fmi2ValueReference)MODEL_NY) s->y[vr[i]] = value;
        else s->p[vr[i] - MODEL_NY] = value;
        if (m->kind_of[vr[i]] == KIND_PARAMETER) parameters_changed = 1;
    }
    if (parameters_changed) {
        model_update_parameters(s->p);
        if (m->state == STATE_STEP && !parameters_valid(m, function)) {
            m->state = STATE_ERROR;
            return fmi2Error;
        }
    }
    solver_touch(s, parameters_changed);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return get_values((Instance *)c, "fmi2GetReal", TYPE_REAL, vr, nvr, value, NULL, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values((Instance *)c, "fmi2GetInteger", TYPE_INTEGER, vr, nvr, NULL, value, NULL);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values((Instance *)c, "fmi2GetBoolean", TYPE_BOOLEAN, vr, nvr, NULL, NULL, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values((Instance *)c, "fmi2SetReal", TYPE_REAL, vr, nvr, value, NULL, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values((Instance *)c, "fmi2SetInteger", TYPE_INTEGER, vr, nvr, NULL, value, NULL);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values((Instance *)c, "fmi2SetBoolean", TYPE_BOOLEAN, vr, nvr, NULL, NULL, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : reject((Instance *)c, "fmi2GetString", "the model has no String variables");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : reject((Instance *)c, "fmi2SetString", "the model has no String variables");
}

/* ---- FMU state ---- */

static size_t state_size(void)
{
    return sizeof(StateHeader)
        + (size_t)(MODEL_NY + MODEL_NP + MODEL_NX + MODEL_NX * MODEL_NX) * sizeof(double);
}

static unsigned char *put(unsigned char *at, const double *from, int n)
{
    memcpy(at, from, (size_t)n * sizeof(double));
    return at + (size_t)n * sizeof(double);
}

static const unsigned char *get(const unsigned char *at, double *to, int n)
{
    memcpy(to, at, (size_t)n * sizeof(double));
    return at + (size_t)n * sizeof(double);
}

static void state_write(const Instance *m, unsigned char *buffer)
{
    const Solver *s = &m->solver;
    StateHeader header = {STATE_MAGIC, MODEL_NY, MODEL_NP, MODEL_NX, m->state, s->time, s->h, s->span,
                          m->outputs_valid, s->jac_valid, s->jac_age, s->derivative_valid};
    memcpy(buffer, &header, sizeof header);
    unsigned char *at = buffer + sizeof header;
    at = put(at, s->y, MODEL_NY);
    at = put(at, s->p, MODEL_NP);
    at = put(at, s->dx0, MODEL_NX);
    put(at, s->jac, MODEL_NX * MODEL_NX);
}

static int header_valid(const StateHeader *header)
{
    return header->magic == STATE_MAGIC && header->ny == MODEL_NY && header->np == MODEL_NP && header->nx == MODEL_NX;
}

static int state_read(Instance *m, const unsigned char *buffer, size_t size)
{
    StateHeader header;
    Solver *s = &m->solver;
    if (size != state_size()) return 0;
    memcpy(&header, buffer, sizeof header);
    if (!header_valid(&header)) return 0;
    const unsigned char *at = buffer + sizeof header;
    at = get(at, s->y, MODEL_NY);
    at = get(at, s->p, MODEL_NP);
    at = get(at, s->dx0, MODEL_NX);
    get(at, s->jac, MODEL_NX * MODEL_NX);
    m->state = header.state;
    s->time = header.time;
    s->h = header.h;
    s->span = header.span;
    m->outputs_valid = header.outputs_valid;
    s->jac_valid = header.jac_valid;
    s->lu_h = -1.0;  /* the LU is not part of the state: refactor from the restored Jacobian */
    m->derivatives_valid = 0;
    s->jac_age = header.jac_age;
    s->derivative_valid = header.derivative_valid;
    return 1;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2GetFMUstate", ANY_LIVE)) return fmi2Error;
    if (!FMUstate) return reject(m, "fmi2GetFMUstate", "null argument");
    unsigned char *buffer = *FMUstate ? (unsigned char *)*FMUstate : malloc(state_size());
    if (!buffer) return reject(m, "fmi2GetFMUstate", "out of memory");
    state_write(m, buffer);
    *FMUstate = buffer;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2SetFMUstate", ANY_LIVE | IN(STATE_ERROR))) return fmi2Error;
    if (!FMUstate || !state_read(m, (const unsigned char *)FMUstate, state_size()))
        return reject(m, "fmi2SetFMUstate", "invalid FMU state");
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)c;
    if (FMUstate && *FMUstate) { free(*FMUstate); *FMUstate = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2SerializedFMUstateSize", ANY_LIVE)) return fmi2Error;
    if (!FMUstate || !size) return reject(m, "fmi2SerializedFMUstateSize", "null argument");
    *size = state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2SerializeFMUstate", ANY_LIVE)) return fmi2Error;
    if (!FMUstate || !serializedState || size < state_size()) return reject(m, "fmi2SerializeFMUstate", "buffer too small or null");
    memcpy(serializedState, FMUstate, state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, "fmi2DeSerializeFMUstate", ANY_LIVE)) return fmi2Error;
    if (!serializedState || !FMUstate || size != state_size()) return reject(m, "fmi2DeSerializeFMUstate", "size does not match this model");
    StateHeader header;
    memcpy(&header, serializedState, sizeof header);
    if (!header_valid(&header)) return reject(m, "fmi2DeSerializeFMUstate", "serialized state is not from this model");
    unsigned char *buffer = *FMUstate ? (unsigned char *)*FMUstate : malloc(size);
    if (!buffer) return reject(m, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(buffer, serializedState, size);
    *FMUstate = buffer;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return reject((Instance *)c, "fmi2GetDirectionalDerivative", "not provided by this FMU");
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return reject((Instance *)c, "fmi2SetRealInputDerivatives", "input derivatives are not supported (inputs are held constant over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return reject((Instance *)c, "fmi2GetRealOutputDerivatives", "output derivatives are not provided");
}

/* Inputs the model does not accept (their `_valid` companion is 0): one warning per new value. */
static int warn_rejected_inputs(Instance *m)
{
    const Solver *s = &m->solver;
    int warned = 0;
    for (int k = 0; k < MODEL_NINPUT_CHECKS; ++k) {
        const ModelInputCheck *check = &MODEL_INPUT_CHECKS[k];
        double value = check->input_vr < MODEL_NY ? s->y[check->input_vr] : s->p[check->input_vr - MODEL_NY];
        double valid = check->valid_vr < MODEL_NY ? s->y[check->valid_vr] : s->p[check->valid_vr - MODEL_NY];
        if (valid != 0.0 || value == m->warned_value[k]) continue;
        m->warned_value[k] = value;
        log_message(m, fmi2Warning, "logStatusWarning", "input '%s' = %g is not accepted: %s", check->name, value, check->meaning);
        warned = 1;
    }
    return warned;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *m = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!check_instance(m, "fmi2DoStep", IN(STATE_STEP))) return fmi2Error;
    Solver *s = &m->solver;
    if (m->type != fmi2CoSimulation) return reject(m, "fmi2DoStep", "a Model Exchange instance has no fmi2DoStep: the importer integrates");
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize))
        return reject(m, "fmi2DoStep", "communication step size must be positive and finite");
    if (fabs(currentCommunicationPoint - s->time) > 1e-9 * fmax(1.0, fabs(s->time))) {
        char what[160];
        snprintf(what, sizeof what, "communication point %.17g does not match the model time %.17g", currentCommunicationPoint, s->time);
        return reject(m, "fmi2DoStep", what);
    }
    s->message[0] = '\0';
    s->time = currentCommunicationPoint;
    if (solver_advance(s, communicationStepSize, currentCommunicationPoint + communicationStepSize) != 0) {
        char what[600];
        snprintf(what, sizeof what, "integration failed: %s", s->message[0] ? s->message : "unknown reason");
        return fail(m, "fmi2DoStep", what);
    }
    m->outputs_valid = 1;
    return warn_rejected_inputs(m) ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return reject((Instance *)c, "fmi2CancelStep", "steps are synchronous and cannot be cancelled");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return reject((Instance *)c, "fmi2GetStatus", "no asynchronous status");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = m->solver.time; return fmi2OK; }
    return reject(m, "fmi2GetRealStatus", "unsupported status kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return reject((Instance *)c, "fmi2GetIntegerStatus", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *m = (Instance *)c;
    if (!m || !value) return fmi2Error;
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return reject(m, "fmi2GetBooleanStatus", "unsupported status kind");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return reject((Instance *)c, "fmi2GetStringStatus", "no string status");
}

/* ---- Model Exchange entry points: not supported, present so the library links for any importer ---- */

/* ---- Model Exchange ---- */

/* Model Exchange calls: an instance of that type, after initialization (the FMI 2.0 event
   and continuous-time modes are one here: the model has no events). */
static Instance *me_instance(fmi2Component c, const char *function, unsigned allowed)
{
    Instance *m = (Instance *)c;
    if (!check_instance(m, function, allowed)) return NULL;
    if (m->type != fmi2ModelExchange) {
        reject(m, function, "a Co-Simulation instance: the FMU integrates itself (fmi2DoStep)");
        return NULL;
    }
    return m;
}

#define ME_ANY (IN(STATE_INITIALIZATION) | IN(STATE_STEP) | IN(STATE_TERMINATED) | IN(STATE_ERROR))

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return me_instance(c, "fmi2EnterEventMode", IN(STATE_STEP)) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *m = me_instance(c, "fmi2NewDiscreteStates", IN(STATE_STEP));
    if (!m) return fmi2Error;
    if (!info) return reject(m, "fmi2NewDiscreteStates", "null argument");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return me_instance(c, "fmi2EnterContinuousTimeMode", IN(STATE_STEP)) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *m = me_instance(c, "fmi2CompletedIntegratorStep", IN(STATE_STEP));
    if (!m) return fmi2Error;
    if (!enterEventMode || !terminateSimulation) return reject(m, "fmi2CompletedIntegratorStep", "null argument");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    Instance *m = me_instance(c, "fmi2SetTime", IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP));
    if (!m) return fmi2Error;
    if (!isfinite(time)) return reject(m, "fmi2SetTime", "time is not finite");
    m->solver.time = time;
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return fmi2OK;
}

static int states_count_valid(Instance *m, const char *function, const void *array, size_t nx)
{
    if (nx != (size_t)MODEL_NX) {
        char what[120];
        snprintf(what, sizeof what, "%zu states given, the model has %d", nx, MODEL_NX);
        reject(m, function, what);
        return 0;
    }
    if (nx > 0 && !array) {
        reject(m, function, "null argument");
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Instance *m = me_instance(c, "fmi2SetContinuousStates", IN(STATE_STEP));
    if (!m || !states_count_valid(m, "fmi2SetContinuousStates", x, nx)) return fmi2Error;
    for (size_t i = 0; i < nx; ++i) {
        if (!isfinite(x[i])) return reject(m, "fmi2SetContinuousStates", "a state is not finite");
    }
    memcpy(m->solver.y, x, nx * sizeof(double));
    solver_touch(&m->solver, 0);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx)
{
    Instance *m = me_instance(c, "fmi2GetDerivatives", IN(STATE_INITIALIZATION) | IN(STATE_STEP));
    if (!m || !states_count_valid(m, "fmi2GetDerivatives", dx, nx)) return fmi2Error;
    if (!refresh_derivatives(m, "fmi2GetDerivatives")) return fmi2Error;
    memcpy(dx, m->derivatives, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni)
{
    (void)z;
    Instance *m = me_instance(c, "fmi2GetEventIndicators", ME_ANY);
    if (!m) return fmi2Error;
    return ni == 0 ? fmi2OK : reject(m, "fmi2GetEventIndicators", "the model has no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Instance *m = me_instance(c, "fmi2GetContinuousStates", ME_ANY);
    if (!m || !states_count_valid(m, "fmi2GetContinuousStates", x, nx)) return fmi2Error;
    memcpy(x, m->solver.y, nx * sizeof(double));
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    Instance *m = me_instance(c, "fmi2GetNominalsOfContinuousStates", IN(STATE_INSTANTIATED) | ME_ANY);
    if (!m || !states_count_valid(m, "fmi2GetNominalsOfContinuousStates", x_nominal, nx)) return fmi2Error;
    memcpy(x_nominal, m->solver.nominal, nx * sizeof(double));
    return fmi2OK;
}
