/*
 * Times one armdyn-generated C regressor
 *     int REGRESSOR(const double *q, const double *dq, const double *v, const double *a, double *Y)
 * (Y row-major NQ x NP). Generic over the generated function: benchmarks/harness.py compiles it as
 *
 *     gcc -O3 -DNDEBUG -DREGRESSOR=NAME_regressor -DNQ=n -DNP=p -include DIR/NAME/NAME.h \
 *         generated_regressor_bench.c NAME.o -lm
 *
 * with NAME.c compiled separately (so the call cannot be inlined into the loop, as with Pinocchio
 * whose algorithms live in a shared library). Usage:
 *
 *   bench [--blocks B] [--block-ms T] [--seed S]
 *       Timing mode: N calls per block so that a block takes about T ms (default 20), B blocks
 *       (default 21); prints one JSON line with the median, min and max ns per call.
 *
 *   bench --fixed N [--seed S]
 *       Fixed mode (for callgrind): the same start-up, then exactly N calls, no timing.
 *
 * Inputs: INPUT_SETS random (q, dq, v, a) sets from a seeded xorshift64* generator, q uniform in
 * [-pi, pi], dq, v, a uniform in [-1, 1]; call i uses set i % INPUT_SETS, so nothing can be hoisted
 * out of the loop, and one coefficient of Y per call is summed into a volatile sink.
 */
#define _POSIX_C_SOURCE 199309L

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if !defined(REGRESSOR) || !defined(NQ) || !defined(NP)
#error "compile with -DREGRESSOR=<name>_regressor -DNQ=<n> -DNP=<p> -include <name>.h"
#endif

#define STR_(x) #x
#define STR(x) STR_(x)

#define INPUT_SETS 16 /* power of two */
#define PI 3.14159265358979323846

static volatile double g_sink;
static double g_acc;
static double g_in[INPUT_SETS][4][NQ]; /* [set][q, dq, v, a][joint] */
static double g_Y[(size_t)NQ * (size_t)NP];
static int g_first_status;

static uint64_t g_rng;

static double uniform(double lo, double hi)
{
    /* xorshift64*: deterministic across platforms, unlike rand() */
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    const uint64_t r = g_rng * UINT64_C(2685821657736338717);
    return lo + (hi - lo) * ((double)(r >> 11) * (1.0 / 9007199254740992.0));
}

static void make_inputs(unsigned long seed)
{
    g_rng = UINT64_C(0x9E3779B97F4A7C15) ^ (uint64_t)seed;
    if (g_rng == 0) g_rng = 1;
    for (int s = 0; s < INPUT_SETS; ++s) {
        for (int j = 0; j < NQ; ++j) g_in[s][0][j] = uniform(-PI, PI);
        for (int k = 1; k < 4; ++k)
            for (int j = 0; j < NQ; ++j) g_in[s][k][j] = uniform(-1.0, 1.0);
    }
}

static void call(long i)
{
    double(*in)[NQ] = g_in[i & (INPUT_SETS - 1)];
    const int status = REGRESSOR(in[0], in[1], in[2], in[3], g_Y);
    g_acc += g_Y[(size_t)NQ * (size_t)NP - 1] + (double)status;
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double block_ns_per_call(long calls)
{
    const double t0 = now_ns();
    for (long i = 0; i < calls; ++i) call(i);
    const double dt = now_ns() - t0;
    g_sink = g_acc;
    return dt / (double)calls;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void die(const char *msg, const char *arg)
{
    fprintf(stderr, "generated_regressor_bench: %s%s\n", msg, arg ? arg : "");
    exit(2);
}

int main(int argc, char **argv)
{
    int blocks = 21;
    double block_ms = 20.0;
    unsigned long seed = 42;
    long fixed_calls = -1; /* < 0: timing mode */

    for (int i = 1; i < argc; ++i) {
        if (i + 1 >= argc) die("missing value or unknown option: ", argv[i]);
        if (strcmp(argv[i], "--blocks") == 0) blocks = atoi(argv[++i]);
        else if (strcmp(argv[i], "--block-ms") == 0) block_ms = atof(argv[++i]);
        else if (strcmp(argv[i], "--seed") == 0) seed = strtoul(argv[++i], NULL, 10);
        else if (strcmp(argv[i], "--fixed") == 0) fixed_calls = atol(argv[++i]);
        else die("unknown option: ", argv[i]);
    }
    if (blocks < 1 || block_ms <= 0.0) die("--blocks must be >= 1 and --block-ms > 0", NULL);

    make_inputs(seed);
    g_first_status = REGRESSOR(g_in[0][0], g_in[0][1], g_in[0][2], g_in[0][3], g_Y);

    printf("{\"tool\": \"armdyn\", \"function\": \"%s\", \"nq\": %d, \"np\": %d, "
           "\"regressor_shape\": [%d, %d], \"seed\": %lu, \"first_status\": %d, ",
           STR(REGRESSOR), NQ, NP, NQ, NP, seed, g_first_status);

    if (fixed_calls >= 0) {
        for (long i = 0; i < fixed_calls; ++i) call(i);
        g_sink = g_acc;
        printf("\"mode\": \"fixed\", \"calls\": %ld, \"checksum\": %.17g}\n", fixed_calls, g_acc);
        return 0;
    }

    const double target_ns = block_ms * 1e6;
    long calls = 1;
    double per_call = block_ns_per_call(calls);
    while (per_call * (double)calls < target_ns / 8.0 && calls < (1L << 40)) {
        calls *= 2;
        per_call = block_ns_per_call(calls);
    }
    calls = (long)(target_ns / per_call);
    if (calls < 1) calls = 1;
    block_ns_per_call(calls); /* warm-up block at the final size */

    double *samples = malloc((size_t)blocks * sizeof *samples);
    if (!samples) die("out of memory", NULL);
    for (int b = 0; b < blocks; ++b) samples[b] = block_ns_per_call(calls);
    qsort(samples, (size_t)blocks, sizeof *samples, cmp_double);

    printf("\"mode\": \"timing\", \"blocks\": %d, \"block_ms\": %.3f, \"regressor\": "
           "{\"calls_per_block\": %ld, \"ns_per_call\": %.3f, \"ns_per_call_min\": %.3f, "
           "\"ns_per_call_max\": %.3f}, \"checksum\": %.17g}\n",
           blocks, block_ms, calls, samples[blocks / 2], samples[0], samples[blocks - 1], g_acc);
    free(samples);
    return 0;
}
