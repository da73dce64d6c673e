/*
 * metrics.c - accuracy, diversity and transition-quality metrics over motions.
 *
 * Design. The functions are small, pure loops in double precision so that `mdc eval` and
 * the tests agree to the last digit they print, whatever order windows are scored in. The
 * accuracy metrics follow HumanMAC's utils/metrics.py as reference §6 restates it: the L2
 * norm over the stacked pose vector of a frame, best of K per window, a multimodal set keyed
 * on the last observed pose (threshold 0.5, the window itself included). The transition
 * metrics follow the definitions their papers' code uses (reference anchors.md A.3), with
 * the two adaptations a 17-joint, 50 Hz skeleton needs and the header documents: ankles for
 * feet with a floor taken from the clip, and jerk in physical units (m/s^3) so figures at
 * different model rates compare. Nothing here allocates except the quantile's caller-owned
 * sort and the multimodal index list the caller sizes.
 */
#include "metrics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skeleton.h"

/* ------------------------------------------------------------------ pose vectors */

void mdc_metric_rootrel(const mdc_motion_t *m, int first, int count, float *out) {
    for (int t = 0; t < count; t++) {
        const float *root = mdc_motion_at(m, first + t, 0);
        for (int j = 1; j < MDC_H36M_JOINTS; j++) {
            const float *p = mdc_motion_at(m, first + t, j);
            float *o = out + (size_t) t * MDC_METRIC_POSE_DIM + (size_t) (j - 1) * 3;
            for (int a = 0; a < 3; a++) o[a] = p[a] - root[a];
        }
    }
}

void mdc_metric_pelvis(const mdc_motion_t *m, int first, int count, float *out) {
    for (int t = 0; t < count; t++)
        memcpy(out + (size_t) t * 3, mdc_motion_at(m, first + t, 0), 3 * sizeof(float));
}

/* ------------------------------------------------------------------ accuracy, diversity */

static double frame_dist(const float *a, const float *b, int D) {
    double s = 0;
    for (int d = 0; d < D; d++) {
        double e = (double) a[d] - b[d];
        s += e * e;
    }
    return sqrt(s);
}

/* Mean over frames and last-frame distance of one sample against one future. */
static void de_one(const float *pred, const float *gt, int T, int D, double *mean, double *last) {
    double s = 0, d = 0;
    for (int t = 0; t < T; t++) {
        d = frame_dist(pred + (size_t) t * D, gt + (size_t) t * D, D);
        s += d;
    }
    *mean = T > 0 ? s / T : 0;
    *last = d;
}

void mdc_metric_de(const float *preds, int K, const float *gt, int T, int D, double *ade,
                   double *fde) {
    double best_a = INFINITY, best_f = INFINITY;
    for (int k = 0; k < K; k++) {
        double a, f;
        de_one(preds + (size_t) k * T * D, gt, T, D, &a, &f);
        if (a < best_a) best_a = a;
        if (f < best_f) best_f = f;
    }
    if (ade) *ade = K > 0 ? best_a : 0;
    if (fde) *fde = K > 0 ? best_f : 0;
}

double mdc_metric_apd(const float *preds, int K, int T, int D) {
    if (K < 2) return 0;
    const size_t n = (size_t) T * D;
    double sum = 0;
    for (int a = 0; a < K; a++)
        for (int b = a + 1; b < K; b++) sum += frame_dist(preds + a * n, preds + b * n, (int) n);
    return sum / (0.5 * K * (K - 1));
}

int mdc_metric_mm_set(const float *keys, int n, int D, int i, double thr, int *idx) {
    int c = 0;
    const float *ki = keys + (size_t) i * D;
    for (int j = 0; j < n; j++)
        if (j == i || frame_dist(ki, keys + (size_t) j * D, D) < thr) idx[c++] = j;
    return c;
}

void mdc_metric_mm_de(const float *preds, int K, const float *const *gts, int n_gt, int T, int D,
                      double *mmade, double *mmfde) {
    double sa = 0, sf = 0;
    for (int g = 0; g < n_gt; g++) {
        double a, f;
        mdc_metric_de(preds, K, gts[g], T, D, &a, &f);
        sa += a;
        sf += f;
    }
    if (mmade) *mmade = n_gt > 0 ? sa / n_gt : 0;
    if (mmfde) *mmfde = n_gt > 0 ? sf / n_gt : 0;
}

/* ------------------------------------------------------------------ bones */

static double bone_len(const mdc_motion_t *m, int f, int j) {
    const float *p = mdc_motion_at(m, f, j), *q = mdc_motion_at(m, f, mdc_h36m_parents[j]);
    double dx = (double) p[0] - q[0], dy = (double) p[1] - q[1], dz = (double) p[2] - q[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

void mdc_metric_bone_lengths(const mdc_motion_t *m, int first, int count, double *len) {
    len[0] = 0;
    for (int j = 1; j < MDC_H36M_JOINTS; j++) {
        double s = 0;
        for (int t = 0; t < count; t++) s += bone_len(m, first + t, j);
        len[j] = count > 0 ? s / count : 0;
    }
}

double mdc_metric_bone_error(const mdc_motion_t *m, int first, int count, const double *ref) {
    if (count <= 0) return 0;
    double s = 0;
    for (int t = 0; t < count; t++)
        for (int j = 1; j < MDC_H36M_JOINTS; j++) s += fabs(bone_len(m, first + t, j) - ref[j]);
    return s / ((double) count * (MDC_H36M_JOINTS - 1));
}

/* ------------------------------------------------------------------ foot skating */

mdc_skate_params_t mdc_skate_default_params(void) {
    mdc_skate_params_t p = {.height = 0.05, .speed = 0.5, .avg_window = 5};
    return p;
}

static const int feet[2] = {MDC_J_L_ANKLE, MDC_J_R_ANKLE};

double mdc_metric_floor(const mdc_motion_t *m) {
    double lo = INFINITY;
    for (int f = 0; f < m->n_frames; f++)
        for (int k = 0; k < 2; k++) {
            double y = mdc_motion_at(m, f, feet[k])[1];
            if (y < lo) lo = y;
        }
    return m->n_frames > 0 ? lo : 0;
}

/* Horizontal speed of joint j over the step t -> t+1. */
static double step_speed(const mdc_motion_t *m, int t, int j) {
    const float *p = mdc_motion_at(m, t, j), *q = mdc_motion_at(m, t + 1, j);
    double dx = (double) q[0] - p[0], dz = (double) q[2] - p[2];
    return sqrt(dx * dx + dz * dz) * m->rate;
}

double mdc_metric_skating(const mdc_motion_t *m, int first, int count, double floor_y,
                          const mdc_skate_params_t *p) {
    const int n_steps = m->n_frames - 1;        /* steps t -> t+1, t in [0, n_steps) */
    int t0 = first - 1, t1 = first + count - 1; /* inclusive range of steps */
    if (t0 < 0) t0 = 0;
    if (t1 > n_steps - 1) t1 = n_steps - 1;
    if (t1 < t0) return 0;
    const int half = p->avg_window > 1 ? p->avg_window / 2 : 0;
    int skating = 0;
    for (int t = t0; t <= t1; t++) {
        int any = 0;
        for (int k = 0; k < 2 && !any; k++) {
            int j = feet[k];
            double h0 = mdc_motion_at(m, t, j)[1] - floor_y;
            double h1 = mdc_motion_at(m, t + 1, j)[1] - floor_y;
            if (!(h0 < p->height && h1 < p->height)) continue;
            if (!(step_speed(m, t, j) > p->speed)) continue;
            /* The moving average is centred, clipped at the ends of the motion (GMD pads
             * with zeros, which would under-count skating at a motion's first steps). */
            int a = t - half, b = t + (p->avg_window > 1 ? p->avg_window - 1 - half : 0);
            if (a < 0) a = 0;
            if (b > n_steps - 1) b = n_steps - 1;
            double s = 0;
            for (int u = a; u <= b; u++) s += step_speed(m, u, j);
            if (s / (b - a + 1) > p->speed) any = 1;
        }
        skating += any;
    }
    return (double) skating / (t1 - t0 + 1);
}

double mdc_metric_penetration(const mdc_motion_t *m, int first, int count, double floor_y,
                              double tol, double *below) {
    int f0 = first < 0 ? 0 : first, f1 = first + count > m->n_frames ? m->n_frames : first + count;
    double depth = 0;
    int n_below = 0;
    for (int f = f0; f < f1; f++) {
        int any = 0;
        for (int k = 0; k < 2; k++) {
            double d = floor_y - mdc_motion_at(m, f, feet[k])[1];
            if (d > depth) depth = d;
            any |= d > tol;
        }
        n_below += any;
    }
    if (below) *below = f1 > f0 ? (double) n_below / (f1 - f0) : 0;
    return depth;
}

/* ------------------------------------------------------------------ jerk */

int mdc_metric_jerk_curve(const mdc_motion_t *m, int first, int count, double *out) {
    const double r3 = m->rate * m->rate * m->rate;
    const int n = count + 3;
    for (int i = 0; i < n; i++) {
        int f = first + i;
        out[i] = 0;
        if (f < 3 || f >= m->n_frames) continue;
        double worst = 0;
        for (int j = 0; j < m->n_joints; j++) {
            const float *p0 = mdc_motion_at(m, f, j), *p1 = mdc_motion_at(m, f - 1, j);
            const float *p2 = mdc_motion_at(m, f - 2, j), *p3 = mdc_motion_at(m, f - 3, j);
            double l1 = 0;
            for (int a = 0; a < 3; a++)
                l1 += fabs((double) p0[a] - 3.0 * p1[a] + 3.0 * p2[a] - (double) p3[a]);
            if (l1 > worst) worst = l1;
        }
        out[i] = worst * r3;
    }
    return n;
}

double mdc_metric_peak(const double *curve, int n) {
    double w = 0;
    for (int i = 0; i < n; i++)
        if (curve[i] > w) w = curve[i];
    return w;
}

double mdc_metric_auj(const double *curve, const double *gt, int n, double rate) {
    double s = 0;
    for (int i = 0; i < n; i++) s += fabs(curve[i] - gt[i]);
    return rate > 0 ? s / rate : s;
}

/* ------------------------------------------------------------------ real-motion statistics */

int mdc_metric_acc_change(const mdc_motion_t *m, double *out) {
    const double r2 = m->rate * m->rate;
    int c = 0;
    for (int f = 3; f < m->n_frames; f++) {
        double worst = 0;
        for (int j = 0; j < m->n_joints; j++) {
            const float *p0 = mdc_motion_at(m, f, j), *p1 = mdc_motion_at(m, f - 1, j);
            const float *p2 = mdc_motion_at(m, f - 2, j), *p3 = mdc_motion_at(m, f - 3, j);
            double s = 0;
            for (int a = 0; a < 3; a++) {
                double d = (double) p0[a] - 3.0 * p1[a] + 3.0 * p2[a] - (double) p3[a];
                s += d * d;
            }
            if (s > worst) worst = s;
        }
        out[c++] = sqrt(worst) * r2;
    }
    return c;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

double mdc_metric_quantile(double *v, size_t n, double q) {
    if (n == 0) return 0;
    qsort(v, n, sizeof *v, cmp_double);
    if (q <= 0) return v[0];
    if (q >= 1) return v[n - 1];
    double pos = q * (double) (n - 1);
    size_t lo = (size_t) floor(pos);
    double fr = pos - (double) lo;
    return lo + 1 < n ? v[lo] + fr * (v[lo + 1] - v[lo]) : v[lo];
}
