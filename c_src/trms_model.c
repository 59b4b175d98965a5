#include "trms_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void trms_model_free(trms_model *m)
{
    free(m->history);
    m->history = NULL;
    m->capacity = m->first = m->count = 0;
}

void trms_model_reset(trms_model *m)
{
    trms_model_free(m);
    trms_default_params(&m->p);
    memset(m->u, 0, sizeof m->u);
    trms_initial_state(&m->p, m->x);
    trms_solver_reset(&m->solver);
    m->time = 0.0;
}

trms_status trms_model_reserve(trms_model *m, size_t capacity)
{
    trms_model_free(m);
    if (capacity == 0) {
        return TRMS_OK;
    }
    m->history = calloc(capacity, sizeof *m->history);
    if (!m->history) {
        return TRMS_ERR_MEMORY;
    }
    m->capacity = capacity;
    return TRMS_OK;
}

const trms_input_sample *trms_model_sample(const trms_model *m, size_t k)
{
    return &m->history[(m->first + k) % m->capacity];
}

trms_status trms_model_push(trms_model *m, double t, const double u[TRMS_NU])
{
    if (m->count >= m->capacity) {
        return TRMS_ERR_DELAY_BUFFER;
    }
    trms_input_sample *s = &m->history[(m->first + m->count) % m->capacity];
    s->t = t;
    memcpy(s->u, u, sizeof s->u);
    m->count++;
    return TRMS_OK;
}

trms_status trms_model_copy(trms_model *dst, const trms_model *src)
{
    if (dst == src) {
        return TRMS_OK;
    }
    if (dst->capacity != src->capacity) {
        const trms_status st = trms_model_reserve(dst, src->capacity);
        if (st != TRMS_OK) {
            return st;
        }
    }
    trms_input_sample *history = dst->history;
    *dst = *src;
    dst->history = history;
    dst->first = 0;
    for (size_t k = 0; k < src->count; ++k) {
        history[k] = *trms_model_sample(src, k);
    }
    return TRMS_OK;
}

trms_status trms_model_initialize(trms_model *m, char *msg, size_t len)
{
    trms_status st = trms_check_params(&m->p, msg, len);
    if (st != TRMS_OK) {
        return st;
    }
    trms_initial_state(&m->p, m->x);
    double dx[TRMS_NX];
    if ((st = trms_rhs(&m->p, m->x, m->u, dx)) != TRMS_OK) {
        snprintf(msg, len, "the start state gives a non-finite derivative");
        return st;
    }
    const size_t capacity = m->p.T_d > 0.0 ? (size_t)m->p.n_delay_max : 0;
    if ((st = trms_model_reserve(m, capacity)) != TRMS_OK) {
        snprintf(msg, len, "cannot allocate the input-delay history of n_delay_max = %d samples", m->p.n_delay_max);
        return st;
    }
    trms_solver_reset(&m->solver);
    return TRMS_OK;
}

/* Switch times closer than this to a communication point t count as t (see trms_model.h). */
static double instant(double t)
{
    return 1e-12 * fmax(1.0, fabs(t));
}

/* When the k-th oldest held input reaches the drives; the oldest acts from the start on. */
static double switch_time(const trms_model *m, size_t k)
{
    return trms_model_sample(m, k)->t + m->p.T_d;
}

/* Drops the samples whose successor already acts at t, so the oldest left is the one acting. */
static void drop_expired(trms_model *m, double t)
{
    while (m->count > 1 && switch_time(m, 1) <= t + instant(t)) {
        m->first = (m->first + 1) % m->capacity;
        m->count--;
    }
}

/* The command reaching the drives at m->time. */
static const double *drive_input(const trms_model *m)
{
    if (m->count == 0) {
        return m->u; /* no delay, or no step yet: u_d = u_0 */
    }
    size_t k = 0;
    while (k + 1 < m->count && switch_time(m, k + 1) <= m->time + instant(m->time)) {
        ++k;
    }
    return trms_model_sample(m, k)->u;
}

/* Piecewise integration over the switch times inside (t0, t1), each piece with its constant
 * command and its own solver call landing on the switch. */
static trms_status step_delayed(trms_model *m, double t1, char *msg, size_t len)
{
    const double t0 = m->time;
    drop_expired(m, t0);
    trms_status st = trms_model_push(m, t0, m->u);
    if (st != TRMS_OK) {
        snprintf(msg, len,
                 "input-delay history full at t = %.17g s: more than n_delay_max = %d held inputs "
                 "within T_d = %g s; raise n_delay_max or lengthen the communication step",
                 t0, m->p.n_delay_max, m->p.T_d);
        return st;
    }
    drop_expired(m, t0); /* a T_d below the time resolution acts at once */
    double x[TRMS_NX], a = t0;
    memcpy(x, m->x, sizeof x);
    for (size_t k = 0;; ++k) {
        const int last = k + 1 >= m->count || !(switch_time(m, k + 1) < t1 - instant(t1));
        const double b = last ? t1 : switch_time(m, k + 1);
        st = trms_advance(&m->p, x, trms_model_sample(m, k)->u, a, b, &m->solver, msg, len);
        if (st != TRMS_OK || last) {
            break;
        }
        a = b;
    }
    if (st != TRMS_OK && !(m->solver.t_reached > t0)) {
        m->count--; /* the history as it was; the dropped samples acted before t0 only */
        return st;
    }
    /* done, or stopped part way: a step to t_reached leaves this state and this history */
    memcpy(m->x, x, sizeof x);
    m->time = st == TRMS_OK ? t1 : m->solver.t_reached;
    return st;
}

trms_status trms_model_step(trms_model *m, double t1, char *msg, size_t len)
{
    if (m->p.T_d > 0.0) {
        return step_delayed(m, t1, msg, len);
    }
    const trms_status st = trms_advance(&m->p, m->x, m->u, m->time, t1, &m->solver, msg, len);
    m->time = st == TRMS_OK ? t1 : m->solver.t_reached; /* m->x is the state there */
    return st;
}

void trms_model_outputs(const trms_model *m, double y[TRMS_NY])
{
    trms_model_outputs_of(m, m->x, y);
}

void trms_model_outputs_of(const trms_model *m, const double x[TRMS_NX], double y[TRMS_NY])
{
    trms_outputs(&m->p, x, drive_input(m), y);
    y[TRMS_Y_psi] += m->p.psi_offset;
    y[TRMS_Y_phi] += m->p.phi_offset;
}

trms_status trms_model_derivatives(const trms_model *m, double dx[TRMS_NX])
{
    return trms_rhs(&m->p, m->x, drive_input(m), dx);
}

trms_status trms_model_jacobian(const trms_model *m, double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU])
{
    return trms_jacobian(&m->p, m->x, drive_input(m), J);
}
