#include "solver.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model_kernel.h"

#define NEWTON_MAX_ITER 30
#define MAX_BLOCK 64
#define MAX_SUBSTEPS 1000000
#define JACOBIAN_MAX_AGE 50
#define ROS2_GAMMA 1.7071067811865475 /* 1 + 1/sqrt(2): L-stable */

int solver_init(Solver *s, int ny, int np, int nx)
{
    memset(s, 0, sizeof(*s));
    s->ny = ny; s->np = np; s->nx = nx;
    s->rtol = SOLVER_DEFAULT_TOLERANCE; s->atol = SOLVER_DEFAULT_TOLERANCE;
    s->y = calloc((size_t)ny, sizeof(double));
    s->p = calloc((size_t)np, sizeof(double));
    s->y_work = calloc((size_t)ny, sizeof(double));
    s->dx0 = calloc((size_t)nx + 1, sizeof(double));
    s->dx1 = calloc((size_t)nx + 1, sizeof(double));
    s->k1 = calloc((size_t)nx + 1, sizeof(double));
    s->k2 = calloc((size_t)nx + 1, sizeof(double));
    s->x_new = calloc((size_t)nx + 1, sizeof(double));
    s->x_stage = calloc((size_t)nx + 1, sizeof(double));
    s->jac = calloc((size_t)nx * nx + 1, sizeof(double));
    s->lu = calloc((size_t)nx * nx + 1, sizeof(double));
    s->slope = calloc((size_t)ny, sizeof(double));
    s->pivot = calloc((size_t)nx + 1, sizeof(int));
    if (!s->y || !s->p || !s->y_work || !s->dx0 || !s->dx1 || !s->k1 || !s->k2 || !s->x_new
        || !s->x_stage || !s->jac || !s->lu || !s->slope || !s->pivot) {
        solver_free(s);
        return -1;
    }
    return 0;
}

void solver_free(Solver *s)
{
    free(s->y); free(s->p); free(s->y_work); free(s->dx0); free(s->dx1); free(s->k1);
    free(s->k2); free(s->x_new); free(s->x_stage); free(s->jac); free(s->lu); free(s->slope);
    free(s->pivot);
    memset(s, 0, sizeof(*s));
}

void solver_touch(Solver *s, int parameters_changed)
{
    if (parameters_changed) s->jac_valid = 0;
    s->derivative_valid = 0;
}

/* Dense LU with partial pivoting, in place, row-major n x n. */
static int lu_factor(double *a, int *pivot, int n)
{
    for (int k = 0; k < n; ++k) {
        int best = k;
        double best_abs = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; ++i) {
            double v = fabs(a[i * n + k]);
            if (v > best_abs) { best = i; best_abs = v; }
        }
        if (!(best_abs > 0.0) || !isfinite(best_abs)) return -1;
        pivot[k] = best;
        if (best != k) {
            for (int j = 0; j < n; ++j) {
                double t = a[k * n + j]; a[k * n + j] = a[best * n + j]; a[best * n + j] = t;
            }
        }
        double inv = 1.0 / a[k * n + k];
        for (int i = k + 1; i < n; ++i) {
            double f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if (f != 0.0) {
                for (int j = k + 1; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
            }
        }
    }
    return 0;
}

static void lu_solve(const double *a, const int *pivot, int n, double *b)
{
    for (int k = 0; k < n; ++k) {
        int pk = pivot[k];
        if (pk != k) { double t = b[k]; b[k] = b[pk]; b[pk] = t; }
        for (int i = k + 1; i < n; ++i) b[i] -= a[i * n + k] * b[k];
    }
    for (int i = n - 1; i >= 0; --i) {
        double sum = b[i];
        for (int j = i + 1; j < n; ++j) sum -= a[i * n + j] * b[j];
        b[i] = sum / a[i * n + i];
    }
}

static double perturbation(double v)
{
    return 1.4901161193847656e-08 * (fabs(v) > 1.0 ? fabs(v) : 1.0);
}

/* One scalar block: chord iterations with a cached slope, refreshed by a finite difference
   whenever the chord does not contract (slopes change across noEvent branches). */
static int solve_scalar(Solver *s, double time, double *y, int row, int unknown)
{
    const double *p = s->p;
    double z = y[unknown];
    double r = model_residual(row, time, y, p);
    double slope = s->slope[unknown];
    int fresh = 0;
    for (int iter = 0; iter < NEWTON_MAX_ITER; ++iter) {
        if (!isfinite(r)) {
            snprintf(s->message, sizeof s->message, "residual of algebraic row %d is not finite at t=%g", row, time);
            return -1;
        }
        if (slope == 0.0 || (!fresh && iter > 2)) {
            double dz = perturbation(z);
            y[unknown] = z + dz;
            double r1 = model_residual(row, time, y, p);
            y[unknown] = z;
            slope = (r1 - r) / dz;
            fresh = 1;
            if (slope == 0.0 || !isfinite(slope)) {
                snprintf(s->message, sizeof s->message, "algebraic row %d is singular in its unknown (Y slot %d) at t=%g", row, unknown, time);
                return -1;
            }
        }
        double step = -r / slope;
        z += step;
        y[unknown] = z;
        if (fabs(step) <= 1e-12 * (1.0 + fabs(z))) {
            s->slope[unknown] = slope;
            return 0;
        }
        r = model_residual(row, time, y, p);
        /* an exact (linear) row is solved: the next correction is at round-off level */
        if (fabs(r / slope) <= 1e-12 * (1.0 + fabs(z))) {
            y[unknown] = z - r / slope;
            s->slope[unknown] = slope;
            return 0;
        }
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

int solver_project(Solver *s, double time, double *y)
{
    for (int b = 0; b < MODEL_NBLOCKS; ++b) {
        int start = MODEL_BLOCK_START[b], size = MODEL_BLOCK_SIZE[b];
        int status = size == 1
            ? solve_scalar(s, time, y, MODEL_BLOCK_ROWS[start], MODEL_BLOCK_UNKNOWNS[start])
            : solve_block(s, time, y, &MODEL_BLOCK_ROWS[start], &MODEL_BLOCK_UNKNOWNS[start], size);
        if (status != 0) return status;
    }
    return 0;
}

/* dx = f(x): states into the work vector (warm-started from the accepted algebraics), project, derive. */
static int evaluate(Solver *s, double time, const double *x, double *dx)
{
    s->evaluations++;
    memcpy(s->y_work, s->y, (size_t)s->ny * sizeof(double));
    memcpy(s->y_work, x, (size_t)s->nx * sizeof(double));
    if (solver_project(s, time, s->y_work) != 0) return -1;
    model_derivatives(time, s->y_work, s->p, dx);
    for (int i = 0; i < s->nx; ++i) {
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

static int jacobian(Solver *s, double time)
{
    int nx = s->nx;
    s->jacobians++;
    memcpy(s->x_stage, s->y, (size_t)nx * sizeof(double));
    for (int j = 0; j < nx; ++j) {
        double xj = s->x_stage[j], dx = perturbation(xj);
        s->x_stage[j] = xj + dx;
        if (evaluate(s, time, s->x_stage, s->dx1) != 0) return -1;
        s->x_stage[j] = xj;
        for (int i = 0; i < nx; ++i) s->jac[i * nx + j] = (s->dx1[i] - s->dx0[i]) / dx;
    }
    s->jac_valid = 1;
    return 0;
}

static double error_norm(const Solver *s, const double *x0, const double *x1, const double *err)
{
    double sum = 0.0;
    for (int i = 0; i < s->nx; ++i) {
        double scale = s->atol + s->rtol * fmax(fabs(x0[i]), fabs(x1[i]));
        double e = err[i] / scale;
        sum += e * e;
    }
    return s->nx > 0 ? sqrt(sum / s->nx) : 0.0;
}

int solver_advance(Solver *s, double t_end)
{
    int nx = s->nx;
    if (nx == 0) {
        s->time = t_end;
        return solver_project(s, t_end, s->y);
    }
    if (!s->derivative_valid) {
        if (evaluate(s, s->time, s->y, s->dx0) != 0) return -1;
        memcpy(s->y, s->y_work, (size_t)s->ny * sizeof(double));
        s->derivative_valid = 1;
    }
    /* ROS2 is a W-method: an old Jacobian costs step size, never order. It is refreshed
       after a rejected step, after a parameter change and when it is JACOBIAN_MAX_AGE steps old. */
    double h = s->h > 0.0 ? s->h : fmin(1e-4, t_end - s->time);
    if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
    double factored_h = -1.0;
    int just_rejected = 0;
    for (long substep = 0; s->time < t_end; ++substep) {
        if (substep > MAX_SUBSTEPS) {
            snprintf(s->message, sizeof s->message, "more than %d internal steps in one communication step at t=%g", MAX_SUBSTEPS, s->time);
            return -1;
        }
        double remaining = t_end - s->time;
        int last = 0;
        if (h >= remaining * (1.0 - 1e-12)) { h = remaining; last = 1; }
        if (!s->jac_valid || s->jac_age >= JACOBIAN_MAX_AGE) {
            if (jacobian(s, s->time) != 0) return -1;
            s->jac_age = 0;
            factored_h = -1.0;
        }
        if (h != factored_h) {
            for (int i = 0; i < nx * nx; ++i) s->lu[i] = -ROS2_GAMMA * h * s->jac[i];
            for (int i = 0; i < nx; ++i) s->lu[i * nx + i] += 1.0;
            if (lu_factor(s->lu, s->pivot, nx) != 0) {
                snprintf(s->message, sizeof s->message, "singular iteration matrix at t=%g (h=%g)", s->time, h);
                return -1;
            }
            factored_h = h;
        }
        const double *x0 = s->y;
        memcpy(s->k1, s->dx0, (size_t)nx * sizeof(double));
        lu_solve(s->lu, s->pivot, nx, s->k1);
        for (int i = 0; i < nx; ++i) s->x_stage[i] = x0[i] + h * s->k1[i];
        int ok = evaluate(s, s->time + h, s->x_stage, s->dx1) == 0;
        double err = INFINITY;
        if (ok) {
            for (int i = 0; i < nx; ++i) s->k2[i] = s->dx1[i] - 2.0 * s->k1[i];
            lu_solve(s->lu, s->pivot, nx, s->k2);
            for (int i = 0; i < nx; ++i) {
                s->x_new[i] = x0[i] + h * (1.5 * s->k1[i] + 0.5 * s->k2[i]);
                s->x_stage[i] = 0.5 * h * (s->k1[i] + s->k2[i]);
            }
            /* the embedded first-order solution is not L-stable: filter the estimate through
               (I - gamma h J)^-1 so that stiff components at equilibrium do not reject steps */
            lu_solve(s->lu, s->pivot, nx, s->x_stage);
            err = error_norm(s, x0, s->x_new, s->x_stage);
            /* the accepted point must project and derive cleanly: it seeds the next step */
            if (err <= 1.0 && evaluate(s, s->time + h, s->x_new, s->dx1) != 0) err = INFINITY;
        }
        if (err <= 1.0) {
            s->time = last ? t_end : s->time + h;
            memcpy(s->y, s->y_work, (size_t)s->ny * sizeof(double));
            memcpy(s->dx0, s->dx1, (size_t)nx * sizeof(double));
            s->steps++;
            s->jac_age++;
            double grow = err > 0.0 ? 0.9 / sqrt(err) : 4.0;
            h *= fmin(just_rejected ? 1.0 : 4.0, fmax(0.2, grow));
            just_rejected = 0;
            /* a last step clamped to the communication point must not shrink the next guess */
            if (!last || s->h <= 0.0 || h < s->h) s->h = h;
        } else {
            s->rejected++;
            just_rejected = 1;
            double shrink = isfinite(err) ? 0.9 / sqrt(err) : 0.25;
            h *= fmin(0.5, fmax(0.1, shrink));
            s->jac_valid = 0;
            if (h < 1e-14 * fmax(1.0, fabs(s->time))) {
                if (s->message[0] == '\0') snprintf(s->message, sizeof s->message, "step size underflow at t=%g", s->time);
                return -1;
            }
            s->message[0] = '\0';
        }
        if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
    }
    return 0;
}
