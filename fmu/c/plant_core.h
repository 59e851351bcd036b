/* Core of the exported structural plant FMU (the core interface of fmu_core.h). Written for masmpc (fmu/export.py).
 *
 * The generated "plant_sizes.h" supplies the sizes, value references and scalar constants, the generated
 * "plant_data.h" (included by plant_core.c only) the constant matrices. This core holds the phases, the
 * variable access, the stepper (the scheme of structures/stepper.py) and the FMU-state (de)serialisation;
 * the wrappers plant_fmi2.c / plant_fmi3.c only translate the FMI calling conventions. No mutable global
 * data: several instances can live in one process.
 */
#ifndef MASMPC_PLANT_CORE_H
#define MASMPC_PLANT_CORE_H

#include "fmu_core.h"
#include "plant_sizes.h"

struct PlantState {
    double time;              /* s */
    double x[PLANT_NX];       /* [q, qdot] */
    double w[PLANT_NW];       /* floor forces, N */
    double c_cmd;             /* damping command, N s/m (unclipped) */
    double f_a;               /* active force, N */
    double a_g;               /* ground acceleration, m/s2 */
    double c_min, c_max;      /* damping bounds, N s/m */
    int phase;
};

struct PlantInstance {
    PlantState s;
    int logging_on;
    PlantLogFn log;
    double u[PLANT_NX];       /* scratch: input part of one step */
    double y[PLANT_NX];       /* scratch: next state */
};

void plant_debug(PlantInstance *p, const char *fmt, ...);

#endif
