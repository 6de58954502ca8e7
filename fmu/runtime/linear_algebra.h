/* Dense LU factorization with partial pivoting, and solves with its factors: the whole matrix,
   or only the factors' nonzeros (the driveline's iteration matrices are sparse). */
#ifndef LINEAR_ALGEBRA_H
#define LINEAR_ALGEBRA_H

/* The nonzeros of the factors of an n x n matrix, packed for the solves: the rows of L below
   pivot k are l_rows[l_start[k] .. l_start[k + 1]) with the multipliers l_values[..], the
   columns of U right of the diagonal in row i are u_cols[u_start[i] .. u_start[i + 1]) with
   u_values[..]; inverse_diagonal[i] is 1 / U's diagonal in row i (the back substitution
   multiplies: no division's latency on every row of its chain). Arrays of
   n + 1 (starts and inverse_diagonal) and n * n entries. */
typedef struct {
    int *l_start, *l_rows;
    int *u_start, *u_cols;
    double *l_values, *u_values;
    double *inverse_diagonal;
} LuNonzeros;

/* a (n x n, row-major) <- its factors P a = L U in place: L below the diagonal (unit diagonal
   implied), U on and above it; at step k row k was interchanged with row pivot[k], across the
   whole row (the LAPACK convention). Returns -1 for a zero or non-finite pivot. */
int lu_factor(double *a, int *pivot, int n);
/* b <- a^-1 b with the factors of lu_factor. */
void lu_solve(const double *lu, const int *pivot, int n, double *b);
/* Record the factors' nonzeros. */
void lu_find_nonzeros(const double *lu, int n, LuNonzeros *nonzeros);
/* b <- a^-1 b over the recorded nonzeros only: the same result as lu_solve, fewer operations. */
void lu_solve_nonzeros(const double *lu, const int *pivot, int n, const LuNonzeros *nonzeros, double *b);

#endif
