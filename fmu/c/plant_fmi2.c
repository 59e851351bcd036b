/* FMI 2.0 Co-Simulation wrapper of a model core of the core interface fmu_core.h (the plant's plant_core.c,
 * the MR damper's mr_damper_core.c; the generated fmu_model.h includes its header). Written for masmpc.
 *
 * Functions of the standard that the FMU does not provide are generated into the stubs (fmu/writer.py,
 * core_sources): they log the reason and return fmi2Error.
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h" /* generated: includes the model core's header */

typedef struct {
    PlantInstance core;       /* first member: a Fmi2Plant* is a PlantInstance* */
    fmi2CallbackFunctions cb;
    char name[256];
} Fmi2Plant;

static void log_fmi2(PlantInstance *p, int is_error, const char *message) {
    Fmi2Plant *m = (Fmi2Plant *)p;
    if (m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, m->name, is_error ? fmi2Error : fmi2OK,
                     is_error ? "logStatusError" : "logDebug", "%s", message);
}

#define CORE(c) ((PlantInstance *)(c))
#define STATUS(expr) ((expr) ? fmi2Error : fmi2OK)
#define NEED(c) if (!(c)) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    NEED(c);
    CORE(c)->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Fmi2Plant *m;
    const char *why = NULL;
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (fmuType != fmi2CoSimulation) why = "this FMU supports Co-Simulation only";
    else if (!fmuGUID || strcmp(fmuGUID, PLANT_GUID) != 0) why = "GUID does not match " PLANT_GUID;
    if (why) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                              fmi2Error, "logStatusError", "fmi2Instantiate: %s", why);
        return NULL;
    }
    m = (Fmi2Plant *)functions->allocateMemory(1, sizeof(Fmi2Plant));
    if (!m) return NULL;
    m->cb = *functions;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    plant_init(&m->core, log_fmi2, loggingOn ? 1 : 0);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmi2Plant *m = (Fmi2Plant *)c;
    if (m) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    NEED(c);
    return STATUS(plant_set_start_time(CORE(c), "fmi2SetupExperiment", startTime));
}

/* fmi2Status fn(fmi2Component c): the core's call on the instance. */
#define FORWARD(fn, call)                                                                               \
    fmi2Status fn(fmi2Component c) {                                                                    \
        NEED(c);                                                                                        \
        return STATUS(call(CORE(c), #fn));                                                              \
    }

FORWARD(fmi2EnterInitializationMode, plant_enter_init)
FORWARD(fmi2ExitInitializationMode, plant_exit_init)
FORWARD(fmi2Terminate, plant_terminate)
FORWARD(fmi2Reset, plant_reset)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    NEED(c);
    return STATUS(plant_get_real(CORE(c), "fmi2GetReal", vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    NEED(c);
    return STATUS(plant_set_real(CORE(c), "fmi2SetReal", vr, nvr, value));
}

#define NO_VARIABLES(fn, ctype, kind)                                                                   \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) {          \
        (void)vr; (void)value;                                                                          \
        NEED(c);                                                                                        \
        return STATUS(plant_no_variables(CORE(c), #fn, kind, nvr));                                     \
    }

NO_VARIABLES(fmi2GetInteger, fmi2Integer, "Integer")
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean, "Boolean")
NO_VARIABLES(fmi2GetString, fmi2String, "String")
NO_VARIABLES(fmi2SetInteger, const fmi2Integer, "Integer")
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean, "Boolean")
NO_VARIABLES(fmi2SetString, const fmi2String, "String")

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NEED(c);
    return STATUS(plant_do_step(CORE(c), "fmi2DoStep", currentCommunicationPoint, communicationStepSize));
}

/* ---------------------------------------------------------------- FMU state */

#define ALLOC_STATE(c) (((Fmi2Plant *)(c))->cb.allocateMemory(1, sizeof(PlantState)))
#define FREE_STATE(c, s) (((Fmi2Plant *)(c))->cb.freeMemory(s))
#include "fmu_state_calls.inc"

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    NEED(c && FMUstate);
    return STATUS(state_get(c, "fmi2GetFMUstate", FMUstate));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    NEED(c);
    return STATUS(state_set(c, "fmi2SetFMUstate", FMUstate));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    NEED(c && FMUstate);
    if (*FMUstate) FREE_STATE(c, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    NEED(c && size);
    *size = plant_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    NEED(c);
    return STATUS(state_serialize(c, "fmi2SerializeFMUstate", FMUstate, serializedState, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    NEED(c && FMUstate);
    return STATUS(state_deserialize(c, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate));
}

/* ---------------------------------------------------------------- Co-Simulation status */

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    NEED(c && value);
    if (s != fmi2DoStepStatus)
        return STATUS(plant_unsupported(CORE(c), "fmi2GetStatus", "only fmi2DoStepStatus is provided"));
    *value = CORE(c)->s.phase == PHASE_ERROR ? fmi2Error : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    NEED(c && value);
    if (s != fmi2LastSuccessfulTime)
        return STATUS(plant_unsupported(CORE(c), "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is provided"));
    *value = CORE(c)->s.time;
    return fmi2OK;
}
