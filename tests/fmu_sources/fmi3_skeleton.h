/* Minimal FMI 3.0 Co-Simulation skeleton shared by the test FMUs; same model interface as
 * fmi2_skeleton.h. Value references: reals, then integers (Int32), then booleans, then VR_TIME for
 * the independent variable. Unimplemented functions are generated stubs returning fmi3Error.
 */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

typedef struct {
    double r[N_REALS + 1];
    int i[N_INTEGERS + 1];
    int b[N_BOOLEANS + 1];
    double time;
} Data;

typedef struct {
    Data d;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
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

static void logmsg(Model *m, fmi3Status s, const char *msg) {
    if (m->log) m->log(m->env, s, "logStatusError", msg);
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean early,
                                         const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback upd) {
    (void)name; (void)res; (void)visible; (void)logging; (void)eventMode; (void)early; (void)req; (void)nreq;
    (void)upd;
    if (strcmp(token, MODEL_GUID) != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    memcpy(m->d.r, real_starts, sizeof real_starts);
    memcpy(m->d.i, integer_starts, sizeof integer_starts);
    memcpy(m->d.b, boolean_starts, sizeof boolean_starts);
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Model *)c)->d.time = t0;
    model_init(&((Model *)c)->d);
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    model_init(&((Model *)c)->d);
    model_outputs(&((Model *)c)->d);
    return fmi3OK;
}
fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) {
    Model *m = c;
    memcpy(m->d.r, real_starts, sizeof real_starts);
    memcpy(m->d.i, integer_starts, sizeof integer_starts);
    memcpy(m->d.b, boolean_starts, sizeof boolean_starts);
    return fmi3OK;
}

#define CHECK_VR(vr, n) if ((vr) >= (n)) { logmsg(m, fmi3Error, "bad value reference"); return fmi3Error; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = c;
    (void)nv;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == VR_TIME) { v[k] = m->d.time; continue; }
        CHECK_VR(vr[k], N_REALS); v[k] = m->d.r[vr[k]];
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    Model *m = c;
    (void)nv;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS, N_INTEGERS); v[k] = m->d.i[vr[k] - N_REALS];
    }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    Model *m = c;
    (void)nv;
    model_outputs(&m->d);
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS - N_INTEGERS, N_BOOLEANS); v[k] = m->d.b[vr[k] - N_REALS - N_INTEGERS] != 0;
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                          size_t nv) {
    Model *m = c;
    (void)nv;
    for (size_t k = 0; k < n; k++) { CHECK_VR(vr[k], N_REALS); m->d.r[vr[k]] = v[k]; }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    Model *m = c;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS, N_INTEGERS); m->d.i[vr[k] - N_REALS] = v[k];
    }
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[],
                          size_t nv) {
    Model *m = c;
    (void)nv;
    for (size_t k = 0; k < n; k++) {
        CHECK_VR(vr[k] - N_REALS - N_INTEGERS, N_BOOLEANS); m->d.b[vr[k] - N_REALS - N_INTEGERS] = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    Data *copy = *s ? (Data *)*s : malloc(sizeof(Data));
    if (!copy) return fmi3Error;
    *copy = ((Model *)c)->d;
    *s = copy;
    return fmi3OK;
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { ((Model *)c)->d = *(Data *)s; return fmi3OK; }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { (void)c; free(*s); *s = NULL; return fmi3OK; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size) {
    (void)c; (void)s; *size = sizeof(Data); return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte buf[], size_t size) {
    (void)c; if (size != sizeof(Data)) return fmi3Error; memcpy(buf, s, sizeof(Data)); return fmi3OK;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte buf[], size_t size, fmi3FMUState *s) {
    (void)c;
    if (size != sizeof(Data)) return fmi3Error;
    Data *copy = malloc(sizeof(Data));
    if (!copy) return fmi3Error;
    memcpy(copy, buf, sizeof(Data));
    *s = copy;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventNeeded, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *lastTime) {
    Model *m = c;
    (void)noSetPrior;
    *eventNeeded = false; *terminate = false; *early = false;
    if (model_step(&m->d, t, h) != 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "model_step failed at t=%.17g", t);
        logmsg(m, fmi3Error, msg);
        *lastTime = t;
        return fmi3Error;
    }
    m->d.time = t + h;
    *lastTime = t + h;
    return fmi3OK;
}
