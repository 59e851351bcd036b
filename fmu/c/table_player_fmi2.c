/* Table player: an FMI 2.0 Co-Simulation FMU without inputs that plays a recorded table of signals.
 *
 * Generated around by masmpc fmu.table_player (which defines TP_GUID, TP_N_OUT, TP_N_SAMPLES and TP_DT with
 * -D flags). The table is the resource file resources/table.f64: TP_N_SAMPLES rows of TP_N_OUT IEEE-754
 * float64 values, little-endian, row-major (row k = the values at t_k = k * TP_DT).
 *
 * Output at time t (the instance's current time, t0 at initialisation, t + h after doStep(t, h)):
 *     row k = nearbyint(t / TP_DT), the default rounding mode (to nearest, ties to even, as Python's
 *     round), clamped to [0, TP_N_SAMPLES - 1]: a sample-and-hold of the record. Outputs are value
 *     references 0 .. TP_N_OUT - 1.
 * Errors (wrong GUID, a missing or short table, a setter call, a NaN step) are logged with category
 * logStatusError and return fmi2Error (NULL for fmi2Instantiate).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "resource_table.inc"

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    double *table; /* TP_N_SAMPLES x TP_N_OUT */
    double time;
    long row;
} Player;


static long tp_row(double t) {
    double k = nearbyint(t / TP_DT);
    if (!(k > 0.0)) return 0; /* also NaN */
    if (k > (double)(TP_N_SAMPLES - 1)) return TP_N_SAMPLES - 1;
    return (long)k;
}


const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)visible; (void)logging;
    char path[4096], msg[4400];
    if (type != fmi2CoSimulation) { rt_log(cb, name, "only Co-Simulation is provided"); return NULL; }
    if (!guid || strcmp(guid, TP_GUID) != 0) { rt_log(cb, name, "GUID does not match the model description"); return NULL; }
    if (!res || rt_resource_path(res, "table.f64", path, sizeof path) != 0) { rt_log(cb, name, "no resource location"); return NULL; }
    Player *m = calloc(1, sizeof(Player));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    m->table = rt_read_table(path, (size_t)TP_N_SAMPLES * TP_N_OUT);
    if (!m->table) {
        snprintf(msg, sizeof msg, "table %s: expected %ld x %d float64 values", path, (long)TP_N_SAMPLES, TP_N_OUT);
        rt_log(cb, name, msg);
        free(m->table);
        free(m);
        return NULL;
    }
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Player *m = (Player *)c;
    if (!m) return;
    free(m->table);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0, fmi2Boolean stopDef,
                               fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    Player *m = (Player *)c;
    m->time = t0;
    m->row = tp_row(t0);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Player *m = (Player *)c;
    m->time = 0.0;
    m->row = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Player *m = (Player *)c;
    const double *row = m->table + (size_t)m->row * TP_N_OUT;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= TP_N_OUT) { rt_log(&m->cb, m->name, "unknown value reference"); return fmi2Error; }
        value[i] = row[vr[i]];
    }
    return fmi2OK;
}

/* fmi2Status fn(c, vr, nvr, value): OK for no variables, else the error `why` (the player has outputs only). */
#define TP_REFUSE(fn, T, why) \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        (void)vr; (void)value; \
        if (nvr == 0) return fmi2OK; \
        rt_log(&((Player *)c)->cb, ((Player *)c)->name, #fn ": the table player has " why); \
        return fmi2Error; \
    }
TP_REFUSE(fmi2GetInteger, fmi2Integer, "no such variables")
TP_REFUSE(fmi2GetBoolean, fmi2Boolean, "no such variables")
TP_REFUSE(fmi2GetString, fmi2String, "no such variables")
TP_REFUSE(fmi2SetReal, const fmi2Real, "no inputs or parameters")
TP_REFUSE(fmi2SetInteger, const fmi2Integer, "no inputs or parameters")
TP_REFUSE(fmi2SetBoolean, const fmi2Boolean, "no inputs or parameters")
TP_REFUSE(fmi2SetString, const fmi2String, "no inputs or parameters")

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Player *m = (Player *)c;
    if (!isfinite(t) || !isfinite(h) || h < 0.0) { rt_log(&m->cb, m->name, "doStep: bad time or step"); return fmi2Error; }
    m->time = t + h;
    m->row = tp_row(m->time);
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Player *m = (Player *)c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}
