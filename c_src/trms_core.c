#include "trms_core.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static double clip(double u, double u_max)
{
    return u > u_max ? u_max : (u < -u_max ? -u_max : u);
}

/* Table 2 gives separate coefficients for each sense of rotation; the product C*w*|w| stays
 * continuous and C1 at w = 0 because w*|w| has a double zero there. */
static double by_sign(double w, double c_pos, double c_neg)
{
    return w >= 0.0 ? c_pos : c_neg;
}

/* sgn(q_dot) of eqs. (22)-(23), smoothed so that a free decay comes to rest without chattering:
 * below |q_dot| ~ v_c friction acts as a stiff viscous term f_c/v_c. */
static double coulomb(double f_c, double q_dot, double v_c)
{
    return f_c * tanh(q_dot / v_c);
}

/* Effect input_deadzone: sign(u)*max(|u| - u_dz, 0), the drive does not respond to commands below
 * its breakaway level. Exactly the identity for u_dz = 0. */
static double dead_zone(double u, double u_dz)
{
    return copysign(fmax(fabs(u) - u_dz, 0.0), u);
}

/* Command reaching the motor of eq. (3): the rig's clip to +-u_max, then the effects
 * input_deadzone (amplifier breakaway) and input_saturation (amplifier rail, 0 = off), in the
 * order of the signal chain from the DAQ output to the motor terminals. */
static double drive_command(double u, double u_max, double u_dz, double u_sat)
{
    const double v = dead_zone(clip(u, u_max), u_dz);
    return u_sat > 0.0 ? clip(v, u_sat) : v;
}

/* eq. (3): L_m di/dt is dropped because c_e = L/R is 1e-4 s against c_m of seconds (eq. (2)). */
static void motor_currents(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                           double *i_m, double *i_t)
{
    const double u_m = drive_command(u[TRMS_U_u_m], p->u_max, p->u_dz_m, p->u_sat_m);
    const double u_t = drive_command(u[TRMS_U_u_t], p->u_max, p->u_dz_t, p->u_sat_t);
    *i_m = (p->k_um * u_m - p->k_vm * x[TRMS_X_omega_m]) / p->R_m;
    *i_t = (p->k_ut * u_t - p->k_vt * x[TRMS_X_omega_t]) / p->R_t;
}

/* Effects pitch_quadratic_drag / yaw_quadratic_drag: aerodynamic drag of the beams and shields,
 * a force ~ v^2 at a lever arm, hence a torque c*q_dot*|q_dot| against the motion. */
static double quadratic_drag(double c, double q_dot)
{
    return c * q_dot * fabs(q_dot);
}

/* Effect stribeck_friction: static friction f_s above the Coulomb level f_c of eqs. (22)-(23),
 * fading over the Stribeck velocity v_s, with the same tanh(q_dot/v_c) smoothing of sgn.
 * Absent for f_s = 0 (trms_check_params asks f_s >= f_c otherwise). */
static double stribeck(double f_s, double f_c, double v_s, double q_dot, double v_c)
{
    if (!(f_s > 0.0)) {
        return 0.0;
    }
    const double r = q_dot / v_s;
    return (f_s - f_c) * exp(-r * r) * tanh(q_dot / v_c);
}

/* Effect generic_term: a small library of bases in the states, for structure outside the
 * catalog; each coefficient names what its basis usually stands for (modelDescription.xml). */
static double generic_pitch(const trms_params *p, double psi, double s, double c, double phi, double psi_dot)
{
    return p->g_psi_psi * psi + p->g_psi_sinpsi * s + p->g_psi_cospsi * c
           + p->g_psi_psidot * psi_dot + p->g_psi_psidot3 * psi_dot * psi_dot * psi_dot + p->g_psi_phi * phi;
}

static double generic_yaw(const trms_params *p, double psi, double phi, double phi_dot)
{
    return p->g_phi_phi * phi + p->g_phi_sinphi * sin(phi) + p->g_phi_cosphi * cos(phi)
           + p->g_phi_phidot * phi_dot + p->g_phi_phidot3 * phi_dot * phi_dot * phi_dot + p->g_phi_psi * psi;
}

/* ln(1 + e^x), evaluated without overflow: a smooth max(x, 0) */
static double softplus(double x)
{
    return fmax(x, 0.0) + log1p(exp(-fabs(x)));
}

/* Effect end_stop: a penalty torque of the Hunt-Crossley form, k*d*(1 + c*d_dot), at a
 * penetration d past a stop compressed at the rate d_dot. The penetration is the smooth
 * TRMS_STOP_ONSET*softplus(overshoot/TRMS_STOP_ONSET), so the torque and all its derivatives are
 * continuous: an adaptive solver's error estimate stays valid through a contact (a kink at the
 * onset would let it step across the contact with a wrong estimate), and the torque is below
 * 1e-15 N m once the beam is 20 mrad inside the range. The damping dissipates more at faster
 * impacts, as a rubber bumper does, and max(0, .) keeps it from pulling the beam back onto the
 * stop while it leaves. */
static double end_stop(double q, double q_dot, double q_min, double q_max, double k, double c)
{
    const double above = TRMS_STOP_ONSET * softplus((q - q_max) / TRMS_STOP_ONSET);
    const double below = TRMS_STOP_ONSET * softplus((q_min - q) / TRMS_STOP_ONSET);
    return -k * above * fmax(0.0, 1.0 + c * q_dot) + k * below * fmax(0.0, 1.0 - c * q_dot);
}

/* A generalised force with the end-stop torque of its axis when that axis has stops (k > 0);
 * without, the force itself, unchanged to the bit. */
static double with_end_stop(double force, double q, double q_dot, double q_min, double q_max, double k, double c)
{
    return k > 0.0 ? force + end_stop(q, q_dot, q_min, q_max, k, c) : force;
}

/* The parameters in each state's equation: (26) for pitch, (27) for yaw, (30)-(31) for the
 * rotors, with the torques of the effect catalog. A state's rate is its derivative's, so the
 * angles share the lists of their rates. */
#define PITCH_PARAMETERS "I_psi, f_vpsi, f_cpsi, v_c, c_dpsi, f_spsi, v_spsi, C_psi3, C_Tm_pos, C_Tm_neg, " \
                         "k_inm, l_m, C_Rt, G_c, G_s, H_c, H_s, psi_min, psi_max, k_stop_psi, c_stop, g_psi_* (and those of yaw: eqs. (26)-(27) couple them)"
#define YAW_PARAMETERS "I_phi, I_c, f_vphi, f_cphi, v_c, c_dphi, f_sphi, v_sphi, C_c, C_c3, C_Tt_pos, " \
                       "C_Tt_neg, k_int, l_t, C_Rm_pos, C_Rm_neg, phi_min, phi_max, k_stop_phi, c_stop, g_phi_* (and those of pitch: eqs. (26)-(27) couple them)"
static const trms_state_info STATE_INFO[TRMS_NX] = {
    {"psi", "rad", PITCH_PARAMETERS},
    {"phi", "rad", YAW_PARAMETERS},
    {"psi_dot", "rad/s", PITCH_PARAMETERS},
    {"phi_dot", "rad/s", YAW_PARAMETERS},
    {"omega_m", "rad/s", "I_m1, k_tm, k_vm, k_um, R_m, f_vm, C_Qm_pos, C_Qm_neg, f_cm, v_cr"},
    {"omega_t", "rad/s", "I_t1, k_tt, k_vt, k_ut, R_t, f_vt, C_Qt, f_ct, v_cr"},
};

const trms_state_info *trms_state_info_of(int k)
{
    return &STATE_INFO[k < 0 || k >= TRMS_NX ? 0 : k];
}

void trms_initial_state(const trms_params *p, double x[TRMS_NX])
{
    x[TRMS_X_psi] = p->psi_start;
    x[TRMS_X_phi] = p->phi_start;
    x[TRMS_X_psi_dot] = p->lock_psi ? 0.0 : p->psi_dot_start; /* a clamped axis starts at rest */
    x[TRMS_X_phi_dot] = p->lock_phi ? 0.0 : p->phi_dot_start;
    x[TRMS_X_omega_m] = p->omega_m_start;
    x[TRMS_X_omega_t] = p->omega_t_start;
}

void trms_outputs(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                  double y[TRMS_NY])
{
    y[TRMS_Y_psi] = x[TRMS_X_psi];
    y[TRMS_Y_phi] = x[TRMS_X_phi];
    y[TRMS_Y_psi_dot] = x[TRMS_X_psi_dot];
    y[TRMS_Y_phi_dot] = x[TRMS_X_phi_dot];
    y[TRMS_Y_omega_m] = x[TRMS_X_omega_m];
    y[TRMS_Y_omega_t] = x[TRMS_X_omega_t];
    motor_currents(p, x, u, &y[TRMS_Y_i_m], &y[TRMS_Y_i_t]);
}

/* Pitch and yaw inertias of the 2x2 system. Eliminating the rotor accelerations of the full
 * eqs. (28)-(29) leaves the same system with I_psi - I_t1 and I_c - I_m1. */
static void reduced_inertias(const trms_params *p, double *i_psi, double *i_c)
{
    *i_psi = p->full_rotor_dynamics ? p->I_psi - p->I_t1 : p->I_psi;
    *i_c = p->full_rotor_dynamics ? p->I_c - p->I_m1 : p->I_c;
}

trms_status trms_rhs(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                     double dx[TRMS_NX])
{
    const double psi = x[TRMS_X_psi], phi = x[TRMS_X_phi];
    const double psi_dot = x[TRMS_X_psi_dot], phi_dot = x[TRMS_X_phi_dot];
    const double w_m = x[TRMS_X_omega_m], w_t = x[TRMS_X_omega_t];
    const double s = sin(psi), c = cos(psi), s2 = sin(2.0 * psi);
    const double w_m2 = w_m * fabs(w_m), w_t2 = w_t * fabs(w_t);
    double i_m, i_t, i_psi, i_c;
    motor_currents(p, x, u, &i_m, &i_t);
    reduced_inertias(p, &i_psi, &i_c);

    /* Rotor shaft torques: right-hand sides of eqs. (30)-(31), generalised forces (24)-(25), with
     * the brush/bearing friction the paper neglects at high speed (effect rotor_coulomb_friction).
     * Its sgn is smoothed over v_cr, the rotors' own scale: at the beam's v_c the tail rotor at rest
     * would be a stiff term f_c/(v_c*I_t1) ~ 1e5 1/s, while a rotor creeping below 1 rad/s has no
     * thrust to speak of (C_T*w^2 ~ 1e-5 N). */
    const double Q_m = p->k_tm * i_m - p->f_vm * w_m - by_sign(w_m, p->C_Qm_pos, p->C_Qm_neg) * w_m2
                       - coulomb(p->f_cm, w_m, p->v_cr);
    const double Q_t = p->k_tt * i_t - p->f_vt * w_t - p->C_Qt * w_t2 - coulomb(p->f_ct, w_t, p->v_cr);

    /* Thrusts C_T*w|w| of section 2.2.4, less the blade-element loss k_in*|w|*v of the axial
     * velocity v of each rotor disc, the first components of eqs. (7) and (10) (effect
     * rotor_inflow_thrust_loss): a climbing disc sees a smaller angle of attack. */
    const double T_m = by_sign(w_m, p->C_Tm_pos, p->C_Tm_neg) * w_m2 - p->k_inm * fabs(w_m) * (p->l_m * psi_dot);
    const double T_t = by_sign(w_t, p->C_Tt_pos, p->C_Tt_neg) * w_t2 - p->k_int * fabs(w_t) * (p->l_t * phi_dot * c);

    /* eq. (22), and eq. (23) whose C_phi, C_phi0 are the f_vphi, f_cphi of eq. (27); then the
     * beam torques of the effect catalog, each zero with its default parameters. */
    const double d_phi = phi - p->phi_0;
    /* deflection from the gravity rest angle, where eq. (45) G_c sin - G_s cos = 0 is stable */
    const double d_psi = psi - atan2(-p->G_s, -p->G_c);
    const double F_psi_free = T_m * p->l_m - p->C_Rt * w_t2
                         - p->f_vpsi * psi_dot - coulomb(p->f_cpsi, psi_dot, p->v_c)
                         - quadratic_drag(p->c_dpsi, psi_dot)
                         - stribeck(p->f_spsi, p->f_cpsi, p->v_spsi, psi_dot, p->v_c)
                         - p->C_psi3 * d_psi * d_psi * d_psi /* effect pitch_cubic_stiffness */
                         + generic_pitch(p, psi, s, c, phi, psi_dot);
    const double F_phi_free = T_t * p->l_t * c
                         - by_sign(w_m, p->C_Rm_pos, p->C_Rm_neg) * w_m2 * c
                         - p->f_vphi * phi_dot - coulomb(p->f_cphi, phi_dot, p->v_c)
                         - p->C_c * d_phi
                         - quadratic_drag(p->c_dphi, phi_dot)
                         - stribeck(p->f_sphi, p->f_cphi, p->v_sphi, phi_dot, p->v_c)
                         - p->C_c3 * d_phi * d_phi * d_phi /* effect cable_cubic_stiffness */
                         + generic_yaw(p, psi, phi, phi_dot);
    /* the mechanical end stops of the rig (effect end_stop) */
    const double F_psi = with_end_stop(F_psi_free, psi, psi_dot, p->psi_min, p->psi_max, p->k_stop_psi, p->c_stop);
    const double F_phi = with_end_stop(F_phi_free, phi, phi_dot, p->phi_min, p->phi_max, p->k_stop_phi, p->c_stop);

    /* Terms of eqs. (26) and (27) that hold no acceleration. */
    const double g_psi = p->G_c * s - p->G_s * c - 0.5 * p->I_c * phi_dot * phi_dot * s2
                         - p->I_m1 * phi_dot * w_m * s + F_psi;
    const double g_phi = p->H_s * psi_dot * psi_dot * c - p->H_c * psi_dot * psi_dot * s
                         + p->I_c * s2 * phi_dot * psi_dot + p->I_m1 * w_m * psi_dot * s + F_phi;

    /* Rotor accelerations enter (26)-(27): explicit with (30)-(31); with (28)-(29) they are
     * eliminated, which moves I_t1 and I_m1*cos(psi)^2 into the inertias (reduced_inertias)
     * and leaves the same right-hand sides plus the gyroscopic term of (28). */
    const double gyro_m = p->full_rotor_dynamics ? p->I_m1 * phi_dot * psi_dot * s : 0.0; /* dropped by (30) */
    const double b_psi = g_psi - Q_t;             /* I_t1 * omega_t' = Q_t by eq. (31) */
    const double b_phi = g_phi - c * (Q_m + gyro_m); /* I_m1 * omega_m' = Q_m by eq. (30) */

    /* eqs. (26)-(27) couple psi'' and phi'' through h = H_c cos psi + H_s sin psi. */
    const double h = p->H_c * c + p->H_s * s;
    const double a_psi = i_psi, a_phi = p->I_phi + i_c * c * c;
    const double det = a_psi * a_phi - h * h;
    if (!(det > 0.0)) {
        return TRMS_ERR_SINGULAR;
    }
    /* A clamped axis (the 1-DOF experiments of section 3.5) has its equation balanced by the
     * clamp's reaction: its acceleration is zero and the free axis keeps its own row alone. */
    double psi_ddot, phi_ddot;
    if (p->lock_psi || p->lock_phi) {
        psi_ddot = p->lock_psi ? 0.0 : b_psi / a_psi;
        phi_ddot = p->lock_phi ? 0.0 : b_phi / a_phi;
    } else {
        psi_ddot = (a_phi * b_psi + h * b_phi) / det;
        phi_ddot = (h * b_psi + a_psi * b_phi) / det;
    }

    dx[TRMS_X_psi] = psi_dot;
    dx[TRMS_X_phi] = phi_dot;
    dx[TRMS_X_psi_dot] = psi_ddot;
    dx[TRMS_X_phi_dot] = phi_ddot;
    if (p->full_rotor_dynamics) {
        dx[TRMS_X_omega_m] = (Q_m + gyro_m) / p->I_m1 - phi_ddot * c; /* eq. (28) */
        dx[TRMS_X_omega_t] = Q_t / p->I_t1 - psi_ddot;                /* eq. (29) */
    } else {
        dx[TRMS_X_omega_m] = Q_m / p->I_m1; /* eq. (30) */
        dx[TRMS_X_omega_t] = Q_t / p->I_t1; /* eq. (31) */
    }
    for (int k = 0; k < TRMS_NX; ++k) {
        if (!isfinite(dx[k])) {
            return TRMS_ERR_NONFINITE;
        }
    }
    return TRMS_OK;
}

/* ---- parameter checks ------------------------------------------------------------------- */

typedef struct { const char *name; double value; } named;

static trms_status fail(char *msg, size_t len, const char *what, const char *name, double value)
{
    if (msg && len) {
        snprintf(msg, len, "parameter %s = %g %s", name, value, what);
    }
    return TRMS_ERR_PARAMETER;
}

static trms_status check_positive(const named *v, size_t n, char *msg, size_t len)
{
    for (size_t k = 0; k < n; ++k) {
        if (!(v[k].value > 0.0)) {
            return fail(msg, len, "must be positive", v[k].name, v[k].value);
        }
    }
    return TRMS_OK;
}

trms_status trms_check_bound(const trms_var_info *v, double value, char *msg, size_t len)
{
    const char *what = !isfinite(value) ? "is not finite"
                       : value < v->min ? "is below its minimum"
                       : value > v->max ? "is above its maximum" : NULL;
    if (!what) {
        return TRMS_OK;
    }
    if (msg && len) {
        if (isfinite(value)) {
            snprintf(msg, len, "parameter %s = %.17g %s %.17g (modelDescription.xml)", v->name, value, what,
                     value < v->min ? v->min : v->max);
        } else {
            snprintf(msg, len, "parameter %s = %g %s", v->name, value, what);
        }
    }
    return TRMS_ERR_PARAMETER;
}

/* The parameter's value as a double (Integer parameters are exact in a double). */
static double param_value(const trms_params *p, const trms_var_info *v)
{
    const char *addr = (const char *)p + v->index;
    if (v->kind == TRMS_REAL) {
        double d;
        memcpy(&d, addr, sizeof d);
        return d;
    }
    int i;
    memcpy(&i, addr, sizeof i);
    return (double)i;
}

/* Every Real and Integer parameter against its min and max in modelDescription.xml, the one
 * source of the physical signs and ranges (trms_vars[], generated from it). */
static trms_status check_bounds(const trms_params *p, char *msg, size_t len)
{
    for (int k = 0; k < TRMS_N_VARS; ++k) {
        const trms_var_info *v = &trms_vars[k];
        if (v->causality == TRMS_PARAMETER && v->kind != TRMS_BOOLEAN) {
            const trms_status st = trms_check_bound(v, param_value(p, v), msg, len);
            if (st != TRMS_OK) {
                return st;
            }
        }
    }
    return TRMS_OK;
}

#define NAMED(field) { #field, p->field }

/* det M(psi) = I_psi*(I_phi + I_c c^2) - (H_c c + H_s s)^2 is the quadratic form [c s] A [c s]^T,
 * so its minimum over psi is the smaller eigenvalue of the symmetric 2x2 matrix A. */
static void mass_matrix_margin(const trms_params *p, double *lambda_min, double *psi_worst)
{
    double i_psi, i_c;
    reduced_inertias(p, &i_psi, &i_c);
    const double a11 = i_psi * (p->I_phi + i_c) - p->H_c * p->H_c;
    const double a22 = i_psi * p->I_phi - p->H_s * p->H_s;
    const double a12 = -p->H_c * p->H_s;
    const double mean = 0.5 * (a11 + a22), rad = hypot(0.5 * (a11 - a22), a12);
    *lambda_min = mean - rad;
    /* its eigenvector (a12, lambda_min - a11) is (cos psi, sin psi) at the worst pitch angle */
    *psi_worst = (a12 == 0.0) ? (a11 <= a22 ? 0.0 : 2.0 * atan(1.0)) : atan2(*lambda_min - a11, a12);
}

trms_status trms_check_params(const trms_params *p, char *msg, size_t len)
{
    /* The bounds first: signs and ranges (inertias, lengths, resistances, friction, drag and
     * thrust coefficients >= 0, angles within one turn, the solver settings); then what a bound
     * cannot say. Where a quantity divides (inertias, lengths, resistances, the velocity scales,
     * the tolerances and step), min = 0 is not enough: it must be positive. */
    const named positive[] = {
        NAMED(I_m1), NAMED(I_t1), NAMED(I_psi), NAMED(I_phi), NAMED(l_m), NAMED(l_t),
        NAMED(R_m), NAMED(R_t), NAMED(u_max), NAMED(v_c), NAMED(v_cr), NAMED(rel_tol), NAMED(abs_tol),
        NAMED(h_fixed), NAMED(v_spsi), NAMED(v_sphi),
    };
    trms_status st;
    if ((st = check_bounds(p, msg, len)) != TRMS_OK ||
        (st = check_positive(positive, sizeof positive / sizeof *positive, msg, len)) != TRMS_OK) {
        return st;
    }
    if (!(p->rel_tol < 1.0)) {
        return fail(msg, len, "must be below 1", "rel_tol", p->rel_tol);
    }
    /* Stribeck: a static level below the Coulomb level would make friction grow with speed */
    if (p->f_spsi > 0.0 && p->f_spsi < p->f_cpsi) {
        return fail(msg, len, "must be 0 (off) or at least the Coulomb level f_cpsi", "f_spsi", p->f_spsi);
    }
    if (p->f_sphi > 0.0 && p->f_sphi < p->f_cphi) {
        return fail(msg, len, "must be 0 (off) or at least the Coulomb level f_cphi", "f_sphi", p->f_sphi);
    }
    /* end stops: a range that holds the beam somewhere (an empty one would push from both sides) */
    if (!(p->psi_min < p->psi_max)) {
        return fail(msg, len, "must be below psi_max (end_stop)", "psi_min", p->psi_min);
    }
    if (!(p->phi_min < p->phi_max)) {
        return fail(msg, len, "must be below phi_max (end_stop)", "phi_min", p->phi_min);
    }
    double i_psi, i_c;
    reduced_inertias(p, &i_psi, &i_c);
    if (!(i_psi > 0.0)) {
        return fail(msg, len, "leaves no pitch inertia with full_rotor_dynamics (I_psi - I_t1 <= 0)",
                    "I_t1", p->I_t1);
    }
    double lambda_min, psi_worst;
    mass_matrix_margin(p, &lambda_min, &psi_worst);
    const double scale = i_psi * (p->I_phi + fabs(i_c)) + p->H_c * p->H_c + p->H_s * p->H_s;
    if (!(lambda_min > 1e-12 * scale)) {
        if (msg && len) {
            snprintf(msg, len,
                     "mass matrix of eqs. (26)-(27) is singular: I_psi*(I_phi + I_c*cos(psi)^2) - "
                     "(H_c*cos(psi) + H_s*sin(psi))^2 falls to %g at psi = %g rad "
                     "(I_psi = %g, I_phi = %g, I_c = %g, H_c = %g, H_s = %g%s)",
                     lambda_min, psi_worst, p->I_psi, p->I_phi, p->I_c, p->H_c, p->H_s,
                     p->full_rotor_dynamics ? ", with full_rotor_dynamics" : "");
        }
        return TRMS_ERR_SINGULAR;
    }
    return TRMS_OK;
}
