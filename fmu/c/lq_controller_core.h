/* Core of the clipped-LQ controller FMU (the core interface of fmu_core.h). Written for masmpc
 * (fmu/lq_controller.py).
 *
 * The plant's FMI wrappers plant_fmi2.c / plant_fmi3.c and the generated stubs serve this controller: its
 * generated "fmu_model.h" includes this header. The generated "lq_controller_sizes.h" supplies the sizes
 * (LQ_NY outputs sampled, LQ_ORDER samples of memory), the value references, the gain LQ_K, the stroke-velocity
 * weights LQ_W, the sample interval LQ_PERIOD and the parameters' start values.
 */
#ifndef MASMPC_LQ_CONTROLLER_CORE_H
#define MASMPC_LQ_CONTROLLER_CORE_H

#include "fmu_core.h"
#include "lq_controller_sizes.h"

struct PlantState {
    double time;                 /* s */
    double t0;                   /* s: the start of the run, origin of the sample grid */
    double y[LQ_NY];             /* inputs: the sensor signals as last set */
    double seen[LQ_NY];          /* the inputs c_cmd was last computed from at this instant */
    int has_seen;                /* whether c_cmd was computed at this instant */
    double par[LQ_NPAR];         /* c_nominal, c_min, c_max (N s/m), t_on (s), c_before (N s/m) */
    double sum[LQ_NY];           /* sum of the inputs at the instants since the last sample (off the grid) */
    long n_sum;                  /* how many */
    double Y[LQ_ORDER][LQ_NY];   /* the last LQ_ORDER samples, Y[(head - 1) mod LQ_ORDER] the newest */
    double U[LQ_ORDER];          /* the known inputs applied with them (N), same ring */
    long n_samples;              /* samples taken (the history is full from LQ_ORDER on) */
    double held;                 /* the last sample's damping, N s/m (held between samples) */
    int phase;
};

struct PlantInstance {
    PlantState s;
    int logging_on;
    PlantLogFn log;
};

#endif
