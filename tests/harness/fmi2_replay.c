/* Replays recorded inputs into an FMI 2.0 Co-Simulation FMU's shared library and prints the
 * outputs after every step: what a tool on another platform does with the FMU, in a few lines
 * of portable C (LoadLibrary on Windows, dlopen elsewhere).
 *
 *   fmi2_replay LIBRARY SCRIPT
 *
 * SCRIPT (whitespace separated): GUID, step size, steps; the start values to set in
 * initialization mode (count, then value reference and value each); the Real inputs (count,
 * value references), the Integer inputs (count, value references), the outputs (count, value
 * references); then one row per step: the Real input values, then the Integer ones.
 * Each output row is printed with 17 significant digits. Every FMI call is checked. */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
#define OPEN(path) ((void *)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#else
#include <dlfcn.h>
#define OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "%s [%s] status %d: %s\n", name, category, (int)status, message);
}

static void *lookup(void *library, const char *name) {
    void *function = SYMBOL(library, name);
    if (!function) {
        fprintf(stderr, "missing FMI function %s\n", name);
        exit(2);
    }
    return function;
}

#define CHECK(call)                                                   \
    do {                                                              \
        fmi2Status status_ = (call);                                  \
        if (status_ > fmi2Warning) {                                  \
            fprintf(stderr, "%s failed with status %d\n", #call, (int)status_); \
            exit(3);                                                  \
        }                                                             \
    } while (0)

static int read_refs(FILE *in, fmi2ValueReference **refs) {
    int n = 0;
    if (fscanf(in, "%d", &n) != 1 || n < 0) exit(4);
    *refs = calloc((size_t)n + 1, sizeof **refs);
    for (int i = 0; i < n; i++)
        if (fscanf(in, "%u", &(*refs)[i]) != 1) exit(4);
    return n;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: fmi2_replay LIBRARY SCRIPT\n");
        return 1;
    }
    void *library = OPEN(argv[1]);
    if (!library) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 2;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)lookup(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)lookup(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)lookup(library, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)lookup(library, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)lookup(library, "fmi2SetReal");
    fmi2SetIntegerTYPE *set_integer = (fmi2SetIntegerTYPE *)lookup(library, "fmi2SetInteger");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)lookup(library, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)lookup(library, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)lookup(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)lookup(library, "fmi2FreeInstance");

    FILE *in = fopen(argv[2], "r");
    char guid[128];
    double h;
    int steps;
    if (!in || fscanf(in, "%127s %lf %d", guid, &h, &steps) != 3) return 4;
    fmi2ValueReference *start_refs, *real_refs, *int_refs, *out_refs;
    int n_start = read_refs(in, &start_refs);
    double *start = calloc((size_t)n_start + 1, sizeof *start);
    for (int i = 0; i < n_start; i++)
        if (fscanf(in, "%lf", &start[i]) != 1) return 4;
    int n_real = read_refs(in, &real_refs), n_int = read_refs(in, &int_refs), n_out = read_refs(in, &out_refs);
    double *reals = calloc((size_t)n_real + 1, sizeof *reals), *outs = calloc((size_t)n_out + 1, sizeof *outs);
    fmi2Integer *ints = calloc((size_t)n_int + 1, sizeof *ints);

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("replay", fmi2CoSimulation, guid, "file:///tmp", &callbacks, fmi2False, fmi2False);
    if (!c) return 5;
    CHECK(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(enter(c));
    CHECK(set_real(c, start_refs, (size_t)n_start, start));
    double t = 0.0;
    for (int k = 0; k < steps; k++) {
        for (int i = 0; i < n_real; i++)
            if (fscanf(in, "%lf", &reals[i]) != 1) return 4;
        for (int i = 0; i < n_int; i++)
            if (fscanf(in, "%d", &ints[i]) != 1) return 4;
        CHECK(set_real(c, real_refs, (size_t)n_real, reals));
        CHECK(set_integer(c, int_refs, (size_t)n_int, ints));
        if (k == 0) CHECK(leave(c));  /* the first inputs hold from the start, as in the importer */
        CHECK(do_step(c, t, h, fmi2True));
        t += h;
        CHECK(get_real(c, out_refs, (size_t)n_out, outs));
        for (int i = 0; i < n_out; i++) printf(i ? " %.17g" : "%.17g", outs[i]);
        printf("\n");
    }
    CHECK(terminate(c));
    free_instance(c);
    fclose(in);
    return 0;
}
