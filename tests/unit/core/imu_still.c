/*
 * imu_still.c - a person standing still, seen through capture noise: the standing
 * bounds (|a| within 0.2 m/s^2 of g, |w| under 0.05 rad/s) on the IMU of a motionless
 * 17-joint pose whose joints carry independent white position noise, through the default
 * derivative estimator, so what is left is the estimator's residual jitter at each sensor's
 * segment. Two noise levels, matched to the data by their raw derivatives:
 *   clean   30 fps, 0.02 mm per axis: raw ||a| - g| up to 0.7-0.9 m/s^2, as the raw
 *           derivatives of the Bandai still stretches (0.05-0.5); checked against the bounds;
 *   CMU     120 fps, 0.25 mm per axis: raw pelvis |a| median 21.5 m/s^2, as CMU 07_01's raw
 *           21.1 (docs/IMU.md); printed with the cut-offs 6, 3, 2 and 1.5 Hz, not checked:
 *           the default 6 Hz leaves |w| over the bound at this level (docs/IMU.md, "Standing").
 * The real still stretches of ../shared/data are checked in imu_physics.c.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "imu.h"
#include "motion.h"
#include "rng.h"
#include "skeleton.h"
#include "testutil.h"

/* A standing pose in metres, +Y up, facing +Z, knees and elbows slightly bent. */
static const double pose[MDC_H36M_JOINTS][3] = {
    {0, 0.95, 0},        {-0.12, 0.95, 0},   {-0.12, 0.53, 0.03}, {-0.12, 0.10, 0},
    {0.12, 0.95, 0},     {0.12, 0.53, 0.03}, {0.12, 0.10, 0},     {0, 1.17, -0.01},
    {0, 1.41, 0},        {0, 1.51, 0.01},    {0, 1.66, 0.03},     {0.17, 1.41, 0},
    {0.18, 1.13, -0.02}, {0.19, 0.89, 0.03}, {-0.17, 1.41, 0},    {-0.18, 1.13, -0.02},
    {-0.19, 0.89, 0.03}};

#define NS 6
static const char *names[NS] = {"pelvis", "head", "l_wrist", "r_wrist", "l_ankle", "r_ankle"};

/* Worst ||a| - g| and |w| over the sensors for one noise level and cut-off (0: default). */
static void one(double rate, double sigma, double cutoff, int verbose, double *wa, double *ww,
                int *wsa, int *wsw) {
    int nf = (int) (10.0 * rate);
    mdc_motion_t *m = mdc_motion_new(nf, MDC_H36M_JOINTS, rate);
    mdc_rng_t r;
    mdc_rng_seed(&r, 11);
    for (int f = 0; f < nf; f++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++)
            for (int k = 0; k < 3; k++)
                mdc_motion_at(m, f, j)[k] = (float) (pose[j][k] + sigma * mdc_rng_normal(&r));
    mdc_imu_sensor_t s[NS];
    for (int i = 0; i < NS; i++) mdc_imu_sensor_parse(names[i], &s[i], NULL);
    mdc_imu_params_t p = mdc_imu_default_params();
    p.cutoff_hz = cutoff;
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(m, s, NS, 100.0, &p, &o, &err) == 0, "%s", err.msg);
    *wa = *ww = 0;
    for (int i = 0; i < NS; i++) {
        double ea = 0, ew = 0;
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, i, k);
            double a = sqrt((double) v[0] * v[0] + (double) v[1] * v[1] + (double) v[2] * v[2]);
            double w = sqrt((double) v[3] * v[3] + (double) v[4] * v[4] + (double) v[5] * v[5]);
            ea = fmax(ea, fabs(a - MDC_IMU_GRAVITY)), ew = fmax(ew, w);
        }
        if (verbose)
            printf("    %g Hz, %.2f mm: %-8s worst ||a| - g| %.3f m/s^2, |w| %.4f rad/s\n", rate,
                   sigma * 1e3, names[i], ea, ew);
        if (ea > *wa) *wa = ea, *wsa = i;
        if (ew > *ww) *ww = ew, *wsw = i;
    }
    mdc_imu_output_close(&o);
    mdc_motion_free(m);
}

static void test_clean(void) {
    double wa, ww;
    int sa = 0, sw = 0;
    one(30.0, 0.02e-3, 0.0, 1, &wa, &ww, &sa, &sw);
    printf("  clean capture (30 fps, 0.02 mm), 10 s, default estimator: worst ||a| - g| %.3f "
           "m/s^2 (%s; bound 0.2), worst |w| %.4f rad/s (%s; bound 0.05)\n",
           wa, names[sa], ww, names[sw]);
    T_CHECK(wa <= 0.2, "||a| - g| %g at %s", wa, names[sa]);
    T_CHECK(ww < 0.05, "|w| %g at %s", ww, names[sw]);
}

static void test_cmu_level(void) {
    const double cut[4] = {0.0, 3.0, 2.0, 1.5};
    for (int c = 0; c < 4; c++) {
        double wa, ww;
        int sa = 0, sw = 0;
        one(120.0, 0.25e-3, cut[c], c == 0, &wa, &ww, &sa, &sw);
        printf("  CMU-level jitter (120 fps, 0.25 mm), cut-off %g Hz: worst ||a| - g| %.3f m/s^2 "
               "(%s), worst |w| %.4f rad/s (%s)%s\n",
               cut[c] > 0 ? cut[c] : 6.0, wa, names[sa], ww, names[sw],
               wa <= 0.2 && ww < 0.05 ? "" : "  NOT MET");
    }
}

int main(void) {
    T_RUN(test_clean);
    T_RUN(test_cmu_level);
    return T_DONE();
}
