/*
 * Tests proto/parse_client.c: every client message parses with its documented defaults, and
 * every error code a parse can produce is reached with its code, path, id and message
 * checked. Messages are hand-written (msgs.h), not produced by the encoders.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "testutil.h"
#include "unit/proto/msgs.h"

static int parse(const char *s, mdc_proto_msg_t *m, mdc_proto_err_t *e) {
    return mdc_proto_parse_client(s, strlen(s), NULL, m, e);
}

static void test_hello(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse("{\"type\":\"hello\",\"client\":\"mdc-stream/0.1\",\"version\":1,\"minor\":3}",
                   &m, &e);
    T_CHECK(rc == 0, "rc %d: %s", rc, e.msg);
    T_CHECK(m.type == MDC_PROTO_T_HELLO, "type %d", m.type);
    T_CHECK(strcmp(m.hello.client, "mdc-stream/0.1") == 0, "client '%s'", m.hello.client);
    T_CHECK(m.hello.version == 1 && m.hello.minor == 3, "version %d.%d", m.hello.version,
            m.hello.minor);
    mdc_proto_msg_free(&m);
    rc = parse("{\"type\":\"hello\",\"version\":1}", &m, &e);
    T_CHECK(rc == 0 && m.hello.client[0] == '\0' && m.hello.minor == 0, "rc %d", rc);
    mdc_proto_msg_free(&m);
}

static void test_cancel_status(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse("{\"type\":\"cancel\",\"id\":\"job-7.a:b_c\"}", &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_CANCEL, "rc %d %s", rc, e.msg);
    T_CHECK(strcmp(m.id, "job-7.a:b_c") == 0, "id '%s'", m.id);
    mdc_proto_msg_free(&m);
    rc = parse("{\"type\":\"status\"}", &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_STATUS && m.id[0] == '\0', "rc %d %s", rc, e.msg);
    mdc_proto_msg_free(&m);
    rc = parse(" {\"type\":\"status\",\"id\":\"r9\", \"x_trace\":{\"a\":[1,2]}}\n", &m, &e);
    T_CHECK(rc == 0 && strcmp(m.id, "r9") == 0, "rc %d %s", rc, e.msg);
    mdc_proto_msg_free(&m);
    rc = parse("{\"type\":\"cancel\",\"id\":\"r1\",\"reason\":null}", &m, &e);
    T_CHECK(rc == MDC_PROTO_EBAD_FIELD, "unknown field even when null: rc %d", rc);
}

static void test_complete_defaults(void) {
    char *s = make_complete(25, 20, NULL);
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(s, &m, &e);
    T_CHECK(rc == 0, "rc %d: %s", rc, e.msg);
    const mdc_proto_request_t *r = &m.req;
    T_CHECK(m.type == MDC_PROTO_T_COMPLETE && strcmp(m.id, "r1") == 0, "type %d id %s", m.type,
            m.id);
    T_CHECK(r->n_clips == 2 && r->n_gaps == 1 && r->gaps[0] == 90, "clips %d gaps %d", r->n_clips,
            r->n_gaps);
    T_CHECK(r->clips[0].n_frames == 25 && r->clips[1].n_frames == 20, "frames %d %d",
            r->clips[0].n_frames, r->clips[1].n_frames);
    T_CHECK(r->clips[0].rate == 30 && r->clips[1].rate == 0, "rates %g %g", r->clips[0].rate,
            r->clips[1].rate);
    T_CHECK(r->clips[0].trim_first == 0 && r->clips[0].trim_count == 25, "trim %d %d",
            r->clips[0].trim_first, r->clips[0].trim_count);
    T_CHECK(r->samples == 1 && r->steps == 50 && r->eta == 0 && !r->has_seed, "defaults");
    T_CHECK(r->temperature == -1, "temperature absent: -1 (%g)", r->temperature);
    T_CHECK(r->sampler == MDC_PROTO_SAMPLER_DDIM && r->padding == MDC_PROTO_PAD_BOTH &&
                r->encoding == MDC_PROTO_ENC_JSON,
            "enum defaults %d %d %d", r->sampler, r->padding, r->encoding);
    T_CHECK(r->deadline_ms == 0 && r->chunk == 0 && r->n_imu == 0 && r->imu == NULL, "rest");
    /* every coordinate equals the text it came from */
    double worst = 0;
    for (int c = 0; c < 2; c++)
        for (int i = 0; i < r->clips[c].n_frames; i++)
            for (int j = 0; j < 17; j++)
                for (int k = 0; k < 3; k++) {
                    char t[32];
                    snprintf(t, sizeof t, "%.6f", frame_value(c * 100 + i, j, k));
                    float want = (float) strtod(t, NULL);
                    float got = r->clips[c].frames[(i * 17 + j) * 3 + k];
                    if (fabs(got - want) > worst) worst = fabs(got - want);
                }
    printf("  coordinates: worst |parsed - (float) text| = %g\n", worst);
    T_CHECK(worst == 0, "worst %g", worst);
    mdc_proto_msg_free(&m);
    mdc_proto_msg_free(&m); /* twice is fine */
    free(s);
}

static void test_complete_full(void) {
    char *s = make_complete(
        5, 6,
        ",\"samples\":4,\"steps\":50,\"eta\":0.5,\"temperature\":0.65,\"seed\":"
        "\"18446744073709551615\","
        "\"sampler\":\"ddpm\",\"padding\":\"linear\",\"context_a\":10,\"context_b\":12,"
        "\"deadline_ms\":2500.5,\"encoding\":\"binary\",\"chunk\":30,"
        "\"imu\":[{\"joint\":\"l_wrist\",\"preset\":\"bmi160\",\"rate\":100},"
        "{\"joint\":\"pelvis\",\"name\":\"hip-2\",\"mag\":true,\"seed\":42,"
        "\"offset\":[0,0,-0.1],\"rotation\":[0,0,0,2.0005e0],\"segment\":\"lower_back\","
        "\"free_accel\":true,\"temperature\":30,\"acc_range_g\":8,\"gyro_range_dps\":500}],"
        "\"x_client_note\":\"ignored\"");
    /* a unit quaternion within tolerance after the 2.0005 typo above? no: norm 2 -> error;
     * replace it with a near-unit one */
    char *q = strstr(s, "2.0005e0");
    memcpy(q, "1.0004e0", 8);
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(s, &m, &e);
    T_CHECK(rc == 0, "rc %d: %s", rc, e.msg);
    const mdc_proto_request_t *r = &m.req;
    T_CHECK(r->samples == 4 && r->steps == 50 && r->eta == 0.5, "samples %d steps %d eta %g",
            r->samples, r->steps, r->eta);
    T_CHECK(r->temperature == 0.65, "temperature %g", r->temperature);
    T_CHECK(r->has_seed && r->seed == UINT64_MAX, "seed %llu", (unsigned long long) r->seed);
    T_CHECK(r->sampler == MDC_PROTO_SAMPLER_DDPM && r->padding == MDC_PROTO_PAD_LINEAR &&
                r->encoding == MDC_PROTO_ENC_BINARY,
            "enums");
    T_CHECK(r->context_a == 10 && r->context_b == 12 && r->deadline_ms == 2500.5 && r->chunk == 30,
            "context/deadline/chunk");
    T_CHECK(r->n_imu == 2, "n_imu %d", r->n_imu);
    if (r->n_imu == 2) {
        const mdc_proto_imu_spec_t *a = &r->imu[0], *b = &r->imu[1];
        T_CHECK(a->joint == 13 && strcmp(a->name, "l_wrist") == 0 &&
                    strcmp(a->preset, "bmi160") == 0 && a->rate == 100 && !a->mag && !a->has_seed &&
                    a->segment == -1 && a->temperature == 25,
                "sensor 0: joint %d name %s preset %s rate %g", a->joint, a->name, a->preset,
                a->rate);
        T_CHECK(a->rotation[0] == 1 && a->rotation[1] == 0 && a->offset[2] == 0, "identity");
        T_CHECK(b->joint == 0 && strcmp(b->name, "hip-2") == 0 && strcmp(b->preset, "ideal") == 0 &&
                    b->rate == 0 && b->mag && b->has_seed && b->seed == 42,
                "sensor 1");
        T_CLOSE(b->offset[2], -0.1, 1e-7);
        T_CLOSE(b->rotation[3], 1.0, 1e-6); /* normalised from 1.0004 */
        T_CHECK(b->segment == 1 && b->free_accel && b->temperature == 30 && b->acc_range_g == 8 &&
                    b->gyro_range_dps == 500,
                "sensor 1 extras: segment %d", b->segment);
    }
    mdc_proto_msg_free(&m);
    free(s);
}

static void test_units_trim(void) {
    tstr_t t = {0};
    ts_add(&t, "{\"type\":\"complete\",\"id\":\"u\",\"gap\":3,\"clip_a\":");
    ts_clip(&t, 4, 0, ",\"units\":\"mm\",\"first\":1,\"count\":2");
    ts_add(&t, ",\"clip_b\":");
    ts_clip(&t, 4, 0, ",\"units\":\"cm\"");
    ts_add(&t, "}");
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(t.s, &m, &e);
    T_CHECK(rc == 0, "rc %d: %s", rc, e.msg);
    if (rc == 0) {
        /* frame 2, joint 3, axis 1: value in mm / 1000 and in cm / 100 */
        double v = frame_value(2, 3, 1);
        char tx[32];
        snprintf(tx, sizeof tx, "%.6f", v);
        T_CHECK(m.req.clips[0].frames[(2 * 17 + 3) * 3 + 1] == (float) (strtod(tx, 0) * 0.001),
                "mm");
        T_CHECK(m.req.clips[1].frames[(2 * 17 + 3) * 3 + 1] == (float) (strtod(tx, 0) * 0.01),
                "cm");
        T_CHECK(m.req.clips[0].trim_first == 1 && m.req.clips[0].trim_count == 2, "trim %d %d",
                m.req.clips[0].trim_first, m.req.clips[0].trim_count);
    }
    mdc_proto_msg_free(&m);
    free(t.s);
}

static void test_compose(void) {
    tstr_t t = {0};
    ts_add(&t, "{\"type\":\"compose\",\"id\":\"c1\",\"clips\":[");
    for (int i = 0; i < 4; i++) {
        if (i) ts_add(&t, ",");
        ts_clip(&t, 3 + i, i * 10, NULL);
    }
    ts_add(&t, "],\"gaps\":[10,20,30],\"seed\":5}");
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(t.s, &m, &e);
    T_CHECK(rc == 0, "rc %d: %s", rc, e.msg);
    T_CHECK(m.type == MDC_PROTO_T_COMPOSE && m.req.n_clips == 4 && m.req.n_gaps == 3,
            "type %d clips %d", m.type, m.req.n_clips);
    if (rc == 0) {
        T_CHECK(m.req.gaps[0] == 10 && m.req.gaps[2] == 30, "gaps");
        T_CHECK(m.req.clips[3].n_frames == 6, "clip 3 frames %d", m.req.clips[3].n_frames);
    }
    mdc_proto_msg_free(&m);
    /* one gap for every junction */
    char *p = strstr(t.s, "[10,20,30]");
    memcpy(p, "7         ", 10);
    rc = parse(t.s, &m, &e);
    T_CHECK(rc == 0 && m.req.gaps[0] == 7 && m.req.gaps[1] == 7 && m.req.gaps[2] == 7, "rc %d: %s",
            rc, e.msg);
    mdc_proto_msg_free(&m);
    free(t.s);
}

/* ------------------------------------------------------------------ errors */

typedef struct err_case {
    const char *text; /* message, or NULL: use `built` */
    int code;
    const char *path; /* expected err.path, or NULL: not checked */
    const char *has;  /* substring of err.msg */
    int has_id;       /* 1: the error must carry id "r1" */
} err_case_t;

static void check_case(const char *text, size_t len, const mdc_proto_limits_t *lim,
                       const err_case_t *c) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    memset(&m, 0x5a, sizeof m); /* the parser must zero it on failure */
    int rc = mdc_proto_parse_client(text, len, lim, &m, &e);
    T_CHECK(rc == c->code, "'%.60s': rc %d (%s), want %s: %s", text, rc, mdc_proto_code_name(rc),
            mdc_proto_code_name(c->code), e.msg);
    T_CHECK(e.code == rc, "err.code %d rc %d", e.code, rc);
    if (c->path) T_CHECK(strcmp(e.path, c->path) == 0, "path '%s', want '%s'", e.path, c->path);
    T_CHECK(strstr(e.msg, c->has) != NULL, "message '%s' lacks '%s'", e.msg, c->has);
    T_CHECK(e.has_id == c->has_id && (!c->has_id || strcmp(e.id, "r1") == 0),
            "has_id %d id '%s' (want %d)", e.has_id, e.id, c->has_id);
    static const mdc_proto_msg_t zero;
    T_CHECK(memcmp(&m, &zero, sizeof m) == 0, "output not zeroed after failure");
    printf("  %-20s %-34s %s\n", mdc_proto_code_name(rc), e.path, e.msg);
}

/* An escaped backslash before "u0000" is text, not a NUL: it parses. */
static void test_escaped_backslash_u0000(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse("{\"type\":\"hello\",\"version\":1,\"client\":\"x\\\\u0000\"}", &m, &e);
    T_CHECK(rc == 0 && strcmp(m.hello.client, "x\\u0000") == 0, "rc %d client '%s': %s", rc,
            m.hello.client, e.msg);
    mdc_proto_msg_free(&m);
}

static void test_errors(void) {
    static const err_case_t cases[] = {
        {"", MDC_PROTO_EBAD_JSON, "", "empty", 0},
        {"{\"type\":\"status\"", MDC_PROTO_EBAD_JSON, "status", "invalid JSON", 0},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"clip_a\":{\"frames\":[[[0,0,0]]x]}}",
         MDC_PROTO_EBAD_JSON, "complete.clip_a.frames[0]", "near 'x]}}'", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":tru}", MDC_PROTO_EBAD_JSON, "complete.gap",
         "near 'tru}'", 1},
        {"{\"type\":\"status\"} {}", MDC_PROTO_EBAD_JSON, "", "trailing", 0},
        {"[1,2,3]", MDC_PROTO_EBAD_JSON, "message", "expected a JSON object", 0},
        {"\"hello\"", MDC_PROTO_EBAD_JSON, "message", "got a string", 0},
        {"{\"type\":\"status\",\"id\":\"\xff\"}", MDC_PROTO_EBAD_JSON, "", "UTF-8", 0},
        /* U+0000 would cut the string short ("a\u0000b" read as "a"): refused, field named */
        {"{\"type\":\"cancel\",\"id\":\"a\\u0000b\"}", MDC_PROTO_EBAD_FIELD, "cancel.id", "U+0000",
         0},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"client_tag\\u0000\":1}", MDC_PROTO_EBAD_FIELD,
         NULL, "U+0000", 1},
        {"{\"id\":\"r1\"}", MDC_PROTO_EMISSING, "message", "no \"type\"", 1},
        {"{\"type\":7,\"id\":\"r1\"}", MDC_PROTO_EBAD_TYPE, "message.type", "got a number", 1},
        {"{\"type\":\"completee\",\"id\":\"r1\"}", MDC_PROTO_EUNKNOWN_TYPE, "message.type",
         "unknown message type 'completee'", 1},
        {"{\"type\":\"hello\",\"version\":2}", MDC_PROTO_EVERSION, "hello.version",
         "version 2 is not supported", 0},
        {"{\"type\":\"hello\"}", MDC_PROTO_EMISSING, "hello.version", "required", 0},
        {"{\"type\":\"hello\",\"version\":\"1\"}", MDC_PROTO_EBAD_TYPE, "hello.version",
         "expected a number, got a string", 0},
        {"{\"type\":\"hello\",\"version\":1,\"client\":\"tab\\there\"}", MDC_PROTO_EBAD_FIELD,
         "hello.client", "printable", 0},
        {"{\"type\":\"cancel\"}", MDC_PROTO_EMISSING, "cancel.id", "required", 0},
        {"{\"type\":\"cancel\",\"id\":\"has space\"}", MDC_PROTO_EBAD_FIELD, "cancel.id",
         "not valid", 0},
        {"{\"type\":\"cancel\",\"id\":\"r1\",\"id\":\"r2\"}", MDC_PROTO_EBAD_FIELD, "cancel",
         "duplicate field 'id'", 1},
        {"{\"type\":\"status\",\"id\":\"r1\",\"verbose\":true}", MDC_PROTO_EBAD_FIELD, "status",
         "unknown field 'verbose'", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\"}", MDC_PROTO_EMISSING, "complete.gap", "required",
         1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10}", MDC_PROTO_EMISSING, "complete.clip_a",
         "required", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":12.5}", MDC_PROTO_EBAD_TYPE, "complete.gap",
         "expected an integer, got 12.5", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":0}", MDC_PROTO_ERANGE, "complete.gap",
         "0 is out of range [1, 1000]", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":5000}", MDC_PROTO_ERANGE, "complete.gap",
         "5000 is out of range", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":1e999}", MDC_PROTO_ENOT_FINITE,
         "complete.gap", "too large for a double", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":NaN}", MDC_PROTO_ENOT_FINITE, "complete.gap",
         "got NaN", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":-Infinity}", MDC_PROTO_ENOT_FINITE,
         "complete.gap", "got -Infinity", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":[]}", MDC_PROTO_EBAD_TYPE,
         "complete.clip_a", "expected an object", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[]}}",
         MDC_PROTO_ERANGE, "complete.clip_a.frames", "at least 1 frame", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":{}}}",
         MDC_PROTO_EBAD_TYPE, "complete.clip_a.frames", "expected an array of frames", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[[[0,0,0]]]}}",
         MDC_PROTO_EBAD_FIELD, "complete.clip_a.frames[0]", "expected 17 joints", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[5]}}",
         MDC_PROTO_EBAD_TYPE, "complete.clip_a.frames[0]", "got a number", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[],\"fps\":3}}",
         MDC_PROTO_EBAD_FIELD, "complete.clip_a", "unknown field 'fps'", 1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[],"
         "\"units\":\"ft\"}}",
         MDC_PROTO_EBAD_FIELD, "complete.clip_a.units", "unknown value 'ft' (one of: m, cm, mm)",
         1},
        {"{\"type\":\"complete\",\"id\":\"r1\",\"gap\":10,\"clip_a\":{\"frames\":[],"
         "\"rate\":0.5}}",
         MDC_PROTO_ERANGE, "complete.clip_a.rate", "out of range [1, 1000]", 1},
        {"{\"type\":\"compose\",\"id\":\"r1\",\"clips\":[{}]}", MDC_PROTO_ERANGE, "compose.clips",
         "compose needs at least 2", 1},
        {"{\"type\":\"compose\",\"id\":\"r1\"}", MDC_PROTO_EMISSING, "compose.clips", "required",
         1},
        {"{\"type\":\"compose\",\"id\":\"r1\",\"gap\":3}", MDC_PROTO_EBAD_FIELD, "compose",
         "unknown field 'gap'", 1},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        check_case(cases[i].text, strlen(cases[i].text), NULL, &cases[i]);
}

/* Errors deep inside a valid-looking request: built from make_complete with one edit. */
static void test_errors_in_frames(void) {
    struct {
        const char *extra;
        int code;
        const char *path, *has;
    } tail[] = {
        {",\"samples\":0", MDC_PROTO_ERANGE, "complete.samples", "out of range [1, 16]"},
        {",\"samples\":17", MDC_PROTO_ERANGE, "complete.samples", "17 is out of range"},
        {",\"steps\":1001", MDC_PROTO_ERANGE, "complete.steps", "out of range [1, 1000]"},
        {",\"eta\":1.5", MDC_PROTO_ERANGE, "complete.eta", "out of range [0, 1]"},
        {",\"eta\":\"0\"", MDC_PROTO_EBAD_TYPE, "complete.eta", "got a string"},
        {",\"temperature\":2.5", MDC_PROTO_ERANGE, "complete.temperature", "out of range [0, 2]"},
        {",\"temperature\":-0.1", MDC_PROTO_ERANGE, "complete.temperature", "out of range [0, 2]"},
        {",\"sampler\":\"euler\"", MDC_PROTO_EBAD_FIELD, "complete.sampler",
         "unknown value 'euler' (one of: ddim, ddpm)"},
        {",\"padding\":\"mirror\"", MDC_PROTO_EBAD_FIELD, "complete.padding", "one of: zero"},
        {",\"encoding\":\"msgpack\"", MDC_PROTO_EBAD_FIELD, "complete.encoding", "json, binary"},
        {",\"seed\":-1", MDC_PROTO_ERANGE, "complete.seed", "out of range [0, 2^53-1]"},
        {",\"seed\":1e17", MDC_PROTO_ERANGE, "complete.seed", "send larger seeds as a string"},
        {",\"seed\":\"12x\"", MDC_PROTO_EBAD_FIELD, "complete.seed", "not a seed"},
        {",\"seed\":\"18446744073709551616\"", MDC_PROTO_EBAD_FIELD, "complete.seed", "not a seed"},
        {",\"seed\":true", MDC_PROTO_EBAD_TYPE, "complete.seed", "got a boolean"},
        {",\"deadline_ms\":-5", MDC_PROTO_ERANGE, "complete.deadline_ms", "out of range"},
        {",\"chunk\":5000", MDC_PROTO_ERANGE, "complete.chunk", "out of range [0, 1000]"},
        {",\"imu\":{}", MDC_PROTO_EBAD_TYPE, "complete.imu", "expected an array of sensors"},
        {",\"imu\":[\"l_wrist\"]", MDC_PROTO_EBAD_TYPE, "complete.imu[0]", "expected an object"},
        {",\"imu\":[{\"preset\":\"ideal\"}]", MDC_PROTO_EMISSING, "complete.imu[0].joint",
         "required"},
        {",\"imu\":[{\"joint\":\"left_wrist\"}]", MDC_PROTO_EBAD_FIELD, "complete.imu[0].joint",
         "unknown joint 'left_wrist'"},
        {",\"imu\":[{\"joint\":\"l_wrist\"},{\"joint\":\"l_wrist\"}]", MDC_PROTO_EBAD_FIELD,
         "complete.imu[1]", "duplicate sensor name 'l_wrist'"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"rate\":5000}]", MDC_PROTO_ERANGE,
         "complete.imu[0].rate", "out of range"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"mag\":1}]", MDC_PROTO_EBAD_TYPE, "complete.imu[0].mag",
         "expected true or false"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"offset\":[0,0]}]", MDC_PROTO_EBAD_FIELD,
         "complete.imu[0].offset", "expected 3 numbers, got 2"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"offset\":[0,0,5]}]", MDC_PROTO_ERANGE,
         "complete.imu[0].offset[2]", "out of range [-1, 1]"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"rotation\":[1,1,0,0]}]", MDC_PROTO_ERANGE,
         "complete.imu[0].rotation", "not a unit quaternion"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"segment\":\"wing\"}]", MDC_PROTO_EBAD_FIELD,
         "complete.imu[0].segment", "unknown value 'wing'"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"preset\":\"a b\"}]", MDC_PROTO_EBAD_FIELD,
         "complete.imu[0].preset", "not valid"},
        {",\"imu\":[{\"joint\":\"l_wrist\",\"gain\":2}]", MDC_PROTO_EBAD_FIELD, "complete.imu[0]",
         "unknown field 'gain'"},
        {",\"steps\":null", 0, NULL, ""}, /* null = absent */
    };
    for (size_t i = 0; i < sizeof tail / sizeof tail[0]; i++) {
        char *s = make_complete(3, 3, tail[i].extra);
        err_case_t c = {s, tail[i].code, tail[i].path, tail[i].has, tail[i].code != 0};
        if (tail[i].code == 0) {
            mdc_proto_msg_t m;
            mdc_proto_err_t e;
            int rc = parse(s, &m, &e);
            T_CHECK(rc == 0 && m.req.steps == 50, "null steps: rc %d %s", rc, e.msg);
            mdc_proto_msg_free(&m);
        } else {
            check_case(s, strlen(s), NULL, &c);
        }
        free(s);
    }
    /* one bad coordinate, deep inside: the path names frame, joint and axis */
    struct {
        const char *bad;
        int code;
        const char *has;
    } coord[] = {
        {"NaN", MDC_PROTO_ENOT_FINITE, "got NaN"},
        {"Infinity", MDC_PROTO_ENOT_FINITE, "got Infinity"},
        {"1e999", MDC_PROTO_ENOT_FINITE, "too large"},
        {"\"0.1\"", MDC_PROTO_EBAD_TYPE, "expected a number, got a string"},
        {"250.0", MDC_PROTO_ERANGE, "out of range [-100, 100]"},
        {"null", MDC_PROTO_EBAD_TYPE, "got null"},
    };
    for (size_t i = 0; i < sizeof coord / sizeof coord[0]; i++) {
        char *s = make_complete(5, 3, NULL);
        /* frame 3, joint 16, axis 2 of clip A: find the 4th frame's 17th triple */
        char *p = strstr(s, "\"clip_a\":{\"frames\":[") + 20;
        int depth = 0, frame = -1, joint = -1;
        for (; *p; p++) {
            if (*p == '[') {
                depth++;
                if (depth == 1) frame++, joint = -1;
                if (depth == 2) joint++;
                if (depth == 2 && frame == 3 && joint == 16) break;
            } else if (*p == ']') {
                depth--;
            }
        }
        char *z = strchr(p, ']');
        char *comma = z;
        while (*comma != ',') comma--;
        tstr_t t = {0};
        ts_add(&t, "%.*s%s%s", (int) (comma + 1 - s), s, coord[i].bad, z);
        err_case_t c = {t.s, coord[i].code, "complete.clip_a.frames[3][16][2]", coord[i].has, 1};
        check_case(t.s, t.len, NULL, &c);
        free(t.s);
        free(s);
    }
}

static void test_limits(void) {
    mdc_proto_limits_t lim = mdc_proto_default_limits();
    char *s = make_complete(30, 3, NULL);
    lim.max_frames = 29;
    err_case_t c = {s, MDC_PROTO_ETOO_LARGE, "complete.clip_a.frames",
                    "30 frames, more than the limit of 29", 1};
    check_case(s, strlen(s), &lim, &c);
    lim = mdc_proto_default_limits();
    lim.max_message_bytes = strlen(s) - 1;
    err_case_t c2 = {s, MDC_PROTO_ETOO_LARGE, "", "more than the limit", 0};
    check_case(s, strlen(s), &lim, &c2);
    free(s);
    lim = mdc_proto_default_limits();
    lim.max_sensors = 1;
    s = make_complete(3, 3, ",\"imu\":[{\"joint\":\"l_wrist\"},{\"joint\":\"r_wrist\"}]");
    err_case_t c3 = {s, MDC_PROTO_ETOO_LARGE, "complete.imu", "2 sensors, more than the limit", 1};
    check_case(s, strlen(s), &lim, &c3);
    free(s);
    lim = mdc_proto_default_limits();
    lim.max_clips = 3;
    tstr_t t = {0};
    ts_add(&t, "{\"type\":\"compose\",\"id\":\"r1\",\"clips\":[{},{},{},{}],\"gaps\":1}");
    err_case_t c4 = {t.s, MDC_PROTO_ETOO_LARGE, "compose.clips", "4 clips, more than the limit", 1};
    check_case(t.s, t.len, &lim, &c4);
    free(t.s);
    /* default_steps and a buffer that is not NUL-terminated */
    lim = mdc_proto_default_limits();
    lim.default_steps = 25;
    s = make_complete(3, 3, NULL);
    size_t n = strlen(s);
    char *copy = malloc(n);
    memcpy(copy, s, n); /* no terminator: the parser must respect len */
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_parse_client(copy, n, &lim, &m, &e);
    T_CHECK(rc == 0 && m.req.steps == 25, "rc %d steps %d: %s", rc, m.req.steps, e.msg);
    mdc_proto_msg_free(&m);
    /* a length shorter than the text: the cut message is bad JSON */
    rc = mdc_proto_parse_client(copy, n - 1, &lim, &m, &e);
    T_CHECK(rc == MDC_PROTO_EBAD_JSON, "cut message: rc %d", rc);
    free(copy);
    free(s);
}

static void test_compose_errors(void) {
    tstr_t t = {0};
    ts_add(&t, "{\"type\":\"compose\",\"id\":\"r1\",\"clips\":[");
    ts_clip(&t, 2, 0, NULL);
    ts_add(&t, ",");
    ts_clip(&t, 2, 0, NULL);
    ts_add(&t, ",");
    ts_clip(&t, 2, 0, ",\"first\":2");
    ts_add(&t, "],\"gaps\":[3,4]}");
    err_case_t c = {t.s, MDC_PROTO_ERANGE, "compose.clips[2].first", "2 is out of range [0, 1]", 1};
    check_case(t.s, t.len, NULL, &c);
    char *p = strstr(t.s, ",\"first\":2");
    memcpy(p, ",\"count\":3", 10);
    err_case_t c1 = {t.s, MDC_PROTO_ERANGE, "compose.clips[2].count", "3 is out of range [1, 2]",
                     1};
    check_case(t.s, t.len, NULL, &c1);
    memcpy(p, ",\"count\":1", 10);
    p = strstr(t.s, "[3,4]");
    memcpy(p, "[3,0]", 5);
    err_case_t c2 = {t.s, MDC_PROTO_ERANGE, "compose.gaps[1]", "0 is out of range", 1};
    check_case(t.s, t.len, NULL, &c2);
    memcpy(p, "[3]  ", 5);
    err_case_t c3 = {t.s, MDC_PROTO_EBAD_FIELD, "compose.gaps", "expected 2 gaps", 1};
    check_case(t.s, t.len, NULL, &c3);
    free(t.s);
}

int main(void) {
    T_RUN(test_hello);
    T_RUN(test_cancel_status);
    T_RUN(test_complete_defaults);
    T_RUN(test_complete_full);
    T_RUN(test_units_trim);
    T_RUN(test_compose);
    T_RUN(test_errors);
    T_RUN(test_escaped_backslash_u0000);
    T_RUN(test_errors_in_frames);
    T_RUN(test_limits);
    T_RUN(test_compose_errors);
    return T_DONE();
}
