/* Model-independent integrator for the generated kernels: BLT projection of the algebraic
   variables and the L-stable TR-BDF2 method with error control. */
#ifndef SOLVER_H
#define SOLVER_H

#include <stddef.h>

#include "linear_algebra.h"

/* Relative and absolute tolerance when the importer gives none (fmi2SetupExperiment): 5e-5 finds
   the instant a synchronizer or clutch sticks closely enough for 1 ms and 0.1 ms communication
   steps to agree (measured: docs/model.md, the integrator's settings). */
#define SOLVER_DEFAULT_TOLERANCE 5e-5

typedef struct {
    int ny, np, nx;
    double *y;            /* accepted point: states Y[0..nx) and algebraics */
    double *p;            /* parameters and inputs */
    double time;
    double h;             /* last accepted internal step, reused as the next guess */
    double h_after_inputs;  /* the guess after the first step that followed an input change */
    double span;          /* last communication step (0: none yet) */
    double rtol, atol;    /* state i: error scale atol * nominal[i] + rtol * |x_i| */
    double *nominal;      /* per state, 1 unless the model says otherwise */
    double h_max;         /* 0: no limit besides the communication step */
    /* workspace */
    double *y_work, *dx0, *dx1, *k1, *k2, *x_new, *x_stage, *err, *jac, *lu;
    int *pivot;
    int *coupled, *decoupled;  /* states in the LU, and states solved by substitution */
    LuNonzeros lu_nonzeros;    /* where the factors of the iteration matrix are nonzero */
    int *d_start, *d_states;   /* coupled states each decoupled state's row depends on, */
    double *d_values, *d_diagonal;  /* d h times those entries of J, and 1 - d h J_jj */
    int n_coupled, n_decoupled;
    int n_groups;              /* Jacobian columns perturbed together: group g holds */
    int *group_start, *group_columns;  /* group_columns[group_start[g] .. group_start[g + 1]) */
    double *jac_step;          /* the perturbation of each column */
    int *column_group, *row_claimed;   /* scratch of the grouping */
    double lu_h;          /* step size the LU was factored for (kept across steps), -1: none */
    double *x_scratch;
    double *x_prev;            /* the last accepted step's start */
    double *k_end;             /* f at its end with its inputs, kept across an input change */
    double h_prev;             /* its size; 0: none to predict from */
    /* rate / (1 - rate) of the last stage iteration that measured its convergence rate: the
       remaining error per unit of increment (0: none measured yet) */
    double newton_error_factor;
    int jac_valid, jac_age, derivative_valid;
    /* counters (exposed for benchmarks and tests) */
    long steps, rejected, jacobians, evaluations;
    char message[512];
} Solver;

int solver_init(Solver *s, int ny, int np, int nx);
void solver_free(Solver *s);
/* Solve the algebraic blocks of y for the given states in y[0..nx). Returns 0 on success. */
int solver_project(Solver *s, double time, double *y);
/* Integrate the accepted point over a span of time, ending at t_end (the importer's
   communication point: s->time + span up to round-off). Returns 0 on success. */
int solver_advance(Solver *s, double span, double t_end);
/* The state derivatives at s->time and the states in s->y[0..nx), for an importer's own
   integrator (Model Exchange); the algebraics the derivatives need are left in s->y. */
int solver_derivatives(Solver *s, double *dx);
/* Invalidate the cached derivative after inputs or states change, and the Jacobian too
   when parameters changed. */
void solver_touch(Solver *s, int parameters_changed);

#endif
