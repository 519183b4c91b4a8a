/*
 * The timing layer of every benchmark driver (library_bench.c, pinocchio_bench.cpp), header-only
 * C99 that also compiles as C++:
 *
 * - the options every driver takes: --blocks B (default 101), --block-ms T (default 5),
 *   --seed S (default 42), --fixed LABEL N (bench_option);
 * - inputs from a seeded xorshift64* generator (bench_seed, bench_uniform);
 * - a volatile sink fed with one coefficient of each result (bench_acc), so that no call is
 *   optimized away;
 * - bench_run: every kernel called once (the same start-up in both modes), then either
 *   - timing: each kernel calibrated to blocks of about T ms, one warm-up round, then B rounds
 *     of one block of every kernel in turn (alternating: a load spike or a frequency change
 *     hits every kernel alike); per kernel the ns per call of each block (block time / calls)
 *     in time order, their median, min and max, as JSON;
 *   - fixed (for callgrind): exactly N calls of one kernel, no clock read.
 *
 * A driver defines its kernels as one function `void call(int which, long i)` (call i uses
 * input set i % BENCH_SETS and adds one output coefficient to bench_acc), prints the start of
 * its JSON line (`{"driver": "NAME", ...` without the closing brace) and calls bench_run, which
 * prints the rest:
 *
 *   , "mode": "timing", "blocks": B, "block_ms": T, "seed": S, "kernels": {"LABEL":
 *     {"calls_per_block": c, "ns_per_call": median, "ns_per_call_min": min,
 *      "ns_per_call_max": max, "block_ns": [one per block]}, ...}, "checksum": x}
 *   , "mode": "fixed", "kernel": "LABEL", "calls": N, "checksum": x}
 */
#ifndef ARMDYN_BENCH_TIMING_H
#define ARMDYN_BENCH_TIMING_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BENCH_SETS 16 /* input sets, a power of two: call i uses set i & (BENCH_SETS - 1) */

typedef void (*bench_call_fn)(int which, long i);

struct bench_options {
    int blocks;          /* timing rounds: blocks per kernel */
    double block_ms;     /* target length of one block, ms */
    unsigned long seed;  /* of the inputs */
    const char *fixed;   /* --fixed: the kernel's label, or NULL for timing */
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

static inline void *bench_alloc(size_t bytes, const char *prog)
{
    void *p = calloc(bytes ? bytes : 1, 1);
    if (!p) bench_die(prog, "out of memory", NULL);
    return p;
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

static inline void bench_options_init(struct bench_options *o)
{
    o->blocks = 101;
    o->block_ms = 5.0;
    o->seed = 42;
    o->fixed = NULL;
    o->fixed_calls = 0;
}

/* Consumes argv[*i] (and its values) when it is a timing option: returns 1 and leaves *i on
 * the option's last value; returns 0 for anything else. A bad value ends the program. */
static inline int bench_option(int argc, char **argv, int *i, struct bench_options *o,
                               const char *prog)
{
    const char *arg = argv[*i];
    const int values = strcmp(arg, "--fixed") == 0 ? 2
                       : (strcmp(arg, "--blocks") == 0 || strcmp(arg, "--block-ms") == 0
                          || strcmp(arg, "--seed") == 0) ? 1 : 0;
    if (!values) return 0;
    if (*i + values >= argc) bench_die(prog, "missing value after ", arg);
    const char *v = argv[*i + 1];
    if (values == 2) {
        o->fixed = v;
        o->fixed_calls = atol(argv[*i + 2]);
        if (o->fixed_calls < 0) bench_die(prog, "--fixed takes a call count >= 0", NULL);
    } else if (strcmp(arg, "--blocks") == 0) {
        o->blocks = atoi(v);
    } else if (strcmp(arg, "--block-ms") == 0) {
        o->block_ms = atof(v);
    } else {
        o->seed = strtoul(v, NULL, 10);
    }
    if (o->blocks < 1 || !(o->block_ms > 0.0))
        bench_die(prog, "--blocks must be >= 1 and --block-ms > 0", NULL);
    *i += values;
    return 1;
}

/* A JSON string (quotes, backslashes and control characters escaped). */
static inline void bench_print_string(const char *s)
{
    putchar('"');
    for (; *s; ++s) {
        const unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') printf("\\%c", c);
        else if (c < 0x20) printf("\\u%04x", c);
        else putchar(c);
    }
    putchar('"');
}

/* The index of `name` in names[0..n), or -1. */
static inline int bench_find(const char *name, int n, const char *const *names)
{
    for (int k = 0; k < n; ++k)
        if (strcmp(name, names[k]) == 0) return k;
    return -1;
}

/* Calls of kernel `which` that take about `ms` ms. */
static inline long bench_calibrate(bench_call_fn call, int which, double ms)
{
    long c = 1;
    while (bench_block(call, which, c) * (double)c < ms * 1e6 / 8.0 && c < (1L << 40)) c *= 2;
    const long calls = (long)(ms * 1e6 / bench_block(call, which, c));
    return calls < 1 ? 1 : calls;
}

/* Runs kernels 0..n-1 as the options say (see the top of this file) and prints the rest of
 * the JSON line, closing brace and newline included. */
static inline void bench_run(bench_call_fn call, int n, const char *const *names,
                             const struct bench_options *o, const char *prog)
{
    if (n < 1) bench_die(prog, "no kernel to run", NULL);
    for (int w = 0; w < n; ++w) call(w, 0); /* the same start-up in every mode */
    if (o->fixed) {
        const int w = bench_find(o->fixed, n, names);
        if (w < 0) bench_die(prog, "--fixed takes the label of a kernel, not ", o->fixed);
        for (long i = 0; i < o->fixed_calls; ++i) call(w, i);
        bench_sink = bench_acc;
        printf(", \"mode\": \"fixed\", \"kernel\": ");
        bench_print_string(o->fixed);
        printf(", \"calls\": %ld, \"checksum\": %.17g}\n", o->fixed_calls, bench_acc);
        return;
    }
    const int b_n = o->blocks;
    long *calls = (long *)bench_alloc((size_t)n * sizeof *calls, prog); /* casts: for C++ */
    double *t = (double *)bench_alloc((size_t)n * (size_t)b_n * sizeof *t, prog);
    double *sorted = (double *)bench_alloc((size_t)b_n * sizeof *sorted, prog);
    for (int w = 0; w < n; ++w) calls[w] = bench_calibrate(call, w, o->block_ms);
    for (int w = 0; w < n; ++w) bench_block(call, w, calls[w]); /* warm-up round */
    for (int b = 0; b < b_n; ++b)
        for (int w = 0; w < n; ++w) t[w * b_n + b] = bench_block(call, w, calls[w]);
    printf(", \"mode\": \"timing\", \"blocks\": %d, \"block_ms\": %.3f, \"seed\": %lu, "
           "\"kernels\": {", b_n, o->block_ms, o->seed);
    for (int w = 0; w < n; ++w) {
        const double *s = t + w * b_n;
        memcpy(sorted, s, (size_t)b_n * sizeof *sorted);
        qsort(sorted, (size_t)b_n, sizeof *sorted, bench_cmp);
        printf("%s", w ? ", " : "");
        bench_print_string(names[w]);
        printf(": {\"calls_per_block\": %ld, \"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
               "\"ns_per_call_max\": %.3f, \"block_ns\": [", calls[w], sorted[b_n / 2],
               sorted[0], sorted[b_n - 1]);
        for (int b = 0; b < b_n; ++b) printf("%s%.3f", b ? ", " : "", s[b]);
        printf("]}");
    }
    printf("}, \"checksum\": %.17g}\n", bench_acc);
    free(calls);
    free(t);
    free(sorted);
}

#endif /* ARMDYN_BENCH_TIMING_H */
