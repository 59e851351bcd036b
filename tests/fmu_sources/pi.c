/* Discrete PI controller without direct feedthrough: over a step of length h with the measurement
 * y held, e = r - y, I += h e, and the output becomes u = kp e + ki I (visible at the end of the step).
 * Parameters kp, ki, r, u0 (initial output); input y; output u. */
#include "model_vars.h"
#include "skeleton.h"

static void model_init(Data *d) { R(u) = R(u0); R(integral) = 0.0; }
static void model_outputs(Data *d) { (void)d; }

static int model_step(Data *d, double t, double h) {
    (void)t;
    double e = R(r) - R(y);
    R(integral) += h * e;
    R(u) = R(kp) * e + R(ki) * R(integral);
    return 0;
}
