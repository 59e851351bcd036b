/* Step counter for multi-rate timing and type tests. Each doStep(t, h) with t < fail_at adds
 * `increment` to n (if `enabled`), adds t to t_sum, stores t in t_last and h in h_last, and copies the
 * held inputs to the outputs: y = scale u, yi = ui, yb = not ub. A step with t >= fail_at returns an
 * error. Parameters increment (Integer), enabled (Boolean), fail_at, scale; inputs u, ui, ub. */
#include "model_vars.h"
#include "skeleton.h"

static void model_init(Data *d) {
    I(n) = 0; R(t_sum) = 0.0; R(t_last) = -1.0; R(h_last) = 0.0;
    R(y) = R(scale) * R(u); I(yi) = I(ui); B(yb) = !B(ub);
}
static void model_outputs(Data *d) { (void)d; }

static int model_step(Data *d, double t, double h) {
    if (t >= R(fail_at)) return 1;
    if (B(enabled)) I(n) += I(increment);
    R(t_sum) += t; R(t_last) = t; R(h_last) = h;
    R(y) = R(scale) * R(u); I(yi) = I(ui); B(yb) = !B(ub);
    return 0;
}
