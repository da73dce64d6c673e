/*
 * tests/unit/core/bvh.c - BVH parser, forward kinematics, channel-level resampling and the
 * 17-joint writer (core/bvh.c, core/bvh_write.c).
 *
 * Known answers are computed here independently (rotation matrices multiplied in the order the
 * channels are listed), never copied from the code under test. Real-data checks use
 * ../shared/data: a case whose clip is absent is counted as skipped (T_SKIP_CASE); a clip that is
 * there and does not load fails.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bvh.h"
#include "motion.h"
#include "skelmap.h"
#include "skeleton.h"
#include "testutil.h"

#define PI 3.14159265358979323846

/* ---- independent reference math ---------------------------------------------------------- */

static void mat_axis(double m[9], int axis, double deg) {
    double c = cos(deg * PI / 180), s = sin(deg * PI / 180);
    double X[9] = {1, 0, 0, 0, c, -s, 0, s, c}, Y[9] = {c, 0, s, 0, 1, 0, -s, 0, c},
           Z[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    memcpy(m, axis == 0 ? X : axis == 1 ? Y : Z, sizeof X);
}
static void mat_mul(double o[9], const double a[9], const double b[9]) {
    double t[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            t[3 * i + j] = 0;
            for (int k = 0; k < 3; k++) t[3 * i + j] += a[3 * i + k] * b[3 * k + j];
        }
    memcpy(o, t, sizeof t);
}
static void mat_vec(double o[3], const double m[9], const double v[3]) {
    double t[3];
    for (int i = 0; i < 3; i++) t[i] = m[3 * i] * v[0] + m[3 * i + 1] * v[1] + m[3 * i + 2] * v[2];
    memcpy(o, t, sizeof t);
}
static double dist3(const double *a, const double *b) {
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

static mdc_bvh_t *parse_ok(const char *text) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    int rc = mdc_bvh_parse(text, strlen(text), &b, &err);
    T_CHECK(rc == MDC_OK, "parse failed: %s", err.msg);
    return b;
}

/* A 2-joint chain: root a (6 channels, rotation order `order`) and b at OFFSET (1, 2, 3) with
 * its own 3 rotation channels, and an End Site at (0, 1, 0). */
static void chain_text(char *buf, size_t cap, const char *order, const char *motion) {
    snprintf(buf, cap,
             "HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition %s\n"
             "  JOINT b\n  {\n    OFFSET 1 2 3\n    CHANNELS 3 %s\n    End Site\n    {\n"
             "      OFFSET 0 1 0\n    }\n  }\n}\nMOTION\n%s",
             order, order, motion);
}

static const char *const orders[6] = {
    "Xrotation Yrotation Zrotation", "Xrotation Zrotation Yrotation",
    "Yrotation Xrotation Zrotation", "Yrotation Zrotation Xrotation",
    "Zrotation Xrotation Yrotation", "Zrotation Yrotation Xrotation",
};

/* 90 degrees about each axis, for every channel order: the child lands where a hand-computed
 * rotation puts (1, 2, 3). */
static void test_fk_90_each_axis_each_order(void) {
    /* Rx(90)(1,2,3) = (1,-3,2); Ry(90) = (3,2,-1); Rz(90) = (-2,1,3). */
    const double want[3][3] = {{1, -3, 2}, {3, 2, -1}, {-2, 1, 3}};
    double worst = 0;
    for (int o = 0; o < 6; o++)
        for (int axis = 0; axis < 3; axis++) {
            char motion[256], text[1024];
            double rot[3] = {0, 0, 0};
            /* Put 90 in the column of the chosen axis, whatever the order. */
            for (int c = 0; c < 3; c++)
                if (orders[o][c * 10] == "XYZ"[axis]) rot[c] = 90;
            snprintf(motion, sizeof motion, "Frames: 1\nFrame Time: 0.1\n10 20 30 %g %g %g 0 0 0\n",
                     rot[0], rot[1], rot[2]);
            chain_text(text, sizeof text, orders[o], motion);
            mdc_bvh_t *b = parse_ok(text);
            if (!b) continue;
            T_CHECK(b->n_joints == 3 && b->n_channels == 9, "joints %d channels %d", b->n_joints,
                    b->n_channels);
            double pos[9], R[27];
            mdc_bvh_fk_frame(b, b->values, MDC_BVH_TRANSLATION_REPLACE, pos, R);
            double exp_b[3] = {10 + want[axis][0], 20 + want[axis][1], 30 + want[axis][2]};
            T_CLOSE(dist3(pos, (double[]){10, 20, 30}), 0, 1e-12);
            worst = fmax(worst, dist3(pos + 3, exp_b));
            T_CHECK(dist3(pos + 3, exp_b) < 1e-12, "order '%s' axis %c: b at (%g %g %g)", orders[o],
                    "XYZ"[axis], pos[3], pos[4], pos[5]);
            mdc_bvh_free(b);
        }
    printf("        90-degree FK, 6 orders x 3 axes: worst error %.3g\n", worst);
}

/* Two non-zero rotations: the order of the channels is the order of the product. */
static void test_fk_composition_order(void) {
    char text[1024];
    /* "Zrotation Xrotation": R = Rz(90) Rx(90): (1,2,3) -> Rx -> (1,-3,2) -> Rz -> (3,1,2). */
    chain_text(text, sizeof text, "Zrotation Xrotation Yrotation",
               "Frames: 1\nFrame Time: 0.1\n0 0 0 90 90 0 0 0 0\n");
    mdc_bvh_t *b = parse_ok(text);
    double pos[9];
    if (b) {
        mdc_bvh_fk_frame(b, b->values, 0, pos, NULL);
        T_CHECK(dist3(pos + 3, (double[]){3, 1, 2}) < 1e-12, "ZX: (%g %g %g)", pos[3], pos[4],
                pos[5]);
        mdc_bvh_free(b);
    }
    /* "Xrotation Zrotation": R = Rx(90) Rz(90): (1,2,3) -> Rz -> (-2,1,3) -> Rx -> (-2,-3,1). */
    chain_text(text, sizeof text, "Xrotation Zrotation Yrotation",
               "Frames: 1\nFrame Time: 0.1\n0 0 0 90 90 0 0 0 0\n");
    b = parse_ok(text);
    if (b) {
        mdc_bvh_fk_frame(b, b->values, 0, pos, NULL);
        T_CHECK(dist3(pos + 3, (double[]){-2, -3, 1}) < 1e-12, "XZ: (%g %g %g)", pos[3], pos[4],
                pos[5]);
        mdc_bvh_free(b);
    }
}

/* Random angles, every order, two levels: positions and world rotations against products of
 * reference matrices; the End Site rides on b's rotation. */
static void test_fk_random_against_matrices(void) {
    srand(12345);
    double worst = 0;
    for (int o = 0; o < 6; o++)
        for (int trial = 0; trial < 20; trial++) {
            double v[9];
            for (int k = 0; k < 9; k++)
                v[k] = (rand() / (double) RAND_MAX - 0.5) * (k < 3 ? 100 : 700);
            char motion[512], text[1400];
            snprintf(motion, sizeof motion,
                     "Frames: 1\nFrame Time: 0.1\n%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g "
                     "%.17g\n",
                     v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
            chain_text(text, sizeof text, orders[o], motion);
            mdc_bvh_t *b = parse_ok(text);
            if (!b) continue;
            double Ra[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, Rb[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, m[9];
            for (int c = 0; c < 3; c++) {
                int axis = orders[o][c * 10] - 'X';
                mat_axis(m, axis, v[3 + c]);
                mat_mul(Ra, Ra, m);
                mat_axis(m, axis, v[6 + c]);
                mat_mul(Rb, Rb, m);
            }
            double pb[3], pe[3], Wb[9], tmp[3];
            mat_vec(tmp, Ra, (double[]){1, 2, 3});
            for (int a = 0; a < 3; a++) pb[a] = v[a] + tmp[a];
            mat_mul(Wb, Ra, Rb);
            mat_vec(tmp, Wb, (double[]){0, 1, 0});
            for (int a = 0; a < 3; a++) pe[a] = pb[a] + tmp[a];
            double pos[9], R[27];
            mdc_bvh_fk_frame(b, b->values, 0, pos, R);
            double e = fmax(dist3(pos + 3, pb), dist3(pos + 6, pe));
            for (int k = 0; k < 9; k++) e = fmax(e, fabs(R[9 + k] - Wb[k]));
            worst = fmax(worst, e);
            mdc_bvh_free(b);
        }
    printf("        random angles, 6 orders: worst FK error %.3g\n", worst);
    T_CHECK(worst < 1e-9, "worst %g", worst);
}

/* Rows wrapped over several lines, tabs, CRLF and blank lines parse to the same values; End
 * Sites become named joints. */
static void test_multiline_crlf_endsites(void) {
    const char *one =
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
        "JOINT b\n{\nOFFSET 1 0 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd Site\n{\nOFFSET 0 "
        "1 0\n}\n"
        "End Site\n{\nOFFSET 0 0 1\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 4 5 6\n7 8 "
        "9 10 11 12\n";
    const char *wrapped =
        "HIERARCHY\r\nROOT a{\r\n\tOFFSET 0 0 0\r\n\tCHANNELS 3 Xposition Yposition Zposition\r\n"
        "JOINT b\r\n{ OFFSET 1 0 0 CHANNELS 3 Zrotation Yrotation Xrotation End Site { OFFSET 0 1 "
        "0 }\r\n"
        "End Site { OFFSET 0 0 1 } } }\r\nMOTION\r\nFrames:2\r\nFrame Time:\t0.5\r\n1 2\r\n 3 4 "
        "5\r\n\r\n6 7 8 9\r\n10\t11 12";
    mdc_bvh_t *a = parse_ok(one), *b = parse_ok(wrapped);
    if (!a || !b) goto out;
    T_CHECK(a->n_joints == 4 && b->n_joints == 4, "joints %d %d", a->n_joints, b->n_joints);
    T_CHECK(a->n_frames == 2 && b->n_frames == 2, "frames %d %d", a->n_frames, b->n_frames);
    T_CHECK(mdc_bvh_count_joints(a) == 2, "real joints %d", mdc_bvh_count_joints(a));
    for (int k = 0; k < 12; k++) T_CLOSE(b->values[k], k + 1, 0);
    T_CHECK(!memcmp(a->values, b->values, 12 * sizeof(double)), "values differ");
    T_CHECK(mdc_bvh_find(a, "b_end") == 2 && mdc_bvh_find(a, "b_end2") == 3, "end site names");
    T_CHECK(a->joints[2].is_end_site && a->joints[2].parent == 1, "end site flags");
    T_CLOSE(mdc_bvh_rate(b), 2.0, 1e-12);
out:
    mdc_bvh_free(a);
    mdc_bvh_free(b);
}

/* Every malformed input gives the documented status and a message with the right line. */
static void test_error_paths(void) {
    static const char *H =
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n";
    struct {
        const char *text;
        int status;
        const char *must; /* substring of the message */
    } cases[] = {
        {"ROOT a\n", MDC_EPARSE, "bvh line 1: expected 'HIERARCHY'"},
        {"HIERARCHY\nROOT a\nOFFSET 0 0 0\n", MDC_EPARSE,
         "bvh line 3: expected '{' after ROOT name, got 'OFFSET'"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nJOINT b\nOFFSET 1 0 0\n", MDC_EPARSE,
         "bvh line 6: expected '{' after JOINT name, got 'OFFSET'"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Qrotation\n}\n",
         MDC_EPARSE, "bvh line 5: CHANNELS of 'a': expected channel 3 of 3"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 7 Xposition\n}\n", MDC_EPARSE,
         "bvh line 5: CHANNELS of 'a': expected a count"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 nan\n}\n", MDC_ENUMERIC,
         "bvh line 4: OFFSET of 'a': non-finite"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 1e999\n}\n", MDC_ENUMERIC, "bvh line 4"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 x 0\n}\n", MDC_EPARSE,
         "bvh line 4: OFFSET of 'a': expected a number, got 'x'"},
        {"HIERARCHY\nROOT a\n{\nCHANNELS 0\n}\n", MDC_EPARSE,
         "bvh line 5: 'a' (line 2) closes without an OFFSET"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nJOINT a\n{\nOFFSET 0 0 0\n}\n}\n", MDC_EPARSE,
         "bvh line 5: duplicate joint name 'a'"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n", MDC_EPARSE,
         "file ends inside 'a' (opened at line 2)"},
        {"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nROTATION 1\n}\n", MDC_EPARSE,
         "bvh line 5: expected OFFSET, CHANNELS, JOINT, End Site or '}' in 'a', got 'ROTATION'"},
        {"HIERARCHY\nMOTION\n", MDC_EPARSE, "bvh line 2: MOTION before any ROOT joint"},
        {"HIERARCHY\nJOINT a\n", MDC_EPARSE,
         "bvh line 2: expected ROOT after HIERARCHY, got 'JOINT'"},
        {"HIERARCHY\nROOT a\x01" "b\n{\nOFFSET 0 0 0\n}\n", MDC_EPARSE,
         "bvh line 2: joint name after ROOT contains a control byte (0x01 at offset 1)"},
    };
    char buf[2048];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        mdc_error_t err = {{0}};
        mdc_bvh_t *b = NULL;
        int rc = mdc_bvh_parse(cases[i].text, strlen(cases[i].text), &b, &err);
        T_CHECK(rc == cases[i].status && b == NULL, "case %zu: rc %d (%s)", i, rc, err.msg);
        T_CHECK(strstr(err.msg, cases[i].must) != NULL, "case %zu: message '%s' lacks '%s'", i,
                err.msg, cases[i].must);
    }
    /* A NUL inside a name (found by the BVH fuzzer: it was stored as an empty name, which the
     * writer then could not write back). */
    {
        static const char nul[] = "HIERARCHY\nROOT \0{\nOFFSET 0 0 0\n}\n";
        mdc_error_t err = {{0}};
        mdc_bvh_t *b = NULL;
        int rc = mdc_bvh_parse(nul, sizeof nul - 1, &b, &err);
        T_CHECK(rc == MDC_EPARSE && b == NULL, "NUL in a name: rc %d (%s)", rc, err.msg);
        T_CHECK(strstr(err.msg, "control byte (0x00") != NULL, "NUL in a name: '%s'", err.msg);
    }
    /* MOTION section errors, after the 6-line hierarchy H. */
    struct {
        const char *motion;
        int status;
        const char *must;
    } mc[] = {
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5\n", MDC_EPARSE,
         "bvh line 11: frame 1 has 2 values, expected 3"},
        {"MOTION\nFrames: 3\nFrame Time: 0.1\n1 2 3\n4 5 6\n", MDC_EPARSE,
         "'Frames: 3' (line 8) but the data has 2 frames"},
        {"MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3\n4 5 6\n", MDC_EPARSE,
         "bvh line 11: more frames than 'Frames: 1'"},
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 abc 6\n", MDC_EPARSE,
         "bvh line 11: frame 1, 'a' Yposition: expected a number, got 'abc'"},
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5 NaN\n", MDC_ENUMERIC,
         "bvh line 11: frame 1, 'a' Zposition: non-finite"},
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5 -inf\n", MDC_ENUMERIC, "bvh line 11"},
        {"MOTION\nFrames: 2\nFrame Time: 0\n1 2 3\n4 5 6\n", MDC_ERANGE,
         "bvh line 9: Frame Time: 0 s is outside"},
        {"MOTION\nFrames: -2\nFrame Time: 0.1\n1 2 3\n", MDC_EPARSE,
         "bvh line 8: Frames: expected a whole number"},
        {"MOTION\nFrames: 0\nFrame Time: 0.1\n", MDC_EPARSE,
         "bvh line 8: Frames: expected a whole number of frames >= 1"},
        {"MOTION\nFrames: 999999\nFrame Time: 0.1\n1 2 3\n", MDC_EPARSE,
         "'Frames: 999999' (line 8) but the data has 1 frames"},
        {"MOTION\nFrames: 99999999999\nFrame Time: 0.1\n1 2 3\n", MDC_ERANGE, "Frames: more than"},
        {"MOTION\nFrame: 2\nFrame Time: 0.1\n1 2 3\n", MDC_EPARSE,
         "bvh line 8: expected 'Frames:', got 'Frame:'"},
        {"MOTION\nFrames: 2\nTime: 0.1\n1 2 3\n", MDC_EPARSE, "bvh line 9: expected 'Frame Time:'"},
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2\n3 4 5 6 7\n", MDC_EPARSE,
         "more values than 'Frames: 2' x 3 channels declares (1 extra)"},
        {"MOTION\nFrames: 2\nFrame Time: 0.1\n1 2\n3 4\n", MDC_EPARSE,
         "data ends inside frame 1 (1 of 3 values)"},
    };
    for (size_t i = 0; i < sizeof mc / sizeof mc[0]; i++) {
        snprintf(buf, sizeof buf, "%s%s", H, mc[i].motion);
        mdc_error_t err = {{0}};
        mdc_bvh_t *b = NULL;
        int rc = mdc_bvh_parse(buf, strlen(buf), &b, &err);
        T_CHECK(rc == mc[i].status && b == NULL, "motion case %zu: rc %d (%s)", i, rc, err.msg);
        T_CHECK(strstr(err.msg, mc[i].must) != NULL, "motion case %zu: message '%s' lacks '%s'", i,
                err.msg, mc[i].must);
    }
    /* Missing file: EIO naming the path. */
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load("/nonexistent/x.bvh", &b, &err) == MDC_EIO &&
                strstr(err.msg, "/nonexistent/x.bvh"),
            "load: %s", err.msg);
}

/* Never crash: every prefix of a valid file, and many random byte mutations, either parse or
 * fail cleanly (a taste of the fuzzer that will run on this later). */
static void test_truncations_and_mutations(void) {
    char text[1024];
    chain_text(text, sizeof text, orders[4],
               "Frames: 2\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9\n");
    size_t len = strlen(text);
    int ok = 0, failed = 0;
    for (size_t n = 0; n <= len; n++) {
        mdc_error_t err = {{0}};
        mdc_bvh_t *b = NULL;
        int rc = mdc_bvh_parse(text, n, &b, &err); /* not NUL-terminated at n */
        if (rc == MDC_OK)
            ok++, mdc_bvh_free(b);
        else {
            failed++;
            T_CHECK(b == NULL && strlen(err.msg) > 0, "prefix %zu: no message", n);
        }
    }
    /* The full text and the one without the final newline parse; shorter ones must fail. */
    T_CHECK(ok == 2, "prefixes that parsed: %d (expected 2)", ok);
    srand(7);
    const char alphabet[] = "{}0123456789.-eE \n\rXYZrotationpsiCHANNELS#";
    char mut[1024];
    int mok = 0;
    for (int t = 0; t < 3000; t++) {
        memcpy(mut, text, len);
        int edits = 1 + rand() % 4;
        for (int e = 0; e < edits; e++)
            mut[rand() % len] = alphabet[rand() % (sizeof alphabet - 1)];
        mdc_bvh_t *b = NULL;
        mdc_error_t err = {{0}};
        if (mdc_bvh_parse(mut, len, &b, &err) == MDC_OK) {
            mok++;
            double pos[9];
            mdc_bvh_fk_frame(b, b->values, 0, pos, NULL);
            mdc_bvh_free(b);
        }
    }
    printf("        %zu prefixes (%d parsed), 3000 mutations (%d parsed), no crash\n", len + 1, ok,
           mok);
}

/* Channel-level resampling: a root turning at a constant rate about Y is slerped exactly; the
 * frame count follows n_out = floor((n - 1) rate_out / rate) + 1; a sinusoidal root path is
 * splined to within a small error; offsets (bone lengths) stay exact. */
static void test_resample_channels(void) {
    const int n = 31; /* 1 s at 30 fps */
    char *text = malloc(64 * 1024), *p;
    p = text +
        sprintf(text,
                "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
                "Yrotation Xrotation Zrotation\nJOINT b\n{\nOFFSET 0 0 10\nCHANNELS 3 Zrotation "
                "Xrotation Yrotation\n"
                "End Site\n{\nOFFSET 0 0 5\n}\n}\n}\nMOTION\nFrames: %d\nFrame Time: 0.0333333\n",
                n);
    for (int f = 0; f < n; f++) {
        double t = f / 30.0;
        p += sprintf(p, "%.17g 0 0 %.17g 0 0 0 0 0\n", sin(2 * PI * 0.5 * t), 4.0 * f);
    }
    mdc_bvh_t *b = parse_ok(text);
    free(text);
    if (!b) return;
    T_CLOSE(mdc_bvh_rate(b), 30.0, 0);
    mdc_bvh_fk_params_t fp = mdc_bvh_fk_default_params();
    fp.rate_out = 50;
    mdc_bvh_frames_t *fr = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_bvh_fk(b, &fp, &fr, &err) == MDC_OK, "%s", err.msg);
    if (fr) {
        T_CHECK(fr->n_frames == 51 && fr->rate == 50, "frames %d rate %g", fr->n_frames, fr->rate);
        double worst_rot = 0, worst_pos = 0, worst_len = 0;
        for (int k = 0; k < fr->n_frames; k++) {
            double t = k / 50.0, ang = 4.0 * 30 * t * PI / 180;
            const double *pa = fr->pos + (size_t) k * 3 * 3, *pb = pa + 3;
            double exp_b[3] = {pa[0] + 10 * sin(ang), 0, 10 * cos(ang)};
            worst_rot = fmax(worst_rot, dist3(pb, exp_b));
            worst_pos = fmax(worst_pos, fabs(pa[0] - sin(2 * PI * 0.5 * t)));
            worst_len = fmax(worst_len, fabs(dist3(pa, pb) - 10) / 10);
        }
        printf("        30->50 Hz: slerp error %.3g, spline error %.3g (amplitude 1), bone length "
               "rel %.3g\n",
               worst_rot, worst_pos, worst_len);
        T_CHECK(worst_rot < 1e-9, "slerp %g", worst_rot);
        T_CHECK(worst_pos < 1e-4, "spline %g", worst_pos);
        T_CHECK(worst_len < 1e-12, "length %g", worst_len);
    }
    mdc_bvh_frames_free(fr);
    /* Dropping frames and a non-integer ratio: 31 - 5 frames, 30 -> 7 Hz: floor(25 * 7 / 30) + 1.
     */
    fp.rate_out = 7, fp.drop_frames = 5;
    fr = NULL;
    T_CHECK(mdc_bvh_fk(b, &fp, &fr, &err) == MDC_OK && fr && fr->n_frames == 6, "frames %d",
            fr ? fr->n_frames : -1);
    mdc_bvh_frames_free(fr);
    fp.drop_frames = 31;
    T_CHECK(mdc_bvh_fk(b, &fp, &fr, &err) == MDC_EINVAL, "drop all: %s", err.msg);
    mdc_bvh_free(b);
}

/* ---- real data -------------------------------------------------------------------------- */

static const char *cmu_walk(void) {
    return t_path(t_shared_dir(), "data/cmu/train/07/07_01.bvh");
}
static const char *cmu_long(void) {
    return t_path(t_shared_dir(), "data/cmu/train/14/14_08.bvh");
}
static const char *bandai_walk(void) {
    return t_path(
        t_shared_dir(),
        "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh");
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* All BVH-level bones (joint to child, offsets and constant channels) keep their length over
 * every frame; the mapped 17 joints are plausible: pelvis height, head above thorax, facing. */
static void check_real(const char *path, const char *want_map, int want_frames, double rate) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    double t0 = now_s();
    int rc = mdc_bvh_load(path, &b, &err);
    double t1 = now_s();
    T_CHECK(rc == MDC_OK, "%s", err.msg);
    if (!b) return;
    FILE *f = fopen(path, "rb");
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fclose(f);
    printf("        %s: %d joints, %d frames, %.1f MB/s parse\n", strrchr(path, '/') + 1,
           b->n_joints, b->n_frames, bytes / 1e6 / (t1 - t0));
    T_CLOSE(mdc_bvh_rate(b), rate, 1e-9);
    const mdc_skelmap_t *map = NULL;
    T_CHECK(mdc_skelmap_detect(b, &map, &err) == MDC_OK && map && !strcmp(map->name, want_map),
            "detect: %s %s", map ? map->name : "-", err.msg);
    if (!map) goto out;

    /* BVH-level bone lengths (skip children of joints whose position channels move: roots). */
    mdc_bvh_fk_params_t fp = mdc_bvh_fk_default_params();
    mdc_bvh_frames_t *fr = NULL;
    T_CHECK(mdc_bvh_fk(b, &fp, &fr, &err) == MDC_OK, "%s", err.msg);
    double worst = 0;
    for (int j = 0; fr && j < b->n_joints; j++) {
        int pj = b->joints[j].parent;
        if (pj < 0 || b->joints[pj].parent < 0) continue;
        if (!strcmp(b->joints[j].name, "Hips")) continue; /* Bandai: root motion lives on Hips */
        double l0 = dist3(fr->pos + 3 * j, fr->pos + 3 * pj);
        for (int k = 1; k < fr->n_frames; k++) {
            double l = dist3(fr->pos + ((size_t) k * b->n_joints + j) * 3,
                             fr->pos + ((size_t) k * b->n_joints + pj) * 3);
            if (l0 > 1e-6) worst = fmax(worst, fabs(l - l0) / l0);
        }
    }
    printf("        BVH bones: worst relative length change %.3g\n", worst);
    T_CHECK(worst < 1e-5, "bone length change %g", worst);
    mdc_bvh_frames_free(fr);

    mdc_motion_t *m = NULL;
    T_CHECK(mdc_bvh_to_motion(b, map, 0, &m, &err) == MDC_OK, "%s", err.msg);
    if (!m) goto out;
    T_CHECK(m->n_joints == 17 && m->n_frames == want_frames, "joints %d frames %d", m->n_joints,
            m->n_frames);
    double pel = 0, head_above = 1e9, lim = 0, fwd = 0;
    for (int k = 0; k < m->n_frames; k++) {
        pel += mdc_motion_at(m, k, MDC_J_PELVIS)[1] / m->n_frames;
        head_above = fmin(head_above, mdc_motion_at(m, k, MDC_J_HEAD)[1] -
                                          mdc_motion_at(m, k, MDC_J_THORAX)[1]);
    }
    /* Limb bones are single BVH bones: their lengths are constant to float precision. */
    const int limbs[] = {2, 3, 5, 6, 12, 13, 15, 16};
    for (size_t i = 0; i < sizeof limbs / sizeof limbs[0]; i++) {
        int j = limbs[i], q = mdc_h36m_parents[j];
        double l0 = 0;
        for (int k = 0; k < m->n_frames; k++) {
            const float *a = mdc_motion_at(m, k, j), *c = mdc_motion_at(m, k, q);
            double d[3] = {a[0], a[1], a[2]}, e[3] = {c[0], c[1], c[2]}, l = dist3(d, e);
            if (k == 0)
                l0 = l;
            else
                lim = fmax(lim, fabs(l - l0) / l0);
        }
    }
    /* Facing: the walk goes forward, i.e. along left x up, with left = l_hip - r_hip. */
    const float *a = mdc_motion_at(m, 0, 0), *z = mdc_motion_at(m, m->n_frames - 1, 0);
    double move[3] = {z[0] - a[0], 0, z[2] - a[2]};
    double left[3] = {0, 0, 0};
    for (int k = 0; k < m->n_frames; k++)
        for (int c = 0; c < 3; c += 2)
            left[c] += mdc_motion_at(m, k, MDC_J_L_HIP)[c] - mdc_motion_at(m, k, MDC_J_R_HIP)[c];
    double facing[3] = {-left[2], 0, left[0]}; /* left x (0,1,0) */
    fwd = (move[0] * facing[0] + move[2] * facing[2]) /
          (sqrt(move[0] * move[0] + move[2] * move[2]) *
           sqrt(facing[0] * facing[0] + facing[2] * facing[2]));
    printf("        %s: pelvis mean height %.3f m, min(head - thorax) %.3f m, limb length change "
           "%.2g, "
           "cos(walk, facing) %.3f\n",
           map->name, pel, head_above, lim, fwd);
    T_CHECK(pel > 0.8 && pel < 1.05, "pelvis height %g", pel);
    T_CHECK(head_above > 0.05, "head above thorax %g", head_above);
    T_CHECK(lim < 1e-5, "limb length change %g", lim);
    T_CHECK(fwd > 0.8, "walk direction vs facing %g", fwd);

    /* Resampled to 50 Hz: count, and on the shared time grid (every 0.1 s at 120 Hz, 0.2 s at
     * 30 Hz) the resampled frames equal the native ones. */
    mdc_motion_t *r = NULL;
    T_CHECK(mdc_bvh_to_motion(b, map, 50, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        int want = (int) floor((m->n_frames - 1) * 50.0 / rate + 1e-9) + 1;
        T_CHECK(r->n_frames == want && r->rate == 50, "50 Hz frames %d, expected %d", r->n_frames,
                want);
        int step_in = rate == 120 ? 12 : 3, step_out = rate == 120 ? 5 : 5;
        double e = 0;
        for (int k = 0; k * step_out < r->n_frames && k * step_in < m->n_frames; k++)
            for (int j = 0; j < 17; j++)
                for (int c = 0; c < 3; c++)
                    e = fmax(e, fabs(mdc_motion_at(r, k * step_out, j)[c] -
                                     mdc_motion_at(m, k * step_in, j)[c]));
        printf("        50 Hz: %d frames; on the common grid max difference %.3g m\n", r->n_frames,
               e);
        T_CHECK(e < 1e-5, "grid difference %g", e);
    }
    mdc_motion_free(r);
    mdc_motion_free(m);
out:
    mdc_bvh_free(b);
}

static void test_real_cmu(void) {
    if (!t_file_exists(cmu_walk())) {
        T_SKIP_CASE("%s absent", cmu_walk());
        return;
    }
    check_real(cmu_walk(), "cmu-daz", 312, 120);
}

static void test_real_bandai(void) {
    if (!t_file_exists(bandai_walk())) {
        T_SKIP_CASE("%s absent", bandai_walk());
        return;
    }
    check_real(bandai_walk(), "bandai", 195, 30);
}

static double worst_diff(const mdc_motion_t *a, const mdc_motion_t *b, int *joint) {
    double w = 0;
    for (int f = 0; f < a->n_frames && f < b->n_frames; f++)
        for (int j = 0; j < a->n_joints; j++) {
            const float *p = mdc_motion_at(a, f, j), *q = mdc_motion_at(b, f, j);
            double d[3] = {p[0], p[1], p[2]}, e[3] = {q[0], q[1], q[2]};
            double x = dist3(d, e);
            if (x > w) w = x, *joint = j;
        }
    return w;
}

/* Write -> parse -> FK -> compare. Real clips' mapped spine/neck bones change length a little
 * (they are means and offsets across rotating joints), which rotations cannot reproduce: that
 * first-generation error is printed and bounded. The re-read clip has constant bone lengths,
 * and writing it again must reproduce it to < 1 mm (in practice micrometres). */
static void roundtrip(const char *path, double bound_links, double bound_plain) {
    mdc_error_t err = {{0}};
    mdc_motion_t *m = NULL;
    T_CHECK(mdc_motion_read(path, &m, &err) == MDC_OK, "%s", err.msg);
    if (!m) return;
    const char *tmp = t_path(t_build_dir(), "test_bvh_roundtrip.bvh");
    for (int links = 1; links >= 0; links--) {
        mdc_bvh_write_params_t wp = mdc_bvh_write_default_params();
        wp.links = links;
        mdc_motion_t *r1 = NULL, *r2 = NULL;
        T_CHECK(mdc_bvh_write_motion(m, tmp, &wp, &err) == MDC_OK, "%s", err.msg);
        T_CHECK(mdc_motion_read(tmp, &r1, &err) == MDC_OK, "%s", err.msg);
        if (!r1) continue;
        mdc_bvh_t *b = NULL;
        T_CHECK(mdc_bvh_load(tmp, &b, &err) == MDC_OK, "%s", err.msg);
        if (b) {
            /* Continuity: no rotation channel jumps between consecutive frames (Euler
             * unwrapping, twist inherited from the parent). */
            double jump = 0;
            int jc = 0;
            for (int f = 1; f < b->n_frames; f++)
                for (int c = 3; c < b->n_channels; c++) {
                    double d = fabs(b->values[(size_t) f * b->n_channels + c] -
                                    b->values[(size_t) (f - 1) * b->n_channels + c]);
                    if (d > jump) jump = d, jc = c;
                }
            printf("        links=%d: largest frame-to-frame rotation step %.2f deg (channel %d)\n",
                   links, jump, jc);
            T_CHECK(jump < 30, "rotation channel jumps by %g degrees", jump);
            T_CHECK(mdc_bvh_count_joints(b) == (links ? 23 : 17), "joints %d",
                    mdc_bvh_count_joints(b));
            T_CHECK(b->joints[0].n_channels == 6 &&
                        b->n_channels == 6 + 3 * (mdc_bvh_count_joints(b) - 1),
                    "channels %d", b->n_channels);
            for (int h = 0; h < 17; h++)
                T_CHECK(mdc_bvh_find(b, mdc_h36m_names[h]) >= 0, "no %s", mdc_h36m_names[h]);
            mdc_bvh_free(b);
        }
        int j1 = 0, j2 = 0;
        double e1 = worst_diff(m, r1, &j1);
        T_CHECK(mdc_bvh_write_motion(r1, tmp, &wp, &err) == MDC_OK, "%s", err.msg);
        T_CHECK(mdc_motion_read(tmp, &r2, &err) == MDC_OK, "%s", err.msg);
        double e2 = r2 ? worst_diff(r1, r2, &j2) : 1e9;
        printf("        %s links=%d: %d frames, raw clip worst %.3g mm (%s); constant-length clip "
               "worst %.3g mm\n",
               strrchr(path, '/') + 1, links, m->n_frames, e1 * 1e3, mdc_h36m_names[j1], e2 * 1e3);
        T_CHECK(r1->n_frames == m->n_frames && r1->rate == m->rate, "frames %d rate %g",
                r1->n_frames, r1->rate);
        T_CHECK(e1 < (links ? bound_links : bound_plain), "raw round trip %g m", e1);
        T_CHECK(e2 < 1e-3, "constant-length round trip %g m", e2);
        mdc_motion_free(r1);
        mdc_motion_free(r2);
    }
    remove(tmp);
    mdc_motion_free(m);
}

static void test_writer_roundtrip_real(void) {
    if (!t_file_exists(cmu_long()) || !t_file_exists(bandai_walk())) {
        T_SKIP_CASE("%s or %s absent", cmu_long(), bandai_walk());
        return;
    }
    roundtrip(cmu_long(), 0.010, 0.10);
    roundtrip(bandai_walk(), 0.005, 0.02);
}

/* A synthetic clip with exactly constant bone lengths and a non-rigid pelvis/thorax (the
 * children of the branching joints move independently): links reproduce it. */
static void test_writer_roundtrip_synthetic(void) {
    const int N = 120;
    mdc_motion_t *m = mdc_motion_new(N, 17, 50);
    const double len[17] = {0,   .1,  .4,  .4,  .1,  .4,  .4,  .25, .25,
                            .15, .12, .15, .28, .25, .15, .28, .25};
    static const double dirs[17][3] = {{0, 0, 0},  {-1, 0, 0}, {0, -1, 0}, {0, -1, 0}, {1, 0, 0},
                                       {0, -1, 0}, {0, -1, 0}, {0, 1, 0},  {0, 1, 0},  {0, 1, .3},
                                       {0, 1, 0},  {1, 0, 0},  {1, 0, 0},  {1, 0, 0},  {-1, 0, 0},
                                       {-1, 0, 0}, {-1, 0, 0}};
    for (int f = 0; f < N; f++) {
        double t = f / 50.0;
        float *p = mdc_motion_at(m, f, 0);
        p[0] = (float) (0.3 * t), p[1] = (float) (0.95 + 0.02 * sin(6 * t)),
        p[2] = (float) (1.1 * t);
        for (int j = 1; j < 17; j++) {
            int q = mdc_h36m_parents[j];
            /* Each bone swings on its own smooth path around its rest direction. */
            double a = 0.6 * sin(1.3 * t + j), b = 0.5 * cos(0.7 * t + 2 * j);
            double d[3] = {dirs[j][0] + a, dirs[j][1] + 0.5 * b, dirs[j][2] + 0.4 * a * b};
            double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            for (int c = 0; c < 3; c++)
                mdc_motion_at(m, f, j)[c] = (float) (mdc_motion_at(m, f, q)[c] + len[j] * d[c] / n);
        }
    }
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_from_motion(m, NULL, &b, &err) == MDC_OK, "%s", err.msg);
    char *text = NULL;
    size_t tl = 0;
    T_CHECK(b && mdc_bvh_format(b, 9, &text, &tl, &err) == MDC_OK, "%s", err.msg);
    mdc_bvh_t *back = NULL;
    T_CHECK(text && mdc_bvh_parse(text, tl, &back, &err) == MDC_OK, "%s", err.msg);
    mdc_motion_t *r = NULL;
    const mdc_skelmap_t *map = NULL;
    T_CHECK(back && mdc_skelmap_detect(back, &map, &err) == MDC_OK && !strcmp(map->name, "mdc17"),
            "%s", err.msg);
    if (map) T_CHECK(mdc_bvh_to_motion(back, map, 0, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        int j = 0;
        double e = worst_diff(m, r, &j);
        printf("        synthetic constant-length clip: worst round-trip error %.3g mm (%s), %zu "
               "bytes\n",
               e * 1e3, mdc_h36m_names[j], tl);
        T_CHECK(e < 1e-3, "round trip %g m", e);
    }
    /* Wrong joint count and non-finite input are refused. */
    mdc_motion_t *bad = mdc_motion_new(3, 5, 50);
    mdc_bvh_t *nb = NULL;
    T_CHECK(mdc_bvh_from_motion(bad, NULL, &nb, &err) == MDC_ESHAPE && !nb, "%s", err.msg);
    m->pos[5] = NAN;
    T_CHECK(mdc_bvh_from_motion(m, NULL, &nb, &err) == MDC_ENUMERIC, "%s", err.msg);
    mdc_motion_free(bad);
    mdc_motion_free(r);
    mdc_bvh_free(back);
    free(text);
    mdc_bvh_free(b);
    mdc_motion_free(m);
}

/* Through gimbal lock and back: a knee flexing 0 -> 170 degrees and an arm swinging from
 * hanging down to straight up, 1.7 degrees per frame. The writer must switch those joints'
 * rotation order (ZXY locks at 90 degrees of flexion), stay continuous and reproduce the
 * positions. */
static void test_writer_large_swings(void) {
    const int N = 101;
    mdc_motion_t *m = mdc_motion_new(N, 17, 50);
    static const double rest[17][3] = {
        {0, 0.95, 0},     {-0.1, 0.95, 0}, {-0.1, 0.55, 0}, {-0.1, 0.15, 0}, {0.1, 0.95, 0},
        {0.1, 0.55, 0},   {0.1, 0.15, 0},  {0, 1.2, 0},     {0, 1.45, 0},    {0, 1.6, 0.05},
        {0, 1.72, 0},     {0.18, 1.42, 0}, {0.46, 1.42, 0}, {0.71, 1.42, 0}, {-0.18, 1.42, 0},
        {-0.46, 1.42, 0}, {-0.71, 1.42, 0}};
    for (int f = 0; f < N; f++) {
        double th = 170.0 * f / (N - 1) * PI / 180;
        for (int j = 0; j < 17; j++)
            for (int c = 0; c < 3; c++) mdc_motion_at(m, f, j)[c] = (float) rest[j][c];
        /* Right knee: the shin swings backwards about the knee's X axis. */
        float *k = mdc_motion_at(m, f, MDC_J_R_KNEE), *a = mdc_motion_at(m, f, MDC_J_R_ANKLE);
        a[0] = k[0], a[1] = (float) (k[1] - 0.4 * cos(th)), a[2] = (float) (k[2] - 0.4 * sin(th));
        /* Left arm: from hanging down (-90) up over the head (+80) in the frontal plane. */
        double phi = (-90 + 170.0 * f / (N - 1)) * PI / 180;
        float *sh = mdc_motion_at(m, f, MDC_J_L_SHOULDER);
        for (int seg = 1; seg <= 2; seg++) {
            float *p = mdc_motion_at(m, f, MDC_J_L_SHOULDER + seg);
            double L = seg == 1 ? 0.28 : 0.53;
            p[0] = (float) (sh[0] + L * cos(phi)), p[1] = (float) (sh[1] + L * sin(phi)),
            p[2] = sh[2];
        }
    }
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_from_motion(m, NULL, &b, &err) == MDC_OK, "%s", err.msg);
    char *text = NULL;
    size_t tl = 0;
    mdc_bvh_t *back = NULL;
    mdc_motion_t *r = NULL;
    if (b && mdc_bvh_format(b, 9, &text, &tl, &err) == MDC_OK &&
        mdc_bvh_parse(text, tl, &back, &err) == MDC_OK)
        mdc_bvh_to_motion(back, mdc_skelmap_builtin("mdc17"), 0, &r, &err);
    T_CHECK(r != NULL, "%s", err.msg);
    if (r) {
        int j = 0;
        double e = worst_diff(m, r, &j), jump = 0;
        for (int f = 1; f < N; f++)
            for (int c = 3; c < b->n_channels; c++)
                jump = fmax(jump, fabs(b->values[(size_t) f * b->n_channels + c] -
                                       b->values[(size_t) (f - 1) * b->n_channels + c]));
        const mdc_bvh_joint_t *knee = &b->joints[mdc_bvh_find(b, "r_knee")];
        printf(
            "        knee 0-170 deg, arm -90..80 deg: worst error %.3g mm, largest step %.2f deg, "
            "knee order %c%c%c\n",
            e * 1e3, jump, "XYZ"[knee->channel[0] - MDC_BVH_XROT],
            "XYZ"[knee->channel[1] - MDC_BVH_XROT], "XYZ"[knee->channel[2] - MDC_BVH_XROT]);
        T_CHECK(e < 1e-3, "round trip %g m", e);
        T_CHECK(jump < 5, "step %g degrees", jump);
        T_CHECK(knee->channel[1] != MDC_BVH_XROT, "knee flexion axis X left in the middle");
    }
    mdc_motion_free(r);
    mdc_bvh_free(back);
    free(text);
    mdc_bvh_free(b);
    mdc_motion_free(m);
}

/* The parser's number reader agrees bit for bit with strtod on numbers written every common
 * way (%g, %.17g, %e, long fractions, big and tiny exponents, signs, leading zeros). */
static void test_numbers_match_strtod(void) {
    const int C = 6, F = 500;
    char *text = malloc(512 * 1024), *p;
    char(*strs)[40] = malloc((size_t) F * C * sizeof *strs);
    p = text + sprintf(text,
                       "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition "
                       "Zposition Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: %d\n"
                       "Frame Time: 0.00833333\n",
                       F);
    srand(99);
    const char *fmts[] = {"%g", "%.17g", "%.6e", "%.3f", "%.12f", "%+.9g", "%.25f", "%E"};
    for (int k = 0; k < F * C; k++) {
        double mag = pow(10, (rand() % 60) - 30), v = (rand() / (double) RAND_MAX - 0.5) * mag;
        if (k % 17 == 0) v = rand() % 1000;
        const char *fmt = fmts[rand() % 8];
        if (k % 23 == 0)
            snprintf(strs[k], sizeof strs[k], "00%d.%05d", rand() % 100, rand() % 99999);
        else
            snprintf(strs[k], sizeof strs[k], fmt, v);
        p += sprintf(p, "%s%c", strs[k], (k + 1) % C ? ' ' : '\n');
    }
    mdc_bvh_t *b = parse_ok(text);
    size_t diff = 0;
    for (int k = 0; b && k < F * C; k++) {
        double want = strtod(strs[k], NULL);
        if (memcmp(&want, &b->values[k], sizeof want) != 0) {
            if (diff++ < 5)
                printf("        '%s': parsed %.17g, strtod %.17g\n", strs[k], b->values[k], want);
        }
    }
    printf("        %d numbers in 8 formats: %zu differ from strtod\n", F * C, diff);
    T_CHECK(diff == 0, "%zu numbers differ", diff);
    mdc_bvh_free(b);
    free(strs);
    free(text);
}

int main(void) {
    T_RUN(test_fk_90_each_axis_each_order);
    T_RUN(test_fk_composition_order);
    T_RUN(test_fk_random_against_matrices);
    T_RUN(test_multiline_crlf_endsites);
    T_RUN(test_error_paths);
    T_RUN(test_numbers_match_strtod);
    T_RUN(test_truncations_and_mutations);
    T_RUN(test_resample_channels);
    T_RUN(test_real_cmu);
    T_RUN(test_real_bandai);
    T_RUN(test_writer_roundtrip_real);
    T_RUN(test_writer_roundtrip_synthetic);
    T_RUN(test_writer_large_swings);
    return T_DONE();
}
