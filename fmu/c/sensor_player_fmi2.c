/* Sensor player: an FMI 2.0 Co-Simulation FMU that adds recorded noise and a dead time to n signals.
 *
 * Generated around by masmpc fmu.sensor_player (which defines SP_GUID, SP_N, SP_N_INSTANTS, SP_DELAY and SP_DT
 * with -D flags). The noise is the resource file resources/noise.f64: SP_N_INSTANTS rows of SP_N IEEE-754
 * float64 values, little-endian, row-major (row k = the noise draw e_k of instant k).
 *
 * Value references: inputs x_i are 0 .. SP_N - 1, outputs y_i are SP_N .. 2 SP_N - 1 (i = vr - SP_N).
 * Instant k: 0 at initialisation, k + 1 after each doStep (one instant per communication step; the table's
 * instants are SP_DT apart). Output i at instant k:
 *     (k >= SP_DELAY ? x_i(k - SP_DELAY) : 0) + e_k[i]
 * where x_i(j) is, for SP_DELAY = 0, the current input (direct feedthrough: a getReal after a setReal at the
 * same instant sees the new input), and for SP_DELAY >= 1 the input the FMU held when doStep was called at
 * instant j (the last SP_DELAY of them are kept in a ring). This is scenarios.controllers.Sensors bit for bit
 * (one IEEE addition per output).
 * Errors (wrong GUID, a missing or short table, a non-finite input, setting an output, a step to an instant
 * beyond the table, a bad step) are logged with category logStatusError and return fmi2Error (NULL for
 * fmi2Instantiate); a refused call changes nothing.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "resource_table.inc"

#define SP_RING (SP_DELAY > 0 ? SP_DELAY : 1) /* rows of the ring (one unused row for SP_DELAY = 0) */

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    double *noise; /* SP_N_INSTANTS x SP_N */
    double *ring;  /* SP_RING x SP_N: row j % SP_DELAY = the inputs committed by the doStep of instant j */
    double x[SP_N];
    double time;
    long k;
} Sensors;



static void sp_restart(Sensors *m, double t0) {
    m->time = t0;
    m->k = 0;
    for (int i = 0; i < SP_N; i++) m->x[i] = 0.0; /* the inputs' start values */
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
    if (!guid || strcmp(guid, SP_GUID) != 0) { rt_log(cb, name, "GUID does not match the model description"); return NULL; }
    if (!res || rt_resource_path(res, "noise.f64", path, sizeof path) != 0) { rt_log(cb, name, "no resource location"); return NULL; }
    Sensors *m = calloc(1, sizeof(Sensors));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    m->noise = rt_read_table(path, (size_t)SP_N_INSTANTS * SP_N);
    m->ring = calloc((size_t)SP_RING * SP_N, sizeof(double));
    if (!m->noise || !m->ring) {
        snprintf(msg, sizeof msg, "noise table %s: expected %ld x %d float64 values", path, (long)SP_N_INSTANTS, SP_N);
        rt_log(cb, name, msg);
        free(m->noise);
        free(m->ring);
        free(m);
        return NULL;
    }
    sp_restart(m, 0.0);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Sensors *m = (Sensors *)c;
    if (!m) return;
    free(m->noise);
    free(m->ring);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0, fmi2Boolean stopDef,
                               fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    Sensors *m = (Sensors *)c;
    m->time = t0;
    m->k = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    sp_restart((Sensors *)c, 0.0);
    return fmi2OK;
}

/* the sensor reading i at the current instant */
static double sp_output(const Sensors *m, int i) {
    double base = 0.0;
    if (SP_DELAY == 0) base = m->x[i];
    else if (m->k >= SP_DELAY) base = m->ring[(size_t)(m->k % SP_RING) * SP_N + i]; /* committed at k - SP_DELAY */
    return base + m->noise[(size_t)m->k * SP_N + i];
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Sensors *m = (Sensors *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= 2 * SP_N) { rt_log(&m->cb, m->name, "fmi2GetReal: unknown value reference"); return fmi2Error; }
        value[i] = vr[i] < SP_N ? m->x[vr[i]] : sp_output(m, (int)(vr[i] - SP_N));
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Sensors *m = (Sensors *)c;
    char msg[200];
    for (size_t i = 0; i < nvr; i++) { /* all checked before any is stored */
        if (vr[i] >= 2 * SP_N) {
            snprintf(msg, sizeof msg, "fmi2SetReal: unknown value reference %u", (unsigned)vr[i]);
        } else if (vr[i] >= SP_N) {
            snprintf(msg, sizeof msg, "fmi2SetReal: value reference %u is output %u (only the inputs can be set)",
                     (unsigned)vr[i], (unsigned)(vr[i] - SP_N + 1));
        } else if (!isfinite(value[i])) {
            snprintf(msg, sizeof msg, "fmi2SetReal: input %u (value reference %u) must be finite, got %g",
                     (unsigned)(vr[i] + 1), (unsigned)vr[i], value[i]);
        } else {
            continue;
        }
        rt_log(&m->cb, m->name, msg);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) m->x[vr[i]] = value[i];
    return fmi2OK;
}

/* fmi2Status fn(c, vr, nvr, value): OK for no variables, else an error (the sensors have Real variables only). */
#define SP_REFUSE(fn, T) \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, T value[]) { \
        (void)vr; (void)value; \
        if (nvr == 0) return fmi2OK; \
        rt_log(&((Sensors *)c)->cb, ((Sensors *)c)->name, #fn ": the sensor player has no such variables"); \
        return fmi2Error; \
    }
SP_REFUSE(fmi2GetInteger, fmi2Integer)
SP_REFUSE(fmi2GetBoolean, fmi2Boolean)
SP_REFUSE(fmi2GetString, fmi2String)
SP_REFUSE(fmi2SetInteger, const fmi2Integer)
SP_REFUSE(fmi2SetBoolean, const fmi2Boolean)
SP_REFUSE(fmi2SetString, const fmi2String)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Sensors *m = (Sensors *)c;
    char msg[300];
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        snprintf(msg, sizeof msg, "doStep: expected a finite time and a step > 0 s, got t = %g s, h = %g s", t, h);
        rt_log(&m->cb, m->name, msg);
        return fmi2Error;
    }
    if (m->k + 1 >= SP_N_INSTANTS) {
        snprintf(msg, sizeof msg, "doStep: instant %ld is beyond the noise table, which has %ld instants "
                 "(0 .. %ld, one every %g s)", m->k + 1, (long)SP_N_INSTANTS, (long)SP_N_INSTANTS - 1, SP_DT);
        rt_log(&m->cb, m->name, msg);
        return fmi2Error;
    }
    if (SP_DELAY > 0) memcpy(m->ring + (size_t)(m->k % SP_RING) * SP_N, m->x, sizeof m->x);
    m->time = t + h;
    m->k += 1;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Sensors *m = (Sensors *)c;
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
