/*
 * readopts.c - parsing of the shared motion-input flags (readopts.h).
 *
 * Design. The flags are rows of an option table (clients/common/opts.h) in two groups with
 * a style of their own: they accept "--flag VALUE" and "--flag=VALUE" and print "mdc: --flag
 * ..." in every command, so a command only maps -1 to its usage exit code 2. Values with a
 * syntax of their own (units, rates, smoothing) are FN rows over the checks below.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "readopts.h"
#include "skelmap.h"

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

/* ------------------------------------------------------------------ option rows */

const mdcc_opt_style_t mdc_cli_read_style = {
    .prog = "mdc",
    .numbers = MDCC_NUM_MDC,
    .equals = 1,
    .missing = "%s: %s needs a value\n",
};

static int opt_skeleton(const char *v, void *user) {
    (void) user;
    mdc_error_t err = {{0}};
    if (mdc_skelmap_set_preferred(v, &err) < 0) {
        fprintf(stderr, "mdc: --skeleton: %s\n", err.msg);
        return -1;
    }
    return 0;
}

static int opt_rate(const char *v, void *o) {
    return number("--rate", v, 1e-3, 10000, &((mdc_read_opts_t *) o)->rate);
}

static int opt_in_rate(const char *v, void *o) {
    return number("--in-rate", v, 1e-3, 10000, &((mdc_read_opts_t *) o)->rate);
}

static int opt_smooth(const char *v, void *o) {
    return number("--smooth", v, 0, 5000, &((mdc_read_opts_t *) o)->smooth);
}

static int opt_units(const char *v, void *user) {
    mdc_read_opts_t *o = user;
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
    return 0;
}

static int opt_key(const char *v, void *o) {
    if (!*v) {
        fprintf(stderr, "mdc: --key: empty member name\n");
        return -1;
    }
    ((mdc_read_opts_t *) o)->key = v;
    return 0;
}

static const char *const axes_names[] = {"yup", "zup", "camera", NULL};
static const int axes_values[] = {MDC_AXES_YUP, MDC_AXES_ZUP, MDC_AXES_CAMERA};

void mdc_cli_read_rows(mdc_cli_read_rows_t *r, mdc_read_opts_t *o) {
    const mdc_cli_read_rows_t rows = {
        .skeleton =
            {
                MDCC_TEXT(NULL, "BVH input (docs/RIGS.md):"),
                MDCC_FN("--skeleton", "--skeleton MAP",
                        "mapping table: a built-in name, a table file, or 'auto'; default:\n"
                        "the built-in table that fits, else the automatic mapping from the\n"
                        "joint names and topology (mdc convert FILE.bvh --explain shows it)",
                        opt_skeleton, NULL),
            },
        .pose =
            {
                MDCC_TEXT(NULL, "position files from video pose estimators (.npy, .npz, bare "
                                "JSON arrays, headerless\n"
                                "CSV: 17 Human3.6M joints per frame; docs/MOTION.md):"),
                MDCC_FN("--rate", "--rate HZ / --in-rate HZ",
                        "frame rate of a file that carries none (required for them)", opt_rate, o),
                MDCC_FN("--in-rate", NULL, NULL, opt_in_rate, o),
                MDCC_FN("--units", "--units m|cm|mm|F",
                        "file units (F: metres per unit); default m", opt_units, o),
                MDCC_CHOICE("--axes", "--axes yup|zup|camera",
                            "file axes: yup (ours), zup (world Z up: x,z,-y), camera\n"
                            "(x right, y down, z forward: x,-y,-z; lowest ankle to 0.1 m)",
                            &o->axes, axes_names, axes_values),
                MDCC_FN("--key", "--key NAME",
                        ".npz member; default: the only one, else positions_3d, pose, poses,\n"
                        "keypoints, kpts or arr_0",
                        opt_key, o),
                MDCC_FN("--smooth", "--smooth HZ",
                        "zero-phase low-pass at HZ (-3 dB; no lag): 6 for everyday motion,\n"
                        "4 smooths harder, 8-10 for sport; default off",
                        opt_smooth, o),
                MDCC_FLAG("--center", "--center", "first frame's pelvis at x = z = 0", &o->center),
                MDCC_SET("--ground", "--ground / --no-ground",
                         "lowest ankle to y = 0.1 m (default: on for --axes camera)", &o->ground,
                         MDC_GROUND_ON),
                MDCC_SET("--no-ground", NULL, NULL, &o->ground, MDC_GROUND_OFF),
            },
    };
    *r = rows;
}
