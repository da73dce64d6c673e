/*
 * cmd_quality.c - `mdc quality`: the per-transition quality figures of real motion, and their
 * 95th percentiles, which mdcd compares every transition it generates against.
 *
 * mdcd scores each generated transition with mdc_tquality (core/tquality.h: seam jumps, floor
 * penetration, foot skating) and counts the transitions above the real data's 95th
 * percentile of each figure (docs/SERVER.md, "Quality"). This command is where those
 * percentiles come from: it cuts windows of the model's layout (his known + gap + fut known
 * frames, at the model's rate, through the trainer's dataset reader) out of real clips, calls
 * the same mdc_tquality on each window as if its middle had been generated, and prints the
 * quantiles of each figure over the windows, and the config lines that carry the p95 values
 * (quality_p95_*). Nothing is sampled: the model file gives the rate and the layout only.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "dataset.h"
#include "metrics.h"
#include "opts.h"
#include "transition.h"
#include "tquality.h"

#define MAX_DATA 64
#define N_FIG    6

static const char *const fig_key[N_FIG] = {"seam_pos",    "seam_vel",    "seam_acc",
                                           "floor_depth", "floor_below", "skating"};
static const char *const fig_unit[N_FIG] = {"m", "m/s", "m/s^2", "m", "share", "share"};

/* The command line: rows point into opt (filled by run); usage() lists them. */
static struct {
    const char *model, *data[MAX_DATA];
    int n_data, json, split;
    long his, gap, fut, stride;
} opt = {.split = 2};

static int opt_data(const char *v, void *user) {
    (void) user;
    if (opt.n_data == MAX_DATA) {
        fprintf(stderr, "mdc quality: at most %d --data\n", MAX_DATA);
        return -1;
    }
    opt.data[opt.n_data++] = v;
    return 0;
}

static const char *const split_names[] = {"all", "train", "val", NULL};
static const int split_values[] = {2, MDC_SPLIT_TRAIN, MDC_SPLIT_VAL};

static const mdcc_opt_t options[] = {
    MDCC_STRING("--model", "--model FILE", "model weights: the rate and the default layout",
                &opt.model),
    MDCC_FN("--data", "--data PATH", "BVH/CSV clips: a file or a directory tree (repeatable)",
            opt_data, NULL),
    MDCC_TEXT(NULL, "options:"),
    MDCC_INT64("--his", "--his H", "known frames before the gap (default: the model's t_his)",
               &opt.his, 1, 100000),
    MDCC_INT64("--gap", "--gap N", "frames scored as generated (default: window - his - fut)",
               &opt.gap, 1, MDC_TRANSITION_MAX_GAP),
    MDCC_INT64("--fut", "--fut F", "known frames after the gap (default: the model's t_fut)",
               &opt.fut, 1, 100000),
    MDCC_INT64("--stride", "--stride S", "frames between window starts (default: gap)", &opt.stride,
               1, 100000),
    MDCC_CHOICE("--split", "--split NAME",
                "all (default) | train | val (the trainer's split of the clips)", &opt.split,
                split_names, split_values),
    MDCC_FLAG("--json", "--json", "one JSON object instead of the table", &opt.json),
};

static void usage(FILE *f) {
    fprintf(f,
            "usage: mdc quality --model M --data DIR [--data DIR ...] [options]\n"
            "Quality figures of real motion: each window (his known + gap + fut known frames, at\n"
            "the model's rate) is scored by mdc_tquality as if its gap had been generated; prints\n"
            "the quantiles of each figure and the mdcd config lines of their 95th percentiles.\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc quality",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s: missing value or unknown option\n",
    .unknown = "%s: unknown option %s (--help lists them)\n",
    .unknown_last_missing = 1,
};

static int run(int argc, char **argv) {
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 0;
        }
        if (rc != 0) return 2;
    }
    const char *model = opt.model, *const *data = opt.data;
    int n_data = opt.n_data, json = opt.json, split = opt.split;
    long his = opt.his, gap = opt.gap, fut = opt.fut, stride = opt.stride;
    if (!model || !n_data) {
        usage(stderr);
        return 2;
    }

    mdc_error_t err = {{0}};
    mdc_engine_t *eng = NULL;
    mdc_dataset_t *ds = NULL;
    double *fig[N_FIG] = {0};
    int status = 1;
    if (mdc_engine_load(model, &eng, &err) < 0) {
        fprintf(stderr, "mdc quality: %s: %s\n", model, err.msg);
        return 1;
    }
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    if (!his) his = cfg->t_his;
    if (!fut) fut = cfg->t_fut;
    if (!gap) gap = cfg->window - his - fut;
    if (gap < 1) {
        fprintf(stderr, "mdc quality: --his %ld + --fut %ld leave no gap in the %d-frame window\n",
                his, fut, cfg->window);
        status = 2;
        goto done;
    }
    if (!stride) stride = gap;
    mdc_dataset_params_t dp = mdc_dataset_default_params(cfg);
    if (mdc_dataset_new(&dp, &ds, &err) < 0) {
        fprintf(stderr, "mdc quality: %s\n", err.msg);
        goto done;
    }
    for (int i = 0; i < n_data; i++) {
        int rc = mdc_dataset_add_path(ds, data[i], MDC_SPLIT_AUTO, &err);
        if (rc < 0) {
            fprintf(stderr, "mdc quality: %s\n", err.msg);
            if (rc == MDC_ENOTFOUND) status = 2;
            goto done;
        }
    }
    const long L = his + gap + fut;
    long n_win = 0, n_clips = 0;
    for (int sp = 0; sp < 2; sp++)
        if (split == 2 || split == sp)
            for (int c = 0; c < mdc_dataset_n_clips(ds, sp); c++) {
                int nf = mdc_dataset_clip(ds, sp, c)->n_frames;
                if (nf >= L) n_win += (nf - L) / stride + 1;
            }
    if (n_win == 0) {
        fprintf(stderr,
                "mdc quality: no clip holds a %ld-frame window (his %ld + gap %ld + fut %ld)\n", L,
                his, gap, fut);
        goto done;
    }
    for (int k = 0; k < N_FIG; k++)
        if (!(fig[k] = malloc(sizeof(double) * (size_t) n_win))) {
            fprintf(stderr, "mdc quality: out of memory\n");
            goto done;
        }
    long w = 0;
    for (int sp = 0; sp < 2; sp++)
        if (split == 2 || split == sp)
            for (int c = 0; c < mdc_dataset_n_clips(ds, sp); c++) {
                const mdc_motion_t *clip = mdc_dataset_clip(ds, sp, c);
                n_clips += clip->n_frames >= L;
                for (long s = 0; s + L <= clip->n_frames; s += stride) {
                    mdc_motion_t *win = mdc_motion_slice(clip, (int) s, (int) L);
                    mdc_tquality_t q;
                    int rc = win ? mdc_tquality(win, (int) his, (int) gap, &q) : MDC_ENOMEM;
                    mdc_motion_free(win);
                    if (rc < 0) {
                        fprintf(stderr, "mdc quality: %s\n", mdc_strerror(rc));
                        goto done;
                    }
                    double v[N_FIG] = {q.seam_pos,    q.seam_vel,    q.seam_acc,
                                       q.floor_depth, q.floor_below, q.skating};
                    for (int k = 0; k < N_FIG; k++) fig[k][w] = v[k];
                    w++;
                }
            }
    static const double qs[] = {0.5, 0.9, 0.95, 0.99};
    double res[N_FIG][5];
    for (int k = 0; k < N_FIG; k++) {
        for (int i = 0; i < 4; i++) res[k][i] = mdc_metric_quantile(fig[k], (size_t) w, qs[i]);
        res[k][4] = fig[k][w - 1]; /* mdc_metric_quantile sorted the values */
    }
    const char *sname = split == 2 ? "all" : split == MDC_SPLIT_TRAIN ? "train" : "val";
    if (json) {
        printf("{\"windows\":%ld,\"clips\":%ld,\"split\":\"%s\",\"his\":%ld,\"gap\":%ld,"
               "\"fut\":%ld,\"stride\":%ld,\"rate\":%d",
               w, n_clips, sname, his, gap, fut, stride, cfg->rate_hz);
        for (int k = 0; k < N_FIG; k++)
            printf(",\"%s\":{\"p50\":%.6g,\"p90\":%.6g,\"p95\":%.6g,\"p99\":%.6g,\"max\":%.6g}",
                   fig_key[k], res[k][0], res[k][1], res[k][2], res[k][3], res[k][4]);
        printf("}\n");
    } else {
        printf("# real motion: %ld windows of %ld clips (split %s), his %ld + gap %ld + fut %ld "
               "frames at %d Hz, stride %ld\n",
               w, n_clips, sname, his, gap, fut, cfg->rate_hz, stride);
        printf("# %-12s %-6s %10s %10s %10s %10s %10s\n", "figure", "unit", "p50", "p90", "p95",
               "p99", "max");
        for (int k = 0; k < N_FIG; k++)
            printf("# %-12s %-6s %10.4g %10.4g %10.4g %10.4g %10.4g\n", fig_key[k], fig_unit[k],
                   res[k][0], res[k][1], res[k][2], res[k][3], res[k][4]);
        printf("# mdcd config lines (docs/SERVER.md, \"Quality\"):\n");
        for (int k = 0; k < N_FIG; k++) printf("quality_p95_%s = %.4g\n", fig_key[k], res[k][2]);
    }
    status = 0;
done:
    for (int k = 0; k < N_FIG; k++) free(fig[k]);
    mdc_dataset_free(ds);
    mdc_engine_free(eng);
    return status;
}

MDC_COMMAND(quality,
            "real motion's per-transition quality figures and their 95th percentiles "
            "(mdcd's quality_p95_* keys)",
            run)
