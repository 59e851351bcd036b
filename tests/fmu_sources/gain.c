/* Static gain with direct feedthrough: y = k u at every instant. Parameter k; input u; output y. */
#include "model_vars.h"
#include "skeleton.h"

static void model_init(Data *d) { R(y) = R(k) * R(u); }
static void model_outputs(Data *d) { R(y) = R(k) * R(u); }
static int model_step(Data *d, double t, double h) { (void)t; (void)h; R(y) = R(k) * R(u); return 0; }
