/* Mass-spring-damper m x'' + c x' + k x = F, advanced with the exact zero-order-hold map
 * [x; v](t + h) = Ad(h) [x; v](t) + Bd(h) F (F held over the step), underdamped or undamped.
 * Parameters m, k, c, x0, v0; input F (N); outputs x (m), v (m/s), no direct feedthrough. */
#include <math.h>
#include "model_vars.h"
#include "skeleton.h"

static void model_init(Data *d) { R(x) = R(x0); R(v) = R(v0); }
static void model_outputs(Data *d) { (void)d; }

static int model_step(Data *d, double t, double h) {
    (void)t;
    double wn2 = R(k) / R(m);
    double sigma = R(c) / (2.0 * R(m));
    double wd = sqrt(wn2 - sigma * sigma);
    double e = exp(-sigma * h), co = cos(wd * h), si = sin(wd * h);
    double a11 = e * (co + sigma / wd * si), a12 = e * si / wd;
    double a21 = -e * wn2 / wd * si, a22 = e * (co - sigma / wd * si);
    double b2 = a12 / R(m);
    double b1 = (-2.0 * sigma * a12 - (a22 - 1.0)) / (R(m) * wn2);
    double x = R(x), v = R(v);
    R(x) = a11 * x + a12 * v + b1 * R(F);
    R(v) = a21 * x + a22 * v + b2 * R(F);
    return 0;
}
