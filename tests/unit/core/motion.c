/*
 * tests/unit/core/motion.c - the motion container (core/motion.c) and its JSON/CSV codecs
 * (core/motion_io.c): slicing, resampling against analytic signals, anti-aliasing, exact
 * round trips, and strict-parse errors with line/field positions.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion.h"
#include "skeleton.h"
#include "testutil.h"

#define PI 3.14159265358979323846

static void test_container(void) {
    T_CHECK(mdc_motion_new(0, 17, 50) == NULL, "0 frames");
    T_CHECK(mdc_motion_new(10, 0, 50) == NULL, "0 joints");
    T_CHECK(mdc_motion_new(10, 17, 0) == NULL, "rate 0");
    T_CHECK(mdc_motion_new(10, 17, NAN) == NULL, "rate NaN");
    T_CHECK(mdc_motion_new(2000000000, 17, 50) == NULL, "absurd size");
    mdc_motion_t *m = mdc_motion_new(10, 2, 25);
    for (int k = 0; k < 60; k++) m->pos[k] = (float) k;
    mdc_motion_t *s = mdc_motion_slice(m, 3, 4), *c = mdc_motion_copy(m);
    T_CHECK(s && s->n_frames == 4 && s->pos[0] == 18 && s->rate == 25, "slice");
    T_CHECK(mdc_motion_slice(m, 7, 4) == NULL && mdc_motion_slice(m, -1, 2) == NULL, "slice range");
    T_CHECK(c && !memcmp(c->pos, m->pos, 60 * sizeof(float)), "copy");
    mdc_motion_t *cat = mdc_motion_concat(m, s);
    T_CHECK(cat && cat->n_frames == 14 && cat->pos[60] == 18, "concat");
    mdc_motion_t *other = mdc_motion_new(3, 3, 25);
    T_CHECK(mdc_motion_concat(m, other) == NULL, "concat joint mismatch");
    mdc_error_t err = {{0}};
    T_CHECK(mdc_motion_check_finite(m, &err) == MDC_OK, "finite");
    m->pos[3 * 2 * 5 + 3 + 1] = INFINITY; /* frame 5, joint 1, y */
    T_CHECK(mdc_motion_check_finite(m, &err) == MDC_ENUMERIC &&
                strstr(err.msg, "frame 5 joint 1 axis y"),
            "%s", err.msg);
    mdc_motion_free(cat), mdc_motion_free(other), mdc_motion_free(s), mdc_motion_free(c),
        mdc_motion_free(m);
    mdc_motion_free(NULL);
}

/* A motion whose joint j follows x = sin(2 pi f t + j), y = cos(...), z = 0.3 t. */
static mdc_motion_t *sinusoid(int n, double rate, double f, double hf_amp, double hf) {
    mdc_motion_t *m = mdc_motion_new(n, 3, rate);
    for (int k = 0; k < n; k++) {
        double t = k / rate;
        for (int j = 0; j < 3; j++) {
            float *p = mdc_motion_at(m, k, j);
            p[0] = (float) (sin(2 * PI * f * t + j) + hf_amp * sin(2 * PI * hf * t));
            p[1] = (float) cos(2 * PI * f * t + j);
            p[2] = (float) (0.3 * t);
        }
    }
    return m;
}

static double err_vs_sinusoid(const mdc_motion_t *r, double f, int skip_edges) {
    double worst = 0;
    for (int k = skip_edges; k < r->n_frames - skip_edges; k++) {
        double t = k / r->rate;
        for (int j = 0; j < 3; j++) {
            const float *p = mdc_motion_at(r, k, j);
            worst = fmax(worst, fabs(p[0] - sin(2 * PI * f * t + j)));
            worst = fmax(worst, fabs(p[1] - cos(2 * PI * f * t + j)));
            worst = fmax(worst, fabs(p[2] - 0.3 * t));
        }
    }
    return worst;
}

static void test_resample_sinusoid(void) {
    mdc_error_t err = {{0}};
    /* Upsampling 30 -> 50 Hz, 1 Hz motion: spline accuracy. */
    mdc_motion_t *m = sinusoid(91, 30, 1.0, 0, 0), *r = NULL;
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        T_CHECK(r->n_frames == 151 && r->rate == 50, "frames %d", r->n_frames);
        double e = err_vs_sinusoid(r, 1.0, 0);
        printf("        30 -> 50 Hz, 1 Hz sinusoid: worst error %.3g (amplitude 1)\n", e);
        T_CHECK(e < 1e-3, "error %g", e);
    }
    mdc_motion_free(r), mdc_motion_free(m);
    /* Downsampling 120 -> 50 Hz, 2 Hz motion plus a 40 Hz component the output cannot hold:
     * the anti-alias filter must remove it (it would alias to 10 Hz) and keep the 2 Hz part. */
    m = sinusoid(481, 120, 2.0, 0.2, 40.0), r = NULL;
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        T_CHECK(r->n_frames == 201, "frames %d", r->n_frames);
        double e_in = err_vs_sinusoid(r, 2.0, 10), e_all = err_vs_sinusoid(r, 2.0, 0);
        printf(
            "        120 -> 50 Hz, 2 Hz + 0.2 x 40 Hz: worst error %.3g inside, %.3g with edges\n",
            e_in, e_all);
        T_CHECK(e_in < 0.01, "alias residual %g", e_in);
        T_CHECK(e_all < 0.05, "edge error %g", e_all);
    }
    mdc_motion_free(r), mdc_motion_free(m);
    /* Passband: a 12 Hz motion (fast, but below the new Nyquist of 25 Hz) survives. */
    m = sinusoid(481, 120, 12.0, 0, 0), r = NULL;
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        double e = err_vs_sinusoid(r, 12.0, 10);
        printf("        120 -> 50 Hz, 12 Hz sinusoid: worst error %.3g inside\n", e);
        T_CHECK(e < 0.01, "passband error %g", e);
    }
    mdc_motion_free(r), mdc_motion_free(m);
    /* Without the 40 Hz part, plain decimation accuracy. */
    m = sinusoid(481, 120, 2.0, 0, 0), r = NULL;
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK, "%s", err.msg);
    if (r) {
        double e = err_vs_sinusoid(r, 2.0, 0);
        printf("        120 -> 50 Hz, 2 Hz sinusoid: worst error %.3g\n", e);
        T_CHECK(e < 5e-3, "error %g", e);
    }
    mdc_motion_free(r), mdc_motion_free(m);
    /* Same rate: a copy; 1 frame stays 1 frame; bad rates refused. */
    m = sinusoid(5, 50, 1, 0, 0);
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK &&
                !memcmp(r->pos, m->pos, 45 * sizeof(float)),
            "same rate");
    mdc_motion_free(r);
    T_CHECK(mdc_motion_resample(m, 0, &r, &err) == MDC_EINVAL && r == NULL, "rate 0");
    T_CHECK(mdc_motion_resample(m, -5, &r, &err) == MDC_EINVAL, "rate < 0");
    mdc_motion_free(m);
    m = sinusoid(1, 120, 1, 0, 0);
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK && r->n_frames == 1, "1 frame");
    mdc_motion_free(r), mdc_motion_free(m);
    /* A standing joint stays exactly still (duplicate points must not blow up). */
    m = mdc_motion_new(60, 1, 120);
    for (int k = 0; k < 60; k++) m->pos[3 * k] = 1.5f, m->pos[3 * k + 1] = 0.25f;
    T_CHECK(mdc_motion_resample(m, 50, &r, &err) == MDC_OK, "%s", err.msg);
    double d = 0;
    for (int k = 0; r && k < r->n_frames; k++)
        d = fmax(d, fabs(r->pos[3 * k] - 1.5) + fabs(r->pos[3 * k + 1] - 0.25));
    T_CHECK(d < 1e-6, "still joint moved by %g", d);
    mdc_motion_free(r), mdc_motion_free(m);
}

static mdc_motion_t *random_motion(int n, int J, double rate, unsigned seed) {
    mdc_motion_t *m = mdc_motion_new(n, J, rate);
    srand(seed);
    for (size_t k = 0; k < (size_t) n * J * 3; k++) {
        double v = (rand() / (double) RAND_MAX - 0.5) * 4;
        if (k % 7 == 0) v *= 1e-6;
        if (k % 11 == 0) v = 0;
        m->pos[k] = (float) v;
    }
    return m;
}

/* Write -> read is bit-exact for positions and exact for the rate, in both formats. */
static void test_roundtrip_exact(void) {
    const double rates[] = {50, 120, 29.97, 30};
    const int joints[] = {17, 17, 4, 1};
    const char *paths[2] = {t_path(t_build_dir(), "test_motion_rt.json"),
                            t_path(t_build_dir(), "test_motion_rt.csv")};
    for (int i = 0; i < 4; i++)
        for (int fmt = 0; fmt < 2; fmt++) {
            mdc_motion_t *m = random_motion(37, joints[i], rates[i], 100 + i), *r = NULL;
            mdc_error_t err = {{0}};
            T_CHECK(mdc_motion_write(m, paths[fmt], &err) == MDC_OK, "%s", err.msg);
            T_CHECK(mdc_motion_read(paths[fmt], &r, &err) == MDC_OK, "%s %s", paths[fmt], err.msg);
            if (!r) goto next;
            T_CHECK(r->n_frames == 37 && r->n_joints == joints[i], "shape %d x %d", r->n_frames,
                    r->n_joints);
            T_CHECK(fabs(r->rate - rates[i]) < 1e-9 * rates[i], "%s rate %.17g vs %.17g",
                    fmt ? "csv" : "json", r->rate, rates[i]);
            size_t diff = 0;
            for (size_t k = 0; k < (size_t) 37 * joints[i] * 3; k++) diff += r->pos[k] != m->pos[k];
            T_CHECK(diff == 0, "%s: %zu values differ", fmt ? "csv" : "json", diff);
        next:
            mdc_motion_free(r), mdc_motion_free(m);
        }
    printf("        JSON and CSV round trips bit-exact for 4 rates x joint counts\n");
    remove(paths[0]), remove(paths[1]);
    mdc_error_t err = {{0}};
    mdc_motion_t *m = random_motion(3, 17, 50, 1);
    T_CHECK(mdc_motion_write(m, "/tmp/x.npz", &err) == MDC_EUNSUPPORTED && strstr(err.msg, ".npz"),
            "%s", err.msg);
    m->pos[4] = NAN;
    T_CHECK(mdc_motion_write(m, paths[0], &err) == MDC_ENUMERIC, "NaN written: %s", err.msg);
    mdc_motion_free(m);
}

static void test_json_errors(void) {
    struct {
        const char *text;
        int status;
        const char *must;
    } cases[] = {
        {"", MDC_EPARSE, "json line 1 col 1: expected '{'"},
        {"{\"rate\": 50}", MDC_EPARSE, "missing key \"frames\""},
        {"{\"frames\": [[[1,2,3]]]}", MDC_EPARSE, "missing key \"rate\""},
        {"{\"rate\": 50,\n \"frames\": [[[1,2,3]],\n [[1,2]]]}", MDC_EPARSE,
         "json line 3 col 7: expected ',' between x, y and z"},
        {"{\"rate\": 50,\n \"frames\": [[[1,2,3],[4,5,6]],\n [[1,2,3]]]}", MDC_ESHAPE,
         "json line 3 col 11: frame 1 has 1 joints, frame 0 has 2"},
        {"{\"rate\": 50, \"frames\": [[[1,NaN,3]]]}", MDC_ENUMERIC,
         "frame 0 joint 0 y: NaN/Infinity are refused"},
        {"{\"rate\": 50, \"frames\": [[[1,1e999,3]]]}", MDC_ENUMERIC, "number out of range"},
        {"{\"rate\": 50, \"frames\": [[[1,2,3]]]} x", MDC_EPARSE, "expected end of input"},
        {"{\"rate\": 50, \"rate\": 60, \"frames\": [[[1,2,3]]]}", MDC_EPARSE,
         "duplicate key \"rate\""},
        {"{\"rate\": -1, \"frames\": [[[1,2,3]]]}", MDC_ERANGE, "\"rate\" -1 Hz is outside"},
        {"{\"rate\": 50, \"frames\": []}", MDC_EPARSE, "\"frames\" is empty"},
        {"{\"rate\": 50, \"joints\": [\"a\", \"b\"], \"frames\": [[[1,2,3]]]}", MDC_ESHAPE,
         "\"joints\" names 2 joints but frames have 1"},
        {"{\"rate\": 50, \"frames\": [[[1,2,3]]], \"note\": {\"x\": [1, true, null, \"s\"]}}",
         MDC_OK, ""},
        {"{\"rate\": 50, \"frames\": [[[01,2,3]]]}", MDC_EPARSE, "expected ',' between x, y and z"},
        /* a NUL would cut the name short: "a\u0000b" and "a\u0000c" both read as "a" */
        {"{\"rate\": 50, \"joints\": [\"a\\u0000b\"], \"frames\": [[[1,2,3]]]}", MDC_EPARSE,
         "U+0000"},
        {"{\"rate\": 50, \"ra\\u0000te\": 1, \"frames\": [[[1,2,3]]]}", MDC_EPARSE, "U+0000"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        mdc_motion_t *m = NULL;
        mdc_error_t err = {{0}};
        int rc = mdc_motion_parse_json(cases[i].text, strlen(cases[i].text), &m, &err);
        T_CHECK(rc == cases[i].status, "case %zu: rc %d (%s)", i, rc, err.msg);
        T_CHECK(strstr(err.msg, cases[i].must) != NULL, "case %zu: '%s' lacks '%s'", i, err.msg,
                cases[i].must);
        T_CHECK((rc == MDC_OK) == (m != NULL), "case %zu: output on failure", i);
        mdc_motion_free(m);
    }
    /* A 17-joint file must use the fixed names in order. */
    char buf[4096];
    char *p = buf + sprintf(buf, "{\"rate\": 50, \"joints\": [");
    for (int j = 0; j < 17; j++)
        p += sprintf(p, "%s\"%s\"", j ? "," : "", mdc_h36m_names[j == 1 ? 4 : j == 4 ? 1 : j]);
    p += sprintf(p, "], \"frames\": [[");
    for (int j = 0; j < 17; j++) p += sprintf(p, "%s[0,0,0]", j ? "," : "");
    sprintf(p, "]]}");
    mdc_motion_t *m = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_motion_parse_json(buf, strlen(buf), &m, &err) == MDC_EFORMAT &&
                strstr(err.msg, "joints[1] is 'l_hip', expected 'r_hip'"),
            "%s", err.msg);
}

static void test_csv_errors(void) {
    struct {
        const char *text;
        int status;
        const char *must;
    } cases[] = {
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,2,3\n", MDC_OK, ""},
        {"frame,t,a_x,a_y,a_z\n", MDC_EPARSE, "csv line 1 field 2: expected 'time', got 't'"},
        {"frame,time,a_x,a_y,b_z\n0,0,1,2,3\n", MDC_EPARSE,
         "csv line 1 field 5: expected 'a_z', got 'b_z'"},
        {"frame,time,a_x,a_y\n0,0,1,2\n", MDC_EPARSE,
         "csv line 1: expected frame,time and x,y,z columns"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,nan,3\n", MDC_ENUMERIC,
         "csv line 3 field 4 (a_y): non-finite"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,x,3\n", MDC_EPARSE,
         "csv line 3 field 4 (a_y): expected a number, got 'x'"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,2\n", MDC_ESHAPE,
         "csv line 3: 4 fields, the header has 5"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,2,3,4\n", MDC_ESHAPE,
         "csv line 3: more than the header's 5 fields"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n2,0.02,1,2,3\n", MDC_EPARSE,
         "csv line 3 field 1 (frame): expected 1, got 2"},
        {"frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.02,1,2,3\n2,0.05,1,2,3\n", MDC_EPARSE,
         "is not on the"},
        {"frame,time,a_x,a_y,a_z\n", MDC_EPARSE, "csv: no data rows"},
        {"frame,time,a_x,a_y,a_z\r\n0,0,1,2,3\r\n1,0.0333333333,1,2,3\r\n\r\n", MDC_OK, ""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        mdc_motion_t *m = NULL;
        mdc_error_t err = {{0}};
        int rc = mdc_motion_parse_csv(cases[i].text, strlen(cases[i].text), &m, &err);
        T_CHECK(rc == cases[i].status, "case %zu: rc %d (%s)", i, rc, err.msg);
        T_CHECK(strstr(err.msg, cases[i].must) != NULL, "case %zu: '%s' lacks '%s'", i, err.msg,
                cases[i].must);
        if (rc == MDC_OK)
            T_CHECK(m && m->n_frames == 2 && fabs(m->rate - (i ? 30 : 50)) < 1e-9,
                    "case %zu: rate %g", i, m ? m->rate : 0);
        mdc_motion_free(m);
    }
}

/* .bvh through mdc_motion_read: auto-detected table, native rate, 17 joints (skipped when the
 * clip is absent), and the message for a file that is not there. */
static void test_read_bvh(void) {
    const char *path = t_path(t_shared_dir(), "data/cmu/train/09/09_01.bvh");
    mdc_motion_t *m = NULL;
    mdc_error_t err = {{0}};
    if (!t_file_exists(path)) {
        T_SKIP_CASE("%s absent", path);
        return;
    }
    T_CHECK(mdc_motion_read(path, &m, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(m && m->n_joints == 17 && m->n_frames == 144 && m->rate == 120, "shape %d %d %g",
            m ? m->n_frames : 0, m ? m->n_joints : 0, m ? m->rate : 0);
    mdc_motion_free(m);
}

static void test_read_missing(void) {
    mdc_motion_t *m = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_motion_read("/nonexistent.bvh", &m, &err) == MDC_EIO &&
                strstr(err.msg, "/nonexistent.bvh"),
            "%s", err.msg);
}

int main(void) {
    T_RUN(test_container);
    T_RUN(test_resample_sinusoid);
    T_RUN(test_roundtrip_exact);
    T_RUN(test_json_errors);
    T_RUN(test_csv_errors);
    T_RUN(test_read_bvh);
    T_RUN(test_read_missing);
    return T_DONE();
}
