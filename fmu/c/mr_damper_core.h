/* Core of the MR damper FMU (the core interface of fmu_core.h). Written for masmpc (fmu/devices.py).
 *
 * The plant's FMI wrappers plant_fmi2.c / plant_fmi3.c and the generated stubs serve this device: its
 * generated "fmu_model.h" includes this header. The generated "mr_damper_sizes.h" supplies the value
 * references, the internal step and the start values of the parameters.
 */
#ifndef MASMPC_MR_DAMPER_CORE_H
#define MASMPC_MR_DAMPER_CORE_H

#include "fmu_core.h"
#include "mr_damper_sizes.h"

struct PlantState {
    double time;              /* s */
    double y, z, uf;          /* internal displacement (m), evolutionary variable (m), filtered command (V) */
    double x, v, u;           /* inputs: stroke (m), stroke velocity (m/s), command (V) */
    double par[MR_NPAR];      /* parameters in value-reference order (alpha_a .. u_max) */
    int phase;
};

struct PlantInstance {
    PlantState s;
    int logging_on;
    PlantLogFn log;
};

#endif
