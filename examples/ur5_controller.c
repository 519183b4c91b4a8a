/* A generated controller driving the generated forward dynamics: UR5 with a payload, 1 kHz,
 * 10 s, printing the tracking error.
 *
 * The plant is UR5 with the payload of examples/ur5-1khz.json (the any-arm scenario: 20 % of
 * the robot's mass at the tip, unknown to the controller), integrated by classical RK4 over
 * each control period with the torque held (zero-order hold); the controller is the law
 * armdyn generated, with the parameters it derived for this run. Both come from armdyn's
 * output only: the plant's parameters, the reference and the initial state from
 * PRE_scenario_run, the gains from PRE_default_params (PRE_defaults.c).
 *
 * Build (from the repository root, armdyn installed; OUT is any folder):
 *   URDF=$(python -c 'from armdyn.sim.models import example_robot_urdf as u; print(u("ur5_robot.urdf"))')
 *   armdyn derive "$URDF" --out OUT
 *   armdyn controller OUT/ur5 --law slotine-li --scenario examples/ur5-1khz.json --out OUT/ctrl
 *   cc -std=c99 -O2 -IOUT/ur5 -IOUT/ctrl examples/ur5_controller.c OUT/ur5/ur5.c \
 *      OUT/ctrl/ur5_slotine_li.c OUT/ctrl/ur5_slotine_li_defaults.c -lm -o ur5_controller
 *   ./ur5_controller
 * Another law: generate it into its own folder (--law fuzzy --out OUT/fuzzy, say) and build
 * with -DCTRL=PRE, its prefix ("prefix" in controller.json: ur5_spong_fuzzy), -IOUT/fuzzy
 * and its two files (OUT/fuzzy/ur5_spong_fuzzy.c, OUT/fuzzy/ur5_spong_fuzzy_defaults.c).
 * On UR5 at 1 kHz every law armdyn generates (fixed, fuzzy, slotine-li, computed-torque,
 * pd-gravity) is stable (`armdyn simulate --scenario examples/ur5-1khz.json`).
 *
 * Each control period k (t_k = k dt), in the order of armdyn's simulator (sim/csrc/simloop.c):
 * measure q, dq (no noise here); the reference at t_k; one controller step; hold tau over
 * [t_k, t_k + dt] and take one RK4 step. The errors are q - q_d at t_0 ... t_N (N = t_end / dt,
 * N + 1 samples), as the simulator's metrics take them. tests/test_examples_controller.py
 * builds this file and compares its output with the simulator's run of the same scenario.
 *
 * Exit status: 0 finished; 1 bad parameters; 2 a controller step failed; 3 the forward
 * dynamics failed (M not positive definite); 4 diverged (|q_i|, |dq_i| beyond the scenario's
 * q_limit, dq_limit, or a non-finite torque).
 */
#include <math.h>
#include <stdio.h>

#include "ur5.h"

/* The controller's C prefix, NAME_LAW of `armdyn controller` (ur5_fuzzy, ur5_fixed, ...). */
#ifndef CTRL
#define CTRL ur5_slotine_li
#endif
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define STR_(x) #x
#define STR(x) STR_(x)
#define CTRL_FN(suffix) CAT(CTRL, suffix)
#include STR(CTRL.h)

#define N UR5_NV

typedef CTRL_FN(_ctx) ctrl_ctx;
typedef CTRL_FN(_params) ctrl_params;
typedef CTRL_FN(_scenario) ctrl_scenario;

/* The run the controller's parameters were derived for (PRE_defaults.c). */
static const ctrl_scenario *const scenario = &CTRL_FN(_scenario_run);

/* ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)) of the plant (the URDF plus the payload). */
static int accel(const double *q, const double *dq, const double *tau, double *ddq)
{
    return ur5_forward_dynamics(q, dq, tau, scenario->theta_true, ddq);
}

/* One classical RK4 step of length h with tau held: q, dq advanced in place. */
static int rk4(double *q, double *dq, const double *tau, double h)
{
    double qs[N], dqs[N], k_dq[4][N], k_ddq[4][N];
    const double c[4] = {0.0, 0.5 * h, 0.5 * h, h};
    int i, j;
    for (j = 0; j < 4; ++j) {
        for (i = 0; i < N; ++i) {
            qs[i] = j == 0 ? q[i] : q[i] + c[j] * k_dq[j - 1][i];
            dqs[i] = j == 0 ? dq[i] : dq[i] + c[j] * k_ddq[j - 1][i];
            k_dq[j][i] = dqs[i];
        }
        if (accel(qs, dqs, tau, k_ddq[j]) != 0) {
            return -1;
        }
    }
    for (i = 0; i < N; ++i) {
        q[i] += h / 6.0 * (k_dq[0][i] + 2.0 * k_dq[1][i] + 2.0 * k_dq[2][i] + k_dq[3][i]);
        dq[i] += h / 6.0 * (k_ddq[0][i] + 2.0 * k_ddq[1][i] + 2.0 * k_ddq[2][i] + k_ddq[3][i]);
    }
    return 0;
}

/* The reference q_d,i(t) = c_i + A_i sin(w_i t + phi_i) and its two derivatives. */
static void reference(double t, double *qd, double *dqd, double *ddqd)
{
    int i;
    for (i = 0; i < N; ++i) {
        const double a = scenario->traj_A[i], w = scenario->traj_w[i];
        const double ph = w * t + scenario->traj_phi[i];
        qd[i] = scenario->traj_c[i] + a * sin(ph);
        dqd[i] = a * w * cos(ph);
        ddqd[i] = -a * w * w * sin(ph);
    }
}

static int diverged(const double *q, const double *dq, const double *tau)
{
    int i;
    for (i = 0; i < N; ++i) {
        if (!(fabs(q[i]) <= scenario->q_limit) || !(fabs(dq[i]) <= scenario->dq_limit)
            || !isfinite(tau[i])) {
            return 1;
        }
    }
    return 0;
}

int main(void)
{
    static ctrl_ctx ctx;
    ctrl_params params;
    const double dt = scenario->dt;
    const long n_steps = (long)floor(scenario->t_end / dt + 0.5);
    const int substeps = (int)scenario->substeps;
    double q[N], dq[N], qd[N], dqd[N], ddqd[N], tau[N];
    double max_e[N] = {0.0}, sum_e2[N] = {0.0}, max_all = 0.0, sum_all = 0.0;
    long k, bad = -1, clamped = 0;
    int i, st;

    if (scenario->integrator != 0.0 || substeps < 1) {
        fprintf(stderr, "this example integrates by RK4; the scenario asks another plant\n");
        return 1;
    }
    CTRL_FN(_default_params)(&params);
    if (CTRL_FN(_init)(&ctx, &params, &bad) != 0) {
        fprintf(stderr, "%s_init: parameter %ld is out of range\n", STR(CTRL), bad);
        return 1;
    }
    for (i = 0; i < N; ++i) {
        q[i] = scenario->q0[i];
        dq[i] = scenario->dq0[i];
    }
    for (k = 0; k <= n_steps; ++k) {
        const double t = (double)k * dt;
        reference(t, qd, dqd, ddqd); /* measured q, dq = the true state (no noise) */
        st = CTRL_FN(_step)(&ctx, q, dq, qd, dqd, ddqd, tau);
        if (st < 0) {
            fprintf(stderr, "%s_step: status %d at t = %.6f s\n", STR(CTRL), st, t);
            return 2;
        }
        clamped += st == 1; /* 1: at least one torque clamped to its limit */
        for (i = 0; i < N; ++i) {
            const double e = q[i] - qd[i];
            max_e[i] = fabs(e) > max_e[i] ? fabs(e) : max_e[i];
            sum_e2[i] += e * e;
        }
        if (diverged(q, dq, tau)) {
            fprintf(stderr, "diverged at t = %.6f s\n", t);
            return 4;
        }
        if (k == n_steps) {
            break;
        }
        for (i = 0; i < substeps; ++i) {
            if (rk4(q, dq, tau, dt / substeps) != 0) {
                fprintf(stderr, "ur5_forward_dynamics failed at t = %.6f s\n", t);
                return 3;
            }
        }
    }
    printf("%s on UR5 with its payload: %ld steps of %g s (%g s), RK4 plant\n", STR(CTRL),
           n_steps + 1, dt, scenario->t_end);
    printf("joint  max|q - q_d| rad      rms(q - q_d) rad\n");
    for (i = 0; i < N; ++i) {
        max_all = max_e[i] > max_all ? max_e[i] : max_all;
        sum_all += sum_e2[i];
        printf("%-5d  %.15e  %.15e\n", i + 1, max_e[i], sqrt(sum_e2[i] / (double)(n_steps + 1)));
    }
    printf("all    %.15e  %.15e\n", max_all, sqrt(sum_all / (double)(N * (n_steps + 1))));
    printf("clamped steps: %ld of %ld\n", clamped, n_steps + 1);
    return 0;
}
