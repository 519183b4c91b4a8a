/*
 * Times kernels of shared libraries, e.g. the entry points of the very library that
 * armdyn.derive.load() opens (benchmarks/harness.py passes the path that
 * armdyn.derive.loader.compile_library returns), without Pinocchio; pinocchio_bench.cpp is the
 * same driver with Pinocchio's algorithms among the kernels. benchmarks/build.py compiles it
 * through armdyn's compile cache:
 *
 *     cc -O3 -DNDEBUG library_bench.c -ldl -lm
 *
 * Usage (options of bench_kernels.h and bench_timing.h, which also say what is printed):
 *
 *   library_bench --nv N --np P [--nq Q] [--theta X,...] --library LIB
 *       --kernel LABEL SYMBOL INPUTS OUTPUTS [--kernel ...] [--library LIB2 --kernel ...]
 *       [--blocks B] [--block-ms T] [--seed S] [--fixed LABEL N]
 *
 * e.g. `library_bench --nv 3 --np 30 --library libarm3.so
 *       --kernel armdyn_torque arm3_torque q,dq,v,a,theta 3`: one JSON line.
 */
#define _POSIX_C_SOURCE 200809L

#include "bench_kernels.h"

#define PROG "library_bench"

static struct bench_plan g_plan;

static void call(int which, long i)
{
    bench_plan_call(&g_plan, which, i, PROG);
}

int main(int argc, char **argv)
{
    struct bench_options o;
    bench_options_init(&o);
    for (int i = 1; i < argc; ++i)
        if (!bench_option(argc, argv, &i, &o, PROG)
            && !bench_plan_option(argc, argv, &i, &g_plan, PROG))
            bench_die(PROG, "unknown option: ", argv[i]);
    bench_plan_states(&g_plan, o.seed, 0, PROG);
    printf("{\"driver\": \"library_bench\", \"sizes\": {\"nq\": %d, \"nv\": %d, \"np\": %d}",
           g_plan.nq, g_plan.nv, g_plan.np);
    bench_run(call, g_plan.n, g_plan.names, &o, PROG);
    return 0;
}
