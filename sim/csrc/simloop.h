/*
 * armdyn closed-loop simulation in C: the true arm (RK4 or semi-implicit Euler, true
 * parameters), a generated controller sampled with a zero-order hold, and logging into
 * caller-provided arrays.
 *
 * The plant is an armdyn-generated NAME_forward_dynamics and the law a generated
 * controller's NAME_LAW_step (controller/, docs/controller.md), both through function
 * pointers, so one compiled loop serves every model and every law: the step simulated is
 * the step that runs on the robot. The Python side is sim/simloop.py; tests/reference_loop.py
 * is the same loop in numpy with the numpy oracle laws.
 */
#ifndef ARMDYN_SIMLOOP_H
#define ARMDYN_SIMLOOP_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)); returns 0, -3 (ARMDYN_FD_NOT_PD) when M(q; theta)
 *  is not positive definite, another non-zero value on other failures. */
typedef int (*armdyn_forward_dynamics_fn)(const double *q, const double *dq,
                                          const double *tau, const double *theta,
                                          double *ddq);
enum { ARMDYN_FD_NOT_PD = -3 };

/** A generated controller's NAME_LAW_step_v (controller/emit.py): tau from the measured state
 *  and the reference; advances the law's state; returns 0, 1 (a torque clamped) or < 0. */
typedef int (*armdyn_law_step_fn)(void *ctx, const double *q, const double *dq,
                                  const double *q_d, const double *dq_d, const double *ddq_d,
                                  double *tau);
/** NAME_LAW_monitor_v (out: L, rho_hat, eps_used, |w| of the last step) and
 *  NAME_LAW_state_v (out: the law's state). */
typedef void (*armdyn_law_read_fn)(const void *ctx, double *out);
enum { ARMDYN_LAW_MONITOR = 4 };

/** Controller kinds: free motion (tau = 0), or the generated law given below. */
enum { ARMDYN_CTRL_NONE = 0, ARMDYN_CTRL_LAW = 1 };
/** Plant integrators (sim.config.INTEGRATORS): classical RK4 (four evaluations of the
 *  dynamics per substep), or semi-implicit (symplectic) Euler (one evaluation:
 *  dq += h ddq(q, dq), then q += h dq). */
enum { ARMDYN_INT_RK4 = 0, ARMDYN_INT_SEMI_IMPLICIT_EULER = 1 };

/** Status codes of armdyn_sim_run. */
enum { ARMDYN_SIM_OK = 0, ARMDYN_SIM_DIVERGED = 1, ARMDYN_SIM_MODEL_ERROR = 2,
       ARMDYN_SIM_NOT_PD = 3, ARMDYN_SIM_BAD_ARGS = 4, ARMDYN_SIM_NO_MEMORY = 5 };

/** One run. Arrays are borrowed (not copied); units SI (rad, rad/s, N m, s). */
typedef struct armdyn_sim {
    int n;                      /* joints */
    int p;                      /* parameters */
    armdyn_forward_dynamics_fn forward_dynamics; /* the plant */
    const double *theta_true;   /* (p) the plant's parameters */
    double dt;                  /* control period, s */
    int substeps;               /* integrator steps per control period */
    long n_steps;               /* control periods; n_steps + 1 samples are logged */
    const double *traj_c;       /* (n) q_d,i = c_i + A_i sin(w_i t + phi_i) */
    const double *traj_A;       /* (n) */
    const double *traj_w;       /* (n) rad/s */
    const double *traj_phi;     /* (n) rad */
    const double *q0;           /* (n) initial state */
    const double *dq0;          /* (n) */
    int controller;             /* ARMDYN_CTRL_* */
    armdyn_law_step_fn law_step; /* the generated controller (ARMDYN_CTRL_LAW) */
    armdyn_law_read_fn law_monitor;
    armdyn_law_read_fn law_state;
    void *law_ctx;              /* its context, initialized by NAME_LAW_init */
    int law_nstate;             /* its state's size (the logged theta_hat's row length) */
    const double *noise;        /* (n_steps + 1, 2n) added to measured (q, dq), or NULL */
    double q_limit;             /* divergence: |q_i| > q_limit rad */
    double dq_limit;            /* divergence: |dq_i| > dq_limit rad/s */
    int integrator;             /* ARMDYN_INT_* */
} armdyn_sim;

/** Logs, each with n_steps + 1 rows; sample k is at t_k = k dt, tau[k] is held on
 *  [t_k, t_k+1), L[k], rho_hat[k], eps[k] are the law's monitor at t_k (0 for the laws that
 *  have none; eps is the guarded one when the layer guard raised it), theta_hat[k] its state
 *  before the step at t_k. */
typedef struct armdyn_sim_log {
    double *q;        /* (n_steps + 1, n) true state */
    double *dq;       /* (n_steps + 1, n) */
    double *tau;      /* (n_steps + 1, n) */
    double *L;        /* (n_steps + 1) */
    double *rho_hat;  /* (n_steps + 1) */
    double *eps;      /* (n_steps + 1) */
    double *theta_hat; /* (n_steps + 1, law_nstate) the law's state, or NULL (not logged) */
    double *qd;       /* (n_steps + 1, n) desired trajectory the law used, or NULL */
    double *dqd;      /* (n_steps + 1, n) or NULL */
} armdyn_sim_log;

/** sizeof(armdyn_sim), sizeof(armdyn_sim_log), so that a foreign caller can check layouts. */
size_t armdyn_sim_sizeof(void);
size_t armdyn_sim_log_sizeof(void);

/** Runs the loop. Returns ARMDYN_SIM_*; *done is the number of samples logged (n_steps + 1
 *  on success; on divergence the last logged sample is the first bad one). */
int armdyn_sim_run(const armdyn_sim *s, armdyn_sim_log *log, long *done);

#ifdef __cplusplus
}
#endif

#endif /* ARMDYN_SIMLOOP_H */
