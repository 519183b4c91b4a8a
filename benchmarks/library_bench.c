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
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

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

static volatile double g_sink;
static double g_acc;
static int g_nv, g_np;
static double *g_in[SETS][4]; /* [set][q, dq, v, a] */
static double *g_theta, *g_out;
static uint64_t g_rng;

static void die(const char *msg, const char *arg)
{
    fprintf(stderr, "library_bench: %s%s\n", msg, arg ? arg : "");
    exit(2);
}

static double uniform(double lo, double hi)
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    return lo + (hi - lo) * ((double)((g_rng * UINT64_C(2685821657736338717)) >> 11)
                             * (1.0 / 9007199254740992.0));
}

static double *alloc(size_t n)
{
    double *p = calloc(n ? n : 1, sizeof *p);
    if (!p) die("out of memory", NULL);
    return p;
}

static void call(const struct func *f, long i)
{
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
    g_acc += g_out[f->out_size - 1];
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double block(const struct func *f, long calls)
{
    const double t0 = now_ns();
    for (long i = 0; i < calls; ++i) call(f, i);
    g_sink = g_acc;
    return (now_ns() - t0) / (double)calls;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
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
    int blocks = 21;
    double block_ms = 20.0;
    unsigned long seed = 42;
    const char *fixed = NULL;
    long fixed_calls = 0;
    for (int i = 6; i < argc; ++i) {
        if (strcmp(argv[i], "--fixed") == 0 && i + 2 < argc) {
            fixed = argv[i + 1];
            fixed_calls = atol(argv[i + 2]);
            i += 2;
        } else if (i + 1 >= argc) {
            die("missing value or unknown option: ", argv[i]);
        } else if (strcmp(argv[i], "--blocks") == 0) {
            blocks = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--block-ms") == 0) {
            block_ms = atof(argv[++i]);
        } else if (strcmp(argv[i], "--seed") == 0) {
            seed = strtoul(argv[++i], NULL, 10);
        } else {
            die("unknown option: ", argv[i]);
        }
    }
    g_nv = atoi(argv[3]);
    g_np = atoi(argv[4]);
    if (g_nv < 1 || g_np < 1) die("NV and NP must be >= 1", NULL);
    if (blocks < 1 || block_ms <= 0.0) die("--blocks must be >= 1 and --block-ms > 0", NULL);

    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("cannot open the library: ", dlerror());
    struct func funcs[MAX_FUNCS];
    const int n = resolve(lib, argv[2], argv[5], funcs);

    g_rng = UINT64_C(0x9E3779B97F4A7C15) ^ (uint64_t)seed;
    if (g_rng == 0) g_rng = 1;
    for (int s = 0; s < SETS; ++s)
        for (int k = 0; k < 4; ++k) {
            g_in[s][k] = alloc((size_t)g_nv);
            for (int j = 0; j < g_nv; ++j)
                g_in[s][k][j] = k == 0 ? uniform(-PI, PI) : uniform(-1.0, 1.0);
        }
    g_theta = alloc((size_t)g_np);
    for (int j = 0; j < g_np; ++j) g_theta[j] = uniform(0.1, 1.0);
    g_out = alloc((size_t)g_nv * (size_t)(g_np > g_nv ? g_np : g_nv));
    for (int w = 0; w < n; ++w) call(&funcs[w], 0); /* the same start-up in every mode */

    if (fixed) {
        int w = 0;
        while (w < n && strcmp(KINDS[funcs[w].kind], fixed) != 0) ++w;
        if (w == n) die("--fixed takes one of FUNCS, not ", fixed);
        for (long i = 0; i < fixed_calls; ++i) call(&funcs[w], i);
        g_sink = g_acc;
        printf("{\"mode\": \"fixed\", \"function\": \"%s\", \"calls\": %ld}\n", fixed,
               fixed_calls);
        return 0;
    }
    long calls[MAX_FUNCS];
    for (int w = 0; w < n; ++w) { /* calibrate: a block of about block_ms */
        long c = 1;
        while (block(&funcs[w], c) * (double)c < block_ms * 1e6 / 8.0 && c < (1L << 40)) c *= 2;
        calls[w] = (long)(block_ms * 1e6 / block(&funcs[w], c));
        if (calls[w] < 1) calls[w] = 1;
    }
    double *t = alloc((size_t)n * (size_t)blocks);
    for (int b = 0; b < blocks; ++b)
        for (int w = 0; w < n; ++w) t[w * blocks + b] = block(&funcs[w], calls[w]);
    printf("{\"tool\": \"armdyn\", \"nv\": %d, \"n_params\": %d, \"mode\": \"timing\", "
           "\"blocks\": %d, \"block_ms\": %.3f", g_nv, g_np, blocks, block_ms);
    for (int w = 0; w < n; ++w) {
        double *s = t + w * blocks;
        qsort(s, (size_t)blocks, sizeof *s, cmp);
        printf(", \"%s\": {\"calls_per_block\": %ld, \"ns_per_call\": %.3f, "
               "\"ns_per_call_min\": %.3f, \"ns_per_call_max\": %.3f}",
               KINDS[funcs[w].kind], calls[w], s[blocks / 2], s[0], s[blocks - 1]);
    }
    printf(", \"checksum\": %.17g}\n", g_acc);
    return 0;
}
