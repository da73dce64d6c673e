/*
 * footfix_hinge.c - the foot solve holds a planted leg's bend plane (core/footfix.c
 * hold_hinges): with the foot still on the floor and the knee wandering sideways (the way the
 * network's knees do during a contact), the solved knee stays in the contact's mean plane, so
 * the shank does not turn about its axis; bone lengths and the ankle stay where they were.
 */
#include "footfix.h"

#include "skeleton.h"
#include "testutil.h"

#define RATE 50.0

/* Standing pose: hips +-0.1 m, knees 8 cm forward of the hip-ankle line, ankles at 0.08 m. */
static void stand(float *pose) {
    memset(pose, 0, sizeof(float) * 3 * MDC_H36M_JOINTS);
    for (int j = 0; j < MDC_H36M_JOINTS; j++) pose[3 * j + 1] = 1.2f;
    const float x[2] = {-0.1f, 0.1f};
    const int hip[2] = {MDC_J_R_HIP, MDC_J_L_HIP}, knee[2] = {MDC_J_R_KNEE, MDC_J_L_KNEE},
              ank[2] = {MDC_J_R_ANKLE, MDC_J_L_ANKLE};
    pose[1] = 0.9f;
    for (int f = 0; f < 2; f++) {
        pose[3 * hip[f]] = x[f], pose[3 * hip[f] + 1] = 0.9f;
        pose[3 * knee[f]] = x[f], pose[3 * knee[f] + 1] = 0.5f, pose[3 * knee[f] + 2] = 0.08f;
        pose[3 * ank[f]] = x[f], pose[3 * ank[f] + 1] = 0.08f;
    }
}

/* Unit normal of the plane (hip, knee, ankle). */
static void plane(const float *p, int h, int k, int a, double n[3]) {
    double u[3], v[3];
    for (int i = 0; i < 3; i++)
        u[i] = p[3 * k + i] - p[3 * h + i], v[i] = p[3 * a + i] - p[3 * h + i];
    n[0] = u[1] * v[2] - u[2] * v[1], n[1] = u[2] * v[0] - u[0] * v[2],
    n[2] = u[0] * v[1] - u[1] * v[0];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 3; i++) n[i] /= l;
}

static double len(const float *p, int a, int b) {
    double d[3] = {p[3 * a] - p[3 * b], p[3 * a + 1] - p[3 * b + 1], p[3 * a + 2] - p[3 * b + 2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* Largest angle (rad) between the plane normals of frames [g0, g1) and frame g0's. */
static double plane_spread(const float *gen, int g0, int g1) {
    const int J3 = 3 * MDC_H36M_JOINTS;
    double n0[3], worst = 0;
    plane(gen + (size_t) g0 * J3, MDC_J_R_HIP, MDC_J_R_KNEE, MDC_J_R_ANKLE, n0);
    for (int g = g0; g < g1; g++) {
        double n[3];
        plane(gen + (size_t) g * J3, MDC_J_R_HIP, MDC_J_R_KNEE, MDC_J_R_ANKLE, n);
        double c = n[0] * n0[0] + n[1] * n0[1] + n[2] * n0[2];
        worst = fmax(worst, acos(fmin(1.0, fabs(c))));
    }
    return worst;
}

static void test_held_plane(void) {
    const int n = 80, J3 = 3 * MDC_H36M_JOINTS;
    mdc_motion_t *a = mdc_motion_new(30, MDC_H36M_JOINTS, RATE),
                 *b = mdc_motion_new(30, MDC_H36M_JOINTS, RATE);
    for (int t = 0; t < 30; t++) stand(mdc_motion_at(a, t, 0)), stand(mdc_motion_at(b, t, 0));
    float *gen = malloc(sizeof(float) * J3 * n), *orig = malloc(sizeof(float) * J3 * n);
    /* the right knee swings 4 cm sideways at 2 Hz, the foot planted: the leg's plane turns by
     * up to atan(4 / 8) = 27 degrees about the hip-ankle line */
    for (int g = 0; g < n; g++) {
        float *p = gen + (size_t) g * J3;
        stand(p);
        double sx = 0.04 * sin(2 * M_PI * 2.0 * g / RATE);
        double z = 0.08, l = sqrt(z * z + sx * sx);
        p[3 * MDC_J_R_KNEE] += (float) (sx * 0.08 / l),
            p[3 * MDC_J_R_KNEE + 2] = (float) (z * 0.08 / l);
    }
    memcpy(orig, gen, sizeof(float) * J3 * n);
    const int g0 = 20, g1 = 60; /* away from the seams, where the solve fades out */
    double before = plane_spread(gen, g0, g1);
    mdc_footfix_params_t p = mdc_footfix_default_params();
    mdc_footfix_stats_t st;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_footfix_apply(gen, n, a, b, &p, &st, &err) == 0, "apply: %s", err.msg);
    double after = plane_spread(gen, g0, g1), dlen = 0, dank = 0;
    for (int g = 0; g < n; g++) {
        const float *q = gen + (size_t) g * J3, *o = orig + (size_t) g * J3;
        dlen =
            fmax(dlen, fabs(len(q, MDC_J_R_HIP, MDC_J_R_KNEE) - len(o, MDC_J_R_HIP, MDC_J_R_KNEE)));
        dlen = fmax(
            dlen, fabs(len(q, MDC_J_R_KNEE, MDC_J_R_ANKLE) - len(o, MDC_J_R_KNEE, MDC_J_R_ANKLE)));
        for (int k = 0; k < 3; k++)
            dank = fmax(dank, fabs(q[3 * MDC_J_R_ANKLE + k] - o[3 * MDC_J_R_ANKLE + k]));
    }
    printf("  planted foot, knee swinging 4 cm sideways: leg plane turns %.1f deg before the "
           "solve, %.2f deg after (bound: a tenth of that; the knee's change is smoothed in "
           "time); bone lengths within %.1e m, ankle moved %.1e m "
           "(%d contacts)\n",
           before * 180 / M_PI, after * 180 / M_PI, dlen, dank, st.contacts);
    T_CHECK(before > 20 * M_PI / 180, "setup: plane turns only %g rad", before);
    T_CHECK(after < 0.1 * before, "held plane still turns %g deg", after * 180 / M_PI);
    T_CHECK(dlen < 1e-4, "bone lengths changed by %g m", dlen);
    T_CHECK(dank < 1e-3, "ankle moved by %g m", dank);
    free(gen);
    free(orig);
    mdc_motion_free(a);
    mdc_motion_free(b);
}

int main(void) {
    T_RUN(test_held_plane);
    return T_DONE();
}
