/* FMI 2.0 Model Exchange and Co-Simulation interface of the trms FMU.
 *
 * Generic glue: a state machine that checks every call, value-reference dispatch through the
 * table generated from modelDescription.xml, logging, FMU states, start values from resources/.
 * It holds no physics; that is trms_core.c, integrated by trms_solver.c and stepped by the model
 * instance of trms_model.c (Co-Simulation), or evaluated for the importer's integrator (Model
 * Exchange). */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "trms_model.h"
#include "trms_resources.h"

/* ---- instance ---------------------------------------------------------------------------- */

typedef enum {
    StartAndEnd = 1 << 0,
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete = 1 << 3,
    StepInProgress = 1 << 4,
    StepFailed = 1 << 5,
    StepCanceled = 1 << 6,
    Terminated = 1 << 7,
    Error = 1 << 8,
    Fatal = 1 << 9,
    EventMode = 1 << 10,         /* Model Exchange (FMI 2.0 section 3.2.4) */
    ContinuousTimeMode = 1 << 11
} machine_state;

/* The interface an instance was instantiated for; a function's mask names the interfaces it
 * belongs to besides the states it is legal in. */
enum { IF_CS = 1 << 14, IF_ME = 1 << 15, IF_BOTH = IF_CS | IF_ME };

enum { LOG_EVENTS, LOG_WARNING, LOG_DISCARD, LOG_ERROR, LOG_SOLVER, N_CATEGORIES };
static const char *const CATEGORIES[N_CATEGORIES] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logSolver"};

/* Everything an FMU state must restore to continue bit-identically. The model owns its input
 * history (input delay), so snapshots are copied with copy_snapshot, never by assignment. */
typedef struct {
    machine_state state;
    trms_model m;
    double master_tolerance; /* from fmi2SetupExperiment, 0 when not given */
    int rel_tol_set;         /* rel_tol was set explicitly: it wins over the master's tolerance */
    int terminated;          /* fmi2GetBooleanStatus(fmi2Terminated) after a discarded step */
} snapshot;

struct instance;

/* An FMU state handed to the master: a snapshot in the registry of the instance that made it.
 * The master's pointer is only ever compared with the registry's entries (find_state); a
 * pointer that is not there (another instance's state, one freed already, garbage) is refused
 * without being dereferenced. The magic and the owner are checked as well, against corruption. */
typedef struct held_state {
    uint32_t magic;
    const struct instance *owner;
    struct held_state *next;
    snapshot s;
} held_state;

typedef struct instance {
    snapshot s;
    int interface;      /* IF_CS or IF_ME */
    trms_params start;  /* the start values: the XML's defaults, or resources/start_values.txt */
    held_state *states; /* live FMU states of this instance, newest first; freed with it */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int log_on[N_CATEGORIES];
    char msg[1024];
} instance;

#define SNAPSHOT_MAGIC 0x54524d53u /* "TRMS" */

/* ---- state masks (FMI 2.0 sections 3.2.3 and 4.2.4: the Model Exchange and Co-Simulation
 * state machines). The states of the two never overlap, so one mask serves both interfaces; the
 * IF_ bits say which interface a function belongs to. -------------------------------------- */

#define ANY_STATE (Instantiated | InitializationMode | StepComplete | StepFailed | StepCanceled | \
                   Terminated | Error | EventMode | ContinuousTimeMode)
#define MASK_SetDebugLogging (ANY_STATE | IF_BOTH)
#define MASK_SetupExperiment (Instantiated | IF_BOTH)
#define MASK_EnterInitializationMode (Instantiated | IF_BOTH)
#define MASK_ExitInitializationMode (InitializationMode | IF_BOTH)
#define MASK_Terminate (StepComplete | StepFailed | StepCanceled | EventMode | ContinuousTimeMode | IF_BOTH)
#define MASK_Reset (ANY_STATE | IF_BOTH)
#define MASK_GetValue (InitializationMode | StepComplete | StepFailed | StepCanceled | Terminated | Error | \
                       EventMode | ContinuousTimeMode | IF_BOTH)
#define MASK_SetValue (Instantiated | InitializationMode | StepComplete | EventMode | ContinuousTimeMode | IF_BOTH)
#define MASK_FMUstate (ANY_STATE | IF_BOTH)
#define MASK_DoStep (StepComplete | IF_CS)
#define MASK_CancelStep (StepInProgress | IF_CS)
#define MASK_GetStatus (StepComplete | StepFailed | StepCanceled | Terminated | IF_CS)
#define MASK_InputDerivatives (Instantiated | InitializationMode | StepComplete | IF_CS)
#define MASK_OutputDerivatives (StepComplete | StepFailed | StepCanceled | Terminated | Error | IF_CS)
#define MASK_EnterEventMode (EventMode | ContinuousTimeMode | IF_ME)
#define MASK_NewDiscreteStates (EventMode | IF_ME)
#define MASK_EnterContinuousTimeMode (EventMode | IF_ME)
#define MASK_CompletedIntegratorStep (ContinuousTimeMode | IF_ME)
#define MASK_SetTime (EventMode | ContinuousTimeMode | IF_ME)
#define MASK_SetContinuousStates (ContinuousTimeMode | IF_ME)
#define MASK_GetDerivatives (InitializationMode | EventMode | ContinuousTimeMode | Terminated | Error | IF_ME)

/* ---- logging ------------------------------------------------------------------------------ */

/* Errors, warnings and discarded steps are always logged; the other categories when enabled. */
static int logged(const instance *in, int category)
{
    return category == LOG_ERROR || category == LOG_WARNING || category == LOG_DISCARD || in->log_on[category];
}

/* The logger treats the message as a printf format: every '%' doubled. */
static void escape_format(const char *text, char *escaped, size_t size)
{
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < size; ++i) {
        if (text[i] == '%') {
            escaped[j++] = '%';
        }
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
}

static void log_message(instance *in, int category, fmi2Status status, const char *fmt, ...)
{
    if (!in->logger || !logged(in, category)) {
        return;
    }
    char text[sizeof in->msg + 256], escaped[2 * sizeof text];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    escape_format(text, escaped, sizeof escaped);
    in->logger(in->env, in->name, status, CATEGORIES[category], escaped);
}

/* One line "<function>: <text><suffix>" on `category`, the text formatted from fmt and ap. */
static void report(instance *in, int category, fmi2Status status, const char *function, const char *suffix,
                   const char *fmt, va_list ap)
{
    char text[sizeof in->msg];
    vsnprintf(text, sizeof text, fmt, ap);
    log_message(in, category, status, "%s: %s%s", function, text, suffix);
}

/* Every fmi2Error puts the instance into the Error state: FMI 2.0 allows only getters,
 * fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance after it. Values are left as they were. */
static fmi2Status error(instance *in, const char *function, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(in, LOG_ERROR, fmi2Error, function, "", fmt, ap);
    va_end(ap);
    in->s.state = Error;
    return fmi2Error;
}

/* fmi2DoStep could not reach the end of the communication step (FMI 2.0 section 4.2.3): the
 * instance stays at the last successful time, in the StepFailed state, where the master may read
 * values and fmi2GetRealStatus(fmi2LastSuccessfulTime), then terminate, reset, or set an earlier
 * FMU state. `terminate` is what fmi2GetBooleanStatus(fmi2Terminated) then says. */
static fmi2Status discard(instance *in, const char *function, int terminate, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(in, LOG_DISCARD, fmi2Discard, function, "", fmt, ap);
    va_end(ap);
    in->s.state = StepFailed;
    in->s.terminated = terminate;
    return fmi2Discard;
}

/* An optional function this FMU does not provide, or a variant of one it does not support: the
 * call returns fmi2Error with one logged line, and the instance stays in its state (a refused
 * optional call says nothing about the simulation, which may go on). */
static fmi2Status refuse(instance *in, const char *function, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(in, LOG_ERROR, fmi2Error, function, "; the instance is unchanged", fmt, ap);
    va_end(ap);
    return fmi2Error;
}

static int allowed(instance *in, int mask, const char *function)
{
    if (!in) {
        return 0;
    }
    if (!(in->s.state & mask) || !(in->interface & mask)) {
        error(in, function, "Illegal call sequence.");
        return 0;
    }
    return 1;
}

#define CHECK(c, mask, function)                 \
    instance *in = (instance *)(c);              \
    if (!allowed(in, mask, function)) {          \
        return fmi2Error;                        \
    }

#define CHECK_ARRAYS(function, vr, nvr, value)                                            \
    if ((nvr) > 0 && (!(vr) || !(value))) {                                               \
        return error(in, function, "vr[] or value[] is NULL for nvr = %zu", (size_t)(nvr)); \
    }

/* ---- values ------------------------------------------------------------------------------- */

static void outputs(instance *in, double y[TRMS_NY])
{
    trms_model_outputs(&in->s.m, y);
}

static char *param_address(instance *in, const trms_var_info *v)
{
    return (char *)&in->s.m.p + v->index;
}

static const trms_var_info *lookup(instance *in, const char *function, fmi2ValueReference vr,
                                   trms_kind kind)
{
    static const char *const KIND[] = {"Real", "Integer", "Boolean"};
    if (vr >= TRMS_N_VARS) {
        error(in, function, "unknown value reference %u", (unsigned)vr);
        return NULL;
    }
    const trms_var_info *v = &trms_vars[vr];
    if (v->kind != kind) {
        error(in, function, "variable %s (vr %u) is of type %s, not %s", v->name, (unsigned)vr,
              KIND[v->kind], KIND[kind]);
        return NULL;
    }
    return v;
}

/* Before fmi2ExitInitializationMode the state is the *_start parameters, so that outputs read in
 * Initialization Mode (they are InitialUnknowns) follow the start values set so far. */
static void follow_start_values(instance *in)
{
    if (in->s.state & (Instantiated | InitializationMode)) {
        trms_initial_state(&in->s.m.p, in->s.m.x);
    }
}

/* Inputs are settable in any set-state; fixed parameters only before initialization ends. */
static int settable(instance *in, const char *function, const trms_var_info *v)
{
    if (v->causality == TRMS_OUTPUT || v->causality == TRMS_LOCAL) {
        error(in, function, "%s %s cannot be set", v->causality == TRMS_OUTPUT ? "output" : "state derivative", v->name);
        return 0;
    }
    if (v->causality == TRMS_PARAMETER && !(in->s.state & (Instantiated | InitializationMode))) {
        error(in, function, "parameter %s is fixed: set it before fmi2ExitInitializationMode", v->name);
        return 0;
    }
    return 1;
}

/* A value outside the variable's [min, max] of modelDescription.xml is refused when it is set:
 * FMI 2.0 (section 2.2.7) declares min and max the region the FMU is designed for and lets it
 * refuse values outside where that matters; here the bounds are the physics' signs and ranges. */
static int within_bounds(instance *in, const char *function, const trms_var_info *v, double value)
{
    if (trms_check_bound(v, value, in->msg, sizeof in->msg) != TRMS_OK) {
        error(in, function, "%s; nothing was set", in->msg);
        return 0;
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    CHECK(c, MASK_GetValue, "fmi2GetReal")
    CHECK_ARRAYS("fmi2GetReal", vr, nvr, value)
    double y[TRMS_NY], dx[TRMS_NX];
    int have_dx = 0;
    outputs(in, y);
    for (size_t k = 0; k < nvr; ++k) {
        const trms_var_info *v = lookup(in, "fmi2GetReal", vr[k], TRMS_REAL);
        if (!v) {
            return fmi2Error;
        }
        if (v->causality == TRMS_LOCAL && !have_dx) { /* a state derivative: f(x, u) now */
            if (trms_model_derivatives(&in->s.m, dx) != TRMS_OK) {
                return error(in, "fmi2GetReal", "%s cannot be evaluated at t = %.17g: the right-hand side is "
                             "singular or not finite", v->name, in->s.m.time);
            }
            have_dx = 1;
        }
        switch (v->causality) {
        case TRMS_INPUT: value[k] = in->s.m.u[v->index]; break;
        case TRMS_OUTPUT: value[k] = y[v->index]; break;
        case TRMS_LOCAL: value[k] = dx[v->index]; break;
        default: memcpy(&value[k], param_address(in, v), sizeof(double)); break;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    CHECK(c, MASK_SetValue, "fmi2SetReal")
    CHECK_ARRAYS("fmi2SetReal", vr, nvr, value)
    /* validate the whole call first so that a rejected call changes nothing */
    for (size_t k = 0; k < nvr; ++k) {
        const trms_var_info *v = lookup(in, "fmi2SetReal", vr[k], TRMS_REAL);
        if (!v || !settable(in, "fmi2SetReal", v)) {
            return fmi2Error;
        }
        if (!isfinite(value[k])) {
            return error(in, "fmi2SetReal", "value %g for %s is not finite; nothing was set", value[k], v->name);
        }
        if (!within_bounds(in, "fmi2SetReal", v, value[k])) {
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < nvr; ++k) {
        const trms_var_info *v = &trms_vars[vr[k]];
        if (v->causality == TRMS_INPUT) {
            in->s.m.u[v->index] = value[k];
        } else {
            in->s.rel_tol_set |= (vr[k] == TRMS_VR_rel_tol);
            memcpy(param_address(in, v), &value[k], sizeof(double));
        }
    }
    follow_start_values(in);
    return fmi2OK;
}

/* Integer and Boolean variables are all parameters stored as int in trms_params. */
static fmi2Status get_ints(fmi2Component c, const char *function, trms_kind kind,
                           const fmi2ValueReference vr[], size_t nvr, int value[])
{
    CHECK(c, MASK_GetValue, function)
    CHECK_ARRAYS(function, vr, nvr, value)
    for (size_t k = 0; k < nvr; ++k) {
        const trms_var_info *v = lookup(in, function, vr[k], kind);
        if (!v) {
            return fmi2Error;
        }
        memcpy(&value[k], param_address(in, v), sizeof(int));
    }
    return fmi2OK;
}

static fmi2Status set_ints(fmi2Component c, const char *function, trms_kind kind,
                           const fmi2ValueReference vr[], size_t nvr, const int value[])
{
    CHECK(c, MASK_SetValue, function)
    CHECK_ARRAYS(function, vr, nvr, value)
    for (size_t k = 0; k < nvr; ++k) {
        const trms_var_info *v = lookup(in, function, vr[k], kind);
        if (!v || !settable(in, function, v) || (kind == TRMS_INTEGER && !within_bounds(in, function, v, value[k]))) {
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < nvr; ++k) {
        const int stored = kind == TRMS_BOOLEAN ? (value[k] != fmi2False) : value[k];
        memcpy(param_address(in, &trms_vars[vr[k]]), &stored, sizeof(int));
    }
    follow_start_values(in);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_ints(c, "fmi2GetInteger", TRMS_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_ints(c, "fmi2SetInteger", TRMS_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_ints(c, "fmi2GetBoolean", TRMS_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_ints(c, "fmi2SetBoolean", TRMS_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    CHECK(c, MASK_GetValue, "fmi2GetString")
    CHECK_ARRAYS("fmi2GetString", vr, nvr, value)
    return nvr == 0 ? fmi2OK : error(in, "fmi2GetString", "unknown value reference %u: the FMU has no String variables", (unsigned)vr[0]);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    CHECK(c, MASK_SetValue, "fmi2SetString")
    CHECK_ARRAYS("fmi2SetString", vr, nvr, value)
    return nvr == 0 ? fmi2OK : error(in, "fmi2SetString", "unknown value reference %u: the FMU has no String variables", (unsigned)vr[0]);
}

/* ---- lifecycle ---------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

static void set_start_values(instance *in)
{
    trms_model_reset(&in->s.m);
    in->s.m.p = in->start;
    trms_initial_state(&in->s.m.p, in->s.m.x);
    in->s.master_tolerance = 0.0;
    in->s.rel_tol_set = 0;
    in->s.terminated = 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "?";
    const char *problem = NULL;
    if (!logger) {
        return NULL; /* FMI 2.0 requires functions->logger; without it no error could be reported */
    }
    if (!instanceName || !instanceName[0]) {
        problem = "fmi2Instantiate: instanceName is missing";
    } else if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        problem = "fmi2Instantiate: fmuType must be fmi2ModelExchange or fmi2CoSimulation";
    }
    trms_params start;
    trms_default_params(&start);
    char why[512] = "";
    const trms_resource_status found =
        problem ? TRMS_RESOURCES_NONE : trms_read_start_values(fmuResourceLocation, fmuGUID, trms_guid, &start, why, sizeof why);
    char text[sizeof why + 128];
    if (found == TRMS_RESOURCES_BAD) {
        snprintf(text, sizeof text, "fmi2Instantiate: resources/%s refused, nothing applied: %s",
                 TRMS_START_VALUES_FILE, why);
        problem = text;
    } else if (!problem && found == TRMS_RESOURCES_NONE && (!fmuGUID || strcmp(fmuGUID, trms_guid) != 0)) {
        problem = "fmi2Instantiate: GUID does not match modelDescription.xml of this binary (an augmented FMU "
                  "needs its resources/" TRMS_START_VALUES_FILE ", which is missing)";
    }
    if (problem) {
        char escaped[2 * sizeof text];
        escape_format(problem, escaped, sizeof escaped);
        logger(env, name, fmi2Error, "logStatusError", escaped);
        return NULL;
    }
    instance *in = calloc(1, sizeof *in);
    if (!in || !(in->name = malloc(strlen(instanceName) + 1))) {
        free(in);
        logger(env, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(in->name, instanceName);
    in->logger = logger;
    in->env = env;
    in->interface = fmuType == fmi2ModelExchange ? IF_ME : IF_CS;
    in->start = start;
    /* loggingOn enables every category but logSolver, one line per step, which the importer
     * asks for by name in fmi2SetDebugLogging */
    for (int k = 0; k < N_CATEGORIES; ++k) {
        in->log_on[k] = loggingOn && k != LOG_SOLVER;
    }
    set_start_values(in);
    in->s.state = Instantiated;
    log_message(in, LOG_EVENTS, fmi2OK, "fmi2Instantiate: GUID %s", fmuGUID);
    return in;
}

static void free_held(held_state *h);

void fmi2FreeInstance(fmi2Component c)
{
    instance *in = (instance *)c;
    if (in) {
        while (in->states) { /* FMU states the master did not free end with their instance */
            held_state *h = in->states;
            in->states = h->next;
            free_held(h);
        }
        trms_model_free(&in->s.m);
        free(in->name);
        free(in);
    }
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    CHECK(c, MASK_SetDebugLogging, "fmi2SetDebugLogging")
    if (nCategories > 0 && !categories) {
        return error(in, "fmi2SetDebugLogging", "categories[] is NULL for nCategories = %zu", nCategories);
    }
    int next[N_CATEGORIES];
    memcpy(next, in->log_on, sizeof next);
    for (size_t k = 0; k < nCategories; ++k) {
        int found = -1;
        for (int j = 0; j < N_CATEGORIES; ++j) {
            if (categories[k] && strcmp(categories[k], CATEGORIES[j]) == 0) {
                found = j;
            }
        }
        if (found < 0) {
            return error(in, "fmi2SetDebugLogging", "unknown log category \"%s\"",
                         categories[k] ? categories[k] : "(null)");
        }
        next[found] = loggingOn != fmi2False;
    }
    if (nCategories == 0) { /* every category, but logSolver only by name */
        for (int j = 0; j < N_CATEGORIES; ++j) {
            next[j] = loggingOn != fmi2False && j != LOG_SOLVER;
        }
    }
    memcpy(in->log_on, next, sizeof next);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    CHECK(c, MASK_SetupExperiment, "fmi2SetupExperiment")
    if (!isfinite(startTime)) {
        return error(in, "fmi2SetupExperiment", "startTime %g is not finite", startTime);
    }
    if (stopTimeDefined && !(stopTime >= startTime)) {
        return error(in, "fmi2SetupExperiment", "stopTime %g is before startTime %g", stopTime, startTime);
    }
    if (toleranceDefined && !(tolerance > 0.0 && tolerance < 1.0)) {
        return error(in, "fmi2SetupExperiment", "tolerance %g must lie in (0, 1)", tolerance);
    }
    /* the master's tolerance, when given, becomes rel_tol unless rel_tol is set explicitly */
    in->s.master_tolerance = toleranceDefined ? tolerance : 0.0;
    in->s.m.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(c, MASK_EnterInitializationMode, "fmi2EnterInitializationMode")
    in->s.state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(c, MASK_ExitInitializationMode, "fmi2ExitInitializationMode")
    if (in->s.master_tolerance > 0.0 && !in->s.rel_tol_set) {
        in->s.m.p.rel_tol = in->s.master_tolerance;
    }
    if (in->interface == IF_ME && in->s.m.p.T_d > 0.0) {
        /* u(t - T_d) needs the input history, which only fmi2DoStep sees: FMI 2.0 Model Exchange
         * has no delayed inputs, so the effect is Co-Simulation only */
        return error(in, "fmi2ExitInitializationMode", "input delay T_d = %g s (effect input_delay) is available in "
                     "Co-Simulation only: Model Exchange cannot express a delayed input; set T_d = 0 or use the "
                     "Co-Simulation interface", in->s.m.p.T_d);
    }
    if (trms_model_initialize(&in->s.m, in->msg, sizeof in->msg) != TRMS_OK) {
        return error(in, "fmi2ExitInitializationMode", "%s", in->msg);
    }
    in->s.state = in->interface == IF_ME ? EventMode : StepComplete;
    in->s.terminated = 0;
    log_message(in, LOG_EVENTS, fmi2OK, "fmi2ExitInitializationMode: t = %g", in->s.m.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(c, MASK_Terminate, "fmi2Terminate")
    in->s.state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(c, MASK_Reset, "fmi2Reset")
    set_start_values(in);
    in->s.state = Instantiated;
    log_message(in, LOG_EVENTS, fmi2OK, "fmi2Reset");
    return fmi2OK;
}

/* ---- co-simulation -------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c, MASK_DoStep, "fmi2DoStep")
    const double t0 = in->s.m.time, h = communicationStepSize;
    if (!(h > 0.0) || !isfinite(h)) {
        return error(in, "fmi2DoStep", "communicationStepSize %g must be positive and finite", h);
    }
    if (!(fabs(currentCommunicationPoint - t0) <= 1e-9 * fmax(1.0, fabs(t0)))) {
        return error(in, "fmi2DoStep", "currentCommunicationPoint %.17g does not match the FMU time %.17g",
                     currentCommunicationPoint, t0);
    }
    const double t1 = currentCommunicationPoint + h;
    if (!isfinite(t1) || !(t1 > t0)) {
        return error(in, "fmi2DoStep", "step end %g is not a finite time after %g", t1, t0);
    }
    const long rhs_before = in->s.m.solver.n_rhs;
    const trms_status st = trms_model_step(&in->s.m, t1, in->msg, sizeof in->msg);
    if (st == TRMS_ERR_MAX_STEPS || st == TRMS_ERR_TOLERANCE || st == TRMS_ERR_NONFINITE || st == TRMS_ERR_SINGULAR) {
        /* max_steps counts per communication step: a shorter one may pass; the others recur */
        const int terminate = st != TRMS_ERR_MAX_STEPS;
        return discard(in, "fmi2DoStep", terminate,
                       "step to t = %.17g s not completed: %s. The FMU stays at the last successful time "
                       "t = %.17g s (fmi2LastSuccessfulTime, fmi2Terminated = %s%s)",
                       t1, in->msg, in->s.m.time, terminate ? "true" : "false",
                       terminate ? "" : ": from an earlier FMU state, shorter communication steps get max_steps each");
    }
    if (st != TRMS_OK) {
        return error(in, "fmi2DoStep", "%s; state kept at t = %.17g", in->msg, t0);
    }
    log_message(in, LOG_SOLVER, fmi2OK, "fmi2DoStep: t = %g, %ld right-hand-side evaluations, next h = %g",
                t1, in->s.m.solver.n_rhs - rhs_before, in->s.m.solver.h);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    CHECK(c, MASK_CancelStep, "fmi2CancelStep")
    return fmi2Error; /* unreachable: fmi2DoStep never returns fmi2Pending */
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    CHECK(c, MASK_InputDerivatives, "fmi2SetRealInputDerivatives")
    return nvr == 0 ? fmi2OK : refuse(in, "fmi2SetRealInputDerivatives", "inputs are held constant (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)order; (void)value;
    CHECK(c, MASK_OutputDerivatives, "fmi2GetRealOutputDerivatives")
    return nvr == 0 ? fmi2OK : refuse(in, "fmi2GetRealOutputDerivatives", "output derivatives are not provided (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    CHECK(c, MASK_GetStatus, "fmi2GetStatus")
    return refuse(in, "fmi2GetStatus", "no asynchronous step is ever pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(c, MASK_GetStatus, "fmi2GetRealStatus")
    if (!value) {
        return error(in, "fmi2GetRealStatus", "value is NULL");
    }
    if (s != fmi2LastSuccessfulTime) {
        return refuse(in, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is available");
    }
    *value = in->s.m.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    CHECK(c, MASK_GetStatus, "fmi2GetIntegerStatus")
    return refuse(in, "fmi2GetIntegerStatus", "no integer status is defined");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK(c, MASK_GetStatus, "fmi2GetBooleanStatus")
    if (!value) {
        return error(in, "fmi2GetBooleanStatus", "value is NULL");
    }
    if (s != fmi2Terminated) {
        return refuse(in, "fmi2GetBooleanStatus", "only fmi2Terminated is available");
    }
    *value = in->s.terminated ? fmi2True : fmi2False; /* set by a discarded step, see discard() */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    CHECK(c, MASK_GetStatus, "fmi2GetStringStatus")
    return refuse(in, "fmi2GetStringStatus", "no string status is defined");
}

/* ---- FMU states ------------------------------------------------------------------------------ */

/* Deep copy into an existing (or zeroed) snapshot; fails only when out of memory. */
static int copy_snapshot(snapshot *dst, const snapshot *src)
{
    dst->state = src->state;
    dst->master_tolerance = src->master_tolerance;
    dst->rel_tol_set = src->rel_tol_set;
    dst->terminated = src->terminated;
    return trms_model_copy(&dst->m, &src->m) == TRMS_OK;
}

/* A new, zeroed FMU state in the instance's registry; NULL when out of memory. */
static held_state *new_held(instance *in)
{
    held_state *h = calloc(1, sizeof *h);
    if (h) {
        h->magic = SNAPSHOT_MAGIC;
        h->owner = in;
        h->next = in->states;
        in->states = h;
    }
    return h;
}

/* Frees an FMU state already taken out of its registry; the magic is cleared first. */
static void free_held(held_state *h)
{
    h->magic = 0;
    h->owner = NULL;
    trms_model_free(&h->s.m);
    free(h);
}

/* Takes h out of the instance's registry and frees it. */
static void drop_held(instance *in, held_state *h)
{
    for (held_state **link = &in->states; *link; link = &(*link)->next) {
        if (*link == h) {
            *link = h->next;
            free_held(h);
            return;
        }
    }
}

/* The live FMU state of this instance that `state` points to, or NULL (after logging why) when it
 * is not one: `state` is compared with the registry's entries and dereferenced only if found. */
static held_state *find_state(instance *in, const char *function, fmi2FMUstate state)
{
    if (!state) {
        error(in, function, "FMUstate is NULL");
        return NULL;
    }
    for (held_state *h = in->states; h; h = h->next) {
        if ((void *)h == state) {
            if (h->magic != SNAPSHOT_MAGIC || h->owner != in) {
                error(in, function, "FMUstate of instance \"%s\" is corrupted", in->name);
                return NULL;
            }
            return h;
        }
    }
    error(in, function, "FMUstate is not a live FMU state of instance \"%s\": it was freed already, made by "
          "another instance (an FMU state belongs to the instance that made it; fmi2SerializeFMUstate and "
          "fmi2DeSerializeFMUstate carry it to another), or never made by this FMU; nothing was done", in->name);
    return NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK(c, MASK_FMUstate, "fmi2GetFMUstate")
    if (!FMUstate) {
        return error(in, "fmi2GetFMUstate", "FMUstate pointer is NULL");
    }
    /* a non-NULL *FMUstate is one this instance returned before, to be overwritten */
    held_state *h = *FMUstate ? find_state(in, "fmi2GetFMUstate", *FMUstate) : new_held(in);
    if (*FMUstate && !h) {
        return fmi2Error;
    }
    if (!h || !copy_snapshot(&h->s, &in->s)) {
        if (h && !*FMUstate) {
            drop_held(in, h);
        }
        return error(in, "fmi2GetFMUstate", "out of memory");
    }
    *FMUstate = h;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    CHECK(c, MASK_FMUstate, "fmi2SetFMUstate")
    const held_state *h = find_state(in, "fmi2SetFMUstate", FMUstate);
    if (!h) {
        return fmi2Error;
    }
    if (!copy_snapshot(&in->s, &h->s)) {
        return error(in, "fmi2SetFMUstate", "out of memory");
    }
    return fmi2OK;
}

/* NULL, or a NULL *FMUstate, is ignored (FMI 2.0 section 2.1.8). */
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    CHECK(c, MASK_FMUstate, "fmi2FreeFMUstate")
    if (!FMUstate || !*FMUstate) {
        return fmi2OK;
    }
    held_state *h = find_state(in, "fmi2FreeFMUstate", *FMUstate);
    if (!h) {
        return fmi2Error;
    }
    drop_held(in, h);
    *FMUstate = NULL;
    return fmi2OK;
}

/* Serialized form, little-endian regardless of the host, no pointers:
 *   u32 magic "TRMS" | u32 format version | u64 total size | u64 words... |
 *   count x (u64 t, NU x u64 u) | u64 FNV-1a checksum
 * The words are the machine state, the time, x, u, one word per variable in value-reference order
 * (parameters: doubles as IEEE-754 bit patterns, integers as two's complement, Booleans 0 or 1;
 * inputs and outputs, which x and u hold, a zero), the master's tolerance and whether rel_tol was
 * set, whether a discarded step asked to terminate, the solver's step proposal and its three
 * counters, and the capacity and count of the input delay's history, whose held samples (t, u)
 * follow, oldest first.
 *
 * A byte string is untrusted input: the checksum catches accidents, and every word is checked
 * before it is used (a valid checksum is easy to forge), so that nothing reaches the model that
 * fmi2SetReal, fmi2ExitInitializationMode or fmi2DoStep would not have produced. */
enum { FORMAT_VERSION = 5 };
enum { N_WORDS = 2 + TRMS_NX + TRMS_NU + TRMS_N_VARS + 3 + 4 + 2 };
enum { FIXED_SIZE = 4 + 4 + 8 + 8 * N_WORDS + 8, SAMPLE_WORDS = 1 + TRMS_NU };

/* Counters above 2^53 cannot come from a real run. */
#define MAX_COUNT 9007199254740992.0

static size_t serial_size(size_t count)
{
    return FIXED_SIZE + 8 * SAMPLE_WORDS * count;
}

static void put_u64(fmi2Byte *b, uint64_t v)
{
    for (int k = 0; k < 8; ++k) b[k] = (fmi2Byte)(v >> (8 * k));
}

static uint64_t get_u64(const fmi2Byte *b)
{
    uint64_t v = 0;
    for (int k = 0; k < 8; ++k) v |= (uint64_t)(unsigned char)b[k] << (8 * k);
    return v;
}

static uint64_t fnv1a(const fmi2Byte *b, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    for (size_t k = 0; k < n; ++k) {
        h = (h ^ (unsigned char)b[k]) * 1099511628211ull;
    }
    return h;
}

/* Walks the words in one direction: stores to `out`, or loads from `in` and checks each word,
 * keeping the name of the first field that is out of range. */
typedef struct {
    fmi2Byte *out;
    const fmi2Byte *in;
    const char *bad;
} cursor;

static void reject(cursor *c, const char *what)
{
    if (!c->bad) {
        c->bad = what;
    }
}

static uint64_t transfer(cursor *c, uint64_t w)
{
    if (c->out) {
        put_u64(c->out, w);
        c->out += 8;
        return w;
    }
    w = get_u64(c->in);
    c->in += 8;
    return w;
}

/* A finite double no smaller than lo (-HUGE_VAL: any finite value). */
static void field_double(cursor *c, double *d, double lo, const char *what)
{
    uint64_t w = 0;
    if (c->out) {
        memcpy(&w, d, sizeof w);
    }
    w = transfer(c, w);
    memcpy(d, &w, sizeof *d);
    if (!(isfinite(*d) && *d >= lo)) {
        reject(c, what);
    }
}

/* An integer in [lo, hi], decoded from two's complement without overflow; lo when it is not. */
static int64_t field_int(cursor *c, int64_t i, int64_t lo, int64_t hi, const char *what)
{
    const uint64_t w = transfer(c, (uint64_t)i);
    i = w <= (uint64_t)INT64_MAX ? (int64_t)w : -(int64_t)(~w) - 1;
    if (i < lo || i > hi) {
        reject(c, what);
        return lo;
    }
    return i;
}

static int valid_state(int64_t state)
{
    return state == Instantiated || state == InitializationMode || state == StepComplete ||
           state == StepFailed || state == StepCanceled || state == Terminated || state == Error ||
           state == EventMode || state == ContinuousTimeMode;
}

/* The states only one interface reaches: an FMU state of the other interface is refused. */
static int state_of_interface(machine_state state, int interface)
{
    const int cs_only = StepComplete | StepFailed | StepCanceled, me_only = EventMode | ContinuousTimeMode;
    return !(state & (interface == IF_ME ? cs_only : me_only));
}

static void field_parameter(cursor *c, trms_params *p, const trms_var_info *v)
{
    char *addr = (char *)p + v->index;
    /* every parameter within the bounds fmi2SetReal and fmi2SetInteger enforce */
    if (v->kind == TRMS_REAL) {
        double d;
        memcpy(&d, addr, sizeof d);
        field_double(c, &d, -HUGE_VAL, v->name);
        if (trms_check_bound(v, d, NULL, 0) != TRMS_OK) {
            reject(c, v->name);
        }
        memcpy(addr, &d, sizeof d);
    } else {
        int i;
        memcpy(&i, addr, sizeof i);
        const int boolean = v->kind == TRMS_BOOLEAN;
        i = (int)field_int(c, i, boolean ? 0 : INT_MIN, boolean ? 1 : INT_MAX, v->name);
        if (!boolean && trms_check_bound(v, (double)i, NULL, 0) != TRMS_OK) {
            reject(c, v->name);
        }
        memcpy(addr, &i, sizeof i);
    }
}

/* The fixed words. One list drives both directions, so they cannot disagree; when loading, the
 * history's capacity and count land in *capacity and *count, for the caller to check. */
static void fields(cursor *c, snapshot *s, int64_t *capacity, int64_t *count)
{
    const int64_t state = field_int(c, (int64_t)s->state, 0, INT_MAX, "machine state");
    if (!valid_state(state)) {
        reject(c, "machine state");
    }
    s->state = valid_state(state) ? (machine_state)state : Error;
    field_double(c, &s->m.time, -HUGE_VAL, "time");
    for (int k = 0; k < TRMS_NX; ++k) {
        field_double(c, &s->m.x[k], -HUGE_VAL, "state vector");
    }
    for (int k = 0; k < TRMS_NU; ++k) {
        field_double(c, &s->m.u[k], -HUGE_VAL, "input");
    }
    for (int k = 0; k < TRMS_N_VARS; ++k) {
        if (trms_vars[k].causality == TRMS_PARAMETER) {
            field_parameter(c, &s->m.p, &trms_vars[k]);
        } else {
            field_int(c, 0, 0, 0, "unused word");
        }
    }
    field_double(c, &s->master_tolerance, 0.0, "master tolerance");
    if (!(s->master_tolerance < 1.0)) {
        reject(c, "master tolerance");
    }
    s->rel_tol_set = (int)field_int(c, s->rel_tol_set, 0, 1, "rel_tol_set");
    s->terminated = (int)field_int(c, s->terminated, 0, 1, "terminated");
    /* only a discarded step sets it (it stays through fmi2Terminate and later errors) */
    if (s->terminated && !(s->state & (StepFailed | Terminated | Error))) {
        reject(c, "terminated");
    }
    field_double(c, &s->m.solver.h, 0.0, "solver step size");
    s->m.solver.n_steps = (long)field_int(c, s->m.solver.n_steps, 0, (int64_t)MAX_COUNT, "solver step counter");
    s->m.solver.n_rejected = (long)field_int(c, s->m.solver.n_rejected, 0, (int64_t)MAX_COUNT, "solver rejection counter");
    s->m.solver.n_rhs = (long)field_int(c, s->m.solver.n_rhs, 0, (int64_t)MAX_COUNT, "solver evaluation counter");
    *capacity = field_int(c, (int64_t)s->m.capacity, 0, INT_MAX, "history capacity");
    *count = field_int(c, (int64_t)s->m.count, 0, INT_MAX, "history count");
}

static void field_sample(cursor *c, trms_input_sample *sample)
{
    field_double(c, &sample->t, -HUGE_VAL, "history time");
    for (int j = 0; j < TRMS_NU; ++j) {
        field_double(c, &sample->u[j], -HUGE_VAL, "history input");
    }
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    CHECK(c, MASK_FMUstate, "fmi2SerializedFMUstateSize")
    if (!size) {
        return error(in, "fmi2SerializedFMUstateSize", "size is NULL");
    }
    const held_state *h = find_state(in, "fmi2SerializedFMUstateSize", FMUstate);
    if (!h) {
        return fmi2Error;
    }
    *size = serial_size(h->s.m.count);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    CHECK(c, MASK_FMUstate, "fmi2SerializeFMUstate")
    if (!serializedState) {
        return error(in, "fmi2SerializeFMUstate", "serializedState is NULL");
    }
    const held_state *h = find_state(in, "fmi2SerializeFMUstate", FMUstate);
    if (!h) {
        return fmi2Error;
    }
    const snapshot *s = &h->s;
    const size_t total = serial_size(s->m.count);
    if (size < total) {
        return error(in, "fmi2SerializeFMUstate", "buffer of %zu bytes is smaller than %zu", size, total);
    }
    put_u64(serializedState, (uint64_t)SNAPSHOT_MAGIC | ((uint64_t)FORMAT_VERSION << 32));
    put_u64(serializedState + 8, total);
    snapshot copy = *s; /* shallow: storing only reads it */
    cursor out = {serializedState + 16, NULL, NULL};
    int64_t capacity, count;
    fields(&out, &copy, &capacity, &count);
    for (size_t k = 0; k < s->m.count; ++k) {
        trms_input_sample sample = *trms_model_sample(&s->m, k);
        field_sample(&out, &sample);
    }
    put_u64(serializedState + total - 8, fnv1a(serializedState, total - 8));
    return fmi2OK;
}

/* The held samples must be what a run leaves: finite, in time order, none after the present. */
static const char *check_history(const fmi2Byte *b, int64_t count, double time)
{
    cursor load = {NULL, b, NULL};
    double previous = -HUGE_VAL;
    for (int64_t k = 0; k < count && !load.bad; ++k) {
        trms_input_sample sample = {0};
        field_sample(&load, &sample);
        if (!load.bad && !(sample.t >= previous && sample.t <= time)) {
            reject(&load, "history time");
        }
        previous = sample.t;
    }
    return load.bad;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    CHECK(c, MASK_FMUstate, "fmi2DeSerializeFMUstate")
    if (!serializedState || !FMUstate) {
        return error(in, "fmi2DeSerializeFMUstate", "serializedState or FMUstate is NULL");
    }
    /* a non-NULL *FMUstate is one this instance returned before, to be overwritten */
    held_state *target = NULL;
    if (*FMUstate && !(target = find_state(in, "fmi2DeSerializeFMUstate", *FMUstate))) {
        return fmi2Error;
    }
    if (size < FIXED_SIZE) {
        return error(in, "fmi2DeSerializeFMUstate", "expected at least %d bytes, got %zu", (int)FIXED_SIZE, size);
    }
    const uint64_t head = get_u64(serializedState);
    if ((uint32_t)head != SNAPSHOT_MAGIC || (head >> 32) != FORMAT_VERSION || get_u64(serializedState + 8) != size) {
        return error(in, "fmi2DeSerializeFMUstate", "not a trms FMU state of format version %d and %zu bytes",
                     FORMAT_VERSION, size);
    }
    if (get_u64(serializedState + size - 8) != fnv1a(serializedState, size - 8)) {
        return error(in, "fmi2DeSerializeFMUstate", "checksum mismatch: the serialized state is corrupted");
    }
    snapshot s;
    memset(&s, 0, sizeof s);
    cursor load = {NULL, serializedState + 16, NULL};
    int64_t capacity, count;
    fields(&load, &s, &capacity, &count);
    if (load.bad) {
        return error(in, "fmi2DeSerializeFMUstate", "%s is out of range: the serialized state is corrupted", load.bad);
    }
    /* the history exists only with an input delay, with n_delay_max entries */
    if ((capacity != 0 && !(s.m.p.T_d > 0.0 && capacity == s.m.p.n_delay_max)) || count > capacity ||
        size != serial_size((size_t)count)) {
        return error(in, "fmi2DeSerializeFMUstate", "input history of %lld samples in %lld entries is not valid",
                     (long long)count, (long long)capacity);
    }
    const char *bad = check_history(load.in, count, s.m.time);
    if (bad) {
        return error(in, "fmi2DeSerializeFMUstate", "%s is out of range: the serialized state is corrupted", bad);
    }
    if (!state_of_interface(s.state, in->interface)) {
        return error(in, "fmi2DeSerializeFMUstate", "the serialized state is one of the %s interface, this instance is "
                     "%s", in->interface == IF_ME ? "Co-Simulation" : "Model Exchange",
                     in->interface == IF_ME ? "Model Exchange" : "Co-Simulation");
    }
    /* after initialization the parameters must be ones fmi2ExitInitializationMode accepts */
    const int initialized = StepComplete | StepFailed | StepCanceled | Terminated | EventMode | ContinuousTimeMode;
    if ((s.state & initialized) && trms_check_params(&s.m.p, in->msg, sizeof in->msg) != TRMS_OK) {
        return error(in, "fmi2DeSerializeFMUstate", "the serialized state holds invalid parameters: %s", in->msg);
    }
    if ((s.state & initialized) && in->interface == IF_ME && s.m.p.T_d > 0.0) {
        return error(in, "fmi2DeSerializeFMUstate", "the serialized state has an input delay, which Model Exchange "
                     "cannot run");
    }
    if (trms_model_reserve(&s.m, (size_t)capacity) != TRMS_OK) {
        return error(in, "fmi2DeSerializeFMUstate", "out of memory for an input history of %lld entries",
                     (long long)capacity);
    }
    for (int64_t k = 0; k < count; ++k) {
        trms_input_sample sample = {0};
        field_sample(&load, &sample);
        trms_model_push(&s.m, sample.t, sample.u);
    }
    held_state *out = target ? target : new_held(in);
    if (!out) {
        trms_model_free(&s.m);
        return error(in, "fmi2DeSerializeFMUstate", "out of memory");
    }
    trms_model_free(&out->s.m);
    out->s = s; /* hands the history over to out */
    *FMUstate = out;
    return fmi2OK;
}

/* ---- directional derivatives (FMI 2.0 sections 2.1.9, 3.2.2, 4.2.1) --------------------------
 * dvUnknown = J dvKnown with the exact Jacobian of trms_jacobian.c. Unknowns: the outputs and the
 * state derivatives; knowns: the inputs, and in Model Exchange the continuous states (the
 * outputs psi .. omega_t). */

/* The column of the known vr in the Jacobian, or -1. */
static int known_column(const instance *in, fmi2ValueReference vr)
{
    const trms_var_info *v = vr < TRMS_N_VARS ? &trms_vars[vr] : NULL;
    if (v && v->causality == TRMS_INPUT) {
        return TRMS_NX + (int)v->index;
    }
    if (v && in->interface == IF_ME && v->causality == TRMS_OUTPUT && v->index < TRMS_NX) {
        return (int)v->index; /* the outputs psi .. omega_t are the states x[0..5] */
    }
    return -1;
}

/* The row of the unknown vr: a state derivative (dx) or an output (y), or -1. */
static int unknown_row(fmi2ValueReference vr)
{
    const trms_var_info *v = vr < TRMS_N_VARS ? &trms_vars[vr] : NULL;
    if (v && v->causality == TRMS_LOCAL) {
        return (int)v->index;
    }
    return v && v->causality == TRMS_OUTPUT ? TRMS_NX + (int)v->index : -1;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    static const char *const fn = "fmi2GetDirectionalDerivative";
    CHECK(c, MASK_GetValue, fn)
    if ((nUnknown > 0 && (!vUnknown_ref || !dvUnknown)) || (nKnown > 0 && (!vKnown_ref || !dvKnown))) {
        return error(in, fn, "vUnknown_ref[], dvUnknown[], vKnown_ref[] or dvKnown[] is NULL");
    }
    for (size_t k = 0; k < nUnknown; ++k) {
        if (unknown_row(vUnknown_ref[k]) < 0) {
            return error(in, fn, "vUnknown_ref[%zu] = %u is not an output or a state derivative", k,
                         (unsigned)vUnknown_ref[k]);
        }
    }
    for (size_t k = 0; k < nKnown; ++k) {
        if (known_column(in, vKnown_ref[k]) < 0) {
            return error(in, fn, "vKnown_ref[%zu] = %u is not an input%s", k, (unsigned)vKnown_ref[k],
                         in->interface == IF_ME ? " or a continuous state" : "");
        }
        if (!isfinite(dvKnown[k])) {
            return error(in, fn, "dvKnown[%zu] = %g is not finite", k, dvKnown[k]);
        }
    }
    if (in->s.m.p.T_d > 0.0) { /* Co-Simulation only: Model Exchange refuses the delay */
        return refuse(in, fn, "not provided with an input delay (T_d = %g s): the outputs follow the inputs "
                      "T_d later", in->s.m.p.T_d);
    }
    double J[TRMS_NX + TRMS_NY][TRMS_NX + TRMS_NU];
    const trms_status st = trms_model_jacobian(&in->s.m, J);
    if (st != TRMS_OK) { /* as fmi2GetDerivatives: nothing changes, the importer may retry */
        log_message(in, LOG_DISCARD, fmi2Discard, "%s: the Jacobian is %s at t = %.17g s", fn,
                    st == TRMS_ERR_SINGULAR ? "singular" : "not finite", in->s.m.time);
        return fmi2Discard;
    }
    for (size_t i = 0; i < nUnknown; ++i) {
        const double *row = J[unknown_row(vUnknown_ref[i])];
        double sum = 0.0;
        for (size_t k = 0; k < nKnown; ++k) {
            sum += row[known_column(in, vKnown_ref[k])] * dvKnown[k];
        }
        dvUnknown[i] = sum;
    }
    return fmi2OK;
}

/* ---- Model Exchange (FMI 2.0 chapter 3) -----------------------------------------------------
 * The continuous states are those of the core, x = (psi, phi, psi_dot, phi_dot, omega_m,
 * omega_t), with the sensor offsets on the angles: the state variables are the outputs psi and
 * phi of modelDescription.xml, and the offsets are fixed, so d(psi + psi_offset)/dt = psi_dot.
 * The right-hand side is C1 in the states (w*|w| and tanh friction), so there are no event
 * indicators and no events; the inputs' clip, dead zone and saturation act on values the
 * importer changes only between integrator steps. */

static const double *angle_offsets(const instance *in, double offset[TRMS_NX])
{
    memset(offset, 0, TRMS_NX * sizeof *offset);
    offset[TRMS_X_psi] = in->s.m.p.psi_offset;
    offset[TRMS_X_phi] = in->s.m.p.phi_offset;
    return offset;
}

/* The instance of a call with a state-vector argument, legal in `mask`, the vector not NULL and
of the model's length; NULL (the error logged) otherwise. */
static instance *with_state_vector(fmi2Component c, int mask, const char *function, const void *x, size_t nx)
{
    instance *in = (instance *)c;
    if (!allowed(in, mask, function)) {
        return NULL;
    }
    if (!x || nx != TRMS_NX) {
        error(in, function, "the state vector must have nx = %d entries and not be NULL (got %zu)", (int)TRMS_NX, nx);
        return NULL;
    }
    return in;
}

#define CHECK_STATES(c, mask, function, x, nx)                       \
    instance *in = with_state_vector(c, mask, function, x, nx);     \
    if (!in) {                                                       \
        return fmi2Error;                                            \
    }

static fmi2Status enter_mode(fmi2Component c, int mask, const char *function, machine_state mode)
{
    CHECK(c, mask, function)
    in->s.state = mode;
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return enter_mode(c, MASK_EnterEventMode, "fmi2EnterEventMode", EventMode);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    CHECK(c, MASK_NewDiscreteStates, "fmi2NewDiscreteStates")
    if (!info) {
        return error(in, "fmi2NewDiscreteStates", "fmi2EventInfo is NULL");
    }
    /* no discrete states, no time events: one iteration, nothing changes */
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return enter_mode(c, MASK_EnterContinuousTimeMode, "fmi2EnterContinuousTimeMode", ContinuousTimeMode);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c, MASK_CompletedIntegratorStep, "fmi2CompletedIntegratorStep")
    if (!enterEventMode || !terminateSimulation) {
        return error(in, "fmi2CompletedIntegratorStep", "enterEventMode or terminateSimulation is NULL");
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    CHECK(c, MASK_SetTime, "fmi2SetTime")
    if (!isfinite(time)) {
        return error(in, "fmi2SetTime", "time %g is not finite", time);
    }
    in->s.m.time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    CHECK_STATES(c, MASK_SetContinuousStates, "fmi2SetContinuousStates", x, nx)
    for (int k = 0; k < TRMS_NX; ++k) {
        if (!isfinite(x[k])) {
            return error(in, "fmi2SetContinuousStates", "x[%d] = %g (%s) is not finite; nothing was set", k, x[k],
                         trms_state_info_of(k)->name);
        }
    }
    double offset[TRMS_NX];
    angle_offsets(in, offset);
    for (int k = 0; k < TRMS_NX; ++k) {
        in->s.m.x[k] = x[k] - offset[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    CHECK_STATES(c, MASK_GetDerivatives, "fmi2GetContinuousStates", x, nx)
    double offset[TRMS_NX];
    angle_offsets(in, offset);
    for (int k = 0; k < TRMS_NX; ++k) {
        x[k] = in->s.m.x[k] + offset[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    CHECK_STATES(c, MASK_GetDerivatives, "fmi2GetDerivatives", derivatives, nx)
    double dx[TRMS_NX];
    const trms_status st = trms_model_derivatives(&in->s.m, dx);
    if (st != TRMS_OK) {
        /* FMI 2.0 section 2.1.3: the importer may retry with a smaller step; nothing changes */
        log_message(in, LOG_DISCARD, fmi2Discard, "fmi2GetDerivatives: the right-hand side is %s at t = %.17g s",
                    st == TRMS_ERR_SINGULAR ? "singular" : "not finite", in->s.m.time);
        return fmi2Discard;
    }
    memcpy(derivatives, dx, sizeof dx);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators;
    CHECK(c, MASK_GetDerivatives, "fmi2GetEventIndicators")
    return ni == 0 ? fmi2OK : error(in, "fmi2GetEventIndicators", "the FMU has no event indicators (ni = %zu)", ni);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    CHECK_STATES(c, MASK_GetDerivatives, "fmi2GetNominalsOfContinuousStates", x_nominal, nx)
    for (int k = 0; k < TRMS_NX; ++k) {
        x_nominal[k] = 1.0;
    }
    return fmi2OK;
}
