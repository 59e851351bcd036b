/* The core interface of the FMUs on the shared FMI wrappers (plant_fmi2.c, plant_fmi3.c). Written for masmpc.
 *
 * A model core (plant_core.c for the structural plant, mr_damper_core.c for the MR damper) implements these
 * functions on its own state: its header (plant_core.h, mr_damper_core.h) includes this one and defines
 * struct PlantState (everything an FMU state saves: a plain struct, copied by value) and struct
 * PlantInstance, whose first members are
 *     PlantState s;        (with s.time in s and s.phase one of the PHASE_* bits)
 *     int logging_on;
 *     PlantLogFn log;
 * The wrappers include the generated "fmu_model.h", which includes the model's header. The lifecycle, the
 * FMU state and the checks every core shares are in fmu_lifecycle.inc.
 *
 * Every function returning int returns 0 on success; on failure it has logged the reason through the
 * instance's logger and put the instance in the PHASE_ERROR phase.
 */
#ifndef MASMPC_FMU_CORE_H
#define MASMPC_FMU_CORE_H

#include <stddef.h>

enum {
    PHASE_INSTANTIATED = 1,
    PHASE_INIT = 2,
    PHASE_STEP = 4,
    PHASE_TERMINATED = 8,
    PHASE_ERROR = 16
};

typedef struct PlantState PlantState;
typedef struct PlantInstance PlantInstance;

/* is_error: 1 for an error message, 0 for a debug message (only sent when logging is on). */
typedef void (*PlantLogFn)(PlantInstance *p, int is_error, const char *message);

void plant_init(PlantInstance *p, PlantLogFn log, int logging_on);
void plant_defaults(PlantInstance *p);
int plant_fail(PlantInstance *p, const char *fmt, ...);
int plant_require(PlantInstance *p, const char *fn, int phases);

int plant_set_start_time(PlantInstance *p, const char *fn, double t0);
int plant_enter_init(PlantInstance *p, const char *fn);
int plant_exit_init(PlantInstance *p, const char *fn);
int plant_terminate(PlantInstance *p, const char *fn);
int plant_reset(PlantInstance *p, const char *fn);

int plant_get_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, double v[]);
int plant_set_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, const double v[]);
int plant_no_variables(PlantInstance *p, const char *fn, const char *type, size_t n);
int plant_unsupported(PlantInstance *p, const char *fn, const char *why);

int plant_do_step(PlantInstance *p, const char *fn, double t, double h);

/* FMU state: the caller allocates sizeof(PlantState) bytes for a saved state. */
int plant_get_state(PlantInstance *p, const char *fn, PlantState *out);
int plant_set_state(PlantInstance *p, const char *fn, const PlantState *in);
size_t plant_serialized_size(void);
void plant_serialize(const PlantState *in, unsigned char *buf);
int plant_deserialize(PlantInstance *p, const char *fn, const unsigned char *buf, size_t size,
                      PlantState *out);

#endif
