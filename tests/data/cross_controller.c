/* Replays a recorded trajectory through a generated controller's step and prints every tau's
 * bits, so that two builds (x86-64 and armhf under qemu-arm) can be compared exactly.
 *
 * Build (PRE is the controller's prefix, e.g. ur5_spong_fuzzy; UPPER the same upper-case):
 *   cc -std=c99 -include DIR/PRE.h -DARMDYN_NAME=PRE -DARMDYN_NQ=UPPER_N -DARMDYN_NP=UPPER_P \
 *      -DARMDYN_NSTATE=UPPER_NSTATE cross_controller.c DIR/PRE.c DIR/PRE_defaults.c -lm
 * Run: ./a.out TRAJECTORY
 *
 * The controller is initialized with PRE_default_params (exit 3 if init fails) and stepped
 * once per record, its state carried from step to step. TRAJECTORY is a file of
 * little-endian IEEE doubles, one record per step: q, dq, q_d, dq_d, ddq_d (NQ each).
 * For each record one line "STATUS BITS..." with tau's NQ doubles as 16 hex digits of their
 * IEEE bits (exact, independent of printf's float formatting); then "state BITS..." (the
 * NSTATE doubles of the state after the last step) and "steps N". Exit 0, or 2 for an
 * unreadable file or a partial record.
 */
#include <stdio.h>
#include <string.h>

#include "armdyn_fn.h"

#ifndef ARMDYN_NSTATE
#error "define ARMDYN_NSTATE (the controller's PRE_NSTATE)"
#endif

enum { NQ = ARMDYN_NQ, NSTATE = ARMDYN_NSTATE, RECORD = 5 * ARMDYN_NQ };

static FN(_ctx) ctx;
static FN(_params) params;
static double in[RECORD], tau[NQ];

static void emit(const double *x, size_t n)
{
  size_t i;
  for (i = 0; i < n; ++i) {
    unsigned long long bits;
    memcpy(&bits, &x[i], sizeof bits);
    printf(" %016llx", bits);
  }
}

int main(int argc, char **argv)
{
  FILE *f;
  long steps = 0, bad = -1;
  size_t got;
  int status;
  if (argc != 2 || (f = fopen(argv[1], "rb")) == NULL) {
    fprintf(stderr, "usage: %s TRAJECTORY (a readable file)\n", argv[0]);
    return 2;
  }
  FN(_default_params)(&params);
  status = FN(_init)(&ctx, &params, &bad);
  if (status != 0) {
    fprintf(stderr, "init: status %d, first bad parameter %ld\n", status, bad);
    fclose(f);
    return 3;
  }
  while ((got = fread(in, sizeof in[0], RECORD, f)) == (size_t)RECORD) {
    const double *q = in, *dq = in + NQ, *q_d = in + 2 * NQ, *dq_d = in + 3 * NQ;
    status = FN(_step)(&ctx, q, dq, q_d, dq_d, in + 4 * NQ, tau);
    printf("%d", status);
    emit(tau, NQ);
    putchar('\n');
    ++steps;
  }
  fclose(f);
  if (got != 0) {
    fprintf(stderr, "partial record: %lu of %d doubles\n", (unsigned long)got, RECORD);
    return 2;
  }
  printf("state");
  emit(ctx.x, NSTATE);
  printf("\nsteps %ld\n", steps);
  return 0;
}
