#include "trms_sim.h"

#include <math.h>
#include <stdio.h>

trms_status trms_simulate(const trms_params *p, size_t n, const double *t, const double *u,
                          double *y, size_t *n_done, trms_solver *s, char *msg, size_t len)
{
    double x[TRMS_NX];
    *n_done = 0;
    trms_status st = trms_check_params(p, msg, len);
    if (st != TRMS_OK) {
        return st;
    }
    trms_initial_state(p, x);
    for (size_t k = 0; k < n; ++k) {
        const double *uk = u + k * TRMS_NU;
        for (int j = 0; j < TRMS_NU; ++j) {
            if (!isfinite(uk[j])) {
                snprintf(msg, len, "input %d at sample %zu is not finite", j, k);
                return TRMS_ERR_ARGUMENT;
            }
        }
        if (k > 0) {
            st = trms_advance(p, x, u + (k - 1) * TRMS_NU, t[k - 1], t[k], s, msg, len);
            if (st != TRMS_OK) {
                return st;
            }
        }
        trms_outputs(p, x, uk, y + k * TRMS_NY);
        *n_done = k + 1;
    }
    return TRMS_OK;
}
