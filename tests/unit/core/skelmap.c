/*
 * tests/unit/core/skelmap.c - skeleton mapping tables (core/skelmap.c): the table grammar and
 * its errors, built-ins equal to skeletons/<name>.map, detection, and each rule kind and the
 * axes option applied to a BVH with a hand-computed answer.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "skelmap.h"
#include "skeleton.h"
#include "testutil.h"

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t) n + 1);
    if (fread(s, 1, (size_t) n, f) != (size_t) n) n = 0;
    s[n] = 0;
    fclose(f);
    *len = (size_t) n;
    return s;
}

/* The compiled-in tables are byte-identical to the files users read and copy. */
static void test_builtins_match_files(void) {
    int n = mdc_skelmap_builtin_count();
    T_CHECK(n == 3, "built-ins %d", n);
    for (int i = 0; i < n; i++) {
        const mdc_skelmap_t *m = mdc_skelmap_builtin_at(i);
        T_CHECK(m != NULL, "built-in %d", i);
        if (!m) continue;
        T_CHECK(mdc_skelmap_builtin(m->name) == m, "lookup %s", m->name);
        char rel[128];
        snprintf(rel, sizeof rel, "skeletons/%s.map", m->name);
        size_t len = 0;
        char *file = slurp(t_path(t_source_dir(), rel), &len);
        T_CHECK(file != NULL, "cannot read %s", rel);
        const char *text = mdc_skelmap_builtin_text(m->name);
        T_CHECK(file && text && strlen(text) == len && !memcmp(file, text, len),
                "%s differs from the built-in text (regenerate core/skelmap_builtin.c)", rel);
        /* Loading the file gives the same table. */
        mdc_skelmap_t *l = NULL;
        mdc_error_t err = {{0}};
        T_CHECK(mdc_skelmap_load(t_path(t_source_dir(), rel), &l, &err) == MDC_OK, "%s", err.msg);
        T_CHECK(l && !memcmp(l, m, sizeof *l), "%s: loaded table differs", rel);
        mdc_skelmap_free(l);
        free(file);
        printf("        %-8s scale %g drop %d: %s\n", m->name, m->scale, m->drop_frames,
               m->describe);
    }
    const mdc_skelmap_t *c = mdc_skelmap_builtin("cmu-daz");
    T_CHECK(c && c->scale == 0.01 && c->drop_frames == 5, "cmu-daz facts");
    T_CHECK(c && c->rule[MDC_J_HEAD].kind == MDC_SKELMAP_OFFSET && c->rule[MDC_J_HEAD].vec[1] == 17,
            "head rule");
    T_CHECK(mdc_skelmap_builtin("nope") == NULL, "unknown built-in");
}

static const char *MIN_TABLE =
    "name t\n"
    "pelvis joint a\nr_hip joint a\nr_knee joint a\nr_ankle joint a\nl_hip joint a\n"
    "l_knee joint a\nl_ankle joint a\nspine joint a\nthorax joint a\nneck joint a\n"
    "head joint a\nl_shoulder joint a\nl_elbow joint a\nl_wrist joint a\n"
    "r_shoulder joint a\nr_elbow joint a\n";

/* Grammar errors name the line (or list what is missing). */
static void test_parse_errors(void) {
    char buf[2048];
    struct {
        const char *extra; /* appended to MIN_TABLE (which lacks r_wrist) */
        int status;
        const char *must;
    } cases[] = {
        {"", MDC_EPARSE, "t.map: no rule for joint(s) r_wrist"},
        {"r_wrist joint a\nr_wrist joint a\n", MDC_EPARSE,
         "t.map line 19: joint 'r_wrist' already mapped at line 18"},
        {"r_wrist bone a\n", MDC_EPARSE,
         "t.map line 18: r_wrist: expected 'r_wrist joint NAME | mean"},
        {"r_wrist offset a 1 2\n", MDC_EPARSE,
         "t.map line 18: r_wrist: expected 'r_wrist offset NAME X Y Z"},
        {"r_wrist offset a 1 2 nan\n", MDC_EPARSE, "t.map line 18"},
        {"r_wrist lerp a b\n", MDC_EPARSE,
         "t.map line 18: r_wrist: expected 'r_wrist lerp NAME NAME T'"},
        {"r_wrist joint a\nscale -1\n", MDC_EPARSE,
         "t.map line 19: scale needs one positive number"},
        {"r_wrist joint a\ndrop 1.5\n", MDC_EPARSE, "t.map line 19: drop needs a whole number"},
        {"r_wrist joint a\naxes X X Y\n", MDC_EPARSE,
         "t.map line 19: expected 'axes' with a signed permutation"},
        {"r_wrist joint a\nup w\n", MDC_EPARSE, "t.map line 19"},
        {"r_wrist joint a\ntranslation sometimes\n", MDC_EPARSE,
         "t.map line 19: translation must be"},
        {"r_wrist joint a\nhips joint a\n", MDC_EPARSE, "t.map line 19: unknown keyword 'hips'"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(buf, sizeof buf, "%s%s", MIN_TABLE, cases[i].extra);
        mdc_skelmap_t *m = NULL;
        mdc_error_t err = {{0}};
        int rc = mdc_skelmap_parse(buf, strlen(buf), "t.map", &m, &err);
        T_CHECK(rc == cases[i].status && !m, "case %zu: rc %d (%s)", i, rc, err.msg);
        T_CHECK(strstr(err.msg, cases[i].must) != NULL, "case %zu: '%s' lacks '%s'", i, err.msg,
                cases[i].must);
    }
    /* No name line. */
    snprintf(buf, sizeof buf, "%sr_wrist joint a\n", MIN_TABLE + strlen("name t\n"));
    mdc_skelmap_t *m = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_skelmap_parse(buf, strlen(buf), "t.map", &m, &err) == MDC_EPARSE &&
                strstr(err.msg, "missing 'name'"),
            "%s", err.msg);
    /* A complete table with comments and CRLF parses. */
    snprintf(buf, sizeof buf, "# comment\r\n%sr_wrist mean a b # trailing comment\r\nup z\r\n",
             MIN_TABLE);
    T_CHECK(mdc_skelmap_parse(buf, strlen(buf), "t.map", &m, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(m && m->rule[MDC_J_R_WRIST].n_src == 2 && m->axes[1] == 3 && m->axes[2] == -2,
            "parsed fields");
    mdc_skelmap_free(m);
}

/* A small BVH: root "a" translated (10, 0, 0) and turned 90 degrees about Z, child "b" at
 * OFFSET (0, 2, 0), grandchild "c" at (0, 2, 0). World: a = (10,0,0); Rz(90)(0,2,0) = (-2,0,0)
 * so b = (8,0,0), c = (6,0,0). */
static const char *SMALL_BVH =
    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation "
    "Xrotation Yrotation\n"
    "JOINT b\n{\nOFFSET 0 2 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nJOINT c\n{\nOFFSET 0 2 0\n"
    "CHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.5\n0 0 0 0 0 0 0 0 0 0 0 0\n10 0 0 90 0 0 0 0 0 0 0 0\n";

static void test_rules_and_axes(void) {
    mdc_bvh_t *b = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_bvh_parse(SMALL_BVH, strlen(SMALL_BVH), &b, &err) == MDC_OK, "%s", err.msg);
    if (!b) return;
    char buf[2048];
    /* pelvis = a, r_hip = mean(a, c) = (8,0,0), r_knee = offset a (1,0,0) -> a + Rz(90)(1,0,0) =
     * (10,1,0), r_ankle = lerp a c 0.25 = (9,0,0), others = b. Scale 0.5, drop 1, up z:
     * output (x, z, -y). */
    snprintf(buf, sizeof buf,
             "name small\nscale 0.5\ndrop 1\nup z\nrequire c_end\npelvis joint a\nr_hip mean a c\n"
             "r_knee offset a 1 0 0\nr_ankle lerp a c 0.25\n%s",
             "l_hip joint b\nl_knee joint b\nl_ankle joint b\nspine joint b\nthorax joint b\n"
             "neck joint b\nhead joint b\nl_shoulder joint b\nl_elbow joint b\nl_wrist joint b\n"
             "r_shoulder joint b\nr_elbow joint b\nr_wrist joint b\n");
    mdc_skelmap_t *m = NULL;
    T_CHECK(mdc_skelmap_parse(buf, strlen(buf), "small.map", &m, &err) == MDC_OK, "%s", err.msg);
    mdc_motion_t *mo = NULL;
    if (m) T_CHECK(mdc_bvh_to_motion(b, m, 0, &mo, &err) == MDC_OK, "%s", err.msg);
    if (mo) {
        T_CHECK(mo->n_frames == 1 && mo->n_joints == 17 && mo->rate == 2, "frames %d rate %g",
                mo->n_frames, mo->rate);
        const double want[5][3] = {{10, 0, 0}, {8, 0, 0}, {10, 1, 0}, {9, 0, 0}, {8, 0, 0}};
        double worst = 0;
        for (int j = 0; j < 5; j++) {
            const float *p = mdc_motion_at(mo, 0, j);
            double e[3] = {want[j][0] * 0.5, want[j][2] * 0.5, -want[j][1] * 0.5}; /* up z */
            for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(p[c] - e[c]));
            if (fabs(p[0] - e[0]) + fabs(p[1] - e[1]) + fabs(p[2] - e[2]) > 1e-6)
                printf("        joint %d: got (%g %g %g), expected (%g %g %g)\n", j, p[0], p[1],
                       p[2], e[0], e[1], e[2]);
        }
        printf(
            "        joint/mean/offset/lerp rules with scale, drop and 'up z': worst error %.3g\n",
            worst);
        T_CHECK(worst < 1e-6, "worst %g", worst);
        /* mdc_skelmap_apply on one frame agrees with the bulk path. */
        double pos[4 * 3], rot[4 * 9], out[17 * 3];
        mdc_bvh_fk_frame(b, b->values + b->n_channels, 0, pos, rot);
        T_CHECK(mdc_skelmap_apply(m, b, pos, rot, out, &err) == MDC_OK, "%s", err.msg);
        double d = 0;
        for (int k = 0; k < 51; k++) d = fmax(d, fabs(out[k] - mo->pos[k]));
        T_CHECK(d < 1e-6, "apply differs by %g", d);
    }
    mdc_motion_free(mo);
    /* Dropping every frame is an error, not an empty motion. */
    if (m) {
        m->drop_frames = 2;
        T_CHECK(mdc_bvh_to_motion(b, m, 0, &mo, &err) == MDC_EINVAL &&
                    strstr(err.msg, "drops 2 frame(s)"),
                "%s", err.msg);
    }
    mdc_skelmap_free(m);
    mdc_bvh_free(b);
}

/* Detection: no built-in fits a 3-joint BVH and the automatic mapping refuses it as not
 * humanoid, saying what to pass instead; check() on one table lists its own missing joints.
 * open() takes names and paths. */
static void test_detect_and_open(void) {
    mdc_bvh_t *b = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_bvh_parse(SMALL_BVH, strlen(SMALL_BVH), &b, &err) == MDC_OK, "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *m = NULL;
    int rc = mdc_skelmap_detect(b, &m, &err);
    printf("        detect message: %.160s...\n", err.msg);
    T_CHECK(rc == MDC_ENOTFOUND && !m, "rc %d", rc);
    T_CHECK(strstr(err.msg, "not a humanoid skeleton") && strstr(err.msg, "--skeleton FILE"),
            "%s", err.msg);
    rc = mdc_skelmap_check(mdc_skelmap_builtin("bandai"), b, &err);
    T_CHECK(rc == MDC_ENOTFOUND && strstr(err.msg, "missing 22 joint(s): joint_Root, Hips, Spine"),
            "%s", err.msg);
    mdc_skelmap_t *o = NULL;
    T_CHECK(mdc_skelmap_open("bandai", &o, &err) == MDC_OK && o && !strcmp(o->name, "bandai"), "%s",
            err.msg);
    mdc_skelmap_free(o);
    o = NULL;
    T_CHECK(mdc_skelmap_open(t_path(t_source_dir(), "skeletons/cmu-daz.map"), &o, &err) == MDC_OK &&
                o,
            "%s", err.msg);
    mdc_skelmap_free(o);
    o = NULL;
    rc = mdc_skelmap_open("no-such-rig", &o, &err);
    T_CHECK(rc == MDC_ENOTFOUND &&
                strstr(err.msg, "neither a built-in table (cmu-daz, bandai, mdc17)"),
            "%s", err.msg);
    mdc_bvh_free(b);
}

/* Real files pick their own table. An absent file is a skip; one that is there and does not
 * load (a parser regression) is a failure. */
static void test_detect_real_files(void) {
    mdc_error_t err = {{0}};
    const mdc_skelmap_t *m = NULL;
    int absent = 0;
    const char *files[2] = {
        "data/cmu/train/09/09_01.bvh",
        "data/bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk_normal_001.bvh"};
    const char *want[2] = {"cmu-daz", "bandai"};
    for (int i = 0; i < 2; i++) {
        mdc_bvh_t *r = NULL;
        const char *path = t_path(t_shared_dir(), files[i]);
        if (!t_file_exists(path)) {
            printf("        %s absent\n", path);
            absent++;
            continue;
        }
        int rc = mdc_bvh_load(path, &r, &err);
        T_CHECK(rc == MDC_OK, "%s: %s", files[i], err.msg);
        if (rc != MDC_OK) continue;
        T_CHECK(mdc_skelmap_detect(r, &m, &err) == MDC_OK && !strcmp(m->name, want[i]), "%s: %s",
                files[i], err.msg);
        mdc_bvh_free(r);
    }
    if (absent) T_SKIP_CASE("%d of 2 real files absent", absent);
}

int main(void) {
    T_RUN(test_builtins_match_files);
    T_RUN(test_parse_errors);
    T_RUN(test_rules_and_axes);
    T_RUN(test_detect_and_open);
    T_RUN(test_detect_real_files);
    return T_DONE();
}
