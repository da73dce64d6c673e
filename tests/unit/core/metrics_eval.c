/* Tests the metrics core/metrics.h added for issue 16 on hand-built poses: MPJPE against a
 * direct per-joint mean, foot float and lift, joint angles (a right angle at each elbow, a
 * knee bent forwards reads below 180 and the same knee bent backwards above it), the angle
 * range's quantiles and violations, and the joint speed ratio against a clip's top speed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "metrics.h"
#include "motion.h"
#include "skeleton.h"
#include "testutil.h"

#define J MDC_H36M_JOINTS

/* A standing pose facing +Z (left on +X), hips 0.9 m up, legs straight, arms hanging. */
static void stand(float *p) {
    static const float pose[J][3] = {
        {0, 0.9f, 0},     {-0.1f, 0.9f, 0}, {-0.1f, 0.5f, 0}, {-0.1f, 0.1f, 0}, /* R leg */
        {0.1f, 0.9f, 0},  {0.1f, 0.5f, 0},  {0.1f, 0.1f, 0},                    /* L leg */
        {0, 1.15f, 0},    {0, 1.4f, 0},     {0, 1.5f, 0},     {0, 1.65f, 0},    /* trunk */
        {0.2f, 1.4f, 0},  {0.2f, 1.1f, 0},  {0.2f, 0.8f, 0},                    /* L arm */
        {-0.2f, 1.4f, 0}, {-0.2f, 1.1f, 0}, {-0.2f, 0.8f, 0}};                  /* R arm */
    memcpy(p, pose, sizeof pose);
}

static void test_mpjpe(void) {
    enum { K = 2, T = 3, NJ = 4 };
    float pred[K][T][3 * NJ], gt[T][3 * NJ];
    memset(gt, 0, sizeof gt);
    for (int k = 0; k < K; k++)
        for (int t = 0; t < T; t++)
            for (int j = 0; j < NJ; j++) {
                /* joint j of sample k off by (j + 1) * (k + 1) cm along one axis */
                float *p = pred[k][t] + 3 * j;
                p[0] = p[1] = p[2] = 0;
                p[j % 3] = 0.01f * (float) ((j + 1) * (k + 1));
            }
    double m = mdc_metric_mpjpe(&pred[0][0][0], K, &gt[0][0], T, NJ);
    printf("  MPJPE best of 2: %.6f m (want (1+2+3+4)/4 cm = 0.025)\n", m);
    T_CLOSE(m, 0.025, 1e-7);
}

static void test_float(void) {
    mdc_motion_t *m = mdc_motion_new(4, J, 50);
    for (int f = 0; f < 4; f++) stand(m->pos + (size_t) f * J * 3);
    /* frames 2, 3: both ankles 8 and 12 cm up */
    for (int f = 2; f < 4; f++)
        mdc_motion_at(m, f, MDC_J_L_ANKLE)[1] += 0.08f,
            mdc_motion_at(m, f, MDC_J_R_ANKLE)[1] += 0.12f;
    double lift, fl = mdc_metric_float(m, 0, 4, 0.1, 0.05, &lift);
    printf("  float: %.3f of frames, lift %.4f m (want 0.5 and 0.04)\n", fl, lift);
    T_CLOSE(fl, 0.5, 1e-12);
    T_CLOSE(lift, 0.04, 1e-6);
    mdc_motion_free(m);
}

static void test_angles(void) {
    mdc_motion_t *m = mdc_motion_new(3, J, 50);
    for (int f = 0; f < 3; f++) stand(m->pos + (size_t) f * J * 3);
    double a[MDC_METRIC_N_ANGLES];
    mdc_metric_angles(m, 0, a);
    printf("  standing: r_knee %.2f l_knee %.2f r_elbow %.2f spine %.2f\n", a[0], a[1], a[2], a[8]);
    T_CLOSE(a[0], 180, 1e-3);
    T_CLOSE(a[2], 180, 1e-3);
    T_CLOSE(a[8], 180, 1e-3);
    /* frame 1: the right knee bends forwards (shank back, ankle at -Z) by 30 degrees, the
     * left elbow folds to 90 (forearm forwards along +Z) */
    float *ra = mdc_motion_at(m, 1, MDC_J_R_ANKLE), *rk = mdc_motion_at(m, 1, MDC_J_R_KNEE);
    ra[1] = rk[1] - 0.4f * (float) cos(M_PI / 6), ra[2] = -0.4f * (float) sin(M_PI / 6);
    float *lw = mdc_motion_at(m, 1, MDC_J_L_WRIST), *le = mdc_motion_at(m, 1, MDC_J_L_ELBOW);
    lw[1] = le[1], lw[2] = 0.3f;
    mdc_metric_angles(m, 1, a);
    printf("  knee bent forwards 30: %.2f (want 150), elbow folded: %.2f (want 90)\n", a[0], a[3]);
    T_CLOSE(a[0], 150, 1e-3);
    T_CLOSE(a[3], 90, 1e-3);
    /* frame 2: the same knee bent backwards (ankle at +Z) reads past straight */
    ra = mdc_motion_at(m, 2, MDC_J_R_ANKLE), rk = mdc_motion_at(m, 2, MDC_J_R_KNEE);
    ra[1] = rk[1] - 0.4f * (float) cos(M_PI / 18), ra[2] = 0.4f * (float) sin(M_PI / 18);
    mdc_metric_angles(m, 2, a);
    printf("  knee bent backwards 10: %.2f (want 190)\n", a[0]);
    T_CLOSE(a[0], 190, 1e-3);
    /* range from the three frames at q 0 and 1: the knee spans 150..190 */
    const mdc_motion_t *clips[1] = {m};
    mdc_angle_range_t r;
    T_CHECK(mdc_metric_angle_range(clips, 1, 1, 0, 1, &r) == 0, "angle range failed");
    printf("  range: r_knee %.2f..%.2f l_elbow %.2f..%.2f over %ld frames\n", r.lo[0], r.hi[0],
           r.lo[3], r.hi[3], r.n_frames);
    T_CLOSE(r.lo[0], 150, 1e-3);
    T_CLOSE(r.hi[0], 190, 1e-3);
    T_CHECK(r.n_frames == 3, "frames %ld", r.n_frames);
    /* against a range that ends at straight (180), frame 2 is 10 degrees out */
    r.hi[0] = 180;
    double ex[MDC_METRIC_N_ANGLES], worst;
    double out = mdc_metric_angle_violation(m, 0, 3, &r, &worst, ex);
    printf("  violations: %.3f of frames, worst %.3f deg (r_knee %.3f)\n", out, worst, ex[0]);
    T_CLOSE(out, 1.0 / 3, 1e-12);
    T_CLOSE(worst, 10, 1e-3);
    T_CLOSE(ex[0], 10, 1e-3);
    T_CHECK(mdc_metric_angle_range(clips, 0, 1, 0, 1, &r) == MDC_EINVAL, "no frames accepted");
    mdc_motion_free(m);
}

static void test_speed(void) {
    /* 10 frames at 50 Hz; the right wrist moves 1 cm per frame (0.5 m/s), 3 cm on step 6 */
    mdc_motion_t *m = mdc_motion_new(10, J, 50);
    for (int f = 0; f < 10; f++) {
        stand(m->pos + (size_t) f * J * 3);
        mdc_motion_at(m, f, MDC_J_R_WRIST)[2] = 0.01f * f + (f >= 7 ? 0.02f : 0);
    }
    double top[J];
    mdc_metric_joint_speed_max(m, 0, 10, top);
    printf("  top speeds: wrist %.4f m/s (want 1.5), pelvis %.4f\n", top[MDC_J_R_WRIST], top[0]);
    T_CLOSE(top[MDC_J_R_WRIST], 1.5, 1e-5);
    T_CLOSE(top[0], 0, 1e-12);
    double ref[J];
    for (int j = 0; j < J; j++) ref[j] = 0.5; /* top speed 0.5 m/s everywhere */
    double r_in = mdc_metric_speed_ratio(m, 2, 3, ref),
           r_jump = mdc_metric_speed_ratio(m, 6, 2, ref);
    printf("  speed ratio: frames 2..4 %.4f (want 1), 6..7 %.4f (want 3)\n", r_in, r_jump);
    T_CLOSE(r_in, 1, 1e-5);
    T_CLOSE(r_jump, 3, 1e-5);
    mdc_motion_free(m);
}

int main(void) {
    T_RUN(test_mpjpe);
    T_RUN(test_float);
    T_RUN(test_angles);
    T_RUN(test_speed);
    return T_DONE();
}
