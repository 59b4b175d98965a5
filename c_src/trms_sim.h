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

/* Whether the Real parameter of value reference vr has an analytic sensitivity in
 * trms_simulate_sens: 1 for the *_start states, the sensor offsets and every parameter trms_rhs
 * or trms_outputs reads; 0 for the input delay T_d (it shifts the input in time: no derivative
 * of a held, sampled input exists), the solver settings, the Integer and Boolean parameters. */
int trms_sens_supported(int vr);

/* trms_simulate with forward sensitivities of the outputs with respect to the m <= TRMS_NSENS_MAX
 * parameters vr[0..m-1] (value references, each trms_sens_supported): dy is n x TRMS_NY x m
 * row-major, dy[k][r][j] = d y_r(t[k]) / d p_vr[j]. The state x and S = dx/dtheta (6 x m) are
 * integrated together on the state's steps, dS/dt = df/dx S + df/dtheta (trms_rhs_tangent,
 * trms_advance_companion), from S(t0) = dx0/dtheta (unit columns for the *_start parameters,
 * zero for the rate of a locked axis); dy = dg/dx S + dg/dtheta, plus 1 on psi (phi) for
 * psi_offset (phi_offset). y is exactly trms_simulate's for the same dense flag. Needs the
 * adaptive solver (solver = 0) and no input delay (T_d = 0). */
trms_status trms_simulate_sens(const trms_params *p, size_t n, const double *t, const double *u, int dense,
                               int m, const int *vr, double *y, double *dy, size_t *n_done, trms_solver *s,
                               char *msg, size_t len);

#endif
