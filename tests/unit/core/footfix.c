/*
 * footfix.c - tests of the contact-aware foot solve (core/footfix.c) on synthetic legs:
 * a planted foot that slides is pinned, a foot below the floor is lifted, bone lengths are
 * kept, the IK reaches what it can and clamps what it cannot, and bad shapes are refused.
 */
#include "footfix.h"

#include "skeleton.h"
#include "testutil.h"

#define RATE 50.0

/* Standing pose: pelvis 0.9 m up, hips +-0.1 m in x (left +x), knees slightly forward,
 * ankles at y = 0.08 (the floor of these clips). */
static void stand(float *pose) {
    memset(pose, 0, sizeof(float) * 3 * MDC_H36M_JOINTS);
    for (int j = 0; j < MDC_H36M_JOINTS; j++) pose[3 * j + 1] = 1.2f; /* upper body */
    const float x[2] = {-0.1f, 0.1f};
    const int hip[2] = {MDC_J_R_HIP, MDC_J_L_HIP}, knee[2] = {MDC_J_R_KNEE, MDC_J_L_KNEE},
              ank[2] = {MDC_J_R_ANKLE, MDC_J_L_ANKLE};
    pose[1] = 0.9f;
    for (int f = 0; f < 2; f++) {
        pose[3 * hip[f]] = x[f], pose[3 * hip[f] + 1] = 0.9f;
        pose[3 * knee[f]] = x[f], pose[3 * knee[f] + 1] = 0.5f, pose[3 * knee[f] + 2] = 0.03f;
        pose[3 * ank[f]] = x[f], pose[3 * ank[f] + 1] = 0.08f;
    }
}

static mdc_motion_t *still(int n) {
    mdc_motion_t *m = mdc_motion_new(n, MDC_H36M_JOINTS, RATE);
    for (int t = 0; t < n; t++) stand(mdc_motion_at(m, t, 0));
    return m;
}

static double dist(const float *a, const float *b) {
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Moves a leg's knee and ankle by (dx, dy, dz), the thigh then stretches: the IK must bring
 * it back to its length. */
static void shift_leg(float *pose, int knee, int ank, double dx, double dy, double dz) {
    pose[3 * knee] += (float) (0.5 * dx), pose[3 * knee + 1] += (float) (0.5 * dy);
    pose[3 * knee + 2] += (float) (0.5 * dz);
    pose[3 * ank] += (float) dx, pose[3 * ank + 1] += (float) dy, pose[3 * ank + 2] += (float) dz;
}

static void test_sliding_foot_pinned(void) {
    const int n = 80, s0 = 15, len = 50;
    mdc_motion_t *a = still(30), *b = still(30);
    float *gen = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    /* away from the seams, the right foot slides forward 8 cm and back at floor height (peak
     * 0.25 m/s), the way the network lets a planted foot ride with the pelvis */
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        stand(p);
        double z = g >= s0 && g < s0 + len ? 0.04 * (1 - cos(2 * M_PI * (g - s0) / len)) : 0;
        shift_leg(p, MDC_J_R_KNEE, MDC_J_R_ANKLE, 0, 0, z);
    }
    float ref[3 * MDC_H36M_JOINTS];
    stand(ref);
    float *orig = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    memcpy(orig, gen, sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    mdc_footfix_params_t p = mdc_footfix_default_params();
    mdc_footfix_stats_t st;
    mdc_error_t err = {{0}};
    int rc = mdc_footfix_apply(gen, n, a, b, &p, &st, &err);
    T_CHECK(rc == 0, "apply: %s", err.msg);
    double worst_xz = 0, worst_len = 0, worst_y = 0;
    for (int g = 0; g < n; g++) {
        const float *q = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        const float *an = q + 3 * MDC_J_R_ANKLE;
        worst_xz = fmax(worst_xz,
                        hypot(an[0] - ref[3 * MDC_J_R_ANKLE], an[2] - ref[3 * MDC_J_R_ANKLE + 2]));
        worst_y = fmax(worst_y, fabs(an[1] - 0.08));
        const float *o = orig + (size_t) g * 3 * MDC_H36M_JOINTS;
        worst_len = fmax(worst_len, fabs(dist(q + 3 * MDC_J_R_HIP, q + 3 * MDC_J_R_KNEE) -
                                         dist(o + 3 * MDC_J_R_HIP, o + 3 * MDC_J_R_KNEE)));
        worst_len = fmax(worst_len, fabs(dist(q + 3 * MDC_J_R_KNEE, an) -
                                         dist(o + 3 * MDC_J_R_KNEE, o + 3 * MDC_J_R_ANKLE)));
    }
    printf("sliding foot: %d contacts, %d pinned foot-frames; worst ankle xz off the clips' "
           "%.2e m, height %.2e m, bone length error %.2e m\n",
           st.contacts, st.pinned, worst_xz, worst_y, worst_len);
    T_CHECK(st.contacts >= 1, "no contact found");
    /* 0.1 mm: the knee's change is smoothed in time and the shin re-aimed, so the ankle may
     * miss its pin by a little */
    T_CHECK(worst_xz < 1e-4, "planted foot still slides %.3g m", worst_xz);
    T_CHECK(worst_y < 1e-4, "planted foot height off by %.3g m", worst_y);
    T_CHECK(worst_len < 1e-5, "bone lengths changed by %.3g m", worst_len);
    /* the knee bends forward, as it did */
    for (int g = 0; g < n; g++) {
        const float *q = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        T_CHECK(q[3 * MDC_J_R_KNEE + 2] > 0, "frame %d: knee at z %.3f bends backwards", g,
                q[3 * MDC_J_R_KNEE + 2]);
    }
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

/* Standing on the right leg: the left ankle held 15 cm up (knee raised with it). */
static void one_leg(float *pose) {
    stand(pose);
    shift_leg(pose, MDC_J_L_KNEE, MDC_J_L_ANKLE, 0, 0.15, 0);
}

static void test_foot_below_floor_lifted(void) {
    const int n = 50;
    mdc_motion_t *a = still(30), *b = still(30);
    for (int t = 0; t < 30; t++) one_leg(mdc_motion_at(a, t, 0)), one_leg(mdc_motion_at(b, t, 0));
    float *gen = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    float *orig = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    /* the raised left foot swings 1.5 m forward (fast: no contact) and sinks from
     * 15 cm above to 5 cm under the floor at mid-swing */
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        one_leg(p);
        double u = (g + 1.0) / (n + 1);
        double z = 1.5 * u, y = -0.2 * sin(M_PI * u) * sin(M_PI * u);
        shift_leg(p, MDC_J_L_KNEE, MDC_J_L_ANKLE, 0, y, z);
    }
    memcpy(orig, gen, sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    mdc_footfix_params_t p = mdc_footfix_default_params();
    mdc_footfix_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_footfix_apply(gen, n, a, b, &p, &st, &err) == 0, "apply: %s", err.msg);
    double lo = 1e9, lo0 = 1e9, worst_len = 0;
    for (int g = 0; g < n; g++) {
        const float *q = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        const float *o = orig + (size_t) g * 3 * MDC_H36M_JOINTS;
        lo = fmin(lo, q[3 * MDC_J_L_ANKLE + 1]);
        lo0 = fmin(lo0, o[3 * MDC_J_L_ANKLE + 1]);
        worst_len = fmax(worst_len, fabs(dist(q + 3 * MDC_J_L_HIP, q + 3 * MDC_J_L_KNEE) -
                                         dist(o + 3 * MDC_J_L_HIP, o + 3 * MDC_J_L_KNEE)));
        worst_len = fmax(worst_len, fabs(dist(q + 3 * MDC_J_L_KNEE, q + 3 * MDC_J_L_ANKLE) -
                                         dist(o + 3 * MDC_J_L_KNEE, o + 3 * MDC_J_L_ANKLE)));
        /* the rest of the body is untouched */
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            if (j == MDC_J_L_KNEE || j == MDC_J_L_ANKLE) continue;
            T_CHECK(!memcmp(q + 3 * j, o + 3 * j, sizeof(float) * 3), "frame %d joint %d moved", g,
                    j);
        }
    }
    printf("sinking foot: lowest ankle %.4f m before, %.4f m after (floor 0.08), %d lifted, "
           "max lift %.4f m, bone length error %.2e m\n",
           lo0, lo, st.lifted, st.max_lift, worst_len);
    T_CHECK(lo0 < 0.08 - 0.04, "test input should sink (%.3f)", lo0);
    /* within 2 mm (the smoothed knee, above); the bound is 1 cm */
    T_CHECK(lo >= 0.08 - 0.002, "ankle still %.4f m below the floor", 0.08 - lo);
    T_CHECK(st.max_lift > 0.04, "lift %.4f", st.max_lift);
    T_CHECK(worst_len < 1e-5, "bone lengths changed by %.3g m", worst_len);
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

/* The network's dip next to a seam: a standing leg's ankle sinks 4 cm under the floor 3 to 9
 * frames after seam A (where seam blending ends and the foot solve's seam tolerance and
 * faded knee used to leave it up to 4 cm under). With the floor guarantee no ankle ends more
 * than 2.5 mm under the floor anywhere; without it, it stays centimetres under (the test can
 * fail). Lengths are kept either way. */
static void test_floor_guard_near_seam(void) {
    const int n = 40;
    mdc_motion_t *a = still(30), *b = still(30);
    float *gen = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    float *orig = malloc(sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
        stand(p);
        double u = g < 2 || g > 10 ? 0 : sin(M_PI * (g - 2) / 8.0);
        shift_leg(p, MDC_J_L_KNEE, MDC_J_L_ANKLE, 0, -0.04 * u * u, 0.01 * u);
    }
    memcpy(orig, gen, sizeof(float) * 3 * MDC_H36M_JOINTS * n);
    double lo[2], len[2];
    for (int on = 0; on < 2; on++) {
        memcpy(gen, orig, sizeof(float) * 3 * MDC_H36M_JOINTS * n);
        mdc_footfix_params_t p = mdc_footfix_default_params();
        p.floor_guard = on;
        mdc_error_t err = {{0}};
        T_CHECK(mdc_footfix_apply(gen, n, a, b, &p, NULL, &err) == 0, "apply: %s", err.msg);
        lo[on] = 1e9, len[on] = 0;
        for (int g = 0; g < n; g++) {
            const float *q = gen + (size_t) g * 3 * MDC_H36M_JOINTS;
            const float *o = orig + (size_t) g * 3 * MDC_H36M_JOINTS;
            lo[on] = fmin(lo[on], fmin(q[3 * MDC_J_L_ANKLE + 1], q[3 * MDC_J_R_ANKLE + 1]));
            len[on] = fmax(len[on], fabs(dist(q + 3 * MDC_J_L_HIP, q + 3 * MDC_J_L_KNEE) -
                                         dist(o + 3 * MDC_J_L_HIP, o + 3 * MDC_J_L_KNEE)));
            len[on] = fmax(len[on], fabs(dist(q + 3 * MDC_J_L_KNEE, q + 3 * MDC_J_L_ANKLE) -
                                         dist(o + 3 * MDC_J_L_KNEE, o + 3 * MDC_J_L_ANKLE)));
        }
    }
    printf("dip next to a seam: lowest ankle %.2f cm under the floor without the guarantee, "
           "%.2f cm with it; bone length error %.1e m\n",
           100 * (0.08 - lo[0]), 100 * (0.08 - lo[1]), fmax(len[0], len[1]));
    T_CHECK(0.08 - lo[0] > 0.01, "without the guarantee the dip should stay (%.4f)", 0.08 - lo[0]);
    T_CHECK(lo[1] >= 0.08 - 0.0025, "ankle %.4f m under the floor", 0.08 - lo[1]);
    T_CHECK(fmax(len[0], len[1]) < 1e-5, "bone lengths changed by %.3g m", fmax(len[0], len[1]));
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

static void test_leg_ik(void) {
    const float hip[3] = {0, 0.9f, 0};
    float knee[3] = {0, 0.5f, 0.05f}, ankle[3] = {0, 0.1f, 0};
    const double L1 = dist(hip, knee), L2 = dist(knee, ankle);
    /* reachable: the ankle lands on the target, lengths kept, knee stays forward (+z) */
    double t[3] = {0.05, 0.15, 0.2};
    int c = mdc_footfix_leg_ik(hip, knee, ankle, t, 179.5);
    T_CHECK(c == 0, "reachable target reported clamped");
    T_CLOSE(ankle[0], t[0], 1e-6);
    T_CLOSE(ankle[1], t[1], 1e-6);
    T_CLOSE(ankle[2], t[2], 1e-6);
    T_CLOSE(dist(hip, knee), L1, 1e-5);
    T_CLOSE(dist(knee, ankle), L2, 1e-5);
    T_CHECK(knee[2] > 0.1, "knee z %.3f: expected in front of the hip-ankle line", knee[2]);
    /* out of reach: clamped, lengths kept, the knee angle at the limit, not past it */
    float knee2[3] = {0, 0.5f, 0.05f}, ankle2[3] = {0, 0.1f, 0};
    double far[3] = {0, -0.5, 0.6};
    c = mdc_footfix_leg_ik(hip, knee2, ankle2, far, 170.0);
    T_CHECK(c == 1, "unreachable target not reported");
    T_CLOSE(dist(hip, knee2), L1, 1e-5);
    T_CLOSE(dist(knee2, ankle2), L2, 1e-5);
    double u[3], v[3];
    for (int k = 0; k < 3; k++) u[k] = hip[k] - knee2[k], v[k] = ankle2[k] - knee2[k];
    double ang = acos((u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (L1 * L2)) * 180 / M_PI;
    printf("leg IK: reachable target met; unreachable: knee angle %.3f deg (limit 170)\n", ang);
    T_CHECK(fabs(ang - 170.0) < 0.01, "knee angle %.3f, expected the 170 limit", ang);
}

static void test_bad_input(void) {
    mdc_motion_t *a = still(5), *b = mdc_motion_new(5, 3, RATE);
    float gen[3 * MDC_H36M_JOINTS * 2];
    stand(gen), stand(gen + 3 * MDC_H36M_JOINTS);
    mdc_footfix_params_t p = mdc_footfix_default_params();
    mdc_error_t err = {{0}};
    int rc = mdc_footfix_apply(gen, 2, a, b, &p, NULL, &err);
    printf("bad input: %s\n", err.msg);
    T_CHECK(rc == MDC_ESHAPE, "rc %d", rc);
    T_CHECK(mdc_footfix_apply(gen, 0, a, a, &p, NULL, &err) == 0, "empty gap");
    mdc_motion_free(a), mdc_motion_free(b);
}

int main(void) {
    T_RUN(test_sliding_foot_pinned);
    T_RUN(test_foot_below_floor_lifted);
    T_RUN(test_floor_guard_near_seam);
    T_RUN(test_leg_ik);
    T_RUN(test_bad_input);
    return T_DONE();
}
