/*
 * cmd_eval.c - `mdc eval`: score transitions on held-out clips against two baselines.
 *
 * Design. Windows of his + gap + fut frames are cut from every clip of the chosen split (the
 * dataset's split by clip key, so `--split val` scores clips training never saw), at
 * starts 0, stride, 2 stride, ... (stride = his as MDC-Net's test windows step by t_his),
 * keeping those that fit; `--windows N` keeps N of them spread evenly. Each window is
 * completed three ways on the same frames: linear interpolation of every joint between the
 * last known and the first known frame; the network with its weights replaced by a freshly
 * initialised model of the same configuration (its zero-initialised output layer gives
 * eps = 0, so this row shows what the sampler and the masking alone produce); and the
 * model under test. The networks get the clip around the gap as `mdc complete` would (at
 * most one window of frames on each side: short gaps use the spare window room for more
 * context, long gaps chain windows inside the engine).
 *
 * Batching: every window of a group contributes K jobs per stage; all jobs of a stage go
 * through one mdc_sample_jobs loop (one network evaluation serves up to --batch jobs of
 * different windows), then every transition of the group advances to its next stage.
 * Windows of one gap have the same number of stages, so the group stays in step.
 *
 * Scores: the generated frames only (the known frames are reproduced bit for bit by the
 * engine, so MDC-Net's extra scored frame, the first known end frame, would be 0 here).
 * Accuracy on the 48-d root-relative pose vector (core/metrics.h), best of K, averaged per
 * window; the multimodal set of a window pools every window evaluated. Transition quality
 * is averaged over windows and samples, except peak jerk and AUJ, which follow FlowMDM on
 * the mean jerk curve. A "ground truth" row scores the real frames with the same quality
 * metrics, and the real data's 95th percentile of the frame-to-frame acceleration change
 * is the yardstick for seam jumps.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "dataset.h"
#include "eval_rig.h"
#include "diffusion.h"
#include "metrics.h"
#include "model.h"
#include "motion.h"
#include "readopts.h"
#include "skeleton.h"
#include "transition.h"

#define MAX_DATA 64
#define MAX_GAPS 32
#define PD       MDC_METRIC_POSE_DIM

static void usage(FILE *f) {
    fprintf(f,
            "usage: mdc eval --model M --data DIR [--data DIR ...] [options]\n"
            "  --model FILE     model weights (.safetensors)\n"
            "  --data PATH      BVH/CSV clips: a file or a directory tree (repeatable)\n"
            "options:\n"
            "  --skeleton MAP   BVH mapping table: built-in name, table file or 'auto'\n"
            "                   (default: the built-in that fits, else automatic; docs/RIGS.md)\n"
            "  --his H          known frames before the gap (default: the model's t_his)\n"
            "  --gap N          generated frames, 1..%d (default: window - his - fut)\n"
            "  --gaps LIST      a sweep: one evaluation per gap (10,30,90,250,1000) and a\n"
            "                   summary table; gaps no clip is long enough for are skipped\n"
            "  --fut F          known frames after the gap (default: the model's t_fut)\n"
            "  --samples K      samples per window, best of K (default 10)\n"
            "  --windows N      score at most N windows, spread evenly (default: all)\n"
            "  --stride S       frames between window starts (default: his)\n"
            "  --steps S        DDIM steps (default 100)\n"
            "  --sampler NAME   ddim (default) | ddpm\n"
            "  --eta E          DDIM eta in [0, 1] (default 0)\n"
            "  --seed S         seed (default 0)\n"
            "  --split NAME     val (default) | train | all\n"
            "  --batch B        jobs per network evaluation (default 64)\n"
            "  --threads T      BLAS threads (default: all cores)\n"
            "  --json           one JSON object per method instead of the tables\n"
            "  --list           print the clips of the split (key, frames) and exit\n"
            "  --rig            write each transition on its clip's own BVH rig and score the\n"
            "                   seams in rotation space (angular velocity/acceleration of every\n"
            "                   joint against the clip's own p95; one gap, 1 sample; docs/RIGS.md)\n"
            "  --no-blend       the network's frames without seam blending (core/transition.h)\n"
            "  --no-bone-fix    the network's bone lengths (default: the clips', transition.h)\n"
            "  --no-foot-fix    no contact-aware foot solve (core/footfix.h)\n"
            "  --quiet          no progress on stderr\n",
            MDC_TRANSITION_MAX_GAP);
}

/* ------------------------------------------------------------------ windows */

typedef struct window {
    const mdc_motion_t *clip; /* owned by the dataset */
    int clip_no;              /* index into the floor table */
    int start;                /* first frame of the window (his frames before the gap) */
} window_t;

/* Ground truth of one window, precomputed so the multimodal sets can look across windows. */
typedef struct truth {
    float *key;     /* (N, 48) last observed pose */
    float *fut;     /* (N, gap, 48) generated-frame pose vectors */
    float *pelvis;  /* (N, gap, 3) */
    double *bones;  /* (N, 17) reference bone lengths */
    double *floor_; /* per clip */
} truth_t;

/* ------------------------------------------------------------------ accumulators */

enum { M_LINEAR, M_ZERO, M_MODEL, M_TRUTH, N_METHODS };

typedef struct score {
    const char *name;
    double apd, ade, fde, mmade, mmfde, pade, pfde; /* sums over windows */
    double bone, skate;                             /* sums over windows x samples */
    double pen_frames, pen_depth;                   /* sums over windows x samples */
    double pen_max;                                 /* deepest ankle below the floor (m) */
    long n_pen;                                     /* transitions with an ankle > 1 cm below */
    double pos[2], vel[2], acc[2];                  /* sums over windows x samples */
    long n_seams_over, n_seams;
    double *jerk; /* (gap + 3) sum of jerk curves */
    long n_win, n_samp;
    double wall;
} score_t;

typedef struct eval {
    int his, gap, fut, K, L;
    double rate;
    int n_win;
    window_t *win;
    truth_t gt;
    double p95;
    mdc_skate_params_t skate;
    score_t sc[N_METHODS];
    /* scratch */
    float *pred, *ppel; /* (K, gap, 48), (K, gap, 3) */
    int *mm_idx;
    const float **mm_gts;
    double *curve;
} eval_t;

/* Floor penetration counts an ankle more than this below the clip's floor (m; issue 16's
 * "never more than 1 cm below the floor"). */
#define PEN_TOL 0.01

/* Scores K finished motions (L frames each) of window w for method s. */
static void score_window(eval_t *e, score_t *s, int w, mdc_motion_t *const *res, int K) {
    const int his = e->his, gap = e->gap;
    for (int k = 0; k < K; k++) {
        mdc_metric_rootrel(res[k], his, gap, e->pred + (size_t) k * gap * PD);
        mdc_metric_pelvis(res[k], his, gap, e->ppel + (size_t) k * gap * 3);
    }
    const float *fut = e->gt.fut + (size_t) w * gap * PD;
    double a, f;
    mdc_metric_de(e->pred, K, fut, gap, PD, &a, &f);
    s->ade += a, s->fde += f;
    s->apd += mdc_metric_apd(e->pred, K, gap, PD);
    int n = mdc_metric_mm_set(e->gt.key, e->n_win, PD, w, 0.5, e->mm_idx);
    for (int i = 0; i < n; i++) e->mm_gts[i] = e->gt.fut + (size_t) e->mm_idx[i] * gap * PD;
    mdc_metric_mm_de(e->pred, K, e->mm_gts, n, gap, PD, &a, &f);
    s->mmade += a, s->mmfde += f;
    mdc_metric_de(e->ppel, K, e->gt.pelvis + (size_t) w * gap * 3, gap, 3, &a, &f);
    s->pade += a, s->pfde += f;
    s->n_win++;
    for (int k = 0; k < K; k++) {
        const mdc_motion_t *m = res[k];
        s->bone += mdc_metric_bone_error(m, his, gap, e->gt.bones + (size_t) w * 17);
        s->skate += mdc_metric_skating(m, his, gap, e->gt.floor_[e->win[w].clip_no], &e->skate);
        double below, depth = mdc_metric_penetration(m, his, gap, e->gt.floor_[e->win[w].clip_no],
                                                     PEN_TOL, &below);
        s->pen_frames += below, s->pen_depth += depth, s->n_pen += depth > PEN_TOL;
        if (depth > s->pen_max) s->pen_max = depth;
        int nj = mdc_metric_jerk_curve(m, his, gap, e->curve);
        for (int i = 0; i < nj; i++) s->jerk[i] += e->curve[i];
        mdc_seam_stats_t st;
        mdc_transition_seams(m, his, gap, &st);
        for (int q = 0; q < 2; q++) {
            s->pos[q] += st.pos_jump[q], s->vel[q] += st.vel_jump[q], s->acc[q] += st.acc_jump[q];
            s->n_seams_over += st.acc_jump[q] > e->p95;
            s->n_seams++;
        }
        s->n_samp++;
    }
}

/* ------------------------------------------------------------------ methods */

static mdc_motion_t *window_motion(const eval_t *e, int w) {
    return mdc_motion_slice(e->win[w].clip, e->win[w].start, e->L);
}

static int run_linear(eval_t *e, score_t *s) {
    for (int w = 0; w < e->n_win; w++) {
        mdc_motion_t *m = window_motion(e, w);
        if (!m) return -1;
        const int a = e->his - 1, b = e->his + e->gap;
        for (int t = e->his; t < b; t++) {
            float u = (float) (t - a) / (float) (b - a);
            for (int j = 0; j < MDC_H36M_JOINTS; j++) {
                const float *p = mdc_motion_at(m, a, j), *q = mdc_motion_at(m, b, j);
                float *o = mdc_motion_at(m, t, j);
                for (int x = 0; x < 3; x++) o[x] = p[x] + u * (q[x] - p[x]);
            }
        }
        score_window(e, s, w, &m, 1);
        mdc_motion_free(m);
    }
    return 0;
}

static void score_truth(eval_t *e, score_t *s) {
    for (int w = 0; w < e->n_win; w++) {
        mdc_motion_t *m = window_motion(e, w);
        if (!m) return;
        score_window(e, s, w, &m, 1);
        mdc_motion_free(m);
    }
}

static int quiet;

static void progress(const char *what, int done, int total, double t) {
    if (quiet) return;
    if (isatty(STDERR_FILENO))
        fprintf(stderr, "\rmdc eval: %s: %d/%d windows, %.1f s%s", what, done, total, t,
                done == total ? "\n" : "");
    else if (done == total)
        fprintf(stderr, "mdc eval: %s: %d windows in %.1f s\n", what, total, t);
}

/* Runs the engine on every window in groups, all jobs of a stage batched together. */
static int run_net(eval_t *e, score_t *s, const mdc_engine_t *eng, mdc_ctx_t *ctx,
                   const mdc_transition_params_t *tp, int group, mdc_error_t *err) {
    const int W = mdc_model_get_config(eng->model)->window;
    const int K = e->K;
    mdc_transition_t **tr = calloc((size_t) group, sizeof *tr);
    mdc_job_t **jobs = calloc((size_t) group * K, sizeof *jobs);
    mdc_motion_t **res = calloc((size_t) K, sizeof *res);
    int rc = MDC_OK;
    double t0 = mdc_cli_now();
    if (!tr || !jobs || !res) {
        rc = mdc_error_set(err, MDC_ENOMEM, "out of memory for %d windows", group);
        goto done;
    }
    for (int w0 = 0; w0 < e->n_win && rc == MDC_OK; w0 += group) {
        int ng = e->n_win - w0 < group ? e->n_win - w0 : group;
        for (int g = 0; g < ng && rc == MDC_OK; g++) {
            const window_t *win = &e->win[w0 + g];
            const int gs = win->start + e->his, ge = gs + e->gap; /* gap frames [gs, ge) */
            int a0 = gs - W > 0 ? gs - W : 0;
            int bn = win->clip->n_frames - ge < W ? win->clip->n_frames - ge : W;
            mdc_motion_t *a = mdc_motion_slice(win->clip, a0, gs - a0);
            mdc_motion_t *b = mdc_motion_slice(win->clip, ge, bn);
            mdc_transition_params_t p = *tp;
            p.sample.seed = tp->sample.seed + (uint64_t) (w0 + g);
            if (!a || !b)
                rc = mdc_error_set(err, MDC_ENOMEM, "out of memory cutting window %d", w0 + g);
            else
                rc = mdc_transition_new(eng, a, b, &p, &tr[g], err);
            mdc_motion_free(a);
            mdc_motion_free(b);
        }
        /* Stages in lockstep: gather, sample, advance. */
        while (rc == MDC_OK) {
            int nj = 0;
            for (int g = 0; g < ng; g++) {
                mdc_job_t **tj;
                int n = mdc_transition_jobs(tr[g], &tj);
                memcpy(jobs + nj, tj, sizeof *jobs * (size_t) n);
                nj += n;
            }
            if (nj == 0) break;
            rc = mdc_sample_jobs(eng->model, ctx, jobs, nj, NULL, NULL, NULL, err);
            for (int g = 0; g < ng && rc == MDC_OK; g++) {
                int r = mdc_transition_next(tr[g], err);
                if (r < 0) rc = r;
            }
        }
        for (int g = 0; g < ng && rc == MDC_OK; g++) {
            for (int k = 0; k < K && rc == MDC_OK; k++)
                rc = mdc_transition_result(tr[g], k, &res[k], err);
            if (rc == MDC_OK) score_window(e, s, w0 + g, res, K);
            for (int k = 0; k < K; k++) mdc_motion_free(res[k]), res[k] = NULL;
        }
        for (int g = 0; g < ng; g++) mdc_transition_free(tr[g]), tr[g] = NULL;
        progress(s->name, w0 + ng, e->n_win, mdc_cli_now() - t0);
    }
done:
    if (tr)
        for (int g = 0; g < group; g++) mdc_transition_free(tr[g]);
    free(tr);
    free(jobs);
    free(res);
    s->wall = mdc_cli_now() - t0;
    return rc;
}

/* ------------------------------------------------------------------ output */

typedef struct summary {
    double apd, ade, fde, mmade, mmfde, pade, pfde, bone, skate, pj, auj;
    double pen_tr, pen_frames, pen_depth, pen_max;
    double pos[2], vel[2], acc[2], over;
} summary_t;

static void summarise(const eval_t *e, const score_t *s, summary_t *o) {
    const double nw = s->n_win ? (double) s->n_win : 1, ns = s->n_samp ? (double) s->n_samp : 1;
    o->apd = s->apd / nw, o->ade = s->ade / nw, o->fde = s->fde / nw;
    o->mmade = s->mmade / nw, o->mmfde = s->mmfde / nw;
    o->pade = s->pade / nw, o->pfde = s->pfde / nw;
    o->bone = s->bone / ns, o->skate = s->skate / ns;
    o->pen_tr = s->n_pen / ns, o->pen_frames = s->pen_frames / ns;
    o->pen_depth = s->pen_depth / ns, o->pen_max = s->pen_max;
    for (int q = 0; q < 2; q++)
        o->pos[q] = s->pos[q] / ns, o->vel[q] = s->vel[q] / ns, o->acc[q] = s->acc[q] / ns;
    o->over = s->n_seams ? (double) s->n_seams_over / s->n_seams : 0;
    /* FlowMDM: peak and area on the mean curves (the ground truth's over the same frames). */
    const int n = e->gap + 3;
    const score_t *g = &e->sc[M_TRUTH];
    double *mc = malloc(sizeof(double) * 2 * n);
    if (!mc) {
        o->pj = o->auj = NAN;
        return;
    }
    for (int i = 0; i < n; i++) {
        mc[i] = s->jerk[i] / ns;
        mc[n + i] = g->jerk[i] / (g->n_samp ? (double) g->n_samp : 1);
    }
    o->pj = mdc_metric_peak(mc, n);
    o->auj = mdc_metric_auj(mc, mc + n, n, e->rate);
    free(mc);
}

/* JSON numbers: non-finite values (a diverging baseline) become null. */
static void jnum(const char *key, double v, int last) {
    if (isfinite(v))
        printf("\"%s\": %.9g%s", key, v, last ? "" : ", ");
    else
        printf("\"%s\": null%s", key, last ? "" : ", ");
}

static void jpair(const char *key, const double *v) {
    printf("\"%s\": [", key);
    for (int q = 0; q < 2; q++) {
        if (isfinite(v[q]))
            printf("%.9g", v[q]);
        else
            printf("null");
        printf(q ? "], " : ", ");
    }
}

static void jstr(const char *key, const char *v) {
    printf("\"%s\": \"", key);
    for (const char *c = v; *c; c++) {
        if (*c == '"' || *c == '\\')
            printf("\\%c", *c);
        else if ((unsigned char) *c < 0x20)
            printf("\\u%04x", *c);
        else
            putchar(*c);
    }
    printf("\", ");
}

static void print_json(const eval_t *e, const char *split, const char *sampler, int steps,
                       double eta, uint64_t seed) {
    for (int mth = 0; mth < N_METHODS; mth++) {
        const score_t *s = &e->sc[mth];
        summary_t o;
        summarise(e, s, &o);
        printf("{");
        jstr("method", s->name);
        jstr("split", split);
        printf("\"windows\": %d, \"samples\": %d, \"his\": %d, \"gap\": %d, \"fut\": %d, "
               "\"sampler\": \"%s\", \"steps\": %d, \"eta\": %g, \"seed\": %llu, "
               "\"rate\": %g, ",
               e->n_win, mth == M_ZERO || mth == M_MODEL ? e->K : 1, e->his, e->gap, e->fut,
               sampler, steps, eta, (unsigned long long) seed, e->rate);
        jnum("apd", o.apd, 0), jnum("ade", o.ade, 0), jnum("fde", o.fde, 0);
        jnum("mmade", o.mmade, 0), jnum("mmfde", o.mmfde, 0);
        jnum("pelvis_ade", o.pade, 0), jnum("pelvis_fde", o.pfde, 0);
        jnum("bone_error_m", o.bone, 0), jnum("foot_skate_ratio", o.skate, 0);
        jnum("floor_below_transitions", o.pen_tr, 0), jnum("floor_below_frames", o.pen_frames, 0);
        jnum("floor_depth_mean_m", o.pen_depth, 0), jnum("floor_depth_max_m", o.pen_max, 0);
        jnum("peak_jerk", o.pj, 0), jnum("auj", o.auj, 0);
        jpair("seam_pos_m", o.pos), jpair("seam_vel_ms", o.vel), jpair("seam_acc_ms2", o.acc);
        jnum("seam_acc_over_p95", o.over, 0);
        jnum("real_acc_change_p95", e->p95, 0);
        jnum("wall_s", s->wall, 1);
        printf("}\n");
    }
}

static void print_tables(const eval_t *e) {
    summary_t o[N_METHODS];
    for (int m = 0; m < N_METHODS; m++) summarise(e, &e->sc[m], &o[m]);
    printf("\naccuracy on the %d generated frames (m; pose vector: 16 joints minus the pelvis, "
           "L2 over 48 values; best of K, mean over windows)\n",
           e->gap);
    printf("%-22s %8s %8s %8s %8s %8s %10s %10s\n", "method", "APD", "ADE", "FDE", "MMADE", "MMFDE",
           "pelvisADE", "pelvisFDE");
    for (int m = 0; m < M_TRUTH; m++)
        printf("%-22.22s %8.4f %8.4f %8.4f %8.4f %8.4f %10.4f %10.4f\n", e->sc[m].name, o[m].apd,
               o[m].ade, o[m].fde, o[m].mmade, o[m].mmfde, o[m].pade, o[m].pfde);
    printf("\ntransition quality (mean over windows and samples; jerk on the mean curve; seams "
           "A|B: jump at the\nfirst and last generated frame in position m, velocity m/s, "
           "acceleration m/s^2)\n");
    printf("%-22s %7s %7s %9s %9s %15s %15s %17s %7s\n", "method", "bone_cm", "skate%", "PJ_m/s3",
           "AUJ_m/s2", "seam_pos", "seam_vel", "seam_acc", ">p95%");
    for (int m = 0; m < N_METHODS; m++) {
        char p[40], v[40], a[40];
        snprintf(p, sizeof p, "%.3f|%.3f", o[m].pos[0], o[m].pos[1]);
        snprintf(v, sizeof v, "%.2f|%.2f", o[m].vel[0], o[m].vel[1]);
        snprintf(a, sizeof a, "%.1f|%.1f", o[m].acc[0], o[m].acc[1]);
        printf("%-22.22s %7.3f %7.2f %9.1f %9.2f %15s %15s %17s %7.1f\n", e->sc[m].name,
               o[m].bone * 100, o[m].skate * 100, o[m].pj, o[m].auj, p, v, a, o[m].over * 100);
    }
    printf("\nfeet in the generated frames (floor: the clip's lowest ankle; below: an ankle more "
           "than 1 cm under it;\ntransitions and frames with one, mean and largest depth of the "
           "deepest ankle)\n");
    printf("%-22s %7s %9s %9s %10s %9s\n", "method", "skate%", "below_tr%", "below_fr%",
           "depth_cm", "max_cm");
    for (int m = 0; m < N_METHODS; m++)
        printf("%-22.22s %7.2f %9.1f %9.2f %10.2f %9.2f\n", e->sc[m].name, o[m].skate * 100,
               o[m].pen_tr * 100, o[m].pen_frames * 100, o[m].pen_depth * 100, o[m].pen_max * 100);
    printf("\nreal motion: 95th percentile of the frame-to-frame acceleration change %.1f m/s^2 "
           "(seams above it: >p95%%)\n",
           e->p95);
    printf("wall time: linear %.2f s, zero model %.2f s, model %.2f s\n", e->sc[M_LINEAR].wall,
           e->sc[M_ZERO].wall, e->sc[M_MODEL].wall);
}

/* ------------------------------------------------------------------ main */

typedef struct opts {
    const char *model, *data[MAX_DATA];
    int n_data;
    long his, fut, samples, windows, stride, steps, seed, batch, threads;
    int sampler; /* mdc_sampler_kind_t */
    double eta;
    long gaps[MAX_GAPS];
    int n_gaps;
    int split; /* MDC_SPLIT_TRAIN, MDC_SPLIT_VAL, or 2 = all */
    const char *split_name;
    int json;
    int no_blend, no_bone_fix, no_foot_fix;
    int list;
    int rig; /* --rig: the clips' own rigs, seams in rotation space (eval_rig.h) */
} opts_t;

static int parse(int argc, char **argv, opts_t *o) {
    memset(o, 0, sizeof *o);
    o->samples = 10, o->steps = 100, o->batch = 64, o->split = MDC_SPLIT_VAL;
    o->split_name = "val";
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 1;
        }
        if (!strcmp(a, "--rig")) {
            o->rig = 1;
            continue;
        }
        if (!strcmp(a, "--json")) {
            o->json = 1;
            continue;
        }
        if (!strcmp(a, "--quiet")) {
            quiet = 1;
            continue;
        }
        if (!strcmp(a, "--no-blend")) {
            o->no_blend = 1;
            continue;
        }
        if (!strcmp(a, "--no-bone-fix")) {
            o->no_bone_fix = 1;
            continue;
        }
        if (!strcmp(a, "--no-foot-fix")) {
            o->no_foot_fix = 1;
            continue;
        }
        if (!strcmp(a, "--list")) {
            o->list = 1;
            continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "mdc eval: %s needs a value\n", a);
            return -1;
        }
        const char *v = argv[++i];
        long *dst = NULL, lo = 1, hi = 1000000;
        if (!strcmp(a, "--skeleton")) {
            if (mdc_cli_skeleton("eval", v) < 0) return -1;
            continue;
        }
        if (!strcmp(a, "--model"))
            o->model = v;
        else if (!strcmp(a, "--data")) {
            if (o->n_data == MAX_DATA) {
                fprintf(stderr, "mdc eval: at most %d --data paths\n", MAX_DATA);
                return -1;
            }
            o->data[o->n_data++] = v;
        } else if (!strcmp(a, "--split")) {
            if (!strcmp(v, "val"))
                o->split = MDC_SPLIT_VAL;
            else if (!strcmp(v, "train"))
                o->split = MDC_SPLIT_TRAIN;
            else if (!strcmp(v, "all"))
                o->split = 2;
            else {
                fprintf(stderr, "mdc eval: --split: expected val, train or all, got '%s'\n", v);
                return -1;
            }
            o->split_name = v;
        } else if (!strcmp(a, "--his"))
            dst = &o->his, hi = 100000;
        else if (!strcmp(a, "--gap")) {
            if (mdc_cli_int("eval", a, v, 1, MDC_TRANSITION_MAX_GAP, &o->gaps[0])) return -1;
            o->n_gaps = 1;
        } else if (!strcmp(a, "--gaps")) {
            /* "10,30,90,250,1000": a sweep, one evaluation per gap */
            char buf[512], *save = NULL;
            snprintf(buf, sizeof buf, "%s", v);
            o->n_gaps = 0;
            for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
                if (o->n_gaps == MAX_GAPS) {
                    fprintf(stderr, "mdc eval: --gaps: at most %d gaps\n", MAX_GAPS);
                    return -1;
                }
                if (mdc_cli_int("eval", a, t, 1, MDC_TRANSITION_MAX_GAP, &o->gaps[o->n_gaps]))
                    return -1;
                o->n_gaps++;
            }
            if (o->n_gaps == 0) {
                fprintf(stderr, "mdc eval: --gaps: expected a list like 10,30,90\n");
                return -1;
            }
        } else if (!strcmp(a, "--fut"))
            dst = &o->fut, hi = 100000;
        else if (!strcmp(a, "--samples"))
            dst = &o->samples, hi = 1024;
        else if (!strcmp(a, "--windows"))
            dst = &o->windows;
        else if (!strcmp(a, "--stride"))
            dst = &o->stride;
        else if (!strcmp(a, "--steps"))
            dst = &o->steps, hi = 100000;
        else if (!strcmp(a, "--eta")) {
            if (mdc_cli_double("eval", a, v, 0, 1, &o->eta)) return -1;
        } else if (!strcmp(a, "--sampler")) {
            if (!strcmp(v, "ddim"))
                o->sampler = MDC_SAMPLER_DDIM;
            else if (!strcmp(v, "ddpm"))
                o->sampler = MDC_SAMPLER_DDPM;
            else {
                fprintf(stderr, "mdc eval: --sampler: expected ddim or ddpm, got '%s'\n", v);
                return -1;
            }
        } else if (!strcmp(a, "--seed"))
            dst = &o->seed, lo = 0, hi = 0x7fffffffL;
        else if (!strcmp(a, "--batch"))
            dst = &o->batch, hi = 4096;
        else if (!strcmp(a, "--threads"))
            dst = &o->threads, hi = 256;
        else {
            fprintf(stderr, "mdc eval: unknown option %s\n", a);
            usage(stderr);
            return -1;
        }
        if (dst && mdc_cli_int("eval", a, v, lo, hi, dst)) return -1;
    }
    if (!o->model || o->n_data == 0) {
        fprintf(stderr, "mdc eval: --model and --data are required\n");
        usage(stderr);
        return -1;
    }
    return 0;
}

static const char *base_name(const char *p) {
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

/* What every gap of a run shares. */
typedef struct setup {
    const opts_t *o;
    const mdc_model_config_t *cfg;
    const mdc_engine_t *eng, *zeng;
    mdc_ctx_t *ctx, *zctx;
    const mdc_motion_t **clips;
    int n_clips;
    const double *floors; /* per clip */
    double p95;
    int his, fut, stride, threads, batch;
    const char *names[N_METHODS];
} setup_t;

/* One sweep row: a gap's summaries. */
typedef struct sweep_row {
    int gap, n_win;
    summary_t s[N_METHODS];
} sweep_row_t;

static void eval_free(eval_t *e) {
    for (int m = 0; m < N_METHODS; m++) free(e->sc[m].jerk);
    free(e->gt.key), free(e->gt.fut), free(e->gt.pelvis), free(e->gt.bones);
    free(e->pred), free(e->ppel), free(e->mm_idx), free(e->mm_gts), free(e->curve);
    free(e->win);
}

/* Cuts the windows of one gap, runs the three methods and prints the result. Returns 0, 1
 * when no window of that length fits (said on stderr), -1 on failure (said on stderr). */
static int eval_gap(const setup_t *S, int gap, int not_first, sweep_row_t *row) {
    const opts_t *o = S->o;
    eval_t e;
    memset(&e, 0, sizeof e);
    mdc_error_t err = {{0}};
    int rc = -1;
    e.his = S->his, e.fut = S->fut, e.gap = gap, e.K = (int) o->samples;
    e.L = e.his + e.gap + e.fut;
    e.rate = S->cfg->rate_hz;
    e.skate = mdc_skate_default_params();
    e.p95 = S->p95;
    e.gt.floor_ = (double *) S->floors;

    /* Every window that fits, then N of them spread evenly. */
    long n_all = 0;
    int n_fit = 0, longest = 0;
    for (int c = 0; c < S->n_clips; c++) {
        int n = S->clips[c]->n_frames;
        if (n > longest) longest = n;
        if (n >= e.L) n_all += (n - e.L) / S->stride + 1, n_fit++;
    }
    if (n_all == 0) {
        fprintf(stderr,
                "mdc eval: no clip of the %s split holds a window of %d frames (%d+%d+%d); "
                "the longest of its %d clips has %d frames at %d Hz\n",
                o->split_name, e.L, e.his, e.gap, e.fut, S->n_clips, longest, S->cfg->rate_hz);
        return 1;
    }
    long n_use = o->windows && o->windows < n_all ? o->windows : n_all;
    if (n_use > 1000000) n_use = 1000000;
    e.win = calloc((size_t) n_use, sizeof *e.win);
    if (!e.win) goto oom;
    {
        /* window idx (in clip order) is kept when it is floor(w * n_all / n_use) */
        long idx = 0;
        int w = 0;
        for (int c = 0; c < S->n_clips && w < n_use; c++) {
            const mdc_motion_t *clip = S->clips[c];
            for (int st = 0; st + e.L <= clip->n_frames && w < n_use; st += S->stride, idx++)
                if (idx == (long) ((double) w * (double) n_all / (double) n_use))
                    e.win[w++] = (window_t){clip, c, st};
        }
        e.n_win = w;
    }

    /* Ground truth tables. */
    e.gt.key = malloc(sizeof(float) * PD * e.n_win);
    e.gt.fut = malloc(sizeof(float) * PD * e.gap * (size_t) e.n_win);
    e.gt.pelvis = malloc(sizeof(float) * 3 * e.gap * (size_t) e.n_win);
    e.gt.bones = malloc(sizeof(double) * 17 * e.n_win);
    e.pred = malloc(sizeof(float) * PD * e.gap * (size_t) e.K);
    e.ppel = malloc(sizeof(float) * 3 * e.gap * (size_t) e.K);
    e.mm_idx = malloc(sizeof(int) * e.n_win);
    e.mm_gts = malloc(sizeof(float *) * e.n_win);
    e.curve = malloc(sizeof(double) * (e.gap + 3));
    if (!e.gt.key || !e.gt.fut || !e.gt.pelvis || !e.gt.bones || !e.pred || !e.ppel || !e.mm_idx ||
        !e.mm_gts || !e.curve)
        goto oom;
    for (int w = 0; w < e.n_win; w++) {
        const window_t *win = &e.win[w];
        mdc_metric_rootrel(win->clip, win->start + e.his - 1, 1, e.gt.key + (size_t) w * PD);
        mdc_metric_rootrel(win->clip, win->start + e.his, e.gap,
                           e.gt.fut + (size_t) w * e.gap * PD);
        mdc_metric_pelvis(win->clip, win->start + e.his, e.gap,
                          e.gt.pelvis + (size_t) w * e.gap * 3);
        mdc_metric_bone_lengths(win->clip, win->start, e.L, e.gt.bones + (size_t) w * 17);
    }
    for (int m = 0; m < N_METHODS; m++) {
        e.sc[m].name = S->names[m];
        e.sc[m].jerk = calloc((size_t) e.gap + 3, sizeof(double));
        if (!e.sc[m].jerk) goto oom;
    }

    if (!o->json || !quiet)
        fprintf(o->json ? stderr : stdout,
                "%smdc eval: %s (%d features, %d Hz, %d-frame window), %s split: %d windows of "
                "%d+%d+%d frames (of %ld that fit, stride %d) from %d of %d clips; K=%d, "
                "%s %ld steps (eta %g), seed %ld, %d BLAS threads\n",
                not_first && !o->json ? "\n" : "", o->model, S->cfg->n_feat, S->cfg->rate_hz,
                S->cfg->window, o->split_name, e.n_win, e.his, e.gap, e.fut, n_all, S->stride,
                n_fit, S->n_clips, e.K, o->sampler == MDC_SAMPLER_DDPM ? "DDPM" : "DDIM", o->steps,
                o->eta, o->seed, S->threads);
    fflush(stdout);

    /* Methods. */
    double t0 = mdc_cli_now();
    score_truth(&e, &e.sc[M_TRUTH]);
    if (run_linear(&e, &e.sc[M_LINEAR]) < 0) goto oom;
    e.sc[M_LINEAR].wall = mdc_cli_now() - t0;
    mdc_transition_params_t tp = mdc_transition_default_params();
    tp.gap = e.gap;
    tp.n_samples = e.K;
    tp.his = e.his;
    tp.fut = e.fut;
    tp.sample.steps = (int) o->steps;
    tp.sample.sampler = o->sampler;
    tp.sample.eta = o->eta;
    tp.sample.seed = (uint64_t) o->seed;
    tp.seam_blend = !o->no_blend;
    tp.bone_fix = !o->no_bone_fix;
    tp.foot_fix = !o->no_foot_fix;
    int group = (int) (4 * S->batch / e.K);
    if (group < 1) group = 1;
    if (run_net(&e, &e.sc[M_ZERO], S->zeng, S->zctx, &tp, group, &err) < 0 ||
        run_net(&e, &e.sc[M_MODEL], S->eng, S->ctx, &tp, group, &err) < 0) {
        fprintf(stderr, "mdc eval: gap %d: %s\n", e.gap, err.msg);
        goto fail;
    }
    if (o->json)
        print_json(&e, o->split_name, o->sampler == MDC_SAMPLER_DDPM ? "ddpm" : "ddim",
                   (int) o->steps, o->eta, (uint64_t) o->seed);
    else
        print_tables(&e);
    fflush(stdout);
    if (row) {
        row->gap = e.gap, row->n_win = e.n_win;
        for (int m = 0; m < N_METHODS; m++) summarise(&e, &e.sc[m], &row->s[m]);
    }
    rc = 0;
    goto fail;
oom:
    fprintf(stderr, "mdc eval: out of memory for gap %d\n", gap);
fail:
    eval_free(&e);
    return rc;
}

static void print_sweep(const sweep_row_t *rows, int n, const setup_t *S) {
    printf("\ngap sweep (%s split, his %d, fut %d, K=%ld, %ld steps; jerk on the mean curve, "
           "seam acceleration A|B in m/s^2, real p95 %.1f)\n",
           S->o->split_name, S->his, S->fut, S->o->samples, S->o->steps, S->p95);
    printf("%6s %7s %-22s %8s %8s %8s %7s %10s %10s %17s %7s\n", "gap", "windows", "method", "ADE",
           "FDE", "MMADE", "skate%", "PJ_m/s3", "AUJ_m/s2", "seam_acc", ">p95%");
    for (int i = 0; i < n; i++)
        for (int m = 0; m < N_METHODS; m++) {
            const summary_t *s = &rows[i].s[m];
            char a[48];
            snprintf(a, sizeof a, "%.1f|%.1f", s->acc[0], s->acc[1]);
            if (m == M_TRUTH)
                printf("%6d %7d %-22.22s %8s %8s %8s %7.2f %10.1f %10.2f %17s %7.1f\n", rows[i].gap,
                       rows[i].n_win, S->names[m], "-", "-", "-", s->skate * 100, s->pj, s->auj, a,
                       s->over * 100);
            else
                printf("%6d %7d %-22.22s %8.4f %8.4f %8.4f %7.2f %10.1f %10.2f %17s %7.1f\n",
                       rows[i].gap, rows[i].n_win, S->names[m], s->ade, s->fde, s->mmade,
                       s->skate * 100, s->pj, s->auj, a, s->over * 100);
        }
}

static int run(int argc, char **argv) {
    opts_t o;
    int pr = parse(argc, argv, &o);
    if (pr) return pr > 0 ? 0 : 2;
    int threads = mdc_cli_set_threads((int) o.threads);

    mdc_error_t err = {{0}};
    mdc_engine_t *eng = NULL, *zeng = NULL;
    mdc_dataset_t *ds = NULL;
    mdc_ctx_t *ctx = NULL, *zctx = NULL;
    const mdc_motion_t **clips = NULL;
    double *acc = NULL, *floors = NULL;
    sweep_row_t *rows = NULL;
    char model_name[96];
    int status = 1, rc;
    setup_t S;
    memset(&S, 0, sizeof S);
    S.o = &o;
    S.threads = threads;
    S.batch = (int) o.batch;

    if (mdc_engine_load(o.model, &eng, &err) < 0) {
        fprintf(stderr, "mdc eval: %s: %s\n", o.model, err.msg);
        goto done;
    }
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    S.cfg = cfg;
    S.his = o.his ? (int) o.his : cfg->t_his;
    S.fut = o.fut ? (int) o.fut : cfg->t_fut;
    if (S.his < 1 || S.fut < 1 || S.his + S.fut > cfg->window - 1) {
        fprintf(stderr,
                "mdc eval: --his %d + --fut %d must leave room in the model's %d-frame window\n",
                S.his, S.fut, cfg->window);
        status = 2;
        goto done;
    }
    if (o.n_gaps == 0) o.gaps[o.n_gaps++] = cfg->window - S.his - S.fut;
    S.stride = o.stride ? (int) o.stride : S.his;

    /* Clips through the dataset, so the split is the trainer's. */
    mdc_dataset_params_t dp = mdc_dataset_default_params(cfg);
    if ((rc = mdc_dataset_new(&dp, &ds, &err)) < 0) {
        fprintf(stderr, "mdc eval: %s\n", err.msg);
        goto done;
    }
    for (int i = 0; i < o.n_data; i++)
        if ((rc = mdc_dataset_add_path(ds, o.data[i], MDC_SPLIT_AUTO, &err)) < 0) {
            fprintf(stderr, "mdc eval: %s\n", err.msg);
            if (rc == MDC_ENOTFOUND) status = 2; /* a skeleton nothing maps: input error */
            goto done;
        }
    int n_clips = 0;
    for (int sp = 0; sp < 2; sp++)
        if (o.split == 2 || o.split == sp) n_clips += mdc_dataset_n_clips(ds, sp);
    clips = calloc((size_t) n_clips + 1, sizeof *clips);
    floors = calloc((size_t) n_clips + 1, sizeof *floors);
    if (!clips || !floors) goto oom;
    n_clips = 0;
    long total_frames = 0;
    for (int sp = 0; sp < 2; sp++)
        if (o.split == 2 || o.split == sp)
            for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++) {
                clips[n_clips] = mdc_dataset_clip(ds, sp, i);
                floors[n_clips] = mdc_metric_floor(clips[n_clips]);
                total_frames += clips[n_clips++]->n_frames;
            }
    if (n_clips == 0) {
        fprintf(stderr,
                "mdc eval: no clip in the %s split (%d clips read; %d shorter than the "
                "model's %d-frame window were left out)\n",
                o.split_name, mdc_dataset_n_clips(ds, 0) + mdc_dataset_n_clips(ds, 1),
                mdc_dataset_n_short(ds), cfg->window);
        goto done;
    }
    S.clips = clips, S.n_clips = n_clips, S.floors = floors;
    if (o.list) {
        for (int sp = 0; sp < 2; sp++)
            if (o.split == 2 || o.split == sp)
                for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++)
                    printf("%s\t%s\t%d\n", sp == MDC_SPLIT_VAL ? "val" : "train",
                           mdc_dataset_clip_key(ds, sp, i), mdc_dataset_clip(ds, sp, i)->n_frames);
        rc = 0;
        status = 0;
        goto done;
    }

    if (o.rig) {
        mdc_transition_params_t rtp = mdc_transition_default_params();
        rtp.gap = (int) o.gaps[0], rtp.his = S.his, rtp.fut = S.fut;
        rtp.sample.steps = (int) o.steps, rtp.sample.sampler = o.sampler, rtp.sample.eta = o.eta;
        rtp.sample.seed = (uint64_t) o.seed;
        rtp.seam_blend = !o.no_blend, rtp.bone_fix = !o.no_bone_fix;
        rtp.foot_fix = !o.no_foot_fix;
        status = mdc_cli_eval_rig(eng, ds, o.data, o.n_data, o.split, &rtp, (int) o.windows,
                                  isatty(STDERR_FILENO) ? 0 : 1);
        goto done;
    }
    /* The yardstick for seams: the real clips' frame-to-frame acceleration change. */
    acc = malloc(sizeof(double) * (size_t) (total_frames + 1));
    if (!acc) goto oom;
    size_t n_acc = 0;
    for (int c = 0; c < n_clips; c++)
        n_acc += (size_t) mdc_metric_acc_change(clips[c], acc + n_acc);
    S.p95 = mdc_metric_quantile(acc, n_acc, 0.95);

    /* The zero model: the same configuration, freshly initialised (zero output layer). */
    mdc_model_t *zm = NULL;
    if ((rc = mdc_model_new(cfg, &zm, &err)) < 0 ||
        (mdc_model_init(zm, (uint64_t) o.seed), rc = mdc_engine_from_model(zm, &zeng, &err)) < 0) {
        mdc_model_free(zm);
        fprintf(stderr, "mdc eval: zero model: %s\n", err.msg);
        goto done;
    }
    /* Contexts for --batch jobs; a group of windows has at least that many (see eval_gap). */
    int cb = (int) o.batch;
    ctx = mdc_ctx_new(eng->model, cb);
    zctx = mdc_ctx_new(zeng->model, cb);
    if (!ctx || !zctx) goto oom;
    S.eng = eng, S.zeng = zeng, S.ctx = ctx, S.zctx = zctx;
    snprintf(model_name, sizeof model_name, "model %s", base_name(o.model));
    S.names[M_LINEAR] = "linear interpolation";
    S.names[M_ZERO] = "zero model (untrained)";
    S.names[M_MODEL] = model_name;
    S.names[M_TRUTH] = "ground truth";

    rows = calloc((size_t) o.n_gaps, sizeof *rows);
    if (!rows) goto oom;
    int n_rows = 0, n_failed = 0;
    for (int g = 0; g < o.n_gaps; g++) {
        rc = eval_gap(&S, (int) o.gaps[g], g > 0, &rows[n_rows]);
        if (rc < 0) goto done;
        if (rc == 0)
            n_rows++;
        else
            n_failed++;
    }
    if (n_rows == 0) goto done;
    if (o.n_gaps > 1 && !o.json) print_sweep(rows, n_rows, &S);
    if (n_failed)
        fprintf(stderr, "mdc eval: %d of %d gaps had no window that fits (skipped)\n", n_failed,
                o.n_gaps);
    status = 0;
    goto done;
oom:
    fprintf(stderr, "mdc eval: out of memory\n");
done:
    mdc_ctx_free(ctx);
    mdc_ctx_free(zctx);
    mdc_engine_free(zeng);
    mdc_engine_free(eng);
    free(rows);
    free(acc);
    free(floors);
    free(clips);
    mdc_dataset_free(ds);
    return status;
}

MDC_COMMAND(eval,
            "score transitions on held-out clips: APD/ADE/FDE/MM*, bones, skating, "
            "jerk, seams; vs linear and zero-model baselines; gap sweeps",
            run)
