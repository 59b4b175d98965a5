/* The Jacobian of the right-hand side and of the outputs, d(dx, y)/d(x, u), and their tangents
 * along chosen directions of (x, u, parameters), exact: forward-mode differentiation of the
 * same expressions trms_core.c evaluates. Every intermediate carries its value and its gradient
 * with respect to the knowns (the x, u of trms_jacobian; the sensitivity directions of
 * trms_rhs_tangent); each operation applies its derivative rule (sum, product, quotient, chain
 * rule). Every parameter is read through PAR: a constant, or a known when the caller selected it
 * (its partial derivative df/dtheta). Where trms_rhs is piecewise (the clip, dead zone and
 * saturation of the drive command, the sign-switched coefficients, |w|, the effects switched off
 * by a zero parameter) the derivative is that of the piece the point lies in, as trms_rhs
 * evaluates that piece. Pure: no FMI types, no globals, no allocation.
 * tests/test_directional_derivatives.py checks trms_jacobian against central differences of
 * trms_rhs, tests/test_sensitivities.py the parameter derivatives through trms_simulate_sens. */
#include "trms_core.h"

#include <math.h>
#include <string.h>

/* A value and its gradient d[0..n-1] (n = 0: a constant, d unused). The gradients live in an
 * arena the evaluation owns (on the caller's stack), so a dual is small to pass and return and
 * an operation costs what its gradient's length asks, nothing for constants. */
typedef struct arena {
    double *buf;
    size_t used, cap;
    int overflow;      /* more gradient storage asked for than cap: the result is void */
    double spill[TRMS_NSENS_MAX];
} arena;

typedef struct {
    double v;
    int n;
    double *d;
    arena *ar;
} dual;

/* The parameter selection: slot[vr] is the gradient entry of parameter vr, or -1 (a constant). */
typedef struct {
    const trms_params *p;
    const int *slot;
    arena *ar;
} knowns;

static double *take(arena *ar, int n)
{
    if (ar->used + (size_t)n > ar->cap) {
        ar->overflow = 1;
        return ar->spill;
    }
    double *d = ar->buf + ar->used;
    ar->used += (size_t)n;
    return d;
}

static dual cst(double v)
{
    dual r = {v, 0, NULL, NULL};
    return r;
}

static dual known(arena *ar, double v, int k)
{
    dual r = {v, k + 1, take(ar, k + 1), ar};
    memset(r.d, 0, sizeof(double) * (size_t)k);
    r.d[k] = 1.0;
    return r;
}

/* parameter vr of value v: a known when selected */
static dual par(const knowns *kn, double v, int vr)
{
    return kn->slot && kn->slot[vr] >= 0 ? known(kn->ar, v, kn->slot[vr]) : cst(v);
}
#define PAR(name) par(kn, kn->p->name, TRMS_VR_##name)

/* value v, gradient ca * a + cb * b */
static dual combine(double v, double ca, dual a, double cb, dual b)
{
    if (a.n < b.n) { /* a is the shorter: swap, so that b.n <= a.n below */
        const dual t = a;
        const double ct = ca;
        a = b, ca = cb, b = t, cb = ct;
    }
    dual r = {v, a.n, NULL, a.ar};
    if (a.n == 0) {
        return r;
    }
    double *d = r.d = take(r.ar, a.n);
    const double *da = a.d, *db = b.d;
    int k = 0;
    if (b.n == a.n) { /* the common case: both carry every direction */
        for (; k < a.n; ++k) d[k] = ca * da[k] + cb * db[k];
        return r;
    }
    for (; k < b.n; ++k) d[k] = ca * da[k] + cb * db[k];
    for (; k < a.n; ++k) d[k] = ca * da[k];
    return r;
}

/* f(a) with f(a.v) = value and f'(a.v) = slope: the chain rule */
static dual apply(dual a, double value, double slope)
{
    dual r = {value, a.n, NULL, a.ar};
    if (a.n == 0) {
        return r;
    }
    r.d = take(a.ar, a.n);
    for (int k = 0; k < a.n; ++k) r.d[k] = slope * a.d[k];
    return r;
}

static dual add(dual a, dual b) { return combine(a.v + b.v, 1.0, a, 1.0, b); }
static dual sub(dual a, dual b) { return combine(a.v - b.v, 1.0, a, -1.0, b); }
static dual scale(dual a, double c) { return apply(a, a.v * c, c); }
static dual mul(dual a, dual b) { return combine(a.v * b.v, b.v, a, a.v, b); }

static dual quotient(dual a, dual b)
{
    const double q = a.v / b.v;
    return combine(q, 1.0 / b.v, a, -q / b.v, b);
}

static dual d_sin(dual a) { return apply(a, sin(a.v), cos(a.v)); }
static dual d_cos(dual a) { return apply(a, cos(a.v), -sin(a.v)); }
static dual d_abs(dual a) { return apply(a, fabs(a.v), a.v >= 0.0 ? 1.0 : -1.0); }
static dual d_exp(dual a) { const double e = exp(a.v); return apply(a, e, e); }
static dual d_tanh(dual a) { const double t = tanh(a.v); return apply(a, t, 1.0 - t * t); }
static dual cube(dual a) { return apply(a, a.v * a.v * a.v, 3.0 * a.v * a.v); }
static dual neg(dual a) { return scale(a, -1.0); }

/* atan2(y, x): d = (x dy - y dx) / (x^2 + y^2) */
static dual d_atan2(dual y, dual x)
{
    const double r2 = x.v * x.v + y.v * y.v;
    return combine(atan2(y.v, x.v), x.v / r2, y, -y.v / r2, x);
}

/* w*|w|, the speed law of thrust, torque and drag: slope 2|w| */
static dual signed_square(dual w) { return apply(w, w.v * fabs(w.v), 2.0 * fabs(w.v)); }

/* ---- the pieces of trms_core.c, differentiated ---------------------------------------- */

/* clip(u, u_max): u inside, +-u_max (its derivative) when clipped */
static dual clip(dual u, dual u_max)
{
    return u.v > u_max.v ? u_max : (u.v < -u_max.v ? neg(u_max) : u);
}

/* sign(u)*(|u| - u_dz) outside the dead zone, 0 inside */
static dual dead_zone(dual u, dual u_dz)
{
    if (!(fabs(u.v) - u_dz.v > 0.0)) {
        return cst(copysign(0.0, u.v));
    }
    return u.v >= 0.0 ? sub(u, u_dz) : add(u, u_dz);
}

static dual drive_command(dual u, dual u_max, dual u_dz, dual u_sat)
{
    const dual v = dead_zone(clip(u, u_max), u_dz);
    return u_sat.v > 0.0 ? clip(v, u_sat) : v;
}

static dual by_sign(double w, dual c_pos, dual c_neg)
{
    return w >= 0.0 ? c_pos : c_neg;
}

/* f_c * tanh(q / v_c) */
static dual coulomb(dual f_c, dual q, dual v_c)
{
    return mul(f_c, d_tanh(quotient(q, v_c)));
}

/* (f_s - f_c) * exp(-(q/v_s)^2) * tanh(q/v_c); off (and a constant) for f_s = 0 */
static dual stribeck(dual f_s, dual f_c, dual v_s, dual q, dual v_c)
{
    if (!(f_s.v > 0.0)) {
        return cst(0.0);
    }
    const dual r = quotient(q, v_s);
    return mul(mul(sub(f_s, f_c), d_exp(neg(mul(r, r)))), d_tanh(quotient(q, v_c)));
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

static dual damped(dual d, dual rate, dual c)
{
    const dual f = add(cst(1.0), mul(c, rate));
    return f.v > 0.0 ? mul(d, f) : cst(0.0);
}

static dual end_stop(dual q, dual q_dot, dual q_min, dual q_max, dual k, dual c)
{
    const dual above = damped(penetration(sub(q, q_max)), q_dot, c);
    const dual below = damped(penetration(sub(q_min, q)), neg(q_dot), c);
    return mul(k, sub(below, above));
}

static dual with_end_stop(dual force, dual q, dual q_dot, dual q_min, dual q_max, dual k, dual c)
{
    return k.v > 0.0 ? add(force, end_stop(q, q_dot, q_min, q_max, k, c)) : force;
}

static dual lin2(dual a, dual x, dual b, dual y) { return add(mul(a, x), mul(b, y)); }

/* The tangents of dx = f(x, u) (dx may be NULL: outputs only) and y = g(x, u) of trms_core.c. */
static trms_status tangent(const knowns *kn, const dual X[TRMS_NX], const dual U[TRMS_NU], dual *dx, dual y[TRMS_NY])
{
    const trms_params *p = kn->p;
    const dual psi = X[TRMS_X_psi], phi = X[TRMS_X_phi], psi_dot = X[TRMS_X_psi_dot], phi_dot = X[TRMS_X_phi_dot];
    const dual w_m = X[TRMS_X_omega_m], w_t = X[TRMS_X_omega_t];

    /* eq. (3) */
    const dual u_max = PAR(u_max);
    const dual u_m = drive_command(U[TRMS_U_u_m], u_max, PAR(u_dz_m), PAR(u_sat_m));
    const dual u_t = drive_command(U[TRMS_U_u_t], u_max, PAR(u_dz_t), PAR(u_sat_t));
    const dual i_m = quotient(sub(mul(PAR(k_um), u_m), mul(PAR(k_vm), w_m)), PAR(R_m));
    const dual i_t = quotient(sub(mul(PAR(k_ut), u_t), mul(PAR(k_vt), w_t)), PAR(R_t));
    /* the outputs of trms_outputs: the states, then the currents */
    for (int k = 0; k < TRMS_NX; ++k) y[k] = X[k];
    y[TRMS_Y_i_m] = i_m;
    y[TRMS_Y_i_t] = i_t;
    if (!dx) {
        return TRMS_OK;
    }

    const dual s = d_sin(psi), c = d_cos(psi), s2 = d_sin(scale(psi, 2.0));
    const dual w_m2 = signed_square(w_m), w_t2 = signed_square(w_t);
    const dual I_m1 = PAR(I_m1), I_t1 = PAR(I_t1), I_c = PAR(I_c), v_c = PAR(v_c);
    const dual i_psi = p->full_rotor_dynamics ? sub(PAR(I_psi), I_t1) : PAR(I_psi);
    const dual i_c = p->full_rotor_dynamics ? sub(I_c, I_m1) : I_c;

    /* eqs. (30)-(31), (24)-(25) */
    const dual Q_m = sub(sub(sub(mul(PAR(k_tm), i_m), mul(PAR(f_vm), w_m)),
                             mul(by_sign(w_m.v, PAR(C_Qm_pos), PAR(C_Qm_neg)), w_m2)), coulomb(PAR(f_cm), w_m, v_c));
    const dual Q_t = sub(sub(sub(mul(PAR(k_tt), i_t), mul(PAR(f_vt), w_t)), mul(PAR(C_Qt), w_t2)),
                         coulomb(PAR(f_ct), w_t, v_c));
    /* thrusts less the inflow loss */
    const dual l_m = PAR(l_m), l_t = PAR(l_t);
    const dual T_m = sub(mul(by_sign(w_m.v, PAR(C_Tm_pos), PAR(C_Tm_neg)), w_m2),
                         mul(mul(PAR(k_inm), l_m), mul(d_abs(w_m), psi_dot)));
    const dual T_t = sub(mul(by_sign(w_t.v, PAR(C_Tt_pos), PAR(C_Tt_neg)), w_t2),
                         mul(mul(PAR(k_int), l_t), mul(mul(d_abs(w_t), phi_dot), c)));

    const dual G_c = PAR(G_c), G_s = PAR(G_s), H_c = PAR(H_c), H_s = PAR(H_s);
    const dual f_cpsi = PAR(f_cpsi), f_cphi = PAR(f_cphi);
    const dual d_phi = sub(phi, PAR(phi_0));
    const dual d_psi = sub(psi, d_atan2(neg(G_s), neg(G_c)));
    dual F_psi = sub(mul(T_m, l_m), mul(PAR(C_Rt), w_t2));
    F_psi = sub(F_psi, add(mul(PAR(f_vpsi), psi_dot), coulomb(f_cpsi, psi_dot, v_c)));
    F_psi = sub(F_psi, mul(PAR(c_dpsi), signed_square(psi_dot)));
    F_psi = sub(F_psi, stribeck(PAR(f_spsi), f_cpsi, PAR(v_spsi), psi_dot, v_c));
    F_psi = sub(F_psi, mul(PAR(C_psi3), cube(d_psi)));
    F_psi = add(F_psi, add(add(lin2(PAR(g_psi_psi), psi, PAR(g_psi_sinpsi), s), lin2(PAR(g_psi_cospsi), c, PAR(g_psi_psidot), psi_dot)),
                           lin2(PAR(g_psi_psidot3), cube(psi_dot), PAR(g_psi_phi), phi)));
    dual F_phi = sub(mul(mul(T_t, c), l_t), mul(mul(w_m2, c), by_sign(w_m.v, PAR(C_Rm_pos), PAR(C_Rm_neg))));
    F_phi = sub(F_phi, add(mul(PAR(f_vphi), phi_dot), coulomb(f_cphi, phi_dot, v_c)));
    F_phi = sub(F_phi, add(mul(PAR(C_c), d_phi), mul(PAR(c_dphi), signed_square(phi_dot))));
    F_phi = sub(F_phi, stribeck(PAR(f_sphi), f_cphi, PAR(v_sphi), phi_dot, v_c));
    F_phi = sub(F_phi, mul(PAR(C_c3), cube(d_phi)));
    F_phi = add(F_phi, add(add(lin2(PAR(g_phi_phi), phi, PAR(g_phi_sinphi), d_sin(phi)),
                               lin2(PAR(g_phi_cosphi), d_cos(phi), PAR(g_phi_phidot), phi_dot)),
                           lin2(PAR(g_phi_phidot3), cube(phi_dot), PAR(g_phi_psi), psi)));
    const dual c_stop = PAR(c_stop);
    F_psi = with_end_stop(F_psi, psi, psi_dot, PAR(psi_min), PAR(psi_max), PAR(k_stop_psi), c_stop);
    F_phi = with_end_stop(F_phi, phi, phi_dot, PAR(phi_min), PAR(phi_max), PAR(k_stop_phi), c_stop);

    /* eqs. (26)-(27) without the accelerations */
    const dual g_psi = add(sub(sub(lin2(G_c, s, neg(G_s), c), mul(scale(I_c, 0.5), mul(mul(phi_dot, phi_dot), s2))),
                               mul(I_m1, mul(mul(phi_dot, w_m), s))), F_psi);
    const dual psi_dot2 = mul(psi_dot, psi_dot);
    const dual g_phi = add(add(add(sub(mul(H_s, mul(psi_dot2, c)), mul(H_c, mul(psi_dot2, s))),
                                   mul(I_c, mul(mul(s2, phi_dot), psi_dot))),
                               mul(I_m1, mul(mul(w_m, psi_dot), s))), F_phi);
    const dual gyro_m = p->full_rotor_dynamics ? mul(I_m1, mul(mul(phi_dot, psi_dot), s)) : cst(0.0);
    const dual b_psi = sub(g_psi, Q_t);
    const dual b_phi = sub(g_phi, mul(c, add(Q_m, gyro_m)));
    const dual h = lin2(H_c, c, H_s, s);
    const dual a_phi = add(PAR(I_phi), mul(mul(c, c), i_c));
    const dual det = sub(mul(a_phi, i_psi), mul(h, h));
    if (!(det.v > 0.0)) {
        return TRMS_ERR_SINGULAR;
    }
    dual psi_ddot, phi_ddot;
    if (p->lock_psi || p->lock_phi) {
        psi_ddot = p->lock_psi ? cst(0.0) : quotient(b_psi, i_psi);
        phi_ddot = p->lock_phi ? cst(0.0) : quotient(b_phi, a_phi);
    } else {
        psi_ddot = quotient(add(mul(a_phi, b_psi), mul(h, b_phi)), det);
        phi_ddot = quotient(add(mul(h, b_psi), mul(i_psi, b_phi)), det);
    }
    dx[TRMS_X_psi] = psi_dot;
    dx[TRMS_X_phi] = phi_dot;
    dx[TRMS_X_psi_dot] = psi_ddot;
    dx[TRMS_X_phi_dot] = phi_ddot;
    if (p->full_rotor_dynamics) {
        dx[TRMS_X_omega_m] = sub(quotient(add(Q_m, gyro_m), I_m1), mul(phi_ddot, c)); /* eq. (28) */
        dx[TRMS_X_omega_t] = sub(quotient(Q_t, I_t1), psi_ddot);                       /* eq. (29) */
    } else {
        dx[TRMS_X_omega_m] = quotient(Q_m, I_m1); /* eq. (30) */
        dx[TRMS_X_omega_t] = quotient(Q_t, I_t1); /* eq. (31) */
    }
    return TRMS_OK;
}

/* out[0..n-1] from a dual's gradient (zero beyond its n); fails on a non-finite entry. */
static trms_status store(const dual *a, int n, double *out)
{
    for (int k = 0; k < n; ++k) {
        out[k] = k < a->n ? a->d[k] : 0.0;
        if (!isfinite(out[k])) {
            return TRMS_ERR_NONFINITE;
        }
    }
    return TRMS_OK;
}

/* Gradient storage of one evaluation: about 210 intermediates carry a gradient (of at most n
 * entries); 400 leave room for more terms. Running out fails the call (TRMS_ERR_ARGUMENT). */
enum { ARENA_ENTRIES = 400 };

trms_status trms_jacobian(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                          double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU])
{
    double buf[ARENA_ENTRIES * (TRMS_NX + TRMS_NU)];
    arena ar = {buf, 0, sizeof buf / sizeof *buf, 0, {0}};
    const knowns kn = {p, NULL, &ar};
    dual X[TRMS_NX], U[TRMS_NU], dx[TRMS_NX], y[TRMS_NY];
    for (int k = 0; k < TRMS_NX; ++k) X[k] = known(&ar, x[k], k);
    for (int k = 0; k < TRMS_NU; ++k) U[k] = known(&ar, u[k], TRMS_NX + k);
    trms_status st = tangent(&kn, X, U, dx, y);
    if (st == TRMS_OK && ar.overflow) {
        st = TRMS_ERR_ARGUMENT;
    }
    for (int r = 0; r < TRMS_NX + TRMS_NY && st == TRMS_OK; ++r) {
        st = store(r < TRMS_NX ? &dx[r] : &y[r - TRMS_NX], TRMS_NX + TRMS_NU, J[r]);
    }
    return st;
}

trms_status trms_rhs_tangent(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                             const double *S, const double u[TRMS_NU], double *dS, double *dY)
{
    if (n < 0 || n > TRMS_NSENS_MAX) {
        return TRMS_ERR_ARGUMENT;
    }
    for (int k = 0; slot && k < TRMS_N_VARS; ++k) {
        if (slot[k] >= n) { /* a direction the tangents do not have */
            return TRMS_ERR_ARGUMENT;
        }
    }
    double buf[ARENA_ENTRIES * TRMS_NSENS_MAX];
    arena ar = {buf, 0, (size_t)(ARENA_ENTRIES * (n > 0 ? n : 1)), 0, {0}};
    const knowns kn = {p, slot, &ar};
    dual X[TRMS_NX], U[TRMS_NU], dx[TRMS_NX], y[TRMS_NY];
    for (int i = 0; i < TRMS_NX; ++i) {
        X[i].v = x[i];
        X[i].n = n;
        X[i].d = take(&ar, n);
        X[i].ar = &ar;
        memcpy(X[i].d, S + i * n, sizeof(double) * (size_t)n);
    }
    for (int i = 0; i < TRMS_NU; ++i) U[i] = cst(u[i]);
    trms_status st = tangent(&kn, X, U, dS ? dx : NULL, y);
    if (st == TRMS_OK && ar.overflow) {
        st = TRMS_ERR_ARGUMENT;
    }
    for (int r = 0; r < TRMS_NX && dS && st == TRMS_OK; ++r) {
        st = store(&dx[r], n, dS + r * n);
    }
    for (int r = 0; r < TRMS_NY && dY && st == TRMS_OK; ++r) {
        st = store(&y[r], n, dY + r * n);
    }
    return st;
}
