/*
 * armdyn closed-loop simulation, C99. See simloop.h and docs/controller.md.
 *
 * Per control period k (t_k = k dt):
 *   measure   qm = q + noise_q, dqm = dq + noise_dq
 *   reference q_d, dq_d, ddq_d at t_k (sinusoids)
 *   law       the generated controller's step (controller/laws.py defines every law once,
 *             controller/emit.py prints it as C): tau from (qm, dqm, q_d, dq_d, ddq_d), clamped
 *             to its tau_max; it advances its own state (rho_hat, eps; theta_hat) by dt
 *   plant     substeps of M(q) ddq = tau - (C dq + G), tau held (zero-order hold), ddq from
 *             NAME_forward_dynamics (its sparse L^T D L factorization; a pivot <= 0 is
 *             status NOT_PD; tests/reference_loop.py's numpy twin solves by Cholesky): RK4,
 *             or semi-implicit Euler (dq += h ddq, q += h dq; one evaluation per substep)
 * tests/reference_loop.py takes the same steps in the same order with the numpy oracle laws
 * (tests/law_oracles.py). One more difference: the reference sinusoids come from sin and cos
 * only every REANCHOR periods, and in between from the angle-addition rotation by w dt
 * (exact to rounding, ~1e-13 rad over REANCHOR periods; libm's sincos was 10 % of a Panda
 * run); the numpy loop evaluates sin and cos each time.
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
    double *qs, *dqs, *k_dq[4], *k_ddq[4];
    double *sn, *cs, *sn_d, *cs_d; /* sin, cos of the reference phases; of w dt */
} work;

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

/* q_d, dq_d, ddq_d (each n) at the current phase (wk->sn, wk->cs); zeros without one. */
static void reference(const armdyn_sim *s, const work *wk, double *qd, double *dqd,
                      double *ddqd)
{
    int i;
    for (i = 0; i < s->n; ++i) {
        if (!has_traj(s)) {
            qd[i] = dqd[i] = ddqd[i] = 0.0;
            continue;
        }
        qd[i] = s->traj_c[i] + s->traj_A[i] * wk->sn[i];
        dqd[i] = s->traj_A[i] * s->traj_w[i] * wk->cs[i];
        ddqd[i] = -s->traj_A[i] * s->traj_w[i] * s->traj_w[i] * wk->sn[i];
    }
}

/* The sampled law at sample k: tau (clamped by the step), and the monitor (L, rho_hat,
 * eps used; zeros without a law). A step that fails on a non-finite output leaves NaN in
 * tau, which the divergence check then stops on, as it stops on a non-finite state. */
static void control(const armdyn_sim *s, const double *qm, const double *dqm,
                    const double *qd, const double *dqd, const double *ddqd, double *tau,
                    double *mon)
{
    int i;
    memset(mon, 0, ARMDYN_LAW_MONITOR * sizeof(double));
    if (s->controller == ARMDYN_CTRL_NONE) {
        memset(tau, 0, (size_t)s->n * sizeof(double));
        return;
    }
    if (s->law_step(s->law_ctx, qm, dqm, qd, dqd, ddqd, tau) < 0) {
        for (i = 0; i < s->n; ++i) {
            tau[i] = NAN;
        }
        return;
    }
    s->law_monitor(s->law_ctx, mon);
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
        || s->integrator > ARMDYN_INT_SEMI_IMPLICIT_EULER || s->forward_dynamics == NULL
        || s->theta_true == NULL || s->q0 == NULL || s->dq0 == NULL || log->q == NULL
        || log->dq == NULL || log->tau == NULL || log->L == NULL || log->rho_hat == NULL
        || log->eps == NULL) {
        return 1;
    }
    if (s->controller != ARMDYN_CTRL_NONE && s->controller != ARMDYN_CTRL_LAW) {
        return 1;
    }
    if (s->controller == ARMDYN_CTRL_LAW
        && (s->law_step == NULL || s->law_monitor == NULL || s->law_state == NULL
            || s->law_ctx == NULL || s->law_nstate < 0 || !has_traj(s))) {
        return 1;
    }
    return 0;
}

int armdyn_sim_run(const armdyn_sim *s, armdyn_sim_log *log, long *done)
{
    int n, i, j, st = ARMDYN_SIM_OK;
    long k;
    double *buf, *q, *dq, *qm, *dqm, *tau;
    double qd[64], dqd[64], ddqd[64], mon[ARMDYN_LAW_MONITOR], h;
    work wk;
    *done = 0;
    if (check_args(s, log)) {
        return ARMDYN_SIM_BAD_ARGS;
    }
    n = s->n;
    buf = (double *)calloc((size_t)(18 * n), sizeof(double));
    if (buf == NULL) {
        return ARMDYN_SIM_NO_MEMORY;
    }
    wk.qs = buf;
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
    h = s->dt / s->substeps;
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
        reference(s, &wk, qd, dqd, ddqd);
        if (log->theta_hat != NULL && s->controller == ARMDYN_CTRL_LAW) {
            s->law_state(s->law_ctx, log->theta_hat + k * s->law_nstate);
        }
        control(s, qm, dqm, qd, dqd, ddqd, tau, mon);
        if (log->qd != NULL) {
            memcpy(log->qd + k * n, qd, (size_t)n * sizeof(double));
        }
        if (log->dqd != NULL) {
            memcpy(log->dqd + k * n, dqd, (size_t)n * sizeof(double));
        }
        memcpy(log->q + k * n, q, (size_t)n * sizeof(double));
        memcpy(log->dq + k * n, dq, (size_t)n * sizeof(double));
        log->L[k] = mon[0];
        log->rho_hat[k] = mon[1];
        log->eps[k] = mon[2];
        *done = k + 1;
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
    }
    free(buf);
    return st;
}
