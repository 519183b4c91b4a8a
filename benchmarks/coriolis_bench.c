/*
 * Times a generated NAME_coriolis against NAME_mass_matrix in one run (benchmarks/bench_coriolis.py
 * builds it):
 *
 *     gcc -O3 -DNDEBUG -DCORIOLIS=NAME_coriolis -DMASS_MATRIX=NAME_mass_matrix -DNQ=n -DNP=p \
 *         -include DIR/NAME/NAME.h coriolis_bench.c NAME.o -lm
 *
 * NAME.c is compiled separately, so neither call is inlined into the loop. Usage:
 *
 *   coriolis_bench [--blocks B] [--block-ms T] [--seed S]
 *       Timing: the two functions in alternating blocks of about T ms (default 20), B blocks
 *       each (default 21); one JSON line with the median, min and max ns per call of each.
 *   coriolis_bench --fixed coriolis|mass_matrix N [--seed S]
 *       For callgrind: the same start-up, then exactly N calls of one function.
 *
 * Inputs: 16 seeded xorshift64* sets, q uniform in [-pi, pi], dq in [-1, 1], theta in [0.1, 1]
 * (straight-line code: the values do not change the work); call i uses set i % 16 and one
 * coefficient of each result goes into a volatile sink.
 */
#define _POSIX_C_SOURCE 199309L

#include "bench_blocks.h"

#if !defined(CORIOLIS) || !defined(MASS_MATRIX) || !defined(NQ) || !defined(NP)
#error "compile with -DCORIOLIS=... -DMASS_MATRIX=... -DNQ=n -DNP=p -include NAME.h"
#endif

#define SETS 16
#define PI 3.14159265358979323846

static const char *const NAMES[] = {"coriolis", "mass_matrix"};
static double g_q[SETS][NQ], g_dq[SETS][NQ], g_theta[NP], g_out[NQ * NQ];

static void call(int which, long i)
{
    const int s = (int)(i & (SETS - 1));
    const int status = which ? MASS_MATRIX(g_q[s], g_theta, g_out)
                             : CORIOLIS(g_q[s], g_dq[s], g_theta, g_out);
    bench_acc += g_out[NQ * NQ - 1] + (double)status;
}

int main(int argc, char **argv)
{
    struct bench_options o;
    bench_parse(argc, argv, 1, "coriolis_bench", &o);
    const int fixed = o.fixed ? bench_find(o.fixed, 2, NAMES) : -1;
    if (o.fixed && fixed < 0)
        bench_die("coriolis_bench", "--fixed takes coriolis or mass_matrix", NULL);
    bench_seed(o.seed);
    for (int s = 0; s < SETS; ++s)
        for (int j = 0; j < NQ; ++j) {
            g_q[s][j] = bench_uniform(-PI, PI);
            g_dq[s][j] = bench_uniform(-1.0, 1.0);
        }
    for (int j = 0; j < NP; ++j) g_theta[j] = bench_uniform(0.1, 1.0);

    if (fixed >= 0) {
        bench_fixed(call, fixed, o.fixed_calls);
        printf("{\"mode\": \"fixed\", \"calls\": %ld}\n", o.fixed_calls);
        return 0;
    }
    printf("{\"nq\": %d, \"np\": %d", NQ, NP);
    bench_timing(call, 2, NAMES, &o, "coriolis_bench");
    printf(", \"checksum\": %.17g}\n", bench_acc);
    return 0;
}
