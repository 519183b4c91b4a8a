/* Closed-form Slotine-Li regressor of the paper's 3-axis arm (Eq. 12, corrected), lumped form.
 *
 * Y(q, dq, v, a) P = M(q) a + C(q, dq) v + G(q), C the Christoffel-symbol factorization, with
 * the six lumped parameters (SI units; q23 = q2 + q3):
 *   P1 = I1, P2 = m1 lc1^2 + I2 + m2 L1^2, P3 = m2 L1 lc2, P4 = m2 lc2^2 + I3,
 *   P5 = g (m1 lc1 + m2 L1), P6 = g m2 lc2.
 * Hand-written reference (derive/eq12.py: lumped_regressor), used as a speed floor.
 */
#ifndef ARM3_LUMPED_H
#define ARM3_LUMPED_H

#define ARM3_LUMPED_NQ 3
#define ARM3_LUMPED_NP 6

#ifdef __cplusplus
extern "C" {
#endif

/* q, dq, v, a: arrays of 3 (rad, rad/s, rad/s, rad/s^2). Y: 3 x 6, row-major (Y[6 i + j]).
 * Returns 0, or -1 if a pointer is NULL (Y is then left untouched). */
int arm3_lumped_regressor(const double *q, const double *dq, const double *v, const double *a,
                          double *Y);

#ifdef __cplusplus
}
#endif

#endif
