/*
 * bench_footfix.c - `mdc bench --case footfix`: what the contact-aware foot solve
 * (core/footfix.h) costs next to the transition it post-processes.
 *
 * For each batch size B of --batches (default 1, 8, 32, 64): one 100-step DDIM transition with
 * B samples (one batched job set, the model's own window: his + gap + fut) of the model under
 * test (--model, default models/default.safetensors) between two halves of a real walk,
 * with the post-processing (foot solve and pose limits) off, timed as the median of --reps
 * runs (default 3); then the post-processing alone on those B generated gaps (the foot solve
 * with its speed limit, floor guarantee and swing clearance, then the pose limits), as many
 * times as fit in about half a second (at least 5), median; then the same with the speed
 * limit forced through every pass (its most). All in the same run, so the ratio
 * post-processing / transition is the overhead it adds to a transition at that batch. With
 * it off, the transition runs no foot code at all (one flag test). The walk comes from
 * ../shared/data (MDC_SHARED_DIR); without it the case says so and fails.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "cmd.h"
#include "bvh.h"
#include "footfix.h"
#include "poselimits.h"
#include "rigout.h"
#include "transition.h"

static int bench_batch(const mdc_bench_opts_t *o, const mdc_engine_t *eng, const mdc_motion_t *a,
                       const mdc_motion_t *b, int B) {
    mdc_error_t err = {{0}};
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    mdc_transition_params_t tp = mdc_transition_default_params();
    tp.gap = cfg->window - cfg->t_his - cfg->t_fut;
    tp.sample.steps = 100;
    tp.sample.seed = 1;
    tp.n_samples = B;
    tp.foot_fix = 0;
    tp.limits = 0;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, B);
    int reps = o->reps > 0 ? o->reps : 3, status = 1;
    double *tt = calloc((size_t) reps, sizeof *tt), *ft = NULL;
    float *gen = NULL, *work = NULL;
    mdc_transition_t *tr = NULL;
    if (!ctx || !tt) goto done;
    for (int r = 0; r < reps; r++) {
        mdc_transition_free(tr);
        tr = NULL;
        double t0 = mdc_cli_now();
        if (mdc_transition_new(eng, a, b, &tp, &tr, &err) < 0 ||
            mdc_transition_run(eng, ctx, tr, NULL, NULL, NULL, &err) < 0) {
            fprintf(stderr, "mdc bench footfix: %s\n", err.msg);
            goto done;
        }
        tt[r] = 1000 * (mdc_cli_now() - t0);
    }
    double t_ms = mdc_bench_median(tt, reps);
    int his, gap, fut;
    mdc_transition_layout(tr, &his, &gap, &fut);
    const size_t per = (size_t) gap * 3 * MDC_H36M_JOINTS;
    gen = malloc(sizeof(float) * per * (size_t) B);
    work = malloc(sizeof(float) * per * (size_t) B);
    if (!gen || !work) goto done;
    for (int s = 0; s < B; s++) {
        mdc_motion_t *res = NULL;
        if (mdc_transition_result(tr, s, &res, &err) < 0) {
            fprintf(stderr, "mdc bench footfix: %s\n", err.msg);
            goto done;
        }
        memcpy(gen + per * s, mdc_motion_at(res, his, 0), sizeof(float) * per);
        mdc_motion_free(res);
    }
    /* the transition's own inputs (a and b are at the model rate, run_footfix) */
    const mdc_motion_t *ar = a, *br = b;
    /* the whole post-processing the engine runs after the last stage: the foot solve (with
     * its speed limit, floor guarantee and swing clearance) and the pose limits; then the
     * same with the speed limit forced through all its passes (a cap no joint meets), the
     * most it can cost */
    for (int worst = 0; worst < 2; worst++) {
        mdc_footfix_params_t fp = mdc_footfix_default_params();
        if (worst) fp.speed_factor = 1e-3;
        mdc_limits_params_t lp = mdc_limits_default_params();
        int cap = 10000, n = 0, pinned = 0, passes = 0;
        free(ft);
        ft = calloc((size_t) cap, sizeof *ft);
        double spent = 0;
        while (ft && n < cap && (n < 5 || spent < 500)) {
            memcpy(work, gen, sizeof(float) * per * (size_t) B);
            double t0 = mdc_cli_now();
            int rc = 0;
            pinned = passes = 0;
            for (int s = 0; s < B && rc == 0; s++) {
                mdc_footfix_stats_t st;
                rc = mdc_footfix_apply(work + per * s, gap, ar, br, &fp, &st, &err);
                mdc_limits_apply(work + per * s, gap, &lp, NULL);
                pinned += st.pinned, passes += st.speed_passes;
            }
            double ms = 1000 * (mdc_cli_now() - t0);
            if (rc < 0) {
                fprintf(stderr, "mdc bench footfix: %s\n", err.msg);
                break;
            }
            ft[n++] = ms, spent += ms;
        }
        if (!ft || n < 5) break;
        double f_ms = mdc_bench_median(ft, n);
        fprintf(o->out,
                "footfix batch %3d: transition (100 steps, gap %d, post-processing off) %9.1f "
                "ms; %s %8.3f ms (%d pinned foot-frames, %d speed passes, median of %d) = "
                "%.3f%% of the transition\n",
                B, gap, t_ms, worst ? "worst case (every speed pass)" : "post-processing", f_ms,
                pinned, passes, n, 100 * f_ms / t_ms);
        mdc_bench_json(o, worst ? "footfix_worst" : "footfix",
                       "\"batch\":%d,\"gap\":%d,\"steps\":100,\"transition_ms\":%.3f,"
                       "\"footfix_ms\":%.4f,\"pinned\":%d,\"speed_passes\":%d,"
                       "\"ratio\":%.6f",
                       B, gap, t_ms, f_ms, pinned, passes, f_ms / t_ms);
        status = worst ? 0 : 1;
    }
done:
    free(tt), free(ft), free(gen), free(work);
    mdc_transition_free(tr);
    mdc_ctx_free(ctx);
    return status;
}

static int run_footfix(const mdc_bench_opts_t *o) {
    const char *model = o->model_path ? o->model_path : "models/default.safetensors";
    const char *sh = getenv("MDC_SHARED_DIR");
    char path[1200];
    snprintf(path, sizeof path,
             "%s/data/bandai/Bandai-Namco-Research-Motiondataset-1/data/"
             "dataset-1_walk_giant_002.bvh",
             sh ? sh : "../shared");
    mdc_error_t err = {{0}};
    mdc_engine_t *eng = NULL;
    mdc_cli_bvh_t cl = {0};
    mdc_motion_t *m = NULL, *a = NULL, *b = NULL;
    int status = 1;
    if (mdc_engine_load(model, &eng, &err) < 0 || mdc_cli_bvh_open(path, &cl, &err) < 0 ||
        mdc_bvh_to_motion(cl.bvh, cl.map, mdc_model_get_config(eng->model)->rate_hz, &m, &err) <
            0) {
        fprintf(stderr, "mdc bench footfix: %s\n", err.msg);
        goto done;
    }
    if (m->n_frames < 240) {
        fprintf(stderr, "mdc bench footfix: %s: %d frames, need 240\n", path, m->n_frames);
        goto done;
    }
    /* the middle of the walk is generated, as in the docs' before/after figures */
    int s0 = m->n_frames / 2 - 45;
    a = mdc_motion_slice(m, 0, s0);
    b = mdc_motion_slice(m, s0 + 90, m->n_frames - s0 - 90);
    if (!a || !b) goto done;
    fprintf(o->out, "mdc bench footfix: %s, %s, OpenBLAS %s, %d thread%s\n", model, path,
            o->corename, o->threads, o->threads == 1 ? "" : "s");
    status = 0;
    for (int i = 0; i < o->n_batches && !status; i++)
        status = bench_batch(o, eng, a, b, o->batches[i]);
done:
    mdc_motion_free(m), mdc_motion_free(a), mdc_motion_free(b);
    mdc_cli_bvh_close(&cl);
    mdc_engine_free(eng);
    return status;
}

MDC_BENCH_CASE(footfix, "contact-aware foot solve against a 100-step transition, per batch",
               run_footfix)
