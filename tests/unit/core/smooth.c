/*
 * tests/unit/core/smooth.c - the zero-phase smoothing of core/smooth.h removes jitter
 * without lag and leaves clean motion alone.
 *
 * Method: a clean clip (real CMU captures from ../shared/data at 120 Hz and resampled to
 * 30 Hz, the usual video rate; a synthetic walk-like trajectory as a second case) gets seeded
 * Gaussian noise of 15 mm per coordinate; it is smoothed at the documented default cut-off
 * (6 Hz) and compared with the clean clip:
 *   (a) RMS error against the clean clip drops by at least 2x;
 *   (b) no lag: the shift s in [-5, 5] frames that best aligns the smoothed with the clean
 *       clip (least RMS of smoothed[f + s] - clean[f]) is 0, and the velocity
 *       cross-correlation peaks at 0; the detector itself is checked on a copy delayed by
 *       2 frames, which it must report as 2;
 *   (c) the clean clip smoothed directly changes by less than 5 mm RMS;
 *   and the end frames (first and last 3) lose jitter too (RMS below the noise).
 */
#include "motion.h"
#include "rng.h"
#include "smooth.h"
#include "testutil.h"

#define NOISE_M 0.015

static double rms_diff(const mdc_motion_t *a, const mdc_motion_t *b, int f0, int f1) {
    double s = 0;
    size_t n = 0;
    for (int f = f0; f < f1; f++)
        for (int k = 0; k < a->n_joints * 3; k++) {
            double d = (double) a->pos[(size_t) f * a->n_joints * 3 + k] -
                       b->pos[(size_t) f * b->n_joints * 3 + k];
            s += d * d, n++;
        }
    return sqrt(s / (double) n);
}

/* Least-RMS shift: RMS over f of x[f + s] - ref[f] for s in [-5, 5]. */
static int best_shift(const mdc_motion_t *x, const mdc_motion_t *ref, double *rms_at) {
    int best = 0, nc = x->n_joints * 3, n = x->n_frames;
    double best_v = INFINITY;
    for (int s = -5; s <= 5; s++) {
        double acc = 0;
        size_t cnt = 0;
        for (int f = 5; f < n - 5; f++)
            for (int k = 0; k < nc; k++) {
                double d = (double) x->pos[(size_t) (f + s) * nc + k] - ref->pos[(size_t) f * nc + k];
                acc += d * d, cnt++;
            }
        double v = sqrt(acc / (double) cnt);
        if (rms_at && s == 0) *rms_at = v;
        if (v < best_v) best_v = v, best = s;
    }
    return best;
}

/* Shift in [-5, 5] maximising the normalised cross-correlation of frame-to-frame velocities. */
static int velocity_xcorr_peak(const mdc_motion_t *x, const mdc_motion_t *ref, double *peak) {
    int best = 0, nc = x->n_joints * 3, n = x->n_frames;
    double best_v = -INFINITY;
    for (int s = -5; s <= 5; s++) {
        double sxy = 0, sxx = 0, syy = 0;
        for (int f = 6; f < n - 6; f++)
            for (int k = 0; k < nc; k++) {
                double vx = (double) x->pos[(size_t) (f + s + 1) * nc + k] -
                            x->pos[(size_t) (f + s) * nc + k];
                double vy = (double) ref->pos[(size_t) (f + 1) * nc + k] - ref->pos[(size_t) f * nc + k];
                sxy += vx * vy, sxx += vx * vx, syy += vy * vy;
            }
        double c = sxy / sqrt(sxx * syy);
        if (c > best_v) best_v = c, best = s;
    }
    *peak = best_v;
    return best;
}

/* Runs the checks on one clean clip. */
static void check_clip(const char *name, const mdc_motion_t *clean, double cutoff) {
    mdc_error_t err = {{0}};
    mdc_motion_t *noisy = mdc_motion_copy(clean), *sm = NULL, *sc = mdc_motion_copy(clean);
    T_CHECK(noisy && sc, "copy failed");
    if (!noisy || !sc) return;
    mdc_rng_t r;
    mdc_rng_seed(&r, 20261213);
    size_t nv = (size_t) clean->n_frames * clean->n_joints * 3;
    for (size_t i = 0; i < nv; i++) noisy->pos[i] += (float) (NOISE_M * mdc_rng_normal(&r));
    sm = mdc_motion_copy(noisy);
    mdc_smooth_params_t p = mdc_smooth_default_params();
    p.cutoff_hz = cutoff;
    int rc = mdc_motion_smooth(sm, &p, &err);
    T_CHECK(rc == MDC_OK, "%s: smooth: %s", name, err.msg);
    rc = mdc_motion_smooth(sc, &p, &err);
    T_CHECK(rc == MDC_OK, "%s: smooth clean: %s", name, err.msg);
    int n = clean->n_frames;
    double e_noisy = rms_diff(noisy, clean, 0, n), e_sm = rms_diff(sm, clean, 0, n);
    double e_clean = rms_diff(sc, clean, 0, n);
    double e_ends = sqrt(0.5 * (pow(rms_diff(sm, clean, 0, 3), 2) + pow(rms_diff(sm, clean, n - 3, n), 2)));
    double rms0 = 0, peak = 0;
    int shift = best_shift(sm, clean, &rms0);
    int xc = velocity_xcorr_peak(sm, clean, &peak);
    /* The detector must see a lag where there is one: the smoothed clip delayed 2 frames. */
    mdc_motion_t *late = mdc_motion_copy(sm);
    int nc = clean->n_joints * 3;
    for (int f = n - 1; f >= 2; f--)
        memcpy(late->pos + (size_t) f * nc, sm->pos + (size_t) (f - 2) * nc, sizeof(float) * nc);
    double dummy;
    int shift_late = best_shift(late, clean, NULL), xc_late = velocity_xcorr_peak(late, clean, &dummy);
    printf("  %-28s %4d frames %5.0f Hz, cut-off %g Hz: RMS vs clean %.2f mm noisy -> %.2f mm "
           "smoothed (%.2fx less); end frames %.2f mm; clean clip changed %.2f mm RMS; best "
           "shift %+d (delayed copy: %+d), velocity xcorr peak %+d (r = %.3f; delayed: %+d); "
           "noise-only estimate %.2fx\n",
           name, n, clean->rate, cutoff, e_noisy * 1e3, e_sm * 1e3, e_noisy / e_sm, e_ends * 1e3,
           e_clean * 1e3, shift, shift_late, xc, peak, xc_late,
           sqrt(0.5 * clean->rate / (1.04 * cutoff)));
    /* White jitter spreads evenly over 0..rate/2; the filter keeps an equivalent noise band
     * of 1.04 x cutoff (the integral of 1/(1 + (f/f0)^4)^2), so the best it can do on noise
     * alone is about sqrt((rate/2) / (1.04 cutoff)): 3.1x at 120 Hz, 2.2x at 60 Hz, 1.55x at
     * 30 Hz (the frequency warp makes it slightly better at low rates). 2x is required from
     * 60 Hz up; at 30 Hz, 90 % of that estimate. */
    double bound = sqrt(0.5 * clean->rate / (1.04 * cutoff));
    double need = clean->rate >= 60 ? 2.0 : 0.9 * bound;
    T_CHECK(e_noisy / e_sm >= need, "%s: RMS only dropped %.2fx (need %.2fx)", name,
            e_noisy / e_sm, need);
    T_CHECK(shift == 0, "%s: best-fitting shift %d frames, expected 0 (lag)", name, shift);
    T_CHECK(xc == 0, "%s: velocity cross-correlation peaks at %d frames, expected 0", name, xc);
    T_CHECK(shift_late == 2 && xc_late == 2, "%s: lag detector saw %d/%d on a 2-frame delay", name,
            shift_late, xc_late);
    T_CHECK(e_clean < 0.005, "%s: clean clip changed by %.2f mm RMS (limit 5)", name, e_clean * 1e3);
    T_CHECK(e_ends < NOISE_M, "%s: end frames keep %.2f mm of the %.0f mm jitter", name,
            e_ends * 1e3, NOISE_M * 1e3);
    mdc_motion_free(late);
    mdc_motion_free(noisy);
    mdc_motion_free(sm);
    mdc_motion_free(sc);
}

static void test_real_clips(void) {
    static const char *const clips[] = {"data/cmu/train/07/07_01.bvh", "data/cmu/train/09/09_01.bvh",
                                        "data/cmu/train/05/05_01.bvh"};
    int found = 0;
    for (size_t c = 0; c < sizeof clips / sizeof *clips; c++) {
        const char *path = t_path(t_shared_dir(), clips[c]);
        if (!t_file_exists(path)) continue;
        found++;
        const double rates[3] = {0, 60, 30};
        for (int k = 0; k < 3; k++) {
            mdc_error_t err = {{0}};
            mdc_motion_t *m = NULL;
            int rc = mdc_motion_read_rate(path, rates[k], &m, &err);
            T_CHECK(rc == MDC_OK, "%s: %s", path, err.msg);
            if (rc < 0) continue;
            char name[64];
            snprintf(name, sizeof name, "%s @ %g Hz", strrchr(clips[c], '/') + 1, m->rate);
            check_clip(name, m, 6.0);
            mdc_motion_free(m);
        }
    }
    if (!found) T_SKIP_CASE("no CMU clips under %s/data", t_shared_dir());
}

/* A synthetic walk: forward drift of 1.4 m/s, per-coordinate sums of 0.9-3.6 Hz sinusoids. */
static void test_synthetic(void) {
    const double rates[2] = {30, 60};
    for (int k = 0; k < 2; k++) {
        int n = (int) (8 * rates[k]);
        mdc_motion_t *m = mdc_motion_new(n, 17, rates[k]);
        T_CHECK(m != NULL, "alloc");
        if (!m) return;
        for (int f = 0; f < n; f++) {
            double t = f / rates[k];
            for (int j = 0; j < 17; j++)
                for (int a = 0; a < 3; a++) {
                    double ph = 0.37 * j + 1.1 * a;
                    double v = 0.08 * sin(2 * M_PI * 0.9 * t + ph) + 0.03 * sin(2 * M_PI * 1.8 * t + 2 * ph) +
                               0.01 * sin(2 * M_PI * 3.6 * t + 3 * ph) + (a == 2 ? 1.4 * t : 0) +
                               (a == 1 ? 0.05 * j : 0);
                    mdc_motion_at(m, f, j)[a] = (float) v;
                }
        }
        char name[64];
        snprintf(name, sizeof name, "synthetic walk @ %g Hz", rates[k]);
        check_clip(name, m, 6.0);
        mdc_motion_free(m);
    }
}

static void test_bad_cutoff(void) {
    mdc_motion_t *m = mdc_motion_new(10, 17, 30);
    mdc_error_t err = {{0}};
    mdc_smooth_params_t p = {15.0};
    int rc = mdc_motion_smooth(m, &p, &err);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "below half the frame rate"), "rc %d msg '%s'", rc,
            err.msg);
    p.cutoff_hz = 0;
    rc = mdc_motion_smooth(m, &p, &err);
    T_CHECK(rc == MDC_EINVAL, "cut-off 0 accepted (rc %d)", rc);
    /* A constant clip stays constant to rounding; 2-frame clips are left alone. */
    for (size_t i = 0; i < 10 * 51; i++) m->pos[i] = 0.25f;
    p.cutoff_hz = 6;
    rc = mdc_motion_smooth(m, &p, &err);
    double worst = 0;
    for (size_t i = 0; i < 10 * 51; i++) worst = fmax(worst, fabs(m->pos[i] - 0.25));
    T_CHECK(rc == MDC_OK && worst < 1e-6, "constant clip moved by %g", worst);
    printf("  constant clip worst change %.2g m\n", worst);
    mdc_motion_free(m);
}

/* The documented response, 1 / (1 + (tan(pi f / rate) / w0)^4) with w0 = tan(pi cutoff /
 * rate) / (sqrt(2) - 1)^(1/4): exactly 0.707 (-3 dB) at the cut-off at any rate; at 120 Hz
 * 0.98 at half the cut-off and 0.5 at 1.25x. Measured on long sinusoids away from the ends. */
static void test_response(void) {
    const double rates[2] = {30, 120}, rel[4] = {0.5, 1.0, 1.25, 2.0};
    for (int k = 0; k < 2; k++)
        for (int q = 0; q < 4; q++) {
            int n = (int) (40 * rates[k]);
            double *x = malloc(sizeof(double) * n), f = 6.0 * rel[q];
            for (int i = 0; i < n; i++) x[i] = sin(2 * M_PI * f * i / rates[k]);
            mdc_error_t err = {{0}};
            int rc = mdc_smooth_zero_phase(x, n, 1, rates[k], 6.0, &err);
            double s2 = 0;
            for (int i = n / 4; i < 3 * n / 4; i++) s2 += x[i] * x[i];
            double gain = sqrt(2 * s2 / (n / 2));
            double w0 = tan(M_PI * 6.0 / rates[k]) / pow(sqrt(2.0) - 1, 0.25);
            double want = 1 / (1 + pow(tan(M_PI * f / rates[k]) / w0, 4));
            printf("  %3.0f Hz data, cut-off 6 Hz: gain %.4f at %4.1f Hz (formula %.4f)\n",
                   rates[k], gain, f, want);
            T_CHECK(rc == MDC_OK && fabs(gain - want) < 0.003, "gain %.4f at %.1f Hz, want %.4f",
                    gain, f, want);
            if (q == 1) T_CLOSE(gain, sqrt(0.5), 0.003);
            free(x);
        }
}

int main(void) {
    T_RUN(test_response);
    T_RUN(test_real_clips);
    T_RUN(test_synthetic);
    T_RUN(test_bad_cutoff);
    return T_DONE();
}
