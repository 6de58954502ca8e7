#include "linear_algebra.h"

#include <math.h>

int lu_factor(double *a, int *pivot, int n)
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

/* The interchanges moved whole rows, the multipliers of L included, so b takes all of them
   before the forward substitution; applied one by one between its steps, they would pair a
   multiplier with the wrong row whenever a later pivot moves a row L already holds. */
static void permute(const int *pivot, int n, double *b)
{
    for (int k = 0; k < n; ++k) {
        int pk = pivot[k];
        if (pk != k) { double t = b[k]; b[k] = b[pk]; b[pk] = t; }
    }
}

void lu_solve(const double *lu, const int *pivot, int n, double *b)
{
    permute(pivot, n, b);
    for (int k = 0; k < n; ++k) {
        for (int i = k + 1; i < n; ++i) b[i] -= lu[i * n + k] * b[k];
    }
    for (int i = n - 1; i >= 0; --i) {
        double sum = b[i];
        for (int j = i + 1; j < n; ++j) sum -= lu[i * n + j] * b[j];
        b[i] = sum * (1.0 / lu[i * n + i]);  /* as lu_solve_nonzeros, to the last bit */
    }
}

void lu_find_nonzeros(const double *lu, int n, LuNonzeros *z)
{
    int nl = 0, nu = 0;
    for (int k = 0; k < n; ++k) {
        z->l_start[k] = nl;
        for (int i = k + 1; i < n; ++i) {
            if (lu[i * n + k] != 0.0) { z->l_rows[nl] = i; z->l_values[nl++] = lu[i * n + k]; }
        }
        z->u_start[k] = nu;
        z->inverse_diagonal[k] = 1.0 / lu[k * n + k];
        for (int j = k + 1; j < n; ++j) {
            if (lu[k * n + j] != 0.0) { z->u_cols[nu] = j; z->u_values[nu++] = lu[k * n + j]; }
        }
    }
    z->l_start[n] = nl;
    z->u_start[n] = nu;
}

void lu_solve_nonzeros(const double *lu, const int *pivot, int n, const LuNonzeros *z, double *b)
{
    permute(pivot, n, b);
    for (int k = 0; k < n; ++k) {
        double bk = b[k];
        if (bk == 0.0) continue;
        for (int q = z->l_start[k]; q < z->l_start[k + 1]; ++q) b[z->l_rows[q]] -= z->l_values[q] * bk;
    }
    for (int i = n - 1; i >= 0; --i) {
        double sum = b[i];
        for (int q = z->u_start[i]; q < z->u_start[i + 1]; ++q) sum -= z->u_values[q] * b[z->u_cols[q]];
        b[i] = sum * z->inverse_diagonal[i];
    }
}
