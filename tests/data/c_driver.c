/* A generic driver of armdyn's generated C, for sanitizers and valgrind.
 *
 * Build (PREFIX is the generated NAME, e.g. arm3):
 *   cc -std=c99 -include DIR/PREFIX.h -DARMDYN_NAME=PREFIX -DARMDYN_NQ=PREFIX_NQ \
 *      -DARMDYN_NP=PREFIX_NP c_driver.c DIR/PREFIX.c -lm
 * Run: ./a.out [iterations [seed]]
 *
 * Every entry point is called on random inputs with outputs in exactly sized heap blocks
 * (so that any out-of-bounds access is caught), pre-filled with NaN (so that an entry the
 * code forgets to write is caught). Checks: return codes, finite outputs, M symmetric,
 * torque = Y theta = M a + C v + G, forward dynamics inverts the torque, and -1 for NULL
 * pointers. With -DARMDYN_DERIVATIVES (a folder derived with --derivatives) also the
 * derivative entry points: dtau_dv = C, dtau_da = M, ddq equal to forward dynamics and
 * ddq_dtau M = I. Exit 0 when all pass.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "armdyn_fn.h"

enum { NQ = ARMDYN_NQ, NP = ARMDYN_NP };

static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;

static double uniform(double lo, double hi)
{
  unsigned long long x = rng_state;
  x ^= x << 13;
  x ^= x >> 7;
  x ^= x << 17;
  rng_state = x;
  return lo + (hi - lo) * ((double)(x >> 11) / 9007199254740992.0);
}

static double *vec(size_t n)
{
  double *p = (double *)malloc(n * sizeof *p);
  if (p == NULL) {
    fprintf(stderr, "out of memory\n");
    exit(3);
  }
  return p;
}

static void fill(double *x, size_t n, double lo, double hi)
{
  size_t i;
  for (i = 0; i < n; ++i) x[i] = uniform(lo, hi);
}

static void poison(double *x, size_t n)
{
  size_t i;
  for (i = 0; i < n; ++i) x[i] = nan("");
}

static int all_finite(const double *x, size_t n)
{
  size_t i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(x[i])) return 0;
  }
  return 1;
}

/* Standard parameters of rigid bodies: mass, m c and the inertia about the body origin. */
static void physical(double *theta)
{
  size_t b;
  for (b = 0; b < (size_t)NQ; ++b) {
    double *p = theta + 10 * b, m = uniform(0.5, 2.0), c[3], d[3];
    int k;
    for (k = 0; k < 3; ++k) {
      c[k] = uniform(-0.1, 0.1);
      d[k] = uniform(0.05, 0.1); /* principal moments within a factor 2: a valid body */
    }
    p[0] = m;
    for (k = 0; k < 3; ++k) p[1 + k] = m * c[k];
    p[4] = d[0] + m * (c[1] * c[1] + c[2] * c[2]); /* Ixx */
    p[5] = -m * c[0] * c[1];                       /* Ixy */
    p[6] = d[1] + m * (c[0] * c[0] + c[2] * c[2]); /* Iyy */
    p[7] = -m * c[0] * c[2];                       /* Ixz */
    p[8] = -m * c[1] * c[2];                       /* Iyz */
    p[9] = d[2] + m * (c[0] * c[0] + c[1] * c[1]); /* Izz */
  }
}

static int fail(const char *what, long iteration)
{
  fprintf(stderr, "c_driver: %s (iteration %ld)\n", what, iteration);
  return 1;
}

int main(int argc, char **argv)
{
  long iterations = argc > 1 ? atol(argv[1]) : 200;
  long it;
  int status = 0;
  size_t i, j;
  double *q = vec(NQ), *dq = vec(NQ), *v = vec(NQ), *a = vec(NQ), *theta = vec(NP);
  double *Y = vec((size_t)NQ * NP), *M = vec((size_t)NQ * NQ), *C = vec((size_t)NQ * NQ);
  double *G = vec(NQ), *tau = vec(NQ), *ddq = vec(NQ), *back = vec(NQ);
#ifdef ARMDYN_DERIVATIVES
  double *D[4], *F[4];
  for (i = 0; i < 4; ++i) {
    D[i] = vec((size_t)NQ * NQ);
    F[i] = vec(i == 0 ? (size_t)NQ : (size_t)NQ * NQ);
  }
#endif

  if (argc > 2) rng_state ^= strtoull(argv[2], NULL, 10) * 0xBF58476D1CE4E5B9ULL;
  fill(q, NQ, -3.2, 3.2);
  fill(dq, NQ, -3.0, 3.0);
  fill(v, NQ, -3.0, 3.0);
  fill(a, NQ, -3.0, 3.0);
  fill(theta, NP, -1.0, 1.0);
  if (FN(_regressor)(NULL, dq, v, a, Y) != -1 || FN(_regressor)(q, dq, v, a, NULL) != -1 ||
      FN(_mass_matrix)(q, NULL, M) != -1 || FN(_coriolis)(q, dq, theta, NULL) != -1 ||
      FN(_gravity)(NULL, theta, G) != -1 || FN(_torque)(q, dq, v, NULL, theta, tau) != -1 ||
      FN(_forward_dynamics)(q, dq, NULL, theta, ddq) != -1) {
    status = fail("a NULL pointer is not answered with -1", -1);
  }

  for (it = 0; it < iterations && status == 0; ++it) {
    double scale = 1.0, tol;
    fill(q, NQ, -3.2, 3.2);
    fill(dq, NQ, -3.0, 3.0);
    fill(v, NQ, -3.0, 3.0);
    fill(a, NQ, -3.0, 3.0);
    fill(theta, NP, -1.0, 1.0);
    poison(Y, (size_t)NQ * NP);
    poison(M, (size_t)NQ * NQ);
    poison(C, (size_t)NQ * NQ);
    poison(G, NQ);
    poison(tau, NQ);
    if (FN(_regressor)(q, dq, v, a, Y) != 0 || FN(_mass_matrix)(q, theta, M) != 0 ||
        FN(_coriolis)(q, dq, theta, C) != 0 || FN(_gravity)(q, theta, G) != 0 ||
        FN(_torque)(q, dq, v, a, theta, tau) != 0) {
      status = fail("an entry point did not return 0", it);
      break;
    }
    if (!all_finite(Y, (size_t)NQ * NP) || !all_finite(M, (size_t)NQ * NQ) ||
        !all_finite(C, (size_t)NQ * NQ) || !all_finite(G, NQ) || !all_finite(tau, NQ)) {
      status = fail("an output is not finite or was not written", it);
      break;
    }
    for (i = 0; i < (size_t)NQ; ++i) scale = fmax(scale, fabs(tau[i]));
    tol = 1e-9 * scale;
    for (i = 0; i < (size_t)NQ && status == 0; ++i) {
      double y_theta = 0.0, mcg = G[i];
      for (j = 0; j < (size_t)NP; ++j) y_theta += Y[i * NP + j] * theta[j];
      for (j = 0; j < (size_t)NQ; ++j) {
        mcg += M[i * NQ + j] * a[j] + C[i * NQ + j] * v[j];
        if (fabs(M[i * NQ + j] - M[j * NQ + i]) > tol) status = fail("M is not symmetric", it);
      }
      if (fabs(y_theta - tau[i]) > tol) status = fail("Y theta differs from torque", it);
      if (fabs(mcg - tau[i]) > tol) status = fail("M a + C v + G differs from torque", it);
    }
    if (status == 0 && NP == 10 * NQ) { /* physical inertias: M positive definite, FD inverts torque */
      physical(theta);
      poison(ddq, NQ);
      if (FN(_forward_dynamics)(q, dq, tau, theta, ddq) != 0 ||
          FN(_torque)(q, dq, dq, ddq, theta, back) != 0) {
        status = fail("forward_dynamics did not return 0", it);
        break;
      }
      if (!all_finite(ddq, NQ)) {
        status = fail("forward_dynamics output is not finite or was not written", it);
        break;
      }
      for (i = 0; i < (size_t)NQ; ++i) {
        if (fabs(back[i] - tau[i]) > tol) status = fail("forward dynamics does not invert "
                                                        "the torque", it);
      }
#ifdef ARMDYN_DERIVATIVES
      for (i = 0; i < 4; ++i) {
        poison(D[i], (size_t)NQ * NQ);
        poison(F[i], i == 0 ? (size_t)NQ : (size_t)NQ * NQ);
      }
      if (FN(_torque_derivatives)(q, dq, v, a, theta, D[0], D[1], D[2], D[3]) != 0 ||
          FN(_forward_dynamics_derivatives)(q, dq, tau, theta, F[0], F[1], F[2], F[3]) != 0 ||
          FN(_mass_matrix)(q, theta, M) != 0 || FN(_coriolis)(q, dq, theta, C) != 0) {
        status = fail("a derivative entry point did not return 0", it);
        break;
      }
      for (i = 0; i < 4; ++i) {
        if (!all_finite(D[i], (size_t)NQ * NQ) ||
            !all_finite(F[i], i == 0 ? (size_t)NQ : (size_t)NQ * NQ))
          status = fail("a derivative output is not finite or was not written", it);
      }
      for (i = 0; i < (size_t)NQ && status == 0; ++i) {
        if (fabs(F[0][i] - ddq[i]) > 1e-9 * (1.0 + fabs(ddq[i])))
          status = fail("forward_dynamics_derivatives' ddq differs", it);
        for (j = 0; j < (size_t)NQ; ++j) {
          double mi = 0.0;
          size_t k;
          if (fabs(D[2][i * NQ + j] - C[i * NQ + j]) > tol) status = fail("dtau_dv != C", it);
          if (fabs(D[3][i * NQ + j] - M[i * NQ + j]) > tol) status = fail("dtau_da != M", it);
          for (k = 0; k < (size_t)NQ; ++k) mi += F[3][i * NQ + k] * M[k * NQ + j];
          if (fabs(mi - (i == j)) > 1e-7) status = fail("ddq_dtau M != I", it);
        }
      }
#endif
    }
  }

  free(q);
  free(dq);
  free(v);
  free(a);
  free(theta);
  free(Y);
  free(M);
  free(C);
  free(G);
  free(tau);
  free(ddq);
  free(back);
#ifdef ARMDYN_DERIVATIVES
  for (i = 0; i < 4; ++i) {
    free(D[i]);
    free(F[i]);
  }
#endif
  if (status == 0) printf("ok %ld\n", iterations);
  return status;
}
