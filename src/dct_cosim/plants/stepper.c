/* One communication step of an FMI 2.0 Co-Simulation instance in one call from Python: the Real
   and the Integer inputs each set only when they differ from what the instance holds, then
   fmi2DoStep, then every output read: one call into C instead of four ctypes calls with the
   comparisons in Python, whose cost was of the order of the FMU's own work at a 1 ms step.

   The caller fills `inputs` (all inputs, in its order) and reads `outputs`; the instance's
   functions come from the importer that loaded it (fmpy), so any FMI 2.0 FMU can be stepped. */
#include <math.h>
#include <stddef.h>

typedef int (*SetRealFunction)(void *component, const unsigned int *refs, size_t count, const double *values);
typedef int (*SetIntegerFunction)(void *component, const unsigned int *refs, size_t count, const int *values);
typedef int (*DoStepFunction)(void *component, double time, double step_size, int no_set_prior_state);
typedef int (*GetRealFunction)(void *component, const unsigned int *refs, size_t count, double *values);

/* The call that failed (Stepper.failed_call). */
enum { CALL_NONE, CALL_SET_REAL, CALL_SET_INTEGER, CALL_DO_STEP, CALL_GET_REAL, CALL_INTEGER_INPUT, CALL_OUTPUT_NOT_FINITE };

#define FMI2_ERROR 3

typedef struct {
    void *component;
    SetRealFunction set_real;
    SetIntegerFunction set_integer;
    DoStepFunction do_step;
    GetRealFunction get_real;
    int n_reals, n_integers, n_outputs;
    const int *real_slots, *integer_slots;  /* where each Real and each Integer input sits in inputs */
    const unsigned int *real_refs, *integer_refs, *output_refs;
    const double *inputs;                   /* filled by the caller before each call */
    double *reals;                          /* the Real inputs the instance holds */
    int *integers;                          /* the Integer inputs the instance holds */
    double *outputs;
    int holds_reals, holds_integers;        /* 0: what the instance holds is not known */
    int failed_call;                        /* CALL_*: which call the last failure came from */
    int failed_slot;                        /* the input (CALL_INTEGER_INPUT) or output (CALL_OUTPUT_NOT_FINITE) */
    double time;                            /* the instance's time, advanced by each step */
} Stepper;

static int fail(Stepper *s, int call, int status)
{
    s->failed_call = call;
    return status;
}

/* Set the inputs the instance does not hold already; returns the worst FMI status (> 1: failed). */
int stepper_set_inputs(Stepper *s)
{
    int changed = !s->holds_reals;
    for (int i = 0; i < s->n_reals; ++i) {
        double value = s->inputs[s->real_slots[i]];
        /* != also tells a NaN from itself: a NaN input is always passed on, for the FMU to reject */
        if (value != s->reals[i]) changed = 1;
        s->reals[i] = value;
    }
    if (changed && s->n_reals > 0) {
        s->holds_reals = 0;  /* until the call has succeeded */
        int status = s->set_real(s->component, s->real_refs, (size_t)s->n_reals, s->reals);
        if (status > 1) return fail(s, CALL_SET_REAL, status);
        s->holds_reals = 1;
    }
    changed = !s->holds_integers;
    for (int i = 0; i < s->n_integers; ++i) {
        double value = s->inputs[s->integer_slots[i]];
        if (!(value > -2147483648.5 && value < 2147483647.5)) {
            s->failed_slot = s->integer_slots[i];
            s->holds_integers = 0;
            return fail(s, CALL_INTEGER_INPUT, FMI2_ERROR);
        }
        int rounded = (int)nearbyint(value);  /* to nearest, ties to even: Python's round() */
        if (rounded != s->integers[i]) changed = 1;
        s->integers[i] = rounded;
    }
    if (changed && s->n_integers > 0) {
        s->holds_integers = 0;
        int status = s->set_integer(s->component, s->integer_refs, (size_t)s->n_integers, s->integers);
        if (status > 1) return fail(s, CALL_SET_INTEGER, status);
        s->holds_integers = 1;
    }
    return 0;
}

/* Every output into outputs; an output that is not finite is an error (the plant has failed,
   whatever status the FMU gave). */
int stepper_get_outputs(Stepper *s)
{
    int status = s->get_real(s->component, s->output_refs, (size_t)s->n_outputs, s->outputs);
    if (status > 1) return fail(s, CALL_GET_REAL, status);
    double total = 0.0;  /* a NaN or an infinity anywhere makes the sum non-finite: one test */
    for (int i = 0; i < s->n_outputs; ++i) total += s->outputs[i];
    for (int i = 0; i < s->n_outputs && !isfinite(total); ++i) {
        if (!isfinite(s->outputs[i])) {
            s->failed_slot = i;
            return fail(s, CALL_OUTPUT_NOT_FINITE, FMI2_ERROR);
        }
    }
    return 0;
}

/* Inputs, one step of step_size from the stepper's time, outputs. */
int stepper_step(Stepper *s, double step_size)
{
    int status = stepper_set_inputs(s);
    if (status > 1) return status;
    status = s->do_step(s->component, s->time, step_size, 1);
    if (status > 1) return fail(s, CALL_DO_STEP, status);
    s->time += step_size;
    return stepper_get_outputs(s);
}

/* The plant alone, driven from C: `count` steps of step_size, the inputs of step k read from row k
   of `rows` (each `row_length` values, in the caller's order), the outputs after step k written to
   row k of `out` (each n_outputs values). Nothing else runs between the steps, so its time is the
   floor under any co-simulation of this FMU on these inputs. Returns as stepper_step; on a failure
   `count_done` holds the steps made. */
int stepper_replay(Stepper *s, const double *rows, int row_length, int count, double step_size, double *out,
                   int *count_done)
{
    const double *inputs = s->inputs;
    double *outputs = s->outputs;
    int status = 0;
    *count_done = 0;
    for (int k = 0; k < count; ++k) {
        s->inputs = rows + (size_t)k * (size_t)row_length;
        s->outputs = out + (size_t)k * (size_t)s->n_outputs;
        status = stepper_step(s, step_size);
        if (status > 1) {
            for (int i = 0; i < s->n_outputs; ++i) outputs[i] = s->outputs[i];  /* for the caller's message */
            break;
        }
        *count_done = k + 1;
    }
    s->inputs = inputs;
    s->outputs = outputs;
    return status;
}
