/* The FMU-state calls of the FMI wrappers (plant_fmi2.c, plant_fmi3.c), shared by both versions. Written for masmpc.
 *
 * A textual include: the including wrapper has included "fmu_model.h" and defined
 *     CORE(c)            the PlantInstance * of its instance c
 *     ALLOC_STATE(c)     sizeof(PlantState) bytes for a saved state (NULL when out of memory)
 *     FREE_STATE(c, s)   frees a saved state
 * Each function returns 0 on success, else the failure (logged through the core). */

/* Save the instance's state into *slot (a state saved before, reused, or a new one). */
static int state_get(void *c, const char *fn, void **slot) {
    PlantState *s = *slot ? (PlantState *)*slot : (PlantState *)ALLOC_STATE(c);
    if (!s) return plant_fail(CORE(c), "%s: out of memory", fn);
    if (plant_get_state(CORE(c), fn, s)) {
        if (!*slot) FREE_STATE(c, s);
        return 1;
    }
    *slot = s;
    return 0;
}

static int state_set(void *c, const char *fn, const void *state) {
    if (!state) return plant_fail(CORE(c), "%s: the FMU state is NULL", fn);
    return plant_set_state(CORE(c), fn, (const PlantState *)state);
}

static int state_serialize(void *c, const char *fn, const void *state, void *buf, size_t size) {
    if (!state || size < plant_serialized_size())
        return plant_fail(CORE(c), "%s: NULL state or buffer of %lu bytes < %lu", fn, (unsigned long)size,
                          (unsigned long)plant_serialized_size());
    plant_serialize((const PlantState *)state, (unsigned char *)buf);
    return 0;
}

/* Read a serialized state into *slot (a state saved before, reused, or a new one). */
static int state_deserialize(void *c, const char *fn, const void *buf, size_t size, void **slot) {
    PlantState tmp, *s;
    if (plant_deserialize(CORE(c), fn, (const unsigned char *)buf, size, &tmp)) return 1;
    s = *slot ? (PlantState *)*slot : (PlantState *)ALLOC_STATE(c);
    if (!s) return plant_fail(CORE(c), "%s: out of memory", fn);
    *s = tmp;
    *slot = s;
    return 0;
}
