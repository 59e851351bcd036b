/* FMI 3.0 Co-Simulation wrapper of a model core of the core interface fmu_core.h (the plant's plant_core.c,
 * the MR damper's mr_damper_core.c; the generated fmu_model.h includes its header). Written for masmpc.
 *
 * Functions of the standard that the FMU does not provide are generated into the stubs (fmu/writer.py,
 * core_sources): they log the reason and return fmi3Error.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_model.h" /* generated: includes the model core's header */

typedef struct {
    PlantInstance core;       /* first member: a Fmi3Plant* is a PlantInstance* */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logMessage;
    char name[256];
} Fmi3Plant;

static void log_fmi3(PlantInstance *p, int is_error, const char *message) {
    Fmi3Plant *m = (Fmi3Plant *)p;
    char text[1024];
    if (!m->logMessage) return;
    snprintf(text, sizeof text, "[%s] %s", m->name, message);
    m->logMessage(m->env, is_error ? fmi3Error : fmi3OK, is_error ? "logStatusError" : "logDebug", text);
}

#define CORE(c) ((PlantInstance *)(c))
#define STATUS(expr) ((expr) ? fmi3Error : fmi3OK)
#define NEED(c) if (!(c)) return fmi3Error

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    NEED(instance);
    CORE(instance)->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmi3Plant *m;
    const char *why = NULL;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, PLANT_GUID) != 0)
        why = "instantiationToken does not match " PLANT_GUID;
    else if (eventModeUsed) why = "event mode is not supported (hasEventMode=false)";
    else if (nRequiredIntermediateVariables) why = "intermediate variable access is not supported";
    if (why) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", why);
        return NULL;
    }
    m = (Fmi3Plant *)calloc(1, sizeof(Fmi3Plant));
    if (!m) return NULL;
    m->env = instanceEnvironment;
    m->logMessage = logMessage;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    plant_init(&m->core, log_fmi3, loggingOn ? 1 : 0);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    NEED(instance);
    if (plant_set_start_time(CORE(instance), "fmi3EnterInitializationMode", startTime)) return fmi3Error;
    return STATUS(plant_enter_init(CORE(instance), "fmi3EnterInitializationMode"));
}

/* fmi3Status fn(fmi3Instance instance): the core's call on the instance. */
#define FORWARD(fn, call)                                                                               \
    fmi3Status fn(fmi3Instance instance) {                                                              \
        NEED(instance);                                                                                 \
        return STATUS(call(CORE(instance), #fn));                                                       \
    }

FORWARD(fmi3ExitInitializationMode, plant_exit_init)
FORWARD(fmi3Terminate, plant_terminate)
FORWARD(fmi3Reset, plant_reset)

/* 0 if the call has one value per value reference (the FMU has scalar variables only), else the failure. */
static int scalars_only(fmi3Instance instance, const char *fn, size_t nValues, size_t nValueReferences) {
    if (nValues == nValueReferences) return 0;
    return plant_fail(CORE(instance), "%s: nValues = %lu but nValueReferences = %lu (this FMU has scalar "
                      "variables only)", fn, (unsigned long)nValues, (unsigned long)nValueReferences);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    NEED(instance);
    if (scalars_only(instance, "fmi3GetFloat64", nValues, nValueReferences)) return fmi3Error;
    return STATUS(plant_get_real(CORE(instance), "fmi3GetFloat64", valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    NEED(instance);
    if (scalars_only(instance, "fmi3SetFloat64", nValues, nValueReferences)) return fmi3Error;
    return STATUS(plant_set_real(CORE(instance), "fmi3SetFloat64", valueReferences, nValueReferences, values));
}

#define NO_VARIABLES(fn, ctype, kind)                                                                   \
    fmi3Status fn(fmi3Instance instance, const fmi3ValueReference valueReferences[],                   \
                  size_t nValueReferences, ctype values[], size_t nValues) {                            \
        (void)valueReferences; (void)values; (void)nValues;                                             \
        NEED(instance);                                                                                 \
        return STATUS(plant_no_variables(CORE(instance), #fn, kind, nValueReferences));                 \
    }

NO_VARIABLES(fmi3GetFloat32, fmi3Float32, "Float32")
NO_VARIABLES(fmi3GetInt8, fmi3Int8, "Int8")
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES(fmi3GetInt16, fmi3Int16, "Int16")
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES(fmi3GetInt32, fmi3Int32, "Int32")
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES(fmi3GetInt64, fmi3Int64, "Int64")
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES(fmi3GetBoolean, fmi3Boolean, "Boolean")
NO_VARIABLES(fmi3GetString, fmi3String, "String")
NO_VARIABLES(fmi3SetFloat32, const fmi3Float32, "Float32")
NO_VARIABLES(fmi3SetInt8, const fmi3Int8, "Int8")
NO_VARIABLES(fmi3SetUInt8, const fmi3UInt8, "UInt8")
NO_VARIABLES(fmi3SetInt16, const fmi3Int16, "Int16")
NO_VARIABLES(fmi3SetUInt16, const fmi3UInt16, "UInt16")
NO_VARIABLES(fmi3SetInt32, const fmi3Int32, "Int32")
NO_VARIABLES(fmi3SetUInt32, const fmi3UInt32, "UInt32")
NO_VARIABLES(fmi3SetInt64, const fmi3Int64, "Int64")
NO_VARIABLES(fmi3SetUInt64, const fmi3UInt64, "UInt64")
NO_VARIABLES(fmi3SetBoolean, const fmi3Boolean, "Boolean")
NO_VARIABLES(fmi3SetString, const fmi3String, "String")

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    NEED(instance && nContinuousStates);
    *nContinuousStates = 0;   /* Co-Simulation only: no continuous states are exposed */
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    NEED(instance && nEventIndicators);
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    int rc;
    (void)noSetFMUStatePriorToCurrentPoint;
    NEED(instance);
    rc = plant_do_step(CORE(instance), "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = CORE(instance)->s.time;
    return STATUS(rc);
}

/* ---------------------------------------------------------------- FMU state */

#define ALLOC_STATE(c) (malloc(sizeof(PlantState)))
#define FREE_STATE(c, s) (free(s))
#include "fmu_state_calls.inc"

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    NEED(instance && FMUState);
    return STATUS(state_get(instance, "fmi3GetFMUState", FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    NEED(instance);
    return STATUS(state_set(instance, "fmi3SetFMUState", FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    NEED(instance && FMUState);
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    NEED(instance && size);
    *size = plant_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    NEED(instance);
    return STATUS(state_serialize(instance, "fmi3SerializeFMUState", FMUState, serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    NEED(instance && FMUState);
    return STATUS(state_deserialize(instance, "fmi3DeserializeFMUState", serializedState, size, FMUState));
}
