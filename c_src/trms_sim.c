#include "trms_sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "trms_model.h"

/* Longest step of the dense pass [s]. A step's error estimate sees only its own stages, and the
 * Coulomb layer tanh(q_dot/v_c) is crossed within a velocity change of a few v_c; a cap keeps a
 * step from leaping a velocity reversal and still allows 100 communication points of 1 ms per
 * step where the motion is smooth. */
static const double DENSE_H_MAX = 0.1;

static trms_status check_input(const double u[TRMS_NU], size_t k, char *msg, size_t len)
{
    for (int j = 0; j < TRMS_NU; ++j) {
        if (!isfinite(u[j])) {
            snprintf(msg, len, "input %d at sample %zu is not finite", j, k);
            return TRMS_ERR_ARGUMENT;
        }
    }
    return TRMS_OK;
}

static int same_input(const double *a, const double *b)
{
    for (int j = 0; j < TRMS_NU; ++j) {
        if (a[j] != b[j]) {
            return 0;
        }
    }
    return 1;
}

/* Last sample index j >= k whose interval [t[j], t[j+1]) still holds u[k]: the run of
 * communication intervals one dense pass covers. */
static size_t run_end(const double *u, size_t k, size_t n)
{
    size_t j = k;
    while (j + 2 < n && same_input(u + (j + 1) * TRMS_NU, u + k * TRMS_NU)) {
        ++j;
    }
    return j;
}

/* One dense pass over the intervals k..j: states at t[k+1..j+1] from the continuous extension,
 * written into the rows of y and turned into outputs there with the input set at each point. */
static trms_status dense_run(trms_model *m, const double *t, const double *u, double *y, size_t k, size_t j,
                             char *msg, size_t len)
{
    double *rows = y + (k + 1) * TRMS_NY;
    trms_status st = trms_advance_dense(&m->p, m->x, m->u, t[k], t + k + 1, j - k + 1, rows, TRMS_NY,
                                        DENSE_H_MAX, &m->solver, msg, len);
    if (st != TRMS_OK) {
        return st;
    }
    m->time = t[j + 1];
    for (size_t r = 0; r <= j - k; ++r) {
        double x[TRMS_NX];
        memcpy(x, rows + r * TRMS_NY, sizeof x);
        memcpy(m->u, u + (k + 1 + r) * TRMS_NU, sizeof m->u);
        trms_model_outputs_of(m, x, rows + r * TRMS_NY);
    }
    return TRMS_OK;
}

/* Every input is checked before the first pass, so a bad sample fails before any work. */
static trms_status simulate_dense(trms_model *m, size_t n, const double *t, const double *u, double *y,
                                  size_t *n_done, char *msg, size_t len)
{
    trms_status st = TRMS_OK;
    for (size_t k = 1; k < n && st == TRMS_OK; ++k) {
        st = check_input(u + k * TRMS_NU, k, msg, len);
    }
    for (size_t k = 0, j = 0; k + 1 < n && st == TRMS_OK; k = j + 1) {
        j = run_end(u, k, n);
        if ((st = dense_run(m, t, u, y, k, j, msg, len)) == TRMS_OK) {
            *n_done = j + 2;
        }
    }
    return st;
}

/* The loop of an FMI master over trms_model: step to t[k] with u[k-1] held, then hold u[k]. */
static trms_status simulate_stepwise(trms_model *m, size_t n, const double *t, const double *u, double *y,
                                     size_t *n_done, char *msg, size_t len)
{
    trms_status st = TRMS_OK;
    for (size_t k = 1; k < n && st == TRMS_OK; ++k) {
        const double *uk = u + k * TRMS_NU;
        if ((st = check_input(uk, k, msg, len)) == TRMS_OK && (st = trms_model_step(m, t[k], msg, len)) == TRMS_OK) {
            memcpy(m->u, uk, sizeof m->u);
            trms_model_outputs(m, y + k * TRMS_NY);
            *n_done = k + 1;
        }
    }
    return st;
}

trms_status trms_simulate(const trms_params *p, size_t n, const double *t, const double *u, int dense,
                          double *y, size_t *n_done, trms_solver *s, char *msg, size_t len)
{
    trms_model m;
    memset(&m, 0, sizeof m);
    m.p = *p;
    m.time = n > 0 ? t[0] : 0.0;
    *n_done = 0;
    trms_status st = trms_model_initialize(&m, msg, len);
    if (st == TRMS_OK && dense && (p->solver != 0 || p->T_d > 0.0)) {
        snprintf(msg, len, "dense output needs the adaptive solver (solver = 0) and no input delay (T_d = 0)");
        st = TRMS_ERR_ARGUMENT;
    }
    m.solver = *s;
    if (st == TRMS_OK && n > 0 && (st = check_input(u, 0, msg, len)) == TRMS_OK) {
        memcpy(m.u, u, sizeof m.u);
        trms_model_outputs(&m, y);
        *n_done = 1;
        st = dense ? simulate_dense(&m, n, t, u, y, n_done, msg, len)
                   : simulate_stepwise(&m, n, t, u, y, n_done, msg, len);
    }
    *s = m.solver;
    trms_model_free(&m);
    return st;
}

/* ---- forward sensitivities ------------------------------------------------------------- */

int trms_sens_supported(int vr)
{
    if (vr < 0 || vr >= TRMS_N_VARS) {
        return 0;
    }
    const trms_var_info *v = &trms_vars[vr];
    return v->causality == TRMS_PARAMETER && v->kind == TRMS_REAL && vr != TRMS_VR_T_d && vr != TRMS_VR_rel_tol &&
           vr != TRMS_VR_abs_tol && vr != TRMS_VR_h_fixed;
}

/* The variational equations of the chosen parameters. */
typedef struct sens_context {
    const trms_params *p;
    int slot[TRMS_N_VARS];
    int m;
    const double *u; /* the held input of the current pass */
} sens_context;

/* The variational equations' right-hand side for the companion of the solver, from the state's
 * derivative dx at the same stage (trms_rhs_sens). */
static trms_status sens_rhs(void *ctx, const double x[TRMS_NX], const double dx[TRMS_NX], const double *S, double *dS)
{
    const sens_context *c = ctx;
    return trms_rhs_sens(c->p, c->slot, c->m, x, dx, S, c->u, dS);
}

/* dy = dg/dx S + dg/dtheta at (x, u), written to dy (TRMS_NY x m), with the sensor offsets. */
static trms_status sens_outputs(const sens_context *c, const double x[TRMS_NX], const double *S,
                                const double u[TRMS_NU], const int *vr, double *dy)
{
    const trms_status st = trms_outputs_sens(c->p, c->slot, c->m, x, S, u, dy); /* dy may hold S in its first rows */
    for (int j = 0; j < c->m && st == TRMS_OK; ++j) {
        if (vr[j] == TRMS_VR_psi_offset) dy[TRMS_Y_psi * c->m + j] += 1.0;
        if (vr[j] == TRMS_VR_phi_offset) dy[TRMS_Y_phi * c->m + j] += 1.0;
    }
    return st;
}

/* Chosen parameters: supported, distinct, at most TRMS_NSENS_MAX; S0 = dx0/dtheta. */
static trms_status sens_setup(sens_context *c, const trms_params *p, int m, const int *vr, double *S0,
                              char *msg, size_t len)
{
    c->p = p;
    c->m = m;
    for (int k = 0; k < TRMS_N_VARS; ++k) c->slot[k] = -1;
    if (m < 1 || m > TRMS_NSENS_MAX) {
        snprintf(msg, len, "%d sensitivity parameters: between 1 and %d are possible", m, (int)TRMS_NSENS_MAX);
        return TRMS_ERR_ARGUMENT;
    }
    memset(S0, 0, sizeof(double) * (size_t)(TRMS_NX * m));
    for (int j = 0; j < m; ++j) {
        if (!trms_sens_supported(vr[j])) {
            snprintf(msg, len, "%s has no analytic sensitivity (input delay, solver setting, Integer or Boolean): "
                     "difference it", vr[j] >= 0 && vr[j] < TRMS_N_VARS ? trms_vars[vr[j]].name : "value reference");
            return TRMS_ERR_ARGUMENT;
        }
        if (c->slot[vr[j]] >= 0) {
            snprintf(msg, len, "sensitivity parameter %s given twice", trms_vars[vr[j]].name);
            return TRMS_ERR_ARGUMENT;
        }
        c->slot[vr[j]] = j;
    }
    /* trms_initial_state: x0 is the *_start values, a locked axis's rate is 0 */
    const int starts[TRMS_NX] = {TRMS_VR_psi_start, TRMS_VR_phi_start, TRMS_VR_psi_dot_start,
                                 TRMS_VR_phi_dot_start, TRMS_VR_omega_m_start, TRMS_VR_omega_t_start};
    for (int i = 0; i < TRMS_NX; ++i) {
        const int j = c->slot[starts[i]];
        const int locked = (i == TRMS_X_psi_dot && p->lock_psi) || (i == TRMS_X_phi_dot && p->lock_phi);
        if (j >= 0 && !locked) {
            S0[i * m + j] = 1.0;
        }
    }
    if (p->solver != 0 || p->T_d > 0.0) {
        snprintf(msg, len, "sensitivities need the adaptive solver (solver = 0) and no input delay (T_d = 0)");
        return TRMS_ERR_ARGUMENT;
    }
    return TRMS_OK;
}

/* The stepwise loop of simulate_stepwise, with S carried by the solver's companion. */
static trms_status sens_stepwise(trms_model *md, sens_context *c, trms_companion *comp, size_t n, const double *t,
                                 const double *u, const int *vr, double *y, double *dy, size_t *n_done,
                                 char *msg, size_t len)
{
    const size_t row = (size_t)(TRMS_NY * c->m);
    trms_status st = TRMS_OK;
    for (size_t k = 1; k < n && st == TRMS_OK; ++k) {
        const double *uk = u + k * TRMS_NU;
        c->u = md->u;
        if ((st = check_input(uk, k, msg, len)) == TRMS_OK &&
            (st = trms_advance_companion(&md->p, md->x, md->u, md->time, t[k], comp, &md->solver, msg, len)) == TRMS_OK) {
            md->time = t[k];
            memcpy(md->u, uk, sizeof md->u);
            trms_model_outputs(md, y + k * TRMS_NY);
            if ((st = sens_outputs(c, md->x, comp->s, md->u, vr, dy + k * row)) == TRMS_OK) {
                *n_done = k + 1;
            }
        }
    }
    return st;
}

/* The dense passes of simulate_dense: the states into the rows of y, S into the first rows of dy. */
static trms_status sens_dense(trms_model *md, sens_context *c, trms_companion *comp, size_t n, const double *t,
                              const double *u, const int *vr, double *y, double *dy, size_t *n_done,
                              char *msg, size_t len)
{
    const size_t row = (size_t)(TRMS_NY * c->m);
    trms_status st = TRMS_OK;
    for (size_t k = 1; k < n && st == TRMS_OK; ++k) {
        st = check_input(u + k * TRMS_NU, k, msg, len);
    }
    comp->stride = row;
    for (size_t k = 0, j = 0; k + 1 < n && st == TRMS_OK; k = j + 1) {
        j = run_end(u, k, n);
        c->u = u + k * TRMS_NU;
        comp->out = dy + (k + 1) * row;
        st = trms_advance_dense_companion(&md->p, md->x, c->u, t[k], t + k + 1, j - k + 1, y + (k + 1) * TRMS_NY,
                                          TRMS_NY, DENSE_H_MAX, comp, &md->solver, msg, len);
        for (size_t r = k + 1; r <= j + 1 && st == TRMS_OK; ++r) {
            double x[TRMS_NX];
            memcpy(x, y + r * TRMS_NY, sizeof x);
            memcpy(md->u, u + r * TRMS_NU, sizeof md->u);
            trms_model_outputs_of(md, x, y + r * TRMS_NY);
            st = sens_outputs(c, x, dy + r * row, md->u, vr, dy + r * row);
        }
        if (st == TRMS_OK) {
            md->time = t[j + 1];
            *n_done = j + 2;
        }
    }
    return st;
}

trms_status trms_simulate_sens(const trms_params *p, size_t n, const double *t, const double *u, int dense,
                               int m, const int *vr, double *y, double *dy, size_t *n_done, trms_solver *s,
                               char *msg, size_t len)
{
    trms_model md;
    memset(&md, 0, sizeof md);
    md.p = *p;
    md.time = n > 0 ? t[0] : 0.0;
    *n_done = 0;
    sens_context c;
    double S[TRMS_NX * TRMS_NSENS_MAX], work[9 * TRMS_NX * TRMS_NSENS_MAX];
    trms_status st = trms_model_initialize(&md, msg, len);
    if (st == TRMS_OK) {
        st = sens_setup(&c, &md.p, m, vr, S, msg, len);
    }
    md.solver = *s;
    if (st == TRMS_OK && n > 0 && (st = check_input(u, 0, msg, len)) == TRMS_OK) {
        trms_companion comp = {(size_t)(TRMS_NX * m), S, work, sens_rhs, &c, NULL, 0};
        memcpy(md.u, u, sizeof md.u);
        trms_model_outputs(&md, y);
        if ((st = sens_outputs(&c, md.x, S, md.u, vr, dy)) == TRMS_OK) {
            *n_done = 1;
            st = dense ? sens_dense(&md, &c, &comp, n, t, u, vr, y, dy, n_done, msg, len)
                       : sens_stepwise(&md, &c, &comp, n, t, u, vr, y, dy, n_done, msg, len);
        }
    }
    *s = md.solver;
    trms_model_free(&md);
    return st;
}
