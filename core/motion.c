/*
 * motion.c - the motion container: allocation, slicing, resampling, and dispatch of the file
 * readers and writers by extension (see motion.h).
 *
 * Design. A motion is one float block (n_frames, n_joints, 3) plus its rate; every function
 * returns a fresh object and never modifies its input, so clips can be shared read-only.
 *
 * Resampling position-only motions (the BVH path resamples channels instead, see bvh.c):
 * when downsampling, a Blackman-windowed sinc low-pass at 0.9 x the output Nyquist frequency
 * first removes what the new rate cannot represent (point-reflected edges, so a trajectory's
 * linear trend survives at the ends); then each joint's 3-D path is evaluated with the
 * centripetal Catmull-Rom spline (alpha = 1/2, Barry-Goldman pyramid; Yuksel et al. 2011),
 * which never overshoots into cusps or self-intersections at sharp turns the way the uniform
 * spline can. Time within a segment maps linearly onto the segment's knot interval.
 */
#include "motion.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "bvh.h"
#include "motion_internal.h"
#include "skelmap.h"

/* Caps that keep a hostile file from asking for absurd memory (2^31 floats = 8 GiB). */
#define MAX_FRAMES 10000000
#define MAX_JOINTS 4096
#define MAX_VALUES ((size_t) 1 << 31)

mdc_motion_t *mdc_motion_new(int n_frames, int n_joints, double rate) {
    if (n_frames <= 0 || n_joints <= 0 || n_frames > MAX_FRAMES || n_joints > MAX_JOINTS)
        return NULL;
    if ((size_t) n_frames * (size_t) n_joints * 3 > MAX_VALUES) return NULL;
    if (!(rate > 0 && isfinite(rate))) return NULL;
    mdc_motion_t *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->pos = calloc((size_t) n_frames * n_joints * 3, sizeof *m->pos);
    if (!m->pos) {
        free(m);
        return NULL;
    }
    m->n_frames = n_frames, m->n_joints = n_joints, m->rate = rate;
    return m;
}

void mdc_motion_free(mdc_motion_t *m) {
    if (!m) return;
    free(m->pos);
    free(m);
}

mdc_motion_t *mdc_motion_copy(const mdc_motion_t *m) {
    return m ? mdc_motion_slice(m, 0, m->n_frames) : NULL;
}

mdc_motion_t *mdc_motion_slice(const mdc_motion_t *m, int first, int count) {
    if (!m || first < 0 || count <= 0 || first > m->n_frames - count) return NULL;
    mdc_motion_t *r = mdc_motion_new(count, m->n_joints, m->rate);
    if (!r) return NULL;
    memcpy(r->pos, mdc_motion_at(m, first, 0), (size_t) count * m->n_joints * 3 * sizeof(float));
    return r;
}

mdc_motion_t *mdc_motion_concat(const mdc_motion_t *a, const mdc_motion_t *b) {
    if (!a || !b || a->n_joints != b->n_joints || fabs(a->rate - b->rate) > 1e-9 * a->rate)
        return NULL;
    if (a->n_frames > MAX_FRAMES - b->n_frames) return NULL;
    mdc_motion_t *r = mdc_motion_new(a->n_frames + b->n_frames, a->n_joints, a->rate);
    if (!r) return NULL;
    size_t na = (size_t) a->n_frames * a->n_joints * 3, nb = (size_t) b->n_frames * b->n_joints * 3;
    memcpy(r->pos, a->pos, na * sizeof(float));
    memcpy(r->pos + na, b->pos, nb * sizeof(float));
    return r;
}

int mdc_motion_check_finite(const mdc_motion_t *m, mdc_error_t *err) {
    if (!m || !m->pos) return mdc_error_set(err, MDC_EINVAL, "motion: no data");
    for (int f = 0; f < m->n_frames; f++)
        for (int j = 0; j < m->n_joints; j++) {
            const float *p = mdc_motion_at(m, f, j);
            for (int a = 0; a < 3; a++)
                if (!isfinite(p[a]))
                    return mdc_error_set(err, MDC_ENUMERIC,
                                         "motion: frame %d joint %d axis %c is %g (not finite)", f,
                                         j, "xyz"[a], (double) p[a]);
        }
    return MDC_OK;
}

/* ======================================================================= resampling ===== */

/* FIR low-pass of one channel x (n samples) into y with taps h[-half..half]. */
static void lowpass(double *y, const double *x, int n, const double *h, int half) {
    for (int i = 0; i < n; i++) {
        double acc = 0;
        for (int k = -half; k <= half; k++) {
            int t = i + k;
            double v;
            /* Point reflection about the end samples keeps a linear trend unbiased. */
            if (t < 0) {
                int r = -t < n ? -t : n - 1;
                v = 2 * x[0] - x[r];
            } else if (t >= n) {
                int r = 2 * (n - 1) - t;
                if (r < 0) r = 0;
                v = 2 * x[n - 1] - x[r];
            } else {
                v = x[t];
            }
            acc += h[k + half] * v;
        }
        y[i] = acc;
    }
}

/* Barry-Goldman evaluation of the centripetal Catmull-Rom segment P1..P2 at fraction u. */
static void centripetal(double out[3], const double P[4][3], double u) {
    double t[4] = {0, 0, 0, 0};
    for (int k = 1; k < 4; k++) {
        double d2 = 0;
        for (int a = 0; a < 3; a++) d2 += (P[k][a] - P[k - 1][a]) * (P[k][a] - P[k - 1][a]);
        double dt = pow(d2, 0.25); /* |P_k - P_{k-1}|^alpha, alpha = 1/2 */
        if (dt < 1e-9) dt = 1e-9;  /* coincident points: keep the pyramid finite */
        t[k] = t[k - 1] + dt;
    }
    double tt = t[1] + u * (t[2] - t[1]);
    for (int a = 0; a < 3; a++) {
        double A1 = ((t[1] - tt) * P[0][a] + (tt - t[0]) * P[1][a]) / (t[1] - t[0]);
        double A2 = ((t[2] - tt) * P[1][a] + (tt - t[1]) * P[2][a]) / (t[2] - t[1]);
        double A3 = ((t[3] - tt) * P[2][a] + (tt - t[2]) * P[3][a]) / (t[3] - t[2]);
        double B1 = ((t[2] - tt) * A1 + (tt - t[0]) * A2) / (t[2] - t[0]);
        double B2 = ((t[3] - tt) * A2 + (tt - t[1]) * A3) / (t[3] - t[1]);
        out[a] = ((t[2] - tt) * B1 + (tt - t[1]) * B2) / (t[2] - t[1]);
    }
}

int mdc_motion_resample(const mdc_motion_t *m, double rate_out, mdc_motion_t **out,
                        mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "resample: no output pointer");
    *out = NULL;
    if (!m || !m->pos) return mdc_error_set(err, MDC_EINVAL, "resample: no motion");
    if (!(rate_out > 0 && rate_out <= 10000 && isfinite(rate_out)))
        return mdc_error_set(err, MDC_EINVAL, "resample: rate %g Hz is outside (0, 10000]",
                             rate_out);
    const int n = m->n_frames, J = m->n_joints;
    if (fabs(rate_out - m->rate) <= 1e-9 * m->rate) {
        *out = mdc_motion_copy(m);
        return *out ? MDC_OK : mdc_error_set(err, MDC_ENOMEM, "resample: out of memory");
    }
    double n_out_d = floor((n - 1) * rate_out / m->rate + 1e-9) + 1;
    if (n_out_d > MAX_FRAMES)
        return mdc_error_set(err, MDC_ERANGE, "resample: %g output frames exceed the limit",
                             n_out_d);
    int n_out = (int) n_out_d;
    mdc_motion_t *r = mdc_motion_new(n_out, J, rate_out);
    double *src = malloc((size_t) n * 3 * sizeof(double) * 2);
    double *h = NULL;
    if (!r || !src) goto oom;

    /* Anti-alias filter taps (only when downsampling). */
    int half = 0;
    double fc = 0.5 * 0.9 * rate_out / m->rate; /* cycles per input sample */
    if (rate_out < m->rate && n > 2) {
        /* ~8 / fc taps: flat to 0.6 x the output Nyquist (15 Hz for 120 -> 50 Hz), 85 % at
         * 0.8 x, 15 % at Nyquist, nothing above 1.2 x. */
        half = (int) ceil(4.0 / fc);
        if (half > 4 * n) half = 4 * n;
        h = malloc((size_t) (2 * half + 1) * sizeof *h);
        if (!h) goto oom;
        double sum = 0;
        for (int k = -half; k <= half; k++) {
            double x = 2 * MDC__PI * fc * k;
            double sinc = k == 0 ? 2 * fc : sin(x) / (MDC__PI * k);
            double w = 0.42 + 0.5 * cos(MDC__PI * k / (half + 1)) +
                       0.08 * cos(2 * MDC__PI * k / (half + 1)); /* Blackman */
            h[k + half] = sinc * w;
            sum += h[k + half];
        }
        for (int k = 0; k <= 2 * half; k++) h[k] /= sum; /* unit DC gain */
    }

    double *ch = src + (size_t) n * 3, *tmp = NULL;
    for (int j = 0; j < J; j++) {
        for (int f = 0; f < n; f++)
            for (int a = 0; a < 3; a++) src[(size_t) a * n + f] = mdc_motion_at(m, f, j)[a];
        if (h) {
            for (int a = 0; a < 3; a++)
                lowpass(ch + (size_t) a * n, src + (size_t) a * n, n, h, half);
            tmp = src, src = ch, ch = tmp; /* filtered data in src */
        }
        for (int k = 0; k < n_out; k++) {
            double s = k * m->rate / rate_out;
            int i = (int) floor(s);
            double u = s - i;
            if (i >= n - 1) i = n - 1, u = 0;
            float *o = mdc_motion_at(r, k, j);
            if (u < 1e-12 || n == 1) {
                for (int a = 0; a < 3; a++) o[a] = (float) src[(size_t) a * n + i];
                continue;
            }
            double P[4][3], v[3];
            for (int a = 0; a < 3; a++) {
                const double *x = src + (size_t) a * n;
                P[1][a] = x[i], P[2][a] = x[i + 1];
                /* Phantom points past the ends by quadratic extrapolation, so the end
                 * tangents are second-order one-sided differences, not flattened. */
                if (i > 0)
                    P[0][a] = x[i - 1];
                else if (n >= 3)
                    P[0][a] = 3 * x[0] - 3 * x[1] + x[2];
                else
                    P[0][a] = 2 * x[0] - x[1];
                if (i + 2 < n)
                    P[3][a] = x[i + 2];
                else if (n >= 3)
                    P[3][a] = 3 * x[n - 1] - 3 * x[n - 2] + x[n - 3];
                else
                    P[3][a] = 2 * x[n - 1] - x[n - 2];
            }
            centripetal(v, P, u);
            for (int a = 0; a < 3; a++) o[a] = (float) v[a];
        }
    }
    /* src/ch may have been swapped: free the block by its lower address. */
    free(src < ch ? src : ch);
    free(h);
    *out = r;
    return MDC_OK;
oom:
    mdc_motion_free(r);
    free(src);
    free(h);
    return mdc_error_set(err, MDC_ENOMEM, "resample: out of memory");
}

/* ======================================================================= dispatching ===== */

int mdc_motion_write(const mdc_motion_t *m, const char *path, mdc_error_t *err) {
    if (!m || !path) return mdc_error_set(err, MDC_EINVAL, "motion write: no motion or path");
    const char *ext = mdc__motion_ext_name(path);
    mdc__motion_ext_t kind = mdc__motion_ext(path);
    if (kind == MDC__EXT_JSON) return mdc_motion_write_json(m, path, err);
    if (kind == MDC__EXT_CSV) return mdc_motion_write_csv(m, path, err);
    if (kind == MDC__EXT_BVH) return mdc_bvh_write_motion(m, path, NULL, err);
    return mdc_error_set(err, MDC_EUNSUPPORTED,
                         "%s: unknown motion file extension '.%s' (use .bvh, .json or .csv)", path,
                         ext);
}
