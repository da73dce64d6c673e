/*
 * early.c - early frames (core/transition.h): committed frames are final, bit for bit; a job
 * retasked with its own task goes on unchanged; a run split at the commit step without a
 * commit is the whole-window run; bad early parameters are refused with what was wrong.
 * Uses the bundled model (models/default.safetensors) at a few sampler steps.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diffusion.h"
#include "skeleton.h"
#include "testutil.h"
#include "transition.h"

enum { J = MDC_H36M_JOINTS };

/* A standing pose (PROTOCOL.md's example), walking forward along +Z with swinging legs. */
static mdc_motion_t *walk(int n, double z0, double phase) {
    static const float rest[J][3] = {
        {0, 0.95f, 0},         {-0.12f, 0.93f, 0},    {-0.13f, 0.5f, 0.02f}, {-0.14f, 0.08f, 0},
        {0.12f, 0.93f, 0},     {0.13f, 0.5f, 0.02f},  {0.14f, 0.08f, 0},     {0, 1.18f, 0},
        {0, 1.42f, 0},         {0, 1.52f, 0.05f},     {0, 1.68f, 0},         {0.17f, 1.4f, 0},
        {0.2f, 1.12f, 0},      {0.22f, 0.88f, 0.02f}, {-0.17f, 1.4f, 0},     {-0.2f, 1.12f, 0},
        {-0.22f, 0.88f, 0.02f}};
    mdc_motion_t *m = mdc_motion_new(n, J, 50.0);
    for (int f = 0; f < n; f++) {
        double t = f / 50.0, z = z0 + 1.2 * t, w = 2 * M_PI * 0.9 * t + phase;
        for (int j = 0; j < J; j++) {
            float *p = mdc_motion_at(m, f, j);
            double dz = 0;
            if (j == 2 || j == 3) dz = 0.25 * sin(w) * (j == 3 ? 1.0 : 0.5);
            if (j == 5 || j == 6) dz = -0.25 * sin(w) * (j == 6 ? 1.0 : 0.5);
            if (j == 13) dz = -0.15 * sin(w);
            if (j == 16) dz = 0.15 * sin(w);
            p[0] = rest[j][0];
            p[1] = rest[j][1] + (j == 3   ? 0.05 * fmax(0, sin(w))
                                 : j == 6 ? 0.05 * fmax(0, -sin(w))
                                          : 0);
            p[2] = (float) (rest[j][2] + z + dz);
        }
    }
    return m;
}

static mdc_engine_t *eng;
static mdc_motion_t *clip_a, *clip_b;

static mdc_motion_t *run(const mdc_transition_params_t *p, int sample, mdc_motion_t **early,
                         mdc_error_t *err) {
    mdc_transition_t *tr = NULL;
    mdc_motion_t *out = NULL;
    if (early) *early = NULL;
    if (mdc_transition_new(eng, clip_a, clip_b, p, &tr, err) < 0) return NULL;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 4);
    int rc = MDC_OK;
    for (;;) {
        mdc_job_t **jobs;
        int n = mdc_transition_jobs(tr, &jobs);
        if (p->early_steps > 0 && mdc_transition_early_frames(tr) == 0 &&
            mdc_transition_n_stages(tr) >= 1) {
            rc = mdc_sample_jobs_until(eng->model, ctx, jobs, n, p->early_steps, NULL, NULL, NULL,
                                       err);
            T_CHECK(rc == 0, "%s", err->msg);
            T_CHECK(mdc_transition_early_due(tr) == 1, "early frames not due after %d steps",
                    p->early_steps);
            rc = mdc_transition_early_commit(tr, err);
            T_CHECK(rc == 0, "%s", err->msg);
            T_CHECK(mdc_transition_early_due(tr) == 0, "early frames due twice");
            if (early) rc = mdc_transition_early_result(tr, sample, early, err);
            T_CHECK(rc == 0, "%s", err->msg);
        }
        rc = mdc_sample_jobs(eng->model, ctx, jobs, n, NULL, NULL, NULL, err);
        if (rc < 0) break;
        rc = mdc_transition_next(tr, err);
        if (rc <= 0) break;
    }
    if (rc == 0) mdc_transition_result(tr, sample, &out, err);
    mdc_ctx_free(ctx);
    mdc_transition_free(tr);
    return out;
}

static mdc_transition_params_t params(int gap, int samples) {
    mdc_transition_params_t p = mdc_transition_default_params();
    p.gap = gap;
    p.n_samples = samples;
    p.sample.steps = 20;
    p.sample.seed = 11;
    return p;
}

static int same_frames(const mdc_motion_t *x, const mdc_motion_t *y, int first, int n) {
    return !memcmp(mdc_motion_at(x, first, 0), mdc_motion_at(y, first, 0),
                   sizeof(float) * 3 * J * (size_t) n);
}

/* The committed frames are the final output's, bit for bit, for one window and for chains,
 * with every post-processing step on and with none. */
static void test_committed_final(void) {
    const int gaps[3] = {90, 40, 200};
    for (int g = 0; g < 3; g++)
        for (int post = 0; post < 2; post++) {
            mdc_transition_params_t p = params(gaps[g], 2);
            p.seam_blend = p.bone_fix = p.foot_fix = p.limits = post;
            p.early_steps = 6;
            p.early_frames = gaps[g] > 40 ? 20 : 10;
            mdc_error_t err = {0};
            mdc_motion_t *early = NULL;
            mdc_motion_t *m = run(&p, 1, &early, &err);
            T_CHECK(m && early, "gap %d: %s", gaps[g], err.msg);
            if (!m || !early) continue;
            int his = early->n_frames - p.early_frames;
            T_CHECK(early->n_frames == his + p.early_frames && his == 20,
                    "early result has %d frames", early->n_frames);
            T_CHECK(same_frames(m, early, 0, early->n_frames),
                    "gap %d post %d: the final output's first %d frames differ from the early "
                    "ones",
                    gaps[g], post, early->n_frames);
            /* and early frames are not simply the whole-window result's */
            mdc_transition_params_t q = p;
            q.early_steps = q.early_frames = 0;
            mdc_motion_t *whole = run(&q, 1, NULL, &err);
            T_CHECK(whole && !same_frames(whole, m, his, gaps[g]),
                    "gap %d: early frames changed nothing", gaps[g]);
            /* the boundary after the committed frames is a seam like the others: no jump of
             * more than a few centimetres between consecutive frames there */
            if (post) {
                /* the largest frame step (max over joints) at the boundary against the
                 * largest one anywhere else in the gap */
                double at = 0, inside = 0;
                int fb = his + p.early_frames;
                for (int f = his + 1; f < his + gaps[g]; f++)
                    for (int j = 0; j < J; j++) {
                        const float *u = mdc_motion_at(m, f - 1, j), *v = mdc_motion_at(m, f, j);
                        double d =
                            sqrt((u[0] - v[0]) * (u[0] - v[0]) + (u[1] - v[1]) * (u[1] - v[1]) +
                                 (u[2] - v[2]) * (u[2] - v[2]));
                        if (f == fb && d > at) at = d;
                        if (f != fb && d > inside) inside = d;
                    }
                printf("  gap %d: step after the committed frames %.4f m, elsewhere up to %.4f m\n",
                       gaps[g], at, inside);
                T_CHECK(at <= 1.25 * inside,
                        "gap %d: %.3f m step after the committed frames, "
                        "%.3f m at most elsewhere",
                        gaps[g], at, inside);
            }
            mdc_motion_free(whole);
            mdc_motion_free(early);
            mdc_motion_free(m);
        }
}

/* A run stopped at step k and resumed (no commit) is the whole-window run, and a job
 * retasked with its own task goes on bit for bit: off is today's result. */
static void test_off_unchanged(void) {
    mdc_transition_params_t p = params(90, 1);
    mdc_error_t err = {0};
    mdc_motion_t *whole = run(&p, 0, NULL, &err);
    T_CHECK(whole, "%s", err.msg);
    mdc_transition_t *tr = NULL;
    T_CHECK(mdc_transition_new(eng, clip_a, clip_b, &p, &tr, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_transition_early_due(tr) == 0, "early due while off");
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 4);
    mdc_job_t **jobs;
    int n = mdc_transition_jobs(tr, &jobs);
    T_CHECK(mdc_sample_jobs_until(eng->model, ctx, jobs, n, 7, NULL, NULL, NULL, &err) == 0, "%s",
            err.msg);
    T_CHECK(mdc_job_steps_done(jobs[0]) == 7, "stopped at %d steps, not 7",
            mdc_job_steps_done(jobs[0]));
    float *x0 = malloc(sizeof(float) * 125 * 51);
    T_CHECK(mdc_job_x0(jobs[0], x0) == 0, "no clean estimate after 7 steps");
    free(x0);
    T_CHECK(mdc_sample_jobs(eng->model, ctx, jobs, n, NULL, NULL, NULL, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_transition_next(tr, &err) == 0, "%s", err.msg);
    mdc_motion_t *m = NULL;
    T_CHECK(mdc_transition_result(tr, 0, &m, &err) == 0, "%s", err.msg);
    T_CHECK(m && whole && same_frames(m, whole, 0, m->n_frames),
            "a run split at step 7 differs from the whole run");
    mdc_motion_free(m);
    mdc_motion_free(whole);
    mdc_ctx_free(ctx);
    mdc_transition_free(tr);
}

/* mdc_job_retask with the job's own task: bit for bit the same as no retask. */
static void test_retask_same(void) {
    const mdc_model_config_t *c = mdc_model_get_config(eng->model);
    mdc_task_t task;
    T_CHECK(mdc_task_init(&task, c->window, c->n_feat, c->n_coef) == 0, "task init");
    float *row = calloc((size_t) c->n_feat, sizeof(float));
    for (int i = 0; i < 20; i++) {
        for (int f = 0; f < c->n_feat; f++) row[f] = (float) (0.1 * sin(0.3 * i + f));
        mdc_task_set_frames(&task, i, 1, row);
        mdc_task_set_frames(&task, c->window - 1 - i, 1, row);
    }
    mdc_sample_params_t sp = mdc_sample_default_params();
    sp.steps = 12;
    sp.seed = 5;
    mdc_job_t *a = NULL, *b = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_job_new(&eng->schedule, &eng->dct, &task, &sp, &a, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_job_new(&eng->schedule, &eng->dct, &task, &sp, &b, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_job_retask(b, &task, &err) == 0, "%s", err.msg); /* before any step */
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 1);
    T_CHECK(mdc_sample_jobs(eng->model, ctx, &a, 1, NULL, NULL, NULL, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_sample_jobs_until(eng->model, ctx, &b, 1, 5, NULL, NULL, NULL, &err) == 0, "%s",
            err.msg);
    T_CHECK(mdc_job_retask(b, &task, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_sample_jobs(eng->model, ctx, &b, 1, NULL, NULL, NULL, &err) == 0, "%s", err.msg);
    size_t nw = (size_t) c->window * c->n_feat;
    float *ra = malloc(nw * sizeof(float)), *rb = malloc(nw * sizeof(float));
    mdc_job_result(a, ra);
    mdc_job_result(b, rb);
    T_CHECK(!memcmp(ra, rb, nw * sizeof(float)), "retask with the same task changed the sample");
    /* a finished job and a task of another shape are refused */
    T_CHECK(mdc_job_retask(b, &task, &err) == MDC_EINVAL, "a finished job took a task");
    mdc_task_t small;
    mdc_task_init(&small, c->window - 1, c->n_feat, c->n_coef);
    mdc_job_t *d = NULL;
    mdc_job_new(&eng->schedule, &eng->dct, &task, &sp, &d, &err);
    T_CHECK(mdc_job_retask(d, &small, &err) == MDC_ESHAPE, "a task of another shape was taken");
    mdc_job_free(d);
    mdc_task_close(&small);
    free(ra), free(rb), free(row);
    mdc_job_free(a), mdc_job_free(b);
    mdc_ctx_free(ctx);
    mdc_task_close(&task);
}

static void expect_refused(int gap, int steps, int k, int e, const char *what) {
    mdc_transition_params_t p = params(gap, 1);
    p.sample.steps = steps;
    p.early_steps = k;
    p.early_frames = e;
    mdc_transition_t *tr = NULL;
    mdc_error_t err = {0};
    int rc = mdc_transition_new(eng, clip_a, clip_b, &p, &tr, &err);
    T_CHECK(rc == MDC_ERANGE && strstr(err.msg, what),
            "gap %d steps %d early %d/%d: rc %d, '%s' (expected '%s')", gap, steps, k, e, rc,
            err.msg, what);
    mdc_transition_free(tr);
}

static void test_refused(void) {
    expect_refused(90, 20, 20, 10, "no step is left");
    expect_refused(90, 20, 25, 10, "at most 19");
    expect_refused(90, 20, 5, 90, "at most 89");
    expect_refused(200, 20, 5, 90, "first window's 90");
    expect_refused(90, 20, 5, 0, "both be 0");
    expect_refused(90, 20, 0, 5, "both be 0");
    expect_refused(90, 20, -1, -1, "both be 0");
}

int main(void) {
    const char *path = t_path(t_source_dir(), "models/default.safetensors");
    mdc_error_t err = {0};
    if (mdc_engine_load(path, &eng, &err) < 0) T_SKIP("no bundled model: %s", err.msg);
    clip_a = walk(60, 0.0, 0.0);
    clip_b = walk(60, 0.0 + 1.2 * (60 + 90) / 50.0, 2 * M_PI * 0.9 * (60 + 90) / 50.0);
    T_RUN(test_retask_same);
    T_RUN(test_off_unchanged);
    T_RUN(test_committed_final);
    T_RUN(test_refused);
    mdc_motion_free(clip_a);
    mdc_motion_free(clip_b);
    mdc_engine_free(eng);
    return T_DONE();
}
