#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model_kernel.h"

/* An FMU state holds everything a step depends on, the solver's Jacobian and cached
   derivative included, so that a restored state continues bit for bit as the original. */
typedef struct {
    unsigned int magic;
    int ny, np, nx;
    InstanceState state;
    double time, h, h_after_inputs, span, newton_error_factor, h_prev;
    int outputs_valid, jac_valid, jac_age, derivative_valid;
} StateHeader;

#define STATE_MAGIC 0x44435435u /* "DCT5" */

static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean"};

void instance_log(Instance *m, Status status, const char *category, const char *format, ...)
{
    if (!m || !m->logger) return;
    if (status == STATUS_OK && !m->logging_on) return;
    char buffer[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    m->logger(m->environment, m->name, status, category, buffer);
}

static Status fail(Instance *m, const char *function, const char *what)
{
    instance_log(m, STATUS_ERROR, "logStatusError", "%s: %s", function, what);
    m->state = STATE_ERROR;
    return STATUS_ERROR;
}

Status instance_reject(Instance *m, const char *function, const char *what)
{
    instance_log(m, STATUS_ERROR, "logStatusError", "%s: %s", function, what);
    return STATUS_ERROR;
}

int instance_check(Instance *m, const char *function, unsigned allowed)
{
    if (!m) return 0;
    if (!(allowed & (1u << m->state))) {
        instance_log(m, STATUS_ERROR, "logStatusError", "%s: not allowed in the current state (%d)", function, (int)m->state);
        return 0;
    }
    return 1;
}

/* Name of the variable behind a value reference, for messages. */
static const char *variable_name(unsigned int vr)
{
    for (int v = 0; v < MODEL_NVARIABLES; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        if ((unsigned int)((var->column == COLUMN_Y ? 0 : MODEL_NY) + var->index) == vr) return var->name;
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
    s->h_after_inputs = 0.0;
    s->h_prev = 0.0;
    s->span = 0.0;
    s->newton_error_factor = 0.0;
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
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: parameter '%s' is not finite", function, var->name);
            return 0;
        }
        if ((var->has_min && value < var->min) || (var->has_max && value > var->max)) {
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: parameter '%s' = %g is outside [%g, %g]", function,
                         var->name, value, var->has_min ? var->min : -INFINITY, var->has_max ? var->max : INFINITY);
            return 0;
        }
    }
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

/* ---- life cycle ---- */

Instance *instance_new(const char *name, Interface interface, Logger logger, void *environment, int logging_on)
{
    if (!logger) return NULL;
    name = name ? name : "";
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) {
        logger(environment, name, STATUS_ERROR, "logStatusError", "instantiation: out of memory");
        return NULL;
    }
    m->logger = logger;
    m->environment = environment;
    m->interface = interface;
    m->name = malloc(strlen(name) + 1);
    m->kind_of = calloc((size_t)(MODEL_NY + MODEL_NP), 1);
    m->type_of = calloc((size_t)(MODEL_NY + MODEL_NP), 1);
    m->variable_of = malloc((size_t)(MODEL_NY + MODEL_NP) * sizeof(int));
    m->warned_value = malloc((size_t)(MODEL_NINPUT_CHECKS + 1) * sizeof(double));
    m->derivatives = calloc((size_t)MODEL_NX + 1, sizeof(double));
    if (!m->name || !m->kind_of || !m->type_of || !m->variable_of || !m->warned_value || !m->derivatives
        || solver_init(&m->solver, MODEL_NY, MODEL_NP, MODEL_NX) != 0) {
        logger(environment, name, STATUS_ERROR, "logStatusError", "instantiation: out of memory");
        m->logger = NULL;
        instance_free(m);
        return NULL;
    }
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
    m->logging_on = logging_on ? 1 : 0;
    m->state = STATE_INSTANTIATED;
    m->stop_time = INFINITY;
    load_start_values(m);
    instance_log(m, STATUS_OK, "logAll", "instantiated %s for %s: %d states, %d algebraic slots, %d blocks", MODEL_NAME,
                 interface == INTERFACE_CO_SIMULATION ? "Co-Simulation" : "Model Exchange",
                 MODEL_NX, MODEL_NY - MODEL_NX, MODEL_NBLOCKS);
    return m;
}

void instance_free(Instance *m)
{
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

Status instance_setup(Instance *m, const char *function, int tolerance_defined, double tolerance, double start_time,
                      int stop_time_defined, double stop_time)
{
    if (!instance_check(m, function, IN(STATE_INSTANTIATED))) return STATUS_ERROR;
    if (tolerance_defined) {
        if (!(tolerance > 0.0) || !isfinite(tolerance)) return instance_reject(m, function, "tolerance must be positive");
        m->solver.rtol = tolerance;
        m->solver.atol = tolerance;
    }
    if (!isfinite(start_time)) return instance_reject(m, function, "start time is not finite");
    m->solver.time = start_time;
    m->stop_time = stop_time_defined ? stop_time : INFINITY;
    return STATUS_OK;
}

Status instance_enter_initialization(Instance *m, const char *function)
{
    if (!instance_check(m, function, IN(STATE_INSTANTIATED))) return STATUS_ERROR;
    m->state = STATE_INITIALIZATION;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *m, const char *function)
{
    if (!instance_check(m, function, IN(STATE_INITIALIZATION))) return STATUS_ERROR;
    model_update_parameters(m->solver.p);
    if (!parameters_valid(m, function)) {
        m->state = STATE_ERROR;
        return STATUS_ERROR;
    }
    solver_touch(&m->solver, 1);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    if (!refresh_outputs(m, function)) return STATUS_ERROR;
    m->state = STATE_STEP;
    return STATUS_OK;
}

Status instance_terminate(Instance *m, const char *function)
{
    if (!instance_check(m, function, IN(STATE_STEP))) return STATUS_ERROR;
    const Solver *s = &m->solver;
    instance_log(m, STATUS_OK, "logAll", "terminated at t=%g: %ld internal steps (%ld rejected), %ld Jacobians, %ld model evaluations",
                 s->time, s->steps, s->rejected, s->jacobians, s->evaluations);
    m->state = STATE_TERMINATED;
    return STATUS_OK;
}

Status instance_reset(Instance *m, const char *function)
{
    if (!instance_check(m, function, ANY_LIVE | IN(STATE_ERROR))) return STATUS_ERROR;
    /* back to the state right after instantiation: start values, default tolerance */
    load_start_values(m);
    m->solver.rtol = m->solver.atol = SOLVER_DEFAULT_TOLERANCE;
    m->state = STATE_INSTANTIATED;
    return STATUS_OK;
}

/* ---- values ---- */

static int is_derivative(unsigned int vr)
{
    return vr >= (unsigned int)(MODEL_NY + MODEL_NP) && vr < (unsigned int)(MODEL_NY + MODEL_NP + MODEL_NX);
}

/* The independent variable, time, follows the derivatives (FMI 3.0 declares it). */
static int is_time(unsigned int vr)
{
    return vr == (unsigned int)(MODEL_NY + MODEL_NP + MODEL_NX);
}

/* A value reference the model has, of the type the call is for. */
static int reference_valid(Instance *m, const char *function, int type, unsigned int vr)
{
    if ((is_derivative(vr) || is_time(vr)) && type == TYPE_REAL) return 1;
    if (vr >= (unsigned int)(MODEL_NY + MODEL_NP)) {
        instance_log(m, STATUS_ERROR, "logStatusError", "%s: unknown value reference %u", function, vr);
        return 0;
    }
    if (m->type_of[vr] != type) {
        instance_log(m, STATUS_ERROR, "logStatusError", "%s: '%s' (value reference %u) is of type %s", function,
                     variable_name(vr), vr, TYPE_NAME[m->type_of[vr]]);
        return 0;
    }
    return 1;
}

Status instance_get(Instance *m, const char *function, int type, const unsigned int vr[], size_t nvr, double values[])
{
    if (!instance_check(m, function, ANY_LIVE | IN(STATE_ERROR))) return STATUS_ERROR;
    if (nvr > 0 && (!vr || !values)) return instance_reject(m, function, "null argument");
    for (size_t i = 0; i < nvr; ++i) {
        if (!reference_valid(m, function, type, vr[i])) return STATUS_ERROR;
    }
    if (m->state == STATE_STEP || m->state == STATE_INITIALIZATION) {
        if (!refresh_outputs(m, function)) return STATUS_ERROR;
        for (size_t i = 0; i < nvr; ++i) {
            if (is_derivative(vr[i]) && !refresh_derivatives(m, function)) return STATUS_ERROR;
        }
    }
    const Solver *s = &m->solver;
    for (size_t i = 0; i < nvr; ++i) {
        values[i] = is_time(vr[i]) ? s->time
            : is_derivative(vr[i]) ? m->derivatives[vr[i] - MODEL_NY - MODEL_NP]
            : vr[i] < (unsigned int)MODEL_NY ? s->y[vr[i]] : s->p[vr[i] - MODEL_NY];
    }
    return STATUS_OK;
}

/* Everything is checked first, so that a rejected call changes nothing. */
Status instance_set(Instance *m, const char *function, int type, const unsigned int vr[], size_t nvr,
                    const double values[])
{
    if (!instance_check(m, function, IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP))) return STATUS_ERROR;
    if (nvr > 0 && (!vr || !values)) return instance_reject(m, function, "null argument");
    Solver *s = &m->solver;
    int parameters_changed = 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (!reference_valid(m, function, type, vr[i])) return STATUS_ERROR;
        if (is_derivative(vr[i]) || is_time(vr[i])) {
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: value reference %u is %s: it cannot be set", function, vr[i],
                         is_time(vr[i]) ? "time" : "a state derivative");
            return STATUS_ERROR;
        }
        int kind = m->kind_of[vr[i]];
        /* Integer and Boolean parameters may size arrays: they are fixed after initialization */
        int settable = kind == KIND_INPUT
            || (kind == KIND_PARAMETER && (type == TYPE_REAL || m->state != STATE_STEP))
            || (kind == KIND_STATE && m->state != STATE_STEP);
        if (!settable) {
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: '%s' (value reference %u) cannot be set in this state", function, variable_name(vr[i]), vr[i]);
            return STATUS_ERROR;
        }
        if (!isfinite(values[i])) {
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: value for '%s' is not finite (%g)", function, variable_name(vr[i]), values[i]);
            return STATUS_ERROR;
        }
        /* inputs are checked against their declared range at once (parameters at initialization) */
        const ModelVariable *var = m->variable_of[vr[i]] >= 0 ? &MODEL_VARIABLES[m->variable_of[vr[i]]] : NULL;
        if (kind == KIND_INPUT && var && ((var->has_min && values[i] < var->min) || (var->has_max && values[i] > var->max))) {
            instance_log(m, STATUS_ERROR, "logStatusError", "%s: input '%s' = %g is outside [%g, %g]", function, var->name,
                         values[i], var->has_min ? var->min : -INFINITY, var->has_max ? var->max : INFINITY);
            return STATUS_ERROR;
        }
    }
    /* values equal to the ones held change nothing: the cached derivative and the outputs stay
       valid (an importer that sets every input at every step pays nothing for those it holds) */
    int changed = 0;
    for (size_t i = 0; i < nvr; ++i) {
        double *slot = vr[i] < (unsigned int)MODEL_NY ? &s->y[vr[i]] : &s->p[vr[i] - MODEL_NY];
        if (*slot == values[i]) continue;
        *slot = values[i];
        changed = 1;
        if (m->kind_of[vr[i]] == KIND_PARAMETER) parameters_changed = 1;
    }
    if (!changed) return STATUS_OK;
    if (parameters_changed) {
        model_update_parameters(s->p);
        if (m->state == STATE_STEP && !parameters_valid(m, function)) {
            m->state = STATE_ERROR;
            return STATUS_ERROR;
        }
    }
    solver_touch(s, parameters_changed);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return STATUS_OK;
}

/* ---- Co-Simulation ---- */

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
        instance_log(m, STATUS_WARNING, "logStatusWarning", "input '%s' = %g is not accepted: %s", check->name, value, check->meaning);
        warned = 1;
    }
    return warned;
}

Status instance_do_step(Instance *m, const char *function, double time, double step)
{
    if (!instance_check(m, function, IN(STATE_STEP))) return STATUS_ERROR;
    Solver *s = &m->solver;
    if (m->interface != INTERFACE_CO_SIMULATION)
        return instance_reject(m, function, "a Model Exchange instance does not step itself: the importer integrates");
    if (!(step > 0.0) || !isfinite(step))
        return instance_reject(m, function, "communication step size must be positive and finite");
    if (fabs(time - s->time) > 1e-9 * fmax(1.0, fabs(s->time))) {
        char what[160];
        snprintf(what, sizeof what, "communication point %.17g does not match the model time %.17g", time, s->time);
        return instance_reject(m, function, what);
    }
    s->message[0] = '\0';
    s->time = time;
    if (solver_advance(s, step, time + step) != 0) {
        char what[600];
        snprintf(what, sizeof what, "integration failed: %s", s->message[0] ? s->message : "unknown reason");
        return fail(m, function, what);
    }
    m->outputs_valid = 1;
    return warn_rejected_inputs(m) ? STATUS_WARNING : STATUS_OK;
}

/* ---- Model Exchange ---- */

/* A Model Exchange instance in one of the `allowed` states. */
static int exchange_instance(Instance *m, const char *function, unsigned allowed)
{
    if (!instance_check(m, function, allowed)) return 0;
    if (m->interface != INTERFACE_MODEL_EXCHANGE) {
        instance_reject(m, function, "a Co-Simulation instance: the FMU integrates itself (do step)");
        return 0;
    }
    return 1;
}

static int states_count_valid(Instance *m, const char *function, const void *array, size_t nx)
{
    if (nx != (size_t)MODEL_NX) {
        char what[120];
        snprintf(what, sizeof what, "%zu states given, the model has %d", nx, MODEL_NX);
        instance_reject(m, function, what);
        return 0;
    }
    if (nx > 0 && !array) {
        instance_reject(m, function, "null argument");
        return 0;
    }
    return 1;
}

#define EXCHANGE_ANY (IN(STATE_INITIALIZATION) | IN(STATE_STEP) | IN(STATE_TERMINATED) | IN(STATE_ERROR))

Status instance_set_time(Instance *m, const char *function, double time)
{
    if (!exchange_instance(m, function, IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP))) return STATUS_ERROR;
    if (!isfinite(time)) return instance_reject(m, function, "time is not finite");
    m->solver.time = time;
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return STATUS_OK;
}

Status instance_set_states(Instance *m, const char *function, const double x[], size_t nx)
{
    if (!exchange_instance(m, function, IN(STATE_STEP)) || !states_count_valid(m, function, x, nx)) return STATUS_ERROR;
    for (size_t i = 0; i < nx; ++i) {
        if (!isfinite(x[i])) return instance_reject(m, function, "a state is not finite");
    }
    if (nx > 0) memcpy(m->solver.y, x, nx * sizeof(double));
    m->solver.h_prev = 0.0;
    solver_touch(&m->solver, 0);
    m->outputs_valid = 0;
    m->derivatives_valid = 0;
    return STATUS_OK;
}

Status instance_get_states(Instance *m, const char *function, double x[], size_t nx)
{
    if (!exchange_instance(m, function, EXCHANGE_ANY) || !states_count_valid(m, function, x, nx)) return STATUS_ERROR;
    if (nx > 0) memcpy(x, m->solver.y, nx * sizeof(double));
    return STATUS_OK;
}

Status instance_get_derivatives(Instance *m, const char *function, double dx[], size_t nx)
{
    if (!exchange_instance(m, function, IN(STATE_INITIALIZATION) | IN(STATE_STEP))
        || !states_count_valid(m, function, dx, nx)) return STATUS_ERROR;
    if (!refresh_derivatives(m, function)) return STATUS_ERROR;
    if (nx > 0) memcpy(dx, m->derivatives, nx * sizeof(double));
    return STATUS_OK;
}

Status instance_get_nominals(Instance *m, const char *function, double nominals[], size_t nx)
{
    if (!exchange_instance(m, function, IN(STATE_INSTANTIATED) | EXCHANGE_ANY)
        || !states_count_valid(m, function, nominals, nx)) return STATUS_ERROR;
    if (nx > 0) memcpy(nominals, m->solver.nominal, nx * sizeof(double));
    return STATUS_OK;
}

/* ---- FMU state ---- */

size_t instance_state_size(void)
{
    return sizeof(StateHeader)
        + (size_t)(MODEL_NY + MODEL_NP + 2 * MODEL_NX + MODEL_NX * MODEL_NX) * sizeof(double);
}

static unsigned char *put(unsigned char *at, const double *from, int n)
{
    memcpy(at, from, (size_t)n * sizeof(double));
    return at + (size_t)n * sizeof(double);
}

static const unsigned char *take(const unsigned char *at, double *to, int n)
{
    memcpy(to, at, (size_t)n * sizeof(double));
    return at + (size_t)n * sizeof(double);
}

int instance_state_valid(const void *buffer, size_t size)
{
    StateHeader header;
    if (!buffer || size != instance_state_size()) return 0;
    memcpy(&header, buffer, sizeof header);
    return header.magic == STATE_MAGIC && header.ny == MODEL_NY && header.np == MODEL_NP && header.nx == MODEL_NX;
}

Status instance_get_state(Instance *m, const char *function, void **state)
{
    if (!instance_check(m, function, ANY_LIVE)) return STATUS_ERROR;
    if (!state) return instance_reject(m, function, "null argument");
    unsigned char *buffer = *state ? (unsigned char *)*state : malloc(instance_state_size());
    if (!buffer) return instance_reject(m, function, "out of memory");
    const Solver *s = &m->solver;
    StateHeader header = {STATE_MAGIC, MODEL_NY, MODEL_NP, MODEL_NX, m->state, s->time, s->h, s->h_after_inputs, s->span,
                          s->newton_error_factor, s->h_prev,
                          m->outputs_valid, s->jac_valid, s->jac_age, s->derivative_valid};
    memcpy(buffer, &header, sizeof header);
    unsigned char *at = buffer + sizeof header;
    at = put(at, s->y, MODEL_NY);
    at = put(at, s->p, MODEL_NP);
    at = put(at, s->dx0, MODEL_NX);
    at = put(at, s->x_prev, MODEL_NX);
    put(at, s->jac, MODEL_NX * MODEL_NX);
    *state = buffer;
    return STATUS_OK;
}

Status instance_set_state(Instance *m, const char *function, const void *state)
{
    if (!instance_check(m, function, ANY_LIVE | IN(STATE_ERROR))) return STATUS_ERROR;
    if (!instance_state_valid(state, instance_state_size())) return instance_reject(m, function, "invalid FMU state");
    StateHeader header;
    Solver *s = &m->solver;
    memcpy(&header, state, sizeof header);
    const unsigned char *at = (const unsigned char *)state + sizeof header;
    at = take(at, s->y, MODEL_NY);
    at = take(at, s->p, MODEL_NP);
    at = take(at, s->dx0, MODEL_NX);
    at = take(at, s->x_prev, MODEL_NX);
    take(at, s->jac, MODEL_NX * MODEL_NX);
    m->state = header.state;
    s->time = header.time;
    s->h = header.h;
    s->h_after_inputs = header.h_after_inputs;
    s->span = header.span;
    s->newton_error_factor = header.newton_error_factor;
    m->outputs_valid = header.outputs_valid;
    s->jac_valid = header.jac_valid;
    s->lu_h = -1.0;  /* the LU is not part of the state: refactor from the restored Jacobian */
    s->jac_age = header.jac_age;
    s->derivative_valid = header.derivative_valid;
    s->h_prev = header.h_prev;
    m->derivatives_valid = 0;
    return STATUS_OK;
}

Status instance_serialized_size(Instance *m, const char *function, const void *state, size_t *size)
{
    if (!instance_check(m, function, ANY_LIVE)) return STATUS_ERROR;
    if (!state || !size) return instance_reject(m, function, "null argument");
    *size = instance_state_size();
    return STATUS_OK;
}

Status instance_serialize(Instance *m, const char *function, const void *state, unsigned char *bytes, size_t size)
{
    if (!instance_check(m, function, ANY_LIVE)) return STATUS_ERROR;
    if (!state || !bytes || size < instance_state_size()) return instance_reject(m, function, "buffer too small or null");
    memcpy(bytes, state, instance_state_size());
    return STATUS_OK;
}

Status instance_deserialize(Instance *m, const char *function, const unsigned char *bytes, size_t size, void **state)
{
    if (!instance_check(m, function, ANY_LIVE)) return STATUS_ERROR;
    if (!bytes || !state) return instance_reject(m, function, "null argument");
    if (!instance_state_valid(bytes, size)) return instance_reject(m, function, "serialized state is not from this model");
    void *buffer = *state ? *state : malloc(size);
    if (!buffer) return instance_reject(m, function, "out of memory");
    memcpy(buffer, bytes, size);
    *state = buffer;
    return STATUS_OK;
}
