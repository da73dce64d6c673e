/*
 * speedlimit.c - tests of core/speedlimit.c on a synthetic body: a wrist that jumps 40 cm in
 * four frames mid-gap (the network's bursts) ends under the cap with every bone length, the
 * pelvis and the legs kept and the burst's start and end in place; a pelvis surge ends under
 * its cap with the body's shape kept; off (factor 0) and on
 * motion already under its cap, nothing changes, bit for bit; bad shapes are refused.
 */
#include "speedlimit.h"

#include "skeleton.h"
#include "testutil.h"

#define RATE 50.0
#define J3   (3 * MDC_H36M_JOINTS)

/* A standing pose facing +Z, left +X, the right arm hanging. */
static void stand(float *p) {
    const double ys[MDC_H36M_JOINTS] = {0.9,  0.9,  0.5,  0.08, 0.9,  0.5,  0.08, 1.15, 1.4,
                                        1.52, 1.66, 1.38, 1.12, 0.88, 1.38, 1.12, 0.88};
    const double xs[MDC_H36M_JOINTS] = {0, -0.1, -0.1, -0.1, 0.1,  0.1,   0.1,   0,    0,
                                        0, 0,    0.17, 0.17, 0.17, -0.17, -0.17, -0.17};
    for (int j = 0; j < MDC_H36M_JOINTS; j++)
        p[3 * j] = (float) xs[j], p[3 * j + 1] = (float) ys[j], p[3 * j + 2] = 0;
}

/* The right forearm turned forwards by angle a (radians) about the elbow. */
static void forearm(float *p, double a) {
    const float *e = p + 3 * MDC_J_R_ELBOW;
    float *w = p + 3 * MDC_J_R_WRIST;
    w[0] = e[0], w[1] = (float) (e[1] - 0.24 * cos(a)), w[2] = (float) (e[2] + 0.24 * sin(a));
}

static mdc_motion_t *still(int n, double a) {
    mdc_motion_t *m = mdc_motion_new(n, MDC_H36M_JOINTS, RATE);
    for (int t = 0; t < n; t++) stand(mdc_motion_at(m, t, 0)), forearm(mdc_motion_at(m, t, 0), a);
    return m;
}

static double blen(const float *p, int j) {
    const float *q = p + 3 * mdc_h36m_parents[j];
    p += 3 * j;
    return sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                (p[2] - q[2]) * (p[2] - q[2]));
}

static double step(const float *p, const float *q, int j) {
    p += 3 * j, q += 3 * j;
    return sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                (p[2] - q[2]) * (p[2] - q[2])) *
           RATE;
}

static void test_burst_spread(void) {
    const int n = 60, s0 = 28;
    const double a1 = 2.0; /* the forearm swings 115 degrees forwards: the wrist moves 40 cm */
    mdc_motion_t *a = still(20, 0), *b = still(20, a1);
    float *gen = malloc(sizeof(float) * J3 * n), *orig = malloc(sizeof(float) * J3 * n);
    for (int g = 0; g < n; g++) {
        double u = g < s0 ? 0 : g >= s0 + 4 ? 1 : (g - s0 + 1) / 5.0;
        stand(gen + (size_t) g * J3), forearm(gen + (size_t) g * J3, u * a1);
    }
    memcpy(orig, gen, sizeof(float) * J3 * n);
    mdc_speedlimit_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_speed_limit(gen, n, a, b, 1.2, 64, &st, &err) == 0, "limit: %s", err.msg);
    /* the cap: 1.2 x 1 m/s (the clips keep the arm still) */
    double worst = 0, worst0 = 0, worst_len = 0;
    const float *pa = mdc_motion_at(a, 19, 0), *pb = mdc_motion_at(b, 0, 0);
    for (int g = -1; g < n; g++) {
        const float *p = g < 0 ? pa : gen + (size_t) g * J3;
        const float *q = g + 1 < n ? gen + (size_t) (g + 1) * J3 : pb;
        const float *p0 = g < 0 ? pa : orig + (size_t) g * J3;
        const float *q0 = g + 1 < n ? orig + (size_t) (g + 1) * J3 : pb;
        for (int j = MDC_J_SPINE; j < MDC_H36M_JOINTS; j++)
            worst = fmax(worst, step(p, q, j)), worst0 = fmax(worst0, step(p0, q0, j));
    }
    for (int g = 0; g < n; g++) {
        const float *q = gen + (size_t) g * J3, *o = orig + (size_t) g * J3;
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            worst_len = fmax(worst_len, fabs(blen(q, j) - blen(o, j)));
        for (int j = 0; j < MDC_J_SPINE; j++) /* pelvis and legs untouched */
            T_CHECK(!memcmp(q + 3 * j, o + 3 * j, sizeof(float) * 3), "frame %d joint %d moved", g,
                    j);
    }
    printf("wrist burst: top speed %.2f m/s before, %.3f after (cap 1.2), %d passes, %d -> %d "
           "steps over, bone length error %.2e m\n",
           worst0, worst, st.passes, st.over_before, st.over_after, worst_len);
    T_CHECK(worst0 > 4.0, "test input should be fast (%.2f)", worst0);
    T_CHECK(worst <= 1.2 * 1.0001, "wrist still at %.3f m/s", worst);
    T_CHECK(st.over_after == 0, "%d steps over after", st.over_after);
    T_CHECK(worst_len < 1e-5, "bone lengths changed by %.3g m", worst_len);
    /* the burst starts and ends where it did: the first and last frames of the gap are the
     * clips' poses still (within 2 mm) */
    T_CHECK(step(gen, orig, MDC_J_R_WRIST) / RATE < 0.002, "first frame moved");
    T_CHECK(step(gen + (size_t) (n - 1) * J3, orig + (size_t) (n - 1) * J3, MDC_J_R_WRIST) / RATE <
                0.002,
            "last frame moved");
    /* off: bit for bit */
    memcpy(gen, orig, sizeof(float) * J3 * n);
    T_CHECK(mdc_speed_limit(gen, n, a, b, 0, 64, &st, &err) == 0, "off");
    T_CHECK(!memcmp(gen, orig, sizeof(float) * J3 * n), "factor 0 changed the frames");
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

static void test_slow_untouched(void) {
    const int n = 40;
    mdc_motion_t *a = still(10, 0), *b = still(10, 0.5);
    float *gen = malloc(sizeof(float) * J3 * n), *orig = malloc(sizeof(float) * J3 * n);
    for (int g = 0; g < n; g++)
        stand(gen + (size_t) g * J3), forearm(gen + (size_t) g * J3, 0.5 * (g + 1.0) / (n + 1));
    memcpy(orig, gen, sizeof(float) * J3 * n);
    mdc_speedlimit_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_speed_limit(gen, n, a, b, 1.2, 64, &st, &err) == 0, "limit: %s", err.msg);
    T_CHECK(st.passes == 0 && st.over_before == 0, "passes %d", st.passes);
    T_CHECK(!memcmp(gen, orig, sizeof(float) * J3 * n), "slow motion changed");
    mdc_motion_t *bad = mdc_motion_new(5, 3, RATE);
    T_CHECK(mdc_speed_limit(gen, n, a, bad, 1.2, 64, NULL, &err) == MDC_ESHAPE, "bad shape");
    printf("slow motion untouched; bad input: %s\n", err.msg);
    mdc_motion_free(bad);
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

/* The trajectory surging: the whole body jumps 12 cm forwards in three frames mid-gap. The
 * pelvis ends under its cap, the body keeps its shape (every bone length) and goes where
 * it went. */
static void test_pelvis_surge(void) {
    const int n = 50, s0 = 22;
    mdc_motion_t *a = still(20, 0), *b = still(20, 0);
    for (int t = 0; t < 20; t++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++) mdc_motion_at(b, t, j)[2] += 0.12f;
    float *gen = malloc(sizeof(float) * J3 * n), *orig = malloc(sizeof(float) * J3 * n);
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * J3;
        stand(p), forearm(p, 0);
        double u = g < s0 ? 0 : g >= s0 + 3 ? 1 : (g - s0 + 1) / 4.0;
        for (int j = 0; j < MDC_H36M_JOINTS; j++) p[3 * j + 2] += (float) (0.12 * u);
    }
    memcpy(orig, gen, sizeof(float) * J3 * n);
    mdc_speedlimit_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_speed_limit(gen, n, a, b, 1.2, 64, &st, &err) == 0, "limit: %s", err.msg);
    double worst = 0, worst0 = 0, worst_len = 0;
    for (int g = 0; g + 1 < n; g++) {
        worst = fmax(worst, step(gen + (size_t) g * J3, gen + (size_t) (g + 1) * J3, 0));
        worst0 = fmax(worst0, step(orig + (size_t) g * J3, orig + (size_t) (g + 1) * J3, 0));
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            worst_len = fmax(
                worst_len, fabs(blen(gen + (size_t) g * J3, j) - blen(orig + (size_t) g * J3, j)));
    }
    printf("pelvis surge: %.2f m/s before, %.3f after (cap 1.2), %d passes, bone length error "
           "%.2e m\n",
           worst0, worst, st.passes, worst_len);
    T_CHECK(worst0 > 1.4, "test input should surge (%.2f)", worst0);
    T_CHECK(worst <= 1.2 * 1.0001, "pelvis still at %.3f m/s", worst);
    T_CHECK(worst_len < 1e-5, "bone lengths changed by %.3g m", worst_len);
    T_CHECK(step(gen + (size_t) (n - 1) * J3, orig + (size_t) (n - 1) * J3, 0) / RATE < 0.002,
            "last frame moved");
    free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

/* The legs after the foot solve: the right knee and ankle kick 30 cm forwards in three
 * frames. Under the cap after, lengths kept, hips and pelvis untouched; with every frame of
 * that leg frozen (a planted foot), nothing moves. */
static void test_leg_kick(void) {
    const int n = 50, s0 = 20;
    mdc_motion_t *a = still(20, 0), *b = still(20, 0);
    float *gen = malloc(sizeof(float) * J3 * n), *orig = malloc(sizeof(float) * J3 * n);
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * J3;
        stand(p), forearm(p, 0);
        double u = g < s0 ? 0 : g >= s0 + 3 ? 1 : (g - s0 + 1) / 4.0, th = 0.7 * u;
        /* the whole leg turns about the hip by th (thigh and shin straight) */
        const float *h = p + 3 * MDC_J_R_HIP;
        for (int k = 0; k < 2; k++) {
            float *q = p + 3 * (k ? MDC_J_R_ANKLE : MDC_J_R_KNEE);
            double r = h[1] - q[1];
            q[1] = (float) (h[1] - r * cos(th)), q[2] = (float) (h[2] + r * sin(th));
        }
    }
    for (int t = 0; t < 20; t++)
        memcpy(mdc_motion_at(b, t, 0), gen + (size_t) (n - 1) * J3, sizeof(float) * J3);
    memcpy(orig, gen, sizeof(float) * J3 * n);
    mdc_speedlimit_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_speed_limit_legs(gen, n, a, b, 1.2, 64, NULL, &st, &err) == 0, "legs: %s", err.msg);
    double worst = 0, worst0 = 0, worst_len = 0;
    for (int g = 0; g + 1 < n; g++) {
        const float *p = gen + (size_t) g * J3, *q = gen + (size_t) (g + 1) * J3;
        const float *p0 = orig + (size_t) g * J3, *q0 = orig + (size_t) (g + 1) * J3;
        worst = fmax(worst, fmax(step(p, q, MDC_J_R_KNEE), step(p, q, MDC_J_R_ANKLE)));
        worst0 = fmax(worst0, fmax(step(p0, q0, MDC_J_R_KNEE), step(p0, q0, MDC_J_R_ANKLE)));
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            worst_len = fmax(worst_len, fabs(blen(p, j) - blen(p0, j)));
        for (int j = 0; j < MDC_H36M_JOINTS; j++)
            if (j != MDC_J_R_KNEE && j != MDC_J_R_ANKLE)
                T_CHECK(!memcmp(p + 3 * j, p0 + 3 * j, sizeof(float) * 3), "frame %d joint %d", g,
                        j);
    }
    printf("leg kick: %.2f m/s before, %.3f after (cap 1.2), %d passes, bone length error "
           "%.2e m\n",
           worst0, worst, st.passes, worst_len);
    T_CHECK(worst0 > 2.0, "test input should kick (%.2f)", worst0);
    T_CHECK(worst <= 1.2 * 1.0001, "leg still at %.3f m/s", worst);
    T_CHECK(worst_len < 1e-5, "bone lengths changed by %.3g m", worst_len);
    unsigned char *frozen = malloc((size_t) 2 * n);
    for (int g = 0; g < n; g++) frozen[2 * g] = 1, frozen[2 * g + 1] = 0;
    memcpy(gen, orig, sizeof(float) * J3 * n);
    T_CHECK(mdc_speed_limit_legs(gen, n, a, b, 1.2, 64, frozen, &st, &err) == 0, "frozen");
    T_CHECK(!memcmp(gen, orig, sizeof(float) * J3 * n), "a frozen leg moved");
    free(frozen), free(gen), free(orig);
    mdc_motion_free(a), mdc_motion_free(b);
}

int main(void) {
    T_RUN(test_burst_spread);
    T_RUN(test_pelvis_surge);
    T_RUN(test_leg_kick);
    T_RUN(test_slow_untouched);
    return T_DONE();
}
