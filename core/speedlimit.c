/*
 * speedlimit.c - upper-body joint speeds of generated frames within the clips' (speedlimit.h).
 *
 * Design. The sequence is a's last frame, the n generated frames, b's first frame; only the
 * generated ones change. A pass finds every (joint, step) of the upper body over its cap
 * and marks the frames around that step (SPREAD on each side, one more every 4 passes) for
 * the bones of the joint's chain (the joint, its parents up to the spine). Marked bone
 * vectors take the 1-2-1 mean of their neighbours in time (INNER sweeps, each from the frames
 * before it; faded out over SEAM_FADE frames next to a seam), are scaled back to their own
 * length, and the upper body is rebuilt from the pelvis outwards. A pelvis over its own cap
 * (the network's trajectory surging with each step) is smoothed the same way as a point,
 * the legs moving with it. A step over
 * its cap gets slower with each pass while its neighbours take up the difference, so a
 * burst spreads until every step is under the cap.
 */
#include "speedlimit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skeleton.h"

enum { J = MDC_H36M_JOINTS, J3 = 3 * MDC_H36M_JOINTS, FIRST = MDC_J_SPINE };

/* Frames on each side of a step over its cap that a pass smooths. */
#define SPREAD 3
/* Frames next to a seam over which the smoothing fades in. */
#define SEAM_FADE 6
/* Smoothing sweeps per pass over the marked frames. */
#define INNER 4

/* Top speed of each joint over the steps of m (m/s). */
static void top_speed(const mdc_motion_t *m, double rate, double *top) {
    for (int t = 0; t + 1 < m->n_frames; t++)
        for (int j = 0; j < J; j++) {
            const float *p = mdc_motion_at(m, t, j), *q = mdc_motion_at(m, t + 1, j);
            double dx = (double) q[0] - p[0], dy = (double) q[1] - p[1], dz = (double) q[2] - p[2];
            double v = sqrt(dx * dx + dy * dy + dz * dz) * rate;
            if (v > top[j]) top[j] = v;
        }
}

static double step_speed(const float *p, const float *q, double rate) {
    double dx = (double) q[0] - p[0], dy = (double) q[1] - p[1], dz = (double) q[2] - p[2];
    return sqrt(dx * dx + dy * dy + dz * dz) * rate;
}

/* legs 0: the pelvis and the upper body (movable bones spine..wrists); 1: the legs' knees
 * and ankles (bones hip->knee, knee->ankle), frames where frozen[f * 2 + side] is set left
 * alone (frozen may be NULL). */
static int limit(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b, double factor,
                 int max_iter, int legs, const unsigned char *frozen, mdc_speedlimit_stats_t *st,
                 mdc_error_t *err) {
    unsigned char movable[J] = {0};
    if (legs)
        movable[MDC_J_R_KNEE] = movable[MDC_J_R_ANKLE] = 1,
        movable[MDC_J_L_KNEE] = movable[MDC_J_L_ANKLE] = 1;
    else
        for (int k = FIRST; k < J; k++) movable[k] = 1;
    mdc_speedlimit_stats_t s;
    memset(&s, 0, sizeof s);
    if (st) *st = s;
    if (!a || !b || a->n_joints != J || b->n_joints != J || a->n_frames < 1 || b->n_frames < 1)
        return mdc_error_set(err, MDC_ESHAPE, "speed limit: clips need 17 joints and frames");
    if (!(factor > 0) || n < 1) return MDC_OK;
    const double rate = a->rate > 0 ? a->rate : 50.0;
    double cap[J] = {0};
    top_speed(a, rate, cap);
    top_speed(b, rate, cap);
    for (int j = 0; j < J; j++) cap[j] = factor * (cap[j] > 1.0 ? cap[j] : 1.0);
    /* seq row i: -1 (a's last), 0..n-1 (gen), n (b's first) */
    const float *pa = mdc_motion_at(a, a->n_frames - 1, 0), *pb = mdc_motion_at(b, 0, 0);
    const int N = n + 2;
    float *old = malloc(sizeof(float) * (size_t) N * J3);
    unsigned char *mark = calloc((size_t) N * J, 1);
    if (!old || !mark) {
        free(old), free(mark);
        return mdc_error_set(err, MDC_ENOMEM, "speed limit: out of memory for %d frames", n);
    }
    memcpy(old, pa, sizeof(float) * J3);
    memcpy(old + (size_t) (n + 1) * J3, pb, sizeof(float) * J3);
    for (int pass = 0; pass <= max_iter; pass++) {
        memcpy(old + J3, gen, sizeof(float) * (size_t) n * J3);
        memset(mark, 0, (size_t) N * J);
        /* the marked span widens with the passes, so a long burst spreads over more frames */
        const int spread = SPREAD + pass / 4;
        int over = 0;
        double worst = 0;
        for (int i = 0; i + 1 < N; i++) {
            /* what the pelvis does alone the upper body's bones cannot slow down */
            const double vp = step_speed(old + (size_t) i * J3, old + (size_t) (i + 1) * J3, rate);
            /* a pelvis over its own cap (the trajectory surging) is smoothed as a point; the
             * whole body moves with it */
            if (!legs && vp > cap[0]) {
                over++;
                if (vp / cap[0] > worst) worst = vp / cap[0];
                for (int f = i - spread + 1; f <= i + spread; f++)
                    if (f >= 1 && f <= n) mark[(size_t) f * J] = 1;
            }
            for (int j = 1; j < J; j++) {
                if (!movable[j]) continue;
                const int side = j < MDC_J_L_HIP ? 0 : 1; /* legs: right 1-3, left 4-6 */
                if (legs && frozen &&
                    ((i >= 1 && i <= n && frozen[(size_t) (i - 1) * 2 + side]) ||
                     (i + 1 <= n && frozen[(size_t) i * 2 + side])))
                    continue;
                double c = cap[j] > vp ? cap[j] : vp;
                double r = step_speed(old + (size_t) i * J3 + 3 * j,
                                      old + (size_t) (i + 1) * J3 + 3 * j, rate) /
                           c;
                if (r > worst) worst = r;
                if (!(r > 1.0)) continue;
                over++;
                for (int k = j; k > 0 && movable[k]; k = mdc_h36m_parents[k])
                    for (int f = i - spread + 1; f <= i + spread; f++)
                        if (f >= 1 && f <= n &&
                            !(legs && frozen && frozen[(size_t) (f - 1) * 2 + side]))
                            mark[(size_t) f * J + k] = 1;
            }
        }
        if (pass == 0) s.over_before = over, s.worst_before = worst;
        s.over_after = over, s.worst_after = worst;
        if (!over || pass == max_iter) break;
        s.passes++;
        for (int it = 0; it < INNER; it++) {
            if (it) memcpy(old + J3, gen, sizeof(float) * (size_t) n * J3);
            for (int f = 1; f <= n; f++) {
                const float *P0 = old + (size_t) (f - 1) * J3, *P1 = old + (size_t) f * J3,
                            *P2 = old + (size_t) (f + 1) * J3;
                float *o = gen + (size_t) (f - 1) * J3;
                int any = mark[(size_t) f * J];
                for (int k = 1; k < J; k++) any |= mark[(size_t) f * J + k];
                if (!any) continue;
                /* next to a seam the smoothing fades out (the known frames' velocity and
                 * acceleration carry on into the gap, as seam blending made them) */
                const int ds = f < n + 1 - f ? f : n + 1 - f;
                const double x = (double) ds / (SEAM_FADE + 1);
                const double wf = x >= 1 ? 1.0 : x * x * x * (x * (6 * x - 15) + 10);
                if (mark[(size_t) f * J]) {
                    /* the pelvis point: 1-2-1 in time; the legs move with it (the upper body
                     * is rebuilt on it below) */
                    double d[3];
                    for (int c = 0; c < 3; c++)
                        d[c] = wf * (0.25 * P0[c] - 0.5 * P1[c] + 0.25 * P2[c]);
                    for (int k = 0; k < FIRST; k++)
                        for (int c = 0; c < 3; c++) o[3 * k + c] = (float) (P1[3 * k + c] + d[c]);
                }
                for (int k = 1; k < J; k++) {
                    if (!movable[k]) continue;
                    const int par = mdc_h36m_parents[k];
                    double v[3], L = 0, M = 0;
                    for (int c = 0; c < 3; c++) {
                        double b1 = (double) P1[3 * k + c] - P1[3 * par + c];
                        L += b1 * b1;
                        if (mark[(size_t) f * J + k]) {
                            double b0 = (double) P0[3 * k + c] - P0[3 * par + c];
                            double b2 = (double) P2[3 * k + c] - P2[3 * par + c];
                            v[c] = b1 + wf * (0.25 * b0 - 0.5 * b1 + 0.25 * b2);
                        } else {
                            v[c] = b1;
                        }
                        M += v[c] * v[c];
                    }
                    double sc = M > 1e-18 ? sqrt(L / M) : 1.0;
                    /* parents come before children in the joint order */
                    for (int c = 0; c < 3; c++) o[3 * k + c] = (float) (o[3 * par + c] + sc * v[c]);
                }
            }
        }
    }
    free(old), free(mark);
    if (st) *st = s;
    return MDC_OK;
}

int mdc_speed_limit(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b, double factor,
                    int max_iter, mdc_speedlimit_stats_t *st, mdc_error_t *err) {
    return limit(gen, n, a, b, factor, max_iter, 0, NULL, st, err);
}

int mdc_speed_limit_legs(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b,
                         double factor, int max_iter, const unsigned char *frozen,
                         mdc_speedlimit_stats_t *st, mdc_error_t *err) {
    return limit(gen, n, a, b, factor, max_iter, 1, frozen, st, err);
}
