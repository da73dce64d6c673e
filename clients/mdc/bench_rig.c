/*
 * bench_rig.c - `mdc bench --case rig`: what writing a transition on a full rig costs next to
 * generating it.
 *
 * One 100-step DDIM transition (1 sample, the model's own window: his + gap + fut) of the
 * model under test (--model, default models/default.safetensors), then the rig solve of that
 * result (mdc_rig_sequence: copied clip rows, every generated frame solved) on the clips' own
 * rig, both timed in the same run: the median of --reps repetitions each (default 3
 * transitions; the rig solve as many times as fit in about a second, at least 5). The ratio
 * rig / transition is the overhead of --rig on mdc complete. Two rigs: a Bandai clip pair
 * (27 joints at 30 Hz) and a CMU pair (57 joints with fingers at 120 Hz, four times the
 * frames), from ../shared/data (MDC_SHARED_DIR); without them the case says so and fails.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench.h"
#include "cmd.h"
#include "rig.h"
#include "rigout.h"
#include "transition.h"

static int bench_pair(const mdc_bench_opts_t *o, const mdc_engine_t *eng, mdc_ctx_t *ctx,
                      const char *name, const char *pa, const char *pb) {
    mdc_error_t err = {{0}};
    mdc_cli_bvh_t ca = {0}, cb = {0};
    mdc_motion_t *a = NULL, *b = NULL, *res = NULL;
    mdc_rig_t *rig = NULL;
    mdc_transition_t *tr = NULL;
    int status = 1;
    double rate = mdc_model_get_config(eng->model)->rate_hz;
    if (mdc_cli_bvh_open(pa, &ca, &err) < 0 || mdc_cli_bvh_open(pb, &cb, &err) < 0 ||
        mdc_bvh_to_motion(ca.bvh, ca.map, rate, &a, &err) < 0 ||
        mdc_bvh_to_motion(cb.bvh, cb.map, rate, &b, &err) < 0 ||
        mdc_rig_new(ca.bvh, ca.map, pa, &rig, &err) < 0) {
        fprintf(stderr, "mdc bench rig: %s\n", err.msg);
        goto done;
    }
    mdc_transition_params_t tp = mdc_transition_default_params();
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    tp.gap = cfg->window - cfg->t_his - cfg->t_fut;
    tp.sample.steps = 100;
    tp.sample.seed = 1;
    int reps = o->reps > 0 ? o->reps : 3;
    double *tt = calloc((size_t) reps, sizeof *tt), *tr_ms = NULL;
    if (!tt) goto done;
    for (int r = 0; r < reps; r++) {
        mdc_transition_free(tr);
        tr = NULL;
        double t0 = mdc_cli_now();
        if (mdc_transition_new(eng, a, b, &tp, &tr, &err) < 0 ||
            mdc_transition_run(eng, ctx, tr, NULL, NULL, NULL, &err) < 0) {
            fprintf(stderr, "mdc bench rig: %s\n", err.msg);
            free(tt);
            goto done;
        }
        tt[r] = 1000 * (mdc_cli_now() - t0);
    }
    double t_ms = mdc_bench_median(tt, reps);
    free(tt);
    int his, g, fut;
    mdc_transition_layout(tr, &his, &g, &fut);
    if (mdc_transition_result(tr, 0, &res, &err) < 0) goto done;
    mdc_motion_t *p0 = mdc_motion_slice(res, 0, his), *p1 = mdc_motion_slice(res, his, g),
                 *p2 = mdc_motion_slice(res, his + g, fut);
    mdc_rig_part_t parts[3] = {
        {.pos = p0, .bvh = ca.bvh, .map = ca.map, .t0 = (a->n_frames - his) / rate},
        {.pos = p1},
        {.pos = p2, .bvh = cb.bvh, .map = cb.map},
    };
    int n_rig = 0, cap = 1000, frames = 0, solved = 0;
    tr_ms = calloc((size_t) cap, sizeof *tr_ms);
    double spent = 0;
    while (tr_ms && n_rig < cap && (n_rig < 5 || spent < 1000)) {
        mdc_rig_seq_t *seq = NULL;
        double t0 = mdc_cli_now();
        int rc = mdc_rig_sequence(rig, parts, 3, rate, NULL, &seq, &err);
        double ms = 1000 * (mdc_cli_now() - t0);
        if (rc < 0) {
            fprintf(stderr, "mdc bench rig: %s\n", err.msg);
            break;
        }
        frames = seq->bvh->n_frames, solved = seq->first[2] - seq->first[1];
        mdc_rig_seq_free(seq);
        tr_ms[n_rig++] = ms, spent += ms;
    }
    mdc_motion_free(p0), mdc_motion_free(p1), mdc_motion_free(p2);
    if (tr_ms && n_rig >= 5) {
        double r_ms = mdc_bench_median(tr_ms, n_rig);
        fprintf(o->out,
                "rig %-7s %3d joints %5.0f Hz: transition (100 steps, gap %d) %8.1f ms; rig "
                "solve %7.3f ms (%d frames, %d solved, median of %d) = %.2f%% of the "
                "transition\n",
                name, mdc_rig_n_joints(rig), mdc_rig_rate(rig), g, t_ms, r_ms, frames, solved,
                n_rig, 100 * r_ms / t_ms);
        mdc_bench_json(o, "rig",
                       "\"rig\":\"%s\",\"joints\":%d,\"rate\":%g,\"gap\":%d,\"steps\":100,"
                       "\"transition_ms\":%.3f,\"rig_ms\":%.4f,\"frames\":%d,\"solved\":%d,"
                       "\"ratio\":%.5f",
                       name, mdc_rig_n_joints(rig), mdc_rig_rate(rig), g, t_ms, r_ms, frames,
                       solved, r_ms / t_ms);
        status = 0;
    }
    free(tr_ms);
done:
    mdc_transition_free(tr);
    mdc_motion_free(res), mdc_motion_free(a), mdc_motion_free(b);
    mdc_rig_free(rig);
    mdc_cli_bvh_close(&ca), mdc_cli_bvh_close(&cb);
    return status;
}

static int run_rig(const mdc_bench_opts_t *o) {
    const char *model = o->model_path ? o->model_path : "models/default.safetensors";
    const char *sh = getenv("MDC_SHARED_DIR");
    char d[1024], pa[1200], pb[1200], ca[1200], cb[1200];
    snprintf(d, sizeof d, "%s/data", sh ? sh : "../shared");
    snprintf(pa, sizeof pa,
             "%s/bandai/Bandai-Namco-Research-Motiondataset-1/data/"
             "dataset-1_walk_normal_001.bvh",
             d);
    snprintf(pb, sizeof pb,
             "%s/bandai/Bandai-Namco-Research-Motiondataset-1/data/"
             "dataset-1_bow_normal_001.bvh",
             d);
    snprintf(ca, sizeof ca, "%s/cmu/train/03/03_01.bvh", d);
    snprintf(cb, sizeof cb, "%s/cmu/train/13/13_10.bvh", d);
    mdc_error_t err = {{0}};
    mdc_engine_t *eng = NULL;
    if (mdc_engine_load(model, &eng, &err) < 0) {
        fprintf(stderr, "mdc bench rig: %s: %s (pass --model)\n", model, err.msg);
        return 1;
    }
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 1);
    int rc = !ctx;
    if (ctx)
        rc = bench_pair(o, eng, ctx, "bandai", pa, pb) | bench_pair(o, eng, ctx, "cmu", ca, cb);
    mdc_ctx_free(ctx);
    mdc_engine_free(eng);
    return rc;
}

MDC_BENCH_CASE(rig, "rig solve of a transition against the transition (needs ../shared/data)",
               run_rig)
