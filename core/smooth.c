/*
 * smooth.c - zero-phase Butterworth smoothing of position tracks (smooth.h).
 *
 * Design. A biquad from the bilinear transform, prewarped at the design frequency, run
 * forward and backward (the filtfilt construction): the phase of the two passes cancels, so
 * a feature of the motion comes out at the frame it went in. Each pass starts from the steady
 * state of its first input sample, so there is no start-up step, and the signal is extended
 * by point reflection about an anchor so that both passes have settled (about three periods
 * of the cut-off) before they reach real frames. core/spline.c has the same filter for the
 * IMU path, reflected about the raw end samples; this one anchors the reflection on a short
 * line fit instead, because pose-estimator jitter on the first and last frame would
 * otherwise stay in the output unfiltered (a point reflection about a sample reproduces that
 * sample exactly), and clip ends are where transitions attach.
 *
 * Cut-off convention: the caller's cut-off is the -3 dB point of the combined filter. The
 * combined magnitude is 1 / (1 + (w / w0)^4) with w = tan(pi f / rate) (the bilinear
 * frequency warp), so -3 dB falls at w = w0 (sqrt(2) - 1)^(1/4) = 0.8022 w0: the design sets
 * w0 = tan(pi cutoff / rate) / 0.8022, exact at every frame rate.
 */
#include <math.h>
#include <stdlib.h>

#include "smooth.h"

mdc_smooth_params_t mdc_smooth_default_params(void) {
    mdc_smooth_params_t p = {6.0};
    return p;
}

typedef struct biquad {
    double b0, b1, b2, a1, a2;
} biquad_t;

/* Forward pass in place, from the steady state of a constant input x[0]. */
static void run_biquad(const biquad_t *f, double *x, int len) {
    double z2 = (f->b2 - f->a2) * x[0];
    double z1 = (f->b1 - f->a1) * x[0] + z2;
    for (int i = 0; i < len; i++) {
        double in = x[i], out = f->b0 * in + z1;
        z1 = f->b1 * in - f->a1 * out + z2;
        z2 = f->b2 * in - f->a2 * out;
        x[i] = out;
    }
}

/* Value at sample 0 of the least-squares line through x[0], x[step], ... (L samples). */
static double line_anchor(const double *x, int L, int step) {
    double st = 0, sx = 0, stt = 0, stx = 0;
    for (int i = 0; i < L; i++) {
        double v = x[(long) i * step];
        st += i, sx += v, stt += (double) i * i, stx += i * v;
    }
    double den = L * stt - st * st;
    if (!(den > 0)) return x[0];
    double slope = (L * stx - st * sx) / den;
    return (sx - slope * st) / L;
}

int mdc_smooth_zero_phase(double *x, int n, int n_chan, double rate, double cutoff_hz,
                          mdc_error_t *err) {
    if (!(rate > 0) || !isfinite(rate) || !(cutoff_hz > 0) || !(cutoff_hz < 0.5 * rate))
        return mdc_error_set(err, MDC_EINVAL,
                             "smoothing: cut-off %g Hz must be in (0, %g) for %g Hz data "
                             "(below half the frame rate)",
                             cutoff_hz, 0.5 * rate, rate);
    if (!x || n_chan < 1) return mdc_error_set(err, MDC_EINVAL, "smoothing: no data");
    if (n < 3) return MDC_OK;
    /* Digital Butterworth (bilinear): one pass has |H|^2 = 1 / (1 + (tan(pi f / rate) / K)^4),
     * so the two passes are at 1/sqrt(2) where tan(pi f / rate) = K (sqrt(2) - 1)^(1/4). */
    double K = tan(M_PI * cutoff_hz / rate) / pow(sqrt(2.0) - 1.0, 0.25), K2 = K * K,
           r2 = sqrt(2.0);
    double norm = 1.0 / (1.0 + r2 * K + K2);
    biquad_t f = {K2 * norm, 2 * K2 * norm, K2 * norm, 2 * (K2 - 1) * norm,
                  (1 - r2 * K + K2) * norm};
    int pad = (int) ceil(3.0 * rate / cutoff_hz);
    if (pad < 9) pad = 9;
    if (pad > n - 1) pad = n - 1;
    int L = (int) lround(rate / (2.0 * cutoff_hz));
    if (L < 3) L = 3;
    if (L > n) L = n;
    int len = n + 2 * pad;
    double *buf = malloc(sizeof(double) * (size_t) len);
    if (!buf) return mdc_error_set(err, MDC_ENOMEM, "smoothing: out of memory");
    for (int c = 0; c < n_chan; c++) {
        double *y = buf + pad;
        for (int i = 0; i < n; i++) y[i] = x[(size_t) i * n_chan + c];
        double a0 = line_anchor(y, L, 1), a1 = line_anchor(y + n - 1, L, -1);
        for (int i = 1; i <= pad; i++) {
            y[-i] = 2 * a0 - y[i];
            y[n - 1 + i] = 2 * a1 - y[n - 1 - i];
        }
        run_biquad(&f, buf, len);
        for (int i = 0; i < len / 2; i++) {
            double t = buf[i];
            buf[i] = buf[len - 1 - i], buf[len - 1 - i] = t;
        }
        run_biquad(&f, buf, len);
        for (int i = 0; i < n; i++) x[(size_t) i * n_chan + c] = buf[len - 1 - pad - i];
    }
    free(buf);
    return MDC_OK;
}

int mdc_motion_smooth(mdc_motion_t *m, const mdc_smooth_params_t *p, mdc_error_t *err) {
    if (!m || !p) return mdc_error_set(err, MDC_EINVAL, "smoothing: no motion or parameters");
    size_t nv = (size_t) m->n_frames * m->n_joints * 3;
    int nc = m->n_joints * 3;
    if (!(p->cutoff_hz > 0 && p->cutoff_hz < 0.5 * m->rate))
        return mdc_smooth_zero_phase(NULL, 0, 1, m->rate, p->cutoff_hz, err);
    if (m->n_frames < 3) return MDC_OK;
    double *x = malloc(sizeof(double) * nv);
    if (!x) return mdc_error_set(err, MDC_ENOMEM, "smoothing: out of memory");
    for (size_t i = 0; i < nv; i++) x[i] = m->pos[i];
    int rc = mdc_smooth_zero_phase(x, m->n_frames, nc, m->rate, p->cutoff_hz, err);
    if (rc == MDC_OK)
        for (size_t i = 0; i < nv; i++) m->pos[i] = (float) x[i];
    free(x);
    return rc;
}

/* ---------------------------------------------------------------- finite-support estimator */

int mdc_smooth_fir_half_width(double rate, double cutoff_hz) {
    if (!(rate > 0) || !isfinite(rate) || !(cutoff_hz > 0) || !(cutoff_hz < 0.5 * rate)) return 0;
    return (int) ceil(3.0 * rate / cutoff_hz - 1e-9);
}

int mdc_smooth_fir_zero_phase(double *x, int n, int n_chan, double rate, double cutoff_hz,
                              mdc_error_t *err) {
    int H = mdc_smooth_fir_half_width(rate, cutoff_hz);
    if (H == 0)
        return mdc_error_set(err, MDC_EINVAL,
                             "derivative estimator: cut-off %g Hz must be in (0, %g) for %g Hz "
                             "motion (above zero, below half the frame rate)",
                             cutoff_hz, 0.5 * rate, rate);
    if (!x || n_chan < 1) return mdc_error_set(err, MDC_EINVAL, "derivative estimator: no data");
    if (n < H + 1)
        return mdc_error_set(err, MDC_EINVAL,
                             "derivative estimator: %d frames is too short for a %g Hz cut-off "
                             "at %g Hz: it needs at least %d frames (%.3g s); raise the cut-off "
                             "or turn the estimator off",
                             n, cutoff_hz, rate, H + 1, (H + 1) / rate);
    int len = n + 2 * H;
    double *h = malloc(sizeof(double) * (size_t) (2 * H + 1));
    double *buf = malloc(sizeof(double) * (size_t) len);
    if (!h || !buf) {
        free(h), free(buf);
        return mdc_error_set(err, MDC_ENOMEM, "derivative estimator: out of memory");
    }
    /* Blackman-windowed ideal low-pass, normalised to unit DC gain. */
    double wc = 2.0 * cutoff_hz / rate, sum = 0;
    for (int i = -H; i <= H; i++) {
        double s = i == 0 ? wc : sin(M_PI * wc * i) / (M_PI * i);
        double a = M_PI * i / (H + 1);
        double win = 0.42 + 0.5 * cos(a) + 0.08 * cos(2 * a);
        h[i + H] = s * win;
        sum += h[i + H];
    }
    for (int i = 0; i <= 2 * H; i++) h[i] /= sum;
    for (int c = 0; c < n_chan; c++) {
        double *y = buf + H;
        for (int i = 0; i < n; i++) y[i] = x[(size_t) i * n_chan + c];
        for (int i = 1; i <= H; i++) { /* point reflection about each end sample */
            y[-i] = 2 * y[0] - y[i];
            y[n - 1 + i] = 2 * y[n - 1] - y[n - 1 - i];
        }
        for (int i = 0; i < n; i++) {
            const double *src = buf + i; /* frames i - H .. i + H of the clip */
            double acc = 0;
            for (int k = 0; k <= 2 * H; k++) acc += h[k] * src[k];
            x[(size_t) i * n_chan + c] = acc;
        }
    }
    free(h), free(buf);
    return MDC_OK;
}
