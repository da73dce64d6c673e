/*
 * core/rig_wire.c: rigs declared over the wire and rotation clips on them. A real Bandai and a
 * real CMU file go through both declaration forms; their own frames, turned into quaternions
 * and back, must give the same 17 positions as the file read directly (the FK path the
 * daemon uses for rotation clips). Skips (77) without ../shared/data.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bvh.h"
#include "rig_wire.h"
#include "testutil.h"

static const char *BANDAI =
    "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk-left_tired_001.bvh";
static const char *CMU = "data/cmu/train/03/03_01.bvh";

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t) n + 1);
    *len = fread(s, 1, (size_t) n, f);
    s[*len] = 0;
    fclose(f);
    return s;
}

/* The worst distance between the 17 points of src (read with w's table) and those of the
 * same frames sent as quaternions through w (frames [first, first + n)). */
static double roundtrip(const mdc_rig_wire_t *w, const mdc_bvh_t *src, int first, int n) {
    float *q = malloc(sizeof(float) * 4 * (size_t) w->n_joints * (size_t) n);
    float *t = malloc(sizeof(float) * 3 * (size_t) n);
    for (int f = 0; f < n; f++)
        mdc_rig_wire_frame(w, src, first + f, q + (size_t) f * w->n_joints * 4, t + 3 * f);
    mdc_error_t err = {{0}};
    mdc_bvh_t *clip = NULL;
    T_CHECK(mdc_rig_wire_clip(w, q, t, n, mdc_bvh_rate(src), &clip, &err) == 0, "%s", err.msg);
    mdc_bvh_t cut = *src;
    cut.values = src->values + (size_t) first * src->n_channels;
    cut.n_frames = n;
    mdc_motion_t *a = NULL, *b = NULL;
    T_CHECK(mdc_bvh_to_motion(&cut, w->map, 0, &a, &err) == 0, "%s", err.msg);
    T_CHECK(clip && mdc_bvh_to_motion(clip, w->map, 0, &b, &err) == 0, "%s", err.msg);
    double worst = INFINITY;
    if (a && b && a->n_frames == b->n_frames) {
        worst = 0;
        for (size_t i = 0; i < (size_t) a->n_frames * 51; i++)
            worst = fmax(worst, fabs((double) a->pos[i] - b->pos[i]));
    }
    mdc_motion_free(a), mdc_motion_free(b), mdc_bvh_free(clip);
    free(q), free(t);
    return worst;
}

static void test_bandai_bvh_form(void) {
    size_t len;
    char *text = slurp(t_path(t_shared_dir(), BANDAI), &len);
    if (!text) T_SKIP_CASE("%s not found (../shared/data)", BANDAI);
    mdc_error_t err = {{0}};
    mdc_bvh_t *src = NULL;
    T_CHECK(mdc_bvh_parse(text, len, &src, &err) == 0, "%s", err.msg);
    mdc_rig_wire_t *w = NULL;
    T_CHECK(mdc_rig_wire_from_bvh(text, len, "Hips", 0, &w, &err) == 0, "%s", err.msg);
    if (w && src) {
        T_CHECK(w->n_joints == mdc_bvh_count_joints(src), "%d wire joints", w->n_joints);
        T_CHECK(strcmp(src->joints[w->bvh_index[w->root_joint]].name, "Hips") == 0, "root");
        int n_mapped = 0;
        for (int k = 0; k < w->n_joints; k++) n_mapped += w->mapped[k];
        double d = roundtrip(w, src, 10, 60);
        printf("  bandai (bvh form): %d joints, %d mapped, table '%s', 60 frames as "
               "quaternions -> 17 points within %.2g m of the file's (tol 1e-4)\n",
               w->n_joints, n_mapped, w->map->name, d);
        T_CHECK(d < 1e-4, "round trip %.3g m", d);
        T_CHECK(n_mapped >= 14 && n_mapped < w->n_joints, "%d mapped", n_mapped);
    }
    /* the HIERARCHY alone (no MOTION) also maps */
    char *h = strstr(text, "MOTION");
    mdc_rig_wire_t *w2 = NULL;
    T_CHECK(h && mdc_rig_wire_from_bvh(text, (size_t) (h - text), "Hips", 0.01, &w2, &err) == 0,
            "hierarchy only: %s", err.msg);
    if (w2 && src) {
        double d = roundtrip(w2, src, 0, 30);
        printf("  bandai (hierarchy only, units cm): scale %g, round trip %.2g m\n", w2->map->scale,
               d);
        T_CHECK(d < 1e-4 && w2->map->scale == 0.01, "round trip %.3g m", d);
    }
    /* the ROOT (joint_Root) has position channels, but a joint with none cannot be root */
    mdc_rig_wire_t *w3 = NULL;
    int rc = mdc_rig_wire_from_bvh(text, len, "NoSuchJoint", 0, &w3, &err);
    T_CHECK(rc == MDC_ENOTFOUND && strstr(err.msg, "NoSuchJoint"), "rc %d %s", rc, err.msg);
    mdc_rig_wire_free(w), mdc_rig_wire_free(w2), mdc_rig_wire_free(w3);
    mdc_bvh_free(src);
    free(text);
}

static void test_bandai_joint_list(void) {
    size_t len;
    char *text = slurp(t_path(t_shared_dir(), BANDAI), &len);
    if (!text) T_SKIP_CASE("%s not found (../shared/data)", BANDAI);
    mdc_error_t err = {{0}};
    mdc_bvh_t *src = NULL;
    T_CHECK(mdc_bvh_parse(text, len, &src, &err) == 0, "%s", err.msg);
    /* the joint list a three.js client would send: declared in reverse file order (children
     * before parents) to show order does not matter */
    int n = src ? mdc_bvh_count_joints(src) : 0;
    mdc_rig_wire_joint_t *j = calloc((size_t) n + 1, sizeof *j);
    int *wire = calloc((size_t) (src ? src->n_joints : 1), sizeof *wire);
    int k = n;
    for (int i = 0; src && i < src->n_joints; i++)
        if (!src->joints[i].is_end_site) wire[i] = --k;
    for (int i = 0; src && i < src->n_joints; i++) {
        if (src->joints[i].is_end_site) continue;
        mdc_rig_wire_joint_t *x = &j[wire[i]];
        snprintf(x->name, sizeof x->name, "%s", src->joints[i].name);
        x->parent = src->joints[i].parent < 0 ? -1 : wire[src->joints[i].parent];
        memcpy(x->offset, src->joints[i].offset, sizeof x->offset);
        x->order = 4; /* ZXY, the file's */
    }
    /* a standing pose: frame 0 of the file, in declared order */
    mdc_rig_wire_t *wf = NULL;
    T_CHECK(src && mdc_rig_wire_from_bvh(text, len, "Hips", 0, &wf, &err) == 0, "%s", err.msg);
    double *pose = calloc((size_t) n * 4 + 4, sizeof *pose), proot[3] = {0, 0, 0};
    if (wf) {
        float *q = malloc(sizeof(float) * 4 * (size_t) n), t[3];
        mdc_rig_wire_frame(wf, src, 0, q, t);
        for (int w = 0; w < n; w++)
            for (int a = 0; a < 4; a++) pose[4 * wire[wf->bvh_index[w]] + a] = q[4 * w + a];
        for (int a = 0; a < 3; a++) proot[a] = t[a];
        free(q);
    }
    mdc_rig_wire_t *w = NULL;
    T_CHECK(mdc_rig_wire_from_joints(j, n, "Hips", 0, pose, proot, &w, &err) == 0, "%s", err.msg);
    if (w && src && wf) {
        /* wire order: the declared one; positions from the same quaternions agree */
        T_CHECK(w->n_joints == n, "%d joints", w->n_joints);
        int n_frames = 40;
        float *q = malloc(sizeof(float) * 4 * (size_t) n * (size_t) n_frames);
        float *qd = malloc(sizeof(float) * 4 * (size_t) n * (size_t) n_frames);
        float *t = malloc(sizeof(float) * 3 * (size_t) n_frames);
        for (int f = 0; f < n_frames; f++) {
            mdc_rig_wire_frame(wf, src, f, q + (size_t) f * n * 4, t + 3 * f);
            for (int x = 0; x < n; x++)
                memcpy(qd + ((size_t) f * n + wire[wf->bvh_index[x]]) * 4,
                       q + ((size_t) f * n + x) * 4, 4 * sizeof(float));
        }
        mdc_bvh_t *c1 = NULL, *c2 = NULL;
        mdc_motion_t *m1 = NULL, *m2 = NULL;
        T_CHECK(mdc_rig_wire_clip(wf, q, t, n_frames, 30, &c1, &err) == 0, "%s", err.msg);
        T_CHECK(mdc_rig_wire_clip(w, qd, t, n_frames, 30, &c2, &err) == 0, "%s", err.msg);
        T_CHECK(c1 && mdc_bvh_to_motion(c1, wf->map, 0, &m1, &err) == 0, "%s", err.msg);
        T_CHECK(c2 && mdc_bvh_to_motion(c2, w->map, 0, &m2, &err) == 0, "%s", err.msg);
        double worst = INFINITY;
        if (m1 && m2) {
            worst = 0;
            for (size_t i = 0; i < (size_t) n_frames * 51; i++)
                worst = fmax(worst, fabs((double) m1->pos[i] - m2->pos[i]));
        }
        printf("  bandai as a joint list (%d joints, reverse order, pose given): table '%s', "
               "17 points within %.2g m of the BVH form's (tol 1e-4)\n",
               n, w->map->name, worst);
        T_CHECK(worst < 1e-4, "joint list vs bvh form %.3g m", worst);
        mdc_bvh_free(c1), mdc_bvh_free(c2), mdc_motion_free(m1), mdc_motion_free(m2);
        free(q), free(qd), free(t);
    }
    mdc_rig_wire_free(w), mdc_rig_wire_free(wf);
    free(pose), free(j), free(wire);
    mdc_bvh_free(src);
    free(text);
}

static void test_cmu(void) {
    size_t len;
    char *text = slurp(t_path(t_shared_dir(), CMU), &len);
    if (!text) T_SKIP_CASE("%s not found (../shared/data)", CMU);
    mdc_error_t err = {{0}};
    mdc_bvh_t *src = NULL;
    T_CHECK(mdc_bvh_parse(text, len, &src, &err) == 0, "%s", err.msg);
    mdc_rig_wire_t *w = NULL;
    T_CHECK(mdc_rig_wire_from_bvh(text, len, NULL, 0, &w, &err) == 0, "%s", err.msg);
    if (w && src) {
        double d = roundtrip(w, src, 5, 50);
        printf("  cmu: %d joints, table '%s' (drop %d for wire clips), round trip %.2g m\n",
               w->n_joints, w->map->name, w->map->drop_frames, d);
        T_CHECK(d < 1e-4 && w->map->drop_frames == 0, "round trip %.3g m", d);
    }
    /* abdomen has only rotation channels: it cannot carry the root translation */
    mdc_rig_wire_t *w2 = NULL;
    int rc = mdc_rig_wire_from_bvh(text, len, "abdomen", 0, &w2, &err);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "position channels"), "rc %d: %s", rc, err.msg);
    mdc_rig_wire_free(w), mdc_rig_wire_free(w2);
    mdc_bvh_free(src);
    free(text);
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double) t.tv_sec + (double) t.tv_nsec * 1e-9;
}

/* What a declaration costs the daemon's loop thread (docs/SERVER.md, "Rigs and rotations"):
 * printed, not checked (the machine is shared). */
static void test_mapping_cost(void) {
    const char *files[2] = {BANDAI, CMU};
    for (int i = 0; i < 2; i++) {
        size_t len = 0;
        char *text = slurp(t_path(t_shared_dir(), files[i]), &len);
        if (!text) T_SKIP_CASE("%s not found (../shared/data)", files[i]);
        char *m = strstr(text, "MOTION");
        size_t lens[2] = {m ? (size_t) (m - text) : len, len};
        for (int k = 0; k < 2; k++) {
            mdc_error_t err = {{0}};
            double t0 = now_s();
            int reps = 10, rc = 0;
            for (int r = 0; r < reps; r++) {
                mdc_rig_wire_t *w = NULL;
                rc |= mdc_rig_wire_from_bvh(text, lens[k], i == 0 ? "Hips" : NULL, 0, &w, &err);
                mdc_rig_wire_free(w);
            }
            printf("  mapping cost: %s, %s (%zu bytes): %.2f ms per declaration (mean of %d)\n",
                   strrchr(files[i], '/') + 1, k ? "whole file" : "hierarchy only", lens[k],
                   (now_s() - t0) / reps * 1e3, reps);
            T_CHECK(rc == 0, "%s", err.msg);
        }
        free(text);
    }
}

static void test_not_humanoid(void) {
    mdc_rig_wire_joint_t j[3] = {
        {"Base", -1, {0, 0, 0}, 4}, {"Arm", 0, {0, 10, 0}, 4}, {"Tip", 1, {0, 10, 0}, 4}};
    mdc_rig_wire_t *w = NULL;
    mdc_error_t err = {{0}};
    int rc = mdc_rig_wire_from_joints(j, 3, NULL, 0, NULL, NULL, &w, &err);
    printf("  a 3-joint arm: rc %d, '%.100s'\n", rc, err.msg);
    T_CHECK(rc == MDC_ENOTFOUND && !w && err.msg[0], "rc %d", rc);
}

static void test_contacts(void) {
    /* 30 frames: feet on the floor, the right foot swings fast in frames 10..19 */
    mdc_motion_t *m = mdc_motion_new(30, 17, 50);
    for (int f = 0; f < 30; f++)
        for (int k = 0; k < 17; k++) {
            float *p = m->pos + ((size_t) f * 17 + k) * 3;
            p[0] = 0, p[1] = k == MDC_J_L_ANKLE || k == MDC_J_R_ANKLE ? 0.08f : 1.0f, p[2] = 0;
            if (k == MDC_J_R_ANKLE && f >= 10 && f < 20) p[1] = 0.2f, p[2] = 0.05f * (f - 9);
        }
    unsigned char c[30];
    mdc_error_t err = {{0}};
    T_CHECK(mdc_rig_wire_contacts(m, 10, 10, c, &err) == 0, "%s", err.msg);
    int left = 0, right = 0;
    for (int f = 0; f < 30; f++) left += c[f] & 1, right += (c[f] >> 1) & 1;
    printf("  contacts: left planted %d/30 frames, right %d/30 (swing 10..19)\n", left, right);
    T_CHECK(left == 30 && (c[5] & 2) && !(c[15] & 2) && right >= 15 && right <= 20,
            "left %d right %d", left, right);
    mdc_motion_free(m);
}

int main(void) {
    T_RUN(test_bandai_bvh_form);
    T_RUN(test_bandai_joint_list);
    T_RUN(test_cmu);
    T_RUN(test_mapping_cost);
    T_RUN(test_not_humanoid);
    T_RUN(test_contacts);
    return T_DONE();
}
