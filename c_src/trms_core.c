#include "trms_core.h"

#include <math.h>
#include <stdio.h>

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

/* eq. (3): L_m di/dt is dropped because c_e = L/R is 1e-4 s against c_m of seconds (eq. (2)). */
static void motor_currents(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                           double *i_m, double *i_t)
{
    *i_m = (p->k_um * clip(u[TRMS_U_u_m], p->u_max) - p->k_vm * x[TRMS_X_omega_m]) / p->R_m;
    *i_t = (p->k_ut * clip(u[TRMS_U_u_t], p->u_max) - p->k_vt * x[TRMS_X_omega_t]) / p->R_t;
}

void trms_initial_state(const trms_params *p, double x[TRMS_NX])
{
    x[TRMS_X_psi] = p->psi_start;
    x[TRMS_X_phi] = p->phi_start;
    x[TRMS_X_psi_dot] = p->psi_dot_start;
    x[TRMS_X_phi_dot] = p->phi_dot_start;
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

    /* Rotor shaft torques: right-hand sides of eqs. (30)-(31), generalised forces (24)-(25). */
    const double Q_m = p->k_tm * i_m - p->f_vm * w_m - by_sign(w_m, p->C_Qm_pos, p->C_Qm_neg) * w_m2;
    const double Q_t = p->k_tt * i_t - p->f_vt * w_t - p->C_Qt * w_t2;

    /* eq. (22), and eq. (23) whose C_phi, C_phi0 are the f_vphi, f_cphi of eq. (27). */
    const double F_psi = by_sign(w_m, p->C_Tm_pos, p->C_Tm_neg) * w_m2 * p->l_m - p->C_Rt * w_t2
                         - p->f_vpsi * psi_dot - coulomb(p->f_cpsi, psi_dot, p->v_c);
    const double F_phi = by_sign(w_t, p->C_Tt_pos, p->C_Tt_neg) * w_t2 * p->l_t * c
                         - by_sign(w_m, p->C_Rm_pos, p->C_Rm_neg) * w_m2 * c
                         - p->f_vphi * phi_dot - coulomb(p->f_cphi, phi_dot, p->v_c)
                         - p->C_c * (phi - p->phi_0);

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
    const double psi_ddot = (a_phi * b_psi + h * b_phi) / det;
    const double phi_ddot = (h * b_psi + a_psi * b_phi) / det;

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

static trms_status check_all(const named *v, size_t n, int positive, char *msg, size_t len)
{
    for (size_t k = 0; k < n; ++k) {
        if (!isfinite(v[k].value)) {
            return fail(msg, len, "is not finite", v[k].name, v[k].value);
        }
        if (positive > 0 && !(v[k].value > 0.0)) {
            return fail(msg, len, "must be positive", v[k].name, v[k].value);
        }
        if (positive == 0 && v[k].value < 0.0) {
            return fail(msg, len, "must not be negative", v[k].name, v[k].value);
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
    const named positive[] = {
        NAMED(I_m1), NAMED(I_t1), NAMED(I_psi), NAMED(I_phi), NAMED(l_m), NAMED(l_t),
        NAMED(R_m), NAMED(R_t), NAMED(u_max), NAMED(v_c), NAMED(rel_tol), NAMED(abs_tol),
        NAMED(h_fixed),
    };
    const named non_negative[] = {
        NAMED(f_vpsi), NAMED(f_cpsi), NAMED(f_vphi), NAMED(f_cphi), NAMED(f_vm), NAMED(f_vt),
        NAMED(C_Qm_pos), NAMED(C_Qm_neg), NAMED(C_Qt), NAMED(C_c), NAMED(k_vm), NAMED(k_vt),
        NAMED(k_tm), NAMED(k_tt),
    };
    const named finite[] = {
        NAMED(psi_start), NAMED(phi_start), NAMED(psi_dot_start), NAMED(phi_dot_start),
        NAMED(omega_m_start), NAMED(omega_t_start), NAMED(I_c), NAMED(C_Tm_pos), NAMED(C_Tm_neg),
        NAMED(C_Rm_pos), NAMED(C_Rm_neg), NAMED(C_Tt_pos), NAMED(C_Tt_neg), NAMED(C_Rt),
        NAMED(phi_0), NAMED(G_c), NAMED(G_s), NAMED(H_c), NAMED(H_s), NAMED(k_um), NAMED(k_ut),
    };
    trms_status st;
    if ((st = check_all(positive, sizeof positive / sizeof *positive, 1, msg, len)) != TRMS_OK ||
        (st = check_all(non_negative, sizeof non_negative / sizeof *non_negative, 0, msg, len)) != TRMS_OK ||
        (st = check_all(finite, sizeof finite / sizeof *finite, -1, msg, len)) != TRMS_OK) {
        return st;
    }
    if (!(p->rel_tol < 1.0)) {
        return fail(msg, len, "must be below 1", "rel_tol", p->rel_tol);
    }
    if (p->solver != 0 && p->solver != 1) {
        return fail(msg, len, "must be 0 (Dormand-Prince 5(4)) or 1 (RK4)", "solver", p->solver);
    }
    if (p->max_steps < 1) {
        return fail(msg, len, "must be at least 1", "max_steps", p->max_steps);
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
