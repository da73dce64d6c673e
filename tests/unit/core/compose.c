/*
 * compose.c - tests of core/compose.h on a tiny untrained model: layout, bit-identical clip
 * bodies, rigid placement, heading alignment, one batch for all junctions, reproducibility,
 * agreement with a standalone transition, 50 clips, and refusals that name the clip.
 *
 * Seam quality needs a trained model; tests/cli/compose.sh checks it with the bundled one.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../testutil.h"
#include "compose.h"
#include "motion.h"
#include "skeleton.h"

/* A synthetic person: a rest pose facing `heading` (angle of forward from +Z towards +X)
 * walking at `speed` m/s from (x0, z0), limbs swinging at 1 Hz; n frames at `rate`. */
static mdc_motion_t *walker(int n, double rate, double heading, double speed, double x0, double z0,
                            double phase) {
    static const float rest[17][3] = {
        {0, 0.95f, 0},         {-0.12f, 0.93f, 0},    {-0.13f, 0.5f, 0.02f}, {-0.14f, 0.08f, 0},
        {0.12f, 0.93f, 0},     {0.13f, 0.5f, 0.02f},  {0.14f, 0.08f, 0},     {0, 1.18f, 0},
        {0, 1.42f, 0},         {0, 1.52f, 0.05f},     {0, 1.68f, 0},         {0.17f, 1.4f, 0},
        {0.2f, 1.12f, 0},      {0.22f, 0.88f, 0.02f}, {-0.17f, 1.4f, 0},     {-0.2f, 1.12f, 0},
        {-0.22f, 0.88f, 0.02f}};
    /* rest: left at +X, facing +Z; H36M order r_hip.. are indices 1-3 (right at -X). */
    mdc_motion_t *m = mdc_motion_new(n, MDC_H36M_JOINTS, rate);
    if (!m) return NULL;
    double s = sin(heading), c = cos(heading);
    for (int f = 0; f < n; f++) {
        double t = f / rate, sw = 0.25 * sin(2 * M_PI * t + phase);
        double px = x0 + s * speed * t, pz = z0 + c * speed * t;
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            double lx = rest[j][0], ly = rest[j][1], lz = rest[j][2];
            if (j == 2 || j == 3 || j == 15 || j == 16)
                lz += (j == 3 || j == 16 ? 2 : 1) * sw * 0.3;
            if (j == 5 || j == 6 || j == 12 || j == 13)
                lz -= (j == 6 || j == 13 ? 2 : 1) * sw * 0.3;
            /* local (left x, up y, forward z) -> world: forward (s, c), left (c, -s) */
            float *p = mdc_motion_at(m, f, j);
            p[0] = (float) (px + c * lx + s * lz);
            p[1] = (float) ly;
            p[2] = (float) (pz - s * lx + c * lz);
        }
    }
    return m;
}

static mdc_engine_t *tiny_engine(void) {
    mdc_model_config_t cfg;
    mdc_model_t *m = NULL;
    mdc_engine_t *eng = NULL;
    mdc_error_t err = {{0}};
    if (mdc_model_config_named("tiny", &cfg, &err) < 0 || mdc_model_new(&cfg, &m, &err) < 0)
        return NULL;
    mdc_model_init(m, 3);
    if (mdc_engine_from_model(m, &eng, &err) < 0) return NULL;
    return eng;
}

static double heading_of(const float *pose) {
    const float *lh = pose + 3 * MDC_J_L_HIP, *rh = pose + 3 * MDC_J_R_HIP;
    return atan2(-(lh[2] - rh[2]), lh[0] - rh[0]);
}

static double wrap(double a) {
    while (a > M_PI) a -= 2 * M_PI;
    while (a < -M_PI) a += 2 * M_PI;
    return a;
}

static int run_all(const mdc_engine_t *eng, mdc_compose_t *c) {
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 64);
    mdc_error_t err = {{0}};
    int rc = ctx ? mdc_compose_run(eng, ctx, c, NULL, NULL, NULL, &err) : MDC_ENOMEM;
    if (rc < 0) fprintf(stderr, "compose run: %s\n", err.msg);
    mdc_ctx_free(ctx);
    return rc;
}

static mdc_engine_t *g_eng;

static void test_layout_bodies_none(void) {
    mdc_motion_t *a = walker(80, 50, 0.3, 1.2, 0, 0, 0), *b = walker(70, 30, 2.0, 0.0, 5, -3, 1);
    mdc_motion_t *cc = walker(90, 50, -1.0, 0.8, -2, 4, 2);
    mdc_compose_clip_t clips[3] = {{a, 0, 0}, {b, 5, 60}, {cc, 10, 0}};
    int gaps[2] = {30, 45};
    mdc_compose_params_t p = mdc_compose_default_params();
    p.place = MDC_PLACE_NONE;
    p.tp.sample.steps = 4;
    mdc_compose_t *c = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_compose_new(g_eng, clips, 3, gaps, &p, &c, &err) == 0, "%s", err.msg);
    if (!c) goto out;
    /* all junctions' jobs in one array: one batch per network call */
    mdc_job_t **jobs;
    T_CHECK(mdc_compose_jobs(c, &jobs) == 2, "jobs %d", mdc_compose_jobs(c, &jobs));
    T_CHECK(run_all(g_eng, c) == 0, "run");
    int parts[5];
    int total = mdc_compose_layout(c, parts);
    /* b: 60 frames at 30 Hz -> floor(59 * 50 / 30) + 1 = 99 at 50 Hz */
    T_CHECK(parts[0] == 80 && parts[1] == 30 && parts[2] == 99 && parts[3] == 45 && parts[4] == 80,
            "layout %d,%d,%d,%d,%d", parts[0], parts[1], parts[2], parts[3], parts[4]);
    mdc_motion_t *res = NULL;
    T_CHECK(mdc_compose_result(c, 0, &res, &err) == 0, "%s", err.msg);
    if (!res) goto out;
    T_CHECK(res->n_frames == total && total == 80 + 30 + 99 + 45 + 80, "total %d", total);
    /* bodies bit for bit: a as is, b trimmed then resampled, c trimmed */
    mdc_motion_t *bs = mdc_motion_slice(b, 5, 60), *br = NULL;
    mdc_motion_resample(bs, 50, &br, &err);
    size_t fsz = sizeof(float) * 51;
    T_CHECK(!memcmp(res->pos, a->pos, fsz * 80), "clip 0 body differs");
    T_CHECK(br && !memcmp(mdc_motion_at(res, 110, 0), br->pos, fsz * 99), "clip 1 body differs");
    T_CHECK(!memcmp(mdc_motion_at(res, 254, 0), mdc_motion_at(cc, 10, 0), fsz * 80),
            "clip 2 body differs");
    T_CHECK(mdc_motion_check_finite(res, &err) == 0, "non-finite output: %s", err.msg);
    mdc_seam_stats_t seams[2];
    T_CHECK(mdc_compose_seams(c, res, seams, &err) == 0, "%s", err.msg);
    T_CHECK(seams[0].pos_jump[0] > 0 && isfinite(seams[1].acc_jump[1]), "seams not computed");
    mdc_motion_free(bs);
    mdc_motion_free(br);
    mdc_motion_free(res);
out:
    mdc_compose_free(c);
    mdc_motion_free(a);
    mdc_motion_free(b);
    mdc_motion_free(cc);
}

/* Placement is a rigid ground-plane motion that continues the previous clip. */
static void test_placement(void) {
    mdc_motion_t *a = walker(100, 50, 0.5, 1.3, 1, 2, 0), *b = walker(100, 50, -2.2, 1.3, 9, -7, 0);
    mdc_compose_clip_t clips[2] = {{a, 0, 0}, {b, 0, 0}};
    int gaps[1] = {40};
    for (int place = MDC_PLACE_TRANSLATE; place <= MDC_PLACE_ALIGN; place++) {
        mdc_compose_params_t p = mdc_compose_default_params();
        p.place = place;
        p.tp.sample.steps = 2;
        mdc_compose_t *c = NULL;
        mdc_error_t err = {{0}};
        T_CHECK(mdc_compose_new(g_eng, clips, 2, gaps, &p, &c, &err) == 0, "%s", err.msg);
        if (!c) continue;
        const mdc_motion_t *pa = mdc_compose_clip(c, 0), *pb = mdc_compose_clip(c, 1);
        T_CHECK(!memcmp(pa->pos, a->pos, sizeof(float) * 51 * 100), "first clip moved");
        /* rigid: every joint's distance to the first pelvis kept; heights bit-identical */
        double worst = 0;
        int heights_same = 1;
        const float *o0 = mdc_motion_at(b, 0, 0), *o1 = mdc_motion_at(pb, 0, 0);
        for (int f = 0; f < 100; f++)
            for (int j = 0; j < 17; j++) {
                const float *q0 = mdc_motion_at(b, f, j), *q1 = mdc_motion_at(pb, f, j);
                double d0 = hypot(q0[0] - o0[0], q0[2] - o0[2]);
                double d1 = hypot(q1[0] - o1[0], q1[2] - o1[2]);
                worst = fmax(worst, fabs(d0 - d1));
                if (q0[1] != q1[1]) heights_same = 0;
            }
        printf("  place %s: rigid to %.2e m\n", mdc_place_name(place), worst);
        T_CHECK(worst < 1e-5, "placement not rigid: %g m", worst);
        T_CHECK(heights_same, "placement changed heights");
        /* continues A: B's first pelvis = A's last + carried velocity * gap time (1.3 m/s,
         * the mean of A's and the turned B's speed, over 41 frames at 50 Hz) */
        const float *al = mdc_motion_at(pa, 99, 0);
        double dist = hypot(o1[0] - al[0], o1[2] - al[2]);
        printf("  place %s: B starts %.3f m from A's end (expected %.3f)\n", mdc_place_name(place),
               dist, 1.3 * 41 / 50.0);
        /* mdc_compose_placement: the motion it reports takes b's frames to the placed ones
         * (p' = R(yaw) p + (dx, 0, dz), x' = c x + s z, z' = -s x + c z); clip 0 got none */
        mdc_placement_t h0, h1;
        T_CHECK(mdc_compose_placement(c, 0, &h0) == 0 && mdc_compose_placement(c, 1, &h1) == 0,
                "placement not reported");
        T_CHECK(h0.yaw == 0 && h0.dx == 0 && h0.dz == 0, "clip 0 reported as placed");
        T_CHECK(mdc_compose_placement(c, 2, &h1) == MDC_EINVAL, "clip 2 of 2 accepted");
        mdc_compose_placement(c, 1, &h1);
        double wp = 0, cy = cos(h1.yaw), sy = sin(h1.yaw);
        for (int f = 0; f < 100; f++)
            for (int j = 0; j < 17; j++) {
                const float *q0 = mdc_motion_at(b, f, j), *q1 = mdc_motion_at(pb, f, j);
                double x = cy * q0[0] + sy * q0[2] + h1.dx, z = -sy * q0[0] + cy * q0[2] + h1.dz;
                wp = fmax(wp, hypot(x - q1[0], z - q1[2]));
            }
        T_CHECK(wp < 1e-5, "reported placement misses the placed clip by %g m", wp);
        if (place == MDC_PLACE_ALIGN) {
            double dh = wrap(heading_of(mdc_motion_at(pb, 0, 0)) - heading_of(al));
            T_CHECK(fabs(dh) < 1e-5, "heading not aligned: %g rad", dh);
            T_CLOSE(dist, 1.3 * 41 / 50.0, 0.02);
            /* and B starts ahead of A, along A's heading */
            double fwd = sin(0.5) * (o1[0] - al[0]) + cos(0.5) * (o1[2] - al[2]);
            T_CHECK(fwd > 0.9 * dist, "B not ahead of A: %g of %g", fwd, dist);
        } else {
            double dh = wrap(heading_of(mdc_motion_at(pb, 0, 0)) - heading_of(o0));
            T_CHECK(fabs(dh) < 1e-5, "translate turned the clip: %g rad", dh);
        }
        mdc_compose_free(c);
    }
    mdc_motion_free(a);
    mdc_motion_free(b);
}

/* Same seed -> same result; junction k equals a standalone transition on the placed clips. */
static void test_reproducible_and_consistent(void) {
    mdc_motion_t *a = walker(60, 50, 0, 1, 0, 0, 0), *b = walker(60, 50, 1, 0.5, 0, 0, 1);
    mdc_motion_t *cc = walker(60, 50, 2, 1, 0, 0, 2);
    mdc_compose_clip_t clips[3] = {{a, 0, 0}, {b, 0, 0}, {cc, 0, 0}};
    int gaps[2] = {20, 150}; /* the second needs chained windows: more stages */
    mdc_compose_params_t p = mdc_compose_default_params();
    p.tp.sample.steps = 3;
    p.tp.sample.seed = 42;
    mdc_compose_t *c1 = NULL, *c2 = NULL;
    mdc_error_t err = {{0}};
    mdc_compose_new(g_eng, clips, 3, gaps, &p, &c1, &err);
    mdc_compose_new(g_eng, clips, 3, gaps, &p, &c2, &err);
    T_CHECK(c1 && c2, "%s", err.msg);
    if (!c1 || !c2) goto out;
    T_CHECK(mdc_transition_n_stages(mdc_compose_junction(c1, 1)) > 1, "long gap has 1 stage");
    run_all(g_eng, c1);
    run_all(g_eng, c2);
    mdc_motion_t *r1 = NULL, *r2 = NULL;
    mdc_compose_result(c1, 0, &r1, &err);
    mdc_compose_result(c2, 0, &r2, &err);
    T_CHECK(r1 && r2 && r1->n_frames == r2->n_frames &&
                !memcmp(r1->pos, r2->pos, sizeof(float) * 51 * r1->n_frames),
            "same seed, different result");
    /* junction 1 alone, on the placed clips, with the seed compose gave it */
    for (int k = 0; k < 2 && r1; k++) {
        mdc_transition_t *tr = mdc_compose_junction(c1, k);
        mdc_motion_t *g = NULL;
        mdc_compose_gap(c1, k, 0, &g, &err);
        int at = k == 0 ? 60 : 60 + 20 + 60;
        T_CHECK(g && !memcmp(mdc_motion_at(r1, at, 0), g->pos, sizeof(float) * 51 * gaps[k]),
                "junction %d: result differs from its gap", k);
        int his, gap;
        mdc_transition_layout(tr, &his, &gap, NULL);
        T_CHECK(gap == gaps[k], "junction %d gap %d", k, gap);
        mdc_motion_free(g);
    }
    /* different seeds give different junctions */
    mdc_compose_params_t q = p;
    q.tp.sample.seed = 43;
    mdc_compose_t *c3 = NULL;
    mdc_compose_new(g_eng, clips, 3, gaps, &q, &c3, &err);
    mdc_motion_t *r3 = NULL;
    if (c3 && run_all(g_eng, c3) == 0) mdc_compose_result(c3, 0, &r3, &err);
    T_CHECK(r3 && r1 &&
                memcmp(mdc_motion_at(r3, 60, 0), mdc_motion_at(r1, 60, 0), sizeof(float) * 51 * 20),
            "seed ignored");
    mdc_compose_free(c3);
    mdc_motion_free(r3);
    mdc_motion_free(r1);
    mdc_motion_free(r2);
out:
    mdc_compose_free(c1);
    mdc_compose_free(c2);
    mdc_motion_free(a);
    mdc_motion_free(b);
    mdc_motion_free(cc);
}

static void test_fifty_clips(void) {
    enum { N = 50 };
    mdc_motion_t *m[N];
    mdc_compose_clip_t clips[N];
    int gaps[N - 1];
    for (int k = 0; k < N; k++) {
        m[k] = walker(40 + k % 7, 50, k * 0.7, (k % 3) * 0.6, k, -k, k);
        clips[k] = (mdc_compose_clip_t){m[k], 0, 0};
        if (k < N - 1) gaps[k] = 10 + (k * 13) % 90;
    }
    mdc_compose_params_t p = mdc_compose_default_params();
    p.tp.sample.steps = 2;
    mdc_compose_t *c = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_compose_new(g_eng, clips, N, gaps, &p, &c, &err) == 0, "%s", err.msg);
    if (c) {
        mdc_job_t **jobs;
        T_CHECK(mdc_compose_jobs(c, &jobs) == N - 1, "jobs %d", mdc_compose_jobs(c, &jobs));
        T_CHECK(run_all(g_eng, c) == 0, "run");
        mdc_motion_t *res = NULL;
        T_CHECK(mdc_compose_result(c, 0, &res, &err) == 0, "%s", err.msg);
        int total = mdc_compose_layout(c, NULL), want = 0;
        for (int k = 0; k < N; k++) want += 40 + k % 7 + (k < N - 1 ? gaps[k] : 0);
        T_CHECK(res && res->n_frames == want && total == want, "frames %d, want %d",
                res ? res->n_frames : -1, want);
        T_CHECK(res && mdc_motion_check_finite(res, &err) == 0, "non-finite");
        mdc_motion_free(res);
    }
    mdc_compose_free(c);
    for (int k = 0; k < N; k++) mdc_motion_free(m[k]);
}

static void expect_refused(const mdc_compose_clip_t *clips, int n, const int *gaps,
                           const char *needle) {
    mdc_compose_params_t p = mdc_compose_default_params();
    mdc_compose_t *c = NULL;
    mdc_error_t err = {{0}};
    int rc = mdc_compose_new(g_eng, clips, n, gaps, &p, &c, &err);
    T_CHECK(rc < 0 && !c, "accepted (want '%s')", needle);
    T_CHECK(strstr(err.msg, needle) != NULL, "message '%s' lacks '%s'", err.msg, needle);
    mdc_compose_free(c);
}

static void test_refusals(void) {
    mdc_motion_t *a = walker(60, 50, 0, 1, 0, 0, 0), *b = walker(60, 50, 1, 1, 0, 0, 0);
    mdc_motion_t *nan = walker(60, 50, 0, 1, 0, 0, 0), *j16 = mdc_motion_new(60, 16, 50);
    mdc_motion_t *shortc = walker(3, 50, 0, 1, 0, 0, 0);
    mdc_motion_at(nan, 17, 4)[1] = NAN;
    int gaps[2] = {30, 30}, bad_gap[2] = {30, 0};
    mdc_compose_clip_t ok2[2] = {{a, 0, 0}, {b, 0, 0}};
    expect_refused(ok2, 1, gaps, "2 to");
    mdc_compose_clip_t c1[3] = {{a, 0, 0}, {b, 0, 0}, {j16, 0, 0}};
    expect_refused(c1, 3, gaps, "clip 2 has 16 joints");
    mdc_compose_clip_t c2[3] = {{a, 0, 0}, {nan, 0, 0}, {b, 0, 0}};
    expect_refused(c2, 3, gaps, "clip 1");
    expect_refused(c2, 3, gaps, "frame 17");
    mdc_compose_clip_t c3[2] = {{a, 50, 20}, {b, 0, 0}};
    expect_refused(c3, 2, gaps, "clip 0: trim [50, 70) outside its 60 frames");
    mdc_compose_clip_t c4[3] = {{a, 0, 0}, {b, 0, 0}, {a, 0, 0}};
    expect_refused(c4, 3, bad_gap, "gap 0 (after clip 1)");
    mdc_compose_clip_t c5[3] = {{a, 0, 0}, {shortc, 0, 0}, {b, 0, 0}};
    expect_refused(c5, 3, gaps, "junction 1 (clip 1 -> clip 2): clips too short");
    mdc_compose_clip_t c6[2] = {{a, 0, 0}, {NULL, 0, 0}};
    expect_refused(c6, 2, gaps, "clip 1 is missing");
    mdc_motion_free(a);
    mdc_motion_free(b);
    mdc_motion_free(nan);
    mdc_motion_free(j16);
    mdc_motion_free(shortc);
}

int main(void) {
    g_eng = tiny_engine();
    if (!g_eng) {
        fprintf(stderr, "cannot build the tiny model\n");
        return 1;
    }
    T_RUN(test_layout_bodies_none);
    T_RUN(test_placement);
    T_RUN(test_reproducible_and_consistent);
    T_RUN(test_fifty_clips);
    T_RUN(test_refusals);
    mdc_engine_free(g_eng);
    return T_DONE();
}
