/*
 * poselimits.c - tests of core/poselimits.c on synthetic poses: a backward knee comes forward with
 * hip, ankle and both bone lengths kept; a normal knee and an open elbow are left alone; a
 * folded elbow opens to the limit with the forearm's length kept; a knee that swings through
 * straight into a backward bend moves continuously; and the metric that mdc eval reports
 * (mdc_metric_angles) agrees with the result.
 */
#include "poselimits.h"

#include "metrics.h"
#include "motion.h"
#include "skeleton.h"
#include "testutil.h"

/* Standing pose facing +Z (left +X): knees bent forward by `knee_fwd` m, elbows at `elbow`
 * degrees (forearm turned forward and up from hanging). */
static void pose_at(float *p, double knee_fwd, double elbow_deg) {
    memset(p, 0, sizeof(float) * 3 * MDC_H36M_JOINTS);
    const double ys[MDC_H36M_JOINTS] = {0.9,  0.9,  0.5,  0.08, 0.9,  0.5,  0.08, 1.15, 1.4,
                                        1.52, 1.66, 1.38, 1.12, 0.88, 1.38, 1.12, 0.88};
    const double xs[MDC_H36M_JOINTS] = {0, -0.1, -0.1, -0.1, 0.1,  0.1,   0.1,   0,    0,
                                        0, 0,    0.17, 0.17, 0.17, -0.17, -0.17, -0.17};
    for (int j = 0; j < MDC_H36M_JOINTS; j++)
        p[3 * j] = (float) xs[j], p[3 * j + 1] = (float) ys[j];
    p[3 * MDC_J_R_KNEE + 2] = p[3 * MDC_J_L_KNEE + 2] = (float) knee_fwd;
    /* Forearms: from the elbow, 0.24 m, at elbow_deg from the upper arm (which points up). */
    double a = (180.0 - elbow_deg) * 3.14159265358979323846 / 180.0;
    for (int s = 0; s < 2; s++) {
        int e = s ? MDC_J_L_ELBOW : MDC_J_R_ELBOW, w = s ? MDC_J_L_WRIST : MDC_J_R_WRIST;
        p[3 * w] = p[3 * e];
        p[3 * w + 1] = (float) (p[3 * e + 1] - 0.24 * cos(a));
        p[3 * w + 2] = (float) (p[3 * e + 2] + 0.24 * sin(a));
    }
}

static double dist(const float *a, const float *b) {
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static void angles_of(const float *pose, double *out) {
    mdc_motion_t *m = mdc_motion_new(1, MDC_H36M_JOINTS, 50);
    memcpy(m->pos, pose, sizeof(float) * 3 * MDC_H36M_JOINTS);
    mdc_metric_angles(m, 0, out);
    mdc_motion_free(m);
}

static void test_backward_knee(void) {
    float p[3 * MDC_H36M_JOINTS], q[3 * MDC_H36M_JOINTS];
    pose_at(p, -0.06, 120); /* knees 6 cm behind the hip-ankle line: bent backwards */
    memcpy(q, p, sizeof p);
    double before[MDC_METRIC_N_ANGLES];
    angles_of(p, before);
    T_CHECK(before[0] > 180 && before[1] > 180, "setup: knees %.1f %.1f not backward", before[0],
            before[1]);
    mdc_limits_params_t lp = mdc_limits_default_params();
    mdc_limits_stats_t st;
    mdc_limits_apply(q, 1, &lp, &st);
    double after[MDC_METRIC_N_ANGLES];
    angles_of(q, after);
    T_CHECK(after[0] < 180 && after[1] < 180, "knees %.1f %.1f still backward", after[0], after[1]);
    T_CLOSE(after[0], 360 - before[0], 1e-3); /* the same interior angle, forwards */
    T_CHECK(st.knees_flipped == 2, "%d knees flipped", st.knees_flipped);
    T_CLOSE(st.knee_max_deg, before[0] - 180, 1e-3);
    const int hip[2] = {MDC_J_R_HIP, MDC_J_L_HIP}, knee[2] = {MDC_J_R_KNEE, MDC_J_L_KNEE},
              ank[2] = {MDC_J_R_ANKLE, MDC_J_L_ANKLE};
    for (int s = 0; s < 2; s++) {
        T_CLOSE(dist(q + 3 * hip[s], p + 3 * hip[s]), 0, 0);
        T_CLOSE(dist(q + 3 * ank[s], p + 3 * ank[s]), 0, 0);
        T_CLOSE(dist(q + 3 * hip[s], q + 3 * knee[s]), dist(p + 3 * hip[s], p + 3 * knee[s]), 1e-6);
        T_CLOSE(dist(q + 3 * ank[s], q + 3 * knee[s]), dist(p + 3 * ank[s], p + 3 * knee[s]), 1e-6);
        T_CHECK(q[3 * knee[s] + 2] > 0.05, "knee z %.3f: not in front", q[3 * knee[s] + 2]);
    }
}

static void test_normal_pose_untouched(void) {
    float p[3 * MDC_H36M_JOINTS], q[3 * MDC_H36M_JOINTS];
    pose_at(p, 0.05, 120);
    memcpy(q, p, sizeof p);
    mdc_limits_params_t lp = mdc_limits_default_params();
    mdc_limits_stats_t st;
    mdc_limits_apply(q, 1, &lp, &st);
    T_CHECK(!memcmp(p, q, sizeof p), "a normal pose was changed");
    T_CHECK(st.knees_flipped == 0 && st.elbows_opened == 0, "stats %d %d", st.knees_flipped,
            st.elbows_opened);
}

static void test_folded_elbow(void) {
    float p[3 * MDC_H36M_JOINTS], q[3 * MDC_H36M_JOINTS];
    pose_at(p, 0.05, 12); /* elbows folded to 12 degrees */
    memcpy(q, p, sizeof p);
    mdc_limits_params_t lp = mdc_limits_default_params();
    mdc_limits_stats_t st;
    mdc_limits_apply(q, 1, &lp, &st);
    double a[MDC_METRIC_N_ANGLES];
    angles_of(q, a);
    T_CLOSE(a[2], lp.elbow_min_deg, 1e-3);
    T_CLOSE(a[3], lp.elbow_min_deg, 1e-3);
    T_CHECK(st.elbows_opened == 2, "%d elbows opened", st.elbows_opened);
    T_CLOSE(st.elbow_min_deg, 12, 1e-3);
    T_CLOSE(dist(q + 3 * MDC_J_R_ELBOW, q + 3 * MDC_J_R_WRIST), 0.24, 1e-5);
    T_CLOSE(dist(q + 3 * MDC_J_R_ELBOW, p + 3 * MDC_J_R_ELBOW), 0, 0);
    /* off: bit for bit */
    memcpy(q, p, sizeof p);
    lp.knees = 0, lp.elbow_min_deg = 0;
    mdc_limits_apply(q, 1, &lp, NULL);
    T_CHECK(!memcmp(p, q, sizeof p), "limits off changed the pose");
}

/* A knee moving from 6 cm forward to 6 cm backward over 61 frames: after the fix it never
 * jumps (each frame's knee within what the original moved per frame, times a small factor). */
static void test_continuous(void) {
    enum { N = 61 };
    static float seq[N][3 * MDC_H36M_JOINTS];
    for (int f = 0; f < N; f++) pose_at(seq[f], 0.06 - 0.12 * f / (N - 1), 120);
    double step_in = dist(seq[1] + 3 * MDC_J_R_KNEE, seq[0] + 3 * MDC_J_R_KNEE);
    mdc_limits_params_t lp = mdc_limits_default_params();
    mdc_limits_apply(&seq[0][0], N, &lp, NULL);
    double worst = 0;
    for (int f = 1; f < N; f++)
        worst = fmax(worst, dist(seq[f] + 3 * MDC_J_R_KNEE, seq[f - 1] + 3 * MDC_J_R_KNEE));
    T_CHECK(worst <= 1.5 * step_in, "knee jumps %.4f m in a frame (input moves %.4f)", worst,
            step_in);
    double a[MDC_METRIC_N_ANGLES];
    for (int f = 0; f < N; f++) {
        angles_of(seq[f], a);
        T_CHECK(a[0] <= 180 + 1e-6, "frame %d: knee %.2f backward", f, a[0]);
    }
}

int main(void) {
    T_RUN(test_backward_knee);
    T_RUN(test_normal_pose_untouched);
    T_RUN(test_folded_elbow);
    T_RUN(test_continuous);
    return T_DONE();
}
