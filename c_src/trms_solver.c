#include "trms_solver.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Dormand & Prince (1980) RK5(4)7FM tableau; the 5th-order solution propagates (local
 * extrapolation) and its last stage is the first of the next step (FSAL). The model is
 * autonomous over a step (inputs held), so the nodes c_i are not needed. */
static const double A2[] = {1.0 / 5};
static const double A3[] = {3.0 / 40, 9.0 / 40};
static const double A4[] = {44.0 / 45, -56.0 / 15, 32.0 / 9};
static const double A5[] = {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729};
static const double A6[] = {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656};
/* the rows of the five inner stages, and the 5th-order weights (b2 = 0) */
static const double *const A_ROWS[5] = {A2, A3, A4, A5, A6};
static const double B[6] = {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84};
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

/* The component of v that weighs most in error_norm (the first non-finite one if any): the
 * state a failing run names. */
static int largest_component(const trms_params *p, const double v[TRMS_NX], const double x0[TRMS_NX],
                             const double x1[TRMS_NX])
{
    int worst = 0;
    double most = -1.0;
    for (int k = 0; k < TRMS_NX; ++k) {
        const double r = fabs(v[k]) / (p->abs_tol + p->rel_tol * fmax(fabs(x0[k]), fabs(x1[k])));
        if (!isfinite(r)) {
            return k;
        }
        if (r > most) {
            most = r;
            worst = k;
        }
    }
    return worst;
}

/* Hairer, Norsett & Wanner, Solving ODEs I, II.4: a first step whose Euler error is about the
 * tolerance, so the first step is neither wasted nor rejected repeatedly. */
static trms_status initial_step(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                                const double f0[TRMS_NX], double span, trms_solver *s, double *h, int *worst)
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
    *worst = largest_component(p, df, x, zero); /* the fastest-changing rate: a stiff state */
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

/* One Dormand-Prince step from (x, k[0] = f(x)); writes the stages k[1..5], x5 and
 * k[6] = f(x5), and the error norm; with xst, the states of stages 1..5 into xst[1..5]. */
static trms_status dopri_step(const trms_params *p, const double x[TRMS_NX], const double u[TRMS_NU],
                              double k[7][TRMS_NX], double h, double x5[TRMS_NX], double *err,
                              trms_solver *s, int *worst, double (*xst)[TRMS_NX])
{
    double xs[TRMS_NX], e[TRMS_NX];
    const double *ks[6] = {k[0], k[1], k[2], k[3], k[4], k[5]};
    trms_status st;
    for (int i = 0; i < 5; ++i) {
        stage(xs, x, h, ks, A_ROWS[i], i + 1);
        if (xst) {
            memcpy(xst[i + 1], xs, sizeof xs); /* where stage i + 1 is evaluated, for a companion */
        }
        if ((st = eval(p, xs, u, k[i + 1], s)) != TRMS_OK) {
            *worst = largest_component(p, k[i + 1], x, xs);
            return st;
        }
    }
    stage(x5, x, h, ks, B, 6);
    if ((st = eval(p, x5, u, k[6], s)) != TRMS_OK) {
        *worst = largest_component(p, k[6], x, x5);
        return st;
    }
    for (int i = 0; i < TRMS_NX; ++i) {
        e[i] = h * (E1 * k[0][i] + E3 * k[2][i] + E4 * k[3][i] + E5 * k[4][i] + E6 * k[5][i] + E7 * k[6][i]);
    }
    *err = error_norm(p, e, x, x5);
    if (!(*err <= 1.0)) {
        *worst = largest_component(p, e, x, x5); /* only for rejected steps: no cost otherwise */
    }
    return TRMS_OK;
}

/* The continuous extension of Dormand & Prince (Hairer, Norsett & Wanner, Solving ODEs I,
 * II.6, eq. (6.12) with the coefficients of its dense output for DOPRI5): a fourth-order
 * interpolant of the accepted step x -> x5 over h, from the stages it already has, so grid
 * points inside a step cost no right-hand-side evaluation. */
static const double D1 = -12715105075.0 / 11282082432.0, D3 = 87487479700.0 / 32700410799.0,
                    D4 = -10690763975.0 / 1880347072.0, D5 = 701980252875.0 / 199316789632.0,
                    D6 = -1453857185.0 / 822651844.0, D7 = 69997945.0 / 29380423.0;

static void dense_point(const double x[TRMS_NX], const double x5[TRMS_NX], double k[7][TRMS_NX],
                        double h, double theta, double *out)
{
    const double theta1 = 1.0 - theta;
    for (int i = 0; i < TRMS_NX; ++i) {
        const double diff = x5[i] - x[i];
        const double bspl = h * k[0][i] - diff;
        const double r4 = diff - h * k[6][i] - bspl;
        const double r5 = h * (D1 * k[0][i] + D3 * k[2][i] + D4 * k[3][i] + D5 * k[4][i] + D6 * k[5][i] +
                               D7 * k[6][i]);
        out[i] = x[i] + theta * (diff + theta1 * (bspl + theta * (r4 + theta1 * r5)));
    }
}

/* ---- the companion (trms_solver.h): s' = g(x, s) on the state's accepted steps ----------- */

/* The n-dimensional forms of stage and dense_point, for the companion's k[j] = work + j * n. */
static inline void companion_stage_m(double *restrict out, const double *restrict s0, double h,
                                     const double *restrict k, size_t n, const double a[], int m)
{
    for (size_t i = 0; i < n; ++i) {
        double acc = 0.0;
        for (int j = 0; j < m; ++j) {
            acc += a[j] * k[(size_t)j * n + i];
        }
        out[i] = s0[i] + h * acc;
    }
}

/* stage's sums, in its order; m a constant in each case, so that the sum over the stages is
 * unrolled and the loop over the companion's n entries runs in vector registers */
static void companion_stage(double *out, const double *s0, double h, const double *k, size_t n, const double a[], int m)
{
    switch (m) {
    case 1: companion_stage_m(out, s0, h, k, n, a, 1); break;
    case 2: companion_stage_m(out, s0, h, k, n, a, 2); break;
    case 3: companion_stage_m(out, s0, h, k, n, a, 3); break;
    case 4: companion_stage_m(out, s0, h, k, n, a, 4); break;
    case 5: companion_stage_m(out, s0, h, k, n, a, 5); break;
    case 6: companion_stage_m(out, s0, h, k, n, a, 6); break;
    default: companion_stage_m(out, s0, h, k, n, a, m); break;
    }
}

static void companion_dense_point(const double *s0, const double *s5, const double *k, size_t n, double h,
                                  double theta, double *out)
{
    const double theta1 = 1.0 - theta;
    for (size_t i = 0; i < n; ++i) {
        const double kk[7] = {k[i], k[n + i], k[2 * n + i], k[3 * n + i], k[4 * n + i], k[5 * n + i], k[6 * n + i]};
        const double diff = s5[i] - s0[i];
        const double bspl = h * kk[0] - diff;
        const double r4 = diff - h * kk[6] - bspl;
        const double r5 = h * (D1 * kk[0] + D3 * kk[2] + D4 * kk[3] + D5 * kk[4] + D6 * kk[5] + D7 * kk[6]);
        out[i] = s0[i] + theta * (diff + theta1 * (bspl + theta * (r4 + theta1 * r5)));
    }
}

/* The companion's stages of an accepted step, with the state's stage states xst[0..6] (x, the
 * five inner stages, x5) and their derivatives k[0..6]: the same tableau applied to
 * s' = g(x, s), so s5 is the companion at the step's end and, with last_stage, k[6] = g(x5, s5)
 * the first stage of the next step (FSAL) and the end slope of the continuous extension. Without
 * it (the run's last step, no grid point inside it) k[6] would be computed for nothing: the next
 * run starts from its own first stage, its input being the next sample's. k[0] is given. */
static trms_status companion_step(const trms_companion *c, double xst[7][TRMS_NX], double k[7][TRMS_NX], double h,
                                  int last_stage)
{
    const size_t n = c->n;
    double *kc = c->work, *sc = kc + 7 * n, *s5 = sc + n;
    trms_status st;
    for (int i = 0; i < 5; ++i) {
        companion_stage(sc, c->s, h, kc, n, A_ROWS[i], i + 1);
        if ((st = c->rhs(c->ctx, xst[i + 1], k[i + 1], sc, kc + (size_t)(i + 1) * n)) != TRMS_OK) {
            return st;
        }
    }
    companion_stage(s5, c->s, h, kc, n, B, 6);
    return last_stage ? c->rhs(c->ctx, xst[6], k[6], s5, kc + 6 * n) : TRMS_OK;
}

static trms_status failure(trms_status st, char *msg, size_t len, const char *what, double t, double h)
{
    if (msg && len) {
        snprintf(msg, len, "%s at t = %.17g s (step size %g s)", what, t, h);
    }
    return st;
}

/* An adaptive run that cannot go on (step size underflow, max_steps): what stopped it, where,
 * the state whose error the controller could not keep within the tolerance (the largest term of
 * the last rejected step's error, or of the first step's curvature estimate; with neither, the
 * fastest rate), and the parameters of its equation. A parameter that makes the model stiff or
 * lets a state run away shows as that state. */
static trms_status stall(trms_status st, char *msg, size_t len, const char *what, const trms_params *p,
                         double t, double h, const double x[TRMS_NX], const double dx[TRMS_NX], int worst)
{
    if (msg && len) {
        const double zero[TRMS_NX] = {0};
        const int k = worst >= 0 && worst < TRMS_NX ? worst : largest_component(p, dx, x, zero);
        const trms_state_info *info = trms_state_info_of(k);
        snprintf(msg, len,
                 "%s at t = %.17g s (step size %g s), the step limited by the error of %s (now %g %s, "
                 "rate %g %s/s) against rel_tol = %g, abs_tol = %g; a parameter in its equation may make the "
                 "model stiff or drive the state away: %s",
                 what, t, h, info->name, x[k], info->unit, dx[k], info->unit, p->rel_tol, p->abs_tol,
                 info->parameters);
    }
    return st;
}

static const char *rhs_failure(trms_status st)
{
    return st == TRMS_ERR_SINGULAR ? "mass matrix of eqs. (26)-(27) became singular"
                                   : "state derivative is not finite";
}

/* Where an adaptive run reports its state: n points out[k] (stride doubles apart) at
 * t[0] < ... < t[n-1] = the run's end; n = 0 reports nothing. */
typedef struct dense_grid {
    const double *t;
    size_t n;
    double *out;
    size_t stride;
} dense_grid;

/* Adaptive Dormand-Prince from t0 to t1 with steps of at most h_max; the state at every grid
 * point passed comes from the continuous extension, at t1 from the step landing on it.
 * max_steps bounds the steps between two grid points (or in the whole call without a grid). */
static trms_status dopri_run(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                             double t1, double h_max, const dense_grid *grid, const trms_companion *c,
                             trms_solver *s, char *msg, size_t len)
{
    double k[7][TRMS_NX], x5[TRMS_NX], y[TRMS_NX], err = 0.0, h = s->h;
    double xst[7][TRMS_NX]; /* the stage states of a step, for the companion */
    memcpy(y, x, sizeof y);
    s->t_reached = t0;
    trms_status st = eval(p, y, u, k[0], s);
    if (st == TRMS_OK && c) {
        st = c->rhs(c->ctx, y, k[0], c->s, c->work);
    }
    if (st != TRMS_OK) {
        return failure(st, msg, len, rhs_failure(st), t0, 0.0);
    }
    int worst = -1; /* the state that limited the last rejected step (see stall) */
    if (!(h > 0.0)) {
        if ((st = initial_step(p, y, u, k[0], t1 - t0, s, &h, &worst)) != TRMS_OK) {
            return failure(st, msg, len, rhs_failure(st), t0, 0.0);
        }
    }
    double t = t0;
    long steps = 0;
    size_t next = 0;
    char what[64];
    while (t < t1) {
        const double h_cap = fmin(h, h_max);
        const int last = (t + h_cap * (1.0 + 1e-10) >= t1);
        const double h_try = last ? t1 - t : h_cap;
        /* the failures below keep what was accepted: x is the state at t, s->t_reached = t */
        /* as scipy.integrate: a step that no longer moves t by more than rounding */
        if (!(h_try > 10.0 * DBL_EPSILON * fabs(t)) || t + h_try == t) {
            memcpy(x, y, sizeof y);
            s->t_reached = t;
            return stall(TRMS_ERR_TOLERANCE, msg, len, "step size underflow", p, t, h_try, y, k[0], worst);
        }
        if (++steps > p->max_steps) {
            memcpy(x, y, sizeof y);
            s->t_reached = t;
            snprintf(what, sizeof what, "more than max_steps = %d solver steps", p->max_steps);
            return stall(TRMS_ERR_MAX_STEPS, msg, len, what, p, t, h_try, y, k[0], worst);
        }
        st = dopri_step(p, y, u, k, h_try, x5, &err, s, &worst, c ? xst : NULL);
        if (st == TRMS_ERR_SINGULAR) {
            memcpy(x, y, sizeof y);
            s->t_reached = t;
            return failure(st, msg, len, rhs_failure(st), t, h_try);
        }
        if (st != TRMS_OK || !(err <= 1.0)) {
            /* a non-finite stage counts as an infinitely large error */
            s->n_rejected++;
            h = h_try * ((st != TRMS_OK || !isfinite(err)) ? 0.1 : fmax(SHRINK_MIN, SAFETY * pow(err, -0.2)));
            continue;
        }
        if (c) { /* the companion on the accepted step only: step control sees the state alone */
            memcpy(xst[0], y, sizeof y);
            memcpy(xst[6], x5, sizeof x5);
            /* the end stage is needed to go on, or for a grid point inside this last step */
            const int last_stage = !last || next + 1 < grid->n;
            if ((st = companion_step(c, xst, k, h_try, last_stage)) != TRMS_OK) {
                memcpy(x, y, sizeof y);
                s->t_reached = t;
                return failure(st, msg, len, "sensitivity derivative is not finite", t, h_try);
            }
        }
        s->n_steps++;
        const double grow = err == 0.0 ? GROW_MAX : fmin(GROW_MAX, fmax(SHRINK_MIN, SAFETY * pow(err, -0.2)));
        /* a step shortened to land on t1 says nothing against the longer step we had planned */
        h = last ? fmax(h, h_try * grow) : h_try * grow;
        const double t_new = last ? t1 : t + h_try;
        for (; next < grid->n && (grid->t[next] < t_new || (last && next + 1 == grid->n)); ++next, steps = 0) {
            double *out = grid->out + next * grid->stride;
            if (next + 1 == grid->n) {
                memcpy(out, x5, sizeof x5);
            } else {
                dense_point(y, x5, k, h_try, (grid->t[next] - t) / h_try, out);
            }
            if (c && c->out) {
                const double *s5 = c->work + 8 * c->n;
                double *c_out = c->out + next * c->stride;
                if (next + 1 == grid->n) {
                    memcpy(c_out, s5, sizeof(double) * c->n);
                } else {
                    companion_dense_point(c->s, s5, c->work, c->n, h_try, (grid->t[next] - t) / h_try, c_out);
                }
            }
        }
        t = t_new;
        memcpy(y, x5, sizeof y);
        memcpy(k[0], k[6], sizeof k[0]);
        if (c) {
            memcpy(c->s, c->work + 8 * c->n, sizeof(double) * c->n);
            if (!last) { /* FSAL; after the last step the next run computes its own first stage */
                memcpy(c->work, c->work + 6 * c->n, sizeof(double) * c->n);
            }
        }
    }
    s->h = h;
    s->t_reached = t1;
    memcpy(x, y, sizeof y);
    return TRMS_OK;
}

static trms_status advance_dopri(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                                 double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    const dense_grid none = {NULL, 0, NULL, 0};
    return dopri_run(p, x, u, t0, t1, INFINITY, &none, NULL, s, msg, len);
}

/* Classical RK4 on an equidistant grid: the number of sub-steps is fixed by h_fixed and the
 * interval, so the work per communication step is deterministic (real-time use). */
static trms_status advance_rk4(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                               double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    const double span = t1 - t0;
    s->t_reached = t0; /* a failed RK4 call keeps x at t0 */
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
    s->t_reached = t1;
    return TRMS_OK;
}

trms_status trms_advance(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU],
                         double t0, double t1, trms_solver *s, char *msg, size_t len)
{
    s->t_reached = t0;
    if (!(t1 > t0) || !isfinite(t0) || !isfinite(t1)) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "end time must be finite and after the start time", t0, t1 - t0);
    }
    return p->solver == 1 ? advance_rk4(p, x, u, t0, t1, s, msg, len)
                          : advance_dopri(p, x, u, t0, t1, s, msg, len);
}

trms_status trms_advance_dense(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                               const double *t_out, size_t n, double *out, size_t stride, double h_max,
                               trms_solver *s, char *msg, size_t len)
{
    s->t_reached = t0;
    if (p->solver != 0) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "dense output needs the adaptive solver (solver = 0)", t0, 0.0);
    }
    if (n == 0 || !(t_out[0] > t0) || !isfinite(t0) || !isfinite(t_out[n - 1]) || !(h_max > 0.0)) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "grid must be finite and after the start time", t0, h_max);
    }
    const dense_grid grid = {t_out, n, out, stride};
    return dopri_run(p, x, u, t0, t_out[n - 1], h_max, &grid, NULL, s, msg, len);
}

trms_status trms_advance_companion(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                                   double t1, const trms_companion *c, trms_solver *s, char *msg, size_t len)
{
    s->t_reached = t0;
    if (p->solver != 0 || !c || !(t1 > t0) || !isfinite(t0) || !isfinite(t1)) {
        return failure(TRMS_ERR_ARGUMENT, msg, len,
                       "a companion needs the adaptive solver (solver = 0) and an end time after the start", t0, t1 - t0);
    }
    const dense_grid none = {NULL, 0, NULL, 0};
    return dopri_run(p, x, u, t0, t1, INFINITY, &none, c, s, msg, len);
}

trms_status trms_advance_dense_companion(const trms_params *p, double x[TRMS_NX], const double u[TRMS_NU], double t0,
                                         const double *t_out, size_t n, double *out, size_t stride, double h_max,
                                         const trms_companion *c, trms_solver *s, char *msg, size_t len)
{
    s->t_reached = t0;
    if (p->solver != 0 || !c || !c->out) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "a dense companion needs the adaptive solver and an output", t0, 0.0);
    }
    if (n == 0 || !(t_out[0] > t0) || !isfinite(t0) || !isfinite(t_out[n - 1]) || !(h_max > 0.0)) {
        return failure(TRMS_ERR_ARGUMENT, msg, len, "grid must be finite and after the start time", t0, h_max);
    }
    const dense_grid grid = {t_out, n, out, stride};
    return dopri_run(p, x, u, t0, t_out[n - 1], h_max, &grid, c, s, msg, len);
}
