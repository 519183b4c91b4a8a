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

#include "bench_blocks.h"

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

static double g_q[SETS][NQ], g_dq[SETS][NQ], g_x[SETS][NQ], g_y[SETS][NQ];
static double g_out[4][MAX_OUT];
static double *const g_outs[4] = {g_out[0], g_out[1], g_out[2], g_out[3]};

static void call(int which, long i)
{
    const int s = (int)(i & (SETS - 1));
    const struct kernel *k = &KERNELS[which];
    const int status = k->fn(g_q[s], g_dq[s], g_x[s], g_y[s], THETA, g_outs);
    bench_acc += g_out[k->n_out - 1][NQ - 1] + (double)status;
}

int main(int argc, char **argv)
{
    struct bench_options o;
    bench_parse(argc, argv, 1, "dynamics_bench", &o);
    const char **names = malloc((size_t)N_KERNELS * sizeof *names);
    if (!names) bench_die("dynamics_bench", "out of memory", NULL);
    for (int k = 0; k < N_KERNELS; ++k) names[k] = KERNELS[k].name;
    const int fixed = o.fixed ? bench_find(o.fixed, N_KERNELS, names) : -1;
    if (o.fixed && fixed < 0) bench_die("dynamics_bench", "--fixed takes a kernel's label", NULL);
    bench_seed(o.seed);
    for (int s = 0; s < SETS; ++s)
        for (int j = 0; j < NQ; ++j) {
            g_q[s][j] = bench_uniform(Q_LO[j], Q_HI[j]);
            g_dq[s][j] = bench_uniform(-1.0, 1.0);
            g_x[s][j] = bench_uniform(-1.0, 1.0);
            g_y[s][j] = bench_uniform(-1.0, 1.0);
        }

    if (fixed >= 0) {
        bench_fixed(call, fixed, o.fixed_calls);
        printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", o.fixed_calls);
        return 0;
    }
    printf("{\"nq\": %d, \"np\": %d", NQ, NP);
    bench_timing(call, N_KERNELS, names, &o, "dynamics_bench");
    printf(", \"checksum\": %.17g}\n", bench_acc);
    free(names);
    return 0;
}
