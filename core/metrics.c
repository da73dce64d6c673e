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
#include "status.h"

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

double mdc_metric_mpjpe(const float *preds, int K, const float *gt, int T, int J) {
    double best = INFINITY;
    const size_t D = (size_t) 3 * J;
    for (int k = 0; k < K; k++) {
        const float *p = preds + (size_t) k * T * D;
        double sum = 0;
        for (size_t i = 0; i < (size_t) T * J; i++) {
            double dx = (double) p[3 * i] - gt[3 * i], dy = (double) p[3 * i + 1] - gt[3 * i + 1],
                   dz = (double) p[3 * i + 2] - gt[3 * i + 2];
            sum += sqrt(dx * dx + dy * dy + dz * dz);
        }
        double mean = T > 0 && J > 0 ? sum / ((double) T * J) : 0;
        if (mean < best) best = mean;
    }
    return K > 0 ? best : 0;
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

double mdc_metric_float(const mdc_motion_t *m, int first, int count, double floor_y,
                        double height, double *lift) {
    int f0 = first < 0 ? 0 : first, f1 = first + count > m->n_frames ? m->n_frames : first + count;
    int n_float = 0;
    double sum = 0;
    for (int f = f0; f < f1; f++) {
        double h = fmin(mdc_motion_at(m, f, feet[0])[1], mdc_motion_at(m, f, feet[1])[1]) - floor_y;
        sum += h;
        n_float += h > height;
    }
    if (lift) *lift = f1 > f0 ? sum / (f1 - f0) : 0;
    return f1 > f0 ? (double) n_float / (f1 - f0) : 0;
}

/* ------------------------------------------------------------------ joint angles */

const char *const mdc_metric_angle_names[MDC_METRIC_N_ANGLES] = {
    "r_knee", "l_knee", "r_elbow", "l_elbow", "r_hip", "l_hip",
    "r_shoulder", "l_shoulder", "spine", "neck"};

/* (a, b, c): the angle at b between b->a and b->c. */
static const int angle_joints[MDC_METRIC_N_ANGLES][3] = {
    {MDC_J_R_HIP, MDC_J_R_KNEE, MDC_J_R_ANKLE},       {MDC_J_L_HIP, MDC_J_L_KNEE, MDC_J_L_ANKLE},
    {MDC_J_R_SHOULDER, MDC_J_R_ELBOW, MDC_J_R_WRIST}, {MDC_J_L_SHOULDER, MDC_J_L_ELBOW, MDC_J_L_WRIST},
    {MDC_J_SPINE, MDC_J_R_HIP, MDC_J_R_KNEE},         {MDC_J_SPINE, MDC_J_L_HIP, MDC_J_L_KNEE},
    {MDC_J_THORAX, MDC_J_R_SHOULDER, MDC_J_R_ELBOW},  {MDC_J_THORAX, MDC_J_L_SHOULDER, MDC_J_L_ELBOW},
    {MDC_J_PELVIS, MDC_J_SPINE, MDC_J_THORAX},        {MDC_J_THORAX, MDC_J_NECK, MDC_J_HEAD}};

void mdc_metric_angles(const mdc_motion_t *m, int frame, double *out) {
    const float *lh = mdc_motion_at(m, frame, MDC_J_L_HIP), *rh = mdc_motion_at(m, frame, MDC_J_R_HIP);
    const double L[3] = {(double) lh[0] - rh[0], (double) lh[1] - rh[1], (double) lh[2] - rh[2]};
    for (int i = 0; i < MDC_METRIC_N_ANGLES; i++) {
        const float *a = mdc_motion_at(m, frame, angle_joints[i][0]);
        const float *b = mdc_motion_at(m, frame, angle_joints[i][1]);
        const float *c = mdc_motion_at(m, frame, angle_joints[i][2]);
        double u[3], v[3];
        for (int k = 0; k < 3; k++) u[k] = (double) a[k] - b[k], v[k] = (double) c[k] - b[k];
        double dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        double x[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
        double cr = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        double deg = atan2(cr, dot) * (180.0 / M_PI);
        if (i < 2) {
            /* Knee: with the thigh t = knee - hip = -u and the shank s = v, a normal bend has
             * (t x s) along the hips' left axis; u x v = -(t x s), so a normal bend gives
             * (u x v) . L < 0 and the interior angle stays below 180. */
            double side = x[0] * L[0] + x[1] * L[1] + x[2] * L[2];
            if (side > 0) deg = 360.0 - deg;
        }
        out[i] = deg;
    }
}

int mdc_metric_angle_range(const mdc_motion_t *const *clips, int n, int frame_step, double q_lo,
                           double q_hi, mdc_angle_range_t *out) {
    if (frame_step < 1) frame_step = 1;
    size_t total = 0;
    for (int c = 0; c < n; c++) total += (size_t) (clips[c]->n_frames + frame_step - 1) / frame_step;
    memset(out, 0, sizeof *out);
    if (total == 0) return MDC_EINVAL;
    double *v = malloc(sizeof(double) * total * MDC_METRIC_N_ANGLES);
    if (!v) return MDC_ENOMEM;
    size_t k = 0;
    for (int c = 0; c < n; c++)
        for (int f = 0; f < clips[c]->n_frames; f += frame_step, k++) {
            double a[MDC_METRIC_N_ANGLES];
            mdc_metric_angles(clips[c], f, a);
            for (int i = 0; i < MDC_METRIC_N_ANGLES; i++) v[(size_t) i * total + k] = a[i];
        }
    for (int i = 0; i < MDC_METRIC_N_ANGLES; i++) {
        out->lo[i] = mdc_metric_quantile(v + (size_t) i * total, total, q_lo);
        out->hi[i] = mdc_metric_quantile(v + (size_t) i * total, total, q_hi);
    }
    out->n_frames = (long) total;
    free(v);
    return MDC_OK;
}

double mdc_metric_angle_violation(const mdc_motion_t *m, int first, int count,
                                  const mdc_angle_range_t *r, double *max_excess, double *excess) {
    int f0 = first < 0 ? 0 : first, f1 = first + count > m->n_frames ? m->n_frames : first + count;
    double worst = 0, ex[MDC_METRIC_N_ANGLES] = {0};
    int n_out = 0;
    for (int f = f0; f < f1; f++) {
        double a[MDC_METRIC_N_ANGLES];
        mdc_metric_angles(m, f, a);
        int any = 0;
        for (int i = 0; i < MDC_METRIC_N_ANGLES; i++) {
            double e = a[i] < r->lo[i] ? r->lo[i] - a[i] : a[i] > r->hi[i] ? a[i] - r->hi[i] : 0;
            if (e > 0) any = 1;
            if (e > ex[i]) ex[i] = e;
            if (e > worst) worst = e;
        }
        n_out += any;
    }
    if (max_excess) *max_excess = worst;
    if (excess) memcpy(excess, ex, sizeof ex);
    return f1 > f0 ? (double) n_out / (f1 - f0) : 0;
}

/* ------------------------------------------------------------------ joint speed */

static double joint_step_speed(const mdc_motion_t *m, int t, int j) {
    const float *p = mdc_motion_at(m, t, j), *q = mdc_motion_at(m, t + 1, j);
    double dx = (double) q[0] - p[0], dy = (double) q[1] - p[1], dz = (double) q[2] - p[2];
    return sqrt(dx * dx + dy * dy + dz * dz) * m->rate;
}

void mdc_metric_joint_speed_max(const mdc_motion_t *m, int first, int count, double *out) {
    int t0 = first < 0 ? 0 : first, t1 = first + count > m->n_frames ? m->n_frames : first + count;
    for (int j = 0; j < MDC_H36M_JOINTS; j++) {
        double best = 0;
        for (int t = t0; t + 1 < t1; t++) {
            double s = joint_step_speed(m, t, j);
            if (s > best) best = s;
        }
        out[j] = best;
    }
}

double mdc_metric_speed_ratio(const mdc_motion_t *m, int first, int count, const double *ref) {
    int t0 = first - 1, t1 = first + count - 1; /* inclusive steps, as mdc_metric_skating */
    if (t0 < 0) t0 = 0;
    if (t1 > m->n_frames - 2) t1 = m->n_frames - 2;
    double worst = 0;
    for (int j = 0; j < MDC_H36M_JOINTS; j++) {
        if (!(ref[j] >= 1e-3)) continue;
        for (int t = t0; t <= t1; t++) {
            double r = joint_step_speed(m, t, j) / ref[j];
            if (r > worst) worst = r;
        }
    }
    return worst;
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
