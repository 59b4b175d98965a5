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
 * trms_rhs, tests/test_sensitivities.py the parameter derivatives through trms_simulate_sens.
 * The end of the file has the same derivatives written out for the sensitivity runs
 * (trms_rhs_sens, trms_outputs_sens), checked against trms_rhs_tangent. */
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
    const dual I_m1 = PAR(I_m1), I_t1 = PAR(I_t1), I_c = PAR(I_c), v_c = PAR(v_c), v_cr = PAR(v_cr);
    const dual i_psi = p->full_rotor_dynamics ? sub(PAR(I_psi), I_t1) : PAR(I_psi);
    const dual i_c = p->full_rotor_dynamics ? sub(I_c, I_m1) : I_c;

    /* eqs. (30)-(31), (24)-(25) */
    const dual Q_m = sub(sub(sub(mul(PAR(k_tm), i_m), mul(PAR(f_vm), w_m)),
                             mul(by_sign(w_m.v, PAR(C_Qm_pos), PAR(C_Qm_neg)), w_m2)), coulomb(PAR(f_cm), w_m, v_cr));
    const dual Q_t = sub(sub(sub(mul(PAR(k_tt), i_t), mul(PAR(f_vt), w_t)), mul(PAR(C_Qt), w_t2)),
                         coulomb(PAR(f_ct), w_t, v_cr));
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

/* ---- the variational equations' right-hand side, written out (trms_rhs_sens) -------------- */

/* The quantities of trms_rhs whose derivatives the accelerations are assembled from: the
 * right-hand sides of eqs. (26)-(27) without the rotor torques (g_psi, g_phi), the rotor torques
 * of eqs. (30)-(31), the gyroscopic term of eq. (28), the entries of the mass matrix and the
 * rotor inertias. */
enum { L_GPSI, L_GPHI, L_QM, L_QT, L_GYRO, L_APSI, L_APHI, L_H, L_IM1, L_IT1, L_N };

/* Their partial derivatives: dz[q][i] = d q / d x_i, and those in the chosen parameters as a
 * list of (direction j, quantity q, d q / d theta_j), in the order the terms add them: a chosen
 * parameter enters a few quantities, so the list is short and, unlike a table of n x L_N
 * entries, needs no clearing. Each dpar call below adds at most one entry per evaluation, and
 * there are 92 (lin_rotor's, lin_friction's and lin_end_stop's counted twice): LIN_TERMS leaves
 * room; running out fails the call (TRMS_ERR_ARGUMENT) rather than drop a partial. */
enum { LIN_TERMS = 160 };

typedef struct lin_term {
    int j, q;
    double v;
} lin_term;

typedef struct lin {
    const int *slot;
    int n, n_terms, overflow;
    double dz[L_N][TRMS_NX];
    lin_term term[LIN_TERMS];
} lin;

static void dpar(lin *L, int vr, int q, double v)
{
    const int j = L->slot[vr];
    if (j >= 0) {
        if (L->n_terms == LIN_TERMS) {
            L->overflow = 1;
            return;
        }
        const lin_term t = {j, q, v};
        L->term[L->n_terms++] = t;
    }
}
#define DP(name, q, v) dpar(L, TRMS_VR_##name, q, v)

/* whether parameter vr has a direction: a term whose coefficient is 0 and not chosen has no
 * partial derivative at all, and its transcendental functions are not evaluated */
static int chosen(const lin *L, int vr)
{
    return L->slot[vr] >= 0;
}

/* drive_command of trms_core.c and its partials in (u_max, u_dz, u_sat): those of the piece u
 * lies in, as dead_zone and clip above */
static double lin_drive(double u, double u_max, double u_dz, double u_sat, double d[3])
{
    double v = u;
    d[0] = d[1] = d[2] = 0.0;
    if (u > u_max) {
        v = u_max, d[0] = 1.0;
    } else if (u < -u_max) {
        v = -u_max, d[0] = -1.0;
    }
    if (!(fabs(v) - u_dz > 0.0)) { /* inside the dead zone: a constant */
        d[0] = 0.0;
        return copysign(0.0, v);
    }
    d[1] = v >= 0.0 ? -1.0 : 1.0;
    v = v >= 0.0 ? v - u_dz : v + u_dz;
    if (u_sat > 0.0 && (v > u_sat || v < -u_sat)) { /* on the rail: u_sat alone */
        d[0] = d[1] = 0.0;
        d[2] = v > u_sat ? 1.0 : -1.0;
        v = d[2] * u_sat;
    }
    return v;
}

/* The rotor torque Q = k_tq i - f_v w - C_Q w|w| - f_c tanh(w/v_cr) of eqs. (30)-(31), i the
 * current (k_u u - k_v w)/R of eq. (3), with the partials of quantity q (iw: w's index). */
typedef struct rotor_vrs { int k_t, k_u, k_v, R, f_v, C_Q, f_c, u_dz, u_sat; } rotor_vrs;

static double lin_rotor(lin *L, int q, int iw, const rotor_vrs *vr, double w, double u, double u_max, double u_dz,
                        double u_sat, double k_u, double k_v, double R, double k_t, double f_v, double C_Q,
                        double f_c, double v_cr)
{
    double du[3];
    const double uc = lin_drive(u, u_max, u_dz, u_sat, du);
    const double i = (k_u * uc - k_v * w) / R, kr = k_t / R;
    const int coulomb_on = f_c != 0.0 || chosen(L, vr->f_c); /* effect rotor_coulomb_friction */
    const double th = coulomb_on ? tanh(w / v_cr) : 0.0;
    const double sl = (1.0 - th * th) / v_cr; /* d tanh(w/v_cr) / dw */
    L->dz[q][iw] += -kr * k_v - f_v - 2.0 * C_Q * fabs(w) - f_c * sl;
    dpar(L, vr->k_t, q, i);
    dpar(L, vr->k_u, q, kr * uc);
    dpar(L, vr->k_v, q, -kr * w);
    dpar(L, vr->R, q, -kr * i);
    dpar(L, TRMS_VR_u_max, q, kr * k_u * du[0]);
    dpar(L, vr->u_dz, q, kr * k_u * du[1]);
    dpar(L, vr->u_sat, q, kr * k_u * du[2]);
    dpar(L, vr->f_v, q, -w);
    dpar(L, vr->C_Q, q, -w * fabs(w));
    dpar(L, vr->f_c, q, -th);
    dpar(L, TRMS_VR_v_cr, q, f_c * sl * w / v_cr);
    return k_t * i - f_v * w - C_Q * w * fabs(w) - f_c * th;
}

/* - f_c tanh(r/v_c) - (f_s - f_c) exp(-(r/v_s)^2) tanh(r/v_c) (Coulomb and Stribeck friction of
 * the beam, rate r of index ir), into quantity q */
static void lin_friction(lin *L, int q, int ir, double r, double f_c, double f_s, double v_s, double v_c,
                         int vr_fc, int vr_fs, int vr_vs)
{
    const double th = tanh(r / v_c), sl = (1.0 - th * th) / v_c;
    L->dz[q][ir] -= f_c * sl;
    dpar(L, vr_fc, q, -th);
    dpar(L, TRMS_VR_v_c, q, f_c * sl * r / v_c);
    if (f_s > 0.0) { /* off (and a constant) for f_s = 0, as stribeck */
        const double a = f_s - f_c, x = r / v_s, e = exp(-x * x);
        L->dz[q][ir] -= a * e * (sl - 2.0 * x / v_s * th);
        dpar(L, vr_fs, q, -e * th);
        dpar(L, vr_fc, q, e * th);
        dpar(L, vr_vs, q, -a * e * th * 2.0 * x * x / v_s);
        dpar(L, TRMS_VR_v_c, q, a * e * sl * r / v_c);
    }
}

/* the smooth penetration of end_stop and its slope (penetration above) */
static double lin_penetration(double overshoot, double *slope)
{
    const double x = overshoot / TRMS_STOP_ONSET;
    *slope = x >= 0.0 ? 1.0 / (1.0 + exp(-x)) : exp(x) / (1.0 + exp(x));
    return TRMS_STOP_ONSET * (fmax(x, 0.0) + log1p(exp(-fabs(x))));
}

/* with_end_stop's torque k (d_below f_below - d_above f_above), f = 1 -+ c r and each factor on
 * the piece damped takes, into quantity q (angle of index iq, rate of index ir) */
static void lin_end_stop(lin *L, int q, int iq, int ir, double a, double r, double a_min, double a_max, double k,
                         double c, int vr_min, int vr_max, int vr_k)
{
    if (!(k > 0.0)) {
        return;
    }
    double sa, sb;
    const double pa = lin_penetration(a - a_max, &sa), pb = lin_penetration(a_min - a, &sb);
    const double fa = 1.0 + c * r, fb = 1.0 + c * -r;
    double above = 0.0, below = 0.0;
    if (fa > 0.0) {
        above = pa * fa;
        L->dz[q][iq] -= k * sa * fa;
        L->dz[q][ir] -= k * pa * c;
        dpar(L, vr_max, q, k * sa * fa);
        dpar(L, TRMS_VR_c_stop, q, -k * pa * r);
    }
    if (fb > 0.0) {
        below = pb * fb;
        L->dz[q][iq] -= k * sb * fb;
        L->dz[q][ir] -= k * pb * c;
        dpar(L, vr_min, q, k * sb * fb);
        dpar(L, TRMS_VR_c_stop, q, -k * pb * r);
    }
    dpar(L, vr_k, q, below - above);
}

/* What lin_directions needs of the point besides the partials. */
typedef struct lin_solve {
    double c, s, Q_mg, psi_dd, phi_dd, rate_m, rate_t; /* Q_mg = Q_m + gyro */
    double a_psi, a_phi, h, det, I_m1, I_t1;
    int full, lock_psi, lock_phi;
} lin_solve;

/* The tangents dS of the n directions from the partials of L (see trms_rhs_sens), in three
 * passes: the state's part of the tangents of g_psi - Q_t + h phi'' - a_psi psi'' and of
 * g_phi - c (Q_m + gyro) + s (Q_m + gyro) psi + h psi'' - a_phi phi'' (the rows of b - dM q) and
 * of the rotor torques, over the directions, whose entries are contiguous in S (vector
 * registers); then the parameters' partials, each added to the rows it enters (those of a_psi,
 * a_phi and h times the accelerations, those of the rotor inertias straight into the rates'
 * rows); then the solve. The state's part has the sparsity of dz: the rotor torques depend on
 * their own rate, the mass matrix on psi, the gyroscopic term on psi and the beam rates. 0 when
 * a tangent is not finite. */
static int lin_directions(const lin *L, const lin_solve *v, const double *restrict S, double *restrict dS)
{
    enum { PSI = TRMS_X_psi, PHI = TRMS_X_phi, PSI_DOT = TRMS_X_psi_dot, PHI_DOT = TRMS_X_phi_dot,
           W_M = TRMS_X_omega_m, W_T = TRMS_X_omega_t };
    const int n = L->n;
    const double(*dz)[TRMS_NX] = (const double(*)[TRMS_NX])L->dz;
    const double *g = dz[L_GPSI], *f = dz[L_GPHI];
    const double qm = dz[L_QM][W_M], qt = dz[L_QT][W_T];
    const double y0 = dz[L_GYRO][PSI], y2 = dz[L_GYRO][PSI_DOT], y3 = dz[L_GYRO][PHI_DOT];
    const double psi_dd = v->psi_dd, phi_dd = v->phi_dd, c = v->c;
    /* psi's coefficients in the two rows: g's and f's, the mass matrix's, s (Q_m + gyro) */
    const double g0 = g[0] + dz[L_H][PSI] * phi_dd;
    const double f0 = f[0] + dz[L_H][PSI] * psi_dd - dz[L_APHI][PSI] * phi_dd + v->s * v->Q_mg;
    double r_psi[TRMS_NSENS_MAX], r_phi[TRMS_NSENS_MAX], d_qm[TRMS_NSENS_MAX], d_qt[TRMS_NSENS_MAX];
    double d_im1[TRMS_NSENS_MAX], d_it1[TRMS_NSENS_MAX];
    for (int j = 0; j < n; ++j) {
        const double z0 = S[PSI * n + j], z1 = S[PHI * n + j], z2 = S[PSI_DOT * n + j], z3 = S[PHI_DOT * n + j];
        const double z4 = S[W_M * n + j], z5 = S[W_T * n + j];
        r_psi[j] = g0 * z0 + g[1] * z1 + g[2] * z2 + g[3] * z3 + g[4] * z4 + g[5] * z5;
        r_phi[j] = f0 * z0 + f[1] * z1 + f[2] * z2 + f[3] * z3 + f[4] * z4 + f[5] * z5;
        d_qm[j] = qm * z4 + y0 * z0 + y2 * z2 + y3 * z3;
        d_qt[j] = qt * z5;
        d_im1[j] = d_it1[j] = 0.0;
    }
    for (int k = 0; k < L->n_terms; ++k) {
        const int j = L->term[k].j;
        const double t = L->term[k].v;
        switch (L->term[k].q) {
        case L_GPSI: r_psi[j] += t; break;
        case L_GPHI: r_phi[j] += t; break;
        case L_QM: case L_GYRO: d_qm[j] += t; break;
        case L_QT: d_qt[j] += t; break;
        case L_APSI: r_psi[j] -= t * psi_dd; break;
        case L_APHI: r_phi[j] -= t * phi_dd; break;
        case L_H: r_psi[j] += t * phi_dd, r_phi[j] += t * psi_dd; break;
        case L_IM1: d_im1[j] += t; break;
        default: d_it1[j] += t; break;
        }
    }
    /* dq = A (b - dM q): A = M^-1, or the free axis's own row for a clamped one */
    const int locked = v->lock_psi || v->lock_phi;
    const double a11 = locked ? (v->lock_psi ? 0.0 : 1.0 / v->a_psi) : v->a_phi / v->det;
    const double a22 = locked ? (v->lock_phi ? 0.0 : 1.0 / v->a_phi) : v->a_psi / v->det;
    const double a12 = locked ? 0.0 : v->h / v->det;
    const double im1 = 1.0 / v->I_m1, it1 = 1.0 / v->I_t1, rate_m = v->rate_m, rate_t = v->rate_t;
    /* eqs. (28)-(29): - phi'' c and - psi'' (none with eqs. (30)-(31)) */
    const double f_c = v->full ? c : 0.0, f_s = v->full ? phi_dd * v->s : 0.0, f_1 = v->full ? 1.0 : 0.0;
    double check = 0.0;
    for (int j = 0; j < n; ++j) {
        const double rp = r_psi[j] - d_qt[j], rf = r_phi[j] - c * d_qm[j];
        const double dq_psi = a11 * rp + a12 * rf, dq_phi = a12 * rp + a22 * rf;
        dS[PSI * n + j] = S[PSI_DOT * n + j];
        dS[PHI * n + j] = S[PHI_DOT * n + j];
        dS[PSI_DOT * n + j] = dq_psi;
        dS[PHI_DOT * n + j] = dq_phi;
        const double dw_m = (d_qm[j] - d_im1[j] * rate_m) * im1 - (f_c * dq_phi - f_s * S[PSI * n + j]);
        const double dw_t = (d_qt[j] - d_it1[j] * rate_t) * it1 - f_1 * dq_psi;
        dS[W_M * n + j] = dw_m;
        dS[W_T * n + j] = dw_t;
        /* 0 x is 0 for a finite x, NaN otherwise (the angles' rows are S's, finite) */
        check += 0.0 * (dq_psi + dq_phi + dw_m + dw_t);
    }
    return check == 0.0;
}

/* Each term below is a term of trms_rhs with its partial derivatives in the states and in its
 * parameters, on the piece trms_rhs evaluates (the sense of rotation of by_sign, the clip, dead
 * zone and saturation of the drive command, Stribeck friction off for f_s = 0, end stops off for
 * k = 0 and the damping factor's max(0, .)), as tangent() above differentiates it. */
trms_status trms_rhs_sens(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                          const double dx[TRMS_NX], const double *S, const double u[TRMS_NU], double *dS)
{
    if (n < 0 || n > TRMS_NSENS_MAX) {
        return TRMS_ERR_ARGUMENT;
    }
    lin lz;
    /* the entries the terms below add to (the others are assigned or never read): a few
     * stores, where clearing the whole table costs a string instruction's start-up */
    const double zero[TRMS_NX] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    memcpy(lz.dz[L_GPSI], zero, sizeof zero);
    memcpy(lz.dz[L_GPHI], zero, sizeof zero);
    memcpy(lz.dz[L_GYRO], zero, sizeof zero);
    lz.dz[L_QM][TRMS_X_omega_m] = lz.dz[L_QT][TRMS_X_omega_t] = 0.0;
    lz.slot = slot;
    lz.n = n;
    lz.n_terms = 0;
    lz.overflow = 0;
    lin *L = &lz;
    enum { PSI = TRMS_X_psi, PHI = TRMS_X_phi, PSI_DOT = TRMS_X_psi_dot, PHI_DOT = TRMS_X_phi_dot,
           W_M = TRMS_X_omega_m, W_T = TRMS_X_omega_t };
    const double psi = x[PSI], phi = x[PHI], pd = x[PSI_DOT], fd = x[PHI_DOT], wm = x[W_M], wt = x[W_T];
    /* sin(2 psi) and cos(2 psi) enter as coefficients of derivatives only: from s and c */
    const double s = sin(psi), c = cos(psi), s2 = 2.0 * s * c, c2 = c * c - s * s;
    const double awm = fabs(wm), awt = fabs(wt), wm2 = wm * awm, wt2 = wt * awt;
    const int full = p->full_rotor_dynamics, m_pos = wm >= 0.0, t_pos = wt >= 0.0;

    /* eqs. (3), (30)-(31): the rotor torques */
    const rotor_vrs vr_m = {TRMS_VR_k_tm, TRMS_VR_k_um, TRMS_VR_k_vm, TRMS_VR_R_m, TRMS_VR_f_vm,
                            m_pos ? TRMS_VR_C_Qm_pos : TRMS_VR_C_Qm_neg, TRMS_VR_f_cm, TRMS_VR_u_dz_m, TRMS_VR_u_sat_m};
    const rotor_vrs vr_t = {TRMS_VR_k_tt, TRMS_VR_k_ut, TRMS_VR_k_vt, TRMS_VR_R_t, TRMS_VR_f_vt, TRMS_VR_C_Qt,
                            TRMS_VR_f_ct, TRMS_VR_u_dz_t, TRMS_VR_u_sat_t};
    const double Q_m = lin_rotor(L, L_QM, W_M, &vr_m, wm, u[TRMS_U_u_m], p->u_max, p->u_dz_m, p->u_sat_m, p->k_um,
                                 p->k_vm, p->R_m, p->k_tm, p->f_vm, m_pos ? p->C_Qm_pos : p->C_Qm_neg, p->f_cm, p->v_cr);
    lin_rotor(L, L_QT, W_T, &vr_t, wt, u[TRMS_U_u_t], p->u_max, p->u_dz_t, p->u_sat_t, p->k_ut, p->k_vt, p->R_t,
              p->k_tt, p->f_vt, p->C_Qt, p->f_ct, p->v_cr);

    /* pitch: the main thrust less its inflow loss at the arm l_m, then the beam torques of F_psi */
    double *g = L->dz[L_GPSI];
    const double C_Tm = m_pos ? p->C_Tm_pos : p->C_Tm_neg, l_m = p->l_m;
    const double T_m = C_Tm * wm2 - p->k_inm * awm * (l_m * pd);
    g[W_M] += l_m * (2.0 * C_Tm * awm - p->k_inm * (m_pos ? 1.0 : -1.0) * l_m * pd);
    g[PSI_DOT] += -l_m * p->k_inm * awm * l_m;
    dpar(L, m_pos ? TRMS_VR_C_Tm_pos : TRMS_VR_C_Tm_neg, L_GPSI, l_m * wm2);
    DP(k_inm, L_GPSI, -l_m * awm * l_m * pd);
    DP(l_m, L_GPSI, T_m - l_m * p->k_inm * awm * pd);
    g[W_T] -= 2.0 * p->C_Rt * awt;
    DP(C_Rt, L_GPSI, -wt2);
    g[PSI_DOT] -= p->f_vpsi + 2.0 * p->c_dpsi * fabs(pd);
    DP(f_vpsi, L_GPSI, -pd);
    DP(c_dpsi, L_GPSI, -pd * fabs(pd));
    lin_friction(L, L_GPSI, PSI_DOT, pd, p->f_cpsi, p->f_spsi, p->v_spsi, p->v_c, TRMS_VR_f_cpsi, TRMS_VR_f_spsi,
                 TRMS_VR_v_spsi);
    if (p->C_psi3 != 0.0 || chosen(L, TRMS_VR_C_psi3)) {
        /* effect pitch_cubic_stiffness about the gravity rest angle atan2(-G_s, -G_c) */
        const double r2 = p->G_c * p->G_c + p->G_s * p->G_s, d = psi - atan2(-p->G_s, -p->G_c);
        const double k3 = 3.0 * p->C_psi3 * d * d;
        g[PSI] -= k3;
        DP(C_psi3, L_GPSI, -d * d * d);
        DP(G_s, L_GPSI, k3 * p->G_c / r2);
        DP(G_c, L_GPSI, -k3 * p->G_s / r2);
    }
    g[PSI] += p->g_psi_psi + p->g_psi_sinpsi * c - p->g_psi_cospsi * s;
    g[PSI_DOT] += p->g_psi_psidot + 3.0 * p->g_psi_psidot3 * pd * pd;
    g[PHI] += p->g_psi_phi;
    DP(g_psi_psi, L_GPSI, psi);
    DP(g_psi_sinpsi, L_GPSI, s);
    DP(g_psi_cospsi, L_GPSI, c);
    DP(g_psi_psidot, L_GPSI, pd);
    DP(g_psi_psidot3, L_GPSI, pd * pd * pd);
    DP(g_psi_phi, L_GPSI, phi);
    lin_end_stop(L, L_GPSI, PSI, PSI_DOT, psi, pd, p->psi_min, p->psi_max, p->k_stop_psi, p->c_stop, TRMS_VR_psi_min,
                 TRMS_VR_psi_max, TRMS_VR_k_stop_psi);
    /* eq. (26): G_c s - G_s c - I_c phi_dot^2 s2 / 2 - I_m1 phi_dot w_m s */
    g[PSI] += p->G_c * c + p->G_s * s - p->I_c * fd * fd * c2 - p->I_m1 * fd * wm * c;
    g[PHI_DOT] += -p->I_c * fd * s2 - p->I_m1 * wm * s;
    g[W_M] += -p->I_m1 * fd * s;
    DP(G_c, L_GPSI, s);
    DP(G_s, L_GPSI, -c);
    DP(I_c, L_GPSI, -0.5 * fd * fd * s2);
    DP(I_m1, L_GPSI, -fd * wm * s);

    /* yaw: the tail thrust less its inflow loss at the arm l_t cos(psi), then F_phi */
    g = L->dz[L_GPHI];
    const double C_Tt = t_pos ? p->C_Tt_pos : p->C_Tt_neg, l_t = p->l_t;
    const double T_t = C_Tt * wt2 - p->k_int * awt * (l_t * fd * c);
    g[W_T] += l_t * c * (2.0 * C_Tt * awt - p->k_int * (t_pos ? 1.0 : -1.0) * l_t * fd * c);
    g[PHI_DOT] += -l_t * c * p->k_int * awt * l_t * c;
    g[PSI] += l_t * (p->k_int * awt * l_t * fd * s * c - T_t * s);
    dpar(L, t_pos ? TRMS_VR_C_Tt_pos : TRMS_VR_C_Tt_neg, L_GPHI, wt2 * c * l_t);
    DP(k_int, L_GPHI, -awt * l_t * fd * c * c * l_t);
    DP(l_t, L_GPHI, T_t * c - l_t * c * p->k_int * awt * fd * c);
    const double C_Rm = m_pos ? p->C_Rm_pos : p->C_Rm_neg;
    g[W_M] -= 2.0 * C_Rm * awm * c;
    g[PSI] += C_Rm * wm2 * s;
    dpar(L, m_pos ? TRMS_VR_C_Rm_pos : TRMS_VR_C_Rm_neg, L_GPHI, -wm2 * c);
    g[PHI_DOT] -= p->f_vphi + 2.0 * p->c_dphi * fabs(fd);
    DP(f_vphi, L_GPHI, -fd);
    DP(c_dphi, L_GPHI, -fd * fabs(fd));
    lin_friction(L, L_GPHI, PHI_DOT, fd, p->f_cphi, p->f_sphi, p->v_sphi, p->v_c, TRMS_VR_f_cphi, TRMS_VR_f_sphi,
                 TRMS_VR_v_sphi);
    { /* eq. (23)'s cable stiffness and the effect cable_cubic_stiffness about phi_0 */
        const double d = phi - p->phi_0, k = p->C_c + 3.0 * p->C_c3 * d * d;
        g[PHI] -= k;
        DP(C_c, L_GPHI, -d);
        DP(C_c3, L_GPHI, -d * d * d);
        DP(phi_0, L_GPHI, k);
    }
    const int trig_phi = p->g_phi_sinphi != 0.0 || p->g_phi_cosphi != 0.0 || chosen(L, TRMS_VR_g_phi_sinphi) ||
                         chosen(L, TRMS_VR_g_phi_cosphi);
    const double sp = trig_phi ? sin(phi) : 0.0, cp = trig_phi ? cos(phi) : 0.0;
    g[PHI] += p->g_phi_phi + p->g_phi_sinphi * cp - p->g_phi_cosphi * sp;
    g[PHI_DOT] += p->g_phi_phidot + 3.0 * p->g_phi_phidot3 * fd * fd;
    g[PSI] += p->g_phi_psi;
    DP(g_phi_phi, L_GPHI, phi);
    DP(g_phi_sinphi, L_GPHI, sp);
    DP(g_phi_cosphi, L_GPHI, cp);
    DP(g_phi_phidot, L_GPHI, fd);
    DP(g_phi_phidot3, L_GPHI, fd * fd * fd);
    DP(g_phi_psi, L_GPHI, psi);
    lin_end_stop(L, L_GPHI, PHI, PHI_DOT, phi, fd, p->phi_min, p->phi_max, p->k_stop_phi, p->c_stop, TRMS_VR_phi_min,
                 TRMS_VR_phi_max, TRMS_VR_k_stop_phi);
    /* eq. (27): H_s psi_dot^2 c - H_c psi_dot^2 s + I_c s2 phi_dot psi_dot + I_m1 w_m psi_dot s */
    g[PSI] += -p->H_s * pd * pd * s - p->H_c * pd * pd * c + 2.0 * p->I_c * c2 * fd * pd + p->I_m1 * wm * pd * c;
    g[PSI_DOT] += 2.0 * p->H_s * pd * c - 2.0 * p->H_c * pd * s + p->I_c * s2 * fd + p->I_m1 * wm * s;
    g[PHI_DOT] += p->I_c * s2 * pd;
    g[W_M] += p->I_m1 * pd * s;
    DP(H_s, L_GPHI, pd * pd * c);
    DP(H_c, L_GPHI, -pd * pd * s);
    DP(I_c, L_GPHI, s2 * fd * pd);
    DP(I_m1, L_GPHI, wm * pd * s);

    /* eq. (28)'s gyroscopic term, the mass matrix [[a_psi, -h], [-h, a_phi]] and the rotor inertias */
    double gyro = 0.0;
    if (full) {
        gyro = p->I_m1 * fd * pd * s;
        L->dz[L_GYRO][PHI_DOT] = p->I_m1 * pd * s;
        L->dz[L_GYRO][PSI_DOT] = p->I_m1 * fd * s;
        L->dz[L_GYRO][PSI] = p->I_m1 * fd * pd * c;
        DP(I_m1, L_GYRO, fd * pd * s);
    }
    const double a_psi = full ? p->I_psi - p->I_t1 : p->I_psi, i_c = full ? p->I_c - p->I_m1 : p->I_c;
    const double a_phi = p->I_phi + c * c * i_c, h = p->H_c * c + p->H_s * s;
    DP(I_psi, L_APSI, 1.0);
    DP(I_phi, L_APHI, 1.0);
    DP(I_c, L_APHI, c * c);
    if (full) {
        DP(I_t1, L_APSI, -1.0);
        DP(I_m1, L_APHI, -c * c);
    }
    L->dz[L_APHI][PSI] = -2.0 * c * s * i_c;
    L->dz[L_H][PSI] = -p->H_c * s + p->H_s * c;
    DP(H_c, L_H, c);
    DP(H_s, L_H, s);
    DP(I_m1, L_IM1, 1.0);
    DP(I_t1, L_IT1, 1.0);

    /* Per direction j: the tangent of each quantity, d = dz S_j + dp_j, then that of the
     * accelerations from M q = b: M dq = db - dM q (the derivative of the solve trms_rhs does),
     * and of the rotor rates from I w' = Q (+ the terms of eqs. (28)-(29)). */
    const double det = a_psi * a_phi - h * h;
    const double psi_dd = dx[PSI_DOT], phi_dd = dx[PHI_DOT];
    const lin_solve ls = {
        c, s, Q_m + gyro, psi_dd, phi_dd,
        full ? dx[W_M] + phi_dd * c : dx[W_M], /* (Q_m + gyro) / I_m1 */
        full ? dx[W_T] + psi_dd : dx[W_T],     /* Q_t / I_t1 */
        a_psi, a_phi, h, det, p->I_m1, p->I_t1, full, p->lock_psi, p->lock_phi};
    if (L->overflow) {
        return TRMS_ERR_ARGUMENT;
    }
    return lin_directions(L, &ls, S, dS) ? TRMS_OK : TRMS_ERR_NONFINITE;
}

trms_status trms_outputs_sens(const trms_params *p, const int slot[TRMS_N_VARS], int n, const double x[TRMS_NX],
                              const double *S, const double u[TRMS_NU], double *dY)
{
    if (n < 0 || n > TRMS_NSENS_MAX) {
        return TRMS_ERR_ARGUMENT;
    }
    /* eq. (3): i = (k_u u - k_v w) / R, with the partials of its drive command */
    const int rows[2] = {TRMS_Y_i_m, TRMS_Y_i_t}, iw[2] = {TRMS_X_omega_m, TRMS_X_omega_t};
    const int vr[2][6] = {{TRMS_VR_k_um, TRMS_VR_k_vm, TRMS_VR_R_m, TRMS_VR_u_dz_m, TRMS_VR_u_sat_m, TRMS_VR_u_max},
                          {TRMS_VR_k_ut, TRMS_VR_k_vt, TRMS_VR_R_t, TRMS_VR_u_dz_t, TRMS_VR_u_sat_t, TRMS_VR_u_max}};
    const double k_u[2] = {p->k_um, p->k_ut}, k_v[2] = {p->k_vm, p->k_vt}, R[2] = {p->R_m, p->R_t};
    const double u_dz[2] = {p->u_dz_m, p->u_dz_t}, u_sat[2] = {p->u_sat_m, p->u_sat_t};
    for (int r = 0; r < 2; ++r) {
        double du[3];
        const double uc = lin_drive(u[r], p->u_max, u_dz[r], u_sat[r], du), w = x[iw[r]];
        const double i = (k_u[r] * uc - k_v[r] * w) / R[r];
        const double partial[6] = {uc / R[r], -w / R[r], -i / R[r], k_u[r] * du[1] / R[r], k_u[r] * du[2] / R[r],
                                   k_u[r] * du[0] / R[r]};
        double *out = dY + rows[r] * n;
        for (int j = 0; j < n; ++j) out[j] = -k_v[r] / R[r] * S[iw[r] * n + j];
        for (int k = 0; slot && k < 6; ++k) {
            if (slot[vr[r][k]] >= 0) {
                out[slot[vr[r][k]]] += partial[k];
            }
        }
        for (int j = 0; j < n; ++j) {
            if (!isfinite(out[j])) {
                return TRMS_ERR_NONFINITE;
            }
        }
    }
    if (dY != S) { /* the states are outputs: their rows are S's */
        memmove(dY, S, sizeof(double) * (size_t)(TRMS_NX * n));
    }
    return TRMS_OK;
}
