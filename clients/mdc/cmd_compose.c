/*
 * cmd_compose.c - `mdc compose`: many clips, one continuous sequence, every junction generated.
 *
 * Arguments are read in order: each non-option argument is a clip; `--gap N` and `--trim A:B`
 * after a clip apply to it (the gap to the junction that follows it); a `--gap` before the
 * first clip is the default for every junction. The clips are read at the model rate, trimmed,
 * placed (core/compose.h) and all junctions are sampled together, one batch per network call.
 * The output is written in the format of its extension, with the layout (frame counts of
 * clip, gap, clip, ...) printed so `mdc render --layout` and `mdc imu --band` can use it.
 * With --sensor, the IMU of the whole sequence is synthesised and written beside it
 * (--imu-out, default OUT stem + "_imu.csv"), and --plot draws it with every junction shaded.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "compose.h"
#include "diffusion.h"
#include "imu.h"
#include "imu_plot.h"
#include "layout.h"
#include "metrics.h"
#include "motion.h"
#include "readopts.h"
#include "rigout.h"
#include "sampleopts.h"
#include "svg_plot.h"

#define MAX_SENSORS 16

static int quiet;

static void on_progress(void *user, int done, int total) {
    (void) user;
    if (quiet || total <= 0) return;
    if (isatty(STDERR_FILENO)) {
        fprintf(stderr, "\rmdc compose: step %d/%d", done, total);
        if (done == total) fputc('\n', stderr);
    } else if (done == total || (done * 4 / total) != ((done - 1) * 4 / total)) {
        fprintf(stderr, "mdc compose: step %d/%d\n", done, total);
    }
}

static void with_suffix(const char *out, const char *suffix, const char *ext, char *buf, size_t n) {
    const char *dot = strrchr(out, '.');
    const char *slash = strrchr(out, '/');
    if (!dot || (slash && dot < slash)) dot = out + strlen(out);
    snprintf(buf, n, "%.*s%s%s", (int) (dot - out), out, suffix, ext ? ext : dot);
}

typedef struct clip_arg {
    const char *path;
    const char *trim;   /* "A:B" or NULL */
    long gap;           /* -1: the default */
    mdc_read_opts_t ro; /* the input flags in force where the clip was listed */
} clip_arg_t;

/* One end of a trim: "" -> dflt, "N" frames, "Xs" seconds at rate. */
static int trim_end(const char *s, size_t n, double rate, int dflt, int *out) {
    if (n == 0) {
        *out = dflt;
        return 0;
    }
    char buf[64];
    if (n >= sizeof buf) return -1;
    memcpy(buf, s, n);
    buf[n] = 0;
    char *end;
    double v = strtod(buf, &end);
    if (end == buf || !isfinite(v) || v < 0) return -1;
    if (*end == 's' && end[1] == 0)
        v = floor(v * rate + 0.5);
    else if (*end)
        return -1;
    else if (v != floor(v))
        return -1;
    if (v > 1e9) return -1;
    *out = (int) v;
    return 0;
}

static int parse_trim(const char *spec, const mdc_motion_t *m, int *first, int *count,
                      const char *path) {
    const char *colon = strchr(spec, ':');
    int a, b;
    if (!colon || trim_end(spec, (size_t) (colon - spec), m->rate, 0, &a) ||
        trim_end(colon + 1, strlen(colon + 1), m->rate, m->n_frames, &b)) {
        fprintf(stderr,
                "mdc compose: --trim '%s': expected A:B with frames or seconds (e.g. 10:200, "
                "1.5s:6s, :3s)\n",
                spec);
        return -1;
    }
    if (b > m->n_frames) b = m->n_frames;
    if (a >= b) {
        fprintf(stderr, "mdc compose: %s: --trim '%s' leaves no frames (clip has %d at %g Hz)\n",
                path, spec, m->n_frames, m->rate);
        return -1;
    }
    *first = a;
    *count = b - a;
    return 0;
}

static int write_plot(const mdc_imu_output_t *o, const int *parts, int n_parts, double rate,
                      const char *path, mdc_error_t *err) {
    mdc_svg_panel_t *pan;
    int np;
    int rc0 = mdc_cli_imu_panels(o, &pan, &np, err);
    if (rc0 < 0) return rc0;
    double *shades = malloc(sizeof(double) * (size_t) n_parts);
    if (!shades) {
        free(pan);
        return mdc_error_set(err, MDC_ENOMEM, "plot: out of memory");
    }
    int n_shades = 0, at = 0;
    for (int i = 0; i < n_parts; i++) {
        if (i % 2 == 1) {
            shades[2 * n_shades] = (at - 0.5) / rate;
            shades[2 * n_shades + 1] = (at + parts[i] - 0.5) / rate;
            n_shades++;
        }
        at += parts[i];
    }
    mdc_svg_plot_t plot = {.t0 = 0,
                           .dt = 1.0 / o->rate,
                           .n = o->n_samples,
                           .x_label = "time (s)",
                           .shade_label = "generated",
                           .n_shades = n_shades,
                           .shades = shades,
                           .n_panels = np,
                           .panels = pan};
    snprintf(plot.title, sizeof plot.title,
             "Virtual IMU of a composed sequence: %d clips, %d generated junctions (shaded), "
             "%g Hz",
             (n_parts + 1) / 2, n_shades, o->rate);
    int rc = mdc_svg_plot_write(&plot, path, err);
    free(pan);
    free(shades);
    return rc;
}

/* The command line: rows point into opt (filled by parse_args); usage() lists them. Clips
 * and the --gap / --trim after them are read in order, each clip with the input flags in
 * force where it was listed. */
static struct {
    const char *model, *out, *imu_out, *plot, *rig_spec, *rig_joints;
    const char *specs[MAX_SENSORS];
    int n_specs, threads, place, imu_raw;
    double imu_rate, imu_cutoff;
    long default_gap;
    mdc_transition_params_t tp;
    clip_arg_t *ca;
    int n_clips;
    mdc_read_opts_t ro;
    mdc_cli_read_rows_t rr;
    mdc_cli_sample_rows_t sr;
} opt;

static int opt_gap(const char *val, void *user) {
    (void) user;
    long v;
    if (mdc_cli_int("compose", "--gap", val, 1, MDC_TRANSITION_MAX_GAP, &v)) return -1;
    if (opt.n_clips == 0)
        opt.default_gap = v;
    else if (opt.ca[opt.n_clips - 1].gap >= 0) {
        fprintf(stderr, "mdc compose: two --gap after clip %s\n", opt.ca[opt.n_clips - 1].path);
        return -1;
    } else
        opt.ca[opt.n_clips - 1].gap = v;
    return 0;
}

static int opt_trim(const char *val, void *user) {
    (void) user;
    if (opt.n_clips == 0 || opt.ca[opt.n_clips - 1].trim) {
        fprintf(stderr, "mdc compose: --trim must follow a clip (once per clip)\n");
        return -1;
    }
    opt.ca[opt.n_clips - 1].trim = val;
    return 0;
}

static int opt_place(const char *val, void *user) {
    (void) user;
    if ((opt.place = mdc_place_parse(val)) < 0) {
        fprintf(stderr, "mdc compose: --place: expected align, translate or none, got '%s'\n", val);
        return -1;
    }
    return 0;
}

static int opt_sensor(const char *val, void *user) {
    (void) user;
    if (opt.n_specs == MAX_SENSORS) {
        fprintf(stderr, "mdc compose: at most %d sensors\n", MAX_SENSORS);
        return -1;
    }
    opt.specs[opt.n_specs++] = val;
    return 0;
}

static int opt_imu_cutoff(const char *val, void *user) {
    (void) user;
    return mdc_cli_imu_cutoff("compose", "--imu-cutoff", val, &opt.imu_cutoff);
}

static const mdcc_opt_t options[] = {
    MDCC_TEXT("CLIP", "a motion file (.bvh, .json, .csv); at least two"),
    MDCC_FN("--gap", "--gap N",
            "after a clip: frames generated between it and the next clip;\n"
            "before the first clip: the default for every junction (60)",
            opt_gap, NULL),
    MDCC_FN("--trim", "--trim A:B",
            "after a clip: use only its frames [A, B); A or B may be empty\n"
            "(start / end), a value with an 's' suffix is in seconds, else\n"
            "in frames at the model rate (e.g. --trim 1.5s:6s)",
            opt_trim, NULL),
    MDCC_STRING("--out", "--out FILE", "the whole sequence: .bvh, .json or .csv", &opt.out),
    MDCC_TEXT(NULL, "options:"),
    MDCC_FN("--place", "--place MODE",
            "align (default: turn and move each clip to continue the last)\n"
            "| translate (move only) | none (clips stay where they are)",
            opt_place, NULL),
    MDCC_TEXT("--samples K", "independent samples (sample k > 0 goes to NAME_sK.EXT)"),
    MDC_CLI_SAMPLE_GROUP(opt.sr),
    MDCC_TEXT("", "(junction k draws from a seed derived from --seed)"),
    MDCC_FN("--sensor", "--sensor SPEC",
            "virtual IMU over the whole sequence (repeatable; grammar of\n"
            "`mdc imu --help`), e.g. --sensor l_wrist:bmi160",
            opt_sensor, NULL),
    MDCC_STRING("--imu-out", "--imu-out FILE", "IMU output .csv (default OUT stem + _imu.csv)",
                &opt.imu_out),
    MDCC_DOUBLE("--imu-rate", "--imu-rate HZ", "sensor rate (default 100)", &opt.imu_rate, 1,
                10000),
    MDCC_FN("--imu-cutoff", "--imu-cutoff HZ",
            "IMU derivative estimator cut-off (default min(6, model rate/3))", opt_imu_cutoff,
            NULL),
    MDCC_FLAG("--imu-raw", "--imu-raw", "IMU from the motion as given, no estimator (docs/IMU.md)",
              &opt.imu_raw),
    MDCC_STRING("--plot", "--plot FILE.svg", "IMU plot with the generated junctions shaded",
                &opt.plot),
    MDCC_STRING("--rig", MDC_CLI_RIG_LABEL,
                MDC_CLI_RIG_HELP "\n(default: a when clip 1 and OUT are .bvh, else none;\n"
                                 "a = clip 1, b = clip 2)",
                &opt.rig_spec),
    MDCC_STRING("--rig-joints", MDC_CLI_RIG_JOINTS_LABEL, MDC_CLI_RIG_JOINTS_HELP, &opt.rig_joints),
    MDCC_INT("--threads", "--threads T", "BLAS threads (default: all cores)", &opt.threads, 1, 256),
    MDCC_FLAG("--quiet", "--quiet", "no progress line", &quiet),
    MDCC_TEXT(NULL, "Input flags below apply to the clips listed after them (give them again to\n"
                    "change them for later clips)."),
    MDC_CLI_READ_GROUPS(opt.rr),
    /* --model is in the usage line */
    MDCC_STRING("--model", NULL, NULL, &opt.model),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc compose --model M CLIP [--gap N] [--trim A:B] CLIP ... --out OUT "
               "[options]\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc compose",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s\n",
    .unknown_last_missing = 1,
    .usage = usage,
};

/* 0 parsed, 1 --help printed, -1 usage error (printed); opt.ca is allocated in every case. */
static int parse_args(int argc, char **argv) {
    opt.place = MDC_PLACE_ALIGN;
    opt.imu_rate = 100.0;
    opt.default_gap = 60;
    opt.tp = mdc_transition_default_params();
    opt.ro = mdc_read_opts_default();
    mdc_cli_read_rows(&opt.rr, &opt.ro);
    mdc_cli_sample_rows(&opt.sr, &opt.tp, 64);
    if (!(opt.ca = calloc((size_t) argc, sizeof *opt.ca))) return -2;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (a[0] != '-' || a[1] == 0) {
            if (opt.n_clips == MDC_COMPOSE_MAX_CLIPS) {
                fprintf(stderr, "mdc compose: at most %d clips\n", MDC_COMPOSE_MAX_CLIPS);
                return -1;
            }
            opt.ca[opt.n_clips++] = (clip_arg_t){a, NULL, -1, opt.ro};
            continue;
        }
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
    }
    if (!opt.model || !opt.out || opt.n_clips < 2) {
        fprintf(stderr, "mdc compose: --model, --out and at least two clips are required\n");
        usage(stderr);
        return -1;
    }
    if (opt.imu_raw && opt.imu_cutoff > 0) {
        fprintf(stderr, "mdc compose: --imu-raw and --imu-cutoff exclude each other\n");
        return -1;
    }
    if ((opt.imu_out || opt.plot) && opt.n_specs == 0) {
        fprintf(stderr, "mdc compose: --imu-out and --plot need at least one --sensor\n");
        return -1;
    }
    return 0;
}

static int run(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    clip_arg_t *ca = opt.ca;
    if (pr != 0) {
        free(ca);
        return pr == 1 ? 0 : pr == -2 ? 1 : 2;
    }
    const char *model = opt.model, *out = opt.out, *imu_out = opt.imu_out, *plot = opt.plot;
    const char *rig_spec = opt.rig_spec, *rig_joints = opt.rig_joints;
    const char *const *specs = opt.specs;
    int n_specs = opt.n_specs, threads = opt.threads, place = opt.place, imu_raw = opt.imu_raw;
    double imu_rate = opt.imu_rate, imu_cutoff = opt.imu_cutoff;
    long default_gap = opt.default_gap;
    mdc_transition_params_t tp = opt.tp;
    int n_clips = opt.n_clips;
#define FAIL2()                                                                                    \
    do {                                                                                           \
        free(ca);                                                                                  \
        return 2;                                                                                  \
    } while (0)
    mdc_imu_sensor_t sensors[MAX_SENSORS];
    mdc_error_t err = {{0}};
    for (int i = 0; i < n_specs; i++)
        if (mdc_imu_sensor_parse(specs[i], &sensors[i], &err) < 0) {
            fprintf(stderr, "mdc compose: --sensor: %s\n", err.msg);
            FAIL2();
        }
    threads = mdc_cli_set_threads(threads);

    mdc_engine_t *eng = NULL;
    mdc_motion_t **m = calloc((size_t) n_clips, sizeof *m);
    mdc_compose_clip_t *clips = calloc((size_t) n_clips, sizeof *clips);
    int *gaps = calloc((size_t) n_clips, sizeof *gaps);
    int *parts = calloc((size_t) 2 * n_clips, sizeof *parts);
    mdc_compose_t *c = NULL;
    mdc_ctx_t *ctx = NULL;
    mdc_cli_bvh_t *bvhs = NULL;
    mdc_cli_rig_t rig = {0};
    int status = 1;
    double t0 = mdc_cli_now();
    if (!m || !clips || !gaps || !parts) {
        fprintf(stderr, "mdc compose: out of memory\n");
        goto done;
    }
    if (mdc_engine_load(model, &eng, &err) < 0) {
        fprintf(stderr, "mdc compose: %s: %s\n", model, err.msg);
        goto done;
    }
    if (n_specs > 0 && !imu_raw && imu_cutoff > 0 &&
        !(imu_cutoff < 0.5 * mdc_model_get_config(eng->model)->rate_hz)) {
        fprintf(stderr,
                "mdc compose: --imu-cutoff %g Hz: allowed is above 0 and below half the model "
                "rate (%g Hz)\n",
                imu_cutoff, 0.5 * mdc_model_get_config(eng->model)->rate_hz);
        status = 2;
        goto done;
    }
    for (int k = 0; k < n_clips; k++) {
        /* At the model rate (BVH resampled at the channel level, so bone lengths stay exact);
         * trims then count frames at that rate. */
        int rd = mdc_motion_read_opts(ca[k].path, &ca[k].ro,
                                      mdc_model_get_config(eng->model)->rate_hz, &m[k], &err);
        if (rd < 0) {
            fprintf(stderr, "mdc compose: clip %d: %s\n", k, err.msg);
            if (rd == MDC_ENOTFOUND) status = 2; /* a skeleton nothing maps: input error */
            goto done;
        }
        clips[k] = (mdc_compose_clip_t){m[k], 0, 0};
        if (ca[k].trim &&
            parse_trim(ca[k].trim, m[k], &clips[k].first, &clips[k].count, ca[k].path) < 0) {
            status = 2;
            goto done;
        }
        if (k < n_clips - 1) gaps[k] = (int) (ca[k].gap >= 0 ? ca[k].gap : default_gap);
    }
    if (ca[n_clips - 1].gap >= 0)
        fprintf(stderr, "mdc compose: note: --gap after the last clip has no junction to apply "
                        "to\n");
    mdc_compose_params_t cp = mdc_compose_default_params();
    cp.tp = tp;
    cp.place = place;
    if (mdc_compose_new(eng, clips, n_clips, gaps, &cp, &c, &err) < 0) {
        fprintf(stderr, "mdc compose: %s\n", err.msg);
        goto done;
    }
    /* The output rig, checked before sampling (docs/RIGS.md, "Output on a rig"): the first
     * clip's own by default when it and the output are BVH. */
    if (!rig_spec && mdc_cli_is_bvh(out) && mdc_cli_is_bvh(ca[0].path)) rig_spec = "a";
    if (rig_spec && strcmp(rig_spec, "none")) {
        const char **paths = calloc((size_t) n_clips, sizeof *paths);
        bvhs = calloc((size_t) n_clips, sizeof *bvhs);
        if (!paths || !bvhs) {
            free(paths);
            fprintf(stderr, "mdc compose: out of memory\n");
            goto done;
        }
        int bad = 0;
        if (!mdc_cli_is_bvh(out)) {
            fprintf(stderr,
                    "mdc compose: --rig %s needs a .bvh --out (got %s); pass --rig none "
                    "for JSON or CSV\n",
                    rig_spec, out);
            bad = 2;
        }
        for (int k = 0; k < n_clips && !bad; k++) {
            paths[k] = ca[k].path;
            if (mdc_cli_bvh_open(ca[k].path, &bvhs[k], &err) < 0) {
                fprintf(stderr, "mdc compose: clip %d: %s\n", k, err.msg);
                bad = 1;
            }
        }
        if (!bad && mdc_cli_rig_open("compose", rig_spec, paths, bvhs, n_clips, &rig) != 0) bad = 2;
        free(paths);
        if (bad) {
            status = bad;
            goto done;
        }
    }
    int total_jobs = (n_clips - 1) * tp.n_samples;
    ctx = mdc_ctx_new(eng->model, total_jobs < 64 ? total_jobs : 64);
    if (!ctx) {
        fprintf(stderr, "mdc compose: out of memory for the network context\n");
        goto done;
    }
    double t1 = mdc_cli_now();
    if (mdc_compose_run(eng, ctx, c, on_progress, NULL, NULL, &err) < 0) {
        fprintf(stderr, "mdc compose: sampling failed: %s\n", err.msg);
        goto done;
    }
    double t2 = mdc_cli_now();
    int total = mdc_compose_layout(c, parts), n_parts = 2 * n_clips - 1;
    double rate = mdc_compose_rate(c);
    /* The yardstick for seams, as in mdc eval: the 95th percentile of the frame-to-frame
     * acceleration change inside the input clips themselves. */
    double p95 = 0;
    {
        size_t n_acc = 0;
        for (int k = 0; k < n_clips; k++) n_acc += (size_t) mdc_compose_clip(c, k)->n_frames;
        double *acc = malloc(sizeof(double) * (n_acc + 1));
        if (acc) {
            n_acc = 0;
            for (int k = 0; k < n_clips; k++)
                n_acc += (size_t) mdc_metric_acc_change(mdc_compose_clip(c, k), acc + n_acc);
            p95 = mdc_metric_quantile(acc, n_acc, 0.95);
            free(acc);
        }
    }
    printf("layout ");
    for (int i = 0; i < n_parts; i++) printf("%s%d", i ? "," : "", parts[i]);
    printf("\n");
    for (int s = 0; s < tp.n_samples; s++) {
        char path[4096], ipath[4096], suffix[32] = "";
        if (s > 0) snprintf(suffix, sizeof suffix, "_s%d", s);
        with_suffix(out, suffix, NULL, path, sizeof path);
        mdc_motion_t *res = NULL;
        mdc_seam_stats_t *seams = calloc((size_t) n_clips, sizeof *seams);
        const char **names = calloc((size_t) n_clips, sizeof *names);
        for (int k = 0; names && k < n_clips; k++) names[k] = ca[k].path;
        int wrc = !names || !seams || mdc_compose_result(c, s, &res, &err) < 0 ||
                  mdc_compose_seams(c, res, seams, &err) < 0 ||
                  (!rig.rig && (mdc_motion_write(res, path, &err) < 0 ||
                                mdc_cli_layout_write(path, rate, parts, n_parts, names, &err) < 0));
        free(names);
        if (wrc) {
            fprintf(stderr, "mdc compose: %s: %s\n", path, seams ? err.msg : "out of memory");
            free(seams);
            mdc_motion_free(res);
            goto done;
        }
        if (rig.rig && mdc_cli_rig_write_compose("compose", &rig, c, clips, bvhs, n_clips, s, path,
                                                 s ? NULL : rig_joints, !quiet)) {
            free(seams);
            mdc_motion_free(res);
            goto done;
        }
        double wp = 0, wv = 0, wa = 0;
        for (int k = 0; k < n_clips - 1; k++)
            for (int e = 0; e < 2; e++) {
                wp = fmax(wp, seams[k].pos_jump[e]);
                wv = fmax(wv, seams[k].vel_jump[e]);
                wa = fmax(wa, seams[k].acc_jump[e]);
            }
        printf("%s %s: %d frames (%.2f s) at %g Hz, %d clips, %d junctions; worst seam "
               "jumps pos %.3f m, vel %.2f m/s, acc %.1f m/s^2 (inside the clips: p95 of the "
               "acceleration change %.1f m/s^2)\n",
               rig.rig ? "17-joint motion of" : "wrote", path, total, total / rate, rate, n_clips,
               n_clips - 1, wp, wv, wa, p95);
        if (!quiet)
            for (int k = 0; k < n_clips - 1; k++)
                printf("  junction %d (%s -> %s, gap %d): pos %.3f/%.3f m, vel %.2f/%.2f m/s, "
                       "acc %.1f/%.1f m/s^2\n",
                       k, ca[k].path, ca[k + 1].path, gaps[k], seams[k].pos_jump[0],
                       seams[k].pos_jump[1], seams[k].vel_jump[0], seams[k].vel_jump[1],
                       seams[k].acc_jump[0], seams[k].acc_jump[1]);
        free(seams);
        if (n_specs > 0) {
            mdc_imu_params_t ip = mdc_imu_default_params();
            ip.seed = tp.sample.seed;
            ip.raw = imu_raw;
            ip.cutoff_hz = imu_cutoff;
            mdc_imu_output_t o;
            if (imu_out && s == 0)
                snprintf(ipath, sizeof ipath, "%s", imu_out);
            else if (imu_out)
                with_suffix(imu_out, suffix, NULL, ipath, sizeof ipath);
            else
                with_suffix(out, suffix, "_imu.csv", ipath, sizeof ipath);
            int rc = mdc_imu_synth(res, sensors, n_specs, imu_rate, &ip, &o, &err);
            if (rc == MDC_OK) {
                rc = mdc_imu_write_csv(&o, ipath, &err);
                if (rc == MDC_OK && plot && s == 0)
                    rc = write_plot(&o, parts, n_parts, rate, plot, &err);
                if (rc == MDC_OK)
                    printf("wrote %s: %d sensor(s) x %d samples at %g Hz%s%s\n", ipath, o.n_sensors,
                           o.n_samples, o.rate, plot && s == 0 ? " + " : "",
                           plot && s == 0 ? plot : "");
                mdc_imu_output_close(&o);
            }
            if (rc < 0) {
                fprintf(stderr, "mdc compose: IMU: %s\n", err.msg);
                mdc_motion_free(res);
                goto done;
            }
        }
        mdc_motion_free(res);
    }
    printf("sampling: %d junctions x %d sample(s) batched, %d steps per sample in %.3f s (%d "
           "BLAS threads); load %.3f s\n",
           n_clips - 1, tp.n_samples, mdc_compose_steps_total(c), t2 - t1, threads, t1 - t0);
    status = 0;
done:
    mdc_cli_rig_close(&rig);
    for (int k = 0; bvhs && k < n_clips; k++) mdc_cli_bvh_close(&bvhs[k]);
    free(bvhs);
    mdc_ctx_free(ctx);
    mdc_compose_free(c);
    for (int k = 0; m && k < n_clips; k++) mdc_motion_free(m[k]);
    free(m);
    free(clips);
    free(gaps);
    free(parts);
    free(ca);
    mdc_engine_free(eng);
    return status;
}

MDC_COMMAND(compose, "join many clips into one sequence, every junction generated", run)
