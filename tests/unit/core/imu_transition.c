/*
 * imu_transition.c - the physics checks of imu_physics.c on transitions between two walking
 * clips of ../shared/data, made with the bundled model (models/default.safetensors): the
 * composition clip A, 90 generated frames, clip B (core/compose.h, default placement and
 * sampler), IMU with the default estimator at 100 Hz over the whole sequence.
 *
 * Checked: pelvis |a| 99th percentile under 3 g over the whole sequence and in the generated
 * part; pelvis |a| median within 10 % of g in each CMU clip part (a Bandai walk reads 1.05-1.25 g
 * on its own, imu_physics.c); the composition's first and last
 * 100 ms against its interior 99th percentile (|a| and |w| of pelvis and head, 1.2x). Pairs:
 * CMU -> CMU, CMU -> Bandai and Bandai -> Bandai walks. Printed, not
 * checked: the generated part's median against g (the bundled model's generated pelvis runs
 * 1.1-1.45 g: docs/RESULTS.md "Virtual IMU" traces it to the network's gait, not the IMU).
 * Skips (77) without the data or the model.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compose.h"
#include "imu.h"
#include "model.h"
#include "motion.h"
#include "testutil.h"

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *) a, y = *(const double *) b;
    return x < y ? -1 : x > y;
}
static double quantile(const double *v, int n, double q) {
    double *s = malloc(sizeof(double) * (size_t) n);
    memcpy(s, v, sizeof(double) * (size_t) n);
    qsort(s, (size_t) n, sizeof(double), cmp_d);
    double i = q * (n - 1);
    int lo = (int) floor(i), hi = lo + 1 < n ? lo + 1 : n - 1;
    double r = s[lo] + (s[hi] - s[lo]) * (i - lo);
    free(s);
    return r;
}

static const char *pairs[][2] = {
    {"data/cmu/train/07/07_01.bvh", "data/cmu/train/08/08_01.bvh"},
    {"data/cmu/train/08/08_02.bvh", "data/cmu/train/07/07_03.bvh"},
    {"data/cmu/train/07/07_01.bvh",
     "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh"},
    {"data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh",
     "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_002.bvh"},
};

static mdc_engine_t *eng;

static void one(const char *pa, const char *pb) {
    mdc_error_t err = {0};
    mdc_motion_t *a = NULL, *b = NULL, *res = NULL;
    T_CHECK(mdc_motion_read(t_path(t_shared_dir(), pa), &a, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_motion_read(t_path(t_shared_dir(), pb), &b, &err) == 0, "%s", err.msg);
    if (!a || !b) return;
    mdc_compose_clip_t clips[2] = {{a, 0, 0}, {b, 0, 0}};
    int gaps[1] = {90}, parts[3];
    mdc_compose_params_t p = mdc_compose_default_params();
    mdc_compose_t *c = NULL;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 1);
    int ok = mdc_compose_new(eng, clips, 2, gaps, &p, &c, &err) == 0 &&
             mdc_compose_run(eng, ctx, c, NULL, NULL, NULL, &err) == 0 &&
             mdc_compose_result(c, 0, &res, &err) == 0;
    T_CHECK(ok, "compose %s -> %s: %s", pa, pb, err.msg);
    if (ok) {
        mdc_compose_layout(c, parts);
        mdc_imu_sensor_t s[2];
        mdc_imu_sensor_parse("pelvis", &s[0], NULL);
        mdc_imu_sensor_parse("head", &s[1], NULL);
        mdc_imu_params_t ip = mdc_imu_default_params();
        mdc_imu_output_t o;
        T_CHECK(mdc_imu_synth(res, s, 2, 100.0, &ip, &o, &err) == 0, "%s", err.msg);
        int n = o.n_samples;
        double *am = malloc(sizeof(double) * (size_t) n * 2);
        double *wm = malloc(sizeof(double) * (size_t) n * 2);
        for (int i = 0; i < 2; i++)
            for (int k = 0; k < n; k++) {
                const float *v = mdc_imu_at(&o, i, k);
                am[i * n + k] = sqrt((double) v[0] * v[0] + (double) v[1] * v[1] + v[2] * v[2]);
                wm[i * n + k] = sqrt((double) v[3] * v[3] + (double) v[4] * v[4] + v[5] * v[5]);
            }
        double rate = mdc_compose_rate(c);
        int b0 = (int) ceil(parts[0] / rate * 100),
            b1 = (int) ceil((parts[0] + parts[1]) / rate * 100);
        if (b1 > n) b1 = n;
        const char *na = strrchr(pa, '/') + 1, *nb = strrchr(pb, '/') + 1;
        double med[3], p99[3];
        int k0[3] = {0, b0, b1}, k1[3] = {b0, b1, n};
        for (int q = 0; q < 3; q++) {
            med[q] = quantile(am + k0[q], k1[q] - k0[q], 0.5);
            p99[q] = quantile(am + k0[q], k1[q] - k0[q], 0.99);
        }
        double all99 = quantile(am, n, 0.99);
        printf("  %s -> %s: pelvis |a| median / p99: clip A %.2f / %.2f, generated %.2f / %.2f, "
               "clip B %.2f / %.2f; whole p99 %.2f m/s^2\n",
               na, nb, med[0], p99[0], med[1], p99[1], med[2], p99[2], all99);
        T_CHECK(all99 < 3 * MDC_IMU_GRAVITY && p99[1] < 3 * MDC_IMU_GRAVITY, "p99 %g %g", all99,
                p99[1]);
        /* CMU clip parts only: the Bandai walks read 1.05-1.25 g alone (imu_physics.c) */
        for (int q = 0; q < 3; q += 2)
            if (strstr(q ? pb : pa, "/cmu/"))
                T_CHECK(fabs(med[q] - MDC_IMU_GRAVITY) <= 0.1 * MDC_IMU_GRAVITY,
                        "%s -> %s: clip part %d median %.2f", na, nb, q / 2, med[q]);
        if (fabs(med[1] - MDC_IMU_GRAVITY) > 0.1 * MDC_IMU_GRAVITY)
            printf("    NOT MET: generated pelvis median %.2f m/s^2 is not within 10 %% of g\n",
                   med[1]);
        for (int i = 0; i < 2; i++)
            for (int g = 0; g < 2; g++) {
                const double *v = (g ? wm : am) + i * n;
                double emax = 0;
                for (int k = 0; k < 10; k++) emax = fmax(emax, fmax(v[k], v[n - 1 - k]));
                double ip99 = quantile(v + 10, n - 20, 0.99);
                printf("    %s %s ends: max %.3f, interior p99 %.3f (%.2fx)\n",
                       i ? "head" : "pelvis", g ? "|w|" : "|a|", emax, ip99, emax / ip99);
                T_CHECK(emax <= 1.2 * ip99, "%s -> %s: %s %s ends %.3f vs interior p99 %.3f", na,
                        nb, i ? "head" : "pelvis", g ? "|w|" : "|a|", emax, ip99);
            }
        double wmed[3], w99[3];
        for (int q = 0; q < 3; q++) {
            wmed[q] = quantile(wm + k0[q], k1[q] - k0[q], 0.5);
            w99[q] = quantile(wm + k0[q], k1[q] - k0[q], 0.99);
        }
        printf("    pelvis |w| median / p99: clip A %.2f / %.2f, generated %.2f / %.2f, clip B "
               "%.2f / %.2f rad/s\n",
               wmed[0], w99[0], wmed[1], w99[1], wmed[2], w99[2]);
        free(am);
        free(wm);
        mdc_imu_output_close(&o);
    }
    mdc_motion_free(res);
    mdc_compose_free(c);
    mdc_ctx_free(ctx);
    mdc_motion_free(a);
    mdc_motion_free(b);
}

static void test_transitions(void) {
    for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++) one(pairs[i][0], pairs[i][1]);
}

int main(void) {
    FILE *f = fopen(t_path(t_shared_dir(), pairs[0][0]), "r");
    if (!f) T_SKIP("no %s/%s", t_shared_dir(), pairs[0][0]);
    fclose(f);
    mdc_error_t err = {0};
    if (mdc_engine_load(t_path(t_source_dir(), "models/default.safetensors"), &eng, &err) < 0)
        T_SKIP("no bundled model: %s", err.msg);
    T_RUN(test_transitions);
    mdc_engine_free(eng);
    return T_DONE();
}
