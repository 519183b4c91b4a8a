/*
 * armdyn fuzzy gain, C99. Mirrors sim/fuzzy.py operation by operation, so that the two
 * agree to rounding (the tests ask for 1e-12).
 *
 * Centroid: on the output segment [k/6, (k+1)/6], with t = 6y - k in [0, 1], only the
 * sets k (membership 1 - t) and k+1 (membership t) are non-zero, so the aggregated
 * membership is f(t) = max(min(a, 1 - t), min(b, t)), a = alpha[k], b = alpha[k+1].
 * f is linear between the sorted points {0, 1/2, 1, a, 1 - a, b, 1 - b}, so
 * F0 = int f dt and F1 = int t f dt are exact sums over those pieces, and
 * centroid = sum_k (k F0_k + F1_k) / (6 sum_k F0_k).
 */
#include "fuzzy.h"

#include <math.h>

#define NSETS ARMDYN_FUZZY_NSETS
#define NPTS 7

#ifndef ARMDYN_FUZZY_EMBEDDED
size_t armdyn_fuzzy_sizeof(void) { return sizeof(armdyn_fuzzy); }
#endif

ARMDYN_FUZZY_API int armdyn_fuzzy_check(const armdyn_fuzzy *f)
{
    int i, j;
    for (i = 0; i < NSETS; ++i) {
        for (j = 0; j < NSETS; ++j) {
            if (f->rule[i][j] < 0 || f->rule[i][j] >= NSETS) {
                return 1 + i * NSETS + j;
            }
        }
    }
    return 0;
}

/* Set index k (0..5) and membership w of set k+1 (set k has 1 - w); x in [0, 1]. */
static int fuzzify(double x, double *w)
{
    double u = 6.0 * x;
    int k = (int)u; /* floor, since u >= 0 */
    if (k > NSETS - 2) {
        k = NSETS - 2;
    }
    *w = u - (double)k;
    return k;
}

static double seg_f(double a, double b, double t)
{
    double left = a < 1.0 - t ? a : 1.0 - t;
    double right = b < t ? b : t;
    return left > right ? left : right;
}

/* F0 = int_0^1 f dt and F1 = int_0^1 t f dt on one output segment, exact. */
static void seg_moments(double a, double b, double *F0, double *F1)
{
    double ts[NPTS];
    double s0 = 0.0, s1 = 0.0, t0, f0;
    int i, j;

    ts[0] = 0.0;
    ts[1] = 1.0;
    ts[2] = 0.5;
    ts[3] = a;
    ts[4] = 1.0 - a;
    ts[5] = b;
    ts[6] = 1.0 - b;
    for (i = 1; i < NPTS; ++i) { /* insertion sort */
        double v = ts[i];
        for (j = i - 1; j >= 0 && ts[j] > v; --j) {
            ts[j + 1] = ts[j];
        }
        ts[j + 1] = v;
    }
    t0 = ts[0];
    f0 = seg_f(a, b, t0);
    for (i = 1; i < NPTS; ++i) {
        double t1 = ts[i];
        double f1 = seg_f(a, b, t1);
        if (t1 > t0) {
            double dt = t1 - t0;
            s0 += dt * (f0 + f1) * 0.5;
            s1 += dt * (t0 * (2.0 * f0 + f1) + t1 * (f0 + 2.0 * f1)) / 6.0;
        }
        t0 = t1;
        f0 = f1;
    }
    *F0 = s0;
    *F1 = s1;
}

ARMDYN_FUZZY_API double armdyn_fuzzy_infer(const armdyn_fuzzy *f, double x1, double x2)
{
    double alpha[NSETS] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double m1[2], m2[2], w1, w2, num = 0.0, den = 0.0;
    int k1, k2, a, b, k;

    if (x1 != x1 || x2 != x2) {
        return NAN;
    }
    x1 = x1 < 0.0 ? 0.0 : (x1 > 1.0 ? 1.0 : x1);
    x2 = x2 < 0.0 ? 0.0 : (x2 > 1.0 ? 1.0 : x2);
    k1 = fuzzify(x1, &w1);
    k2 = fuzzify(x2, &w2);
    m1[0] = 1.0 - w1;
    m1[1] = w1;
    m2[0] = 1.0 - w2;
    m2[1] = w2;

    /* Mamdani: firing = min(mu1, mu2); per output set, max over its rules. */
    for (a = 0; a < 2; ++a) {
        for (b = 0; b < 2; ++b) {
            int m = f->rule[k1 + a][k2 + b];
            double w = m1[a] < m2[b] ? m1[a] : m2[b];
            if (m < 0 || m >= NSETS) {
                return NAN;
            }
            if (w > alpha[m]) {
                alpha[m] = w;
            }
        }
    }

    for (k = 0; k < NSETS - 1; ++k) {
        double F0, F1;
        if (alpha[k] == 0.0 && alpha[k + 1] == 0.0) {
            continue;
        }
        seg_moments(alpha[k], alpha[k + 1], &F0, &F1);
        num += (double)k * F0 + F1;
        den += F0;
    }
    return num / (6.0 * den);
}

#ifndef ARMDYN_FUZZY_EMBEDDED
void armdyn_fuzzy_infer_n(const armdyn_fuzzy *f, size_t n, const double *x1,
                          const double *x2, double *out)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        out[i] = armdyn_fuzzy_infer(f, x1[i], x2[i]);
    }
}
#endif
