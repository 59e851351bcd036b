/* A plant-sized interface for transfer benchmarks: 76 inputs u_1..u_76, 240 outputs y_1..y_240,
 * y_i = u_((i-1) mod 76 + 1) + t after each step (no feedthrough). */
#include "model_vars.h"
#include "skeleton.h"

static void model_init(Data *d) { for (int i = 0; i < 240; i++) d->r[X_y_1 + i] = 0.0; }
static void model_outputs(Data *d) { (void)d; }
static int model_step(Data *d, double t, double h) {
    for (int i = 0; i < 240; i++) d->r[X_y_1 + i] = d->r[X_u_1 + i % 76] + t + h;
    return 0;
}
