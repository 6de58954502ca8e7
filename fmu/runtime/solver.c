#include "solver.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linear_algebra.h"
#include "model_kernel.h"

#define NEWTON_MAX_ITER 30
#define MAX_BLOCK 64
#define MAX_SUBSTEPS 1000000
/* a Jacobian serves this many accepted steps (a failed iteration or two rejections in a row ask
   for a fresh one sooner): 50 and 200 both cost more model evaluations (docs/model.md) */
#define JACOBIAN_MAX_AGE 100
#define STRETCH 1.25
#define NEWTON_STAGE_ITER 8
/* a stage is converged when its estimated remaining error is 1 % of the tolerance: a looser
   test let poorly converged stages of stiff stick-slip transitions pass (docs/model.md) */
#define NEWTON_STAGE_TOL 0.01
/* A stage whose first increment, times the error factor of the rate measured last (grown by
   the power 0.8 at each internal step, Hairer & Wanner's safeguard, so that a stale rate does
   not stay; grown at each stage instead, a step's second stage seldom passed on its first
   increment), is within 0.3 x the stage tolerance is converged after one model evaluation
   instead of two; Hairer & Wanner's own 1 x let the energy integrals drift (docs/model.md). */
#define FIRST_ITERATION_SAFETY 0.3
#define RATE_AGING 0.8

static void group_columns(Solver *s);

int solver_init(Solver *s, int ny, int np, int nx)
{
    memset(s, 0, sizeof(*s));
    s->ny = ny; s->np = np; s->nx = nx;
    s->rtol = SOLVER_DEFAULT_TOLERANCE; s->atol = SOLVER_DEFAULT_TOLERANCE;
    s->lu_h = -1.0;
    s->y = calloc((size_t)ny, sizeof(double));
    s->p = calloc((size_t)np, sizeof(double));
    s->y_work = calloc((size_t)ny, sizeof(double));
    s->dx0 = calloc((size_t)nx + 1, sizeof(double));
    s->dx1 = calloc((size_t)nx + 1, sizeof(double));
    s->k1 = calloc((size_t)nx + 1, sizeof(double));
    s->k2 = calloc((size_t)nx + 1, sizeof(double));
    s->x_new = calloc((size_t)nx + 1, sizeof(double));
    s->x_stage = calloc((size_t)nx + 1, sizeof(double));
    s->err = calloc((size_t)nx + 1, sizeof(double));
    s->jac = calloc((size_t)nx * nx + 1, sizeof(double));
    s->lu = calloc((size_t)nx * nx + 1, sizeof(double));
    s->pivot = calloc((size_t)nx + 1, sizeof(int));
    s->coupled = calloc((size_t)nx + 1, sizeof(int));
    s->lu_nonzeros.l_start = calloc((size_t)nx + 1, sizeof(int));
    s->lu_nonzeros.u_start = calloc((size_t)nx + 1, sizeof(int));
    s->lu_nonzeros.l_rows = calloc((size_t)nx * nx + 1, sizeof(int));
    s->lu_nonzeros.u_cols = calloc((size_t)nx * nx + 1, sizeof(int));
    s->lu_nonzeros.l_values = calloc((size_t)nx * nx + 1, sizeof(double));
    s->lu_nonzeros.u_values = calloc((size_t)nx * nx + 1, sizeof(double));
    s->lu_nonzeros.inverse_diagonal = calloc((size_t)nx + 1, sizeof(double));
    s->d_start = calloc((size_t)nx + 1, sizeof(int));
    s->d_states = calloc((size_t)nx * nx + 1, sizeof(int));
    s->d_values = calloc((size_t)nx * nx + 1, sizeof(double));
    s->d_diagonal = calloc((size_t)nx + 1, sizeof(double));
    s->decoupled = calloc((size_t)nx + 1, sizeof(int));
    s->column_group = calloc((size_t)nx + 1, sizeof(int));
    s->row_claimed = calloc((size_t)nx + 1, sizeof(int));
    s->group_start = calloc((size_t)nx + 2, sizeof(int));
    s->group_columns = calloc((size_t)nx + 1, sizeof(int));
    s->jac_step = calloc((size_t)nx + 1, sizeof(double));
    s->x_scratch = calloc((size_t)nx + 1, sizeof(double));
    s->x_prev = calloc((size_t)nx + 1, sizeof(double));
    s->k_end = calloc((size_t)nx + 1, sizeof(double));
    s->nominal = calloc((size_t)nx + 1, sizeof(double));
    for (int i = 0; i < nx; ++i) s->nominal[i] = 1.0;
    for (int v = 0; v < MODEL_NVARIABLES && s->nominal; ++v) {
        const ModelVariable *var = &MODEL_VARIABLES[v];
        if (var->column == COLUMN_Y && var->index < nx && var->nominal > 0.0) s->nominal[var->index] = var->nominal;
    }
    if (!s->y || !s->p || !s->y_work || !s->dx0 || !s->dx1 || !s->k1 || !s->k2 || !s->x_new
        || !s->x_stage || !s->err || !s->jac || !s->lu || !s->pivot || !s->nominal
        || !s->coupled || !s->decoupled || !s->x_scratch || !s->x_prev || !s->k_end || !s->lu_nonzeros.l_start || !s->lu_nonzeros.u_start
        || !s->lu_nonzeros.l_rows || !s->lu_nonzeros.u_cols || !s->lu_nonzeros.l_values || !s->lu_nonzeros.u_values
        || !s->lu_nonzeros.inverse_diagonal
        || !s->d_start || !s->d_states || !s->d_values || !s->d_diagonal || !s->column_group || !s->row_claimed || !s->group_start || !s->group_columns
        || !s->jac_step) {
        solver_free(s);
        return -1;
    }
    group_columns(s);
    return 0;
}

void solver_free(Solver *s)
{
    free(s->y); free(s->p); free(s->y_work); free(s->dx0); free(s->dx1); free(s->k1);
    free(s->k2); free(s->x_new); free(s->x_stage); free(s->err); free(s->jac); free(s->lu);
    free(s->pivot); free(s->nominal); free(s->coupled); free(s->decoupled); free(s->x_scratch); free(s->x_prev); free(s->k_end);
    free(s->lu_nonzeros.l_start); free(s->lu_nonzeros.u_start); free(s->lu_nonzeros.l_rows); free(s->lu_nonzeros.u_cols);
    free(s->lu_nonzeros.l_values); free(s->lu_nonzeros.u_values); free(s->lu_nonzeros.inverse_diagonal);
    free(s->d_start); free(s->d_states); free(s->d_values); free(s->d_diagonal);
    free(s->column_group); free(s->row_claimed); free(s->group_start); free(s->group_columns); free(s->jac_step);
    memset(s, 0, sizeof(*s));
}

void solver_touch(Solver *s, int parameters_changed)
{
    if (parameters_changed) { s->jac_valid = 0; s->h_prev = 0.0; }
    if (!s->jac_valid) s->lu_h = -1.0;
    s->derivative_valid = 0;
}

static double perturbation(double v)
{
    return 1.4901161193847656e-08 * (fabs(v) > 1.0 ? fabs(v) : 1.0);
}

/* One scalar block: Newton with the exact derivative the kernel provides (forward mode).
   A row affine in its unknown, which BLT sorting makes the common case, is solved by one
   step; other rows iterate until the correction is at round-off level. */
static int solve_scalar(Solver *s, double time, double *y, int row, int unknown)
{
    const double *p = s->p;
    int affine = model_row_affine(row);
    for (int iter = 0; iter < NEWTON_MAX_ITER; ++iter) {
        double slope;
        double r = model_residual_slope(row, time, y, p, &slope);
        if (!isfinite(r) || !isfinite(slope)) {
            snprintf(s->message, sizeof s->message, "residual of algebraic row %d is not finite at t=%g", row, time);
            return -1;
        }
        if (slope == 0.0) {
            if (r == 0.0) return 0;
            snprintf(s->message, sizeof s->message, "algebraic row %d is singular in its unknown (Y slot %d) at t=%g", row, unknown, time);
            return -1;
        }
        double step = -r / slope;
        y[unknown] += step;
        if (affine || fabs(step) <= 1e-12 * (1.0 + fabs(y[unknown]))) return 0;
    }
    snprintf(s->message, sizeof s->message, "algebraic row %d (Y slot %d) did not converge at t=%g", row, unknown, time);
    return -1;
}

/* A coupled block: Newton with a finite-difference Jacobian. */
static int solve_block(Solver *s, double time, double *y, const int *rows, const int *unknowns, int n)
{
    double jac[MAX_BLOCK * MAX_BLOCK], r[MAX_BLOCK], r1[MAX_BLOCK];
    int pivot[MAX_BLOCK];
    if (n > MAX_BLOCK) {
        snprintf(s->message, sizeof s->message, "algebraic block of %d rows exceeds the supported %d", n, MAX_BLOCK);
        return -1;
    }
    for (int iter = 0; iter < NEWTON_MAX_ITER; ++iter) {
        for (int i = 0; i < n; ++i) {
            r[i] = model_residual(rows[i], time, y, s->p);
            if (!isfinite(r[i])) {
                snprintf(s->message, sizeof s->message, "residual of algebraic row %d is not finite at t=%g", rows[i], time);
                return -1;
            }
        }
        for (int j = 0; j < n; ++j) {
            double z = y[unknowns[j]], dz = perturbation(z);
            y[unknowns[j]] = z + dz;
            for (int i = 0; i < n; ++i) r1[i] = model_residual(rows[i], time, y, s->p);
            y[unknowns[j]] = z;
            for (int i = 0; i < n; ++i) jac[i * n + j] = (r1[i] - r[i]) / dz;
        }
        if (lu_factor(jac, pivot, n) != 0) {
            snprintf(s->message, sizeof s->message, "algebraic block with row %d is singular at t=%g", rows[0], time);
            return -1;
        }
        lu_solve(jac, pivot, n, r);
        double worst = 0.0;
        for (int j = 0; j < n; ++j) {
            y[unknowns[j]] -= r[j];
            double rel = fabs(r[j]) / (1.0 + fabs(y[unknowns[j]]));
            if (rel > worst) worst = rel;
        }
        if (worst <= 1e-12) return 0;
    }
    snprintf(s->message, sizeof s->message, "algebraic block with row %d did not converge at t=%g", rows[0], time);
    return -1;
}

/* All blocks, or (derivatives_only) those the state derivatives need. */
static int project(Solver *s, double time, double *y, int derivatives_only)
{
    int first = derivatives_only ? model_project_affine_needed(time, y, s->p) : model_project_affine(time, y, s->p);
    if (first == 0) return 0;
    for (int b = first - 1; b < MODEL_NBLOCKS; ++b) {
        if (derivatives_only && !MODEL_BLOCK_NEEDED[b]) continue;
        int start = MODEL_BLOCK_START[b], size = MODEL_BLOCK_SIZE[b];
        int status = size == 1
            ? solve_scalar(s, time, y, MODEL_BLOCK_ROWS[start], MODEL_BLOCK_UNKNOWNS[start])
            : solve_block(s, time, y, &MODEL_BLOCK_ROWS[start], &MODEL_BLOCK_UNKNOWNS[start], size);
        if (status != 0) return status;
    }
    return 0;
}

int solver_project(Solver *s, double time, double *y)
{
    return project(s, time, y, 0);
}

/* dx = f(x): states into the work vector (warm-started from the accepted algebraics), project, derive. */
static int evaluate(Solver *s, double time, const double *x, double *dx)
{
    s->evaluations++;
    memcpy(s->y_work, s->y, (size_t)s->ny * sizeof(double));
    memcpy(s->y_work, x, (size_t)s->nx * sizeof(double));
    if (project(s, time, s->y_work, 1) != 0) return -1;
    model_derivatives(time, s->y_work, s->p, dx);
    /* a NaN or an infinity anywhere makes the sum non-finite: one test in the common case */
    double total = 0.0;
    for (int i = 0; i < s->nx; ++i) total += dx[i];
    for (int i = 0; i < s->nx && !isfinite(total); ++i) {
        if (!isfinite(dx[i])) {
            snprintf(s->message, sizeof s->message, "derivative of state %d is not finite at t=%g", i, time);
            for (int v = 0; v < MODEL_NVARIABLES; ++v) {
                if (MODEL_VARIABLES[v].column == COLUMN_Y && MODEL_VARIABLES[v].index == i) {
                    snprintf(s->message, sizeof s->message, "derivative of state '%s' is not finite at t=%g", MODEL_VARIABLES[v].name, time);
                }
            }
            return -1;
        }
    }
    return 0;
}

/* Group the columns of the state Jacobian that share no row of its structural pattern (Curtis,
   Powell & Reid): perturbed together, one evaluation gives them all, and each entry is the same
   difference a column of its own would give. Without a pattern every column is its own group. */
static void group_columns(Solver *s)
{
    int nx = s->nx, assigned = 0, groups = 0;
    int *group_of = s->column_group, *claimed = s->row_claimed;
    for (int j = 0; j < nx; ++j) group_of[j] = MODEL_JACOBIAN_PATTERN ? -1 : j;
    if (!MODEL_JACOBIAN_PATTERN) groups = nx;
    while (MODEL_JACOBIAN_PATTERN && assigned < nx) {
        for (int i = 0; i < nx; ++i) claimed[i] = 0;
        for (int j = 0; j < nx; ++j) {
            if (group_of[j] >= 0) continue;
            int free_rows = 1;
            for (int q = MODEL_JACOBIAN_COLUMN_START[j]; q < MODEL_JACOBIAN_COLUMN_START[j + 1] && free_rows; ++q)
                free_rows = !claimed[MODEL_JACOBIAN_ROWS[q]];
            if (!free_rows) continue;
            for (int q = MODEL_JACOBIAN_COLUMN_START[j]; q < MODEL_JACOBIAN_COLUMN_START[j + 1]; ++q)
                claimed[MODEL_JACOBIAN_ROWS[q]] = 1;
            group_of[j] = groups;
            ++assigned;
        }
        ++groups;
    }
    s->n_groups = 0;
    for (int g = 0; g < groups; ++g) {
        s->group_start[g] = s->n_groups;
        for (int j = 0; j < nx; ++j) if (group_of[j] == g) s->group_columns[s->n_groups++] = j;
    }
    s->group_start[groups] = s->n_groups;
    s->n_groups = groups;
}

static int jacobian(Solver *s, double time)
{
    int nx = s->nx;
    s->jacobians++;
    memcpy(s->x_stage, s->y, (size_t)nx * sizeof(double));
    /* the differences are taken from f at the accepted point evaluated afresh: the cached one
       comes from the stage equation, off by the Newton residual over d h, which a difference
       over a 1e-8 perturbation would amplify (the buffer of the last stage's f is free here) */
    double *f0 = s->k2;
    if (evaluate(s, time, s->x_stage, f0) != 0) return -1;
    if (MODEL_JACOBIAN_PATTERN) memset(s->jac, 0, (size_t)nx * nx * sizeof(double));  /* structural zeros */
    for (int g = 0; g < s->n_groups; ++g) {
        for (int c = s->group_start[g]; c < s->group_start[g + 1]; ++c) {
            int j = s->group_columns[c];
            s->jac_step[j] = perturbation(s->x_stage[j]);
            s->x_stage[j] += s->jac_step[j];
        }
        if (evaluate(s, time, s->x_stage, s->dx1) != 0) return -1;
        for (int c = s->group_start[g]; c < s->group_start[g + 1]; ++c) {
            int j = s->group_columns[c];
            s->x_stage[j] = s->y[j];
            if (!MODEL_JACOBIAN_PATTERN) {
                for (int i = 0; i < nx; ++i) s->jac[i * nx + j] = (s->dx1[i] - f0[i]) / s->jac_step[j];
                continue;
            }
            for (int q = MODEL_JACOBIAN_COLUMN_START[j]; q < MODEL_JACOBIAN_COLUMN_START[j + 1]; ++q) {
                int i = MODEL_JACOBIAN_ROWS[q];
                s->jac[i * nx + j] = (s->dx1[i] - f0[i]) / s->jac_step[j];
            }
        }
    }
    s->jac_valid = 1;
    s->lu_h = -1.0;  /* a new Jacobian: classify the states and factor afresh */
    return 0;
}

static double scaled_norm(const Solver *s, const double *ref, const double *v)
{
    double sum = 0.0;
    for (int i = 0; i < s->nx; ++i) {
        double e = v[i] / (s->atol * s->nominal[i] + s->rtol * fabs(ref[i]));
        sum += e * e;
    }
    return s->nx > 0 ? sqrt(sum / s->nx) : 0.0;
}

/* Which states enter the LU, from the Jacobian (once per Jacobian, not per factorization).
   A state no other state depends on (a zero column of J off the diagonal: energy integrals,
   the bristles of an open element) is left out of the LU and solved afterwards by
   substitution; this keeps the dense factorization to the states that really couple. */
static void classify_states(Solver *s)
{
    int nx = s->nx, nc = 0, nq = 0;
    for (int j = 0; j < nx; ++j) {
        int coupled = 0;
        for (int i = 0; i < nx && !coupled; ++i) coupled = i != j && s->jac[i * nx + j] != 0.0;
        if (coupled) s->coupled[nc++] = j;
        else s->decoupled[nq++] = j;
    }
    s->n_coupled = nc;
    s->n_decoupled = nq;
    int nd = 0;
    for (int q = 0; q < nq; ++q) {
        s->d_start[q] = nd;
        const double *row = &s->jac[s->decoupled[q] * nx];
        for (int a = 0; a < nc; ++a) if (row[s->coupled[a]] != 0.0) s->d_states[nd++] = s->coupled[a];
    }
    s->d_start[nq] = nd;
}

/* Factor M = I - d h J over the coupled states for the stage Newton iterations (after
   classifying the states when the Jacobian is new). */
static int factor_iteration_matrix(Solver *s, double dh)
{
    if (s->lu_h < 0.0) classify_states(s);
    int nx = s->nx, nc = s->n_coupled, nq = s->n_decoupled;
    for (int a = 0; a < nc; ++a) {
        for (int b = 0; b < nc; ++b) {
            int i = s->coupled[a], j = s->coupled[b];
            s->lu[a * nc + b] = (i == j ? 1.0 : 0.0) - dh * s->jac[i * nx + j];
        }
    }
    /* the decoupled states' rows, scaled by d h once per factorization */
    for (int q = 0; q < nq; ++q) {
        const double *row = &s->jac[s->decoupled[q] * nx];
        s->d_diagonal[q] = 1.0 - dh * row[s->decoupled[q]];
        if (s->d_diagonal[q] == 0.0) return -1;
        for (int d = s->d_start[q]; d < s->d_start[q + 1]; ++d) s->d_values[d] = dh * row[s->d_states[d]];
    }
    if (lu_factor(s->lu, s->pivot, nc) != 0) return -1;
    /* the iteration matrix is sparse (shafts couple to their neighbours only): each solve skips
       the factors' zeros */
    lu_find_nonzeros(s->lu, nc, &s->lu_nonzeros);
    return 0;
}

/* b <- M^-1 b with the factorization above. */
static void iteration_solve(Solver *s, double *b)
{
    int nc = s->n_coupled;
    double *reduced = s->x_scratch;
    for (int a = 0; a < nc; ++a) reduced[a] = b[s->coupled[a]];
    lu_solve_nonzeros(s->lu, s->pivot, nc, &s->lu_nonzeros, reduced);
    for (int a = 0; a < nc; ++a) b[s->coupled[a]] = reduced[a];
    /* a decoupled state's row: (1 - dh J_jj) x_j - dh sum_k J_jk x_k = b_j over coupled k */
    for (int q = 0; q < s->n_decoupled; ++q) {
        int j = s->decoupled[q];
        double sum = b[j];
        for (int d = s->d_start[q]; d < s->d_start[q + 1]; ++d) sum += s->d_values[d] * b[s->d_states[d]];
        b[j] = sum / s->d_diagonal[q];
    }
}

int solver_derivatives(Solver *s, double *dx)
{
    if (evaluate(s, s->time, s->y, dx) != 0) return -1;
    memcpy(s->y, s->y_work, (size_t)s->ny * sizeof(double));
    return 0;
}

/* Solve the implicit stage Y = base + dh f(Y) by simplified Newton from the guess in Y.
   On success f(Y) is left in k, from the stage equation: (Y - base) / dh. Evaluating f(Y)
   instead cost a quarter of all model evaluations and changed no result by more than the
   iteration's own error (1 ms against 0.1 ms communication steps agree as closely either way).
   Returns 0, or -1 when the iteration does not converge. */
static int solve_stage(Solver *s, double time, const double *base, double dh, double *Y, double *k, double *delta)
{
    int nx = s->nx;
    double previous = 0.0;
    double error_factor = s->newton_error_factor;
    for (int iter = 0; iter < NEWTON_STAGE_ITER; ++iter) {
        if (evaluate(s, time, Y, k) != 0) return -1;
        for (int i = 0; i < nx; ++i) delta[i] = base[i] + dh * k[i] - Y[i];
        iteration_solve(s, delta);
        for (int i = 0; i < nx; ++i) Y[i] += delta[i];
        double size = scaled_norm(s, Y, delta);
        if (!isfinite(size)) return -1;
        /* an increment far below the tolerance is converged whatever its rate (round-off) */
        if (size <= 0.01 * NEWTON_STAGE_TOL) break;
        if (iter == 0 && error_factor > 0.0 && error_factor * size <= FIRST_ITERATION_SAFETY * NEWTON_STAGE_TOL) {
            s->newton_error_factor = error_factor;
            break;
        }
        if (iter > 0) {
            /* the first rates after a poor guess can be large; only divergence stops early */
            double rate = size / previous;
            if (rate >= 2.0) return -1;
            if (rate < 1.0) s->newton_error_factor = rate / (1.0 - rate);
            if (rate < 1.0 && rate / (1.0 - rate) * size <= NEWTON_STAGE_TOL) break;
        }
        if (iter == NEWTON_STAGE_ITER - 1) return -1;
        previous = size;
    }
    for (int i = 0; i < nx; ++i) k[i] = (Y[i] - base[i]) / dh;
    return 0;
}

/* TR-BDF2 (Bank et al.; Hosea & Shampine 1996) as an ESDIRK: a trapezoidal stage to
   t + gamma h, then a BDF2 stage to t + h. L-stable, stiffly accurate, second order, with
   an embedded third-order solution for the error estimate. The stages are solved by
   simplified Newton, which keeps the strongly nonlinear stiff friction well conditioned. */
#define TRBDF2_GAMMA 0.58578643762690485 /* 2 - sqrt(2) */
#define TRBDF2_D 0.29289321881345243     /* gamma / 2 */
#define TRBDF2_W 0.35355339059327376     /* sqrt(2) / 4 */
#define TRBDF2_E1 0.13807118745769835    /* (4 w - 1) / 3: b - b_hat */
#define TRBDF2_E2 (-0.33333333333333333)
#define TRBDF2_E3 0.19526214587563495    /* 2 d / 3 */

int solver_advance(Solver *s, double span, double t_end)
{
    int nx = s->nx;
    if (nx == 0) {
        s->time = t_end;
        return solver_project(s, t_end, s->y);
    }
    /* The internal steps are laid out over the span alone, counted from the step's start:
       the sequence of steps, and so the result, does not depend on how the importer does its
       time arithmetic (t += dt, t = k dt, integer nanoseconds), only on the step size. */
    const double t_start = s->time;
    double done = 0.0;
    /* An importer that keeps time in integer nanoseconds (libcosim) hands over the same step
       as a difference of two doubles, off by the round-off of the time it is taken at (a few
       units in the last place of t: 1e-15 s at 8 s, relative 2e-12 of a 1 ms step): taken as
       the step it is, so that a replay does not depend on which importer runs it. */
    if (s->span > 0.0 && fabs(span - s->span) <= 8.0 * DBL_EPSILON * fmax(fabs(t_end), 1.0)) span = s->span;
    s->span = span;
    /* 1 until the first internal step after an input change is accepted */
    int first_after_inputs = !s->derivative_valid;
    if (!s->derivative_valid) {
        /* f with the inputs of the step that reached this point: the first stage's predictor
           takes the trajectory's curvature from it */
        memcpy(s->k_end, s->dx0, (size_t)nx * sizeof(double));
        if (evaluate(s, s->time, s->y, s->dx0) != 0) return -1;
        memcpy(s->y, s->y_work, (size_t)s->ny * sizeof(double));
        s->derivative_valid = 1;
    }
    double *k1 = s->dx0, *k2 = s->k1, *k3 = s->k2, *Y2 = s->x_stage, *Y3 = s->x_new;
    double *base = s->dx1, *delta = s->err;
    double h = s->h > 0.0 ? s->h : fmin(1e-4, span);
    /* New inputs (a clutch capacity command every millisecond of a shift) start a transient
       that the smooth end of the last step says nothing about: begin at the size the step after
       the last input change was accepted with (as the controller proposed to go on from it),
       rather than at the end's and be rejected down to it at every communication step. */
    if (first_after_inputs && s->h_after_inputs > 0.0 && s->h_after_inputs < h) h = s->h_after_inputs;
    if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
    /* the LU is kept across communication steps: refactored only for a new h or Jacobian */
    double factored_h = s->jac_valid ? s->lu_h : -1.0;
    int just_rejected = 0;
    for (long substep = 0; done < span; ++substep) {
        if (substep > MAX_SUBSTEPS) {
            snprintf(s->message, sizeof s->message, "more than %d internal steps in one communication step at t=%g", MAX_SUBSTEPS, t_start + done);
            return -1;
        }
        double remaining = span - done;
        int last = 0;
        /* land on the communication point: stretch the step by up to a quarter rather than
           leave a sliver, otherwise split what is left into equal steps */
        if (h * STRETCH >= remaining * (1.0 - 1e-12)) {
            h = remaining;
            last = 1;
        } else {
            h = remaining / ceil(remaining / h);
        }
        if (!s->jac_valid || s->jac_age >= JACOBIAN_MAX_AGE) {
            if (jacobian(s, t_start + done) != 0) return -1;
            s->jac_age = 0;
            factored_h = -1.0;
        }
        /* an h off the factored one by round-off only (what is left of a communication step,
           span - done, is that h to the last bits) keeps the LU: it is an approximation of the
           iteration matrix anyway; refactoring for those cost 1 100 of 3 800 factorizations */
        if (!(fabs(h - factored_h) <= 1e-9 * factored_h)) {
            if (factor_iteration_matrix(s, TRBDF2_D * h) != 0) {
                snprintf(s->message, sizeof s->message, "singular iteration matrix at t=%g (h=%g)", t_start + done, h);
                return -1;
            }
            factored_h = h;
            s->lu_h = h;
        }
        const double *x0 = s->y;
        /* trapezoidal stage: Y2 = x0 + d h (k1 + f(Y2)) */
        if (s->newton_error_factor > 0.0) s->newton_error_factor = pow(s->newton_error_factor, RATE_AGING);
        double gh = TRBDF2_GAMMA * h;
        for (int i = 0; i < nx; ++i) {
            base[i] = x0[i] + TRBDF2_D * h * k1[i];
            Y2[i] = x0[i] + gh * k1[i];
        }
        if (s->h_prev > 0.0) {
            /* the trapezoidal stage's predictor: the explicit Euler guess (k1 with the inputs
               just set) plus the trajectory's curvature, that of the quadratic through the last
               accepted step's start with the slope at its end (its own inputs). It lets the
               stage pass on its first increment twice as often (docs/model.md) */
            double inv = 1.0 / (s->h_prev * s->h_prev);
            const double *slope_end = first_after_inputs ? s->k_end : k1;
            for (int i = 0; i < nx; ++i) Y2[i] += gh * gh * (s->x_prev[i] - x0[i] + s->h_prev * slope_end[i]) * inv;
        }
        int ok = solve_stage(s, t_start + done + TRBDF2_GAMMA * h, base, TRBDF2_D * h, Y2, k2, delta) == 0;
        /* BDF2 stage: Y3 = x0 + w h (k1 + k2) + d h f(Y3) */
        if (ok) {
            for (int i = 0; i < nx; ++i) {
                base[i] = x0[i] + TRBDF2_W * h * (k1[i] + k2[i]);
                Y3[i] = x0[i] + h * (k1[i] + (k2[i] - k1[i]) / (2.0 * TRBDF2_GAMMA));
            }
            ok = solve_stage(s, t_start + done + h, base, TRBDF2_D * h, Y3, k3, delta) == 0;
        }
        double err = INFINITY;
        if (ok) {
            for (int i = 0; i < nx; ++i) delta[i] = h * (TRBDF2_E1 * k1[i] + TRBDF2_E2 * k2[i] + TRBDF2_E3 * k3[i]);
            /* filter through (I - d h J)^-1 so that stiff components do not reject steps */
            iteration_solve(s, delta);
            err = scaled_norm(s, Y3, delta);
        }
        if (err <= 1.0) {
            done = last ? span : done + h;
            /* the states Y3 with f(Y3) in k3, and as warm starts for the next projections the
               algebraics of the stage's last Newton evaluation in y_work */
            memcpy(s->x_prev, s->y, (size_t)nx * sizeof(double));
            s->h_prev = h;
            memcpy(s->y, s->y_work, (size_t)s->ny * sizeof(double));
            memcpy(s->y, Y3, (size_t)nx * sizeof(double));
            memcpy(k1, k3, (size_t)nx * sizeof(double));
            s->steps++;
            s->jac_age++;
            /* third-order local error: step factor err^(-1/3) */
            double grow = err > 0.0 ? 0.8 * pow(err, -1.0 / 3.0) : 2.0;
            h *= fmin(just_rejected ? 1.0 : 2.0, fmax(0.2, grow));
            just_rejected = 0;
            if (first_after_inputs) s->h_after_inputs = h;
            first_after_inputs = 0;
            /* a last step clamped to the communication point must not shrink the next guess */
            if (!last || s->h <= 0.0 || h < s->h) s->h = h;
        } else {
            s->rejected++;
            just_rejected++;
            double shrink = isfinite(err) ? 0.9 * pow(err, -1.0 / 3.0) : 0.25;
            h *= fmin(0.5, fmax(0.1, shrink));
            /* a truncation-error rejection says nothing against the Jacobian; a failed Newton
               iteration, or a second rejection in a row, asks for a fresh one */
            if ((!ok || just_rejected > 1) && s->jac_age > 0) {
                s->jac_valid = 0;
                s->lu_h = -1.0;
            }
            if (h < 1e-14 * fmax(1.0, fabs(t_start + done))) {
                if (s->message[0] == '\0') snprintf(s->message, sizeof s->message, "step size underflow at t=%g", t_start + done);
                return -1;
            }
            s->message[0] = '\0';
        }
        if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
    }
    s->time = t_end;
    /* the stages solved only what the derivatives need: the outputs at the accepted point */
    return solver_project(s, s->time, s->y);
}
