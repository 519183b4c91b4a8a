/* Calling armdyn's generated arm3 code from C: gravity torque and one control step.
 *
 * Build (from the repository root):
 *   cc -std=c99 -O2 -Igenerated/arm3 examples/arm3_example.c generated/arm3/arm3.c -lm
 */
#include <stdio.h>

#include "arm3.h"

/* theta of the URDF (Table 2 arm), copied from generated/arm3/manifest.json "theta". */
static const double theta[ARM3_NP] = {
  1.0, 0.0, 0.0, 0.0, 0.01, 0.0, 0.01, 0.0, 0.0, 0.02,
  5.0, 2.5, 0.0, 0.0, 0.0, 0.0, 1.6666666666666667, 0.0, 0.0, 1.6666666666666667,
  15.0, 7.5, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 5.0
};

int main(void)
{
  const double q[ARM3_NQ] = {0.1, 0.2, -0.3};
  const double dq[ARM3_NQ] = {0.5, -0.4, 0.3};
  const double v[ARM3_NQ] = {0.4, -0.2, 0.1};
  const double a[ARM3_NQ] = {1.0, 0.5, -0.5};
  double Y[ARM3_NQ * ARM3_NP], G[ARM3_NQ], tau[ARM3_NQ];
  int i, k;

  if (arm3_gravity(q, theta, G) != 0 || arm3_regressor(q, dq, v, a, Y) != 0) return 1;
  /* tau = Y(q, dq, v, a) theta: the Slotine-Li feedforward of an adaptive law. */
  for (i = 0; i < ARM3_NQ; ++i) {
    tau[i] = 0.0;
    for (k = 0; k < ARM3_NP; ++k) tau[i] += Y[i * ARM3_NP + k] * theta[k];
  }
  for (i = 0; i < ARM3_NQ; ++i) printf("G[%d] = %.12f  tau[%d] = %.12f\n", i, G[i], i, tau[i]);
  return 0;
}
