/* Core of the exported structural plant FMU (see plant_core.h). Written for masmpc. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "plant_core.h"
#include "plant_data.h"

#define CORE_NVR PLANT_NVR
#define SERIAL_MAGIC 0x32544e414c50534dULL /* "MSPLANT2": the state holds a_g */

/* ------------------------------------------------------------------ logging and phases */

static const uint64_t SERIAL_HEAD[] = {SERIAL_MAGIC, PLANT_NX, PLANT_NW}; /* serialized state header */
#define SERIAL_WHAT "this plant FMU"

#include "fmu_lifecycle.inc" /* phases, plant_fail, init, lifecycle, variable checks, FMU state, step count */

void plant_debug(PlantInstance *p, const char *fmt, ...) {
    char msg[768];
    va_list ap;
    if (!p->logging_on || !p->log) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    p->log(p, 0, msg);
}

/* ------------------------------------------------------------------ lifecycle */

void plant_defaults(PlantInstance *p) {
    int i;
    memset(&p->s, 0, sizeof p->s);
    for (i = 0; i < PLANT_NX; i++) p->s.x[i] = 0.0;
    for (i = 0; i < PLANT_NW; i++) p->s.w[i] = 0.0;
    p->s.time = 0.0;
    p->s.c_cmd = PLANT_C_CMD0;
    p->s.f_a = 0.0;
    p->s.a_g = 0.0;
    p->s.c_min = PLANT_C_MIN0;
    p->s.c_max = PLANT_C_MAX0;
    p->s.phase = PHASE_INSTANTIATED;
}

static int check_bounds(PlantInstance *p, const char *fn) {
    if (!(p->s.c_min <= p->s.c_max))
        return plant_fail(p, "%s: damping bounds are inverted: c_min = %.17g > c_max = %.17g N.s/m", fn,
                          p->s.c_min, p->s.c_max);
    return 0;
}

/* Leaving initialization mode (fmu_lifecycle.inc): the damping bounds must be ordered. */
static int lifecycle_check(PlantInstance *p, const char *fn) { return check_bounds(p, fn); }

/* ------------------------------------------------------------------ outputs */

static double clip_damping(const PlantState *s) {
    double c = s->c_cmd;
    if (c < s->c_min) c = s->c_min;
    if (c > s->c_max) c = s->c_max;
    return c;
}

static double dot_h(const double *x) {
    double sv = 0.0;
    int k;
    for (k = 0; k < H_NNZ; k++) sv += H_VAL[k] * x[H_IDX[k]];
    return sv;
}

/* Sparse dot product in four contiguous blocks (index order within each block, so neighbours cancel in one running sum), gathered from x. */
static double sparse_dot4(const double *val, const int *idx, int n, const double *x) {
    const int q = n / 4;
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int t;
    for (t = 0; t < q; t++) {
        s0 += val[t] * x[idx[t]];
        s1 += val[q + t] * x[idx[q + t]];
        s2 += val[2 * q + t] * x[idx[2 * q + t]];
        s3 += val[3 * q + t] * x[idx[3 * q + t]];
    }
    for (t = 4 * q; t < n; t++) s3 += val[t] * x[idx[t]];
    return (s0 + s1) + (s2 + s3);
}

/* Linear output i: Cl[i] x + Dl[i] w + dl[i] (f_a - c sv) + dg[i] a_g. */
static double linear_output(const PlantState *s, int i, double c, double sv) {
    const int a = CL_PTR[i], b = DL_PTR[i];
    const double y = sparse_dot4(CL_VAL + a, CL_IDX + a, CL_PTR[i + 1] - a, s->x);
    const double yw = sparse_dot4(DL_VAL + b, DL_IDX + b, DL_PTR[i + 1] - b, s->w);
    return y + yw + DL_FORCE[i] * (s->f_a - c * sv) + DL_AG[i] * s->a_g;
}

static double extra_output(const PlantState *s, int i, double c, double sv) {
    switch (i) {
    case 0: return c;                /* damping, N s/m */
    case 1: return c * sv;           /* damper_force, N */
    case 2: return c * sv * sv;      /* damper_power, W */
    default: return s->f_a * sv;     /* actuator_power, W */
    }
}

static double read_var(const PlantState *s, unsigned int vr, double c, double sv) {
    if (vr == VR_TIME) return s->time;
    if (vr >= VR_F0 && vr < VR_F0 + PLANT_NW) return s->w[vr - VR_F0];
    if (vr == VR_C_CMD) return s->c_cmd;
    if (vr == VR_F_A) return s->f_a;
    if (vr == VR_A_G) return s->a_g;
    if (vr == VR_C_MIN) return s->c_min;
    if (vr == VR_C_MAX) return s->c_max;
    if (vr == VR_STEP) return PLANT_STEP;
    if (vr >= VR_Y0 && vr < VR_Y0 + PLANT_NLIN) return linear_output(s, (int)(vr - VR_Y0), c, sv);
    if (vr >= VR_E0 && vr < VR_E0 + PLANT_NEXTRA) return extra_output(s, (int)(vr - VR_E0), c, sv);
    return s->x[vr - VR_X0];
}

int plant_get_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, double v[]) {
    size_t k;
    double c, sv;
    if (plant_require(p, fn, PHASE_INIT | PHASE_STEP | PHASE_TERMINATED | PHASE_ERROR)) return 1;
    if (check_refs(p, fn, vr, n)) return 1;
    c = clip_damping(&p->s);
    sv = dot_h(p->s.x);
    for (k = 0; k < n; k++) v[k] = read_var(&p->s, vr[k], c, sv);
    return 0;
}

/* ------------------------------------------------------------------ inputs and parameters */

static int is_input(unsigned int vr) {
    return (vr >= VR_F0 && vr < VR_F0 + PLANT_NW) || vr == VR_C_CMD || vr == VR_F_A || vr == VR_A_G;
}

static int is_parameter(unsigned int vr) { return vr == VR_C_MIN || vr == VR_C_MAX; }

static int is_constant(unsigned int vr) { return vr == VR_STEP; }

/* Why parameter vr (c_min or c_max) cannot take the finite value v now, or NULL. */
static const char *check_parameter(const PlantInstance *p, unsigned int vr, double v, char *buf, size_t len) {
    double den;
    if (p->s.phase & (PHASE_TERMINATED | PHASE_ERROR)) {
        snprintf(buf, len, "parameter '%s' cannot be set in phase '%s'", VAR_NAMES[vr], phase_name(p->s.phase));
        return buf;
    }
    if (v < 0.0) {
        snprintf(buf, len, "'%s' must be non-negative, got %.17g N.s/m", VAR_NAMES[vr], v);
        return buf;
    }
    den = 1.0 + (v - PLANT_C_NOMINAL) * PLANT_HG1;
    if (!(den > 0.0)) {
        snprintf(buf, len,
                 "'%s' = %.17g N.s/m is outside what the internal step %.17g s can carry around "
                 "c_nominal = %.17g N.s/m (1 + (c - c_nominal) h'g1 = %.3g <= 0); export with a "
                 "smaller step", VAR_NAMES[vr], v, PLANT_STEP, PLANT_C_NOMINAL, den);
        return buf;
    }
    return NULL;
}

static void store_var(PlantInstance *p, unsigned int r, double v) {
    if (r >= VR_F0 && r < VR_F0 + PLANT_NW) p->s.w[r - VR_F0] = v;
    else if (r == VR_C_CMD) p->s.c_cmd = v;
    else if (r == VR_F_A) p->s.f_a = v;
    else if (r == VR_A_G) p->s.a_g = v;
    else if (r == VR_C_MIN) p->s.c_min = v;
    else if (r == VR_C_MAX) p->s.c_max = v;
}

/* ------------------------------------------------------------------ stepping */

/* y = A v for a column-major nr x nc matrix A, four columns at a time (axpy):
 * y[i] += (a0 v0 + a1 v1) + (a2 v2 + a3 v3). Every y[i] is summed in index order in small groups,
 * which keeps the partial sums small (the rows of the plant's matrices cancel mostly between
 * neighbouring entries, i.e. adjacent floors), and the inner loop vectorises across rows without
 * reassociation (docs/decisions.md, fmu: why not the usual SIMD dot product). */
static void gemv_cols(const double *A, const double *v, int nr, int nc, double *y) {
    int i, j;
    for (i = 0; i < nr; i++) y[i] = 0.0;
    for (j = 0; j + 4 <= nc; j += 4) {
        const double v0 = v[j], v1 = v[j + 1], v2 = v[j + 2], v3 = v[j + 3];
        const double *c0 = A + (size_t)j * nr, *c1 = c0 + nr, *c2 = c1 + nr, *c3 = c2 + nr;
        for (i = 0; i < nr; i++) y[i] += (c0[i] * v0 + c1[i] * v1) + (c2[i] * v2 + c3[i] * v3);
    }
    for (; j < nc; j++) {
        const double vj = v[j];
        const double *col = A + (size_t)j * nr;
        for (i = 0; i < nr; i++) y[i] += col[i] * vj;
    }
}

/* y = Phi x + u - gd dcsv, with dcsv = dc h'x, in increment form x + ((Phi - I) x + u): the
 * rounding of the sum then scales with the change of the state over a step, not with the state. */
static void phi_times(const double *x, const double *u, double dcsv, double *y) {
    int i;
    gemv_cols(PHI_M, x, PLANT_NX, PLANT_NX, y);
    for (i = 0; i < PLANT_NX; i++) y[i] = x[i] + (y[i] + u[i]);
    if (dcsv != 0.0)
        for (i = 0; i < PLANT_NX; i++) y[i] -= dcsv * GD[i];
}

/* u = Gamma_w w + g0 f_a + Gamma_g a_g: the part of a step that the held inputs give. */
static void input_part(const PlantState *s, double *u) {
    int i;
    gemv_cols(GAMMA, s->w, PLANT_NX, PLANT_NW, u);
    if (s->f_a != 0.0)
        for (i = 0; i < PLANT_NX; i++) u[i] += s->f_a * G0[i];
    if (s->a_g != 0.0)
        for (i = 0; i < PLANT_NX; i++) u[i] += s->a_g * GG[i];
}

int plant_do_step(PlantInstance *p, const char *fn, double t, double h) {
    double c, dc, den;
    long n, k;
    int i;
    if ((n = internal_steps(p, fn, t, h, PLANT_STEP)) < 0) return 1;
    if (check_bounds(p, fn)) return 1;
    c = clip_damping(&p->s);
    dc = c - PLANT_C_NOMINAL;
    den = 1.0 + dc * PLANT_HG1;
    if (!(den > 0.0))
        return plant_fail(p, "%s: damping %.17g N.s/m cannot be carried by the step (1 + dc h'g1 = %.3g)",
                          fn, c, den);
    input_part(&p->s, p->u);
    for (k = 0; k < n; k++) {
        double *x = p->s.x, *y = p->y, sy;
        phi_times(x, p->u, dc == 0.0 ? 0.0 : dc * dot_h(x), y);
        if (dc != 0.0) {
            sy = dc * dot_h(y) / den;
            for (i = 0; i < PLANT_NX; i++) y[i] -= sy * G1[i];
        }
        for (i = 0; i < PLANT_NX; i++) {
            if (!isfinite(y[i]))
                return plant_fail(p, "%s: the state became non-finite at t = %.17g s", fn,
                                  p->s.time + (double)k * PLANT_STEP);
            x[i] = y[i];
        }
    }
    p->s.time = t + h;
    return 0;
}

