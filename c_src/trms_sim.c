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
