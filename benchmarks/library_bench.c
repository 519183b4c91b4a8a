/*
 * Times the entry points of a compiled armdyn library, the very shared object that
 * armdyn.derive.load() opens (benchmarks/harness.py passes the path that
 * armdyn.derive.loader.compile_library returns). The library is opened with dlopen and each
 * entry point called through its pointer, as ctypes does, so nothing is inlined into the loop:
 *
 *     gcc -O3 -DNDEBUG library_bench.c -ldl -o library_bench
 *
 * Usage:
 *
 *   library_bench LIB NAME NV NP FUNCS [--blocks B] [--block-ms T] [--seed S]
 *       Timing: FUNCS is a comma-separated list of regressor, mass_matrix, coriolis, gravity,
 *       torque (symbols NAME_regressor, ...). The functions run in alternating blocks of about
 *       T ms (default 20), B blocks each (default 21); one JSON line with the median, min and
 *       max ns per call of each.
 *   library_bench LIB NAME NV NP FUNCS --fixed FUNC N [--seed S]
 *       For callgrind: the same start-up (every FUNC called once), then exactly N calls of FUNC.
 *
 * Inputs: 16 seeded xorshift64* sets, q uniform in [-pi, pi], dq, v, a in [-1, 1], theta in
 * [0.1, 1] (straight-line code: the values do not change the work); call i uses set i % 16 and
 * one coefficient of each result goes into a volatile sink.
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>

#include "bench_blocks.h"

#define SETS 16 /* power of two */
#define MAX_FUNCS 5
#define PI 3.14159265358979323846

typedef int (*regressor_fn)(const double *, const double *, const double *, const double *,
                            double *);
typedef int (*q_theta_fn)(const double *, const double *, double *);
typedef int (*q_dq_theta_fn)(const double *, const double *, const double *, double *);
typedef int (*torque_fn)(const double *, const double *, const double *, const double *,
                         const double *, double *);

enum kind { REGRESSOR, MASS_MATRIX, CORIOLIS, GRAVITY, TORQUE };
static const char *const KINDS[] = {"regressor", "mass_matrix", "coriolis", "gravity", "torque"};

struct func {
    enum kind kind;
    void *fn;
    size_t out_size;
};

static int g_nv, g_np;
static double *g_in[SETS][4]; /* [set][q, dq, v, a] */
static double *g_theta, *g_out;
static struct func g_funcs[MAX_FUNCS];

static void die(const char *msg, const char *arg)
{
    bench_die("library_bench", msg, arg);
}

static double *alloc(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    if (!p) die("out of memory", NULL);
    return p;
}

static void call(int which, long i)
{
    const struct func *f = &g_funcs[which];
    double *const *in = g_in[i & (SETS - 1)];
    int status = 0;
    switch (f->kind) {
    case REGRESSOR: status = ((regressor_fn)f->fn)(in[0], in[1], in[2], in[3], g_out); break;
    case MASS_MATRIX: status = ((q_theta_fn)f->fn)(in[0], g_theta, g_out); break;
    case GRAVITY: status = ((q_theta_fn)f->fn)(in[0], g_theta, g_out); break;
    case CORIOLIS: status = ((q_dq_theta_fn)f->fn)(in[0], in[1], g_theta, g_out); break;
    case TORQUE: status = ((torque_fn)f->fn)(in[0], in[1], in[2], in[3], g_theta, g_out); break;
    }
    if (status != 0) die("an entry point returned non-zero: ", KINDS[f->kind]);
    bench_acc += g_out[f->out_size - 1];
}

/* Parse FUNCS and resolve NAME_<func> in the library. */
static int resolve(void *lib, const char *name, char *list, struct func *funcs)
{
    int n = 0;
    for (char *tok = strtok(list, ","); tok; tok = strtok(NULL, ",")) {
        int k = 0;
        while (k < MAX_FUNCS && strcmp(tok, KINDS[k]) != 0) ++k;
        if (k == MAX_FUNCS) die("unknown function: ", tok);
        if (n == MAX_FUNCS) die("too many functions", NULL);
        char symbol[256];
        snprintf(symbol, sizeof symbol, "%s_%s", name, tok);
        void *fn = dlsym(lib, symbol);
        if (!fn) die("symbol not in the library: ", symbol);
        const size_t nv = (size_t)g_nv, np = (size_t)g_np;
        const size_t out = k == REGRESSOR ? nv * np
                           : (k == MASS_MATRIX || k == CORIOLIS) ? nv * nv : nv;
        funcs[n++] = (struct func){(enum kind)k, fn, out};
    }
    if (n == 0) die("no function to time", NULL);
    return n;
}

int main(int argc, char **argv)
{
    if (argc < 6) die("usage: library_bench LIB NAME NV NP FUNCS [options]", NULL);
    struct bench_options o;
    bench_parse(argc, argv, 6, "library_bench", &o);
    g_nv = atoi(argv[3]);
    g_np = atoi(argv[4]);
    if (g_nv < 1 || g_np < 1) die("NV and NP must be >= 1", NULL);

    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("cannot open the library: ", dlerror());
    const int n = resolve(lib, argv[2], argv[5], g_funcs);
    const char *names[MAX_FUNCS];
    for (int w = 0; w < n; ++w) names[w] = KINDS[g_funcs[w].kind];

    bench_seed(o.seed);
    for (int s = 0; s < SETS; ++s)
        for (int k = 0; k < 4; ++k) {
            g_in[s][k] = alloc((size_t)g_nv);
            for (int j = 0; j < g_nv; ++j)
                g_in[s][k][j] = k == 0 ? bench_uniform(-PI, PI) : bench_uniform(-1.0, 1.0);
        }
    g_theta = alloc((size_t)g_np);
    for (int j = 0; j < g_np; ++j) g_theta[j] = bench_uniform(0.1, 1.0);
    g_out = alloc((size_t)g_nv * (size_t)(g_np > g_nv ? g_np : g_nv));
    for (int w = 0; w < n; ++w) call(w, 0); /* the same start-up in every mode */

    if (o.fixed) {
        const int w = bench_find(o.fixed, n, names);
        if (w < 0) die("--fixed takes one of FUNCS, not ", o.fixed);
        bench_fixed(call, w, o.fixed_calls);
        printf("{\"mode\": \"fixed\", \"function\": \"%s\", \"calls\": %ld}\n", o.fixed,
               o.fixed_calls);
        return 0;
    }
    printf("{\"tool\": \"armdyn\", \"nv\": %d, \"n_params\": %d, \"mode\": \"timing\", "
           "\"blocks\": %d, \"block_ms\": %.3f", g_nv, g_np, o.blocks, o.block_ms);
    bench_timing(call, n, names, &o, "library_bench");
    printf(", \"checksum\": %.17g}\n", bench_acc);
    return 0;
}
