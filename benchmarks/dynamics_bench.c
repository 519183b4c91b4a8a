/*
 * Times generated dynamics kernels in one run (benchmarks/bench_dynamics.py builds it):
 *
 *     gcc -O3 -DNDEBUG -DNQ=n -DNP=p dynamics_bench.c kernels.o NAME.o -lm
 *
 * kernels.c (written by bench_dynamics.py) defines KERNELS, a table of wrappers of one
 * signature around the functions to time, THETA (the URDF's parameters) and Q_LO, Q_HI (the
 * joint range); it is compiled separately, so no kernel is inlined into the loop. Usage:
 *
 *   dynamics_bench [--blocks B] [--block-ms T] [--seed S]
 *       Timing: the kernels in alternating blocks of about T ms (default 20), B blocks each
 *       (default 21); one JSON line with the median, min and max ns per call of each.
 *   dynamics_bench --fixed LABEL N [--seed S]
 *       For callgrind: the same start-up, then exactly N calls of one kernel.
 *
 * Inputs: 16 seeded xorshift64* sets, q uniform in [Q_LO, Q_HI], dq, x (v or tau) and y (a)
 * in [-1, 1], theta the URDF's; call i uses set i % 16 and one coefficient of each output goes
 * into a volatile sink.
 */
#define _POSIX_C_SOURCE 199309L

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if !defined(NQ) || !defined(NP)
#error "compile with -DNQ=n -DNP=p"
#endif

#define SETS 16
#define MAX_OUT (NQ * NQ > NQ * NP ? NQ * NQ : NQ * NP)

typedef int (*kernel_fn)(const double *q, const double *dq, const double *x, const double *y,
                         const double *theta, double *const *out);
struct kernel {
    const char *name;
    kernel_fn fn;
    int n_out;
};
extern const struct kernel KERNELS[];
extern const int N_KERNELS;
extern const double THETA[NP], Q_LO[NQ], Q_HI[NQ];

static volatile double g_sink;
static double g_acc;
static double g_q[SETS][NQ], g_dq[SETS][NQ], g_x[SETS][NQ], g_y[SETS][NQ];
static double g_out[4][MAX_OUT];
static double *const g_outs[4] = {g_out[0], g_out[1], g_out[2], g_out[3]};
static uint64_t g_rng;

static double uniform(double lo, double hi)
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    return lo + (hi - lo) * ((double)((g_rng * UINT64_C(2685821657736338717)) >> 11)
                             * (1.0 / 9007199254740992.0));
}

static void call(int which, long i)
{
    const int s = (int)(i & (SETS - 1));
    const struct kernel *k = &KERNELS[which];
    const int status = k->fn(g_q[s], g_dq[s], g_x[s], g_y[s], THETA, g_outs);
    g_acc += g_out[k->n_out - 1][NQ - 1] + (double)status;
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double block(int which, long calls)
{
    const double t0 = now_ns();
    for (long i = 0; i < calls; ++i) call(which, i);
    g_sink = g_acc;
    return (now_ns() - t0) / (double)calls;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void die(const char *msg)
{
    fprintf(stderr, "dynamics_bench: %s\n", msg);
    exit(2);
}

int main(int argc, char **argv)
{
    int blocks = 21, fixed = -1;
    double block_ms = 20.0;
    unsigned long seed = 42;
    long fixed_calls = 0;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--fixed") == 0 && i + 2 < argc) {
            fixed = -2;
            for (int k = 0; k < N_KERNELS; ++k)
                if (strcmp(argv[i + 1], KERNELS[k].name) == 0) fixed = k;
            fixed_calls = atol(argv[i + 2]);
            i += 2;
        } else if (i + 1 >= argc) {
            die("missing value or unknown option");
        } else if (strcmp(argv[i], "--blocks") == 0) {
            blocks = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--block-ms") == 0) {
            block_ms = atof(argv[++i]);
        } else if (strcmp(argv[i], "--seed") == 0) {
            seed = strtoul(argv[++i], NULL, 10);
        } else {
            die("unknown option");
        }
    }
    if (fixed == -2) die("--fixed takes a kernel's label");
    if (blocks < 1 || block_ms <= 0.0) die("--blocks must be >= 1 and --block-ms > 0");
    g_rng = UINT64_C(0x9E3779B97F4A7C15) ^ (uint64_t)seed;
    for (int s = 0; s < SETS; ++s)
        for (int j = 0; j < NQ; ++j) {
            g_q[s][j] = uniform(Q_LO[j], Q_HI[j]);
            g_dq[s][j] = uniform(-1.0, 1.0);
            g_x[s][j] = uniform(-1.0, 1.0);
            g_y[s][j] = uniform(-1.0, 1.0);
        }

    if (fixed >= 0) {
        for (long i = 0; i < fixed_calls; ++i) call(fixed, i);
        g_sink = g_acc;
        printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", fixed_calls);
        return 0;
    }
    long *calls = malloc((size_t)N_KERNELS * sizeof *calls);
    double *t = malloc((size_t)N_KERNELS * (size_t)blocks * sizeof *t);
    if (!calls || !t) die("out of memory");
    for (int w = 0; w < N_KERNELS; ++w) { /* calibrate: a block of about block_ms */
        long c = 1;
        while (block(w, c) * (double)c < block_ms * 1e6 / 8.0 && c < (1L << 40)) c *= 2;
        calls[w] = (long)(block_ms * 1e6 / block(w, c));
        if (calls[w] < 1) calls[w] = 1;
    }
    for (int b = 0; b < blocks; ++b)
        for (int w = 0; w < N_KERNELS; ++w) t[w * blocks + b] = block(w, calls[w]);
    printf("{\"nq\": %d, \"np\": %d", NQ, NP);
    for (int w = 0; w < N_KERNELS; ++w) {
        double *s = t + w * blocks;
        qsort(s, (size_t)blocks, sizeof *s, cmp);
        printf(", \"%s\": {\"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
               "\"ns_per_call_max\": %.3f}", KERNELS[w].name, s[blocks / 2], s[0],
               s[blocks - 1]);
    }
    printf(", \"checksum\": %.17g}\n", g_acc);
    free(calls);
    free(t);
    return 0;
}
