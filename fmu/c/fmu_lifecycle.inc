/* The FMU lifecycle, the variable checks and the FMU state shared by the model cores (plant_core.c,
 * mr_damper_core.c) of the core interface fmu_core.h. Written for masmpc.
 *
 * A textual include: the including core has included its header (PlantState, PlantInstance, the PHASE_*
 * bits) and defined
 *     CORE_NVR                              (the number of variables; value references 0 .. CORE_NVR - 1)
 *     static const char *const VAR_NAMES[]  (the variable names, by value reference)
 *     static const uint64_t SERIAL_HEAD[];  (the serialized state's header: a magic number, then sizes)
 *     #define SERIAL_WHAT "..."             (what a foreign state is said not to be from)
 * and defines, after the include, plant_defaults() and the static functions declared below: its checks on
 * leaving initialization mode (lifecycle_check, may call plant_fail()), which variables are inputs,
 * parameters and constants, the checks of a parameter value (check_parameter: why it cannot be set now,
 * or NULL) and the store of a checked value (store_var).
 * The serialized FMU state is SERIAL_HEAD followed by the PlantState bytes. */

static int lifecycle_check(PlantInstance *p, const char *fn);
static int is_input(unsigned int vr);
static int is_parameter(unsigned int vr);
static int is_constant(unsigned int vr);
static const char *check_parameter(const PlantInstance *p, unsigned int vr, double v, char *buf, size_t len);
static void store_var(PlantInstance *p, unsigned int vr, double v);

static const char *phase_name(int phase) {
    switch (phase) {
    case PHASE_INSTANTIATED: return "instantiated";
    case PHASE_INIT: return "initialization mode";
    case PHASE_STEP: return "step mode";
    case PHASE_TERMINATED: return "terminated";
    case PHASE_ERROR: return "error";
    default: return "unknown";
    }
}

int plant_fail(PlantInstance *p, const char *fmt, ...) {
    char msg[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    p->s.phase = PHASE_ERROR;
    if (p->log) p->log(p, 1, msg);
    return 1;
}

int plant_require(PlantInstance *p, const char *fn, int phases) {
    char allowed[160] = "";
    int k;
    if (p->s.phase & phases) return 0;
    for (k = PHASE_INSTANTIATED; k <= PHASE_ERROR; k <<= 1) {
        if (!(phases & k)) continue;
        if (allowed[0]) strncat(allowed, ", ", sizeof allowed - strlen(allowed) - 1);
        strncat(allowed, phase_name(k), sizeof allowed - strlen(allowed) - 1);
    }
    return plant_fail(p, "%s called in phase '%s'; allowed only in: %s", fn, phase_name(p->s.phase),
                      allowed);
}

void plant_init(PlantInstance *p, PlantLogFn log, int logging_on) {
    memset(p, 0, sizeof *p);
    p->log = log;
    p->logging_on = logging_on;
    plant_defaults(p);
}

int plant_set_start_time(PlantInstance *p, const char *fn, double t0) {
    if (plant_require(p, fn, PHASE_INSTANTIATED)) return 1;
    if (!isfinite(t0)) return plant_fail(p, "%s: start time must be finite, got %g", fn, t0);
    p->s.time = t0;
    return 0;
}

int plant_enter_init(PlantInstance *p, const char *fn) {
    if (plant_require(p, fn, PHASE_INSTANTIATED)) return 1;
    p->s.phase = PHASE_INIT;
    return 0;
}

int plant_exit_init(PlantInstance *p, const char *fn) {
    if (plant_require(p, fn, PHASE_INIT)) return 1;
    if (lifecycle_check(p, fn)) return 1;
    p->s.phase = PHASE_STEP;
    return 0;
}

int plant_terminate(PlantInstance *p, const char *fn) {
    if (plant_require(p, fn, PHASE_STEP | PHASE_INIT)) return 1;
    p->s.phase = PHASE_TERMINATED;
    return 0;
}

int plant_reset(PlantInstance *p, const char *fn) {
    (void)fn;
    plant_defaults(p);
    return 0;
}

/* ------------------------------------------------------------------ FMU state */

int plant_get_state(PlantInstance *p, const char *fn, PlantState *out) {
    if (plant_require(p, fn, PHASE_INSTANTIATED | PHASE_INIT | PHASE_STEP | PHASE_TERMINATED)) return 1;
    *out = p->s;
    return 0;
}

int plant_set_state(PlantInstance *p, const char *fn, const PlantState *in) {
    (void)fn;
    p->s = *in;
    return 0;
}

size_t plant_serialized_size(void) { return sizeof SERIAL_HEAD + sizeof(PlantState); }

void plant_serialize(const PlantState *in, unsigned char *buf) {
    memcpy(buf, SERIAL_HEAD, sizeof SERIAL_HEAD);
    memcpy(buf + sizeof SERIAL_HEAD, in, sizeof *in);
}

int plant_deserialize(PlantInstance *p, const char *fn, const unsigned char *buf, size_t size,
                      PlantState *out) {
    PlantState s;
    if (size != plant_serialized_size())
        return plant_fail(p, "%s: serialized state has %lu bytes, expected %lu", fn, (unsigned long)size,
                          (unsigned long)plant_serialized_size());
    if (memcmp(buf, SERIAL_HEAD, sizeof SERIAL_HEAD) != 0)
        return plant_fail(p, "%s: serialized state is not from %s (header mismatch)", fn, SERIAL_WHAT);
    memcpy(&s, buf + sizeof SERIAL_HEAD, sizeof s);
    if (!(s.phase == PHASE_INSTANTIATED || s.phase == PHASE_INIT || s.phase == PHASE_STEP ||
          s.phase == PHASE_TERMINATED))
        return plant_fail(p, "%s: serialized state holds an invalid phase %d", fn, s.phase);
    *out = s;
    return 0;
}

/* ------------------------------------------------------------------ variables */

/* 0 if every value reference is one of this FMU's, else the failure (logged). */
static int check_refs(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n) {
    size_t k;
    for (k = 0; k < n; k++)
        if (vr[k] >= CORE_NVR)
            return plant_fail(p, "%s: unknown value reference %u (this FMU has %d variables)", fn, vr[k],
                              CORE_NVR);
    return 0;
}

/* Why vr cannot take value v now, or NULL. */
static const char *check_set(const PlantInstance *p, unsigned int vr, double v, char *buf, size_t len) {
    if (vr >= CORE_NVR) {
        snprintf(buf, len, "unknown value reference %u (this FMU has %d variables)", vr, CORE_NVR);
        return buf;
    }
    if (is_constant(vr)) {
        snprintf(buf, len, "'%s' is a constant and cannot be set", VAR_NAMES[vr]);
        return buf;
    }
    if (!is_input(vr) && !is_parameter(vr)) {
        snprintf(buf, len, "'%s' (value reference %u) is not an input or a parameter and cannot be set",
                 VAR_NAMES[vr], vr);
        return buf;
    }
    if (!isfinite(v)) {
        snprintf(buf, len, "'%s' must be finite, got %g", VAR_NAMES[vr], v);
        return buf;
    }
    return is_parameter(vr) ? check_parameter(p, vr, v, buf, len) : NULL;
}

int plant_set_real(PlantInstance *p, const char *fn, const unsigned int vr[], size_t n, const double v[]) {
    char buf[512];
    const char *why;
    size_t k;
    if (plant_require(p, fn, PHASE_INSTANTIATED | PHASE_INIT | PHASE_STEP)) return 1;
    for (k = 0; k < n; k++) {   /* all or nothing: check every value before storing any */
        why = check_set(p, vr[k], v[k], buf, sizeof buf);
        if (why) return plant_fail(p, "%s rejected (no value stored): %s", fn, why);
    }
    for (k = 0; k < n; k++) store_var(p, vr[k], v[k]);
    return 0;
}

int plant_no_variables(PlantInstance *p, const char *fn, const char *type, size_t n) {
    if (n == 0) return 0;
    return plant_fail(p, "%s: this FMU has no %s variables (all its variables are Real / Float64)", fn,
                      type);
}

int plant_unsupported(PlantInstance *p, const char *fn, const char *why) {
    return plant_fail(p, "%s is not supported by this FMU: %s", fn, why);
}

/* ------------------------------------------------------------------ stepping */

#define STEP_RTOL 1e-9        /* communication step / internal step: integer to this tolerance */

/* The number of internal steps of `step` s in the communication step h from t, or -1 (the failure
 * logged): t must be the FMU time and h a positive integer multiple of `step`, both to STEP_RTOL. */
static long internal_steps(PlantInstance *p, const char *fn, double t, double h, double step) {
    double ratio;
    long n;
    if (plant_require(p, fn, PHASE_STEP)) return -1;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        plant_fail(p, "%s: communication point %g s and step %g s must be finite, the step positive", fn, t, h);
        return -1;
    }
    if (fabs(t - p->s.time) > STEP_RTOL * fmax(fabs(t), step)) {
        plant_fail(p, "%s: currentCommunicationPoint = %.17g s differs from the FMU time %.17g s", fn, t,
                   p->s.time);
        return -1;
    }
    ratio = h / step;
    if (ratio > 1e12) {
        plant_fail(p, "%s: communication step %.17g s would take more than 1e12 internal steps of %.17g s",
                   fn, h, step);
        return -1;
    }
    n = lround(ratio);
    if (n < 1 || fabs(ratio - (double)n) > STEP_RTOL * fmax(ratio, 1.0)) {
        plant_fail(p, "%s: communication step %.17g s is not an integer multiple of the FMU's internal "
                   "step %.17g s (ratio %.12g); use a multiple of %.17g s", fn, h, step, ratio, step);
        return -1;
    }
    return n;
}
