/*
 * cmd_render.c - `mdc render`: a strip of skeleton poses of a motion as an SVG picture.
 *
 * The motion is read like every other command reads one (mdc_motion_read_opts: .bvh through
 * the skeleton mapping, .json, .csv, and pose-estimator position files with the shared
 * input flags of readopts.h), at 50 Hz by default because that is the rate at which
 * `mdc compose` counts the frames of its layout; --layout then colours the generated parts.
 * The drawing itself is svg_skeleton.c; this file only parses options, maps failures to the
 * CLI's exit codes (2 for what the user asked that cannot be drawn, 1 for files) and prints
 * one summary line.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cmd.h"
#include "layout.h"
#include "motion.h"
#include "readopts.h"
#include "svg_skeleton.h"

/* "120,90,200" -> counts; -1 with a message on anything else. */
static int parse_layout(const char *s, int *v, int max) {
    int n = 0;
    const char *q = s;
    while (*q) {
        char *end;
        long x = strtol(q, &end, 10);
        if (end == q || x < 0 || x > 100000000L || n == max) return -1;
        v[n++] = (int) x;
        q = end;
        if (*q == ',' && q[1])
            q++;
        else if (*q)
            return -1;
    }
    return n;
}

/* The command line: rows point into opt (filled by parse_args); usage() lists them. */
static struct {
    const char *in, *out, *title;
    int quiet, got_frames;
    long frames, every, from, to, width, height;
    double rate;
    int layout[MDC_SVG_SKEL_MAX_PARTS];
    int n_layout;
    mdc_svg_skel_params_t p;
    mdc_read_opts_t ro;
    mdc_cli_read_rows_t rr;
} opt;

static int opt_frames(const char *val, void *user) {
    (void) user;
    if (mdc_cli_int("render", "--frames", val, 1, MDC_SVG_SKEL_MAX_POSES, &opt.frames)) return -1;
    opt.got_frames = 1;
    return 0;
}

static int opt_view(const char *val, void *user) {
    (void) user;
    if ((opt.p.view = mdc_svg_skel_view_parse(val)) < 0) {
        fprintf(stderr, "mdc render: --view: '%s' is not side, front or top\n", val);
        return -1;
    }
    return 0;
}

static int opt_heading(const char *val, void *user) {
    (void) user;
    if (strcmp(val, "auto")) {
        if (mdc_cli_double("render", "--heading", val, -360.0, 360.0, &opt.p.heading_deg))
            return -1;
        opt.p.fixed_heading = 1;
    }
    return 0;
}

static int opt_spread(const char *val, void *user) {
    (void) user;
    if ((opt.p.spread = mdc_svg_skel_spread_parse(val)) < 0) {
        fprintf(stderr, "mdc render: --spread: '%s' is not strip or world\n", val);
        return -1;
    }
    return 0;
}

static int opt_layout(const char *val, void *user) {
    (void) user;
    opt.n_layout = parse_layout(val, opt.layout, MDC_SVG_SKEL_MAX_PARTS);
    if (opt.n_layout < 1) {
        fprintf(stderr,
                "mdc render: --layout: expected up to %d frame counts clip,gap,clip,... "
                "(e.g. 120,90,200), got '%s'\n",
                MDC_SVG_SKEL_MAX_PARTS, val);
        return -1;
    }
    return 0;
}

static const mdcc_opt_t options[] = {
    MDCC_TEXT("MOTION", ".bvh, .json or .csv (also --in FILE)"),
    MDCC_STRING("--in", NULL, NULL, &opt.in),
    MDCC_STRING("--out", "--out FILE", "the SVG to write (- for stdout)", &opt.out),
    MDCC_FN("--frames", "--frames N", "N poses evenly spaced over the range, both ends drawn (12)",
            opt_frames, NULL),
    MDCC_INT64("--every", "--every K", "every K-th frame from --from instead of --frames",
               &opt.every, 1, 100000000L),
    MDCC_INT64("--from", "--from F --to F", "frame range, inclusive (default: the whole motion)",
               &opt.from, 0, 100000000L),
    MDCC_INT64("--to", NULL, NULL, &opt.to, 0, 100000000L),
    MDCC_FN("--view", "--view V",
            "side (heading to the right, the default), front, top;\n"
            "the heading is the mean facing direction of the hips",
            opt_view, NULL),
    MDCC_FN("--heading", "--heading DEG",
            "fixed heading instead: degrees about +Y, 0 = +Z, 90 = +X", opt_heading, NULL),
    MDCC_FN("--spread", "--spread S",
            "strip: each pose in its own cell (default); world: poses at\n"
            "their world positions, so the distance travelled shows",
            opt_spread, NULL),
    MDCC_FN("--layout", "--layout A,B,..",
            "frame counts clip,gap,clip,... as mdc compose reports them;\n"
            "must sum to the motion's frames at --rate (default: the\n"
            "NAME_layout.json mdc complete / compose wrote beside it)",
            opt_layout, NULL),
    MDCC_FLAG("--trail", "--trail", "add the pelvis path seen from above", &opt.p.trail),
    MDCC_INT64("--width", "--width PX", "picture width (default: 100 px per pose, 640..2400)",
               &opt.width, 200, 20000),
    MDCC_INT64("--height", "--height PX", "picture height (default: from a 240 px pose row)",
               &opt.height, 100, 20000),
    MDCC_DOUBLE("--rate", "--rate HZ",
                "read the motion at HZ (default 50; 0 = the file's own rate);\n"
                "--in-rate HZ gives the rate of a file that carries none",
                &opt.rate, 0.0, 10000.0),
    MDCC_STRING("--title", "--title TEXT",
                "title line (default: file name, frames, rate, duration;\n"
                "\"\" for none)",
                &opt.title),
    MDCC_FLAG("--quiet", "--quiet", "no summary line", &opt.quiet),
    MDCC_TEXT(NULL, ""),
    MDC_CLI_READ_GROUPS(opt.rr),
    MDCC_TEXT(NULL, "\n"
                    "Exit status: 0 done, 1 runtime failure (bad file, I/O), 2 usage error.\n"
                    "Example: mdc render show.json --layout 120,90,200,60,150 --trail --out "
                    "show.svg"),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc render MOTION --out FILE.svg [options]\n"
               "\n"
               "Draws poses of a motion side by side as one self-contained SVG: left and right\n"
               "limbs in two shades, a ground line, each pose labelled with its time, a timeline\n"
               "under the strip. With --layout the generated parts of a composed motion are\n"
               "orange, the clips blue-grey (docs/CLIENTS.md, mdc render).\n"
               "\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc render",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s (see mdc render --help)\n",
    .unknown_last_missing = 1,
};

/* 0 parsed, 1 --help printed, -1 usage error (printed). */
static int parse_args(int argc, char **argv) {
    opt.frames = 12;
    opt.to = -1;
    opt.rate = 50.0;
    opt.p = mdc_svg_skel_default_params();
    opt.ro = mdc_read_opts_default();
    mdc_cli_read_rows(&opt.rr, &opt.ro);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (a[0] != '-' || !a[1]) {
            if (opt.in) {
                fprintf(stderr, "mdc render: one motion only ('%s' and '%s')\n", opt.in, a);
                return -1;
            }
            opt.in = a;
            continue;
        }
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
    }
    if (!opt.in || !opt.out) {
        fprintf(stderr, "mdc render: a MOTION file and --out FILE.svg are required\n");
        usage(stderr);
        return -1;
    }
    return 0;
}

static int run_render(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    if (pr != 0) return pr > 0 ? 0 : 2;
    const char *in = opt.in, *out = opt.out, *title = opt.title;
    int quiet = opt.quiet, got_frames = opt.got_frames;
    long frames = opt.frames, every = opt.every, from = opt.from, to = opt.to, width = opt.width,
         height = opt.height;
    double rate = opt.rate;
    int *layout = opt.layout;
    int n_layout = opt.n_layout;
    mdc_svg_skel_params_t p = opt.p;
    mdc_read_opts_t ro = opt.ro;
    if (got_frames && every) {
        fprintf(stderr, "mdc render: --frames and --every exclude each other\n");
        return 2;
    }
    mdc_error_t err = {0};
    mdc_motion_t *m = NULL;
    int rrc = mdc_motion_read_opts(in, &ro, rate, &m, &err);
    if (rrc < 0) {
        fprintf(stderr, "mdc render: %s\n", err.msg);
        return rrc == MDC_ENOTFOUND ? 2 : 1; /* a skeleton nothing maps: input error */
    }
    const char *base = strrchr(in, '/');
    base = base ? base + 1 : in;
    char deftitle[512];
    snprintf(deftitle, sizeof deftitle, "%s: %d frames at %g Hz (%.2f s)", base, m->n_frames,
             m->rate, (m->n_frames - 1) / m->rate);
    p.title = title ? title : deftitle;
    p.n_poses = (int) frames;
    p.every = (int) every;
    p.first = (int) from;
    p.last = (int) to;
    p.width = (int) width;
    p.height = (int) height;
    /* Without --layout, the layout mdc complete / compose wrote beside the motion
     * (NAME_layout.json, layout.h), its frame boundaries moved to the rate read at. */
    char lpath[4096] = "";
    if (!n_layout) {
        double lrate = 0;
        int n = mdc_cli_layout_read(in, layout, MDC_SVG_SKEL_MAX_PARTS, &lrate, &err);
        if (n < 0) {
            fprintf(stderr, "mdc render: %s (pass --layout A,B,... instead)\n", err.msg);
            mdc_motion_free(m);
            return 2;
        }
        if (n > 0 && lrate > 0) {
            long at = 0, prev = 0, total = 0;
            for (int i = 0; i < n; i++) total += layout[i];
            for (int i = 0; i < n; i++) {
                at += layout[i];
                long b = i == n - 1 ? m->n_frames : lround(at * m->rate / lrate);
                layout[i] = (int) (b - prev);
                prev = b;
            }
            long want = lround((total - 1) * m->rate / lrate) + 1;
            if (labs(want - m->n_frames) <= 1) {
                n_layout = n;
                mdc_cli_layout_path(in, lpath, sizeof lpath);
            } else if (!quiet) {
                fprintf(stderr,
                        "mdc render: note: the layout beside %s counts %ld frames at %g Hz, "
                        "the motion has %d at %g Hz; not used\n",
                        in, total, lrate, m->n_frames, m->rate);
            }
        }
    }
    p.layout = n_layout ? layout : NULL;
    p.n_layout = n_layout;
    int rc = mdc_svg_skel_write(m, &p, out, &err);
    if (rc < 0) {
        fprintf(stderr, "mdc render: %s: %s\n", rc == MDC_EIO ? out : in, err.msg);
        mdc_motion_free(m);
        /* what was asked cannot be drawn from this motion: a usage error; files: runtime */
        return rc == MDC_EINVAL || rc == MDC_ERANGE ? 2 : 1;
    }
    if (!quiet && strcmp(out, "-")) { /* with --out - stdout is the picture */
        int fr[MDC_SVG_SKEL_MAX_POSES];
        int np = mdc_svg_skel_frames(m, &p, fr, MDC_SVG_SKEL_MAX_POSES, NULL);
        static const char *const views[3] = {"side", "front", "top"};
        struct stat st;
        long kb = stat(out, &st) == 0 ? (long) ((st.st_size + 1023) / 1024) : -1;
        printf("mdc render: %d poses of %s (frames %d..%d of %d at %g Hz, %s view%s%s%s%s) -> %s "
               "(%ld kB)\n",
               np, base, fr[0], fr[np - 1], m->n_frames, m->rate, views[p.view],
               p.spread == MDC_SVG_SPREAD_WORLD ? ", world spread" : "",
               n_layout > 1 ? ", layout coloured" : "", lpath[0] ? " from " : "", lpath, out, kb);
    }
    mdc_motion_free(m);
    return 0;
}

MDC_COMMAND(render, "draw a strip of skeleton poses of a motion as SVG", run_render)
