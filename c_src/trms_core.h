/* Physics core of the TRMS model: pure functions of (parameters, state, input).
 * No FMI types, no globals, no allocation. */
#ifndef TRMS_CORE_H
#define TRMS_CORE_H

#include "trms_vars.h"

enum { TRMS_NX = 6 };

/* Width of the end stops' onset [rad] (effect end_stop): the contact stiffens from 0 to its
 * stiffness over a few TRMS_STOP_ONSET (docs/model.md, "End stops"). */
#define TRMS_STOP_ONSET 5e-4

/* Positions in the state vector x[]. */
enum {
    TRMS_X_psi = 0,
    TRMS_X_phi = 1,
    TRMS_X_psi_dot = 2,
    TRMS_X_phi_dot = 3,
    TRMS_X_omega_m = 4,
    TRMS_X_omega_t = 5
};

typedef enum trms_status {
    TRMS_OK = 0,
    TRMS_ERR_PARAMETER = 1,  /* a parameter is non-physical */
    TRMS_ERR_SINGULAR = 2,   /* the mass matrix of eqs. (26)-(27) is singular */
    TRMS_ERR_NONFINITE = 3,  /* a state or derivative is NaN or Inf */
    TRMS_ERR_TOLERANCE = 4,  /* the adaptive solver cannot meet the tolerance */
    TRMS_ERR_MAX_STEPS = 5,  /* more than max_steps solver steps in one call */
    TRMS_ERR_ARGUMENT = 6,   /* bad time interval or array argument */
    TRMS_ERR_MEMORY = 7,     /* the input-delay history could not be allocated */
    TRMS_ERR_DELAY_BUFFER = 8 /* more held inputs within T_d than n_delay_max */
} trms_status;

/* Checks every parameter: its min and max of modelDescription.xml (trms_check_bound), the rules
 * a bound cannot express (strict positivity of divisors, Stribeck f_s >= f_c), and positive
 * definiteness of the mass matrix for all psi. On failure writes a message naming the
 * parameter into msg. */
trms_status trms_check_params(const trms_params *p, char *msg, size_t len);

/* TRMS_OK when value is finite and within v's [min, max]; else TRMS_ERR_PARAMETER and a
 * message naming the variable and the bound it breaks. */
trms_status trms_check_bound(const trms_var_info *v, double value, char *msg, size_t len);

/* dx = f(x, u): eqs. (3), (26)-(27) and (30)-(31), or (28)-(29) with full_rotor_dynamics, plus
 * the torques and the input map of the effect catalog (all absent with their default parameters).
 * u is the command reaching the drives at this instant: the input delay is applied by the caller
 * (trms_model.c), the clip to u_max, dead zone and saturation here. */
trms_status trms_rhs(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                     double dx[TRMS_NX]);

/* y = g(x, u): states and motor currents, eq. (3), for the command u reaching the drives. The
 * sensor offsets of the FMU outputs psi, phi are added by trms_model_outputs. */
void trms_outputs(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                  double y[TRMS_NY]);

/* J = d(dx, y)/d(x, u) at (x, u), exact (forward-mode differentiation of trms_rhs and
 * trms_outputs, trms_jacobian.c): rows dx[0..NX-1] then y[0..NY-1] (the sensor offsets are
 * constants), columns x[0..NX-1] then u[0..NU-1], u the command reaching the drives. */
trms_status trms_jacobian(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                          double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU]);

/* Most sensitivity directions trms_rhs_tangent (and trms_simulate_sens) carries at once. */
enum { TRMS_NSENS_MAX = 32 };

/* Forward sensitivities of dx = f(x, u) and y = g(x, u) along n <= TRMS_NSENS_MAX directions,
 * exact (forward mode, trms_jacobian.c): S is NX x n row-major, S[i][j] = dx_i/dtheta_j;
 * slot[vr] is the direction of Real parameter vr (TRMS_VR_*), or -1 when it is held constant
 * (slot = NULL: all constant; an entry >= n is refused, TRMS_ERR_ARGUMENT). Writes dS = df/dx S + df/dtheta (NX x n, the right-hand side of
 * the variational equations) and dY = dg/dx S + dg/dtheta (NY x n; the sensor offsets are added
 * by the caller); either may be NULL. u is held: it has no sensitivity. Piecewise parts take the
 * derivative of the piece the point lies in, as trms_jacobian. Integer and Boolean parameters
 * (full_rotor_dynamics, lock_*) only choose the piece; a selected parameter trms_rhs does not
 * read gets a zero column here (the *_start and *_offset parameters act through the initial
 * state and the outputs; T_d and the solver settings have no derivative, trms_sens.h). */
trms_status trms_rhs_tangent(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                             const double *S, const double u[TRMS_NU], double *dS, double *dY);

/* dS = df/dx S + df/dtheta as trms_rhs_tangent writes it, from the derivative dx = f(x, u) that
 * trms_rhs returned at the same point (a solver's stage has it): the partial derivatives of
 * trms_rhs written out term by term (trms_jacobian.c), with the sparsity of eqs. (26)-(31), at a
 * few times the cost of trms_rhs where the dual-number pass of trms_rhs_tangent costs 10-20 times;
 * the same numbers to rounding (tests/test_sensitivities.py compares the two). slot as for
 * trms_rhs_tangent but not NULL, and not checked here (trms_simulate_sens checks it once); S and
 * dS must not overlap. */
trms_status trms_rhs_sens(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                          const double dx[TRMS_NX], const double *S, const double u[TRMS_NU], double *dS);

/* dY = dg/dx S + dg/dtheta as trms_rhs_tangent writes it (the states' rows are S's, the currents'
 * those of eq. (3)), written out as trms_rhs_sens. dY may start at S (the states' rows in place),
 * no other overlap. */
trms_status trms_outputs_sens(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                              const double *S, const double u[TRMS_NU], double *dY);

/* Initial state from the *_start parameters. */
void trms_initial_state(const trms_params *p, double x[TRMS_NX]);

/* The name and unit of state k and the parameters of the equation that drives it, for messages
 * that must say which part of the model a solver could not follow. */
typedef struct trms_state_info {
    const char *name;
    const char *unit;
    const char *parameters;
} trms_state_info;

const trms_state_info *trms_state_info_of(int k);

#endif
