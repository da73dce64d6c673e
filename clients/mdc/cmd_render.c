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

static void usage(FILE *f) {
    fprintf(f,
            "usage: mdc render MOTION --out FILE.svg [options]\n"
            "\n"
            "Draws poses of a motion side by side as one self-contained SVG: left and right\n"
            "limbs in two shades, a ground line, each pose labelled with its time, a timeline\n"
            "under the strip. With --layout the generated parts of a composed motion are\n"
            "orange, the clips blue-grey (docs/CLIENTS.md, mdc render).\n"
            "\n"
            "  MOTION           .bvh, .json or .csv (also --in FILE)\n"
            "  --out FILE       the SVG to write (- for stdout)\n"
            "  --frames N       N poses evenly spaced over the range, both ends drawn (12)\n"
            "  --every K        every K-th frame from --from instead of --frames\n"
            "  --from F --to F  frame range, inclusive (default: the whole motion)\n"
            "  --view V         side (heading to the right, the default), front, top;\n"
            "                   the heading is the mean facing direction of the hips\n"
            "  --heading DEG    fixed heading instead: degrees about +Y, 0 = +Z, 90 = +X\n"
            "  --spread S       strip: each pose in its own cell (default); world: poses at\n"
            "                   their world positions, so the distance travelled shows\n"
            "  --layout A,B,..  frame counts clip,gap,clip,... as mdc compose reports them;\n"
            "                   must sum to the motion's frames at --rate (default: the\n"
            "                   NAME_layout.json mdc complete / compose wrote beside it)\n"
            "  --trail          add the pelvis path seen from above\n"
            "  --width PX       picture width (default: 100 px per pose, 640..2400)\n"
            "  --height PX      picture height (default: from a 240 px pose row)\n"
            "  --rate HZ        read the motion at HZ (default 50; 0 = the file's own rate);\n"
            "                   --in-rate HZ gives the rate of a file that carries none\n"
            "  --title TEXT     title line (default: file name, frames, rate, duration;\n"
            "                   \"\" for none)\n"
            "  --quiet          no summary line\n"
            "\n%s"
            "\n"
            "Exit status: 0 done, 1 runtime failure (bad file, I/O), 2 usage error.\n"
            "Example: mdc render show.json --layout 120,90,200,60,150 --trail --out show.svg\n",
            MDC_CLI_READ_OPTS_USAGE);
}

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

static int run_render(int argc, char **argv) {
    const char *in = NULL, *out = NULL, *title = NULL;
    int quiet = 0, got_frames = 0;
    long frames = 12, every = 0, from = 0, to = -1, width = 0, height = 0;
    double rate = 50.0;
    static int layout[MDC_SVG_SKEL_MAX_PARTS];
    int n_layout = 0;
    mdc_svg_skel_params_t p = mdc_svg_skel_default_params();
    mdc_read_opts_t ro = mdc_read_opts_default();
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (!strcmp(a, "--trail")) {
            p.trail = 1;
            continue;
        }
        if (!strcmp(a, "--quiet")) {
            quiet = 1;
            continue;
        }
        if (a[0] != '-' || !a[1]) {
            if (in) {
                fprintf(stderr, "mdc render: one motion only ('%s' and '%s')\n", in, a);
                return 2;
            }
            in = a;
            continue;
        }
        if (strcmp(a, "--rate") && strncmp(a, "--rate=", 7)) { /* ours: the drawing rate */
            int got = mdc_cli_read_opt(argc, argv, &i, &ro);
            if (got < 0) return 2;
            if (got > 0) continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "mdc render: %s needs a value\n", a);
            return 2;
        }
        const char *val = argv[++i];
        if (!strcmp(a, "--in")) {
            in = val;
        } else if (!strcmp(a, "--out")) {
            out = val;
        } else if (!strcmp(a, "--title")) {
            title = val;
        } else if (!strcmp(a, "--frames")) {
            if (mdc_cli_int("render", a, val, 1, MDC_SVG_SKEL_MAX_POSES, &frames)) return 2;
            got_frames = 1;
        } else if (!strcmp(a, "--every")) {
            if (mdc_cli_int("render", a, val, 1, 100000000L, &every)) return 2;
        } else if (!strcmp(a, "--from")) {
            if (mdc_cli_int("render", a, val, 0, 100000000L, &from)) return 2;
        } else if (!strcmp(a, "--to")) {
            if (mdc_cli_int("render", a, val, 0, 100000000L, &to)) return 2;
        } else if (!strcmp(a, "--width")) {
            if (mdc_cli_int("render", a, val, 200, 20000, &width)) return 2;
        } else if (!strcmp(a, "--height")) {
            if (mdc_cli_int("render", a, val, 100, 20000, &height)) return 2;
        } else if (!strcmp(a, "--rate")) {
            if (mdc_cli_double("render", a, val, 0.0, 10000.0, &rate)) return 2;
        } else if (!strcmp(a, "--view")) {
            if ((p.view = mdc_svg_skel_view_parse(val)) < 0) {
                fprintf(stderr, "mdc render: --view: '%s' is not side, front or top\n", val);
                return 2;
            }
        } else if (!strcmp(a, "--heading")) {
            if (strcmp(val, "auto")) {
                if (mdc_cli_double("render", a, val, -360.0, 360.0, &p.heading_deg)) return 2;
                p.fixed_heading = 1;
            }
        } else if (!strcmp(a, "--spread")) {
            if ((p.spread = mdc_svg_skel_spread_parse(val)) < 0) {
                fprintf(stderr, "mdc render: --spread: '%s' is not strip or world\n", val);
                return 2;
            }
        } else if (!strcmp(a, "--layout")) {
            n_layout = parse_layout(val, layout, MDC_SVG_SKEL_MAX_PARTS);
            if (n_layout < 1) {
                fprintf(stderr,
                        "mdc render: --layout: expected up to %d frame counts clip,gap,clip,... "
                        "(e.g. 120,90,200), got '%s'\n",
                        MDC_SVG_SKEL_MAX_PARTS, val);
                return 2;
            }
        } else {
            fprintf(stderr, "mdc render: unknown option %s (see mdc render --help)\n", a);
            return 2;
        }
    }
    if (!in || !out) {
        fprintf(stderr, "mdc render: a MOTION file and --out FILE.svg are required\n");
        usage(stderr);
        return 2;
    }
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
