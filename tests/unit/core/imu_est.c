/*
 * imu_est.c - the IMU's derivative estimator (smooth.h mdc_smooth_fir_zero_phase, imu.h
 * params.raw / cutoff_hz): its gain at 30, 50 and 120 Hz, its finite support (what the
 * daemon's streaming relies on), its ends, its bad inputs, and mdc_imu_synth with it on.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "imu.h"
#include "skeleton.h"
#include "smooth.h"
#include "testutil.h"

/* Gain at f: a long sinusoid filtered, amplitude fitted over the middle half. */
static double gain_at(double rate, double fc, double f) {
    int n = (int) (40 * rate);
    double *x = malloc(sizeof(double) * (size_t) n);
    for (int i = 0; i < n; i++) x[i] = sin(2 * M_PI * f * i / rate + 0.3);
    mdc_smooth_fir_zero_phase(x, n, 1, rate, fc, NULL);
    double sc = 0, ss = 0;
    for (int i = n / 4; i < 3 * n / 4; i++) {
        double ph = 2 * M_PI * f * i / rate + 0.3;
        sc += x[i] * sin(ph), ss += sin(ph) * sin(ph);
    }
    free(x);
    return sc / ss;
}

static void test_gain(void) {
    static const double rates[3] = {30, 50, 120};
    double worst_pass = 0, worst_half = 0, worst_stop = 0, worst_half_fc = 0;
    for (int r = 0; r < 3; r++) {
        double fc = mdc_imu_auto_cutoff(rates[r]);
        T_CLOSE(fc, 6.0, 1e-12);
        for (double q = 0.05; q <= 0.6001; q += 0.05) {
            double g = gain_at(rates[r], fc, q * fc);
            worst_pass = fmax(worst_pass, fabs(g - 1));
            if (q <= 0.5001) worst_half = fmax(worst_half, fabs(g - 1));
        }
        worst_half_fc = fmax(worst_half_fc, fabs(gain_at(rates[r], fc, fc) - 0.5));
        for (double q = 1.4; q * fc < 0.5 * rates[r] - 0.5; q += 0.1)
            worst_stop = fmax(worst_stop, fabs(gain_at(rates[r], fc, q * fc)));
    }
    printf("  gain at 30/50/120 Hz, fc 6 Hz: |g - 1| <= %.2e up to 0.5 fc, %.2e up to 0.6 fc; "
           "|g(fc) - 0.5| %.2e; |g| <= %.2e from 1.4 fc\n",
           worst_half, worst_pass, worst_half_fc, worst_stop);
    T_CHECK(worst_half < 5e-4 && worst_pass < 2e-3, "passband %g %g", worst_half, worst_pass);
    T_CHECK(worst_half_fc < 0.01, "half gain at fc: %g", worst_half_fc);
    T_CHECK(worst_stop < 2e-3, "stop band %g", worst_stop);
    /* the generated frames' band limit, 3.8 Hz at 50 Hz */
    double g38 = gain_at(50, 6.0, 3.8);
    printf("  gain at 3.8 Hz (band limit of generated frames) at 50 Hz: %.6f\n", g38);
    T_CHECK(fabs(g38 - 1) < 5e-3, "3.8 Hz gain %g", g38);
}

/* Appending frames changes nothing more than H frames before the old end, bit for bit. */
static void test_support(void) {
    double rate = 50, fc = 6;
    int H = mdc_smooth_fir_half_width(rate, fc), n = 300, m = 200;
    T_CHECK(H == 25, "H %d", H);
    double *a = malloc(sizeof(double) * n * 2), *b = malloc(sizeof(double) * m * 2);
    unsigned s = 7;
    for (int i = 0; i < n * 2; i++) {
        s = s * 1103515245u + 12345u;
        a[i] = sin(i * 0.01) + 0.01 * ((s >> 8) / 16777216.0 - 0.5);
    }
    memcpy(b, a, sizeof(double) * m * 2);
    mdc_smooth_fir_zero_phase(a, n, 2, rate, fc, NULL);
    mdc_smooth_fir_zero_phase(b, m, 2, rate, fc, NULL);
    int same = 0, first_diff = -1;
    for (int i = 0; i < m; i++) {
        int eq = memcmp(&a[i * 2], &b[i * 2], 2 * sizeof(double)) == 0;
        if (eq && first_diff < 0) same++;
        if (!eq && first_diff < 0) first_diff = i;
    }
    printf("  a 200-frame prefix of a 300-frame clip: frames 0..%d identical bit for bit (bound: "
           "%d = 200 - H)\n",
           same - 1, m - H - 1);
    T_CHECK(same >= m - H, "only %d frames equal", same);
    free(a);
    free(b);
}

/* Constant and uniform motion pass unchanged, ends included. */
static void test_ends(void) {
    int n = 80;
    double x[80 * 2], worst = 0;
    for (int i = 0; i < n; i++) x[i * 2] = 1.25, x[i * 2 + 1] = 0.3 + 0.02 * i;
    mdc_smooth_fir_zero_phase(x, n, 2, 50, 6, NULL);
    for (int i = 0; i < n; i++)
        worst = fmax(worst, fmax(fabs(x[i * 2] - 1.25), fabs(x[i * 2 + 1] - (0.3 + 0.02 * i))));
    printf("  constant and linear channels: worst change %.2e (ends included)\n", worst);
    T_CHECK(worst < 1e-12, "changed by %g", worst);
}

static void test_bad(void) {
    double x[40] = {0};
    mdc_error_t err = {0};
    T_CHECK(mdc_smooth_fir_zero_phase(x, 40, 1, 50, 0, &err) == MDC_EINVAL, "0 Hz accepted");
    T_CHECK(strstr(err.msg, "(0, 25)") != NULL, "%s", err.msg);
    T_CHECK(mdc_smooth_fir_zero_phase(x, 40, 1, 50, -2, &err) == MDC_EINVAL, "-2 Hz accepted");
    T_CHECK(mdc_smooth_fir_zero_phase(x, 40, 1, 50, 25, &err) == MDC_EINVAL, "Nyquist accepted");
    T_CHECK(mdc_smooth_fir_zero_phase(x, 20, 1, 50, 6, &err) == MDC_EINVAL, "20 frames accepted");
    T_CHECK(strstr(err.msg, "at least 26 frames") != NULL, "%s", err.msg);
    printf("  short: %s\n", err.msg);
    T_CHECK(mdc_smooth_fir_zero_phase(x, 26, 1, 50, 6, &err) == MDC_OK, "26 frames refused");

    mdc_imu_params_t p = mdc_imu_default_params();
    T_CHECK(mdc_imu_min_frames(&p, 50) == 26 && mdc_imu_min_frames(&p, 120) == 61 &&
                mdc_imu_min_frames(&p, 30) == 16,
            "min frames %d %d %d", mdc_imu_min_frames(&p, 50), mdc_imu_min_frames(&p, 120),
            mdc_imu_min_frames(&p, 30));
    p.raw = 1;
    T_CHECK(mdc_imu_min_frames(&p, 50) == 6, "raw min %d", mdc_imu_min_frames(&p, 50));
    p.raw = 0;
    p.cutoff_hz = 30;
    T_CHECK(mdc_imu_min_frames(&p, 50) == 0, "30 Hz at 50 Hz: %d", mdc_imu_min_frames(&p, 50));
    T_CLOSE(mdc_imu_auto_cutoff(15), 5.0, 1e-12);
}

/* A standing pose swaying sideways at 0.5 Hz (1 cm), 50 Hz. */
static mdc_motion_t *sway(int n) {
    static const double rest[MDC_H36M_JOINTS][3] = {
        {0, 0.95, 0},       {-0.13, 0.95, 0},   {-0.13, 0.52, 0.02}, {-0.13, 0.09, 0},
        {0.13, 0.95, 0},    {0.13, 0.52, 0.02}, {0.13, 0.09, 0},     {0, 1.18, 0},
        {0, 1.42, 0},       {0, 1.52, 0.04},    {0, 1.70, 0},        {0.18, 1.42, 0},
        {0.20, 1.14, 0.02}, {0.21, 0.90, 0.05}, {-0.18, 1.42, 0},    {-0.20, 1.14, 0.02},
        {-0.21, 0.90, 0.05}};
    mdc_motion_t *m = mdc_motion_new(n, MDC_H36M_JOINTS, 50.0);
    for (int f = 0; f < n; f++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            float *q = mdc_motion_at(m, f, j);
            q[0] = (float) (rest[j][0] + 0.01 * sin(M_PI * f / 50.0));
            q[1] = (float) rest[j][1];
            q[2] = (float) rest[j][2];
        }
    return m;
}

static void test_synth(void) {
    mdc_error_t err = {0};
    mdc_imu_sensor_t s[3];
    mdc_imu_sensor_parse("pelvis", &s[0], NULL);
    mdc_imu_sensor_parse("l_wrist", &s[1], NULL);
    mdc_imu_sensor_parse("r_ankle", &s[2], NULL);
    mdc_motion_t *m = sway(400);
    mdc_imu_params_t p = mdc_imu_default_params();
    mdc_imu_output_t o, r;
    T_CHECK(mdc_imu_synth(m, s, 3, 100, &p, &o, &err) == MDC_OK, "%s", err.msg);
    p.raw = 1;
    T_CHECK(mdc_imu_synth(m, s, 3, 100, &p, &r, &err) == MDC_OK, "%s", err.msg);
    T_CLOSE(o.cutoff_hz, 6.0, 1e-12);
    T_CLOSE(r.cutoff_hz, 0.0, 0);
    /* 0.5 Hz is deep in the pass band: smoothed and raw agree inside the clip */
    double worst = 0;
    for (int k = 100; k < o.n_samples - 100; k++)
        for (int c = 0; c < 6; c++)
            worst = fmax(worst, fabs(mdc_imu_at(&o, 0, k)[c] - mdc_imu_at(&r, 0, k)[c]));
    printf("  0.5 Hz sway: estimator vs raw inside the clip, worst %.2e\n", worst);
    T_CHECK(worst < 1e-3, "estimator moved a 0.5 Hz sway by %g", worst);
    mdc_imu_output_close(&o);
    mdc_imu_output_close(&r);

    /* the daemon's streaming: the IMU of a prefix equals the whole's up to 64 frames before
     * the prefix's end, bit for bit */
    p = mdc_imu_default_params();
    mdc_motion_t pre = {300, MDC_H36M_JOINTS, 50.0, m->pos};
    T_CHECK(mdc_imu_synth(m, s, 3, 100, &p, &o, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_synth(&pre, s, 3, 100, &p, &r, &err) == MDC_OK, "%s", err.msg);
    int upto = (300 - 1 - 64) * 2 + 1, differ = 0;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < upto; k++)
            differ += memcmp(mdc_imu_at(&o, i, k), mdc_imu_at(&r, i, k), 9 * sizeof(float)) != 0;
    printf("  prefix of 300 of 400 frames: %d of %d samples differ before the 64-frame holdback\n",
           differ, 3 * upto);
    T_CHECK(differ == 0, "%d samples differ", differ);
    mdc_imu_output_close(&o);
    mdc_imu_output_close(&r);

    /* too short / bad cut-off */
    mdc_motion_t *sh = sway(20);
    p = mdc_imu_default_params();
    T_CHECK(mdc_imu_synth(sh, s, 1, 100, &p, &o, &err) == MDC_EINVAL, "20 frames accepted");
    T_CHECK(strstr(err.msg, "at least 26 frames") != NULL, "%s", err.msg);
    p.raw = 1;
    T_CHECK(mdc_imu_synth(sh, s, 1, 100, &p, &o, &err) == MDC_OK, "raw 20 frames: %s", err.msg);
    mdc_imu_output_close(&o);
    p.raw = 0;
    p.cutoff_hz = 25;
    T_CHECK(mdc_imu_synth(m, s, 1, 100, &p, &o, &err) == MDC_EINVAL, "25 Hz at 50 Hz accepted");
    printf("  cut-off: %s\n", err.msg);
    mdc_motion_free(sh);
    mdc_motion_free(m);
}

int main(void) {
    T_RUN(test_gain);
    T_RUN(test_support);
    T_RUN(test_ends);
    T_RUN(test_bad);
    T_RUN(test_synth);
    return T_DONE();
}
