/* The Jacobian of the right-hand side and of the outputs, d(dx, y)/d(x, u), exact: forward-mode
 * differentiation of the same expressions trms_core.c evaluates. Every intermediate carries its
 * value and its gradient with respect to the knowns k = (x[0..5], u_m, u_t); each operation
 * applies its derivative rule (sum, product, quotient, chain rule). Where trms_rhs is
 * piecewise (the clip, dead zone and saturation of the drive command, the sign-switched
 * coefficients, |w|) the derivative is that of the piece the point lies in, as trms_rhs
 * evaluates that piece. Pure: no FMI types, no globals, no allocation.
 * tests/test_directional_derivatives.py checks it against central differences of trms_rhs. */
#include "trms_core.h"

#include <math.h>
#include <string.h>

enum { K = TRMS_NX + TRMS_NU };

typedef struct {
    double v;    /* value */
    double d[K]; /* gradient with respect to the knowns */
} dual;

static dual cst(double v)
{
    dual r;
    r.v = v;
    memset(r.d, 0, sizeof r.d);
    return r;
}

static dual known(double v, int k)
{
    dual r = cst(v);
    r.d[k] = 1.0;
    return r;
}

static dual add(dual a, dual b)
{
    a.v += b.v;
    for (int k = 0; k < K; ++k) a.d[k] += b.d[k];
    return a;
}

static dual sub(dual a, dual b)
{
    a.v -= b.v;
    for (int k = 0; k < K; ++k) a.d[k] -= b.d[k];
    return a;
}

static dual scale(dual a, double c)
{
    a.v *= c;
    for (int k = 0; k < K; ++k) a.d[k] *= c;
    return a;
}

static dual mul(dual a, dual b)
{
    dual r;
    r.v = a.v * b.v;
    for (int k = 0; k < K; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
    return r;
}

static dual quotient(dual a, dual b)
{
    dual r;
    r.v = a.v / b.v;
    for (int k = 0; k < K; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) / b.v;
    return r;
}

/* f(a) with f(a.v) = value and f'(a.v) = slope: the chain rule */
static dual apply(dual a, double value, double slope)
{
    a.v = value;
    for (int k = 0; k < K; ++k) a.d[k] *= slope;
    return a;
}

static dual d_sin(dual a) { return apply(a, sin(a.v), cos(a.v)); }
static dual d_cos(dual a) { return apply(a, cos(a.v), -sin(a.v)); }
static dual d_abs(dual a) { return apply(a, fabs(a.v), a.v >= 0.0 ? 1.0 : -1.0); }
static dual cube(dual a) { return apply(a, a.v * a.v * a.v, 3.0 * a.v * a.v); }

/* w*|w|, the speed law of thrust, torque and drag: slope 2|w| */
static dual signed_square(dual w) { return apply(w, w.v * fabs(w.v), 2.0 * fabs(w.v)); }

/* ---- the pieces of trms_core.c, differentiated ---------------------------------------- */

static dual clip(dual u, double u_max)
{
    return u.v > u_max ? cst(u_max) : (u.v < -u_max ? cst(-u_max) : u);
}

static dual dead_zone(dual u, double u_dz)
{
    if (!(fabs(u.v) - u_dz > 0.0)) {
        return cst(copysign(0.0, u.v));
    }
    return add(u, cst(u.v >= 0.0 ? -u_dz : u_dz)); /* sign(u)*(|u| - u_dz) */
}

static dual drive_command(dual u, double u_max, double u_dz, double u_sat)
{
    const dual v = dead_zone(clip(u, u_max), u_dz);
    return u_sat > 0.0 ? clip(v, u_sat) : v;
}

static double by_sign(double w, double c_pos, double c_neg)
{
    return w >= 0.0 ? c_pos : c_neg;
}

static dual coulomb(double f_c, dual q, double v_c)
{
    const double t = tanh(q.v / v_c);
    return apply(q, f_c * t, f_c * (1.0 - t * t) / v_c);
}

static dual stribeck(double f_s, double f_c, double v_s, dual q, double v_c)
{
    if (!(f_s > 0.0)) {
        return cst(0.0);
    }
    const double r = q.v / v_s, e = exp(-r * r), t = tanh(q.v / v_c);
    return apply(q, (f_s - f_c) * e * t, (f_s - f_c) * (e * (-2.0 * r / v_s) * t + e * (1.0 - t * t) / v_c));
}

/* end_stop of trms_core.c: the smooth penetration s*softplus(x/s), s = TRMS_STOP_ONSET, has the
 * slope 1/(1 + exp(-x/s)), and the damping factor max(0, 1 + c*d_dot) the derivative of the piece
 * the point lies in, as trms_rhs evaluates that piece */
static dual penetration(dual overshoot)
{
    const double x = overshoot.v / TRMS_STOP_ONSET;
    const double value = TRMS_STOP_ONSET * (fmax(x, 0.0) + log1p(exp(-fabs(x))));
    const double slope = x >= 0.0 ? 1.0 / (1.0 + exp(-x)) : exp(x) / (1.0 + exp(x));
    return apply(overshoot, value, slope);
}

static dual damped(dual d, dual rate, double c)
{
    const dual f = add(cst(1.0), scale(rate, c));
    return f.v > 0.0 ? mul(d, f) : cst(0.0);
}

static dual end_stop(dual q, dual q_dot, double q_min, double q_max, double k, double c)
{
    const dual above = damped(penetration(add(q, cst(-q_max))), q_dot, c);
    const dual below = damped(penetration(sub(cst(q_min), q)), scale(q_dot, -1.0), c);
    return scale(sub(below, above), k);
}

static dual with_end_stop(dual force, dual q, dual q_dot, double q_min, double q_max, double k, double c)
{
    return k > 0.0 ? add(force, end_stop(q, q_dot, q_min, q_max, k, c)) : force;
}

static dual lin2(double a, dual x, double b, dual y) { return add(scale(x, a), scale(y, b)); }

trms_status trms_jacobian(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                          double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU])
{
    dual X[TRMS_NX], U[TRMS_NU];
    for (int k = 0; k < TRMS_NX; ++k) X[k] = known(x[k], k);
    for (int k = 0; k < TRMS_NU; ++k) U[k] = known(u[k], TRMS_NX + k);
    const dual psi = X[TRMS_X_psi], phi = X[TRMS_X_phi], psi_dot = X[TRMS_X_psi_dot], phi_dot = X[TRMS_X_phi_dot];
    const dual w_m = X[TRMS_X_omega_m], w_t = X[TRMS_X_omega_t];
    const dual s = d_sin(psi), c = d_cos(psi), s2 = d_sin(scale(psi, 2.0));
    const dual w_m2 = signed_square(w_m), w_t2 = signed_square(w_t);

    /* eq. (3) */
    const dual u_m = drive_command(U[TRMS_U_u_m], p->u_max, p->u_dz_m, p->u_sat_m);
    const dual u_t = drive_command(U[TRMS_U_u_t], p->u_max, p->u_dz_t, p->u_sat_t);
    const dual i_m = scale(lin2(p->k_um, u_m, -p->k_vm, w_m), 1.0 / p->R_m);
    const dual i_t = scale(lin2(p->k_ut, u_t, -p->k_vt, w_t), 1.0 / p->R_t);
    const double i_psi = p->full_rotor_dynamics ? p->I_psi - p->I_t1 : p->I_psi;
    const double i_c = p->full_rotor_dynamics ? p->I_c - p->I_m1 : p->I_c;

    /* eqs. (30)-(31), (24)-(25) */
    const dual Q_m = sub(sub(sub(scale(i_m, p->k_tm), scale(w_m, p->f_vm)),
                             scale(w_m2, by_sign(w_m.v, p->C_Qm_pos, p->C_Qm_neg))), coulomb(p->f_cm, w_m, p->v_c));
    const dual Q_t = sub(sub(sub(scale(i_t, p->k_tt), scale(w_t, p->f_vt)), scale(w_t2, p->C_Qt)),
                         coulomb(p->f_ct, w_t, p->v_c));
    /* thrusts less the inflow loss */
    const dual T_m = sub(scale(w_m2, by_sign(w_m.v, p->C_Tm_pos, p->C_Tm_neg)),
                         scale(mul(d_abs(w_m), psi_dot), p->k_inm * p->l_m));
    const dual T_t = sub(scale(w_t2, by_sign(w_t.v, p->C_Tt_pos, p->C_Tt_neg)),
                         scale(mul(mul(d_abs(w_t), phi_dot), c), p->k_int * p->l_t));

    const dual d_phi = add(phi, cst(-p->phi_0));
    const dual d_psi = add(psi, cst(-atan2(-p->G_s, -p->G_c)));
    dual F_psi = sub(scale(T_m, p->l_m), scale(w_t2, p->C_Rt));
    F_psi = sub(F_psi, add(scale(psi_dot, p->f_vpsi), coulomb(p->f_cpsi, psi_dot, p->v_c)));
    F_psi = sub(F_psi, scale(signed_square(psi_dot), p->c_dpsi));
    F_psi = sub(F_psi, stribeck(p->f_spsi, p->f_cpsi, p->v_spsi, psi_dot, p->v_c));
    F_psi = sub(F_psi, scale(cube(d_psi), p->C_psi3));
    F_psi = add(F_psi, add(add(lin2(p->g_psi_psi, psi, p->g_psi_sinpsi, s), lin2(p->g_psi_cospsi, c, p->g_psi_psidot, psi_dot)),
                           lin2(p->g_psi_psidot3, cube(psi_dot), p->g_psi_phi, phi)));
    dual F_phi = sub(scale(mul(T_t, c), p->l_t), scale(mul(w_m2, c), by_sign(w_m.v, p->C_Rm_pos, p->C_Rm_neg)));
    F_phi = sub(F_phi, add(scale(phi_dot, p->f_vphi), coulomb(p->f_cphi, phi_dot, p->v_c)));
    F_phi = sub(F_phi, add(scale(d_phi, p->C_c), scale(signed_square(phi_dot), p->c_dphi)));
    F_phi = sub(F_phi, stribeck(p->f_sphi, p->f_cphi, p->v_sphi, phi_dot, p->v_c));
    F_phi = sub(F_phi, scale(cube(d_phi), p->C_c3));
    F_phi = add(F_phi, add(add(lin2(p->g_phi_phi, phi, p->g_phi_sinphi, d_sin(phi)),
                               lin2(p->g_phi_cosphi, d_cos(phi), p->g_phi_phidot, phi_dot)),
                           lin2(p->g_phi_phidot3, cube(phi_dot), p->g_phi_psi, psi)));
    F_psi = with_end_stop(F_psi, psi, psi_dot, p->psi_min, p->psi_max, p->k_stop_psi, p->c_stop);
    F_phi = with_end_stop(F_phi, phi, phi_dot, p->phi_min, p->phi_max, p->k_stop_phi, p->c_stop);

    /* eqs. (26)-(27) without the accelerations */
    const dual g_psi = add(sub(sub(lin2(p->G_c, s, -p->G_s, c), scale(mul(mul(phi_dot, phi_dot), s2), 0.5 * p->I_c)),
                               scale(mul(mul(phi_dot, w_m), s), p->I_m1)), F_psi);
    const dual psi_dot2 = mul(psi_dot, psi_dot);
    const dual g_phi = add(add(add(sub(scale(mul(psi_dot2, c), p->H_s), scale(mul(psi_dot2, s), p->H_c)),
                                   scale(mul(mul(s2, phi_dot), psi_dot), p->I_c)),
                               scale(mul(mul(w_m, psi_dot), s), p->I_m1)), F_phi);
    const dual gyro_m = p->full_rotor_dynamics ? scale(mul(mul(phi_dot, psi_dot), s), p->I_m1) : cst(0.0);
    const dual b_psi = sub(g_psi, Q_t);
    const dual b_phi = sub(g_phi, mul(c, add(Q_m, gyro_m)));
    const dual h = lin2(p->H_c, c, p->H_s, s);
    const dual a_phi = add(cst(p->I_phi), scale(mul(c, c), i_c));
    const dual det = sub(scale(a_phi, i_psi), mul(h, h));
    if (!(det.v > 0.0)) {
        return TRMS_ERR_SINGULAR;
    }
    dual psi_ddot, phi_ddot;
    if (p->lock_psi || p->lock_phi) {
        psi_ddot = p->lock_psi ? cst(0.0) : scale(b_psi, 1.0 / i_psi);
        phi_ddot = p->lock_phi ? cst(0.0) : quotient(b_phi, a_phi);
    } else {
        psi_ddot = quotient(add(mul(a_phi, b_psi), mul(h, b_phi)), det);
        phi_ddot = quotient(add(mul(h, b_psi), scale(b_phi, i_psi)), det);
    }
    dual dx[TRMS_NX];
    dx[TRMS_X_psi] = psi_dot;
    dx[TRMS_X_phi] = phi_dot;
    dx[TRMS_X_psi_dot] = psi_ddot;
    dx[TRMS_X_phi_dot] = phi_ddot;
    if (p->full_rotor_dynamics) {
        dx[TRMS_X_omega_m] = sub(scale(add(Q_m, gyro_m), 1.0 / p->I_m1), mul(phi_ddot, c)); /* eq. (28) */
        dx[TRMS_X_omega_t] = sub(scale(Q_t, 1.0 / p->I_t1), psi_ddot);                       /* eq. (29) */
    } else {
        dx[TRMS_X_omega_m] = scale(Q_m, 1.0 / p->I_m1); /* eq. (30) */
        dx[TRMS_X_omega_t] = scale(Q_t, 1.0 / p->I_t1); /* eq. (31) */
    }
    /* the outputs of trms_outputs: the states, then the currents */
    dual y[TRMS_NY];
    for (int k = 0; k < TRMS_NX; ++k) y[k] = X[k];
    y[TRMS_Y_i_m] = i_m;
    y[TRMS_Y_i_t] = i_t;
    for (int r = 0; r < TRMS_NX + TRMS_NY; ++r) {
        const dual *row = r < TRMS_NX ? &dx[r] : &y[r - TRMS_NX];
        for (int k = 0; k < K; ++k) {
            if (!isfinite(row->d[k])) {
                return TRMS_ERR_NONFINITE;
            }
            J[r][k] = row->d[k];
        }
    }
    return TRMS_OK;
}
