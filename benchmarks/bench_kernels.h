/*
 * Kernels from shared libraries (the armdyn library derive.load() opens, or a benchmark's own
 * build), opened with dlopen and each called through its pointer, as ctypes does, so nothing is
 * inlined into the timing loop; and the seeded input sets every driver's kernels read.
 * Header-only C99 that also compiles as C++ (library_bench.c, pinocchio_bench.cpp).
 *
 * Options (bench_plan_option):
 *   --nv N, --nq N, --np N   sizes of the inputs: velocities, positions (default nv),
 *                            parameters
 *   --theta X,Y,...          theta, np numbers (default: uniform in [0.1, 1])
 *   --library PATH           the shared library the following --kernel options come from
 *   --kernel LABEL SYMBOL INPUTS OUTPUTS
 *                            int SYMBOL(const double *in..., double *out...): INPUTS names the
 *                            inputs in order, from q, dq, v, a, r, tau, ddq (nq or nv numbers
 *                            each) and theta (np); OUTPUTS the number of doubles of each
 *                            output, e.g. `regressor q,dq,v,a 180` or `... 36,36,36,36`
 *
 * Inputs (bench_plan_states): BENCH_SETS sets drawn from the seed, each vector with `width`
 * numbers (at least nq and nv; a driver may ask for more, for a model of its own): q uniform in
 * [-pi, pi] (with nq = nv + 1, a free-flyer base [x, y, z, qx, qy, qz, qw, joints], the
 * quaternion normalized), dq, v, a, r, tau, ddq uniform in [-1, 1]; theta (--theta, else
 * uniform in [0.1, 1]) is the same in every set. A kernel's non-zero return ends the program.
 */
#ifndef ARMDYN_BENCH_KERNELS_H
#define ARMDYN_BENCH_KERNELS_H

#include <dlfcn.h>
#include <math.h>

#include "bench_timing.h"

#define BENCH_MAX_KERNELS 32
#define BENCH_MAX_ARGS 12
#define BENCH_PI 3.14159265358979323846

enum { BENCH_Q, BENCH_DQ, BENCH_V, BENCH_A, BENCH_R, BENCH_TAU, BENCH_DDQ, BENCH_THETA,
       BENCH_N_INPUTS };
static const char *const bench_input_names[BENCH_N_INPUTS] = {"q", "dq", "v", "a", "r",
                                                              "tau", "ddq", "theta"};

typedef void (*bench_fn)(void); /* any function: cast to its type (bench_f2 ...) to call */

struct bench_kernel {
    const char *label;
    bench_fn fn;                      /* NULL: a kernel of the driver itself (tag) */
    int tag;
    int n_in, n_args;                 /* inputs, inputs + outputs */
    int in[BENCH_MAX_ARGS];           /* input of each argument (bench_input_names) */
    long out_size[BENCH_MAX_ARGS];    /* doubles of each output, at [n_in, n_args) */
    double *args[BENCH_SETS][BENCH_MAX_ARGS];
    const double *last;               /* the output coefficient fed to the sink */
};

struct bench_plan {
    int nq, nv, np;
    const char *theta;                /* --theta, or NULL */
    void *library;                    /* of the next --kernel */
    int n;
    struct bench_kernel k[BENCH_MAX_KERNELS];
    const char *names[BENCH_MAX_KERNELS];
    int width;                        /* numbers of each state vector */
    double *state[BENCH_SETS][BENCH_N_INPUTS];
};

/* A new kernel labelled `label` (letters, digits, '_'; unique); returns it. */
static inline struct bench_kernel *bench_plan_add(struct bench_plan *p, const char *label,
                                                  int tag, const char *prog)
{
    if (p->n == BENCH_MAX_KERNELS) bench_die(prog, "too many kernels", NULL);
    if (!*label || strspn(label, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                 "0123456789_") != strlen(label))
        bench_die(prog, "a label is letters, digits and '_': ", label);
    if (bench_find(label, p->n, p->names) >= 0) bench_die(prog, "label given twice: ", label);
    struct bench_kernel *k = &p->k[p->n];
    memset(k, 0, sizeof *k);
    k->label = label;
    k->tag = tag;
    p->names[p->n++] = label;
    return k;
}

static inline int bench_size(const char *value, const char *option, const char *prog)
{
    char *end;
    const long n = strtol(value, &end, 10);
    if (*end || n < 0 || n > 1000000) bench_die(prog, "bad size after ", option);
    return (int)n;
}

/* The `--kernel LABEL SYMBOL INPUTS OUTPUTS` of argv[i + 1 .. i + 4]. */
static inline void bench_plan_kernel(struct bench_plan *p, char **arg, const char *prog)
{
    if (!p->library) bench_die(prog, "--kernel before any --library: ", arg[0]);
    struct bench_kernel *k = bench_plan_add(p, arg[0], -1, prog);
    void *symbol = dlsym(p->library, arg[1]);
    if (!symbol) bench_die(prog, "symbol not in the library: ", arg[1]);
    memcpy(&k->fn, &symbol, sizeof symbol); /* POSIX: a data pointer holds a function's */
    for (const char *s = arg[2]; *s; s += *s == ',') { /* inputs */
        const size_t len = strcspn(s, ",");
        int which = -1;
        for (int w = 0; w < BENCH_N_INPUTS; ++w)
            if (strlen(bench_input_names[w]) == len && strncmp(s, bench_input_names[w], len) == 0)
                which = w;
        if (which < 0) bench_die(prog, "unknown input in ", arg[2]);
        if (k->n_args == BENCH_MAX_ARGS) bench_die(prog, "too many arguments: ", arg[1]);
        k->in[k->n_args++] = which;
        s += len;
    }
    k->n_in = k->n_args;
    for (char *s = arg[3]; *s; s += *s == ',') { /* output sizes */
        char *end;
        const long n = strtol(s, &end, 10);
        if (end == s || (*end && *end != ',') || n < 1)
            bench_die(prog, "bad output sizes: ", arg[3]);
        if (k->n_args == BENCH_MAX_ARGS) bench_die(prog, "too many arguments: ", arg[1]);
        k->out_size[k->n_args++] = n;
        s = end;
    }
    if (k->n_args == k->n_in) bench_die(prog, "a kernel needs an output: ", arg[0]);
}

/* Consumes argv[*i] (and its values) when it is an option of this header: returns 1 and leaves
 * *i on its last value; returns 0 for anything else. */
static inline int bench_plan_option(int argc, char **argv, int *i, struct bench_plan *p,
                                    const char *prog)
{
    const char *arg = argv[*i];
    const int values = strcmp(arg, "--kernel") == 0 ? 4
                       : (strcmp(arg, "--nv") == 0 || strcmp(arg, "--nq") == 0
                          || strcmp(arg, "--np") == 0 || strcmp(arg, "--theta") == 0
                          || strcmp(arg, "--library") == 0) ? 1 : 0;
    if (!values) return 0;
    if (*i + values >= argc) bench_die(prog, "missing value after ", arg);
    char *v = argv[*i + 1];
    if (values == 4) {
        bench_plan_kernel(p, argv + *i + 1, prog);
    } else if (strcmp(arg, "--library") == 0) {
        p->library = dlopen(v, RTLD_NOW | RTLD_LOCAL);
        if (!p->library) bench_die(prog, "cannot open the library: ", dlerror());
    } else if (strcmp(arg, "--theta") == 0) {
        p->theta = v;
    } else {
        const int n = bench_size(v, arg, prog);
        if (strcmp(arg, "--nv") == 0) p->nv = n;
        else if (strcmp(arg, "--nq") == 0) p->nq = n;
        else p->np = n;
    }
    *i += values;
    return 1;
}

/* Draws the input sets (at least `width` numbers per vector) and lays out each library
 * kernel's arguments. */
static inline void bench_plan_states(struct bench_plan *p, unsigned long seed, int width,
                                     const char *prog)
{
    if (p->nq == 0) p->nq = p->nv;
    p->width = width;
    if (p->width < p->nq) p->width = p->nq;
    if (p->width < p->nv) p->width = p->nv;
    if (p->width < 1) p->width = 1;
    bench_seed(seed);
    for (int s = 0; s < BENCH_SETS; ++s)
        for (int w = 0; w < BENCH_THETA; ++w) {
            double *x = (double *)bench_alloc((size_t)p->width * sizeof *x, prog);
            for (int j = 0; j < p->width; ++j)
                x[j] = w == BENCH_Q ? bench_uniform(-BENCH_PI, BENCH_PI) : bench_uniform(-1, 1);
            p->state[s][w] = x;
        }
    if (p->nq == p->nv + 1 && p->nv >= 6) /* a free-flyer base: a unit quaternion */
        for (int s = 0; s < BENCH_SETS; ++s) {
            double *x = p->state[s][BENCH_Q] + 3;
            const double norm = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
            for (int j = 0; j < 4; ++j) x[j] /= norm;
        }
    double *theta = (double *)bench_alloc((size_t)p->np * sizeof *theta, prog);
    const char *t = p->theta;
    for (int j = 0; j < p->np; ++j) {
        if (!t) {
            theta[j] = bench_uniform(0.1, 1.0);
            continue;
        }
        char *end;
        theta[j] = strtod(t, &end);
        if (end == t || (*end != ',' && (*end || j != p->np - 1)))
            bench_die(prog, "--theta takes np numbers separated by commas", NULL);
        t = end + (*end == ',');
    }
    if (t && *t) bench_die(prog, "--theta takes np numbers separated by commas", NULL);
    for (int s = 0; s < BENCH_SETS; ++s) p->state[s][BENCH_THETA] = theta;
    for (int w = 0; w < p->n; ++w) {
        struct bench_kernel *k = &p->k[w];
        if (!k->fn) continue;
        for (int a = 0; a < k->n_in; ++a)
            if (k->in[a] == BENCH_THETA ? p->np < 1 : p->nv < 1)
                bench_die(prog, "--nv and --np must be given for kernel ", k->label);
        for (int a = k->n_in; a < k->n_args; ++a) {
            double *out = (double *)bench_alloc((size_t)k->out_size[a] * sizeof *out, prog);
            for (int s = 0; s < BENCH_SETS; ++s) k->args[s][a] = out;
            k->last = out + k->out_size[a] - 1;
        }
        for (int s = 0; s < BENCH_SETS; ++s)
            for (int a = 0; a < k->n_in; ++a) k->args[s][a] = p->state[s][k->in[a]];
    }
}

/* Calls through a pointer type of the right number of (double *) arguments: the ABI of
 * `const double *` (ctypes calls the same way). */
typedef int (*bench_f2)(double *, double *);
typedef int (*bench_f3)(double *, double *, double *);
typedef int (*bench_f4)(double *, double *, double *, double *);
typedef int (*bench_f5)(double *, double *, double *, double *, double *);
typedef int (*bench_f6)(double *, double *, double *, double *, double *, double *);
typedef int (*bench_f7)(double *, double *, double *, double *, double *, double *, double *);
typedef int (*bench_f8)(double *, double *, double *, double *, double *, double *, double *,
                        double *);
typedef int (*bench_f9)(double *, double *, double *, double *, double *, double *, double *,
                        double *, double *);
typedef int (*bench_f10)(double *, double *, double *, double *, double *, double *, double *,
                         double *, double *, double *);
typedef int (*bench_f11)(double *, double *, double *, double *, double *, double *, double *,
                         double *, double *, double *, double *);
typedef int (*bench_f12)(double *, double *, double *, double *, double *, double *, double *,
                         double *, double *, double *, double *, double *);

/* Call i of library kernel `which` (input set i % BENCH_SETS). */
static inline void bench_plan_call(const struct bench_plan *p, int which, long i,
                                   const char *prog)
{
    const struct bench_kernel *k = &p->k[which];
    double *const *a = k->args[i & (BENCH_SETS - 1)];
    int status = -1;
    switch (k->n_args) {
    case 2: status = ((bench_f2)k->fn)(a[0], a[1]); break;
    case 3: status = ((bench_f3)k->fn)(a[0], a[1], a[2]); break;
    case 4: status = ((bench_f4)k->fn)(a[0], a[1], a[2], a[3]); break;
    case 5: status = ((bench_f5)k->fn)(a[0], a[1], a[2], a[3], a[4]); break;
    case 6: status = ((bench_f6)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5]); break;
    case 7: status = ((bench_f7)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6]); break;
    case 8: status = ((bench_f8)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]); break;
    case 9:
        status = ((bench_f9)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]);
        break;
    case 10:
        status = ((bench_f10)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9]);
        break;
    case 11:
        status = ((bench_f11)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9],
                                    a[10]);
        break;
    case 12:
        status = ((bench_f12)k->fn)(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9],
                                    a[10], a[11]);
        break;
    default: bench_die(prog, "a kernel takes 2 to 12 arguments: ", k->label);
    }
    if (status != 0) {
        fprintf(stderr, "%s: %s returned %d\n", prog, k->label, status);
        exit(2);
    }
    bench_acc += *k->last;
}

#endif /* ARMDYN_BENCH_KERNELS_H */
