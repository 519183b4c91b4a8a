/*
 * armdyn closed-loop simulation, C99. See simloop.h and docs/controller.md.
 *
 * Per control period k (t_k = k dt):
 *   measure   qm = q + noise_q, dqm = dq + noise_dq
 *   reference q_d, dq_d, ddq_d at t_k (sinusoids)
 *   errors    e = qm - q_d, de = dqm - dq_d
 *   Eq. 6     v = dq_d - Lam e, a = ddq_d - Lam de, r = dqm - v
 *   K_D       Kd, plus kd_mass M0(qm) when kd_mass > 0 (inertia-weighted gains: every
 *             mode of M^-1 K_D at the rate kd_mass, whatever the configuration)
 *   law       one of (Y = Y(qm, dqm, v, a), w = Y^T r, theta0 the nominal parameters;
 *             w and Y theta come from the O(n) NAME_regressor_transpose and NAME_torque,
 *             and Y itself only where the layer guard needs it, see adaptation_signal)
 *     robust        gain L fixed, or L_min + (L_max - L_min) fuzzy(x1(e, de), x2(e, de))
 *                   layer guard (optional): eps here is max(eps, rho^2 |L0^-1 Y|_F^2 /
 *                   room), M0 = L0 L0^T the nominal M(q), so that the boundary layer's
 *                   gain (rho^2 / eps) Y Y^T keeps the sampled loop stable (controller.md)
 *                   Eq. 9  u = -rho w / |w| if rho |w| > eps, else -(rho^2 / eps) w
 *                   Eq. 7  tau = Y (theta0 + u) - Kd r
 *     slotine-li    tau = Y theta_hat - Kd r
 *     computed-torq tau = M0 (ddq_d - 2 Lam de - Lam^2 e) + C0 dqm + G0
 *     pd-gravity    tau = G0(qm) - Kd r
 *   clip      tau to +-tau_max
 *   plant     substeps of M(q) ddq = tau - (C dq + G), tau held (zero-order hold), ddq from
 *             NAME_forward_dynamics (its sparse L^T D L factorization; a pivot <= 0 is
 *             status NOT_PD; sim/plant.py's numpy twin solves by Cholesky): RK4, or
 *             semi-implicit Euler (dq += h ddq, q += h dq; one evaluation per substep)
 *   update    robust: Eq. 10 rho += dt L |w|;  eps = max(eps_min, eps exp(-k dt))
 *             slotine-li: theta_hat -= dt Gamma w
 * sim/reference.py takes the same steps in the same order and is the reference, with the
 * numpy laws (sim/controller.py, sim/baselines.py); it forms Y where this file uses the
 * O(n) entry points, and solves for ddq by numpy's Cholesky. One more difference: the
 * reference sinusoids come from sin and cos only every REANCHOR periods, and in between
 * from the angle-addition rotation by w dt (exact to rounding, ~1e-13 rad over REANCHOR
 * periods; libm's sincos was 10 % of a Panda run); the numpy loop evaluates sin and cos
 * each time.
 */
#include "simloop.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

size_t armdyn_sim_sizeof(void) { return sizeof(armdyn_sim); }
size_t armdyn_sim_log_sizeof(void) { return sizeof(armdyn_sim_log); }

/* Periods between exact sin/cos evaluations of the reference (see the top comment). */
#define REANCHOR 512

typedef struct work {
    double *M, *Y, *zero, *acc, *inv, *u, *w, *theta_u, *theta_hat;
    double *Kq;       /* (n, n) K_D at this sample (Kd + kd_mass M0(qm)) */
    const double *K;  /* the K_D in use: s->Kd, or Kq */
    int m0_ready;     /* M holds M0(qm) of this sample (computed once for K_D and the guard) */
    double *qs, *dqs, *k_dq[4], *k_ddq[4];
    double *sn, *cs, *sn_d, *cs_d; /* sin, cos of the reference phases; of w dt */
} work;

/* In-place Cholesky M = L L^T (lower triangle, row-major; the upper one is left as it
 * was). inv (n) receives 1 / diag(L): multiplying by it is cheaper than dividing.
 * Returns 1 when M is not positive definite. */
static int chol_factor(int n, double *M, double *inv)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        const double *Mj = M + j * n;
        double d = Mj[j];
        for (k = 0; k < j; ++k) {
            d -= Mj[k] * Mj[k];
        }
        if (!(d > 0.0)) {
            return 1;
        }
        d = sqrt(d);
        inv[j] = 1.0 / d;
        M[j * n + j] = d;
        for (i = j + 1; i < n; ++i) {
            double *Mi = M + i * n;
            double s = Mi[j];
            for (k = 0; k < j; ++k) {
                s -= Mi[k] * Mj[k];
            }
            Mi[j] = s * inv[j];
        }
    }
    return 0;
}

/* ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)) with the true parameters. */
static int accel(const armdyn_sim *s, const double *q, const double *dq, const double *tau,
                 double *ddq)
{
    int st = s->forward_dynamics(q, dq, tau, s->theta_true, ddq);
    if (st == ARMDYN_FD_NOT_PD) {
        return ARMDYN_SIM_NOT_PD;
    }
    return st != 0 ? ARMDYN_SIM_MODEL_ERROR : ARMDYN_SIM_OK;
}

/* One RK4 step of length h with tau held. */
static int rk4(const armdyn_sim *s, work *wk, double *q, double *dq, const double *tau,
               double h)
{
    const int n = s->n;
    const double c[4] = {0.0, 0.5 * h, 0.5 * h, h};
    int st, i, j;
    for (j = 0; j < 4; ++j) {
        const double *src_dq = j == 0 ? dq : wk->k_dq[j - 1];
        const double *src_ddq = j == 0 ? NULL : wk->k_ddq[j - 1];
        for (i = 0; i < n; ++i) {
            if (j == 0) {
                wk->qs[i] = q[i];
                wk->dqs[i] = dq[i];
            } else {
                wk->qs[i] = q[i] + c[j] * src_dq[i];
                wk->dqs[i] = dq[i] + c[j] * src_ddq[i];
            }
        }
        memcpy(wk->k_dq[j], wk->dqs, (size_t)n * sizeof(double));
        st = accel(s, wk->qs, wk->dqs, tau, wk->k_ddq[j]);
        if (st != ARMDYN_SIM_OK) {
            return st;
        }
    }
    for (i = 0; i < n; ++i) {
        q[i] += h / 6.0 * (wk->k_dq[0][i] + 2.0 * wk->k_dq[1][i] + 2.0 * wk->k_dq[2][i]
                           + wk->k_dq[3][i]);
        dq[i] += h / 6.0 * (wk->k_ddq[0][i] + 2.0 * wk->k_ddq[1][i] + 2.0 * wk->k_ddq[2][i]
                            + wk->k_ddq[3][i]);
    }
    return ARMDYN_SIM_OK;
}

/* One semi-implicit Euler step of length h with tau held: dq += h ddq(q, dq), q += h dq. */
static int semi_implicit_euler(const armdyn_sim *s, work *wk, double *q, double *dq,
                               const double *tau, double h)
{
    int i, st = accel(s, q, dq, tau, wk->k_ddq[0]);
    if (st != ARMDYN_SIM_OK) {
        return st;
    }
    for (i = 0; i < s->n; ++i) {
        dq[i] += h * wk->k_ddq[0][i];
        q[i] += h * dq[i];
    }
    return ARMDYN_SIM_OK;
}

static double norm(int n, const double *x)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        s += x[i] * x[i];
    }
    return sqrt(s);
}

/* Fuzzy adaptation gain, as sim.fuzzy.FuzzyGain.__call__. */
static double fuzzy_gain(const armdyn_sim *s, const double *e, const double *de, double *tmp)
{
    const int n = s->n;
    double x1, x2;
    int i;
    if (s->axes == ARMDYN_AXES_ERROR_RATE) {
        x1 = norm(n, e) / s->e_max;
        x2 = norm(n, de) / s->de_max;
    } else if (s->axes == ARMDYN_AXES_ERROR_R) {
        for (i = 0; i < n; ++i) {
            tmp[i] = de[i] + s->f_lam * e[i];
        }
        x1 = norm(n, e) / s->e_max;
        x2 = norm(n, tmp) / s->de_max;
    } else if (s->axes == ARMDYN_AXES_E1_E2) {
        x1 = fabs(e[0]) / s->e_max;
        x2 = fabs(e[1]) / s->e_max;
    } else {
        double mx = 0.0, sum = 0.0;
        for (i = 0; i < n; ++i) {
            double a = fabs(e[i]);
            mx = a > mx ? a : mx;
            sum += a;
        }
        x1 = mx / s->e_max;
        x2 = sum / n / s->e_max;
    }
    x1 = x1 < 1.0 ? x1 : 1.0;
    x2 = x2 < 1.0 ? x2 : 1.0;
    return s->L_min + (s->L_max - s->L_min) * armdyn_fuzzy_infer(&s->fuzzy, x1, x2);
}

static int has_traj(const armdyn_sim *s)
{
    return s->traj_c != NULL && s->traj_A != NULL && s->traj_w != NULL && s->traj_phi != NULL;
}

/* wk->sn, wk->cs = sin, cos(w t_k + phi) at period k (called for k = 0, 1, 2, ... in order). */
static void reference_phase(const armdyn_sim *s, work *wk, long k)
{
    int i;
    if (!has_traj(s)) {
        return;
    }
    if (k % REANCHOR == 0) {
        double t = (double)k * s->dt;
        for (i = 0; i < s->n; ++i) {
            double ph = s->traj_w[i] * t + s->traj_phi[i];
            wk->sn[i] = sin(ph);
            wk->cs[i] = cos(ph);
        }
        return;
    }
    for (i = 0; i < s->n; ++i) {
        double sn = wk->sn[i], cs = wk->cs[i];
        wk->sn[i] = sn * wk->cs_d[i] + cs * wk->sn_d[i];
        wk->cs[i] = cs * wk->cs_d[i] - sn * wk->sn_d[i];
    }
}

/* Reference errors at the current phase (wk->sn, wk->cs): e = qm - q_d, de = dqm - dq_d,
 * v = dq_d - Lam e, a = ddq_d - Lam de, r = dqm - v; ddqd is ddq_d; qd, dqd are q_d, dq_d.
 * Each (n). */
static void errors(const armdyn_sim *s, const work *wk, const double *qm, const double *dqm,
                   double *e, double *de, double *v, double *a, double *r, double *qdv,
                   double *dqdv, double *ddqd)
{
    int i;
    for (i = 0; i < s->n; ++i) {
        double A = s->traj_A[i], w = s->traj_w[i];
        double qd = s->traj_c[i] + A * wk->sn[i];
        double dqd = A * w * wk->cs[i];
        qdv[i] = qd;
        dqdv[i] = dqd;
        ddqd[i] = -A * w * w * wk->sn[i];
        e[i] = qm[i] - qd;
        de[i] = dqm[i] - dqd;
        v[i] = dqd - s->Lam[i] * e[i];
        a[i] = ddqd[i] - s->Lam[i] * de[i];
        r[i] = dqm[i] - v[i];
    }
}

/* Row i of K_D r. K_D is a full (n, n) row-major matrix (a diagonal one has zeros off the
 * diagonal, whose products add exact zeros: the diagonal law's numbers, bit for bit). */
static double kd_row_r(const armdyn_sim *s, const work *wk, int i, const double *r)
{
    const double *K = wk->K + (long)i * s->n;
    double acc = 0.0;
    int j;
    for (j = 0; j < s->n; ++j) {
        acc += K[j] * r[j];
    }
    return acc;
}

/* tau = Y theta - Kd r (Y in wk->Y). Four partial sums per row: one running sum is a chain
 * of dependent additions (without -ffast-math the compiler may not reorder it), which made
 * this product a third of a Panda run's control time. */
static void y_theta_minus_kd_r(const armdyn_sim *s, work *wk, const double *theta,
                               const double *r, double *tau)
{
    const int n = s->n, p = s->p;
    int i, j;
    for (i = 0; i < n; ++i) {
        const double *Yi = wk->Y + i * p;
        double acc[4] = {0.0, 0.0, 0.0, 0.0};
        for (j = 0; j + 4 <= p; j += 4) {
            acc[0] += Yi[j] * theta[j];
            acc[1] += Yi[j + 1] * theta[j + 1];
            acc[2] += Yi[j + 2] * theta[j + 2];
            acc[3] += Yi[j + 3] * theta[j + 3];
        }
        for (; j < p; ++j) {
            acc[0] += Yi[j] * theta[j];
        }
        tau[i] = ((acc[0] + acc[1]) + (acc[2] + acc[3])) - kd_row_r(s, wk, i, r);
    }
}

/* wk->w = Y^T r, row by row (contiguous in the row-major Y). */
static void y_transpose_r(const armdyn_sim *s, work *wk, const double *r)
{
    const int n = s->n, p = s->p;
    int i, j;
    for (j = 0; j < p; ++j) {
        wk->w[j] = wk->Y[j] * r[0];
    }
    for (i = 1; i < n; ++i) {
        const double *Yi = wk->Y + i * p;
        const double ri = r[i];
        for (j = 0; j < p; ++j) {
            wk->w[j] += Yi[j] * ri;
        }
    }
}

/* wk->w = Y(qm, dqm, v, a)^T r. With need_y (or a model without NAME_regressor_transpose)
 * Y is formed in wk->Y and *have_y set; else the O(n) entry point (Panda: 1,527 operations
 * against 4,035 for Y before its n x p products; docs/performance.md, "Closed loop"). */
static int adaptation_signal(const armdyn_sim *s, work *wk, const double *qm,
                             const double *dqm, const double *v, const double *a,
                             const double *r, int need_y, int *have_y)
{
    *have_y = need_y || s->regressor_transpose == NULL;
    if (!*have_y) {
        return s->regressor_transpose(qm, dqm, v, a, r, wk->w) != 0 ? ARMDYN_SIM_MODEL_ERROR
                                                                   : ARMDYN_SIM_OK;
    }
    if (s->regressor(qm, dqm, v, a, wk->Y) != 0) {
        return ARMDYN_SIM_MODEL_ERROR;
    }
    y_transpose_r(s, wk, r);
    return ARMDYN_SIM_OK;
}

/* tau = Y(qm, dqm, v, a) theta - Kd r: the product with the Y in wk->Y (have_y), else the
 * O(n) recursion NAME_torque (the same number to rounding). */
static int adaptive_torque(const armdyn_sim *s, work *wk, const double *qm,
                           const double *dqm, const double *v, const double *a,
                           const double *theta, const double *r, int have_y, double *tau)
{
    int i;
    if (have_y) {
        y_theta_minus_kd_r(s, wk, theta, r, tau);
        return ARMDYN_SIM_OK;
    }
    if (s->torque(qm, dqm, v, a, theta, tau) != 0) {
        return ARMDYN_SIM_MODEL_ERROR;
    }
    for (i = 0; i < s->n; ++i) {
        tau[i] -= kd_row_r(s, wk, i, r);
    }
    return ARMDYN_SIM_OK;
}

/* |L0^-1 Y|_F^2 with M0(qm) = L0 L0^T the nominal mass matrix (Y in wk->Y): column by
 * column forward substitution; wk->M, wk->inv and wk->acc are scratch here (M0(qm) is
 * taken from wk->M when the inertia-weighted K_D of this sample already computed it). */
static int whitened_norm2(const armdyn_sim *s, work *wk, const double *qm, double *out)
{
    const int n = s->n, p = s->p;
    double *z = wk->acc, sum = 0.0;
    int i, j, k;
    if (!wk->m0_ready && s->mass_matrix(qm, s->theta0, wk->M) != 0) {
        return ARMDYN_SIM_MODEL_ERROR;
    }
    wk->m0_ready = 0; /* factored in place below */
    if (chol_factor(n, wk->M, wk->inv)) {
        return ARMDYN_SIM_NOT_PD;
    }
    for (j = 0; j < p; ++j) {
        for (i = 0; i < n; ++i) {
            const double *Li = wk->M + i * n;
            double t = wk->Y[i * p + j];
            for (k = 0; k < i; ++k) {
                t -= Li[k] * z[k];
            }
            z[i] = t * wk->inv[i];
            sum += z[i] * z[i];
        }
    }
    *out = sum;
    return ARMDYN_SIM_OK;
}

/* Spong's law (Eq. 7, 9), as sim.controller.RobustAdaptive.control; *eps_used is eps, or
 * the layer guard's floor when that is larger. */
static int law_robust(const armdyn_sim *s, work *wk, const double *qm, const double *dqm,
                      const double *e, const double *de, const double *v, const double *a,
                      const double *r, double rho, double eps, double *tau, double *L_out,
                      double *nw_out, double *eps_used)
{
    const int p = s->p;
    double tmp[64];
    double nw;
    int j, have_y;
    const int guard = s->layer_room > 0.0 && rho > 0.0; /* at rho_hat = 0 the floor is 0 */
    int st = adaptation_signal(s, wk, qm, dqm, v, a, r, guard, &have_y);
    if (st != ARMDYN_SIM_OK) {
        return st;
    }
    if (guard) {
        double z2;
        st = whitened_norm2(s, wk, qm, &z2);
        if (st != ARMDYN_SIM_OK) {
            return st;
        }
        if (rho * rho * z2 / s->layer_room > eps) {
            eps = rho * rho * z2 / s->layer_room;
        }
    }
    *eps_used = eps;
    nw = norm(p, wk->w);
    *L_out = s->gain == ARMDYN_GAIN_FUZZY ? fuzzy_gain(s, e, de, tmp) : s->L;
    *nw_out = nw;
    if (rho * nw > eps) {
        for (j = 0; j < p; ++j) {
            wk->u[j] = -rho * (wk->w[j] / nw);
        }
    } else if (eps > 0.0) {
        double g = rho * rho / eps;
        for (j = 0; j < p; ++j) {
            wk->u[j] = -g * wk->w[j];
        }
    } else {
        for (j = 0; j < p; ++j) {
            wk->u[j] = 0.0;
        }
    }
    for (j = 0; j < p; ++j) {
        wk->theta_u[j] = s->theta0[j] + wk->u[j];
    }
    return adaptive_torque(s, wk, qm, dqm, v, a, wk->theta_u, r, have_y, tau);
}

/* Slotine-Li: tau = Y(q, dq, v, a) theta_hat - Kd r; w = Y^T r drives the update
 * theta_hat -= dt Gamma w after the period (sim.baselines.SlotineLi). */
static int law_slotine_li(const armdyn_sim *s, work *wk, const double *qm,
                          const double *dqm, const double *v, const double *a,
                          const double *r, double *tau)
{
    int have_y, st = adaptation_signal(s, wk, qm, dqm, v, a, r, 0, &have_y);
    if (st != ARMDYN_SIM_OK) {
        return st;
    }
    return adaptive_torque(s, wk, qm, dqm, v, a, wk->theta_hat, r, have_y, tau);
}

/* Computed torque: tau = M0 (ddq_d - 2 Lam de - Lam^2 e) + C0 dq + G0, one recursion
 * tau(q, dq, dq, a_cmd; theta0) (sim.baselines.ComputedTorque). */
static int law_computed_torque(const armdyn_sim *s, work *wk, const double *qm,
                               const double *dqm, const double *e, const double *de,
                               const double *ddqd, double *tau)
{
    int i;
    for (i = 0; i < s->n; ++i) {
        double lam = s->Lam[i];
        wk->acc[i] = ddqd[i] - 2.0 * lam * de[i] - lam * lam * e[i];
    }
    return s->torque(qm, dqm, dqm, wk->acc, s->theta0, tau) != 0 ? ARMDYN_SIM_MODEL_ERROR
                                                                 : ARMDYN_SIM_OK;
}

/* PD plus gravity: tau = G0(q) - Kd r = G0(q) - Kd de - Kd Lam e (sim.baselines.PDGravity). */
static int law_pd_gravity(const armdyn_sim *s, work *wk, const double *qm, const double *r,
                          double *tau)
{
    int i;
    if (s->torque(qm, wk->zero, wk->zero, wk->zero, s->theta0, tau) != 0) {
        return ARMDYN_SIM_MODEL_ERROR;
    }
    for (i = 0; i < s->n; ++i) {
        tau[i] -= kd_row_r(s, wk, i, r);
    }
    return ARMDYN_SIM_OK;
}

/* Sampled control law at the current reference phase from the measured state; fills tau
 * (clipped to +-tau_max), qd and dqd (the reference), and for Spong's law *L_out (the gain)
 * and *nw_out (|Y^T r|), else 0. */
static int control(const armdyn_sim *s, work *wk, const double *qm, const double *dqm,
                   double rho, double eps, double *tau, double *qd, double *dqd,
                   double *L_out, double *nw_out, double *eps_used)
{
    const int n = s->n;
    double e[64], de[64], v[64], a[64], r[64], ddqd[64];
    int i, st = ARMDYN_SIM_OK;
    *L_out = 0.0; /* also the logged values when the model fails below */
    *nw_out = 0.0;
    *eps_used = eps;
    if (has_traj(s)) { /* always, but for free motion (no law) where it is optional */
        errors(s, wk, qm, dqm, e, de, v, a, r, qd, dqd, ddqd);
    } else {
        memset(qd, 0, (size_t)n * sizeof(double));
        memset(dqd, 0, (size_t)n * sizeof(double));
    }
    if (s->controller == ARMDYN_CTRL_NONE) {
        memset(tau, 0, (size_t)n * sizeof(double));
        return ARMDYN_SIM_OK;
    }
    wk->K = s->Kd;
    wk->m0_ready = 0;
    if (s->kd_mass > 0.0 && s->controller != ARMDYN_CTRL_COMPUTED_TORQUE) {
        if (s->mass_matrix(qm, s->theta0, wk->M) != 0) {
            return ARMDYN_SIM_MODEL_ERROR;
        }
        for (i = 0; i < n * n; ++i) {
            wk->Kq[i] = s->Kd[i] + s->kd_mass * wk->M[i];
        }
        wk->K = wk->Kq;
        wk->m0_ready = 1;
    }
    switch (s->controller) {
    case ARMDYN_CTRL_ROBUST:
        st = law_robust(s, wk, qm, dqm, e, de, v, a, r, rho, eps, tau, L_out, nw_out,
                        eps_used);
        break;
    case ARMDYN_CTRL_SLOTINE_LI:
        st = law_slotine_li(s, wk, qm, dqm, v, a, r, tau);
        break;
    case ARMDYN_CTRL_COMPUTED_TORQUE:
        st = law_computed_torque(s, wk, qm, dqm, e, de, ddqd, tau);
        break;
    default:
        st = law_pd_gravity(s, wk, qm, r, tau);
        break;
    }
    if (st != ARMDYN_SIM_OK) {
        return st;
    }
    if (s->tau_max != NULL) {
        for (i = 0; i < n; ++i) {
            double lim = s->tau_max[i];
            tau[i] = tau[i] > lim ? lim : (tau[i] < -lim ? -lim : tau[i]);
        }
    }
    return ARMDYN_SIM_OK;
}

static int bad_state(const armdyn_sim *s, const double *q, const double *dq,
                     const double *tau)
{
    int i;
    for (i = 0; i < s->n; ++i) {
        if (!(fabs(q[i]) <= s->q_limit) || !(fabs(dq[i]) <= s->dq_limit)
            || !isfinite(tau[i])) {
            return 1;
        }
    }
    return 0;
}

static int check_args(const armdyn_sim *s, const armdyn_sim_log *log)
{
    if (s == NULL || log == NULL || s->n < 1 || s->n > 64 || s->p < 1 || s->n_steps < 0
        || s->substeps < 1 || !(s->dt > 0.0) || s->integrator < ARMDYN_INT_RK4
        || s->integrator > ARMDYN_INT_SEMI_IMPLICIT_EULER || s->regressor == NULL
        || s->mass_matrix == NULL || s->torque == NULL || s->forward_dynamics == NULL
        || s->theta_true == NULL
        || s->theta0 == NULL || s->q0 == NULL || s->dq0 == NULL || log->q == NULL
        || log->dq == NULL || log->tau == NULL || log->L == NULL || log->rho_hat == NULL
        || log->eps == NULL) {
        return 1;
    }
    if (s->controller < ARMDYN_CTRL_NONE || s->controller > ARMDYN_CTRL_PD_GRAVITY) {
        return 1;
    }
    if (s->controller != ARMDYN_CTRL_NONE
        && (s->Kd == NULL || s->Lam == NULL || s->traj_c == NULL || s->traj_A == NULL
            || s->traj_w == NULL || s->traj_phi == NULL)) {
        return 1;
    }
    if (!(s->kd_mass >= 0.0) || !isfinite(s->kd_mass)) {
        return 1;
    }
    if (s->controller == ARMDYN_CTRL_ROBUST
        && (!(s->eps_min >= 0.0) || !(s->layer_room >= 0.0) || !isfinite(s->layer_room))) {
        return 1;
    }
    if (s->controller == ARMDYN_CTRL_SLOTINE_LI) {
        int j;
        if (s->gamma == NULL) {
            return 1;
        }
        for (j = 0; j < s->p; ++j) {
            if (!(s->gamma[j] >= 0.0) || !isfinite(s->gamma[j])) {
                return 1;
            }
        }
    }
    if (s->controller == ARMDYN_CTRL_ROBUST && s->gain == ARMDYN_GAIN_FUZZY
        && (armdyn_fuzzy_check(&s->fuzzy) != 0 || (s->axes == ARMDYN_AXES_E1_E2 && s->n < 2)
            || s->axes < 0 || s->axes > 3)) {
        return 1;
    }
    return 0;
}

int armdyn_sim_run(const armdyn_sim *s, armdyn_sim_log *log, long *done)
{
    int n, p, i, j, robust, st = ARMDYN_SIM_OK;
    long k;
    double *buf, *q, *dq, *qm, *dqm, *tau;
    double rho, eps, eps_used = 0.0, L = 0.0, nw = 0.0, h, decay, qd[64], dqd[64];
    work wk;
    *done = 0;
    if (check_args(s, log)) {
        return ARMDYN_SIM_BAD_ARGS;
    }
    n = s->n;
    p = s->p;
    buf = (double *)calloc((size_t)(2 * n * n + n * p + 4 * p + 24 * n), sizeof(double));
    if (buf == NULL) {
        return ARMDYN_SIM_NO_MEMORY;
    }
    wk.M = buf;
    wk.Kq = wk.M + n * n;
    wk.K = s->Kd;
    wk.m0_ready = 0;
    wk.Y = wk.Kq + n * n;
    wk.w = wk.Y + n * p;
    wk.u = wk.w + p;
    wk.theta_u = wk.u + p;
    wk.theta_hat = wk.theta_u + p;
    wk.zero = wk.theta_hat + p;
    wk.acc = wk.zero + n;
    wk.inv = wk.acc + n;
    wk.qs = wk.inv + n;
    wk.dqs = wk.qs + n;
    for (j = 0; j < 4; ++j) {
        wk.k_dq[j] = wk.dqs + n + 2 * j * n;
        wk.k_ddq[j] = wk.k_dq[j] + n;
    }
    q = wk.k_ddq[3] + n;
    dq = q + n;
    qm = dq + n;
    dqm = qm + n;
    wk.sn = dqm + n;
    wk.cs = wk.sn + n;
    wk.sn_d = wk.cs + n;
    wk.cs_d = wk.sn_d + n;
    for (i = 0; has_traj(s) && i < n; ++i) {
        wk.sn_d[i] = sin(s->traj_w[i] * s->dt);
        wk.cs_d[i] = cos(s->traj_w[i] * s->dt);
    }
    memcpy(q, s->q0, (size_t)n * sizeof(double));
    memcpy(dq, s->dq0, (size_t)n * sizeof(double));
    memcpy(wk.theta_hat, s->theta0, (size_t)p * sizeof(double));
    robust = s->controller == ARMDYN_CTRL_ROBUST;
    rho = robust ? s->rho0 : 0.0;
    eps = robust ? s->eps0 : 0.0;
    h = s->dt / s->substeps;
    decay = exp(-s->eps_k * s->dt);
    for (k = 0; k <= s->n_steps; ++k) {
        tau = log->tau + k * n;
        for (i = 0; i < n; ++i) {
            qm[i] = q[i];
            dqm[i] = dq[i];
            if (s->noise != NULL) {
                qm[i] += s->noise[k * 2 * n + i];
                dqm[i] += s->noise[k * 2 * n + n + i];
            }
        }
        reference_phase(s, &wk, k);
        st = control(s, &wk, qm, dqm, rho, eps, tau, qd, dqd, &L, &nw, &eps_used);
        if (log->qd != NULL) {
            memcpy(log->qd + k * n, qd, (size_t)n * sizeof(double));
        }
        if (log->dqd != NULL) {
            memcpy(log->dqd + k * n, dqd, (size_t)n * sizeof(double));
        }
        memcpy(log->q + k * n, q, (size_t)n * sizeof(double));
        memcpy(log->dq + k * n, dq, (size_t)n * sizeof(double));
        log->L[k] = L;
        log->rho_hat[k] = rho;
        log->eps[k] = eps_used;
        if (log->theta_hat != NULL) {
            memcpy(log->theta_hat + k * p, wk.theta_hat, (size_t)p * sizeof(double));
        }
        *done = k + 1;
        if (st != ARMDYN_SIM_OK) {
            break;
        }
        if (bad_state(s, q, dq, tau)) {
            st = ARMDYN_SIM_DIVERGED;
            break;
        }
        if (k == s->n_steps) {
            break;
        }
        for (j = 0; j < s->substeps && st == ARMDYN_SIM_OK; ++j) {
            st = s->integrator == ARMDYN_INT_RK4 ? rk4(s, &wk, q, dq, tau, h)
                                                 : semi_implicit_euler(s, &wk, q, dq, tau, h);
        }
        if (st != ARMDYN_SIM_OK) {
            break;
        }
        if (robust) {
            rho += s->dt * L * nw;
            eps *= decay;
            if (eps < s->eps_min) {
                eps = s->eps_min;
            }
        } else if (s->controller == ARMDYN_CTRL_SLOTINE_LI) {
            for (j = 0; j < p; ++j) {
                wk.theta_hat[j] -= s->dt * s->gamma[j] * wk.w[j];
            }
        }
    }
    free(buf);
    return st;
}
