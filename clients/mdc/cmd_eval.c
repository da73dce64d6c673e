/*
 * cmd_eval.c - `mdc eval`: score transitions on held-out clips against two baselines.
 *
 * Design. Windows of his + gap + fut frames are cut from every clip of the chosen split (the
 * dataset's split by clip key, so `--split val` scores clips training never saw; the split
 * scheme is the one the model file records, core/dataset.h), at starts 0, stride,
 * 2 stride, ... (stride = his as MDC-Net's test windows step by t_his), keeping those that
 * fit. `--windows N` keeps N of them: one window per clip in a fixed clip order (by a mixed
 * hash of the clip's name, mdc_dataset_key_rank) until N are taken, then a second per clip, and so on, each clip's
 * windows spread over its length; so every gap of a sweep scores the same clips wherever
 * they fit, and a clip too short for a gap is counted and named (--list), never silently
 * dropped. Each window is completed on the same frames by: linear interpolation of every
 * joint between the last known and the first known frame; motion matching (core/mmatch.h:
 * the training-split segment whose ends best match the frames around the gap, placed and
 * blended in, then the same foot solve and pose limits as the model's frames,
 * core/footfix.h and core/poselimits.h, unless --no-foot-fix / --no-limits); the network with its weights replaced by a freshly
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
 * window, beside the per-joint MPJPE (root-relative and world); the multimodal set of a window pools every window evaluated. Transition quality
 * is averaged over windows and samples, except peak jerk and AUJ, which follow FlowMDM on
 * the mean jerk curve. A "ground truth" row scores the real frames with the same quality
 * metrics, and the real data's 95th percentile of the frame-to-frame acceleration change
 * is the yardstick for seam jumps. Poses are judged against the training split's own
 * range (0.5 and 99.5 percentiles of 10 joint angles, core/metrics.h), speed against each
 * clip's own top joint speed (a transition is over when a joint passes 1.25x it).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "dataset.h"
#include "diffusion.h"
#include "eval_report.h"
#include "eval_rig.h"
#include "footfix.h"
#include "metrics.h"
#include "poselimits.h"
#include "mmatch.h"
#include "model.h"
#include "motion.h"
#include "readopts.h"
#include "safetensors.h"
#include "skeleton.h"
#include "transition.h"

#define MAX_DATA 64
#define MAX_GAPS 32
#define PD       MDC_METRIC_POSE_DIM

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
    float *world;   /* (N, gap, 51) every joint, world frame */
} truth_t;

/* ------------------------------------------------------------------ accumulators */

enum { M_LINEAR, M_MMATCH, M_ZERO, M_MODEL, M_TRUTH, N_METHODS };

/* A transition whose joint passes this multiple of the clip's top speed is "over". */
#define SPEED_BOUND 1.25
/* A joint's top speed counts as at least this (m/s): a joint the clip keeps still (the feet
 * of a bow) would otherwise make any movement a large multiple of it. */
#define SPEED_FLOOR 1.0

typedef struct score {
    const char *name;
    double apd, ade, fde, mmade, mmfde, pade, pfde; /* sums over windows */
    double bone, skate;                             /* sums over windows x samples */
    double pen_frames, pen_depth;                   /* sums over windows x samples */
    double pen_max;                                 /* deepest ankle below the floor (m) */
    long n_pen;                                     /* transitions with an ankle > 1 cm below */
    double pos[2], vel[2], acc[2];                  /* sums over windows x samples */
    double mpjpe, gmpjpe;                           /* sums over windows */
    double flt, lift;                               /* sums over windows x samples */
    double ang_out, ang_exc, ang_max, knee_back;    /* sums, except the maxima */
    double elbow_min;                               /* smallest elbow angle (deg) */
    double spd, spd_max;                            /* sum and largest speed ratio */
    long n_spd_over;                                /* samples with a ratio above SPEED_BOUND */
    int run;                                        /* the method was run */
    eval_wres_t *wres;                              /* (n_win) */
    long n_seams_over, n_seams;
    double *jerk; /* (gap + 3) sum of jerk curves */
    long n_win, n_samp;
    double wall;
} score_t;

typedef struct eval {
    int his, gap, fut, K, L;
    int early_steps, early_frames; /* --early (0: the whole window) */
    double rate;
    int n_win;
    window_t *win;
    truth_t gt;
    double p95;
    mdc_skate_params_t skate;
    const mdc_angle_range_t *ang; /* the training split's joint-angle range */
    const double *clip_spd;       /* (clips, 17) each clip's top joint speeds */
    score_t sc[N_METHODS];
    /* scratch */
    float *pred, *ppel, *pw; /* (K, gap, 48), (K, gap, 3), (K, gap, 51) */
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
        memcpy(e->pw + (size_t) k * gap * 51, mdc_motion_at(res[k], his, 0),
               sizeof(float) * 51 * (size_t) gap);
    }
    const float *fut = e->gt.fut + (size_t) w * gap * PD;
    eval_wres_t *wr = &s->wres[w];
    memset(wr, 0, sizeof *wr);
    double a, f;
    mdc_metric_de(e->pred, K, fut, gap, PD, &a, &f);
    s->ade += a, s->fde += f;
    wr->ade = a, wr->fde = f;
    wr->mpjpe = mdc_metric_mpjpe(e->pred, K, fut, gap, 16);
    wr->gmpjpe = mdc_metric_mpjpe(e->pw, K, e->gt.world + (size_t) w * gap * 51, gap, 17);
    s->mpjpe += wr->mpjpe, s->gmpjpe += wr->gmpjpe;
    s->apd += mdc_metric_apd(e->pred, K, gap, PD);
    int n = mdc_metric_mm_set(e->gt.key, e->n_win, PD, w, 0.5, e->mm_idx);
    for (int i = 0; i < n; i++) e->mm_gts[i] = e->gt.fut + (size_t) e->mm_idx[i] * gap * PD;
    mdc_metric_mm_de(e->pred, K, e->mm_gts, n, gap, PD, &a, &f);
    s->mmade += a, s->mmfde += f;
    mdc_metric_de(e->ppel, K, e->gt.pelvis + (size_t) w * gap * 3, gap, 3, &a, &f);
    s->pade += a, s->pfde += f;
    s->n_win++;
    const int cn = e->win[w].clip_no;
    const double fl = e->gt.floor_[cn];
    for (int k = 0; k < K; k++) {
        const mdc_motion_t *m = res[k];
        s->bone += mdc_metric_bone_error(m, his, gap, e->gt.bones + (size_t) w * 17);
        double sk = mdc_metric_skating(m, his, gap, fl, &e->skate);
        s->skate += sk, wr->skate += sk / K;
        double below, depth = mdc_metric_penetration(m, his, gap, fl, PEN_TOL, &below);
        s->pen_frames += below, s->pen_depth += depth, s->n_pen += depth > PEN_TOL;
        wr->below += below / K, wr->depth += depth / K;
        if (depth > s->pen_max) s->pen_max = depth;
        double lift, flt = mdc_metric_float(m, his, gap, fl, e->skate.height, &lift);
        s->flt += flt, s->lift += lift, wr->flt += flt / K, wr->lift += lift / K;
        double amax, aout = mdc_metric_angle_violation(m, his, gap, e->ang, &amax, NULL);
        s->ang_out += aout, s->ang_exc += amax, wr->ang_out += aout / K, wr->ang_max += amax / K;
        if (amax > s->ang_max) s->ang_max = amax;
        double kb = 0;
        for (int t = his; t < his + gap; t++) {
            double ang[MDC_METRIC_N_ANGLES];
            mdc_metric_angles(m, t, ang);
            for (int q = 0; q < 2; q++) {
                if (ang[q] - 180 > kb) kb = ang[q] - 180;
                if (ang[2 + q] < s->elbow_min) s->elbow_min = ang[2 + q];
            }
        }
        s->knee_back = kb > s->knee_back ? kb : s->knee_back;
        wr->knee_back += kb / K;
        double sr = mdc_metric_speed_ratio(m, his, gap, e->clip_spd + (size_t) cn * 17);
        s->spd += sr, s->n_spd_over += sr > SPEED_BOUND;
        if (sr > s->spd_max) s->spd_max = sr;
        wr->spd_ratio += sr / K, wr->spd_over += (sr > SPEED_BOUND) / (double) K;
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
    wr->done = 1;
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

/* Progress within a method: on a terminal one line rewritten, else a line at every tenth of
 * the windows or a minute, whichever comes first, so a log shows a long run moving. */
static void progress(const char *what, int done, int total, double t) {
    static double last_t;
    static int last_tenth;
    if (quiet) return;
    if (done <= 0 || t < last_t) last_t = 0, last_tenth = 0;
    if (isatty(STDERR_FILENO)) {
        fprintf(stderr, "\rmdc eval: %s: %d/%d windows, %.1f s%s", what, done, total, t,
                done == total ? "\n" : "");
        return;
    }
    int tenth = total > 0 ? (int) (10L * done / total) : 10;
    if (done == total) {
        fprintf(stderr, "mdc eval: %s: %d windows in %.1f s\n", what, total, t);
        last_t = 0, last_tenth = 0; /* the next method starts afresh */
        return;
    } else if (tenth > last_tenth || t - last_t >= 60)
        fprintf(stderr, "mdc eval: %s: %d/%d windows, %.1f s, about %.0f s left\n", what, done,
                total, t, done > 0 ? t * (total - done) / done : 0.0);
    else
        return;
    last_t = t, last_tenth = tenth;
}

/* Motion matching: the training split's best segment for every window (one search over all
 * windows), placed and blended into the window's own frames. Returns 0, 1 when the database
 * has no segment for some window (err says why), or -1 with err. */
typedef struct mm_cost {
    double build, search; /* s */
    long n_cand;
} mm_cost_t;

static int run_mmatch(eval_t *e, score_t *s, const mdc_motion_t *const *db, int n_db,
                      const mdc_mmatch_params_t *mp, int foot_fix, int limits, int ctx,
                      mm_cost_t *cost, mdc_error_t *err) {
    double t0 = mdc_cli_now();
    mdc_mmatch_t *mm = NULL;
    int rc = mdc_mmatch_new(db, n_db, e->gap, mp, &mm, err);
    if (rc < 0) return rc == MDC_ENOTFOUND ? 1 : -1;
    cost->build = mdc_cli_now() - t0;
    cost->n_cand = mdc_mmatch_n_candidates(mm);
    const int D = mdc_mmatch_dim();
    float *q = malloc(sizeof(float) * D * (size_t) e->n_win);
    long *best = malloc(sizeof(long) * (size_t) e->n_win);
    mdc_mmatch_exclude_t *ex = malloc(sizeof *ex * (size_t) e->n_win);
    if (!q || !best || !ex) {
        rc = mdc_error_set(err, MDC_ENOMEM, "out of memory for %d motion-matching queries",
                           e->n_win);
        goto done;
    }
    for (int w = 0; w < e->n_win; w++) {
        const window_t *win = &e->win[w];
        int a = win->start + e->his - 1;
        /* from the clip: the frame after B's first is there for fut >= 2 (mmatch.h) */
        mdc_mmatch_query(mm, win->clip, a, q + (size_t) w * D);
        /* never the window's own frames (a clip of the training split is in the database) */
        ex[w] = (mdc_mmatch_exclude_t){win->clip, win->start, win->start + e->L};
    }
    double ts = mdc_cli_now();
    rc = mdc_mmatch_search(mm, q, e->n_win, ex, best, NULL, err);
    cost->search = mdc_cli_now() - ts;
    if (rc < 0) {
        if (rc == MDC_ENOTFOUND) rc = 1; /* the caller skips the method, saying why */
        goto done;
    }
    for (int w = 0; w < e->n_win; w++) {
        mdc_motion_t *m = mdc_motion_slice(e->win[w].clip, e->win[w].start, e->L);
        if (!m) {
            rc = mdc_error_set(err, MDC_ENOMEM, "out of memory");
            goto done;
        }
        if (mdc_mmatch_apply(mm, best[w], m, e->his, e->gap) < 0) {
            mdc_motion_free(m);
            rc = mdc_error_set(err, MDC_ENOMEM, "out of memory placing a motion-matching segment");
            goto done;
        }
        if (foot_fix) {
            /* the model's foot solve (core/footfix.h) on the placed frames, with the context
             * the transition engine gives it: up to ctx frames of the clip on each side */
            const window_t *win = &e->win[w];
            const int gs = win->start + e->his, ge = gs + e->gap;
            const int a0 = gs - ctx > 0 ? gs - ctx : 0;
            const int bn = win->clip->n_frames - ge < ctx ? win->clip->n_frames - ge : ctx;
            mdc_motion_t *ca = mdc_motion_slice(win->clip, a0, gs - a0);
            mdc_motion_t *cb = mdc_motion_slice(win->clip, ge, bn);
            mdc_footfix_params_t fp = mdc_footfix_default_params();
            rc = !ca || !cb ? mdc_error_set(err, MDC_ENOMEM, "out of memory")
                            : mdc_footfix_apply(mdc_motion_at(m, e->his, 0), e->gap, ca, cb, &fp,
                                                NULL, err);
            mdc_motion_free(ca);
            mdc_motion_free(cb);
            if (rc < 0) {
                mdc_motion_free(m);
                goto done;
            }
        }
        if (limits) { /* then the model's pose limits (core/poselimits.h), as the engine does */
            mdc_limits_params_t lp = mdc_limits_default_params();
            mdc_limits_apply(mdc_motion_at(m, e->his, 0), e->gap, &lp, NULL);
        }
        score_window(e, s, w, &m, 1);
        mdc_motion_free(m);
        if ((w + 1) % 64 == 0 || w + 1 == e->n_win)
            progress(s->name, w + 1, e->n_win, mdc_cli_now() - t0);
    }
done:
    free(q), free(best), free(ex);
    mdc_mmatch_free(mm);
    s->wall = mdc_cli_now() - t0;
    return rc < 0 ? -1 : rc;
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
            /* Early frames: every window of the group is at its first stage here; stop at
             * the commit step, commit, then finish (core/transition.h). */
            if (tp->early_steps > 0 && mdc_transition_early_frames(tr[0]) == 0 &&
                !mdc_transition_early_due(tr[0])) {
                rc = mdc_sample_jobs_until(eng->model, ctx, jobs, nj, tp->early_steps, NULL, NULL,
                                           NULL, err);
                for (int g = 0; g < ng && rc == MDC_OK; g++)
                    if (mdc_transition_early_due(tr[g]))
                        rc = mdc_transition_early_commit(tr[g], err);
                if (rc < 0) break;
            }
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
    double mpjpe, gmpjpe, flt, lift, ang_out, ang_exc, ang_max, knee_back, elbow_min;
    double spd, spd_max, spd_over;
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
    o->mpjpe = s->mpjpe / nw, o->gmpjpe = s->gmpjpe / nw;
    o->flt = s->flt / ns, o->lift = s->lift / ns;
    o->ang_out = s->ang_out / ns, o->ang_exc = s->ang_exc / ns, o->ang_max = s->ang_max;
    o->knee_back = s->knee_back, o->elbow_min = s->elbow_min;
    o->spd = s->spd / ns, o->spd_max = s->spd_max, o->spd_over = s->n_spd_over / ns;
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

static void print_json(const eval_t *e, const char *split, const char *scheme,
                       const char *sampler, int steps,
                       double eta, double temperature, uint64_t seed) {
    for (int mth = 0; mth < N_METHODS; mth++) {
        const score_t *s = &e->sc[mth];
        if (!s->run) continue;
        summary_t o;
        summarise(e, s, &o);
        printf("{");
        jstr("method", s->name);
        jstr("split", split);
        jstr("split_scheme", scheme);
        printf("\"windows\": %d, \"samples\": %d, \"his\": %d, \"gap\": %d, \"fut\": %d, "
               "\"sampler\": \"%s\", \"steps\": %d, \"eta\": %g, \"temperature\": %g, "
               "\"seed\": %llu, \"rate\": %g, ",
               e->n_win, mth == M_ZERO || mth == M_MODEL ? e->K : 1, e->his, e->gap, e->fut,
               sampler, steps, eta, temperature, (unsigned long long) seed, e->rate);
        if (e->early_steps > 0)
            printf("\"early_steps\": %d, \"early_frames\": %d, ", e->early_steps, e->early_frames);
        jnum("apd", o.apd, 0), jnum("ade", o.ade, 0), jnum("fde", o.fde, 0);
        jnum("mmade", o.mmade, 0), jnum("mmfde", o.mmfde, 0);
        jnum("pelvis_ade", o.pade, 0), jnum("pelvis_fde", o.pfde, 0);
        jnum("bone_error_m", o.bone, 0), jnum("foot_skate_ratio", o.skate, 0);
        jnum("floor_below_transitions", o.pen_tr, 0), jnum("floor_below_frames", o.pen_frames, 0);
        jnum("floor_depth_mean_m", o.pen_depth, 0), jnum("floor_depth_max_m", o.pen_max, 0);
        jnum("peak_jerk", o.pj, 0), jnum("auj", o.auj, 0);
        jpair("seam_pos_m", o.pos), jpair("seam_vel_ms", o.vel), jpair("seam_acc_ms2", o.acc);
        jnum("seam_acc_over_p95", o.over, 0);
        jnum("mpjpe_m", o.mpjpe, 0), jnum("global_mpjpe_m", o.gmpjpe, 0);
        jnum("float_frames", o.flt, 0), jnum("lift_mean_m", o.lift, 0);
        jnum("angle_out_frames", o.ang_out, 0), jnum("angle_excess_mean_deg", o.ang_exc, 0);
        jnum("angle_excess_max_deg", o.ang_max, 0), jnum("knee_back_max_deg", o.knee_back, 0);
        jnum("elbow_min_deg", o.elbow_min, 0);
        jnum("speed_ratio_mean", o.spd, 0), jnum("speed_ratio_max", o.spd_max, 0);
        jnum("speed_over_1.25", o.spd_over, 0);
        jnum("real_acc_change_p95", e->p95, 0);
        jnum("wall_s", s->wall, 1);
        printf("}\n");
    }
}

static void print_tables(const eval_t *e) {
    summary_t o[N_METHODS];
    for (int m = 0; m < N_METHODS; m++) summarise(e, &e->sc[m], &o[m]);
    printf("\naccuracy on the %d generated frames (m; pose vector: 16 joints minus the pelvis, "
           "L2 over 48 values;\nMPJPE: mean per-joint error of the same 16 root-relative joints, "
           "gMPJPE: of all 17 in the world\nframe, mm; best of K, mean over windows)\n",
           e->gap);
    printf("%-22s %8s %8s %8s %8s %8s %10s %10s %9s %9s\n", "method", "APD", "ADE", "FDE", "MMADE",
           "MMFDE", "pelvisADE", "pelvisFDE", "MPJPE_mm", "gMPJPE_mm");
    for (int m = 0; m < M_TRUTH; m++)
        if (e->sc[m].run)
            printf("%-22.22s %8.4f %8.4f %8.4f %8.4f %8.4f %10.4f %10.4f %9.1f %9.1f\n",
                   e->sc[m].name, o[m].apd, o[m].ade, o[m].fde, o[m].mmade, o[m].mmfde, o[m].pade,
                   o[m].pfde, o[m].mpjpe * 1000, o[m].gmpjpe * 1000);
    printf("\ntransition quality (mean over windows and samples; jerk on the mean curve; seams "
           "A|B: jump at the\nfirst and last generated frame in position m, velocity m/s, "
           "acceleration m/s^2)\n");
    printf("%-22s %7s %7s %9s %9s %15s %15s %17s %7s\n", "method", "bone_cm", "skate%", "PJ_m/s3",
           "AUJ_m/s2", "seam_pos", "seam_vel", "seam_acc", ">p95%");
    for (int m = 0; m < N_METHODS; m++) {
        if (!e->sc[m].run) continue;
        char p[40], v[40], a[40];
        snprintf(p, sizeof p, "%.3f|%.3f", o[m].pos[0], o[m].pos[1]);
        snprintf(v, sizeof v, "%.2f|%.2f", o[m].vel[0], o[m].vel[1]);
        snprintf(a, sizeof a, "%.1f|%.1f", o[m].acc[0], o[m].acc[1]);
        printf("%-22.22s %7.3f %7.2f %9.1f %9.2f %15s %15s %17s %7.1f\n", e->sc[m].name,
               o[m].bone * 100, o[m].skate * 100, o[m].pj, o[m].auj, p, v, a, o[m].over * 100);
    }
    printf("\nfeet in the generated frames (floor: the clip's lowest ankle; below: an ankle more "
           "than 1 cm under it;\ntransitions and frames with one, mean and largest depth of the "
           "deepest ankle; float: frames with\nboth ankles over %.0f cm, lift: the lower ankle's "
           "mean height over the floor)\n",
           e->skate.height * 100);
    printf("%-22s %7s %9s %9s %10s %9s %7s %8s\n", "method", "skate%", "below_tr%", "below_fr%",
           "depth_cm", "max_cm", "float%", "lift_cm");
    for (int m = 0; m < N_METHODS; m++)
        if (e->sc[m].run)
            printf("%-22.22s %7.2f %9.1f %9.2f %10.2f %9.2f %7.2f %8.2f\n", e->sc[m].name,
                   o[m].skate * 100, o[m].pen_tr * 100, o[m].pen_frames * 100,
                   o[m].pen_depth * 100, o[m].pen_max * 100, o[m].flt * 100, o[m].lift * 100);
    printf("\nposes and speed (angles: 10 joint angles against the training split's 0.5-99.5 "
           "percentiles, %ld frames;\nout: frames with one outside, excess: mean and largest "
           "excursion, knee_back: the largest bend past\nstraight, elbow_min: the smallest elbow "
           "angle; speed: the top joint speed over the clip's own top\nspeed (at least 1 m/s), mean and "
           "largest, >1.25x: transitions above 1.25)\n",
           e->ang->n_frames);
    printf("%-22s %7s %8s %8s %10s %10s %8s %8s %8s\n", "method", "out%", "exc_deg", "max_deg",
           "knee_back", "elbow_min", "speed", "max", ">1.25x%");
    for (int m = 0; m < N_METHODS; m++)
        if (e->sc[m].run)
            printf("%-22.22s %7.2f %8.2f %8.1f %10.1f %10.1f %8.2f %8.2f %8.1f\n", e->sc[m].name,
                   o[m].ang_out * 100, o[m].ang_exc, o[m].ang_max, o[m].knee_back, o[m].elbow_min,
                   o[m].spd, o[m].spd_max, o[m].spd_over * 100);
    printf("angle range (deg, training split):");
    for (int i = 0; i < MDC_METRIC_N_ANGLES; i++)
        printf(" %s %.0f-%.0f", mdc_metric_angle_names[i], e->ang->lo[i], e->ang->hi[i]);
    printf("\n\nreal motion: 95th percentile of the frame-to-frame acceleration change %.1f m/s^2 "
           "(seams above it: >p95%%)\n",
           e->p95);
    printf("wall time:");
    for (int m = 0; m < M_TRUTH; m++)
        if (e->sc[m].run) printf("%s %s %.2f s", m ? "," : "", e->sc[m].name, e->sc[m].wall);
    printf("\n");
}

/* ------------------------------------------------------------------ main */

typedef struct opts {
    const char *model, *data[MAX_DATA];
    int n_data;
    long his, fut, samples, windows, stride, steps, seed, batch, threads;
    int sampler; /* mdc_sampler_kind_t */
    double eta, temperature;
    long gaps[MAX_GAPS];
    int n_gaps;
    int split; /* MDC_SPLIT_TRAIN, MDC_SPLIT_VAL, or 2 = all */
    const char *split_name;
    int json;
    int no_blend, no_bone_fix, no_foot_fix, no_limits;
    int list;
    int rig; /* --rig: the clips' own rigs, seams in rotation space (eval_rig.h) */
    int scheme; /* mdc_split_scheme_t, -1: the model file's */
    const char *csv;
    int by_action, no_zero, no_mmatch;
    long mm_stride, mm_blend;
    long early_steps, early_frames, early_level; /* --early K:E[:L], 0:0 = whole window */
} opts_t;

/* The command line: rows point into opt; parse() copies it out. */
static opts_t opt;

static int opt_skeleton(const char *v, void *user) {
    (void) user;
    return mdc_cli_skeleton("eval", v);
}

static int opt_data(const char *v, void *user) {
    (void) user;
    if (opt.n_data == MAX_DATA) {
        fprintf(stderr, "mdc eval: at most %d --data paths\n", MAX_DATA);
        return -1;
    }
    opt.data[opt.n_data++] = v;
    return 0;
}

static int opt_split(const char *v, void *user) {
    (void) user;
    if (!strcmp(v, "val"))
        opt.split = MDC_SPLIT_VAL;
    else if (!strcmp(v, "train"))
        opt.split = MDC_SPLIT_TRAIN;
    else if (!strcmp(v, "all"))
        opt.split = 2;
    else {
        fprintf(stderr, "mdc eval: --split: expected val, train or all, got '%s'\n", v);
        return -1;
    }
    opt.split_name = v;
    return 0;
}

static int opt_scheme(const char *v, void *user) {
    (void) user;
    if ((opt.scheme = mdc_split_scheme_parse(v)) < 0) {
        fprintf(stderr, "mdc eval: --split-scheme: expected stratified or hash, got '%s'\n", v);
        return -1;
    }
    return 0;
}

static int opt_gap(const char *v, void *user) {
    (void) user;
    if (mdc_cli_int("eval", "--gap", v, 1, MDC_TRANSITION_MAX_GAP, &opt.gaps[0])) return -1;
    opt.n_gaps = 1;
    return 0;
}

/* "10,30,90,250,1000": a sweep, one evaluation per gap */
static int opt_gaps(const char *v, void *user) {
    (void) user;
    char buf[512], *save = NULL;
    snprintf(buf, sizeof buf, "%s", v);
    opt.n_gaps = 0;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        if (opt.n_gaps == MAX_GAPS) {
            fprintf(stderr, "mdc eval: --gaps: at most %d gaps\n", MAX_GAPS);
            return -1;
        }
        if (mdc_cli_int("eval", "--gaps", t, 1, MDC_TRANSITION_MAX_GAP, &opt.gaps[opt.n_gaps]))
            return -1;
        opt.n_gaps++;
    }
    if (opt.n_gaps == 0) {
        fprintf(stderr, "mdc eval: --gaps: expected a list like 10,30,90\n");
        return -1;
    }
    return 0;
}

/* "10:20": commit 20 gap frames after 10 sampler steps; "10:20:300": the first 10 steps
 * reach level 300 of 1000 (0: even steps) */
static int opt_early(const char *v, void *user) {
    (void) user;
    char buf[64], *colon;
    snprintf(buf, sizeof buf, "%s", v);
    if (!(colon = strchr(buf, ':'))) {
        fprintf(stderr, "mdc eval: --early: expected STEPS:FRAMES such as 10:20, got '%s'\n", v);
        return -1;
    }
    *colon = 0;
    char *lev = strchr(colon + 1, ':');
    if (lev) *lev++ = 0;
    opt.early_level = MDC_EARLY_LEVEL;
    if (mdc_cli_int("eval", "--early", buf, 1, 100000, &opt.early_steps) ||
        mdc_cli_int("eval", "--early", colon + 1, 1, MDC_TRANSITION_MAX_GAP, &opt.early_frames) ||
        (lev && mdc_cli_int("eval", "--early", lev, 0, 100000, &opt.early_level)))
        return -1;
    return 0;
}

static const char *const sampler_names[] = {"ddim", "ddpm", NULL};
static const int sampler_values[] = {MDC_SAMPLER_DDIM, MDC_SAMPLER_DDPM};

static const mdcc_opt_t options[] = {
    MDCC_STRING("--model", "--model FILE", "model weights (.safetensors)", &opt.model),
    MDCC_FN("--data", "--data PATH", "BVH/CSV clips: a file or a directory tree (repeatable)",
            opt_data, NULL),
    MDCC_TEXT(NULL, "options:"),
    MDCC_FN("--skeleton", "--skeleton MAP",
            "BVH mapping table: built-in name, table file or 'auto'\n"
            "(default: the built-in that fits, else automatic; docs/RIGS.md)",
            opt_skeleton, NULL),
    MDCC_INT64("--his", "--his H", "known frames before the gap (default: the model's t_his)",
               &opt.his, 1, 100000),
    MDCC_FN(
        "--gap", "--gap N",
        "generated frames, 1.." MDCC_STR(MDC_TRANSITION_MAX_GAP) " (default: window - his - fut)",
        opt_gap, NULL),
    MDCC_FN("--gaps", "--gaps LIST",
            "a sweep: one evaluation per gap (10,30,90,250,1000) and a\n"
            "summary table; gaps no clip is long enough for are skipped",
            opt_gaps, NULL),
    MDCC_INT64("--fut", "--fut F", "known frames after the gap (default: the model's t_fut)",
               &opt.fut, 1, 100000),
    MDCC_INT64("--samples", "--samples K", "samples per window, best of K (default 10)",
               &opt.samples, 1, 1024),
    MDCC_INT64("--windows", "--windows N", "score at most N windows, spread evenly (default: all)",
               &opt.windows, 1, 1000000),
    MDCC_INT64("--stride", "--stride S", "frames between window starts (default: his)", &opt.stride,
               1, 1000000),
    MDCC_INT64("--steps", "--steps S", "DDIM steps (default 50)", &opt.steps, 1, 100000),
    MDCC_CHOICE("--sampler", "--sampler NAME", "ddim (default) | ddpm", &opt.sampler, sampler_names,
                sampler_values),
    MDCC_DOUBLE("--eta", "--eta E", "DDIM eta in [0, 1] (default 0)", &opt.eta, 0, 1),
    MDCC_DOUBLE("--temperature", "--temperature T",
                "scale of the initial noise in [0, 2] (default " MDCC_STR(
                    MDC_TRANSITION_TEMPERATURE) "; 1: the model's prior)",
                &opt.temperature, 0, 2),
    MDCC_INT64("--seed", "--seed S", "seed (default 0)", &opt.seed, 0, 0x7fffffffL),
    MDCC_FN("--split", "--split NAME", "val (default) | train | all", opt_split, NULL),
    MDCC_FN("--split-scheme", "--split-scheme S",
            "stratified | hash: how clips were split (default: the model\n"
            "file's train.split; hash when it has none, as the bundled model)",
            opt_scheme, NULL),
    MDCC_STRING("--csv", "--csv PREFIX",
                "also write PREFIX.windows.csv and PREFIX.clips.csv (every\n"
                "method's figures per window and per clip; the folder must exist)",
                &opt.csv),
    MDCC_FLAG("--by-action", "--by-action", "a table per action (the clip's source and action)",
              &opt.by_action),
    MDCC_FLAG("--no-zero", "--no-zero", "skip the zero-model baseline (halves the network time)",
              &opt.no_zero),
    MDCC_FLAG("--no-mmatch", "--no-mmatch", "skip the motion-matching baseline", &opt.no_mmatch),
    MDCC_INT64("--mm-stride", "--mm-stride N",
               "frames between motion-matching candidates (default 2)", &opt.mm_stride, 1, 1000),
    MDCC_INT64("--mm-blend", "--mm-blend N",
               "motion-matching crossfade frames at each seam (default 10);\n"
               "its frames get the model's foot solve and pose limits unless\n"
               "--no-foot-fix / --no-limits",
               &opt.mm_blend, 0, 1000),
    MDCC_INT64("--batch", "--batch B", "jobs per network evaluation (default 64)", &opt.batch, 1,
               4096),
    MDCC_INT64("--threads", "--threads T", "BLAS threads (default: all cores)", &opt.threads, 1,
               256),
    MDCC_FLAG("--json", "--json", "one JSON object per method instead of the tables", &opt.json),
    MDCC_FLAG("--list", "--list",
              "print the clips of the split (split, stratum, name, key, frames,\n"
              "gaps they fit), the clips too short for the model, and exit",
              &opt.list),
    MDCC_FLAG("--rig", "--rig",
              "write each transition on its clip's own BVH rig and score the\n"
              "seams in rotation space (angular velocity/acceleration of every\n"
              "joint against the clip's own p95; one gap, 1 sample; docs/RIGS.md)",
              &opt.rig),
    MDCC_FLAG("--no-blend", "--no-blend",
              "the network's frames without seam blending (core/transition.h)", &opt.no_blend),
    MDCC_FLAG("--no-bone-fix", "--no-bone-fix",
              "the network's bone lengths (default: the clips', transition.h)", &opt.no_bone_fix),
    MDCC_FLAG("--no-foot-fix", "--no-foot-fix", "no contact-aware foot solve (core/footfix.h)",
              &opt.no_foot_fix),
    MDCC_FLAG("--no-limits", "--no-limits",
              "no pose limits: backward knees, folded elbows (core/poselimits.h)", &opt.no_limits),
    MDCC_FN("--early", "--early K:E[:L]",
            "early frames: commit the first E gap frames after K steps (reaching noise level L "
            "of 1000, default " MDCC_STR(
                MDC_EARLY_LEVEL) "; 0: even steps), then finish around "
                                 "them (core/transition.h; default: the whole window)",
            opt_early, NULL),
    MDCC_FLAG("--quiet", "--quiet", "no progress on stderr", &quiet),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc eval --model M --data DIR [--data DIR ...] [options]\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc eval",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s\n",
    .unknown_last_missing = 1,
    .usage = usage,
};

/* 0 parsed into *o, 1 --help printed, -1 usage error (printed). */
static int parse(int argc, char **argv, opts_t *o) {
    memset(&opt, 0, sizeof opt);
    opt.samples = 10, opt.steps = 50, opt.batch = 64, opt.split = MDC_SPLIT_VAL;
    opt.temperature = MDC_TRANSITION_TEMPERATURE;
    opt.split_name = "val";
    opt.scheme = -1, opt.mm_stride = 2, opt.mm_blend = 10;
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
    }
    if (!opt.model || opt.n_data == 0) {
        fprintf(stderr, "mdc eval: --model and --data are required\n");
        usage(stderr);
        return -1;
    }
    *o = opt;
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
    const double *clip_spd; /* (n_clips, 17) */
    const char **clip_name, **clip_group; /* per clip */
    const uint64_t *prio;   /* per clip: the order --windows takes clips in */
    const mdc_motion_t *const *db; /* the training split, for motion matching */
    int n_db;
    mdc_angle_range_t ang;
    FILE *csv_w, *csv_c;
    double p95;
    int his, fut, stride, threads, batch;
    const char *names[N_METHODS];
} setup_t;

/* One sweep row: a gap's summaries. */
typedef struct sweep_row {
    int gap, n_win, n_clips;
    int run[N_METHODS];
    summary_t s[N_METHODS];
} sweep_row_t;

static void eval_free(eval_t *e) {
    for (int m = 0; m < N_METHODS; m++) free(e->sc[m].jerk), free(e->sc[m].wres);
    free(e->gt.key), free(e->gt.fut), free(e->gt.pelvis), free(e->gt.bones), free(e->gt.world);
    free(e->pred), free(e->ppel), free(e->pw), free(e->mm_idx), free(e->mm_gts), free(e->curve);
    free(e->win);
}

/* Windows of one gap (see the design note): every window of every clip that fits, or with
 * max_win > 0 at most that many, taken a clip at a time in the clips' priority order. Fills
 * e->win (clip order) and e->n_win; returns the number of windows that fit in all (0: none). */
static long pick_windows(const setup_t *S, eval_t *e, long max_win, int *n_fit) {
    long n_all = 0;
    *n_fit = 0;
    int *nst = calloc((size_t) S->n_clips + 1, sizeof *nst), *take = NULL, *ord = NULL;
    if (!nst) return -1;
    for (int c = 0; c < S->n_clips; c++) {
        int n = S->clips[c]->n_frames;
        if (n >= e->L) nst[c] = (n - e->L) / S->stride + 1, n_all += nst[c], (*n_fit)++;
    }
    long n_use = max_win && max_win < n_all ? max_win : n_all;
    if (n_use > 1000000) n_use = 1000000;
    take = calloc((size_t) S->n_clips + 1, sizeof *take);
    ord = malloc(sizeof *ord * ((size_t) S->n_clips + 1));
    e->win = calloc((size_t) n_use + 1, sizeof *e->win);
    if (!take || !ord || !e->win) {
        free(nst), free(take), free(ord);
        return -1;
    }
    if (n_use == n_all) {
        memcpy(take, nst, sizeof *take * (size_t) S->n_clips);
    } else {
        /* clips that fit, by priority; one more window per clip per round */
        int no = 0;
        for (int c = 0; c < S->n_clips; c++)
            if (nst[c]) ord[no++] = c;
        for (int i = 1; i < no; i++) /* insertion sort by (prio, index): stable, small n */
            for (int k = i; k > 0 && S->prio[ord[k]] < S->prio[ord[k - 1]]; k--) {
                int t = ord[k];
                ord[k] = ord[k - 1], ord[k - 1] = t;
            }
        long got = 0;
        while (got < n_use)
            for (int i = 0; i < no && got < n_use; i++)
                if (take[ord[i]] < nst[ord[i]]) take[ord[i]]++, got++;
    }
    int w = 0;
    for (int c = 0; c < S->n_clips; c++)
        for (int i = 0; i < take[c]; i++) {
            /* the i-th of take[c] windows, spread over the clip's nst[c] starts */
            int k = take[c] == nst[c] ? i : (int) (((double) i + 0.5) * nst[c] / take[c]);
            e->win[w++] = (window_t){S->clips[c], c, k * S->stride};
        }
    e->n_win = w;
    free(nst), free(take), free(ord);
    return n_all;
}

/* Cuts the windows of one gap, runs the methods and prints the result. Returns 0, 1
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
    e.ang = &S->ang;
    e.clip_spd = S->clip_spd;

    int n_fit = 0, longest = 0;
    for (int c = 0; c < S->n_clips; c++)
        if (S->clips[c]->n_frames > longest) longest = S->clips[c]->n_frames;
    long n_all = pick_windows(S, &e, o->windows, &n_fit);
    if (n_all < 0) goto oom;
    if (n_all == 0) {
        fprintf(stderr,
                "mdc eval: no clip of the %s split holds a window of %d frames (%d+%d+%d); "
                "the longest of its %d clips has %d frames at %d Hz\n",
                o->split_name, e.L, e.his, e.gap, e.fut, S->n_clips, longest, S->cfg->rate_hz);
        free(e.win);
        return 1;
    }
    int n_used = 0;
    for (int w = 0; w < e.n_win; w++) n_used += w == 0 || e.win[w].clip_no != e.win[w - 1].clip_no;

    /* Ground truth tables. */
    e.gt.key = malloc(sizeof(float) * PD * e.n_win);
    e.gt.fut = malloc(sizeof(float) * PD * e.gap * (size_t) e.n_win);
    e.gt.pelvis = malloc(sizeof(float) * 3 * e.gap * (size_t) e.n_win);
    e.gt.world = malloc(sizeof(float) * 51 * e.gap * (size_t) e.n_win);
    e.gt.bones = malloc(sizeof(double) * 17 * e.n_win);
    e.pred = malloc(sizeof(float) * PD * e.gap * (size_t) e.K);
    e.ppel = malloc(sizeof(float) * 3 * e.gap * (size_t) e.K);
    e.pw = malloc(sizeof(float) * 51 * e.gap * (size_t) e.K);
    e.mm_idx = malloc(sizeof(int) * e.n_win);
    e.mm_gts = malloc(sizeof(float *) * e.n_win);
    e.curve = malloc(sizeof(double) * (e.gap + 3));
    if (!e.gt.key || !e.gt.fut || !e.gt.pelvis || !e.gt.world || !e.gt.bones || !e.pred ||
        !e.ppel || !e.pw || !e.mm_idx || !e.mm_gts || !e.curve)
        goto oom;
    for (int w = 0; w < e.n_win; w++) {
        const window_t *win = &e.win[w];
        mdc_metric_rootrel(win->clip, win->start + e.his - 1, 1, e.gt.key + (size_t) w * PD);
        mdc_metric_rootrel(win->clip, win->start + e.his, e.gap,
                           e.gt.fut + (size_t) w * e.gap * PD);
        mdc_metric_pelvis(win->clip, win->start + e.his, e.gap,
                          e.gt.pelvis + (size_t) w * e.gap * 3);
        memcpy(e.gt.world + (size_t) w * e.gap * 51, mdc_motion_at(win->clip, win->start + e.his, 0),
               sizeof(float) * 51 * (size_t) e.gap);
        mdc_metric_bone_lengths(win->clip, win->start, e.L, e.gt.bones + (size_t) w * 17);
    }
    for (int m = 0; m < N_METHODS; m++) {
        e.sc[m].name = S->names[m];
        e.sc[m].elbow_min = 360;
        e.sc[m].jerk = calloc((size_t) e.gap + 3, sizeof(double));
        e.sc[m].wres = calloc((size_t) e.n_win, sizeof *e.sc[m].wres);
        if (!e.sc[m].jerk || !e.sc[m].wres) goto oom;
    }

    if (!o->json || !quiet)
        fprintf(o->json ? stderr : stdout,
                "%smdc eval: %s (%d features, %d Hz, %d-frame window), %s split (%s scheme): %d "
                "windows of %d+%d+%d frames (of %ld that fit, stride %d) from %d of the %d clips "
                "that fit (%d of %d clips too short: --list names them); K=%d, %s %ld steps "
                "(eta %g, temperature %g), seed %ld, %d BLAS threads\n",
                not_first && !o->json ? "\n" : "", o->model, S->cfg->n_feat, S->cfg->rate_hz,
                S->cfg->window, o->split_name, mdc_split_scheme_name(o->scheme), e.n_win, e.his,
                e.gap, e.fut, n_all, S->stride, n_used, n_fit, S->n_clips - n_fit, S->n_clips, e.K,
                o->sampler == MDC_SAMPLER_DDPM ? "DDPM" : "DDIM", o->steps, o->eta,
                o->temperature, o->seed, S->threads);
    fflush(stdout);

    /* Methods. */
    double t0 = mdc_cli_now();
    score_truth(&e, &e.sc[M_TRUTH]);
    e.sc[M_TRUTH].run = 1;
    if (run_linear(&e, &e.sc[M_LINEAR]) < 0) goto oom;
    e.sc[M_LINEAR].wall = mdc_cli_now() - t0;
    e.sc[M_LINEAR].run = 1;
    if (!o->no_mmatch) {
        mdc_mmatch_params_t mp = mdc_mmatch_default_params();
        mp.stride = (int) o->mm_stride, mp.blend = (int) o->mm_blend;
        mm_cost_t mc = {0, 0, 0};
        int mr = run_mmatch(&e, &e.sc[M_MMATCH], S->db, S->n_db, &mp, !o->no_foot_fix,
                            !o->no_limits, S->cfg->window, &mc, &err);
        if (mr < 0) {
            fprintf(stderr, "mdc eval: gap %d: %s\n", e.gap, err.msg);
            goto fail;
        }
        if (mr > 0) {
            memset(e.sc[M_MMATCH].wres, 0, sizeof(eval_wres_t) * (size_t) e.n_win);
            fprintf(stderr, "mdc eval: gap %d: no motion-matching row: %s\n", e.gap, err.msg);
        }
        e.sc[M_MMATCH].run = mr == 0;
        if (!quiet && mr == 0)
            fprintf(stderr,
                    "mdc eval: motion matching: %d training clips, %ld candidates (stride %d, "
                    "%d features), blend %d frames, foot solve %s: index %.2f s, search of %d "
                    "windows %.3f s (%.2f ms each), placing and scoring %.2f s\n",
                    S->n_db, mc.n_cand, mp.stride, mdc_mmatch_dim(), mp.blend,
                    o->no_foot_fix ? "off" : "on", mc.build, e.n_win,
                    mc.search, 1e3 * mc.search / e.n_win, e.sc[M_MMATCH].wall - mc.build - mc.search);
    }
    mdc_transition_params_t tp = mdc_transition_default_params();
    tp.gap = e.gap;
    tp.n_samples = e.K;
    tp.his = e.his;
    tp.fut = e.fut;
    tp.sample.steps = (int) o->steps;
    tp.sample.sampler = o->sampler;
    tp.sample.eta = o->eta;
    tp.sample.temperature = o->temperature;
    tp.sample.seed = (uint64_t) o->seed;
    tp.seam_blend = !o->no_blend;
    tp.bone_fix = !o->no_bone_fix;
    tp.foot_fix = !o->no_foot_fix;
    tp.limits = !o->no_limits;
    tp.early_steps = e.early_steps = (int) o->early_steps;
    tp.early_frames = e.early_frames = (int) o->early_frames;
    tp.early_level = (int) o->early_level;
    if (tp.early_steps > 0 && !o->json)
        printf("early frames: the first %d gap frames committed after %d of %d steps (level %d "
               "of 1000)\n",
               tp.early_frames, tp.early_steps, (int) o->steps, tp.early_level);
    int group = (int) (4 * S->batch / e.K);
    if (group < 1) group = 1;
    if (!o->no_zero) {
        if (run_net(&e, &e.sc[M_ZERO], S->zeng, S->zctx, &tp, group, &err) < 0) {
            fprintf(stderr, "mdc eval: gap %d: %s\n", e.gap, err.msg);
            goto fail;
        }
        e.sc[M_ZERO].run = 1;
    }
    if (run_net(&e, &e.sc[M_MODEL], S->eng, S->ctx, &tp, group, &err) < 0) {
        fprintf(stderr, "mdc eval: gap %d: %s\n", e.gap, err.msg);
        goto fail;
    }
    e.sc[M_MODEL].run = 1;
    if (o->json)
        print_json(&e, o->split_name, mdc_split_scheme_name(o->scheme),
                   o->sampler == MDC_SAMPLER_DDPM ? "ddpm" : "ddim",
                   (int) o->steps, o->eta, o->temperature, (uint64_t) o->seed);
    else
        print_tables(&e);
    if (o->csv || o->by_action) {
        const char *mn[N_METHODS];
        eval_wres_t *res[N_METHODS];
        int *wc = malloc(sizeof(int) * (size_t) e.n_win), *ws = malloc(sizeof(int) * (size_t) e.n_win);
        if (!wc || !ws) {
            free(wc), free(ws);
            goto oom;
        }
        for (int w = 0; w < e.n_win; w++) wc[w] = e.win[w].clip_no, ws[w] = e.win[w].start;
        for (int m = 0; m < N_METHODS; m++)
            mn[m] = e.sc[m].run ? e.sc[m].name : NULL, res[m] = e.sc[m].run ? e.sc[m].wres : NULL;
        eval_report_t r = {e.gap, e.his, e.fut, e.n_win, N_METHODS, mn, wc, ws,
                           S->clip_name, S->clip_group, S->n_clips, res};
        if (o->csv) mdc_cli_eval_csv_rows(S->csv_w, S->csv_c, &r);
        if (o->by_action && !o->json) mdc_cli_eval_by_group(&r);
        free(wc), free(ws);
    }
    fflush(stdout);
    if (row) {
        row->gap = e.gap, row->n_win = e.n_win, row->n_clips = n_used;
        for (int m = 0; m < N_METHODS; m++) {
            summarise(&e, &e.sc[m], &row->s[m]);
            row->run[m] = e.sc[m].run;
        }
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
           "seam acceleration A|B in m/s^2, real p95 %.1f;\nbelow: frames with an ankle > 1 cm "
           "under the floor; >1.25x: transitions with a joint above 1.25x the clip's top speed)\n",
           S->o->split_name, S->his, S->fut, S->o->samples, S->o->steps, S->p95);
    printf("%6s %7s %5s %-22s %8s %8s %8s %8s %7s %9s %7s %8s %10s %17s %7s\n", "gap", "windows",
           "clips", "method", "ADE", "FDE", "MMADE", "MPJPE_mm", "skate%", "below_fr%", "angle%",
           ">1.25x%", "PJ_m/s3", "seam_acc", ">p95%");
    for (int i = 0; i < n; i++)
        for (int m = 0; m < N_METHODS; m++) {
            if (!rows[i].run[m]) continue;
            const summary_t *s = &rows[i].s[m];
            char a[48], ade[16], fde[16], mmade[16], mp[16];
            snprintf(a, sizeof a, "%.1f|%.1f", s->acc[0], s->acc[1]);
            if (m == M_TRUTH) {
                snprintf(ade, sizeof ade, "-"), snprintf(fde, sizeof fde, "-");
                snprintf(mmade, sizeof mmade, "-"), snprintf(mp, sizeof mp, "-");
            } else {
                snprintf(ade, sizeof ade, "%.4f", s->ade), snprintf(fde, sizeof fde, "%.4f", s->fde);
                snprintf(mmade, sizeof mmade, "%.4f", s->mmade);
                snprintf(mp, sizeof mp, "%.1f", s->mpjpe * 1000);
            }
            printf("%6d %7d %5d %-22.22s %8s %8s %8s %8s %7.2f %9.2f %7.2f %8.1f %10.1f %17s %7.1f\n",
                   rows[i].gap, rows[i].n_win, rows[i].n_clips, S->names[m], ade, fde, mmade, mp,
                   s->skate * 100, s->pen_frames * 100, s->ang_out * 100, s->spd_over * 100, s->pj,
                   a, s->over * 100);
        }
    /* which clips drop out as the gap grows */
    printf("clips that fit each gap (of %d):", S->n_clips);
    for (int i = 0; i < n; i++) {
        int L = S->his + rows[i].gap + S->fut, fit = 0;
        for (int c = 0; c < S->n_clips; c++) fit += S->clips[c]->n_frames >= L;
        printf(" %d: %d%s", rows[i].gap, fit, i + 1 < n ? "," : "");
    }
    printf(" (the same clips wherever they fit; --list names them)\n");
}

/* The split scheme the model was trained with: its file's "train.split" (cmd_train.c), the
 * hash scheme when it has none (models written before the stratified split). */
static int model_scheme(const char *path, const char **why) {
    mdc_safetensors_t *st = NULL;
    mdc_error_t err = {{0}};
    *why = "the model file has no train.split: trained before the stratified split";
    if (mdc_safetensors_open(path, &st, &err) < 0) return MDC_SCHEME_HASH;
    const char *v = mdc_safetensors_meta(st, "train.split");
    int sc = v ? mdc_split_scheme_parse(v) : MDC_SCHEME_HASH;
    if (v) *why = sc >= 0 ? "the model file's train.split" : "unknown train.split in the model file";
    mdc_safetensors_free(st);
    return sc < 0 ? MDC_SCHEME_HASH : sc;
}

/* --list: every clip of the chosen split with where it fits, the short clips, and a count per
 * stratum of both sides. */
static void print_list(const mdc_dataset_t *ds, const opts_t *o, int his, int fut, int window) {
    printf("# split scheme %s; columns: split, stratum, clip, key, frames, gaps it fits "
           "(his %d + gap + fut %d)\n",
           mdc_split_scheme_name(o->scheme), his, fut);
    for (int sp = 0; sp < 2; sp++)
        if (o->split == 2 || o->split == sp)
            for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++) {
                int n = mdc_dataset_clip(ds, sp, i)->n_frames;
                printf("%s\t%s\t%s\t%s\t%d\t", sp == MDC_SPLIT_VAL ? "val" : "train",
                       mdc_dataset_clip_stratum(ds, sp, i), mdc_dataset_clip_name(ds, sp, i),
                       mdc_dataset_clip_key(ds, sp, i), n);
                int any = 0;
                for (int g = 0; g < o->n_gaps; g++)
                    if (his + o->gaps[g] + fut <= n) printf("%s%ld", any++ ? "," : "", o->gaps[g]);
                printf("%s\n", any ? "" : "-");
            }
    for (int i = 0; i < mdc_dataset_n_short(ds); i++) {
        int n = 0;
        const char *nm = mdc_dataset_short_name(ds, i, &n);
        printf("short\t-\t%s\t-\t%d\t- (under the model's %d-frame window: in neither split)\n",
               nm, n, window);
    }
    /* strata: validation / training clips */
    printf("# strata (validation/training clips):");
    const int nt = mdc_dataset_n_clips(ds, 0), nv = mdc_dataset_n_clips(ds, 1);
    const char **seen = calloc((size_t) (nt + nv) + 1, sizeof *seen);
    int ns = 0;
    for (int sp = 1; sp >= 0 && seen; sp--)
        for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++) {
            const char *st = mdc_dataset_clip_stratum(ds, sp, i);
            int k = 0;
            while (k < ns && strcmp(seen[k], st)) k++;
            if (k < ns) continue;
            seen[ns++] = st;
            int c[2] = {0, 0};
            for (int q = 0; q < 2; q++)
                for (int j = 0; j < mdc_dataset_n_clips(ds, q); j++)
                    c[q] += !strcmp(mdc_dataset_clip_stratum(ds, q, j), st);
            printf(" %s %d/%d", *st ? st : "(forced)", c[1], c[0]);
        }
    printf("\n# %d strata; %d validation and %d training clips, %d short clips\n", ns, nv, nt,
           mdc_dataset_n_short(ds));
    free(seen);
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
    const mdc_motion_t **clips = NULL, **db = NULL;
    double *acc = NULL, *floors = NULL, *spd = NULL;
    const char **cname = NULL, **cgroup = NULL;
    char *gbuf = NULL;
    uint64_t *prio = NULL;
    sweep_row_t *rows = NULL;
    FILE *csv_w = NULL, *csv_c = NULL;
    char model_name[96];
    int status = 1, rc;
    setup_t S;
    memset(&S, 0, sizeof S);
    S.o = &o;
    S.threads = threads;
    S.batch = (int) o.batch;

    /* Usage checks that need no model first, so nothing is loaded or written for them. */
    if (o.csv && !o.list && mdc_cli_eval_csv_check(o.csv) < 0) return 2;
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
    const char *why = "--split-scheme";
    if (o.scheme < 0) o.scheme = model_scheme(o.model, &why);
    if (!quiet)
        fprintf(stderr, "mdc eval: split scheme %s (%s)\n", mdc_split_scheme_name(o.scheme), why);

    /* Clips through the dataset, so the split is the trainer's. */
    mdc_dataset_params_t dp = mdc_dataset_default_params(cfg);
    dp.scheme = o.scheme;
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
    if (o.list) {
        print_list(ds, &o, S.his, S.fut, cfg->window);
        status = 0;
        goto done;
    }
    int n_clips = 0;
    for (int sp = 0; sp < 2; sp++)
        if (o.split == 2 || o.split == sp) n_clips += mdc_dataset_n_clips(ds, sp);
    const int n_db = mdc_dataset_n_clips(ds, MDC_SPLIT_TRAIN);
    clips = calloc((size_t) n_clips + 1, sizeof *clips);
    floors = calloc((size_t) n_clips + 1, sizeof *floors);
    spd = calloc((size_t) n_clips * 17 + 1, sizeof *spd);
    cname = calloc((size_t) n_clips + 1, sizeof *cname);
    cgroup = calloc((size_t) n_clips + 1, sizeof *cgroup);
    gbuf = calloc((size_t) n_clips + 1, 96);
    prio = calloc((size_t) n_clips + 1, sizeof *prio);
    db = calloc((size_t) n_db + 1, sizeof *db);
    if (!clips || !floors || !spd || !cname || !cgroup || !gbuf || !prio || !db) goto oom;
    n_clips = 0;
    long total_frames = 0;
    for (int sp = 0; sp < 2; sp++)
        if (o.split == 2 || o.split == sp)
            for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++) {
                const mdc_motion_t *c = mdc_dataset_clip(ds, sp, i);
                clips[n_clips] = c;
                floors[n_clips] = mdc_metric_floor(c);
                double *jsp = spd + (size_t) n_clips * 17;
                mdc_metric_joint_speed_max(c, 0, c->n_frames, jsp);
                for (int j = 0; j < 17; j++) jsp[j] = jsp[j] > SPEED_FLOOR ? jsp[j] : SPEED_FLOOR;
                cname[n_clips] = mdc_dataset_clip_name(ds, sp, i);
                mdc_dataset_key_stratum(mdc_dataset_clip_key(ds, sp, i), 1,
                                        gbuf + (size_t) n_clips * 96, 96);
                cgroup[n_clips] = gbuf + (size_t) n_clips * 96;
                prio[n_clips] = mdc_dataset_key_rank(cname[n_clips]);
                total_frames += c->n_frames;
                n_clips++;
            }
    for (int i = 0; i < n_db; i++) db[i] = mdc_dataset_clip(ds, MDC_SPLIT_TRAIN, i);
    if (n_clips == 0) {
        fprintf(stderr,
                "mdc eval: no clip in the %s split (%d clips read; %d shorter than the "
                "model's %d-frame window were left out)\n",
                o.split_name, mdc_dataset_n_clips(ds, 0) + mdc_dataset_n_clips(ds, 1),
                mdc_dataset_n_short(ds), cfg->window);
        goto done;
    }
    if (mdc_dataset_n_short(ds) && !quiet)
        fprintf(stderr,
                "mdc eval: %d clips shorter than the model's %d-frame window are in neither "
                "split (--list names them)\n",
                mdc_dataset_n_short(ds), cfg->window);
    S.clips = clips, S.n_clips = n_clips, S.floors = floors, S.clip_spd = spd;
    S.clip_name = cname, S.clip_group = cgroup, S.prio = prio, S.db = db, S.n_db = n_db;
    S.csv_w = csv_w, S.csv_c = csv_c;
    if (n_db == 0 && !o.no_mmatch) {
        fprintf(stderr, "mdc eval: the training split is empty: motion matching has no database "
                        "(pass --no-mmatch)\n");
        status = 2;
        goto done;
    }
    /* Joint-angle range: the training split's (all clips when it is empty). */
    if ((rc = mdc_metric_angle_range(n_db ? db : clips, n_db ? n_db : n_clips, 2, 0.005, 0.995,
                                     &S.ang)) < 0)
        goto oom;

    if (o.rig) {
        mdc_transition_params_t rtp = mdc_transition_default_params();
        rtp.gap = (int) o.gaps[0], rtp.his = S.his, rtp.fut = S.fut;
        rtp.sample.steps = (int) o.steps, rtp.sample.sampler = o.sampler, rtp.sample.eta = o.eta;
        rtp.sample.temperature = o.temperature;
        rtp.sample.seed = (uint64_t) o.seed;
        rtp.seam_blend = !o.no_blend, rtp.bone_fix = !o.no_bone_fix;
        rtp.foot_fix = !o.no_foot_fix;
        rtp.limits = !o.no_limits;
        rtp.early_steps = (int) o.early_steps, rtp.early_frames = (int) o.early_frames;
        rtp.early_level = (int) o.early_level;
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
    if (!o.no_zero &&
        ((rc = mdc_model_new(cfg, &zm, &err)) < 0 ||
         (mdc_model_init(zm, (uint64_t) o.seed), rc = mdc_engine_from_model(zm, &zeng, &err)) < 0)) {
        mdc_model_free(zm);
        fprintf(stderr, "mdc eval: zero model: %s\n", err.msg);
        goto done;
    }
    /* Contexts for --batch jobs; a group of windows has at least that many (see eval_gap). */
    int cb = (int) o.batch;
    ctx = mdc_ctx_new(eng->model, cb);
    if (!o.no_zero) zctx = mdc_ctx_new(zeng->model, cb);
    if (!ctx || (!o.no_zero && !zctx)) goto oom;
    S.eng = eng, S.zeng = zeng, S.ctx = ctx, S.zctx = zctx;
    snprintf(model_name, sizeof model_name, "model %s", base_name(o.model));
    S.names[M_LINEAR] = "linear interpolation";
    S.names[M_MMATCH] = "motion matching";
    S.names[M_ZERO] = "zero model (untrained)";
    S.names[M_MODEL] = model_name;
    S.names[M_TRUTH] = "ground truth";

    /* A gap no clip fits is skipped in a sweep; when none fits, the command line asked for
     * the impossible. */
    int longest = 0, any_fit = 0;
    for (int c = 0; c < n_clips; c++) longest = clips[c]->n_frames > longest ? clips[c]->n_frames : longest;
    for (int g = 0; g < o.n_gaps; g++) any_fit |= S.his + o.gaps[g] + S.fut <= longest;
    if (!any_fit) {
        fprintf(stderr,
                "mdc eval: no clip of the %s split holds a window of %d+%ld+%d frames; the "
                "longest of its %d clips has %d frames at %d Hz: pass a gap up to %d\n",
                o.split_name, S.his, o.gaps[0], S.fut, n_clips, longest, cfg->rate_hz,
                longest - S.his - S.fut);
        status = 2;
        goto done;
    }
    if (o.csv) {
        int r = mdc_cli_eval_csv_open(o.csv, &csv_w, &csv_c);
        if (r < 0) {
            status = r == -2 ? 2 : 1;
            goto done;
        }
        S.csv_w = csv_w, S.csv_c = csv_c;
    }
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
    if (csv_w) fclose(csv_w);
    if (csv_c) fclose(csv_c);
    mdc_ctx_free(ctx);
    mdc_ctx_free(zctx);
    mdc_engine_free(zeng);
    mdc_engine_free(eng);
    free(rows);
    free(acc);
    free(floors);
    free(spd);
    free(cname), free(cgroup), free(gbuf), free(prio), free(db);
    free(clips);
    mdc_dataset_free(ds);
    return status;
}

MDC_COMMAND(eval,
            "score transitions on held-out clips: ADE/MPJPE/MM*, feet, joint angles and "
            "speed, jerk, seams; vs linear, motion-matching and zero-model baselines; sweeps",
            run)
