/* Drives the FMU binary through the plain FMI 2.0 C API, without Python, so that valgrind sees
 * only the FMU and long runs cost no interpreter time. Built by tests/fmi_driver.py.
 *
 *   fmu_driver cycles <trms.so> <guid> <vrs> <n> [leak]
 *       n instantiate/initialize/step/free cycles with FMU-state get/set/serialize/deserialize,
 *       corrupted byte strings, an illegal call and fmi2Reset on the way; every third cycle
 *       leaves an FMU state to fmi2FreeInstance; with `leak` the driver forgets to free the
 *       instance (and its FMU states) in every cycle (to show that valgrind notices)
 *   fmu_driver run <trms.so> <guid> <vrs> <duration> <h> <u_m mean> <u_m amplitude> <u_t mean>
 *                  <u_t amplitude> <period> [r:<vr>=<value> | i:<vr>=<value> ...]
 *       one simulation at the communication step h with square inputs (mean +- amplitude, starting
 *       high), the given Real and Integer start values; reports the solver work per step, and the
 *       state and work one period before the end (prefixed mark_)
 *
 * <vrs> lists the value references of u_m,u_t,psi,phi,psi_dot,phi_dot,omega_m,omega_t,i_m,i_t,
 * psi_start,solver, comma-separated.
 *
 * Prints key=value lines. Exit status 0 unless the driver itself could not run. The environment
 * variable TRMS_DRIVER_RESOURCES, when set, is the fmuResourceLocation (a file URI).
 *
 * Portable: on Windows (built with mingw-w64, run under wine by tests/test_win64.py) the binary is
 * trms.dll, loaded with LoadLibrary. */
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetDebugLoggingTYPE *set_debug_logging;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} api;

/* What the logger saw; the component environment points here. */
typedef struct {
    long errors;      /* messages with status fmi2Error */
    long solver;      /* logSolver lines of fmi2DoStep */
    long rhs_total;   /* right-hand-side evaluations they report */
    long rhs_max;     /* the most in one communication step */
    char last_error[2048]; /* the last message with status fmi2Error or fmi2Discard */
} log_counts;

#ifdef _WIN32
static void *dlopen(const char *path, int flags)
{
    (void)flags;
    return (void *)LoadLibraryA(path);
}

static const char *dlerror(void)
{
    return "LoadLibrary failed";
}

static void *dlsym(void *lib, const char *name)
{
    FARPROC f = GetProcAddress((HMODULE)lib, name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

static int dlclose(void *lib)
{
    return FreeLibrary((HMODULE)lib) ? 0 : 1;
}

#define RTLD_NOW 0
#define RTLD_LOCAL 0
#endif

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

/* ISO C has no cast from object to function pointers; POSIX guarantees dlsym results fit. */
#define LOAD(field, name) do { void *f_ = symbol(lib, name); memcpy(&a->field, &f_, sizeof f_); } while (0)

static void load(api *a, const char *path)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
    a->lib = lib;
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(set_debug_logging, "fmi2SetDebugLogging");
    LOAD(setup_experiment, "fmi2SetupExperiment");
    LOAD(enter_initialization_mode, "fmi2EnterInitializationMode");
    LOAD(exit_initialization_mode, "fmi2ExitInitializationMode");
    LOAD(reset, "fmi2Reset");
    LOAD(get_real, "fmi2GetReal");
    LOAD(set_real, "fmi2SetReal");
    LOAD(set_integer, "fmi2SetInteger");
    LOAD(do_step, "fmi2DoStep");
    LOAD(get_state, "fmi2GetFMUstate");
    LOAD(set_state, "fmi2SetFMUstate");
    LOAD(free_state, "fmi2FreeFMUstate");
    LOAD(serialized_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)name;
    (void)category;
    log_counts *counts = (log_counts *)env;
    long n;
    if (status == fmi2Error || status == fmi2Discard) {
        counts->errors += status == fmi2Error;
        snprintf(counts->last_error, sizeof counts->last_error, "%s", message);
    } else if (sscanf(message, "fmi2DoStep: t = %*g, %ld right-hand-side", &n) == 1) {
        counts->solver++;
        counts->rhs_total += n;
        counts->rhs_max = n > counts->rhs_max ? n : counts->rhs_max;
    }
}

static fmi2Component instantiate(const api *a, const char *guid, log_counts *counts, fmi2CallbackFunctions *cb,
                                 int logging_on)
{
    cb->logger = logger;
    cb->allocateMemory = NULL;
    cb->freeMemory = NULL;
    cb->stepFinished = NULL;
    cb->componentEnvironment = counts;
    /* the FMU's resources/ as a file URI (an augmented FMU's start values), when given */
    const char *resources = getenv("TRMS_DRIVER_RESOURCES");
    return a->instantiate("driver", fmi2CoSimulation, guid, resources ? resources : "", cb, fmi2False,
                          logging_on ? fmi2True : fmi2False);
}

static double square(double t, double mean, double amplitude, double period)
{
    return fmod(t, period) < 0.5 * period ? mean + amplitude : mean - amplitude;
}

/* ---- cycles ---------------------------------------------------------------------------------- */

enum { N_INPUTS = 2, N_OUTPUTS = 8 };

typedef struct {
    fmi2ValueReference u[N_INPUTS], y[N_OUTPUTS], psi_start, solver;
} refs;

static refs parse_refs(const char *text)
{
    unsigned v[N_INPUTS + N_OUTPUTS + 2];
    const int n = sscanf(text, "%u,%u,%u,%u,%u,%u,%u,%u,%u,%u,%u,%u", &v[0], &v[1], &v[2], &v[3], &v[4],
                         &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11]);
    if (n != N_INPUTS + N_OUTPUTS + 2) {
        fprintf(stderr, "bad value reference list %s\n", text);
        exit(2);
    }
    refs r;
    for (int k = 0; k < N_INPUTS; ++k) r.u[k] = v[k];
    for (int k = 0; k < N_OUTPUTS; ++k) r.y[k] = v[N_INPUTS + k];
    r.psi_start = v[N_INPUTS + N_OUTPUTS];
    r.solver = v[N_INPUTS + N_OUTPUTS + 1];
    return r;
}

static int steps(const api *a, fmi2Component c, double *t, int n, const refs *vr, double y[N_OUTPUTS])
{
    for (int k = 0; k < n; ++k) {
        const double u[N_INPUTS] = {1.2 + 0.4 * sin(*t), 0.3 * cos(*t)};
        if (a->set_real(c, vr->u, N_INPUTS, u) != fmi2OK || a->do_step(c, *t, 0.01, fmi2True) != fmi2OK) {
            return 0;
        }
        *t += 0.01;
    }
    return a->get_real(c, vr->y, N_OUTPUTS, y) == fmi2OK;
}

/* One cycle; returns the number of checks that failed. */
static int cycle(const api *a, const char *guid, int i, const refs *vr, log_counts *counts, int leak)
{
    fmi2CallbackFunctions cb;
    fmi2Component c = instantiate(a, guid, counts, &cb, i % 2);
    if (!c) {
        return 1;
    }
    int failed = 0;
    const double psi_start = 0.1 * (i % 5);
    const fmi2Integer solver = i % 2;
    double t = 0.0, first[N_OUTPUTS], again[N_OUTPUTS], y[N_OUTPUTS];
    failed += a->setup_experiment(c, i % 3 == 0, 1e-7, 0.0, fmi2False, 0.0) != fmi2OK;
    failed += a->enter_initialization_mode(c) != fmi2OK;
    failed += a->set_real(c, &vr->psi_start, 1, &psi_start) != fmi2OK;
    failed += a->set_integer(c, &vr->solver, 1, &solver) != fmi2OK;
    failed += a->exit_initialization_mode(c) != fmi2OK;
    failed += !steps(a, c, &t, 5, vr, y);

    fmi2FMUstate state = NULL, restored = NULL;
    size_t size = 0;
    failed += a->get_state(c, &state) != fmi2OK;
    const double t_state = t;
    failed += !steps(a, c, &t, 3, vr, first);
    failed += a->serialized_size(c, state, &size) != fmi2OK;
    fmi2Byte *bytes = malloc(size);
    failed += !bytes || a->serialize(c, state, bytes, size) != fmi2OK;
    failed += bytes && a->deserialize(c, bytes, size, &restored) != fmi2OK;
    failed += a->set_state(c, restored) != fmi2OK;
    t = t_state;
    failed += !steps(a, c, &t, 3, vr, again) || memcmp(first, again, sizeof first) != 0;
    failed += a->get_state(c, &state) != fmi2OK; /* overwrites the first state in place */

    /* untrusted bytes: truncated, then one byte flipped; both rejected, the second from Error */
    const long errors_before = counts->errors;
    if (bytes) {
        failed += a->deserialize(c, bytes, size - 1, &restored) != fmi2Error;
        bytes[size / 2] ^= 0x5a;
        failed += a->deserialize(c, bytes, size, &restored) != fmi2Error;
    }
    failed += a->do_step(c, t, 0.01, fmi2True) != fmi2Error; /* illegal in the Error state */
    failed += counts->errors - errors_before != 3;
    if (i % 4 == 0) {
        failed += a->reset(c) != fmi2OK;
        failed += a->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK;
        failed += a->enter_initialization_mode(c) != fmi2OK;
        failed += a->exit_initialization_mode(c) != fmi2OK;
        t = 0.0;
        failed += !steps(a, c, &t, 2, vr, y);
    }
    free(bytes);
    if (i % 3 != 0) {
        a->free_state(c, &state); /* else fmi2FreeInstance frees it */
    }
    a->free_state(c, &restored);
    if (!leak) {
        a->free_instance(c);
    }
    return failed;
}

static int run_cycles(const api *a, const char *guid, int n, const refs *vr, int leak)
{
    log_counts counts;
    memset(&counts, 0, sizeof counts);
    long failed = 0;
    for (int i = 0; i < n; ++i) {
        failed += cycle(a, guid, i, vr, &counts, leak);
    }
    /* a wrong GUID is refused and logged */
    fmi2CallbackFunctions cb;
    const long errors_before = counts.errors;
    fmi2Component bad = instantiate(a, "{not-the-guid}", &counts, &cb, 0);
    failed += bad != NULL || counts.errors != errors_before + 1;
    printf("cycles=%d\nfailed_checks=%ld\nerrors_logged=%ld\n", n, failed, counts.errors);
    return 0;
}

/* ---- run ------------------------------------------------------------------------------------- */

static int set_start_value(const api *a, fmi2Component c, const char *spec)
{
    unsigned vr;
    double value;
    if (sscanf(spec, "r:%u=%lf", &vr, &value) == 2) {
        const fmi2ValueReference r = vr;
        return a->set_real(c, &r, 1, &value) == fmi2OK;
    }
    int integer;
    if (sscanf(spec, "i:%u=%d", &vr, &integer) == 2) {
        const fmi2ValueReference r = vr;
        return a->set_integer(c, &r, 1, &integer) == fmi2OK;
    }
    fprintf(stderr, "bad start value %s\n", spec);
    exit(2);
}

static int run(const api *a, const char *guid, const refs *vr, int argc, char **argv)
{
    const double duration = atof(argv[0]), h = atof(argv[1]);
    const double um = atof(argv[2]), am = atof(argv[3]), ut = atof(argv[4]), at = atof(argv[5]);
    const double period = atof(argv[6]);
    log_counts counts;
    memset(&counts, 0, sizeof counts);
    fmi2CallbackFunctions cb;
    fmi2Component c = instantiate(a, guid, &counts, &cb, 0);
    const char *solver_category[] = {"logSolver"};
    int ok = c && a->set_debug_logging(c, fmi2True, 1, solver_category) == fmi2OK &&
             a->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK &&
             a->enter_initialization_mode(c) == fmi2OK;
    for (int k = 7; ok && k < argc; ++k) {
        ok = set_start_value(a, c, argv[k]);
    }
    ok = ok && a->exit_initialization_mode(c) == fmi2OK;
    const long n = lround(duration / h);
    const long mark = n - lround(period / h);
    long done = 0, nonfinite = 0, mark_rhs = 0;
    double y[N_OUTPUTS] = {0}, y_mark[N_OUTPUTS] = {0};
    fmi2Status status = ok ? fmi2OK : fmi2Error;
    for (long k = 0; status == fmi2OK && k < n; ++k) {
        const double t = (double)k * h;
        const double u[N_INPUTS] = {square(t, um, am, period), square(t, ut, at, period)};
        status = a->set_real(c, vr->u, N_INPUTS, u);
        status = status == fmi2OK ? a->do_step(c, t, h, fmi2True) : status;
        if (status == fmi2OK && a->get_real(c, vr->y, N_OUTPUTS, y) == fmi2OK) {
            done++;
            for (int j = 0; j < N_OUTPUTS; ++j) {
                nonfinite += !isfinite(y[j]);
            }
        }
        if (done == mark) {
            memcpy(y_mark, y, sizeof y);
            mark_rhs = counts.rhs_total;
        }
    }
    printf("steps=%ld\nstatus=%d\nnonfinite=%ld\nsolver_lines=%ld\nrhs_total=%ld\nrhs_max=%ld\n",
           done, (int)status, nonfinite, counts.solver, counts.rhs_total, counts.rhs_max);
    printf("psi=%.17g\nphi=%.17g\nomega_m=%.17g\nomega_t=%.17g\n", y[0], y[1], y[4], y[5]);
    printf("mark_steps=%ld\nmark_rhs_total=%ld\n", mark, mark_rhs);
    printf("mark_psi=%.17g\nmark_phi=%.17g\nmark_omega_m=%.17g\nmark_omega_t=%.17g\n", y_mark[0], y_mark[1],
           y_mark[4], y_mark[5]);
    printf("error=%s\n", counts.last_error);
    if (c) {
        a->free_instance(c);
    }
    return 0;
}

int main(int argc, char **argv)
{
    const int cycles = (argc == 6 || (argc == 7 && strcmp(argv[6], "leak") == 0)) && strcmp(argv[1], "cycles") == 0;
    if (!cycles && !(argc >= 12 && strcmp(argv[1], "run") == 0)) {
        fprintf(stderr, "usage: see the comment at the top of fmu_driver.c\n");
        return 2;
    }
    api a;
    load(&a, argv[2]);
    const refs vr = parse_refs(argv[4]);
    const int rc = cycles ? run_cycles(&a, argv[3], atoi(argv[5]), &vr, argc == 7)
                          : run(&a, argv[3], &vr, argc - 5, argv + 5);
    dlclose(a.lib);
    return rc;
}
