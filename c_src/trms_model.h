/* Model instance: parameters, state, held inputs, the input history of the input delay, and the
 * solver; everything a simulation carries from one communication point to the next. Both the
 * FMI glue (fmi2Functions.c) and the batch simulation (trms_sim.c) step through this layer, so
 * they run the same code.
 *
 * Input delay (effect input_delay). The master holds u_k over [t_k, t_k+1); the drives see
 *     u_d(t) = u_k  on [t_k + T_d, t_k+1 + T_d),   and u_d(t) = u_0 before t_0 + T_d
 * (the commands are taken to have been constant at their first held value before the start).
 * A switch time t_k + T_d closer than 1e-12*max(1, |t|) to a communication point counts as that
 * point, so rounding in t_k + T_d never leaves a sliver of a sub-step. trms_model_step integrates
 * piecewise with a constant command between switch times and lands exactly on each. The history
 * is a ring buffer of the (t_k, u_k) whose delayed interval has not ended, allocated once by
 * trms_model_initialize with n_delay_max entries when T_d > 0; it needs T_d / (communication
 * step) + 2 entries, and a step that would need more fails with TRMS_ERR_DELAY_BUFFER. */
#ifndef TRMS_MODEL_H
#define TRMS_MODEL_H

#include "trms_solver.h"

typedef struct trms_input_sample {
    double t;          /* communication point from which the master held u */
    double u[TRMS_NU];
} trms_input_sample;

typedef struct trms_model {
    trms_params p;
    double time;
    double x[TRMS_NX];
    double u[TRMS_NU];           /* inputs as last set by the master, held from `time` on */
    trms_solver solver;
    trms_input_sample *history;  /* ring buffer, NULL when T_d = 0 */
    size_t capacity;             /* entries allocated */
    size_t first;                /* ring position of the oldest sample */
    size_t count;                /* samples held */
} trms_model;

/* Default parameters, zero inputs, the *_start state at time 0, no history. m must be zeroed
 * (calloc, memset) on first use; an existing history is freed. */
void trms_model_reset(trms_model *m);

/* After the parameters are set: checks them, sets the *_start state, checks its derivative,
 * allocates the history (n_delay_max entries when T_d > 0, none otherwise), resets the solver.
 * m->time is the start time. */
trms_status trms_model_initialize(trms_model *m, char *msg, size_t len);

/* Advances from m->time to t1 > m->time with the held inputs m->u (delayed by T_d). On failure
 * msg says why, and time and state are those of the last step the solver accepted (the start
 * when it accepted none; see trms_advance), with the history a step to that time leaves. */
trms_status trms_model_step(trms_model *m, double t1, char *msg, size_t len);

/* The FMU outputs at m->time: states and motor currents for the command reaching the drives
 * (delayed), with the sensor offsets on psi and phi (effect sensor_offset). */
void trms_model_outputs(const trms_model *m, double y[TRMS_NY]);

/* The same outputs for the state x in place of m->x (a state read from dense output). */
void trms_model_outputs_of(const trms_model *m, const double x[TRMS_NX], double y[TRMS_NY]);

/* The state derivative dx = f(x, u_d) at m->time, for the command reaching the drives. */
trms_status trms_model_derivatives(const trms_model *m, double dx[TRMS_NX]);

/* The Jacobian of trms_jacobian at m->time, for the command reaching the drives. */
trms_status trms_model_jacobian(const trms_model *m, double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU]);

/* Deep copy for FMU states; reallocates dst's history when the capacities differ. */
trms_status trms_model_copy(trms_model *dst, const trms_model *src);

/* Frees the history; the rest of m stays valid. */
void trms_model_free(trms_model *m);

/* History access for FMU-state serialisation: the k-th oldest sample (k < m->count). */
const trms_input_sample *trms_model_sample(const trms_model *m, size_t k);

/* Replaces the history by an empty one with the given capacity (0 frees it). */
trms_status trms_model_reserve(trms_model *m, size_t capacity);

/* Appends a sample as the newest; TRMS_ERR_DELAY_BUFFER when the history is full. */
trms_status trms_model_push(trms_model *m, double t, const double u[TRMS_NU]);

#endif
