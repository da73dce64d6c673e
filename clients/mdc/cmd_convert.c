/*
 * cmd_convert.c - `mdc convert`: motion files between BVH, JSON and CSV, through the
 * 17-joint layout, with optional resampling.
 *
 * BVH input goes through a skeleton mapping table (auto-detected among the built-ins, or
 * --skeleton NAME|FILE) and is resampled at the channel level before forward kinematics, so
 * bone lengths stay exact; JSON/CSV input is resampled as positions (centripetal Catmull-Rom
 * with an anti-alias low-pass). BVH output is the 17-joint skeleton whose rotations reproduce
 * the positions (core/bvh_write.c). All the work is libmdc_core's; this file parses flags and
 * reports.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "bvh.h"
#include "cmd.h"
#include "motion.h"
#include "pose_input.h"
#include "readopts.h"
#include "skelmap.h"

static const char *ext_of(const char *path) {
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    return dot && (!slash || dot > slash) ? dot + 1 : "";
}

static int known_ext(const char *path) {
    const char *e = ext_of(path);
    return !strcasecmp(e, "bvh") || !strcasecmp(e, "json") || !strcasecmp(e, "csv");
}

/* Input only: the position arrays of video pose estimators (core/pose_input.h). */
static int known_in_ext(const char *path) {
    const char *e = ext_of(path);
    return known_ext(path) || !strcasecmp(e, "npy") || !strcasecmp(e, "npz");
}

/* The command line: rows point into opt (filled by parse_args); usage() lists them. */
static struct {
    const char *in, *out, *skel, *rate_s, *print_skel;
    int no_links, explain, list_skel;
    mdc_read_opts_t ro;
    mdc_cli_read_rows_t rr;
} opt;

static const mdcc_opt_t options[] = {
    MDCC_STRING("--in", "--in FILE",
                "input: .bvh (any humanoid skeleton; docs/RIGS.md), .json, .csv,\n"
                ".npy or .npz (the --in may be left out)",
                &opt.in),
    MDCC_STRING("--out", "--out FILE",
                "output: .bvh (17-joint skeleton, centimetres), .json or .csv", &opt.out),
    MDCC_STRING("--skeleton", "--skeleton MAP",
                "mapping table for BVH input: a built-in name, a table file or\n"
                "'auto'; default: the built-in table whose joints the file has,\n"
                "else the automatic mapping from joint names and topology",
                &opt.skel),
    MDCC_FLAG("--explain", "--explain",
              "print where each of the 17 joints comes from and why, the units,\n"
              "up axis and facing, and the table itself (save it, edit it, pass\n"
              "it with --skeleton); --out is then optional",
              &opt.explain),
    MDCC_STRING("--rate", "--rate HZ",
                "resample to HZ (e.g. 50, the model rate); default: keep the rate.\n"
                "A file without a rate is taken to be at HZ (no resampling);\n"
                "give --in-rate HZ as well to resample such a file",
                &opt.rate_s),
    MDCC_FLAG("--no-links", "--no-links",
              "BVH output with exactly 17 joints (no zero-length link joints\n"
              "under pelvis and thorax; their children then carry position error)",
              &opt.no_links),
    MDCC_FLAG("--list-skeletons", "--list-skeletons", "print the built-in mapping tables and exit",
              &opt.list_skel),
    MDCC_STRING("--print-skeleton", "--print-skeleton NAME",
                "print a built-in table's text (a start for your own)", &opt.print_skel),
    MDCC_TEXT("-h, --help", "this help"),
    MDCC_TEXT(NULL, ""),
    MDC_CLI_POSE_GROUP(opt.rr),
    MDCC_TEXT(NULL, "\n"
                    "Exit status: 0 done, 1 runtime failure (bad file, I/O), 2 usage error.\n"
                    "Example: mdc convert --in 07_01.bvh --rate 50 --out walk.json\n"
                    "         mdc convert X3D.npy --rate 30 --axes camera --smooth 6 --out "
                    "pose.bvh"),
};

static void usage(FILE *f) {
    fprintf(f,
            "usage: mdc convert [--in] FILE --out FILE [--skeleton MAP] [--rate HZ] [--no-links]\n"
            "       mdc convert [--in] FILE.bvh --explain [--skeleton MAP] [--out FILE]\n"
            "\n"
            "Converts motion between .bvh, .json and .csv (by extension), always through the\n"
            "17-joint Human3.6M layout: metres, +Y up (docs/MOTION.md).\n"
            "\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc convert",
    .numbers = MDCC_NUM_MDC,
    .equals = 1,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option '%s' (see mdc convert --help)\n",
};

/* 0 parsed, 1 done (--help, --list-skeletons or --print-skeleton printed), -1 usage error
 * (printed). */
static int parse_args(int argc, char **argv) {
    opt.ro = mdc_read_opts_default();
    mdc_cli_read_rows(&opt.rr, &opt.ro);
    for (int i = 1; i < argc; i++) {
        if (argv[i][0] != '-' && !opt.in) {
            opt.in = argv[i];
            continue;
        }
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
        if (opt.list_skel) {
            for (int k = 0; k < mdc_skelmap_builtin_count(); k++) {
                const mdc_skelmap_t *m = mdc_skelmap_builtin_at(k);
                printf("%-10s %s\n", m->name, m->describe);
            }
            return 1;
        }
        if (opt.print_skel) {
            const char *t = mdc_skelmap_builtin_text(opt.print_skel);
            if (!t) {
                fprintf(stderr,
                        "mdc convert: no built-in skeleton table '%s' (see --list-skeletons)\n",
                        opt.print_skel);
                return -1;
            }
            fputs(t, stdout);
            return 1;
        }
    }
    return 0;
}

static int run(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    if (pr != 0) return pr > 0 ? 0 : 2;
    const char *in = opt.in, *out = opt.out, *skel = opt.skel, *rate_s = opt.rate_s;
    int links = !opt.no_links, explain = opt.explain;
    mdc_read_opts_t ro = opt.ro;
    if (!in || (!out && !explain)) {
        fprintf(stderr, "mdc convert: --in and --out are required (see mdc convert --help)\n");
        return 2;
    }
    if (!known_in_ext(in)) {
        fprintf(stderr,
                "mdc convert: %s: unknown extension '.%s' (use .bvh, .json, .csv, .npy or .npz)\n",
                in, ext_of(in));
        return 2;
    }
    if (explain && strcasecmp(ext_of(in), "bvh") != 0) {
        fprintf(stderr, "mdc convert: --explain applies to .bvh input (other files are already "
                        "the 17 joints)\n");
        return 2;
    }
    if (out && !known_ext(out)) {
        fprintf(stderr, "mdc convert: %s: unknown extension '.%s' (use .bvh, .json or .csv)\n",
                out, ext_of(out));
        return 2;
    }
    int in_bvh = !strcasecmp(ext_of(in), "bvh");
    if (skel && !in_bvh) {
        fprintf(stderr, "mdc convert: --skeleton applies to .bvh input only\n");
        return 2;
    }
    double rate = 0;
    if (rate_s && mdc_cli_double("convert", "--rate", rate_s, 1e-3, 10000, &rate) < 0) return 2;
    if (ro.rate == 0) ro.rate = rate; /* a rate-less file is taken to be at --rate */
    if (in_bvh && (ro.scale != 1.0 || ro.axes != MDC_AXES_YUP || ro.ground == MDC_GROUND_ON)) {
        fprintf(stderr, "mdc convert: --units, --axes and --ground apply to position files; a "
                        ".bvh is converted by its skeleton table\n");
        return 2;
    }

    mdc_error_t err = {{0}};
    mdc_motion_t *m = NULL;
    int rc = MDC_OK;
    double rate_in = 0;
    int frames_in = 0;
    char table[80] = "";
    if (in_bvh) {
        mdc_bvh_t *b = NULL;
        mdc_skelmap_t *own = NULL;
        const mdc_skelmap_t *map = NULL;
        mdc_skelmap_explain_t *ex = explain ? calloc(1, sizeof *ex) : NULL;
        rc = mdc_bvh_load(in, &b, &err);
        if (rc == MDC_OK && explain && !ex) rc = mdc_error_set(&err, MDC_ENOMEM, "out of memory");
        if (rc == MDC_OK && skel && strcmp(skel, "auto") != 0) {
            rc = mdc_skelmap_open(skel, &own, &err);
            if (rc == MDC_OK) rc = mdc_skelmap_check(own, b, &err);
            map = own;
        } else if (rc == MDC_OK) {
            /* A built-in table when one fits (unless --skeleton auto), else the automatic
             * mapping, with its explanation when asked. */
            if (!skel) rc = mdc_skelmap_detect(b, &map, &err);
            if (!skel && rc == MDC_OK && strcmp(map->name, "auto") != 0) {
                /* built-in */
            } else if (skel || rc == MDC_OK) {
                map = NULL;
                rc = mdc_skelmap_auto(b, &own, ex, &err);
                map = own;
            }
            if (rc < 0) mdc_error_prefix(&err, rc, "%s", in);
        }
        if (rc == MDC_OK && explain) {
            printf("%s: %d joints, %d frames, %g Hz\n", in, mdc_bvh_count_joints(b), b->n_frames,
                   mdc_bvh_rate(b));
            if (strcmp(map->name, "auto") != 0) {
                printf("table     %s (%s): %s\n", map->name, skel ? "--skeleton" : "built-in",
                       map->describe);
            } else {
                printf("table     automatic mapping\n");
                printf("naming    %s\n", ex->family);
                printf("units     %s\n", ex->units);
                printf("up        %s\n", ex->up);
                printf("facing    %s\n", ex->facing);
                printf("frames    %s\n", ex->frames);
            }
            printf("\n");
            for (int h = 0; h < MDC_H36M_JOINTS; h++) {
                const mdc_skelmap_rule_t *r = &map->rule[h];
                if (ex && ex->joint[h][0])
                    printf("%-11s <- %s\n", mdc_h36m_names[h], ex->joint[h]);
                else
                    printf("%-11s <- %s%s%s (table rule)\n", mdc_h36m_names[h], r->src[0],
                           r->n_src > 1 ? " " : "", r->n_src > 1 ? r->src[1] : "");
            }
            char *text = NULL;
            if (mdc_skelmap_format(map, &text, &err) == MDC_OK) {
                printf("\n# the table (save as FILE.map, edit, pass with --skeleton FILE.map)\n%s",
                       text);
                free(text);
            }
        }
        free(ex);
        if (rc == MDC_OK && explain && !out) {
            mdc_skelmap_free(own);
            mdc_bvh_free(b);
            return 0;
        }
        if (rc == MDC_OK) {
            rate_in = mdc_bvh_rate(b), frames_in = b->n_frames;
            snprintf(table, sizeof table, ", skeleton %s", map->name);
            rc = mdc_bvh_to_motion(b, map, rate, &m, &err);
            if (rc == MDC_OK) rc = mdc_motion_apply_opts(m, &ro, 0, &err);
            if (rc < 0) mdc_error_prefix(&err, rc, "%s", in);
        }
        mdc_skelmap_free(own);
        mdc_bvh_free(b);
    } else {
        rc = mdc_motion_read_opts(in, &ro, 0, &m, &err);
        if (rc == MDC_OK) {
            rate_in = m->rate, frames_in = m->n_frames;
            if (rate > 0 && rate != m->rate) {
                mdc_motion_t *r = NULL;
                rc = mdc_motion_resample(m, rate, &r, &err);
                mdc_motion_free(m);
                m = r;
            }
        }
    }
    if (rc == MDC_OK && m && m->n_joints != 17 && !strcasecmp(ext_of(out), "bvh")) {
        rc = mdc_error_set(&err, MDC_ESHAPE,
                           "%s has %d joints; BVH output needs the 17-joint layout", in,
                           m->n_joints);
    }
    if (rc == MDC_OK) {
        if (!strcasecmp(ext_of(out), "bvh")) {
            mdc_bvh_write_params_t wp = mdc_bvh_write_default_params();
            wp.links = links;
            rc = mdc_bvh_write_motion(m, out, &wp, &err);
        } else {
            rc = mdc_motion_write(m, out, &err);
        }
    }
    if (rc < 0) {
        fprintf(stderr, "mdc convert: %s: %s\n", mdc_status_name(rc), err.msg);
        mdc_motion_free(m);
        /* A skeleton no table or automatic mapping fits is an input error (exit 2). */
        return rc == MDC_ENOTFOUND && in_bvh ? 2 : 1;
    }
    printf("%s (%d frames, %g Hz%s) -> %s (%d frames, %d joints, %g Hz)\n", in, frames_in, rate_in,
           table, out, m->n_frames, m->n_joints, m->rate);
    mdc_motion_free(m);
    return 0;
}

MDC_COMMAND(convert, "convert motion files between BVH, JSON and CSV (17-joint layout)", run)
