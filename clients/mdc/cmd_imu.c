/*
 * cmd_imu.c - `mdc imu`: virtual IMU recordings from a motion file, as CSV or JSON, with an
 * optional SVG plot of acceleration and angular velocity over time (the paper's figures).
 *
 * The motion is read through mdc_motion_read (BVH through the skeleton mapping, or 17-joint
 * JSON/CSV) at its own rate; the sensors sample at --rate, independently of it (core/imu.h
 * fits splines over the whole motion). --band passes the DCT band limit of a generated part
 * through to the output, so readers know which frequencies the motion cannot contain.
 * The file also registers the "imu" case of `mdc bench` (bench.h).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <strings.h>

#include "bench.h"
#include "cmd.h"
#include "imu.h"
#include "motion.h"
#include "pose_input.h"
#include "readopts.h"
#include "skeleton.h"
#include "transition.h"
#include "imu_plot.h"
#include "svg_plot.h"

#define MAX_SENSORS 32

static void list(void) {
    printf("presets:\n");
    for (int i = 0; i < mdc_imu_hw_preset_count(); i++)
        printf("  %-10s %s\n", mdc_imu_hw_preset_name(i), mdc_imu_hw_preset_summary(i));
    printf("segments (seg=):\n ");
    for (int i = 0; i < MDC_SEG_COUNT; i++) printf(" %s", mdc_imu_segment_name(i));
    printf("\njoints and their default segment:\n");
    for (int j = 0; j < MDC_H36M_JOINTS; j++)
        printf("  %-11s -> %s\n", mdc_h36m_names[j],
               mdc_imu_segment_name(mdc_imu_default_segment(j)));
}

static int parse_list(const char *s, double *v, int min, int max) {
    int n = 0;
    const char *p = s;
    while (*p && n < max) {
        char *end;
        v[n] = strtod(p, &end);
        if (end == p || !isfinite(v[n])) return -1;
        n++;
        p = end;
        if (*p == ',')
            p++;
        else if (*p)
            return -1;
    }
    return *p || n < min ? -1 : n;
}

static int write_json(const mdc_imu_output_t *o, const char *path, mdc_error_t *err) {
    char tmp[4096];
    /* A device or fifo is written in place: a rename over it would replace it. */
    struct stat st;
    int in_place = stat(path, &st) == 0 && !S_ISREG(st.st_mode);
    snprintf(tmp, sizeof tmp, in_place ? "%s" : "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f) return mdc_error_set(err, MDC_EIO, "cannot write %s", tmp);
    fprintf(f, "{\"rate\":%.9g,\"samples\":%d,\"seed\":%llu,\"accel\":\"%s\",", o->rate,
            o->n_samples, (unsigned long long) o->seed,
            o->free_accel ? "free_world" : "specific_force_body");
    if (o->band_limit_hz > 0)
        fprintf(f, "\"band_limit_hz\":%.6g,\"generated_s\":[%.6f,%.6f],", o->band_limit_hz,
                o->gen_t0, o->gen_t1);
    else
        fprintf(f, "\"band_limit_hz\":null,");
    fprintf(f, "\"units\":{\"accel\":\"m/s^2\",\"gyro\":\"rad/s\",\"mag\":\"uT\"},\"sensors\":[");
    static const char *grp[3] = {"accel", "gyro", "mag"};
    for (int s = 0; s < o->n_sensors; s++) {
        fprintf(f, "%s{\"name\":\"%s\",\"preset\":\"%s\"", s ? "," : "", o->names[s],
                o->presets[s]);
        for (int g = 0; g < (o->magnetometer ? 3 : 2); g++) {
            fprintf(f, ",\"%s\":[", grp[g]);
            for (int k = 0; k < o->n_samples; k++) {
                const float *v = mdc_imu_at(o, s, k) + 3 * g;
                fprintf(f, "%s[%.7g,%.7g,%.7g]", k ? "," : "", v[0], v[1], v[2]);
            }
            fputc(']', f);
        }
        if (o->orientation) {
            fputs(",\"quat\":[", f);
            for (int k = 0; k < o->n_samples; k++) {
                const float *q = o->quat + ((size_t) s * o->n_samples + k) * 4;
                fprintf(f, "%s[%.7g,%.7g,%.7g,%.7g]", k ? "," : "", q[0], q[1], q[2], q[3]);
            }
            fputc(']', f);
        }
        fputc('}', f);
    }
    fputs("]}\n", f);
    int bad = ferror(f);
    if (fclose(f) != 0 || bad || (!in_place && rename(tmp, path) != 0)) {
        if (!in_place) remove(tmp);
        return mdc_error_set(err, MDC_EIO, "write to %s failed", path);
    }
    return MDC_OK;
}

static int write_plot(const mdc_imu_output_t *o, const char *in, const char *path,
                      mdc_error_t *err) {
    mdc_svg_panel_t *pan;
    int np;
    int rc0 = mdc_cli_imu_panels(o, &pan, &np, err);
    if (rc0 < 0) return rc0;
    mdc_svg_plot_t plot = {.t0 = 0,
                           .dt = 1.0 / o->rate,
                           .n = o->n_samples,
                           .x_label = "time (s)",
                           .n_panels = np,
                           .panels = pan};
    const char *base = strrchr(in, '/');
    snprintf(plot.title, sizeof plot.title, "Virtual IMU from %s at %g Hz", base ? base + 1 : in,
             o->rate);
    char shade[96];
    if (o->band_limit_hz > 0) {
        plot.shade_t0 = o->gen_t0;
        plot.shade_t1 = o->gen_t1;
        snprintf(shade, sizeof shade, "generated (band limit %.2f Hz)", o->band_limit_hz);
        plot.shade_label = shade;
    }
    int rc = mdc_svg_plot_write(&plot, path, err);
    free(pan);
    return rc;
}

/* The command line: rows point into opt (filled by parse_args); usage() lists them. */
static struct {
    const char *in, *out, *plot;
    const char *specs[MAX_SENSORS];
    int n_specs, quiet, bench, list;
    long skip, seed;
    double rate;
    mdc_imu_params_t p;
    mdc_read_opts_t ro;
    mdc_cli_read_rows_t rr;
} opt;

static int opt_sensor(const char *val, void *user) {
    (void) user;
    if (opt.n_specs == MAX_SENSORS) {
        fprintf(stderr, "mdc imu: at most %d sensors\n", MAX_SENSORS);
        return -1;
    }
    opt.specs[opt.n_specs++] = val;
    return 0;
}

static int opt_cutoff(const char *val, void *flag) {
    return mdc_cli_imu_cutoff("imu", flag, val, &opt.p.cutoff_hz);
}

static int opt_mag_field(const char *val, void *user) {
    (void) user;
    if (parse_list(val, opt.p.mag_field, 3, 3) != 3) {
        fprintf(stderr, "mdc imu: --mag-field: expected X,Y,Z in uT, got '%s'\n", val);
        return -1;
    }
    return 0;
}

static int opt_band(const char *val, void *user) {
    (void) user;
    double b[4];
    int nb = parse_list(val, b, 2, 4);
    if ((nb != 2 && nb != 4) || b[0] < 1 || b[1] < b[0] || b[0] != floor(b[0]) ||
        b[1] != floor(b[1]) || (nb == 4 && (b[2] < 0 || b[3] < 1))) {
        fprintf(stderr,
                "mdc imu: --band: expected K,W or K,W,FIRST,COUNT with "
                "1 <= K <= W, got '%s'\n",
                val);
        return -1;
    }
    opt.p.band.n_coef = (int) b[0];
    opt.p.band.n_window = (int) b[1];
    if (nb == 4) opt.p.band.gen_first = (int) b[2], opt.p.band.gen_count = (int) b[3];
    return 0;
}

static const mdcc_opt_t options[] = {
    MDCC_STRING("--in", "--in FILE", "motion: .bvh, .json, .csv, .npy or .npz (17-joint layout)",
                &opt.in),
    MDCC_FN("--sensor", "--sensor SPEC",
            "JOINT[:PRESET][@key=value]...  e.g. l_wrist:bmi160\n"
            "keys: offset=x,y,z (m, segment frame), rot=ax,ay,az (deg),\n"
            "seg=SEGMENT, name=NAME, temp=C, acc_range=G, gyro_range=DPS",
            opt_sensor, NULL),
    MDCC_STRING("--out", "--out FILE", ".csv (default layout) or .json", &opt.out),
    MDCC_TEXT(NULL, "options:"),
    MDCC_DOUBLE("--rate", "--rate HZ", "sensor rate (default 100), independent of the motion rate",
                &opt.rate, 1.0, 100000.0),
    MDCC_INT64("--seed", "--seed S", "noise seed (default 0)", &opt.seed, 0, 0x7fffffffL),
    MDCC_FLAG("--mag", "--mag", "add magnetometer channels (uT)", &opt.p.magnetometer),
    MDCC_FN("--mag-field", "--mag-field X,Y,Z",
            "Earth field in the world frame, uT (default 0,-36,30)", opt_mag_field, NULL),
    MDCC_FLAG("--free-accel", "--free-accel",
              "world-frame free acceleration (DIP/TransPose) instead of\n"
              "specific force in the sensor frame",
              &opt.p.free_accel),
    MDCC_FLAG("--orientation", "--orientation",
              "also write each sensor's orientation quaternion (w,x,y,z)", &opt.p.orientation),
    MDCC_FN("--imu-cutoff", "--imu-cutoff HZ",
            "derivative estimator cut-off (default: min(6, motion rate/3);\n"
            "above 0, below half the motion's frame rate; --lowpass is\n"
            "the old name)",
            opt_cutoff, "--imu-cutoff"),
    MDCC_FN("--lowpass", NULL, NULL, opt_cutoff, "--lowpass"),
    MDCC_FLAG("--imu-raw", "--imu-raw", "no estimator: differentiate the motion as given",
              &opt.p.raw),
    MDCC_INT64("--skip", "--skip N", "drop the first N frames (CMU BVH: 1, a synthetic T-pose)",
               &opt.skip, 0, 100000000L),
    MDCC_FN("--band", "--band K,W[,FIRST,COUNT]",
            "the motion's generated part: K DCT coefficients over\n"
            "W frames, frames [FIRST, FIRST+COUNT); reported as band limit",
            opt_band, NULL),
    MDCC_STRING("--plot", "--plot FILE.svg",
                "acceleration and angular velocity over time, per sensor", &opt.plot),
    MDCC_FLAG("--quiet", "--quiet", "no summary line", &opt.quiet),
    MDCC_FLAG("--bench", NULL, NULL, &opt.bench),
    MDCC_FLAG("--list", NULL, NULL, &opt.list),
    MDC_CLI_READ_GROUPS(opt.rr),
    MDCC_TEXT(NULL, "  (in mdc imu --rate is the sensor rate: give a position file's rate with\n"
                    "  --in-rate HZ)\n"
                    "Definitions: docs/IMU.md."),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc imu --in MOTION --sensor SPEC [--sensor SPEC ...] --out OUT [options]\n"
               "       mdc imu --bench [--rate HZ]      time 6 sensors on a 10 s clip\n"
               "       mdc imu --list                   presets and segments\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc imu",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s (see mdc imu --help)\n",
    .unknown_last_missing = 1,
};

/* 0 parsed, 1 done (--help or --list printed), -1 usage error (printed). */
static int parse_args(int argc, char **argv) {
    opt.rate = 100.0;
    opt.p = mdc_imu_default_params();
    opt.ro = mdc_read_opts_default();
    mdc_cli_read_rows(&opt.rr, &opt.ro);
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
        if (opt.list) {
            list();
            return 1;
        }
    }
    return 0;
}

static int run_imu(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    if (pr != 0) return pr > 0 ? 0 : 2;
    const char *in = opt.in, *out = opt.out, *plot = opt.plot;
    const char *const *specs = opt.specs;
    int n_specs = opt.n_specs, quiet = opt.quiet, bench = opt.bench;
    long skip = opt.skip, seed = opt.seed;
    double rate = opt.rate;
    mdc_imu_params_t p = opt.p;
    mdc_read_opts_t ro = opt.ro;
    p.seed = (uint64_t) seed;
    mdc_error_t err = {0};
    if (bench) {
        double t = mdc_imu_bench(6, 10.0, 50.0, rate, "bmi160", 5, &err);
        if (t < 0) {
            fprintf(stderr, "mdc imu: %s\n", err.msg);
            return 1;
        }
        printf("imu bench: 6 sensors (bmi160, with magnetometer), 10 s clip at 50 Hz -> %g Hz: "
               "%.3f ms per synthesis (best of 5)\n",
               rate, t * 1e3);
        return 0;
    }
    if (!in || !out || n_specs == 0) {
        fprintf(stderr, "mdc imu: --in, --out and at least one --sensor are required\n");
        usage(stderr);
        return 2;
    }
    mdc_imu_sensor_t sensors[MAX_SENSORS];
    for (int i = 0; i < n_specs; i++)
        if (mdc_imu_sensor_parse(specs[i], &sensors[i], &err) < 0) {
            fprintf(stderr, "mdc imu: --sensor: %s\n", err.msg);
            return 2;
        }
    mdc_motion_t *m = NULL;
    int rc = mdc_motion_read_opts(in, &ro, 0, &m, &err);
    if (rc < 0) {
        fprintf(stderr, "mdc imu: %s\n", err.msg);
        return rc == MDC_ENOTFOUND ? 2 : 1; /* a skeleton nothing maps: input error */
    }
    if (skip > 0) {
        mdc_motion_t *cut =
            skip < m->n_frames ? mdc_motion_slice(m, (int) skip, m->n_frames - (int) skip) : NULL;
        if (!cut) {
            fprintf(stderr, "mdc imu: --skip %ld: %s has only %d frames\n", skip, in, m->n_frames);
            mdc_motion_free(m);
            return 2;
        }
        mdc_motion_free(m);
        m = cut;
    }
    if (p.raw && p.cutoff_hz > 0) {
        fprintf(stderr, "mdc imu: --imu-raw and --imu-cutoff exclude each other\n");
        mdc_motion_free(m);
        return 2;
    }
    if (mdc_cli_imu_check("imu", &p, m) < 0) {
        mdc_motion_free(m);
        return 2;
    }
    mdc_imu_output_t o;
    double t0 = mdc_cli_now();
    rc = mdc_imu_synth(m, sensors, n_specs, rate, &p, &o, &err);
    double dt = mdc_cli_now() - t0;
    if (rc < 0) {
        fprintf(stderr, "mdc imu: %s: %s\n", in, err.msg);
        mdc_motion_free(m);
        return 1;
    }
    const char *ext = strrchr(out, '.');
    if (ext && !strcmp(ext, ".json"))
        rc = write_json(&o, out, &err);
    else
        rc = mdc_imu_write_csv(&o, out, &err);
    if (rc == MDC_OK && plot) rc = write_plot(&o, in, plot, &err);
    if (rc < 0) {
        fprintf(stderr, "mdc imu: %s\n", err.msg);
    } else if (!quiet) {
        char band[64] = "unknown";
        if (o.band_limit_hz > 0) snprintf(band, sizeof band, "%.2f Hz", o.band_limit_hz);
        printf("mdc imu: %d sensor(s) x %d samples at %g Hz from %d frames at %g Hz -> %s%s%s "
               "(synthesis %.2f ms, band limit %s)\n",
               o.n_sensors, o.n_samples, o.rate, m->n_frames, m->rate, out, plot ? " + " : "",
               plot ? plot : "", dt * 1e3, band);
    }
    mdc_imu_output_close(&o);
    mdc_motion_free(m);
    return rc < 0 ? 1 : 0;
}

MDC_COMMAND(imu, "virtual IMU (accelerometer, gyroscope, magnetometer) from a motion", run_imu)

/* `mdc bench --case imu`: the speed criterion, 6 sensors on a 10 s clip. */
static int bench_imu(const mdc_bench_opts_t *o) {
    mdc_error_t err = {0};
    int reps = o->reps > 0 ? o->reps : 20;
    double t100 = mdc_imu_bench(6, 10.0, 50.0, 100.0, "bmi160", reps, &err);
    double t200 = t100 >= 0 ? mdc_imu_bench(6, 10.0, 50.0, 200.0, "bmi160", reps, &err) : -1;
    if (t100 < 0 || t200 < 0) {
        fprintf(stderr, "mdc bench imu: %s\n", err.msg);
        return 1;
    }
    fprintf(o->out,
            "imu: 6 sensors (bmi160 + mag), 10 s at 50 Hz: %.3f ms at 100 Hz, %.3f ms "
            "at 200 Hz (best of %d)\n",
            t100 * 1e3, t200 * 1e3, reps);
    mdc_bench_json(o, "imu",
                   "\"sensors\":6,\"clip_s\":10,\"motion_hz\":50,\"ms_100hz\":%.4f,"
                   "\"ms_200hz\":%.4f",
                   t100 * 1e3, t200 * 1e3);
    return 0;
}
MDC_BENCH_CASE(imu, "virtual IMU: 6 sensors on a 10 s clip (core/imu.h mdc_imu_bench)", bench_imu)

/* `mdc bench --case imu_estimator`: what the derivative estimator costs against the transition
 * whose IMU it smooths, measured in one run: one 90-frame transition (batch 1, the sampler's
 * defaults) with the bundled model (or --model) between two copies of the built-in walking
 * clip, then 6 ideal sensors at 100 Hz over its output with the estimator and raw (best of
 * reps each). The ratio is (t_estimator - t_raw) / t_transition. */
static int bench_imu_estimator(const mdc_bench_opts_t *o) {
    mdc_error_t err = {0};
    const char *path = o->model_path ? o->model_path : "models/default.safetensors";
    mdc_engine_t *eng = NULL;
    if (mdc_engine_load(path, &eng, &err) < 0) {
        fprintf(stderr, "mdc bench imu_estimator: %s: %s (give --model)\n", path, err.msg);
        return 1;
    }
    int status = 1, reps = o->reps > 0 ? o->reps : 20;
    mdc_motion_t *clip = mdc_motion_new(200, MDC_H36M_JOINTS, 50.0), *res = NULL;
    mdc_transition_t *tr = NULL;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 1);
    if (!clip || !ctx) goto done;
    mdc_imu_bench_motion(clip);
    mdc_transition_params_t tp = mdc_transition_default_params();
    tp.gap = 90;
    tp.n_samples = 1;
    double t0 = mdc_cli_now();
    if (mdc_transition_new(eng, clip, clip, &tp, &tr, &err) < 0 ||
        mdc_transition_run(eng, ctx, tr, NULL, NULL, NULL, &err) < 0 ||
        mdc_transition_result(tr, 0, &res, &err) < 0)
        goto done;
    double t_tr = mdc_cli_now() - t0;
    static const char *names[6] = {"l_wrist", "r_wrist", "l_ankle", "r_ankle", "head", "pelvis"};
    mdc_imu_sensor_t s[6];
    for (int i = 0; i < 6; i++) mdc_imu_sensor_parse(names[i], &s[i], NULL);
    double best[2] = {INFINITY, INFINITY};
    for (int r = 0; r < reps; r++)
        for (int raw = 0; raw < 2; raw++) {
            mdc_imu_params_t p = mdc_imu_default_params();
            p.raw = raw;
            mdc_imu_output_t out;
            double t1 = mdc_cli_now();
            if (mdc_imu_synth(res, s, 6, 100.0, &p, &out, &err) < 0) goto done;
            double dt = mdc_cli_now() - t1;
            mdc_imu_output_close(&out);
            if (dt < best[raw]) best[raw] = dt;
        }
    double est = best[0] - best[1];
    fprintf(o->out,
            "imu_estimator: transition (%d frames out, gap 90, batch 1) %.3f s; IMU 6 sensors at "
            "100 Hz: %.3f ms with the estimator, %.3f ms raw (best of %d); estimator %.4f %% "
            "of the transition (bound 1 %%), whole IMU %.4f %%\n",
            res->n_frames, t_tr, best[0] * 1e3, best[1] * 1e3, reps, 100 * est / t_tr,
            100 * best[0] / t_tr);
    mdc_bench_json(o, "imu_estimator",
                   "\"transition_s\":%.4f,\"imu_ms\":%.4f,\"imu_raw_ms\":%.4f,"
                   "\"estimator_pct\":%.5f,\"imu_pct\":%.5f",
                   t_tr, best[0] * 1e3, best[1] * 1e3, 100 * est / t_tr, 100 * best[0] / t_tr);
    status = 0;
done:
    if (status) fprintf(stderr, "mdc bench imu_estimator: %s\n", err.msg[0] ? err.msg : "failed");
    mdc_motion_free(res);
    mdc_motion_free(clip);
    mdc_transition_free(tr);
    mdc_ctx_free(ctx);
    mdc_engine_free(eng);
    return status;
}
MDC_BENCH_CASE(imu_estimator,
               "IMU derivative estimator cost vs one transition's wall time (bundled model)",
               bench_imu_estimator)
