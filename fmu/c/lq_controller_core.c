/* Core of the clipped-LQ controller FMU (see lq_controller_core.h). Written for masmpc.
 *
 * The law and its sampling are those of scenarios.controllers.predictive.PredictorDamping with the lq kind's
 * law (and DampingController's switch-on), with the same arithmetic in the same order, and K z summed exactly
 * (the sum of the rounded products correctly rounded, as Python's math.fsum, which the lq law uses), so that
 * the FMU and the Python component agree bit for bit:
 *
 *   - samples at the instants t0 + k LQ_PERIOD of the grid (within 1e-6 of a period; t0 the start time); a
 *     sample is the mean of the inputs at the communication points of the interval ending at it (included);
 *   - the companion state z = [y_k, y_{k-1}, .., y_{k-p+1}, u_{k-1}, .., u_{k-p+1}] (p = LQ_ORDER);
 *   - from the p-th sample on, c = clip(c_nominal + (K z) / sv, c_min, c_max) with sv = W' y_k the stroke
 *     velocity of the sample (c_nominal when |sv| < 1e-9), before that c_nominal; the known input applied
 *     u_k = -(c - c_nominal) sv enters the history;
 *   - before t_on (within 1e-9 s) the output is c_before and the history records clip(c_before);
 *   - between samples the output holds the last sample's damping.
 * The output at the current instant is a function of the state and the inputs set now (direct feedthrough;
 * getReal may be called any number of times). The instant's inputs are those c_cmd was last computed from
 * (the Python component samples when its output is computed; a Gauss-Seidel master sets the next instant's
 * inputs before this FMU's doStep), or the inputs at doStep when c_cmd was not read; doStep commits the
 * instant: a sample on the grid, the inputs into the interval's sum off it.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "lq_controller_core.h"

#define CORE_NVR LQ_NVR
#define SERIAL_MAGIC 0x31514c44504d534dULL /* "MSMPDLQ1" */

enum { P_C_NOMINAL, P_C_MIN, P_C_MAX, P_T_ON, P_C_BEFORE };

static const double PAR_START[LQ_NPAR] = LQ_PAR_START;
static const double K_GAIN[LQ_NZ] = LQ_K;
static const double W_SV[LQ_NY] = LQ_W;

static const uint64_t SERIAL_HEAD[] = {SERIAL_MAGIC, LQ_NY, LQ_ORDER};
#define SERIAL_WHAT "a clipped-LQ controller FMU of this design"

#include "fmu_lifecycle.inc" /* phases, plant_fail, init, lifecycle, variable checks, FMU state, step count */

/* ------------------------------------------------------------------ lifecycle */

void plant_defaults(PlantInstance *p) {
    int i;
    memset(&p->s, 0, sizeof p->s);
    for (i = 0; i < LQ_NPAR; i++) p->s.par[i] = PAR_START[i];
    p->s.held = p->s.par[P_C_NOMINAL];
    p->s.phase = PHASE_INSTANTIATED;
}

/* Leaving initialization mode: the damping values' checks; the start time becomes the grid's origin. */
static int lifecycle_check(PlantInstance *p, const char *fn) {
    const double *q = p->s.par;
    if (!(q[P_C_MIN] >= 0.0))
        return plant_fail(p, "%s: parameter 'c_min' must be >= 0 N.s/m, got %.17g", fn, q[P_C_MIN]);
    if (!(q[P_C_MAX] >= q[P_C_MIN]))
        return plant_fail(p, "%s: parameter 'c_max' must be >= c_min = %.17g N.s/m, got %.17g", fn, q[P_C_MIN],
                          q[P_C_MAX]);
    if (!(q[P_C_NOMINAL] >= q[P_C_MIN] && q[P_C_NOMINAL] <= q[P_C_MAX]))
        return plant_fail(p, "%s: parameter 'c_nominal' must be in [c_min, c_max] = [%.17g, %.17g] N.s/m, got "
                          "%.17g", fn, q[P_C_MIN], q[P_C_MAX], q[P_C_NOMINAL]);
    if (!(q[P_C_BEFORE] >= 0.0))
        return plant_fail(p, "%s: parameter 'c_before' must be >= 0 N.s/m, got %.17g", fn, q[P_C_BEFORE]);
    p->s.t0 = p->s.time;
    p->s.held = q[P_C_NOMINAL];
    return 0;
}

/* ------------------------------------------------------------------ the law */

/* The sum of the finite doubles x[0..n-1] correctly rounded (round to nearest, ties to even): the exact sum
 * kept as non-overlapping partials (Shewchuk's adaptive-precision addition, Discrete Comput. Geom. 18 (1997)
 * 305), added from the largest with the half-way case corrected at the end. Whatever the order of x, the
 * same double. */
#define EXACT_PARTIALS 128 /* doubles' exponents span 2098 bits: at most ~40 non-overlapping partials */
static double exact_sum(const double *x, long n) {
    double p[EXACT_PARTIALS];
    int np = 0, i, j;
    long k;
    double hi = 0.0, lo = 0.0;
    for (k = 0; k < n; k++) {
        double v = x[k];
        for (i = 0, j = 0; j < np; j++) {
            double w = p[j], a, b, s;
            if (fabs(v) < fabs(w)) { a = w; b = v; } else { a = v; b = w; }
            s = a + b;
            b = b - (s - a); /* the rounding error of a + b, exactly */
            if (b != 0.0) p[i++] = b;
            v = s;
        }
        if (i < EXACT_PARTIALS) p[i++] = v;
        np = i;
    }
    if (np == 0) return 0.0;
    hi = p[--np];
    while (np > 0) {  /* from the top: stop at the first inexact addition */
        double v = hi, w = p[--np];
        hi = v + w;
        lo = w - (hi - v);
        if (lo != 0.0) break;
    }
    if (np > 0 && ((lo < 0.0 && p[np - 1] < 0.0) || (lo > 0.0 && p[np - 1] > 0.0))) {
        double w = lo * 2.0, v = hi + w;  /* a half-way case broken by the partials below: round away */
        if (w == v - hi) hi = v;
    }
    return hi;
}

static int on_grid(const PlantState *s, double t) {
    const double k = (t - s->t0) / LQ_PERIOD;
    return fabs(k - nearbyint(k)) < 1e-6;
}

static int is_on(const PlantState *s, double t) { return t >= s->par[P_T_ON] - 1e-9; }

/* The sample of the current instant (the interval's mean with the inputs set now) and its damping (clipped)
 * and stroke velocity. */
static void sample(const PlantState *s, const double y[LQ_NY], int on, double yb[LQ_NY], double *c_out,
                   double *sv_out) {
    const double *q = s->par;
    const double m = (double)(s->n_sum + 1);
    double sv = 0.0, c;
    int i, j;
    for (i = 0; i < LQ_NY; i++) yb[i] = (s->n_sum > 0 ? s->sum[i] + y[i] : y[i]) / m;
    for (i = 0; i < LQ_NY; i++) sv += W_SV[i] * yb[i];
    if (!on) {
        c = q[P_C_BEFORE];
    } else if (s->n_samples < LQ_ORDER - 1) {
        c = q[P_C_NOMINAL];  /* not yet a full history */
    } else {
        double prod[LQ_NZ], u_star;
        long k = s->n_samples;  /* this sample's index */
        for (i = 0; i < LQ_NY; i++) prod[i] = K_GAIN[i] * yb[i];
        for (j = 1; j < LQ_ORDER; j++) {
            const double *yj = s->Y[(k - j) % LQ_ORDER];
            for (i = 0; i < LQ_NY; i++) prod[j * LQ_NY + i] = K_GAIN[j * LQ_NY + i] * yj[i];
        }
        for (j = 1; j < LQ_ORDER; j++)
            prod[LQ_ORDER * LQ_NY + (j - 1)] = K_GAIN[LQ_ORDER * LQ_NY + (j - 1)] * s->U[(k - j) % LQ_ORDER];
        u_star = -exact_sum(prod, LQ_NZ);
        c = fabs(sv) < 1e-9 ? q[P_C_NOMINAL] : q[P_C_NOMINAL] - u_star / sv;
    }
    c = fmin(fmax(c, q[P_C_MIN]), q[P_C_MAX]);
    *c_out = c;
    *sv_out = sv;
}

static double command(const PlantState *s) {
    const double t = s->time;
    const int on = is_on(s, t);
    double yb[LQ_NY], c, sv;
    if (!on) return s->par[P_C_BEFORE];
    if (!on_grid(s, t)) return s->held;
    sample(s, s->y, on, yb, &c, &sv);
    return c;
}

/* ------------------------------------------------------------------ variables */

static double read_var(const PlantState *s, unsigned int vr) {
    if (vr == VR_TIME) return s->time;
    if (vr >= VR_Y0 && vr < VR_Y0 + LQ_NY) return s->y[vr - VR_Y0];
    if (vr >= VR_PAR0 && vr < VR_PAR0 + LQ_NPAR) return s->par[vr - VR_PAR0];
    if (vr == VR_PERIOD) return LQ_PERIOD;
    return command(s); /* VR_C_CMD */
}

int plant_get_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, double v[]) {
    size_t k;
    if (plant_require(p, fn, PHASE_INIT | PHASE_STEP | PHASE_TERMINATED | PHASE_ERROR)) return 1;
    if (check_refs(p, fn, vr, n)) return 1;
    for (k = 0; k < n; k++) {
        v[k] = read_var(&p->s, vr[k]);
        if (vr[k] == VR_C_CMD && (p->s.phase & (PHASE_INIT | PHASE_STEP))) {  /* the instant's sample: these inputs */
            memcpy(p->s.seen, p->s.y, sizeof p->s.seen);
            p->s.has_seen = 1;
        }
    }
    return 0;
}

static int is_input(unsigned int vr) { return vr >= VR_Y0 && vr < VR_Y0 + LQ_NY; }
static int is_parameter(unsigned int vr) { return vr >= VR_PAR0 && vr < VR_PAR0 + LQ_NPAR; }
static int is_constant(unsigned int vr) { (void)vr; return 0; } /* period is refused as a local variable */

/* Why parameter vr cannot take the finite value v now, or NULL: parameters are fixed. */
static const char *check_parameter(const PlantInstance *p, unsigned int vr, double v, char *buf, size_t len) {
    (void)v;
    if (!(p->s.phase & (PHASE_INSTANTIATED | PHASE_INIT))) {
        snprintf(buf, len, "parameter '%s' is fixed: it can be set only before initialisation ends "
                 "(phase is '%s')", VAR_NAMES[vr], phase_name(p->s.phase));
        return buf;
    }
    return NULL;
}

static void store_var(PlantInstance *p, unsigned int r, double v) {
    if (is_input(r)) p->s.y[r - VR_Y0] = v;
    else p->s.par[r - VR_PAR0] = v;
}

/* ------------------------------------------------------------------ stepping */

int plant_do_step(PlantInstance *p, const char *fn, double t, double h) {
    PlantState *s = &p->s;
    const double *y;
    int i;
    if (plant_require(p, fn, PHASE_STEP)) return 1;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0))
        return plant_fail(p, "%s: communication point %g s and step %g s must be finite, the step positive", fn,
                          t, h);
    if (fabs(t - s->time) > STEP_RTOL * fmax(fabs(t), LQ_PERIOD))
        return plant_fail(p, "%s: currentCommunicationPoint = %.17g s differs from the FMU time %.17g s", fn, t,
                          s->time);
    y = s->has_seen ? s->seen : s->y;
    if (on_grid(s, s->time)) {  /* the sample of this instant is final: into the history */
        double yb[LQ_NY], c, sv;
        const long k = s->n_samples;
        sample(s, y, is_on(s, s->time), yb, &c, &sv);
        for (i = 0; i < LQ_NY; i++) s->Y[k % LQ_ORDER][i] = yb[i];
        s->U[k % LQ_ORDER] = -(c - s->par[P_C_NOMINAL]) * sv;
        s->n_samples = k + 1;
        s->held = c;
        s->n_sum = 0;
    } else {  /* an instant inside the interval: into its mean */
        for (i = 0; i < LQ_NY; i++) s->sum[i] = s->n_sum > 0 ? s->sum[i] + y[i] : y[i];
        s->n_sum += 1;
    }
    s->has_seen = 0;
    s->time = t + h;
    return 0;
}
