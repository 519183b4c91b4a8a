/* Replays a recorded trajectory through armdyn's generated C and prints every output's bits,
 * so that two builds (x86-64 and armhf under qemu-arm) can be compared exactly.
 *
 * Build (PREFIX is the generated NAME, e.g. ur5):
 *   cc -std=c99 -include DIR/PREFIX.h -DARMDYN_NAME=PREFIX -DARMDYN_NQ=PREFIX_NQ \
 *      -DARMDYN_NP=PREFIX_NP cross_driver.c DIR/PREFIX.c -lm
 * Run: ./a.out TRAJECTORY
 *
 * TRAJECTORY is a file of little-endian IEEE doubles, one record per sample:
 *   q, dq, v, a, r, tau (NQ each), theta (NP).
 * For each record, one line per entry point, in this order:
 *   regressor, torque, mass_matrix, coriolis, gravity, regressor_transpose, forward_dynamics
 * each as "ENTRY STATUS BITS..." with every output double as 16 hex digits of its IEEE bits
 * (exact, independent of printf's float formatting). The calls: regressor(q, dq, v, a),
 * torque(q, dq, v, a, theta), mass_matrix(q, theta), coriolis(q, dq, theta),
 * gravity(q, theta), regressor_transpose(q, dq, v, a, r), forward_dynamics(q, dq, tau, theta).
 * Last line "records N". Exit 0, or 2 for an unreadable file or a partial record.
 */
#include <stdio.h>
#include <string.h>

#include "armdyn_fn.h"

enum { NQ = ARMDYN_NQ, NP = ARMDYN_NP, RECORD = 6 * ARMDYN_NQ + ARMDYN_NP };

static double in[RECORD];
static double Y[NQ * NP], M[NQ * NQ], C[NQ * NQ], G[NQ], tau_out[NQ], Ytr[NP], ddq[NQ];

static void emit(const char *entry, int status, const double *x, size_t n)
{
  size_t i;
  printf("%s %d", entry, status);
  for (i = 0; i < n; ++i) {
    unsigned long long bits;
    memcpy(&bits, &x[i], sizeof bits);
    printf(" %016llx", bits);
  }
  putchar('\n');
}

int main(int argc, char **argv)
{
  FILE *f;
  long records = 0;
  size_t got;
  if (argc != 2 || (f = fopen(argv[1], "rb")) == NULL) {
    fprintf(stderr, "usage: %s TRAJECTORY (a readable file)\n", argv[0]);
    return 2;
  }
  while ((got = fread(in, sizeof in[0], RECORD, f)) == (size_t)RECORD) {
    const double *q = in, *dq = in + NQ, *v = in + 2 * NQ, *a = in + 3 * NQ;
    const double *r = in + 4 * NQ, *tau = in + 5 * NQ, *theta = in + 6 * NQ;
    emit("regressor", FN(_regressor)(q, dq, v, a, Y), Y, (size_t)NQ * NP);
    emit("torque", FN(_torque)(q, dq, v, a, theta, tau_out), tau_out, NQ);
    emit("mass_matrix", FN(_mass_matrix)(q, theta, M), M, (size_t)NQ * NQ);
    emit("coriolis", FN(_coriolis)(q, dq, theta, C), C, (size_t)NQ * NQ);
    emit("gravity", FN(_gravity)(q, theta, G), G, NQ);
    emit("regressor_transpose", FN(_regressor_transpose)(q, dq, v, a, r, Ytr), Ytr, NP);
    emit("forward_dynamics", FN(_forward_dynamics)(q, dq, tau, theta, ddq), ddq, NQ);
    ++records;
  }
  fclose(f);
  if (got != 0) {
    fprintf(stderr, "partial record: %lu of %d doubles\n", (unsigned long)got, RECORD);
    return 2;
  }
  printf("records %ld\n", records);
  return 0;
}
