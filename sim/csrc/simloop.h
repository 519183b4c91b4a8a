/*
 * armdyn closed-loop simulation in C: the true arm (RK4 or semi-implicit Euler, true parameters), a control law
 * sampled with a zero-order hold, and logging into caller-provided arrays. Laws: Spong's
 * robust adaptive law (adaptation gain L fixed or from the fuzzy controller of Table 1),
 * and the baselines Slotine-Li adaptive control, computed torque and PD plus gravity
 * compensation with the nominal parameters (docs/controller.md, "Baselines").
 *
 * The dynamics come from an armdyn-generated library through function pointers
 * (NAME_regressor, NAME_regressor_transpose, NAME_mass_matrix, NAME_torque,
 * NAME_forward_dynamics), so one compiled loop serves every model.
 * The Python side is sim/simloop.py; sim/reference.py is the same loop in numpy.
 */
#ifndef ARMDYN_SIMLOOP_H
#define ARMDYN_SIMLOOP_H

#include <stddef.h>

#include "fuzzy.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Y(q, dq, v, a), row-major (n, p). Returns 0 on success. */
typedef int (*armdyn_regressor_fn)(const double *q, const double *dq, const double *v,
                                   const double *a, double *Y);
/** w = Y(q, dq, v, a)^T r, (p), in O(n) without forming Y. */
typedef int (*armdyn_regressor_transpose_fn)(const double *q, const double *dq,
                                             const double *v, const double *a,
                                             const double *r, double *w);
/** ddq = M(q)^-1 (tau - C(q, dq) dq - G(q)); returns 0, -3 (ARMDYN_FD_NOT_PD) when M(q; theta)
 *  is not positive definite, another non-zero value on other failures. */
typedef int (*armdyn_forward_dynamics_fn)(const double *q, const double *dq,
                                          const double *tau, const double *theta,
                                          double *ddq);
enum { ARMDYN_FD_NOT_PD = -3 };
/** M(q; theta), row-major (n, n). */
typedef int (*armdyn_mass_fn)(const double *q, const double *theta, double *M);
/** tau = M a + C(q, dq) v + G (the O(n) recursion). */
typedef int (*armdyn_torque_fn)(const double *q, const double *dq, const double *v,
                                const double *a, const double *theta, double *tau);

/** Controller kinds (sim.config.CONTROLLERS maps names to these). */
enum { ARMDYN_CTRL_NONE = 0, ARMDYN_CTRL_ROBUST = 1, ARMDYN_CTRL_SLOTINE_LI = 2,
       ARMDYN_CTRL_COMPUTED_TORQUE = 3, ARMDYN_CTRL_PD_GRAVITY = 4 };
/** Plant integrators (sim.config.INTEGRATORS): classical RK4 (four evaluations of the
 *  dynamics per substep), or semi-implicit (symplectic) Euler (one evaluation:
 *  dq += h ddq(q, dq), then q += h dq). */
enum { ARMDYN_INT_RK4 = 0, ARMDYN_INT_SEMI_IMPLICIT_EULER = 1 };
/** Adaptation gain kinds. */
enum { ARMDYN_GAIN_FIXED = 0, ARMDYN_GAIN_FUZZY = 1 };
/** Fuzzy axes modes, in the order of sim.fuzzy.AXES_MODES. */
enum { ARMDYN_AXES_ERROR_RATE = 0, ARMDYN_AXES_ERROR_R = 1, ARMDYN_AXES_E1_E2 = 2,
       ARMDYN_AXES_MAX_MEAN = 3 };

/** Status codes of armdyn_sim_run. */
enum { ARMDYN_SIM_OK = 0, ARMDYN_SIM_DIVERGED = 1, ARMDYN_SIM_MODEL_ERROR = 2,
       ARMDYN_SIM_NOT_PD = 3, ARMDYN_SIM_BAD_ARGS = 4, ARMDYN_SIM_NO_MEMORY = 5 };

/** One run. Arrays are borrowed (not copied); units SI (rad, rad/s, N m, s). */
typedef struct armdyn_sim {
    int n;                      /* joints */
    int p;                      /* parameters */
    armdyn_regressor_fn regressor;
    armdyn_mass_fn mass_matrix;
    armdyn_torque_fn torque;
    armdyn_forward_dynamics_fn forward_dynamics; /* the plant */
    armdyn_regressor_transpose_fn regressor_transpose; /* or NULL (a folder derived before
                                   it existed): Y^T r and Y theta from NAME_regressor */
    const double *theta_true;   /* (p) the plant's parameters */
    const double *theta0;       /* (p) the controller's nominal parameters */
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
    const double *Kd;           /* (n, n) K_D, row-major, symmetric positive definite, N m s/rad */
    const double *Lam;          /* (n) diagonal of Lambda, 1/s */
    double rho0;                /* initial bound estimate */
    double eps0;                /* initial boundary layer */
    double eps_k;               /* eps decay rate k, 1/s */
    double eps_min;             /* boundary layer floor (>= 0) */
    int gain;                   /* ARMDYN_GAIN_* */
    double L;                   /* fixed adaptation gain */
    armdyn_fuzzy fuzzy;         /* rule table (fuzzy gain) */
    int axes;                   /* ARMDYN_AXES_* */
    double e_max, de_max, f_lam, L_min, L_max;  /* sim.fuzzy.FuzzyConfig */
    const double *tau_max;      /* (n) torque limits, or NULL for none */
    const double *noise;        /* (n_steps + 1, 2n) added to measured (q, dq), or NULL */
    double q_limit;             /* divergence: |q_i| > q_limit rad */
    double dq_limit;            /* divergence: |dq_i| > dq_limit rad/s */
    const double *gamma;        /* (p) diagonal of Gamma (Slotine-Li), or NULL for others */
    int integrator;             /* ARMDYN_INT_* */
    double layer_room;          /* > 0: the layer guard of Spong's law, eps used at a sample
                                   >= rho_hat^2 |L0^-1 Y|_F^2 / layer_room with M0 = L0 L0^T
                                   the nominal M(q) (docs/controller.md); 0: off */
    double kd_mass;             /* >= 0, 1/s: K_D used at a sample is Kd + kd_mass M0(qm), the
                                   nominal mass matrix at the measured q (0: Kd alone) */
} armdyn_sim;

/** Logs, each with n_steps + 1 rows; sample k is at t_k = k dt, tau[k] is held on
 *  [t_k, t_k+1), L[k], rho_hat[k], eps[k], theta_hat[k] are the values used at t_k
 *  (L, rho_hat and eps are 0 for the laws that have none; eps is the guarded one when the
 *  layer guard raised it). */
typedef struct armdyn_sim_log {
    double *q;        /* (n_steps + 1, n) true state */
    double *dq;       /* (n_steps + 1, n) */
    double *tau;      /* (n_steps + 1, n) */
    double *L;        /* (n_steps + 1) */
    double *rho_hat;  /* (n_steps + 1) */
    double *eps;      /* (n_steps + 1) */
    double *theta_hat; /* (n_steps + 1, p) Slotine-Li's estimate, or NULL (not logged) */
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
