/*
 * readopts.c - parsing of the shared motion-input flags (readopts.h).
 *
 * Design. One table-free function, because the flags are few and each has its own value
 * syntax (names or numbers); it accepts "--flag VALUE" and "--flag=VALUE" like the rest of
 * the CLI and prints its own messages, so a command only maps -1 to its usage exit code 2.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "readopts.h"
#include "skelmap.h"

/* Matches argv[*i] against flag; sets *val (NULL for value-less flags). 1 match, 0 not,
 * -1 missing value (printed). */
static int match(int argc, char **argv, int *i, const char *flag, int takes_value,
                 const char **val) {
    const char *a = argv[*i];
    size_t n = strlen(flag);
    if (strncmp(a, flag, n) != 0) return 0;
    *val = NULL;
    if (a[n] == '=' && takes_value) {
        *val = a + n + 1;
        return 1;
    }
    if (a[n] != 0) return 0;
    if (!takes_value) return 1;
    if (*i + 1 >= argc) {
        fprintf(stderr, "mdc: %s needs a value\n", flag);
        return -1;
    }
    *val = argv[++*i];
    return 1;
}

static int number(const char *flag, const char *s, double lo, double hi, double *out) {
    char *e = NULL;
    double v = strtod(s, &e);
    if (!*s || *e || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "mdc: %s: expected a number in [%g, %g], got '%s'\n", flag, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

int mdc_cli_skeleton(const char *cmd, const char *value) {
    mdc_error_t err = {{0}};
    if (mdc_skelmap_set_preferred(value, &err) < 0) {
        fprintf(stderr, "mdc %s: --skeleton: %s\n", cmd, err.msg);
        return -1;
    }
    return 0;
}

int mdc_cli_read_opt(int argc, char **argv, int *i, mdc_read_opts_t *o) {
    const char *v;
    int r;
    if ((r = match(argc, argv, i, "--skeleton", 1, &v))) {
        if (r < 0) return -1;
        mdc_error_t err = {{0}};
        if (mdc_skelmap_set_preferred(v, &err) < 0) {
            fprintf(stderr, "mdc: --skeleton: %s\n", err.msg);
            return -1;
        }
        return 1;
    }
    static const char *const rate_flags[2] = {"--rate", "--in-rate"};
    for (int k = 0; k < 2; k++)
        if ((r = match(argc, argv, i, rate_flags[k], 1, &v))) {
            if (r < 0 || number(rate_flags[k], v, 1e-3, 10000, &o->rate) < 0) return -1;
            return 1;
        }
    if ((r = match(argc, argv, i, "--units", 1, &v))) {
        if (r < 0) return -1;
        if (!strcmp(v, "m"))
            o->scale = 1;
        else if (!strcmp(v, "cm"))
            o->scale = 0.01;
        else if (!strcmp(v, "mm"))
            o->scale = 0.001;
        else {
            char *e = NULL;
            double f = strtod(v, &e);
            if (!*v || *e || !isfinite(f) || !(f > 0) || f > 1e6) {
                fprintf(stderr,
                        "mdc: --units: expected m, cm, mm or a positive factor (metres per "
                        "unit), got '%s'\n",
                        v);
                return -1;
            }
            o->scale = f;
        }
        return 1;
    }
    if ((r = match(argc, argv, i, "--axes", 1, &v))) {
        if (r < 0) return -1;
        if (!strcmp(v, "yup"))
            o->axes = MDC_AXES_YUP;
        else if (!strcmp(v, "zup"))
            o->axes = MDC_AXES_ZUP;
        else if (!strcmp(v, "camera"))
            o->axes = MDC_AXES_CAMERA;
        else {
            fprintf(stderr, "mdc: --axes: expected yup, zup or camera, got '%s'\n", v);
            return -1;
        }
        return 1;
    }
    if ((r = match(argc, argv, i, "--key", 1, &v))) {
        if (r < 0) return -1;
        if (!*v) {
            fprintf(stderr, "mdc: --key: empty member name\n");
            return -1;
        }
        o->key = v;
        return 1;
    }
    if ((r = match(argc, argv, i, "--smooth", 1, &v))) {
        if (r < 0) return -1;
        if (number("--smooth", v, 0, 5000, &o->smooth) < 0) return -1;
        return 1;
    }
    if (match(argc, argv, i, "--center", 0, &v) > 0) {
        o->center = 1;
        return 1;
    }
    if (match(argc, argv, i, "--ground", 0, &v) > 0) {
        o->ground = MDC_GROUND_ON;
        return 1;
    }
    if (match(argc, argv, i, "--no-ground", 0, &v) > 0) {
        o->ground = MDC_GROUND_OFF;
        return 1;
    }
    return 0;
}
