/* Batch simulation over a sample grid, for fast work from Python (cffi) without the FMI layer. */
#ifndef TRMS_SIM_H
#define TRMS_SIM_H

#include "trms_solver.h"

/* Simulates from the *_start state at t[0] over the grid t[0..n-1] (strictly increasing): u is
 * n x TRMS_NU row-major, u[k] held on [t[k], t[k+1]) (and delayed by T_d, see trms_model.h). y is
 * n x TRMS_NY row-major, the FMU outputs at t[k] once u[k] is set.
 *   dense = 0: steps a trms_model exactly as the FMU does under an FMI master, one solver call
 *              per communication interval (bit-identical to the FMU).
 *   dense = 1: one adaptive pass over each run of intervals with an unchanged input, the states
 *              at the communication points inside it read from the continuous extension
 *              (trms_advance_dense); needs solver = 0 and T_d = 0. The same tolerance, far fewer
 *              steps at short communication intervals.
 * s carries the solver's step proposal and counters in and out. Returns TRMS_OK, or the failing
 * status with msg; *n_done says how many rows are valid (the rest are undefined). */
trms_status trms_simulate(const trms_params *p, size_t n, const double *t, const double *u, int dense,
                          double *y, size_t *n_done, trms_solver *s, char *msg, size_t len);

#endif
