/* Integrators for the TRMS core: adaptive Dormand-Prince 5(4) and fixed-step RK4.
 * Inputs are held constant over [t0, t1]; the solver lands exactly on t1. */
#ifndef TRMS_SOLVER_H
#define TRMS_SOLVER_H

#include "trms_core.h"

typedef struct trms_solver {
    double h;        /* step size proposed for the next call; 0 lets the solver choose */
    long n_steps;    /* accepted steps since the last reset */
    long n_rejected; /* rejected steps since the last reset */
    long n_rhs;      /* right-hand-side evaluations since the last reset */
    double t_reached; /* after a call: the time x is at (t1, or where a failed call stopped) */
} trms_solver;

void trms_solver_reset(trms_solver *s);

/* Advances x from t0 to t1 > t0 with p->solver; s->t_reached = t1. On failure (TRMS_ERR_*, msg
 * says why) x is the state at s->t_reached: the end of the last step the adaptive solver
 * accepted when it ran out of max_steps or step size (a failed step that made some progress),
 * else t0 with x unchanged. */
trms_status trms_advance(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                         double t0, double t1, trms_solver *s, char *msg, size_t len);

/* Advances x from t0 through the grid t_out[0] < ... < t_out[n-1] (all after t0) with u held,
 * in one adaptive Dormand-Prince pass (p->solver must be 0) whose steps are at most h_max long;
 * the state at t_out[k] is written to out + k * stride, from the solver's continuous extension
 * except at t_out[n-1], where the last step lands. x ends at t_out[n-1]. max_steps bounds the
 * steps between two grid points. Fails as trms_advance. */
trms_status trms_advance_dense(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                               const double *t_out, size_t n, double *out, size_t stride, double h_max,
                               trms_solver *s, char *msg, size_t len);

/* A companion of the state, s' = g(x, s) (the variational equations of trms_sens.c), integrated
 * with the state on the same accepted Dormand-Prince steps, by the same tableau and continuous
 * extension; step control sees the state only, and a rejected step costs the companion nothing.
 * The caller owns every buffer (no allocation in the step loop). */
typedef struct trms_companion {
    size_t n;      /* doubles in s */
    double *s;     /* the companion at the start, advanced in place with x */
    double *work;  /* 9 * n doubles: the seven stages, a stage state and the step's end */
    /* ds = g(x, s); dx = f(x) at the same point, the state's stage the solver has computed */
    trms_status (*rhs)(void *ctx, const double x[TRMS_NX], const double dx[TRMS_NX], const double *s, double *ds);
    void *ctx;
    double *out;   /* dense: the companion at t_out[k] goes to out + k * stride */
    size_t stride;
} trms_companion;

/* trms_advance (adaptive solver only) with the companion advanced alongside. A failure of g
 * fails the call (TRMS_ERR_NONFINITE), x and c->s at s->t_reached. */
trms_status trms_advance_companion(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                                   double t1, const trms_companion *c, trms_solver *s, char *msg, size_t len);

/* trms_advance_dense with the companion advanced alongside, its dense values into c->out. */
trms_status trms_advance_dense_companion(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                                         const double *t_out, size_t n, double *out, size_t stride, double h_max,
                                         const trms_companion *c, trms_solver *s, char *msg, size_t len);

#endif
