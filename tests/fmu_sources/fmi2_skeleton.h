/* Minimal FMI 2.0 Co-Simulation skeleton shared by the test FMUs.
 *
 * A model file includes the generated "model_vars.h" (N_REALS, N_INTEGERS, N_BOOLEANS, MODEL_GUID,
 * X_<name> index macros and REAL_STARTS / INTEGER_STARTS / BOOLEAN_STARTS initialisers), then this
 * header, then defines
 *   static void model_init(Data *d);                     initial outputs and states from parameters
 *   static void model_outputs(Data *d);                  outputs that depend directly on inputs
 *   static int  model_step(Data *d, double t, double h); advance from t to t + h, 0 = ok
 * Value references: reals 0..N_REALS-1, integers follow, then booleans.
 * All variables live in one plain struct, so FMU state get/set/serialize is a memcpy.
 * Functions not implemented here are generated as stubs returning fmi2Error (tests/fmu_testlib.py).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    double r[N_REALS + 1];
    int i[N_INTEGERS + 1];
    int b[N_BOOLEANS + 1];
    double time;
} Data;

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    char name[128];
} Model;

#define R(name) (d->r[X_##name])
#define I(name) (d->i[X_##name])
#define B(name) (d->b[X_##name])

static void model_init(Data *d);
static void model_outputs(Data *d);
static int model_step(Data *d, double t, double h);

static const double real_starts[N_REALS + 1] = REAL_STARTS;
static const int integer_starts[N_INTEGERS + 1] = INTEGER_STARTS;
static const int boolean_starts[N_BOOLEANS + 1] = BOOLEAN_STARTS;

static void logmsg(Model *m, fmi2Status s, const char *msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, s, "logStatusError", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, MODEL_GUID) != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    memcpy(m->d.r, real_starts, sizeof real_starts);
    memcpy(m->d.i, integer_starts, sizeof integer_starts);
    memcpy(m->d.b, boolean_starts, sizeof boolean_starts);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Model *)c)->d.time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { model_init(&((Model *)c)->d); return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    model_init(&((Model *)c)->d);
    model_outputs(&((Model *)c)->d);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c;
    memcpy(m->d.r, real_starts, sizeof real_starts);
    memcpy(m->d.i, integer_starts, sizeof integer_starts);
    memcpy(m->d.b, boolean_starts, sizeof boolean_starts);
    return fmi2OK;
}

#define CHECK_VR(vr, n) if ((vr) >= (n)) { logmsg(m, fmi2Error, "bad value reference"); return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *m = c;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], N_REALS); v[k] = m->d.r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Model *m = c;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS, N_INTEGERS); v[k] = m->d.i[vr[k] - N_REALS];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Model *m = c;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS - N_INTEGERS, N_BOOLEANS); v[k] = m->d.b[vr[k] - N_REALS - N_INTEGERS];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], N_REALS); m->d.r[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS, N_INTEGERS); m->d.i[vr[k] - N_REALS] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS - N_INTEGERS, N_BOOLEANS); m->d.b[vr[k] - N_REALS - N_INTEGERS] = v[k] != 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Data *copy = *s ? (Data *)*s : malloc(sizeof(Data));
    if (!copy) return fmi2Error;
    *copy = ((Model *)c)->d;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { ((Model *)c)->d = *(Data *)s; return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; free(*s); *s = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s; *size = sizeof(Data); return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte buf[], size_t size) {
    (void)c; if (size != sizeof(Data)) return fmi2Error; memcpy(buf, s, sizeof(Data)); return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte buf[], size_t size, fmi2FMUstate *s) {
    (void)c;
    if (size != sizeof(Data)) return fmi2Error;
    Data *copy = malloc(sizeof(Data));
    if (!copy) return fmi2Error;
    memcpy(copy, buf, sizeof(Data));
    *s = copy;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Model *m = c;
    (void)noSetPrior;
    if (model_step(&m->d, t, h) != 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "model_step failed at t=%.17g", t);
        logmsg(m, fmi2Error, msg);
        return fmi2Error;
    }
    m->d.time = t + h;
    return fmi2OK;
}
