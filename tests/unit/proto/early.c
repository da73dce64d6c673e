/*
 * Tests the "early" request field (minor 5, PROTOCOL.md "Early frames"): true, false, an
 * object with defaults, the ranges of its steps and frames with the path of the offending
 * value, what cannot have early frames refused by name, and the encoder's round trip.
 */
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "testutil.h"

/* A complete request with 2 one-frame clips, the given gap and extra fields. */
static int parse(int gap, const char *extra, mdc_proto_msg_t *m, mdc_proto_err_t *e) {
    static const char pose[] =
        "[[0,0.95,0],[-0.12,0.93,0],[-0.13,0.5,0.02],[-0.14,0.08,0],[0.12,0.93,0],[0.13,0.5,0.02],"
        "[0.14,0.08,0],[0,1.18,0],[0,1.42,0],[0,1.52,0.05],[0,1.68,0],[0.17,1.4,0],[0.2,1.12,0],"
        "[0.22,0.88,0.02],[-0.17,1.4,0],[-0.2,1.12,0],[-0.22,0.88,0.02]]";
    static char buf[4096];
    snprintf(buf, sizeof buf,
             "{\"type\":\"complete\",\"id\":\"e1\",\"clip_a\":{\"frames\":[%s]},"
             "\"clip_b\":{\"frames\":[%s]},\"gap\":%d%s%s}",
             pose, pose, gap, extra[0] ? "," : "", extra);
    return mdc_proto_parse_client(buf, strlen(buf), NULL, m, e);
}

static void ok(int gap, const char *extra, int ks, int ke) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(gap, extra, &m, &e);
    T_CHECK(rc == 0, "%s: rc %d %s", extra, rc, e.msg);
    T_CHECK(m.req.early_steps == ks && m.req.early_frames == ke, "%s: early %d/%d, expected %d/%d",
            extra, m.req.early_steps, m.req.early_frames, ks, ke);
    mdc_proto_msg_free(&m);
}

static void bad(int gap, const char *extra, int code, const char *path, const char *words) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = parse(gap, extra, &m, &e);
    T_CHECK(rc == code, "%s: rc %d (%s), expected %d", extra, rc, e.msg, code);
    T_CHECK(!strcmp(e.path, path), "%s: path '%s', expected '%s'", extra, e.path, path);
    T_CHECK(strstr(e.msg, words) != NULL, "%s: message '%s' lacks '%s'", extra, e.msg, words);
    mdc_proto_msg_free(&m);
}

static void test_values(void) {
    ok(90, "", 0, 0);
    ok(90, "\"early\":false", 0, 0);
    ok(90, "\"early\":null", 0, 0);
    ok(90, "\"early\":true", 10, MDC_PROTO_EARLY_FRAMES); /* default steps 50: a fifth */
    ok(90, "\"early\":true,\"steps\":20", 4, MDC_PROTO_EARLY_FRAMES);
    ok(10, "\"early\":true", 10, 9);
    ok(90, "\"early\":{}", 10, MDC_PROTO_EARLY_FRAMES);
    ok(90, "\"early\":{\"steps\":12}", 12, MDC_PROTO_EARLY_FRAMES);
    ok(90, "\"early\":{\"frames\":5,\"x_note\":1}", 10, 5);
    ok(90, "\"early\":{\"steps\":49,\"frames\":89}", 49, 89);
    ok(90, "\"early\":true,\"steps\":2", 1, MDC_PROTO_EARLY_FRAMES);
}

/* Rotation clips (a rig's) with output "rotations" or "both": early frames are served (the
 * final rotation solve holds the early rows); with contacts still refused. */
static int parse_rot(const char *extra, mdc_proto_msg_t *m, mdc_proto_err_t *e) {
    static char buf[1024];
    snprintf(buf, sizeof buf,
             "{\"type\":\"complete\",\"id\":\"r\",\"gap\":10,"
             "\"clip_a\":{\"rotations\":[[[1,0,0,0],[1,0,0,0]],[[1,0,0,0],[0,1,0,0]]],"
             "\"root\":[[0,90,0],[0,90,1]]},"
             "\"clip_b\":{\"rotations\":[[[1,0,0,0],[1,0,0,0]]],\"root\":[[0,90,2]]},%s}",
             extra);
    return mdc_proto_parse_client(buf, strlen(buf), NULL, m, e);
}

static void test_rotations(void) {
    static const char *const outs[] = {"rotations", "both"};
    for (int k = 0; k < 2; k++) {
        char extra[160];
        mdc_proto_msg_t m;
        mdc_proto_err_t e;
        snprintf(extra, sizeof extra, "\"output\":\"%s\",\"early\":{\"steps\":4,\"frames\":6}",
                 outs[k]);
        int rc = parse_rot(extra, &m, &e);
        T_CHECK(rc == 0 && m.req.early_steps == 4 && m.req.early_frames == 6,
                "output %s with early: rc %d %s (early %d/%d)", outs[k], rc, e.msg,
                rc == 0 ? m.req.early_steps : -1, rc == 0 ? m.req.early_frames : -1);
        mdc_proto_msg_free(&m);
        snprintf(extra, sizeof extra, "\"output\":\"%s\",\"contacts\":true,\"early\":true",
                 outs[k]);
        rc = parse_rot(extra, &m, &e);
        T_CHECK(rc == MDC_PROTO_EUNSUPPORTED && !strcmp(e.path, "complete.early") &&
                    strstr(e.msg, "contacts"),
                "output %s, contacts and early: rc %d path '%s' %s", outs[k], rc, e.path, e.msg);
        mdc_proto_msg_free(&m);
    }
}

static void test_errors(void) {
    bad(90, "\"early\":{\"steps\":50}", MDC_PROTO_ERANGE, "complete.early.steps", "out of range");
    bad(90, "\"early\":{\"steps\":0}", MDC_PROTO_ERANGE, "complete.early.steps", "out of range");
    bad(90, "\"early\":{\"frames\":90}", MDC_PROTO_ERANGE, "complete.early.frames", "out of range");
    bad(90, "\"early\":{\"frames\":1.5}", MDC_PROTO_EBAD_TYPE, "complete.early.frames", "");
    bad(90, "\"early\":{\"step\":5}", MDC_PROTO_EBAD_FIELD, "complete.early", "step");
    bad(90, "\"early\":5", MDC_PROTO_EBAD_TYPE, "complete.early", "true, false or an object");
    bad(1, "\"early\":true", MDC_PROTO_ERANGE, "complete.early", "gap >= 2");
    bad(90, "\"early\":true,\"steps\":1", MDC_PROTO_ERANGE, "complete.early", "steps >= 2");
    bad(90, "\"early\":true,\"sampler\":\"ddpm\"", MDC_PROTO_EUNSUPPORTED, "complete.early",
        "ddim");
    bad(90, "\"early\":true,\"contacts\":true", MDC_PROTO_EUNSUPPORTED, "complete.early",
        "contacts");
}

static void test_compose_refused(void) {
    static const char pose[] =
        "[[0,0.95,0],[-0.12,0.93,0],[-0.13,0.5,0.02],[-0.14,0.08,0],[0.12,0.93,0],[0.13,0.5,0.02],"
        "[0.14,0.08,0],[0,1.18,0],[0,1.42,0],[0,1.52,0.05],[0,1.68,0],[0.17,1.4,0],[0.2,1.12,0],"
        "[0.22,0.88,0.02],[-0.17,1.4,0],[-0.2,1.12,0],[-0.22,0.88,0.02]]";
    char buf[4096];
    snprintf(buf, sizeof buf,
             "{\"type\":\"compose\",\"id\":\"c1\",\"clips\":[{\"frames\":[%s]},{\"frames\":[%s]}],"
             "\"gaps\":30,\"early\":true}",
             pose, pose);
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_parse_client(buf, strlen(buf), NULL, &m, &e);
    T_CHECK(rc == MDC_PROTO_EUNSUPPORTED && !strcmp(e.path, "compose.early") &&
                strstr(e.msg, "complete only"),
            "compose with early: rc %d path '%s' %s", rc, e.path, e.msg);
    mdc_proto_msg_free(&m);
    /* false is fine anywhere */
    snprintf(buf, sizeof buf,
             "{\"type\":\"compose\",\"id\":\"c1\",\"clips\":[{\"frames\":[%s]},{\"frames\":[%s]}],"
             "\"gaps\":30,\"early\":false}",
             pose, pose);
    rc = mdc_proto_parse_client(buf, strlen(buf), NULL, &m, &e);
    T_CHECK(rc == 0, "compose with early false: %s", e.msg);
    mdc_proto_msg_free(&m);
}

/* encode -> parse keeps steps and frames; off writes no field; a half-set pair is refused */
static void test_encode(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    T_CHECK(parse(90, "\"early\":{\"steps\":7,\"frames\":33}", &m, &e) == 0, "%s", e.msg);
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    T_CHECK(mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, "e2", &m.req) == 0, "encode");
    T_CHECK(strstr(b.data, "\"early\":{\"steps\":7,\"frames\":33}") != NULL, "encoded: %.200s",
            b.data + (b.len > 200 ? b.len - 200 : 0));
    mdc_proto_msg_t m2;
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m2, &e) == 0, "%s", e.msg);
    T_CHECK(m2.req.early_steps == 7 && m2.req.early_frames == 33, "round trip %d/%d",
            m2.req.early_steps, m2.req.early_frames);
    mdc_proto_msg_free(&m2);
    m.req.early_steps = m.req.early_frames = 0;
    T_CHECK(mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, "e2", &m.req) == 0, "encode");
    T_CHECK(strstr(b.data, "early") == NULL, "off still writes early");
    m.req.early_steps = 3;
    T_CHECK(mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, "e2", &m.req) == MDC_PROTO_ERANGE,
            "steps without frames encoded");
    mdc_proto_buf_free(&b);
    mdc_proto_msg_free(&m);
}

int main(void) {
    T_RUN(test_values);
    T_RUN(test_errors);
    T_RUN(test_rotations);
    T_RUN(test_compose_refused);
    T_RUN(test_encode);
    return T_DONE();
}
