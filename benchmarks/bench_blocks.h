/*
 * The timing machinery the benchmark drivers share (coriolis_bench.c, dynamics_bench.c,
 * library_bench.c, and the C++ pinocchio_coriolis.cpp, pinocchio_dynamics.cpp), header-only,
 * C99 that also compiles as C++:
 *
 * - inputs from a seeded xorshift64* generator (bench_seed, bench_uniform);
 * - a volatile sink fed with one coefficient of each result (bench_acc), so no call is
 *   optimized away;
 * - the options every driver takes: --blocks B (default 21), --block-ms T (default 20),
 *   --seed S (default 42), --fixed NAME N (bench_parse);
 * - timing: each kernel calibrated to blocks of about T ms, then B blocks of each in
 *   alternation (a load spike hits every kernel alike), and the median, min and max ns per
 *   call printed as JSON entries (bench_timing);
 * - the callgrind mode: exactly N calls of one kernel after the same start-up (bench_fixed).
 *
 * A driver defines its kernels as one function `void call(int which, long i)` (call i uses
 * input set i % SETS) and prints its own JSON prefix and the checksum bench_acc.
 */
#ifndef ARMDYN_BENCH_BLOCKS_H
#define ARMDYN_BENCH_BLOCKS_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void (*bench_call_fn)(int which, long i);

struct bench_options {
    int blocks;          /* timing blocks per kernel */
    double block_ms;     /* length of one block, ms */
    unsigned long seed;  /* of the inputs */
    const char *fixed;   /* --fixed: the kernel's name, or NULL for timing */
    long fixed_calls;    /* --fixed: the number of calls */
};

static volatile double bench_sink;
static double bench_acc;
static uint64_t bench_rng;

static inline void bench_die(const char *prog, const char *msg, const char *arg)
{
    fprintf(stderr, "%s: %s%s\n", prog, msg, arg ? arg : "");
    exit(2);
}

static inline void bench_seed(unsigned long seed)
{
    bench_rng = UINT64_C(0x9E3779B97F4A7C15) ^ (uint64_t)seed;
    if (bench_rng == 0) bench_rng = 1;
}

/* Uniform in [lo, hi) from xorshift64*. */
static inline double bench_uniform(double lo, double hi)
{
    bench_rng ^= bench_rng >> 12;
    bench_rng ^= bench_rng << 25;
    bench_rng ^= bench_rng >> 27;
    return lo + (hi - lo) * ((double)((bench_rng * UINT64_C(2685821657736338717)) >> 11)
                             * (1.0 / 9007199254740992.0));
}

static inline double bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* ns per call of `calls` consecutive calls of kernel `which`. */
static inline double bench_block(bench_call_fn call, int which, long calls)
{
    const double t0 = bench_now_ns();
    for (long i = 0; i < calls; ++i) call(which, i);
    bench_sink = bench_acc;
    return (bench_now_ns() - t0) / (double)calls;
}

static inline int bench_cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The shared options in argv[first..argc); anything else ends the program (exit 2). */
static inline void bench_parse(int argc, char **argv, int first, const char *prog,
                               struct bench_options *o)
{
    o->blocks = 21;
    o->block_ms = 20.0;
    o->seed = 42;
    o->fixed = NULL;
    o->fixed_calls = 0;
    for (int i = first; i < argc; ++i) {
        if (strcmp(argv[i], "--fixed") == 0 && i + 2 < argc) {
            o->fixed = argv[i + 1];
            o->fixed_calls = atol(argv[i + 2]);
            i += 2;
        } else if (i + 1 >= argc) {
            bench_die(prog, "missing value or unknown option: ", argv[i]);
        } else if (strcmp(argv[i], "--blocks") == 0) {
            o->blocks = atoi(argv[++i]);
        } else if (strcmp(argv[i], "--block-ms") == 0) {
            o->block_ms = atof(argv[++i]);
        } else if (strcmp(argv[i], "--seed") == 0) {
            o->seed = strtoul(argv[++i], NULL, 10);
        } else {
            bench_die(prog, "unknown option: ", argv[i]);
        }
    }
    if (o->blocks < 1 || !(o->block_ms > 0.0))
        bench_die(prog, "--blocks must be >= 1 and --block-ms > 0", NULL);
}

/* The index of `name` in names[0..n), or -1. */
static inline int bench_find(const char *name, int n, const char *const *names)
{
    for (int k = 0; k < n; ++k)
        if (strcmp(name, names[k]) == 0) return k;
    return -1;
}

/* Exactly `calls` calls of kernel `which` (for callgrind); the sink is fed as in timing. */
static inline void bench_fixed(bench_call_fn call, int which, long calls)
{
    for (long i = 0; i < calls; ++i) call(which, i);
    bench_sink = bench_acc;
}

/* Times kernels 0..n-1 and prints `, "NAME": {"calls_per_block": c, "ns_per_call": median,
 * "ns_per_call_min": min, "ns_per_call_max": max}` for each, in order. */
static inline void bench_timing(bench_call_fn call, int n, const char *const *names,
                                const struct bench_options *o, const char *prog)
{
    long *calls = (long *)malloc((size_t)n * sizeof *calls); /* casts: C++ includes it too */
    double *t = (double *)malloc((size_t)n * (size_t)o->blocks * sizeof *t);
    if (!calls || !t) bench_die(prog, "out of memory", NULL);
    for (int w = 0; w < n; ++w) { /* calibrate: a block of about block_ms */
        long c = 1;
        while (bench_block(call, w, c) * (double)c < o->block_ms * 1e6 / 8.0 && c < (1L << 40))
            c *= 2;
        calls[w] = (long)(o->block_ms * 1e6 / bench_block(call, w, c));
        if (calls[w] < 1) calls[w] = 1;
    }
    for (int b = 0; b < o->blocks; ++b)
        for (int w = 0; w < n; ++w) t[w * o->blocks + b] = bench_block(call, w, calls[w]);
    for (int w = 0; w < n; ++w) {
        double *s = t + w * o->blocks;
        qsort(s, (size_t)o->blocks, sizeof *s, bench_cmp);
        printf(", \"%s\": {\"calls_per_block\": %ld, \"ns_per_call\": %.3f, "
               "\"ns_per_call_min\": %.3f, \"ns_per_call_max\": %.3f}",
               names[w], calls[w], s[o->blocks / 2], s[0], s[o->blocks - 1]);
    }
    free(calls);
    free(t);
}

#endif /* ARMDYN_BENCH_BLOCKS_H */
