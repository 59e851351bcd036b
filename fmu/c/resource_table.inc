/* What the FMI 2.0 players (table_player_fmi2.c, sensor_player_fmi2.c) share: the error logger and a float64
 * table read from the FMU's resources folder. Written for masmpc; a textual include after fmi2Functions.h,
 * <stdio.h>, <stdlib.h> and <string.h>. */

static void rt_log(const fmi2CallbackFunctions *cb, const char *name, const char *msg) {
    if (cb && cb->logger) cb->logger(cb->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", "%s", msg);
}

/* The path of resource `file` from the fmuResourceLocation URI: file:///a/b%20c/resources or file:/a/b/resources
 * -> /a/b c/resources/<file>. 0 on success, -1 when it does not fit in n bytes. */
static int rt_resource_path(const char *uri, const char *file, char *out, size_t n) {
    const char *p = uri;
    size_t j = 0;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    for (; *p && j + 1 < n; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            out[j++] = *p;
        }
    }
    out[j] = 0;
    if (j > 0 && out[j - 1] == '/') out[--j] = 0;
    return snprintf(out + j, n - j, "/%s", file) < (int)(n - j) ? 0 : -1;
}

/* A table of exactly `count` float64 values read from `path` (malloc'ed), or NULL (missing, short or longer). */
static double *rt_read_table(const char *path, size_t count) {
    double *t = malloc(sizeof(double) * (count > 0 ? count : 1));
    FILE *f = fopen(path, "rb");
    size_t got = 0;
    if (f && t) {
        got = fread(t, sizeof(double), count, f);
        if (fgetc(f) != EOF) got = 0; /* longer than declared */
    }
    if (f) fclose(f);
    if (got != count) {
        free(t);
        return NULL;
    }
    return t;
}
