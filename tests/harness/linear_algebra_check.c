/* Solves the systems on stdin with the FMU runtime's LU factorization: each system is n, the
 * n x n matrix row by row, then the right-hand side; prints the solution of the dense solve and
 * of the solve over the factors' nonzeros, each on one line with 17 significant digits, or
 * "singular". */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "linear_algebra.h"

static void print_vector(const double *v, int n)
{
    for (int i = 0; i < n; ++i) printf(i ? " %.17g" : "%.17g", v[i]);
    printf("\n");
}

int main(void)
{
    int n;
    while (scanf("%d", &n) == 1) {
        if (n < 1 || n > 512) return 2;
        double *a = malloc(sizeof(double) * n * n), *b = malloc(sizeof(double) * n), *c = malloc(sizeof(double) * n);
        int *pivot = malloc(sizeof(int) * n);
        LuNonzeros z = {malloc(sizeof(int) * (n + 1)), malloc(sizeof(int) * n * n),
                        malloc(sizeof(int) * (n + 1)), malloc(sizeof(int) * n * n),
                        malloc(sizeof(double) * n * n), malloc(sizeof(double) * n * n), malloc(sizeof(double) * n)};
        if (!a || !b || !c || !pivot || !z.l_start || !z.l_rows || !z.u_start || !z.u_cols || !z.l_values
            || !z.u_values || !z.inverse_diagonal) return 2;
        for (int i = 0; i < n * n; ++i) if (scanf("%lf", &a[i]) != 1) return 2;
        for (int i = 0; i < n; ++i) if (scanf("%lf", &b[i]) != 1) return 2;
        memcpy(c, b, sizeof(double) * n);
        if (lu_factor(a, pivot, n) != 0) {
            printf("singular\nsingular\n");
        } else {
            lu_find_nonzeros(a, n, &z);
            lu_solve(a, pivot, n, b);
            lu_solve_nonzeros(a, pivot, n, &z, c);
            print_vector(b, n);
            print_vector(c, n);
        }
        free(a); free(b); free(c); free(pivot);
        free(z.l_start); free(z.l_rows); free(z.u_start); free(z.u_cols); free(z.l_values); free(z.u_values);
        free(z.inverse_diagonal);
    }
    return 0;
}
