/* Interface between a generated model kernel and the model-independent runtime. */
#ifndef MODEL_KERNEL_H
#define MODEL_KERNEL_H

enum { COLUMN_Y = 0, COLUMN_P = 1 };
enum { KIND_PARAMETER, KIND_CALCULATED_PARAMETER, KIND_INPUT, KIND_STATE, KIND_OUTPUT, KIND_LOCAL };
/* Value type of a variable in the FMI; every value is held as a double in Y or P. */
enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN };

typedef struct {
    const char *name;
    int column;      /* COLUMN_Y or COLUMN_P */
    int index;       /* slot in that column */
    int kind;        /* KIND_* */
    int type;        /* TYPE_* */
    double start;    /* start (or binding) value */
    int has_min;
    double min;
    int has_max;
    double max;
    double nominal;  /* magnitude scale: absolute tolerance = tolerance * nominal */
} ModelVariable;

/* An input checked by a companion variable that is 0 for values the model does not accept. */
typedef struct {
    const char *name;
    int input_vr;
    int valid_vr;
    const char *meaning;  /* description of the companion: what is accepted, what happens otherwise */
} ModelInputCheck;

extern const char *const MODEL_NAME;
extern const int MODEL_NY, MODEL_NP, MODEL_NX, MODEL_NVARIABLES, MODEL_NBLOCKS;
extern const ModelVariable MODEL_VARIABLES[];
extern const ModelInputCheck MODEL_INPUT_CHECKS[];
extern const int MODEL_NINPUT_CHECKS;
extern const int MODEL_BLOCK_START[], MODEL_BLOCK_SIZE[], MODEL_BLOCK_ROWS[], MODEL_BLOCK_UNKNOWNS[];

/* y (the work vector), p and the outputs never overlap (restrict): the compiler keeps the rows'
   values in registers instead of reloading them after every store into y. */
void model_derivatives(double time, const double *restrict y, const double *restrict p, double *restrict out);
double model_residual(int row, double time, const double *restrict y, const double *restrict p);
/* Residual of a singleton-block row and its derivative with respect to the block's unknown. */
double model_residual_slope(int row, double time, const double *restrict y, const double *restrict p, double *restrict slope);
/* 1 when the row is affine in its block's unknown (one Newton step solves it exactly). */
int model_row_affine(int row);
/* Solve the leading affine singleton blocks inline; 0 when all blocks are done, otherwise
   1 + the index of the first block left to the general block-by-block solver. */
int model_project_affine(double time, double *restrict y, const double *restrict p);
/* The same over the blocks the state derivatives need (MODEL_BLOCK_NEEDED) only. */
int model_project_affine_needed(double time, double *restrict y, const double *restrict p);
extern const unsigned char MODEL_BLOCK_NEEDED[];
/* Structural pattern of the state Jacobian (written by the build after the kernel): the rows of
   column j are MODEL_JACOBIAN_ROWS[MODEL_JACOBIAN_COLUMN_START[j] .. [j + 1]); not known when
   MODEL_JACOBIAN_PATTERN is 0. */
extern const int MODEL_JACOBIAN_PATTERN;
extern const int MODEL_JACOBIAN_COLUMN_START[], MODEL_JACOBIAN_ROWS[];
void model_update_parameters(double *p);

#endif
