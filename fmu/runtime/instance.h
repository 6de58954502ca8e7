/* A model instance independent of the FMI version: start values, typed access by value
   reference, initialization, Co-Simulation steps with the solver, Model Exchange states and
   derivatives, and FMU states. The FMI 2.0 and 3.0 interfaces (fmi2_interface.c,
   fmi3_interface.c) are thin layers over it. Every function checks the instance state and its
   arguments and logs through the importer's logger before it returns STATUS_ERROR. */
#ifndef INSTANCE_H
#define INSTANCE_H

#include <stddef.h>

#include "solver.h"

/* The same codes as fmi2Status and fmi3Status. */
typedef enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 } Status;

typedef enum { STATE_INSTANTIATED, STATE_INITIALIZATION, STATE_STEP, STATE_TERMINATED, STATE_ERROR } InstanceState;
typedef enum { INTERFACE_MODEL_EXCHANGE, INTERFACE_CO_SIMULATION } Interface;

/* The importer's logger, behind the interface's own signature. */
typedef void (*Logger)(void *environment, const char *instance_name, Status status, const char *category,
                       const char *message);

typedef struct {
    Logger logger;
    void *environment;
    Interface interface;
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

#define IN(state) (1u << (state))
#define ANY_LIVE (IN(STATE_INSTANTIATED) | IN(STATE_INITIALIZATION) | IN(STATE_STEP) | IN(STATE_TERMINATED))

/* NULL when out of memory (logged). */
Instance *instance_new(const char *name, Interface interface, Logger logger, void *environment, int logging_on);
void instance_free(Instance *m);

void instance_log(Instance *m, Status status, const char *category, const char *format, ...);
/* An argument error that leaves the instance usable: logged, STATUS_ERROR. */
Status instance_reject(Instance *m, const char *function, const char *what);
/* 1 when m is an instance in one of the `allowed` states (IN(...) bits), else logged, 0. */
int instance_check(Instance *m, const char *function, unsigned allowed);

Status instance_setup(Instance *m, const char *function, int tolerance_defined, double tolerance, double start_time,
                      int stop_time_defined, double stop_time);
Status instance_enter_initialization(Instance *m, const char *function);
Status instance_exit_initialization(Instance *m, const char *function);
Status instance_terminate(Instance *m, const char *function);
Status instance_reset(Instance *m, const char *function);

/* Values of one type (TYPE_*) by value reference, every one held as a double. The state
   derivatives follow the Y and P slots (Model Exchange), then time (read only). */
Status instance_get(Instance *m, const char *function, int type, const unsigned int vr[], size_t nvr, double values[]);
Status instance_set(Instance *m, const char *function, int type, const unsigned int vr[], size_t nvr,
                    const double values[]);

/* Co-Simulation: integrate from `time` over `step`. */
Status instance_do_step(Instance *m, const char *function, double time, double step);

/* Model Exchange (NULL-checked arrays of MODEL_NX). */
Status instance_set_time(Instance *m, const char *function, double time);
Status instance_set_states(Instance *m, const char *function, const double x[], size_t nx);
Status instance_get_states(Instance *m, const char *function, double x[], size_t nx);
Status instance_get_derivatives(Instance *m, const char *function, double dx[], size_t nx);
Status instance_get_nominals(Instance *m, const char *function, double nominals[], size_t nx);

/* FMU states: a buffer of instance_state_size() bytes holding everything a step depends on. */
size_t instance_state_size(void);
Status instance_get_state(Instance *m, const char *function, void **state);
Status instance_set_state(Instance *m, const char *function, const void *state);
/* 1 when a serialized buffer of `size` bytes is a state of this model. */
int instance_state_valid(const void *buffer, size_t size);
/* Serialization: the size of a state, a state into bytes, bytes into a (new or reused) state. */
Status instance_serialized_size(Instance *m, const char *function, const void *state, size_t *size);
Status instance_serialize(Instance *m, const char *function, const void *state, unsigned char *bytes, size_t size);
Status instance_deserialize(Instance *m, const char *function, const unsigned char *bytes, size_t size, void **state);

#endif
