#include "trms_solver.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Dormand & Prince (1980) RK5(4)7FM tableau; the 5th-order solution propagates (local
 * extrapolation) and its last stage is the first of the next step (FSAL). The model is
 * autonomous over a step (inputs held), so the nodes c_i are not needed. */
static const double A21 = 1.0 / 5;
static const double A31 = 3.0 / 40, A32 = 9.0 / 40;
static const double A41 = 44.0 / 45, A42 = -56.0 / 15, A43 = 32.0 / 9;
static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187, A53 = 64448.0 / 6561,
                    A54 = -212.0 / 729;
static const double A61 = 9017.0 / 3168, A62 = -355.0 / 33, A63 = 46732.0 / 5247,
                    A64 = 49.0 / 176, A65 = -5103.0 / 18656;
static const double B1 = 35.0 / 384, B3 = 500.0 / 1113, B4 = 125.0 / 192, B5 = -2187.0 / 6784,
                    B6 = 11.0 / 84;
static const double E1 = 71.0 / 57600, E3 = -71.0 / 16695, E4 = 71.0 / 1920,
                    E5 = -17253.0 / 339200, E6 = 22.0 / 525, E7 = -1.0 / 40;

static const double SAFETY = 0.9, GROW_MAX = 5.0, SHRINK_MIN = 0.2;

void trms_solver_reset(trms_solver *s)
{
    memset(s, 0, sizeof *s);
}

static trms_status eval(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                        double dx[TRMS_NX], trms_solver *s)
{
    s->n_rhs++;
    return trms_rhs(p, x, u, dx);
}

/* Weighted RMS norm of scipy.integrate / Hairer: |e_i| / (abs_tol + rel_tol * max|x_i|). */
static double error_norm(const trms_params *p, const double e[TRMS_NX], const double x0[TRMS_NX],
                         const double x1[TRMS_NX])
{
    double sum = 0.0;
    for (int k = 0; k < TRMS_NX; ++k) {
        const double sc = p->abs_tol + p->rel_tol * fmax(fabs(x0[k]), fabs(x1[k]));
        const double r = e[k] / sc;
        sum += r * r;
    }
    return sqrt(sum / TRMS_NX);
}

/* Hairer, Norsett & Wanner, Solving ODEs I, II.4: a first step whose Euler error is about the
 * tolerance, so the first step is neither wasted nor rejected repeatedly. */
static trms_status initial_step(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                                const double f0[TRMS_NX], double span, trms_solver *s, double *h)
{
    double zero[TRMS_NX] = {0}, x1[TRMS_NX], f1[TRMS_NX], df[TRMS_NX];
    const double d0 = error_norm(p, x, x, zero), d1 = error_norm(p, f0, x, zero);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, span);
    for (int k = 0; k < TRMS_NX; ++k) {
        x1[k] = x[k] + h0 * f0[k];
    }
    trms_status st = eval(p, x1, u, f1, s);
    if (st != TRMS_OK) {
        *h = h0 * 1e-3;
        return st == TRMS_ERR_SINGULAR ? st : TRMS_OK;
    }
    for (int k = 0; k < TRMS_NX; ++k) {
        df[k] = (f1[k] - f0[k]) / h0;
    }
    const double d2 = error_norm(p, df, x, zero);
    const double h1 = (fmax(d1, d2) <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 0.2);
    *h = fmin(100.0 * h0, h1);
    return TRMS_OK;
}

static void stage(double out[TRMS_NX], const double x[TRMS_NX], double h, const double *const k[],
                  const double a[], int n)
{
    for (int i = 0; i < TRMS_NX; ++i) {
        double acc = 0.0;
        for (int j = 0; j < n; ++j) {
            acc += a[j] * k[j][i];
        }
        out[i] = x[i] + h * acc;
    }
}

/* One Dormand-Prince step from (x, k1 = f(x)); writes x5 and k7 = f(x5), returns the error norm
 * (or a negative value when a stage is not finite). */
static trms_status dopri_step(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                              const double k1[TRMS_NX], double h, double x5[TRMS_NX],
                              double k7[TRMS_NX], double *err, trms_solver *s)
{
    double k2[TRMS_NX], k3[TRMS_NX], k4[TRMS_NX], k5[TRMS_NX], k6[TRMS_NX], xs[TRMS_NX], e[TRMS_NX];
    const double *ks[6] = {k1, k2, k3, k4, k5, k6};
    const double a2[] = {A21}, a3[] = {A31, A32}, a4[] = {A41, A42, A43};
    const double a5[] = {A51, A52, A53, A54}, a6[] = {A61, A62, A63, A64, A65};
    const double b[] = {B1, 0.0, B3, B4, B5, B6};
    const double *rows[] = {a2, a3, a4, a5, a6};
    double *outs[] = {k2, k3, k4, k5, k6};
    trms_status st;
    for (int i = 0; i < 5; ++i) {
        stage(xs, x, h, ks, rows[i], i + 1);
        if ((st = eval(p, xs, u, outs[i], s)) != TRMS_OK) {
            return st;
        }
    }
    stage(x5, x, h, ks, b, 6);
    if ((st = eval(p, x5, u, k7, s)) != TRMS_OK) {
        return st;
    }
    for (int i = 0; i < TRMS_NX; ++i) {
        e[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
    }
    *err = error_norm(p, e, x, x5);
    return TRMS_OK;
}

static trms_status failure(trms_status st, char *msg, size_t len, const char *what, double t, double h)
{
    if (msg && len) {
        snprintf(msg, len, "%s at t = %.17g s (step size %g s)", what, t, h);
    }
    return st;
}

static const char *rhs_failure(trms_status st)
{
    return st == TRMS_ERR_SINGULAR ? "mass matrix of eqs. (26)-(27) became singular"
                                   : "state derivative is not finite";
}

static trms_status advance_dopri(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                                 double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    double k1[TRMS_NX], k7[TRMS_NX], x5[TRMS_NX], y[TRMS_NX], err = 0.0, h = s->h;
    memcpy(y, x, sizeof y);
    trms_status st = eval(p, y, u, k1, s);
    if (st != TRMS_OK) {
        return failure(st, msg, len, rhs_failure(st), t0, 0.0);
    }
    if (!(h > 0.0)) {
        if ((st = initial_step(p, y, u, k1, t1 - t0, s, &h)) != TRMS_OK) {
            return failure(st, msg, len, rhs_failure(st), t0, 0.0);
        }
    }
    double t = t0;
    long steps = 0;
    while (t < t1) {
        const int last = (t + h * (1.0 + 1e-10) >= t1);
        const double h_try = last ? t1 - t : h;
        /* as scipy.integrate: a step that no longer moves t by more than rounding */
        if (!(h_try > 10.0 * DBL_EPSILON * fabs(t)) || t + h_try == t) {
            return failure(TRMS_ERR_TOLERANCE, msg, len,
                           "step size underflow: tolerance rel_tol/abs_tol cannot be met", t, h_try);
        }
        if (++steps > p->max_steps) {
            return failure(TRMS_ERR_MAX_STEPS, msg, len,
                           "more than max_steps solver steps in one communication step", t, h_try);
        }
        st = dopri_step(p, y, u, k1, h_try, x5, k7, &err, s);
        if (st == TRMS_ERR_SINGULAR) {
            return failure(st, msg, len, rhs_failure(st), t, h_try);
        }
        if (st != TRMS_OK || !(err <= 1.0)) {
            /* a non-finite stage counts as an infinitely large error */
            s->n_rejected++;
            h = h_try * ((st != TRMS_OK || !isfinite(err)) ? 0.1 : fmax(SHRINK_MIN, SAFETY * pow(err, -0.2)));
            continue;
        }
        s->n_steps++;
        const double grow = err == 0.0 ? GROW_MAX : fmin(GROW_MAX, fmax(SHRINK_MIN, SAFETY * pow(err, -0.2)));
        /* a step shortened to land on t1 says nothing against the longer step we had planned */
        h = last ? fmax(h, h_try * grow) : h_try * grow;
        t = last ? t1 : t + h_try;
        memcpy(y, x5, sizeof y);
        memcpy(k1, k7, sizeof k1);
    }
    s->h = h;
    memcpy(x, y, sizeof y);
    return TRMS_OK;
}

/* Classical RK4 on an equidistant grid: the number of sub-steps is fixed by h_fixed and the
 * interval, so the work per communication step is deterministic (real-time use). */
static trms_status advance_rk4(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                               double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    const double span = t1 - t0;
    /* t1 - t0 of k*dt grids carries the rounding of t (about 1e-16*t), which late in a run is
     * far more than 1e-12 of a millisecond step: allow 1e-9 sub-steps of slack before adding one */
    const double n_real = ceil(span / p->h_fixed - 1e-9);
    if (n_real > (double)p->max_steps) {
        return failure(TRMS_ERR_MAX_STEPS, msg, len,
                       "communication step needs more than max_steps RK4 sub-steps of h_fixed", t0, p->h_fixed);
    }
    const long n = n_real < 1.0 ? 1 : (long)n_real;
    const double h = span / (double)n;
    double y[TRMS_NX], k1[TRMS_NX], k2[TRMS_NX], k3[TRMS_NX], k4[TRMS_NX], xs[TRMS_NX];
    memcpy(y, x, sizeof y);
    for (long step = 0; step < n; ++step) {
        trms_status st;
        const double t = t0 + (double)step * h;
        if ((st = eval(p, y, u, k1, s)) != TRMS_OK) return failure(st, msg, len, rhs_failure(st), t, h);
        for (int i = 0; i < TRMS_NX; ++i) xs[i] = y[i] + 0.5 * h * k1[i];
        if ((st = eval(p, xs, u, k2, s)) != TRMS_OK) return failure(st, msg, len, rhs_failure(st), t, h);
        for (int i = 0; i < TRMS_NX; ++i) xs[i] = y[i] + 0.5 * h * k2[i];
        if ((st = eval(p, xs, u, k3, s)) != TRMS_OK) return failure(st, msg, len, rhs_failure(st), t, h);
        for (int i = 0; i < TRMS_NX; ++i) xs[i] = y[i] + h * k3[i];
        if ((st = eval(p, xs, u, k4, s)) != TRMS_OK) return failure(st, msg, len, rhs_failure(st), t, h);
        for (int i = 0; i < TRMS_NX; ++i) y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        s->n_steps++;
    }
    for (int i = 0; i < TRMS_NX; ++i) {
        if (!isfinite(y[i])) {
            return failure(TRMS_ERR_NONFINITE, msg, len, "RK4 state is not finite: reduce h_fixed", t1, h);
        }
    }
    memcpy(x, y, sizeof y);
    return TRMS_OK;
}

trms_status trms_advance(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                         double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    if (!(t1 > t0) || !isfinite(t0) || !isfinite(t1)) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "end time must be finite and after the start time", t0, t1 - t0);
    }
    return p->solver == 1 ? advance_rk4(p, x, u, t0, t1, s, msg, len)
                          : advance_dopri(p, x, u, t0, t1, s, msg, len);
}
