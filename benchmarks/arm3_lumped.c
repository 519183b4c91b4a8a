/* Closed-form lumped Slotine-Li regressor of the 3-axis arm; see arm3_lumped.h. C99. */
#include <math.h>
#include <stddef.h>

#include "arm3_lumped.h"

int arm3_lumped_regressor(const double *q, const double *dq, const double *v, const double *a,
                          double *Y)
{
    if (q == NULL || dq == NULL || v == NULL || a == NULL || Y == NULL) {
        return -1;
    }
    const double s2 = sin(q[1]), c2 = cos(q[1]);
    const double s3 = sin(q[2]), c3 = cos(q[2]);
    const double s23 = sin(q[1] + q[2]), c23 = cos(q[1] + q[2]);
    const double s223 = s2 * c23 + c2 * s23; /* sin(2 q2 + q3) */
    const double s2c2 = s2 * c2, s23c23 = s23 * c23, c2s23 = c2 * s23;
    const double x12 = dq[1] * v[0] + dq[0] * v[1]; /* pairs with 1/2 dM11/dq2 */
    const double x13 = dq[2] * v[0] + dq[0] * v[2]; /* pairs with 1/2 dM11/dq3 */
    const double w11 = dq[0] * v[0];
    const double a23 = a[1] + a[2];

    /* row 1 */
    Y[0] = a[0];
    Y[1] = c2 * c2 * a[0] - s2c2 * x12;
    Y[2] = 2.0 * c2 * c23 * a[0] - s223 * x12 - c2s23 * x13;
    Y[3] = c23 * c23 * a[0] - s23c23 * (x12 + x13);
    Y[4] = 0.0;
    Y[5] = 0.0;
    /* row 2 */
    Y[6] = 0.0;
    Y[7] = a[1] + s2c2 * w11;
    Y[8] = c3 * (2.0 * a[1] + a[2]) + s223 * w11 - s3 * (dq[2] * v[1] + (dq[1] + dq[2]) * v[2]);
    Y[9] = a23 + s23c23 * w11;
    Y[10] = c2;
    Y[11] = c23;
    /* row 3 */
    Y[12] = 0.0;
    Y[13] = 0.0;
    Y[14] = c3 * a[1] + c2s23 * w11 + s3 * dq[1] * v[1];
    Y[15] = Y[9];
    Y[16] = 0.0;
    Y[17] = c23;
    return 0;
}
