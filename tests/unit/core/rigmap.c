/*
 * tests/unit/core/rigmap.c - the automatic mapping (core/rigmap.c) on one file of each naming
 * family in tests/data/rigs: detection falls back to it, the family and units are what the
 * file was written with, and the 17 joints it gives stand like a person: plausible stature
 * and pelvis height, the named left on the body's left of its walking direction, the walk
 * heading the way the file faces, ankles on the floor; Frame Times snap to the common rate.
 * Bad skeletons are refused naming what is missing and --skeleton. The real CMU and Bandai
 * files keep their built-in tables (tests/unit/core/bvh.c checks their numbers).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "skelmap.h"
#include "skeleton.h"
#include "testutil.h"

typedef struct rig_case {
    const char *file;
    const char *family; /* substring of explain.family */
    double scale;       /* file units -> metres */
    double rate;        /* expected mdc_bvh_rate */
    double yaw_deg;     /* walking direction in the output, from +Z towards +X */
    int mirrored;
} rig_case_t;

static const rig_case_t cases[] = {
    {"mixamo.bvh", "Mixamo", 0.01, 30, 0, 0},
    {"cmu_motionbuilder.bvh", "CMU cgspeed MotionBuilder", 0.056444, 120, 0, 0},
    {"cmu_3dsmax.bvh", "CMU cgspeed 3ds Max", 0.01, 120, 0, 0},
    {"lafan1.bvh", "LaFAN1", 0.01, 30, 90, 0},
    {"sfu.bvh", "SFU", 0.0254, 120, 0, 0},
    {"rokoko.bvh", "Rokoko", 0.01, 30, 0, 0},
    {"perception_neuron.bvh", "Perception Neuron", 0.01, 30, -120, 0},
    {"optitrack_motive.bvh", "OptiTrack Motive", 1, 120, 0, 0},
    {"xsens_mvn.bvh", "Xsens MVN", 0.01, 60, 0, 0},
    {"vrm_vroid.bvh", "VRM", 1, 30, 0, 0},
    {"unity_humanoid.bvh", "Unity Humanoid", 1, 30, 0, 1},
    {"unreal_mannequin.bvh", "Unreal mannequin", 0.01, 30, 0, 0},
    {"blender_rigify_like.bvh", "unknown naming", 1, 30, 30, 0},
    {"unnamed_topology.bvh", "unknown naming", 0.001, 25, 45, 0},
    /* Rest pose lying along +X, stood up by the root rotation in every frame. */
    {"lying_rest.bvh", "LaFAN1", 0.01, 30, 0, 0},
};

static const float *J(const mdc_motion_t *m, int f, int j) {
    return mdc_motion_at(m, f, j);
}

static void check_case(const rig_case_t *c) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    const char *path = t_path(t_path(t_source_dir(), "tests/data/rigs"), c->file);
    T_CHECK(mdc_bvh_load(path, &b, &err) == MDC_OK, "%s", err.msg);
    if (!b) return;
    T_CHECK(mdc_bvh_rate(b) == c->rate, "%s: rate %.9g, want %g", c->file, mdc_bvh_rate(b),
            c->rate);
    const mdc_skelmap_t *det = NULL;
    T_CHECK(mdc_skelmap_detect(b, &det, &err) == MDC_OK && det && !strcmp(det->name, "auto"),
            "%s: detect: %s", c->file, err.msg);
    mdc_skelmap_t *map = NULL;
    mdc_skelmap_explain_t *ex = calloc(1, sizeof *ex);
    int rc = mdc_skelmap_auto(b, &map, ex, &err);
    T_CHECK(rc == MDC_OK, "%s: %s", c->file, err.msg);
    if (rc < 0) {
        free(ex), mdc_bvh_free(b);
        return;
    }
    /* The interned table detect returned is the same mapping. */
    T_CHECK(det && !memcmp(det->rule, map->rule, sizeof map->rule) &&
                !memcmp(det->axes, map->axes, sizeof map->axes),
            "%s: detect and auto differ", c->file);
    T_CHECK(strstr(ex->family, c->family) != NULL, "%s: family '%s', want '%s'", c->file,
            ex->family, c->family);
    T_CHECK(fabs(map->scale / c->scale - 1) < 1e-9, "%s: scale %g, want %g (%s)", c->file,
            map->scale, c->scale, ex->units);
    T_CHECK(ex->mirrored == c->mirrored, "%s: mirrored %d", c->file, ex->mirrored);
    mdc_motion_t *m = NULL;
    T_CHECK(mdc_bvh_to_motion(b, map, 0, &m, &err) == MDC_OK, "%s", err.msg);
    if (!m) {
        mdc_skelmap_free(map), free(ex), mdc_bvh_free(b);
        return;
    }
    const int F = m->n_frames;
    /* Walking direction: the pelvis from the first to the last frame, horizontally. */
    double t[3] = {J(m, F - 1, MDC_J_PELVIS)[0] - J(m, 0, MDC_J_PELVIS)[0], 0,
                   J(m, F - 1, MDC_J_PELVIS)[2] - J(m, 0, MDC_J_PELVIS)[2]};
    double tn = sqrt(t[0] * t[0] + t[2] * t[2]);
    double yaw = atan2(t[0], t[2]) * 180 / M_PI;
    double dyaw = fmod(fabs(yaw - c->yaw_deg) + 360, 360);
    if (dyaw > 180) dyaw = 360 - dyaw;
    T_CHECK(tn > 0.2 && dyaw < 5, "%s: walks %.2f m towards yaw %.1f, want %.0f", c->file, tn,
            yaw, c->yaw_deg);
    /* Left = up x forward = (fz, 0, -fx). */
    double left[3] = {t[2] / tn, 0, -t[0] / tn};
    double min_hip = 1e9, min_sh = 1e9, min_ank = 1e9, st_lo = 1e9, st_hi = 0, pel = 0;
    for (int f = 0; f < F; f++) {
        double dh = 0, ds = 0;
        for (int k = 0; k < 3; k++) {
            dh += (J(m, f, MDC_J_L_HIP)[k] - J(m, f, MDC_J_R_HIP)[k]) * left[k];
            ds += (J(m, f, MDC_J_L_SHOULDER)[k] - J(m, f, MDC_J_R_SHOULDER)[k]) * left[k];
        }
        if (dh < min_hip) min_hip = dh;
        if (ds < min_sh) min_sh = ds;
        double a = fmin(J(m, f, MDC_J_L_ANKLE)[1], J(m, f, MDC_J_R_ANKLE)[1]);
        if (a < min_ank) min_ank = a;
        /* Stature: head top over the lower ankle, plus the ankle's own height. */
        double st = J(m, f, MDC_J_HEAD)[1] - a + 0.08;
        if (st < st_lo) st_lo = st;
        if (st > st_hi) st_hi = st;
        pel += J(m, f, MDC_J_PELVIS)[1] / F;
    }
    printf("        %-24s %-34.34s %-9s stature %.2f-%.2f m pelvis %.2f m, L-R hips %.2f "
           "shoulders %.2f m, lowest ankle %.3f m, yaw %.0f\n",
           c->file, ex->family, map->axes[1] == 3 ? "Z-up" : "Y-up", st_lo, st_hi, pel,
           min_hip, min_sh, min_ank, yaw);
    T_CHECK(st_lo > 1.5 && st_hi < 2.0, "%s: stature %.2f..%.2f m", c->file, st_lo, st_hi);
    T_CHECK(pel > 0.85 && pel < 1.1, "%s: pelvis height %.2f m", c->file, pel);
    T_CHECK(min_hip > 0.1 && min_sh > 0.2, "%s: left-right hips %.2f shoulders %.2f m", c->file,
            min_hip, min_sh);
    T_CHECK(min_ank > 0.03 && min_ank < 0.15, "%s: lowest ankle %.3f m", c->file, min_ank);
    /* The table is ordinary data: formatted and parsed back it is the same table (names
     * without spaces). */
    char *text = NULL;
    mdc_skelmap_t *back = NULL;
    T_CHECK(mdc_skelmap_format(map, &text, &err) == MDC_OK, "%s", err.msg);
    if (text) {
        T_CHECK(mdc_skelmap_parse(text, strlen(text), "formatted", &back, &err) == MDC_OK,
                "%s: %s", c->file, err.msg);
        if (back) {
            mdc_motion_t *m2 = NULL;
            T_CHECK(mdc_bvh_to_motion(b, back, 0, &m2, &err) == MDC_OK, "%s", err.msg);
            double worst = 0;
            for (size_t i = 0; m2 && i < (size_t) F * 17 * 3; i++)
                worst = fmax(worst, fabs(m2->pos[i] - m->pos[i]));
            T_CHECK(m2 && worst < 1e-5, "%s: table text round trip moves a joint %.3g m",
                    c->file, worst);
            mdc_motion_free(m2);
        }
    }
    free(text);
    mdc_skelmap_free(back);
    mdc_motion_free(m);
    mdc_skelmap_free(map);
    free(ex);
    mdc_bvh_free(b);
}

static void test_families(void) {
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) check_case(&cases[i]);
}

/* Not humanoid, or limbs missing: MDC_ENOTFOUND naming the chain and --skeleton FILE. */
static void test_refusals(void) {
    static const struct {
        const char *file, *says;
    } bad[] = {
        {"bad_no_legs.bvh", "no legs found: the hips 'Hips' have 1 long branch"},
        {"bad_no_arms.bvh", "no spine branches into two arms and a neck"},
        {"bad_snake.bvh", "found no hips"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        mdc_error_t err = {{0}};
        mdc_bvh_t *b = NULL;
        const char *path = t_path(t_path(t_source_dir(), "tests/data/rigs"), bad[i].file);
        T_CHECK(mdc_bvh_load(path, &b, &err) == MDC_OK, "%s", err.msg);
        if (!b) continue;
        const mdc_skelmap_t *m = NULL;
        int rc = mdc_skelmap_detect(b, &m, &err);
        printf("        %s: %.150s...\n", bad[i].file, err.msg);
        T_CHECK(rc == MDC_ENOTFOUND && !m && strstr(err.msg, bad[i].says) &&
                    strstr(err.msg, "--skeleton FILE"),
                "%s: rc %d: %s", bad[i].file, rc, err.msg);
        mdc_bvh_free(b);
    }
}

/* Side and part parsing through whole mappings of tiny hand-written hierarchies: one-letter
 * side tokens, CamelCase and lower-case prefixes, namespaces and helper bones. */
static void test_names(void) {
    /* Unreal-style helpers must not be taken: ik_foot_l sits beside the leg, the twist bone
     * below the thigh; the mapping picks foot_l and thigh_l (unreal_mannequin.bvh has both). */
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(t_path(t_source_dir(), "tests/data/rigs/unreal_mannequin.bvh"), &b,
                         &err) == MDC_OK,
            "%s", err.msg);
    if (!b) return;
    mdc_skelmap_t *m = NULL;
    T_CHECK(mdc_skelmap_auto(b, &m, NULL, &err) == MDC_OK, "%s", err.msg);
    if (m) {
        T_CHECK(!strcmp(m->rule[MDC_J_L_ANKLE].src[0], "foot_l") &&
                    !strcmp(m->rule[MDC_J_L_HIP].src[0], "thigh_l") &&
                    !strcmp(m->rule[MDC_J_R_SHOULDER].src[0], "upperarm_r") &&
                    m->rule[MDC_J_PELVIS].kind == MDC_SKELMAP_MEAN &&
                    !strcmp(m->rule[MDC_J_PELVIS].src[0], "thigh_l") &&
                    !strcmp(m->rule[MDC_J_PELVIS].src[1], "thigh_r"),
                "ankle %s hip %s shoulder %s pelvis %s %s (the hips' midpoint)",
                m->rule[MDC_J_L_ANKLE].src[0], m->rule[MDC_J_L_HIP].src[0],
                m->rule[MDC_J_R_SHOULDER].src[0], m->rule[MDC_J_PELVIS].src[0],
                m->rule[MDC_J_PELVIS].src[1]);
        T_CHECK(m->axes[0] == 1 && m->axes[1] == 3 && m->axes[2] == -2, "axes %d %d %d",
                m->axes[0], m->axes[1], m->axes[2]);
    }
    mdc_skelmap_free(m);
    mdc_bvh_free(b);
}

/* The preferred table (--skeleton) replaces detection, and a BVH it does not fit is refused
 * naming the missing joints. */
static void test_preferred(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(t_path(t_source_dir(), "tests/data/rigs/mixamo.bvh"), &b, &err) ==
                MDC_OK,
            "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *m = NULL;
    T_CHECK(mdc_skelmap_set_preferred("bandai", &err) == MDC_OK, "%s", err.msg);
    int rc = mdc_skelmap_detect(b, &m, &err);
    T_CHECK(rc == MDC_ENOTFOUND && strstr(err.msg, "--skeleton bandai") &&
                strstr(err.msg, "joint_Root"),
            "rc %d: %s", rc, err.msg);
    T_CHECK(mdc_skelmap_set_preferred("auto", &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_skelmap_detect(b, &m, &err) == MDC_OK && !strcmp(m->name, "auto"), "%s",
            err.msg);
    T_CHECK(!strcmp(mdc_skelmap_preferred_name(), "auto"), "preferred %s",
            mdc_skelmap_preferred_name());
    T_CHECK(mdc_skelmap_set_preferred("no-such-table", &err) == MDC_ENOTFOUND, "%s", err.msg);
    T_CHECK(mdc_skelmap_set_preferred(NULL, &err) == MDC_OK && !mdc_skelmap_preferred_name(),
            "clear");
    mdc_bvh_free(b);
}

/* Frame Time snapping: within 0.05% of a common rate it is that rate. */
static void test_rate_snap(void) {
    static const struct {
        double ft, want;
    } c[] = {{0.0333330, 30},   {0.033333, 30}, {1 / 30.0, 30},  {0.00833333, 120},
             {0.008333, 120},   {0.016667, 60}, {0.04, 25},      {0.0416667, 24},
             {0.0345, 1 / 0.0345}, {0.011, 1 / 0.011}};
    mdc_bvh_t b = {0};
    for (size_t i = 0; i < sizeof c / sizeof *c; i++) {
        b.frame_time = c[i].ft;
        T_CHECK(mdc_bvh_rate(&b) == c[i].want, "Frame Time %.9g -> %.9g Hz, want %.9g", c[i].ft,
                mdc_bvh_rate(&b), c[i].want);
    }
}

int main(void) {
    T_RUN(test_families);
    T_RUN(test_refusals);
    T_RUN(test_names);
    T_RUN(test_preferred);
    T_RUN(test_rate_snap);
    return T_DONE();
}
