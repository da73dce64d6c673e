/* Tests core/mmatch.c: a database of synthetic walking clips; a query window cut from a copy
 * of one clip, turned about the vertical and moved on the ground, finds the segment it came
 * from (on the stride) and the placed segment reproduces the window's gap frames; the
 * exclusion of the query's own frames; the GEMM search against a brute-force double loop;
 * and the seam blend, which makes the first and last gap frames continue the contexts. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mmatch.h"
#include "motion.h"
#include "rng.h"
#include "skeleton.h"
#include "testutil.h"

#define J MDC_H36M_JOINTS

/* A walker on a curved path with swinging limbs, each clip with its own rhythm. */
static mdc_motion_t *walker(int n, uint64_t seed) {
    mdc_motion_t *m = mdc_motion_new(n, J, 50);
    mdc_rng_t r;
    mdc_rng_seed(&r, seed);
    double rest[J][3], ph[J], fr = 1.5 + mdc_rng_uniform(&r), turn = 0.4 * mdc_rng_normal(&r);
    for (int j = 0; j < J; j++) {
        for (int a = 0; a < 3; a++) rest[j][a] = 0.3 * mdc_rng_normal(&r);
        ph[j] = 6.28 * mdc_rng_uniform(&r);
    }
    rest[0][0] = rest[0][1] = rest[0][2] = 0;
    rest[MDC_J_L_HIP][0] = 0.12, rest[MDC_J_L_HIP][1] = 0, rest[MDC_J_L_HIP][2] = 0;
    rest[MDC_J_R_HIP][0] = -0.12, rest[MDC_J_R_HIP][1] = 0, rest[MDC_J_R_HIP][2] = 0;
    double px = 0, pz = 0, head = 0;
    for (int f = 0; f < n; f++) {
        double t = f / 50.0;
        head += turn * sin(0.7 * t) / 50.0;
        px += 1.1 * sin(head) / 50.0, pz += 1.1 * cos(head) / 50.0;
        double c = cos(head), s = sin(head);
        for (int j = 0; j < J; j++) {
            double x = rest[j][0], y = rest[j][1] + (j ? 0.08 * sin(2 * M_PI * fr * t + ph[j]) : 0),
                   z = rest[j][2] + (j ? 0.1 * cos(2 * M_PI * fr * t + ph[j]) : 0);
            float *p = mdc_motion_at(m, f, j);
            p[0] = (float) (px + c * x + s * z);
            p[1] = (float) (0.9 + y + 0.02 * sin(4 * M_PI * fr * t));
            p[2] = (float) (pz - s * x + c * z);
        }
    }
    return m;
}

/* m turned by yaw about the vertical and moved by (dx, dz). */
static mdc_motion_t *moved(const mdc_motion_t *src, double yaw, double dx, double dz) {
    mdc_motion_t *m = mdc_motion_copy(src);
    const double c = cos(yaw), s = sin(yaw);
    for (int f = 0; f < m->n_frames; f++)
        for (int j = 0; j < J; j++) {
            float *p = mdc_motion_at(m, f, j);
            double x = p[0], z = p[2];
            p[0] = (float) (c * x + s * z + dx), p[2] = (float) (-s * x + c * z + dz);
        }
    return m;
}

static double max_diff(const mdc_motion_t *a, int fa, const mdc_motion_t *b, int fb, int n) {
    double e = 0;
    for (int t = 0; t < n; t++)
        for (int j = 0; j < J; j++)
            for (int k = 0; k < 3; k++)
                e = fmax(e, fabs(mdc_motion_at(a, fa + t, j)[k] - mdc_motion_at(b, fb + t, j)[k]));
    return e;
}

static void test_finds_and_places(void) {
    enum { NC = 4, GAP = 30 };
    mdc_motion_t *db[NC];
    for (int c = 0; c < NC; c++) db[c] = walker(300 + 40 * c, 10 + c);
    mdc_mmatch_params_t p = mdc_mmatch_default_params();
    mdc_mmatch_t *mm = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_mmatch_new((const mdc_motion_t *const *) db, NC, GAP, &p, &mm, &err) == 0, "%s",
            err.msg);
    if (!mm) return;
    printf("  %ld candidates at stride %d, %d features each\n", mdc_mmatch_n_candidates(mm),
           p.stride, mdc_mmatch_dim());
    /* a window of clip 2, frames a - 20 .. a + GAP + 20, the gap after frame a (window frame
     * 20); candidate starts are 1, 3, 5, ... at stride 2, so a = 131 is one of them */
    const int a = 131;
    mdc_motion_t *q = moved(db[2], 1.1, 3.0, -2.0);
    mdc_motion_t *win = mdc_motion_slice(q, a - 20, 20 + GAP + 20);
    float *qf = malloc(sizeof(float) * (size_t) mdc_mmatch_dim());
    mdc_mmatch_query(mm, win, 20, qf);
    long best = -1;
    double cost = -1;
    T_CHECK(mdc_mmatch_search(mm, qf, 1, NULL, &best, &cost, &err) == 0, "%s", err.msg);
    int start = -1;
    const mdc_motion_t *src = mdc_mmatch_candidate(mm, best, &start);
    printf("  query from clip 2 at frame %d (turned 1.1 rad, moved 3.6 m): found clip %d at %d, "
           "cost %.2e\n",
           a, src == db[2] ? 2 : -1, start, cost);
    T_CHECK(src == db[2] && start == a, "found start %d, want %d of clip 2", start, a);
    T_CHECK(cost < 1e-6, "cost %g of an exact match", cost);
    /* placing it reproduces the turned, moved frames */
    mdc_motion_t *out = mdc_motion_copy(win);
    for (int t = 21; t < 21 + GAP; t++)
        for (int j = 0; j < J; j++) memset(mdc_motion_at(out, t, j), 0, 3 * sizeof(float));
    T_CHECK(mdc_mmatch_apply(mm, best, out, 21, GAP) == 0, "apply failed");
    double e = max_diff(out, 21, win, 21, GAP);
    printf("  placed segment vs the window's own gap frames: max %.2e m\n", e);
    T_CHECK(e < 1e-4, "placed frames off by %g m", e);
    /* excluding the window's frames of its clip: another segment, which then gets blended */
    mdc_mmatch_exclude_t ex = {db[2], a - 40, a + GAP + 40};
    long b2 = -1;
    T_CHECK(mdc_mmatch_search(mm, qf, 1, &ex, &b2, NULL, &err) == 0, "%s", err.msg);
    mdc_mmatch_candidate(mm, b2, &start);
    T_CHECK(b2 != best && !(mdc_mmatch_candidate(mm, b2, NULL) == db[2] &&
                            start - 1 < a + GAP + 40 && a - 40 < start + GAP + 3),
            "an excluded segment answered");
    T_CHECK(mdc_mmatch_apply(mm, b2, out, 21, GAP) == 0, "apply failed");
    /* the blend: the first gap frame moves from A's last like the window does, the last one
     * arrives at B's first: both within a few cm of the true frames next to the seams */
    double ea = max_diff(out, 21, win, 21, 1), eb = max_diff(out, 20 + GAP, win, 20 + GAP, 1);
    double step = max_diff(win, 20, win, 21, 1);
    printf("  another segment, blended: seam frames off by %.3f | %.3f m (one frame of motion "
           "%.3f m)\n",
           ea, eb, step);
    T_CHECK(ea < 3 * step + 0.02 && eb < 3 * step + 0.02, "seams off by %g | %g", ea, eb);
    free(qf);
    mdc_motion_free(out), mdc_motion_free(win), mdc_motion_free(q);
    mdc_mmatch_free(mm);
    for (int c = 0; c < NC; c++) mdc_motion_free(db[c]);
}

/* The blocked GEMM search equals a plain double loop over every candidate. */
static void test_search_matches_brute_force(void) {
    enum { NC = 3, GAP = 12, NQ = 300 };
    mdc_motion_t *db[NC];
    for (int c = 0; c < NC; c++) db[c] = walker(2000 + 100 * c, 40 + c);
    mdc_mmatch_params_t p = mdc_mmatch_default_params();
    p.stride = 1;
    mdc_mmatch_t *mm = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_mmatch_new((const mdc_motion_t *const *) db, NC, GAP, &p, &mm, &err) == 0, "%s",
            err.msg);
    if (!mm) return;
    const int D = mdc_mmatch_dim();
    mdc_motion_t *other = walker(NQ * 3 + GAP + 10, 99);
    float *q = malloc(sizeof(float) * D * NQ), *f = malloc(sizeof(float) * D);
    for (int i = 0; i < NQ; i++) mdc_mmatch_query(mm, other, 1 + 3 * i, q + (size_t) i * D);
    long best[NQ];
    double cost[NQ];
    T_CHECK(mdc_mmatch_search(mm, q, NQ, NULL, best, cost, &err) == 0, "%s", err.msg);
    int worse = 0;
    double worst_gap = 0;
    for (int i = 0; i < NQ; i++) {
        double bc = INFINITY;
        for (long c = 0; c < mdc_mmatch_n_candidates(mm); c++) {
            int s;
            const mdc_motion_t *src = mdc_mmatch_candidate(mm, c, &s);
            mdc_mmatch_query(mm, src, s, f);
            double d2 = 0;
            for (int k = 0; k < D; k++)
                d2 += ((double) f[k] - q[(size_t) i * D + k]) *
                      ((double) f[k] - q[(size_t) i * D + k]);
            if (d2 < bc) bc = d2;
        }
        /* float GEMM costs may pick a candidate within rounding of the best */
        if (cost[i] > bc * (1 + 1e-4) + 1e-6) worse++;
        worst_gap = fmax(worst_gap, cost[i] - bc);
    }
    printf("  %d queries x %ld candidates: %d worse than the brute-force best (largest excess "
           "%.2e)\n",
           NQ, mdc_mmatch_n_candidates(mm), worse, worst_gap);
    T_CHECK(worse == 0, "%d queries got a worse candidate", worse);
    free(q), free(f);
    mdc_motion_free(other);
    mdc_mmatch_free(mm);
    for (int c = 0; c < NC; c++) mdc_motion_free(db[c]);
}

static void test_errors(void) {
    mdc_motion_t *m = walker(20, 1);
    const mdc_motion_t *db[1] = {m};
    mdc_mmatch_params_t p = mdc_mmatch_default_params();
    mdc_mmatch_t *mm = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_mmatch_new(db, 1, 30, &p, &mm, &err) == MDC_ENOTFOUND && !mm,
            "a clip shorter than the segment was indexed");
    printf("  short database: %s\n", err.msg);
    p.stride = 0;
    T_CHECK(mdc_mmatch_new(db, 1, 5, &p, &mm, &err) == MDC_EINVAL, "stride 0 accepted");
    p = mdc_mmatch_default_params();
    T_CHECK(mdc_mmatch_new(db, 1, 5, &p, &mm, &err) == 0, "%s", err.msg);
    float *q = malloc(sizeof(float) * (size_t) mdc_mmatch_dim());
    mdc_mmatch_query(mm, m, 5, q);
    mdc_mmatch_exclude_t ex = {m, 0, 20};
    long b;
    T_CHECK(mdc_mmatch_search(mm, q, 1, &ex, &b, NULL, &err) == MDC_ENOTFOUND,
            "a fully excluded database answered");
    free(q);
    mdc_mmatch_free(mm);
    mdc_motion_free(m);
}

int main(void) {
    T_RUN(test_finds_and_places);
    T_RUN(test_search_matches_brute_force);
    T_RUN(test_errors);
    return T_DONE();
}
