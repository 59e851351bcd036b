/* Core of the exported structural plant FMU, shared by the FMI 2.0 and FMI 3.0 wrappers.
 *
 * Written for masmpc (fmu/export.py). The generated "plant_sizes.h" supplies the sizes, value
 * references and scalar constants, the generated "plant_data.h" (included by plant_core.c only)
 * the constant matrices. This core holds the phases, the variable access, the stepper (the scheme
 * of structures/stepper.py) and the FMU-state (de)serialisation; the wrappers plant_fmi2.c /
 * plant_fmi3.c only translate the FMI calling conventions. No mutable global data: several
 * instances can live in one process.
 *
 * Every function returning int returns 0 on success; on failure it has logged the reason through
 * the instance's logger and put the instance in the PHASE_ERROR phase.
 */
#ifndef MASMPC_PLANT_CORE_H
#define MASMPC_PLANT_CORE_H

#include <stddef.h>
#include "plant_sizes.h"

enum {
    PHASE_INSTANTIATED = 1,
    PHASE_INIT = 2,
    PHASE_STEP = 4,
    PHASE_TERMINATED = 8,
    PHASE_ERROR = 16
};

/* Everything an FMU state saves: a plain struct, copied by value. */
typedef struct {
    double time;              /* s */
    double x[PLANT_NX];       /* [q, qdot] */
    double w[PLANT_NW];       /* floor forces, N */
    double c_cmd;             /* damping command, N s/m (unclipped) */
    double f_a;               /* active force, N */
    double a_g;               /* ground acceleration, m/s2 */
    double c_min, c_max;      /* damping bounds, N s/m */
    int phase;
} PlantState;

typedef struct PlantInstance PlantInstance;

/* is_error: 1 for an error message, 0 for a debug message (only sent when logging is on). */
typedef void (*PlantLogFn)(PlantInstance *p, int is_error, const char *message);

struct PlantInstance {
    PlantState s;
    int logging_on;
    PlantLogFn log;
    double u[PLANT_NX];       /* scratch: input part of one step */
    double y[PLANT_NX];       /* scratch: next state */
};

void plant_init(PlantInstance *p, PlantLogFn log, int logging_on);
void plant_defaults(PlantInstance *p);
int plant_fail(PlantInstance *p, const char *fmt, ...);
void plant_debug(PlantInstance *p, const char *fmt, ...);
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
