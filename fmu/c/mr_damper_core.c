/* Core of the MR damper FMU (see mr_damper_core.h). Written for masmpc.
 *
 * The model and the integrator are those of structures/mr_damper.py (Spencer et al. 1997, modified
 * Bouc-Wen; classical RK4 at the internal step MR_STEP with the stroke moving as x + v s and the
 * command held over a communication step), with the same arithmetic in the same order, so that the
 * FMU and numpy agree to rounding.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "mr_damper_core.h"

#define CORE_NVR MR_NVR
#define SERIAL_MAGIC 0x31524d44504d534dULL /* "MSMPDMR1" */

enum { P_ALPHA_A, P_ALPHA_B, P_C0_A, P_C0_B, P_C1_A, P_C1_B, P_K0, P_K1, P_X0, P_GAMMA, P_BETA, P_A, P_N,
       P_ETA, P_U_MAX };

static const double PAR_START[MR_NPAR] = MR_PAR_START;

/* ------------------------------------------------------------------ logging and phases */

static const uint64_t SERIAL_HEAD[] = {SERIAL_MAGIC, MR_NPAR}; /* serialized state header */
#define SERIAL_WHAT "an MR damper FMU"

#include "fmu_lifecycle.inc" /* phases, plant_fail, init, lifecycle, variable checks, FMU state, step count */

/* ------------------------------------------------------------------ lifecycle */

void plant_defaults(PlantInstance *p) {
    int i;
    memset(&p->s, 0, sizeof p->s);
    p->s.time = 0.0;
    p->s.y = p->s.z = p->s.uf = 0.0;
    p->s.x = p->s.v = p->s.u = 0.0;
    for (i = 0; i < MR_NPAR; i++) p->s.par[i] = PAR_START[i];
    p->s.phase = PHASE_INSTANTIATED;
}

/* Leaving initialization mode (fmu_lifecycle.inc): the checks of MRDamperParameters.__post_init__
 * (structures/mr_damper.py). */
static int lifecycle_check(PlantInstance *p, const char *fn) {
    const double *q = p->s.par;
    const char *pos[] = {"c0_a", "c1_a", "eta", "A"};
    const int ipos[] = {P_C0_A, P_C1_A, P_ETA, P_A};
    const char *nonneg[] = {"alpha_a", "k0", "k1", "gamma", "u_max"};
    const int inonneg[] = {P_ALPHA_A, P_K0, P_K1, P_GAMMA, P_U_MAX};
    int k;
    for (k = 0; k < 4; k++)
        if (!(q[ipos[k]] > 0.0))
            return plant_fail(p, "%s: parameter '%s' must be positive, got %.17g", fn, pos[k], q[ipos[k]]);
    for (k = 0; k < 5; k++)
        if (!(q[inonneg[k]] >= 0.0))
            return plant_fail(p, "%s: parameter '%s' must be non-negative, got %.17g", fn, nonneg[k],
                              q[inonneg[k]]);
    if (!(q[P_N] >= 1.0)) return plant_fail(p, "%s: parameter 'n' must be >= 1, got %.17g", fn, q[P_N]);
    if (!(q[P_GAMMA] + q[P_BETA] > 0.0))
        return plant_fail(p, "%s: gamma + beta must be positive, got gamma = %.17g, beta = %.17g", fn,
                          q[P_GAMMA], q[P_BETA]);
    if (!(q[P_ALPHA_A] + q[P_ALPHA_B] * q[P_U_MAX] >= 0.0) || !(q[P_C0_A] + q[P_C0_B] * q[P_U_MAX] > 0.0) ||
        !(q[P_C1_A] + q[P_C1_B] * q[P_U_MAX] > 0.0))
        return plant_fail(p, "%s: alpha (>= 0), c0 and c1 (> 0) must keep their sign up to u_max = %.17g V",
                          fn, q[P_U_MAX]);
    return 0;
}

/* ------------------------------------------------------------------ model */

/* Rates of (y, z, uf) at stroke x, stroke velocity xd and clipped command cmd. */
static void rates(const double *q, double y, double z, double uf, double x, double xd, double cmd,
                  double *yd_out, double *zd_out, double *ud_out) {
    const double a = q[P_ALPHA_A] + q[P_ALPHA_B] * uf;
    const double c0 = q[P_C0_A] + q[P_C0_B] * uf;
    const double c1 = q[P_C1_A] + q[P_C1_B] * uf;
    const double yd = (a * z + c0 * xd + q[P_K0] * (x - y)) / (c0 + c1);
    const double vr = xd - yd;
    const double az = fabs(z);
    const double azn1 = pow(az, q[P_N] - 1.0);
    *yd_out = yd;
    *zd_out = -q[P_GAMMA] * fabs(vr) * z * azn1 - q[P_BETA] * vr * (azn1 * az) + q[P_A] * vr;
    *ud_out = -q[P_ETA] * (uf - cmd);
}

static double force(const PlantState *s) {
    const double *q = s->par;
    const double a = q[P_ALPHA_A] + q[P_ALPHA_B] * s->uf;
    const double c0 = q[P_C0_A] + q[P_C0_B] * s->uf;
    const double c1 = q[P_C1_A] + q[P_C1_B] * s->uf;
    const double yd = (a * s->z + c0 * s->v + q[P_K0] * (s->x - s->y)) / (c0 + c1);
    return c1 * yd + q[P_K1] * (s->x - q[P_X0]);
}

/* ------------------------------------------------------------------ variables */

static double read_var(const PlantState *s, unsigned int vr) {
    if (vr == VR_TIME) return s->time;
    if (vr == VR_X) return s->x;
    if (vr == VR_V) return s->v;
    if (vr == VR_U) return s->u;
    if (vr >= VR_PAR0 && vr < VR_PAR0 + MR_NPAR) return s->par[vr - VR_PAR0];
    if (vr == VR_STEP) return MR_STEP;
    if (vr == VR_F) return force(s);
    if (vr == VR_Y) return s->y;
    if (vr == VR_Z) return s->z;
    return s->uf; /* VR_UF */
}

int plant_get_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, double v[]) {
    size_t k;
    if (plant_require(p, fn, PHASE_INIT | PHASE_STEP | PHASE_TERMINATED | PHASE_ERROR)) return 1;
    if (check_refs(p, fn, vr, n)) return 1;
    for (k = 0; k < n; k++) v[k] = read_var(&p->s, vr[k]);
    return 0;
}

static int is_input(unsigned int vr) { return vr == VR_X || vr == VR_V || vr == VR_U; }
static int is_parameter(unsigned int vr) { return vr >= VR_PAR0 && vr < VR_PAR0 + MR_NPAR; }

static int is_constant(unsigned int vr) { (void)vr; return 0; } /* step is refused as a local variable */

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
    if (r == VR_X) p->s.x = v;
    else if (r == VR_V) p->s.v = v;
    else if (r == VR_U) p->s.u = v;
    else p->s.par[r - VR_PAR0] = v;
}

/* ------------------------------------------------------------------ stepping */

int plant_do_step(PlantInstance *p, const char *fn, double t, double h) {
    const double *q = p->s.par;
    const double hs = MR_STEP, h2 = 0.5 * MR_STEP;
    double cmd, y, z, uf;
    const double x = p->s.x, v = p->s.v;
    long n, j;
    if ((n = internal_steps(p, fn, t, h, MR_STEP)) < 0) return 1;
    cmd = p->s.u < 0.0 ? 0.0 : p->s.u;
    if (cmd > q[P_U_MAX]) cmd = q[P_U_MAX];
    y = p->s.y; z = p->s.z; uf = p->s.uf;
    for (j = 0; j < n; j++) {
        const double xj = x + v * ((double)j * hs);
        const double xm = xj + v * h2, xe = xj + v * hs;
        double a1, b1, c1, a2, b2, c2, a3, b3, c3, a4, b4, c4;
        rates(q, y, z, uf, xj, v, cmd, &a1, &b1, &c1);
        rates(q, y + h2 * a1, z + h2 * b1, uf + h2 * c1, xm, v, cmd, &a2, &b2, &c2);
        rates(q, y + h2 * a2, z + h2 * b2, uf + h2 * c2, xm, v, cmd, &a3, &b3, &c3);
        rates(q, y + hs * a3, z + hs * b3, uf + hs * c3, xe, v, cmd, &a4, &b4, &c4);
        y = y + (hs / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        z = z + (hs / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        uf = uf + (hs / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4);
        if (!isfinite(y) || !isfinite(z) || !isfinite(uf))
            return plant_fail(p, "%s: the damper state became non-finite at t = %.17g s (internal step %.17g s "
                              "too large for this motion?)", fn, p->s.time + (double)j * hs, MR_STEP);
    }
    p->s.y = y; p->s.z = z; p->s.uf = uf;
    p->s.time = t + h;
    return 0;
}

