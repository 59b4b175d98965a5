#include "trms_sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "trms_model.h"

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

/* The loop of an FMI master over trms_model: step to t[k] with u[k-1] held, then hold u[k]. */
trms_status trms_simulate(const trms_params *p, size_t n, const double *t, const double *u,
                          double *y, size_t *n_done, trms_solver *s, char *msg, size_t len)
{
    trms_model m;
    memset(&m, 0, sizeof m);
    m.p = *p;
    m.time = n > 0 ? t[0] : 0.0;
    *n_done = 0;
    trms_status st = trms_model_initialize(&m, msg, len);
    m.solver = *s;
    for (size_t k = 0; k < n && st == TRMS_OK; ++k) {
        const double *uk = u + k * TRMS_NU;
        if ((st = check_input(uk, k, msg, len)) != TRMS_OK ||
            (k > 0 && (st = trms_model_step(&m, t[k], msg, len)) != TRMS_OK)) {
            break;
        }
        memcpy(m.u, uk, sizeof m.u);
        trms_model_outputs(&m, y + k * TRMS_NY);
        *n_done = k + 1;
    }
    *s = m.solver;
    trms_model_free(&m);
    return st;
}
