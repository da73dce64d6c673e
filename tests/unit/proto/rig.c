/*
 * proto/rig.c and the minor-3 fields elsewhere in proto: the rig declaration (both forms) and
 * its refusals with their codes and paths, rotation clips (normalisation, counts, mixing with
 * position clips), frames with rotations, root and contacts in JSON and binary kind 3 (and the
 * contact flag of kind 1), rig seams in done and the rig reply, each encoded and parsed back.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "testutil.h"

static const char *RIG3 =
    "{\"type\":\"rig\",\"joints\":[{\"name\":\"Hips\",\"parent\":-1,\"offset\":[0,90,0]},"
    "{\"name\":\"Spine\",\"parent\":0,\"offset\":[0,10,0],\"order\":\"XYZ\"},"
    "{\"name\":\"Head\",\"parent\":1,\"offset\":[0,50,0]}],\"root_joint\":\"Hips\","
    "\"units\":\"cm\"}";

static void expect_refused(const char *what, const char *text, int code, const char *path,
                           const char *needle) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    int rc = mdc_proto_parse_client(text, strlen(text), NULL, &m, &e);
    T_CHECK(rc == code && !strcmp(e.path, path) && strstr(e.msg, needle),
            "%s: rc %s path '%s' msg '%s' (want %s at '%s' with '%s')", what,
            mdc_proto_code_name(rc), e.path, e.msg, mdc_proto_code_name(code), path, needle);
    printf("  %-30s %-13s %s\n", what, mdc_proto_code_name(rc), e.msg);
    mdc_proto_msg_free(&m);
}

static void test_rig_parse(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    T_CHECK(mdc_proto_parse_client(RIG3, strlen(RIG3), NULL, &m, &e) == 0, "%s", e.msg);
    T_CHECK(m.type == MDC_PROTO_T_RIG && m.rig.n_joints == 3 && m.rig.joints[1].parent == 0 &&
                m.rig.joints[1].order == 0 && m.rig.joints[2].order == MDC_PROTO_RIG_ORDER_ZXY &&
                m.rig.units == 1 && !strcmp(m.rig.root_joint, "Hips") && !m.rig.bvh,
            "joint list parsed");
    /* encoder and parser agree; the same declaration is "the same rig" */
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    T_CHECK(mdc_proto_encode_rig_c(&b, &m.rig) == 0, "encode");
    mdc_proto_msg_t m2;
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m2, &e) == 0, "%s", e.msg);
    T_CHECK(mdc_proto_rig_same(&m.rig, &m2.rig), "round trip is the same rig");
    m2.rig.joints[2].offset[1] = 51;
    T_CHECK(!mdc_proto_rig_same(&m.rig, &m2.rig), "a changed offset is another rig");
    mdc_proto_msg_free(&m2);
    mdc_proto_buf_free(&b);
    mdc_proto_msg_free(&m);
    /* the bvh form keeps the text */
    const char *bv = "{\"type\":\"rig\",\"bvh\":\"\\n HIERARCHY\\nROOT Hips\\n{\\n}\\n\"}";
    T_CHECK(mdc_proto_parse_client(bv, strlen(bv), NULL, &m, &e) == 0 && m.rig.bvh &&
                strstr(m.rig.bvh, "ROOT Hips") && m.rig.units == -1,
            "bvh form: %s", e.msg);
    mdc_proto_msg_free(&m);
    /* a pose: normalised quaternions */
    const char *po =
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]}],"
        "\"pose\":{\"rotations\":[[1.0005,0,0,0]],\"root\":[1,2,3]}}";
    T_CHECK(mdc_proto_parse_client(po, strlen(po), NULL, &m, &e) == 0 && m.rig.has_pose &&
                fabsf(m.rig.pose_rot[0] - 1.0f) < 1e-7f && m.rig.pose_root[2] == 3.0f,
            "pose: %s", e.msg);
    mdc_proto_msg_free(&m);
}

static void test_rig_refusals(void) {
    expect_refused(
        "cycle",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]},"
        "{\"name\":\"B\",\"parent\":2,\"offset\":[0,1,0]},"
        "{\"name\":\"C\",\"parent\":1,\"offset\":[0,1,0]}]}",
        MDC_PROTO_EBAD_RIG, "rig.joints[1].parent", "1 -> 2 -> 1 form a cycle");
    expect_refused(
        "two roots",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]},"
        "{\"name\":\"B\",\"parent\":-1,\"offset\":[0,1,0]}]}",
        MDC_PROTO_EBAD_RIG, "rig.joints[1].parent", "a rig has one root");
    expect_refused(
        "parent out of range",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]},"
        "{\"name\":\"B\",\"parent\":7,\"offset\":[0,1,0]}]}",
        MDC_PROTO_EBAD_RIG, "rig.joints[1].parent", "not the index of another joint");
    expect_refused(
        "own parent",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]},"
        "{\"name\":\"B\",\"parent\":1,\"offset\":[0,1,0]}]}",
        MDC_PROTO_EBAD_RIG, "rig.joints[1].parent", "the joint itself");
    expect_refused(
        "duplicate names",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,0,0]},"
        "{\"name\":\"A\",\"parent\":0,\"offset\":[0,1,0]}]}",
        MDC_PROTO_EBAD_RIG, "rig.joints[1].name", "unique");
    expect_refused(
        "NaN offset",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"A\",\"parent\":-1,\"offset\":[0,NaN,0]}]}",
        MDC_PROTO_ENOT_FINITE, "rig.joints[0].offset[1]", "finite");
    expect_refused(
        "name with a space",
        "{\"type\":\"rig\",\"joints\":[{\"name\":\"Left Arm\",\"parent\":-1,\"offset\":[0,0,0]}]}",
        MDC_PROTO_EBAD_FIELD, "rig.joints[0].name", "not valid");
    expect_refused("both forms", "{\"type\":\"rig\",\"bvh\":\"HIERARCHY\",\"joints\":[]}",
                   MDC_PROTO_EBAD_FIELD, "rig", "send one of them");
    expect_refused("neither form", "{\"type\":\"rig\"}", MDC_PROTO_EMISSING, "rig", "joint list");
    expect_refused("bvh without HIERARCHY", "{\"type\":\"rig\",\"bvh\":\"ROOT Hips\"}",
                   MDC_PROTO_EBAD_RIG, "rig.bvh", "HIERARCHY");
    expect_refused("unknown units",
                   "{\"type\":\"rig\",\"units\":\"ft\",\"joints\":[{\"name\":\"A\",\"parent\":-1,"
                   "\"offset\":[0,0,0]}]}",
                   MDC_PROTO_EBAD_FIELD, "rig.units", "one of: m, cm, mm, in");
    expect_refused("root_joint missing",
                   "{\"type\":\"rig\",\"root_joint\":\"Hip\",\"joints\":[{\"name\":\"A\","
                   "\"parent\":-1,\"offset\":[0,0,0]}]}",
                   MDC_PROTO_EBAD_FIELD, "rig.root_joint", "no joint called 'Hip'");
    /* 257 joints */
    static char big[65536];
    size_t n = (size_t) snprintf(big, sizeof big, "{\"type\":\"rig\",\"joints\":[");
    for (int k = 0; k < 257; k++)
        n += (size_t) snprintf(big + n, sizeof big - n,
                               "%s{\"name\":\"J%d\",\"parent\":%d,\"offset\":[0,1,0]}",
                               k ? "," : "", k, k - 1);
    snprintf(big + n, sizeof big - n, "]}");
    expect_refused("257 joints", big, MDC_PROTO_ETOO_LARGE, "rig.joints", "limit of 256");
}

static const char *ROTREQ =
    "{\"type\":\"complete\",\"id\":\"r\",\"gap\":10,\"output\":\"both\",\"contacts\":true,"
    "\"clip_a\":{\"rotations\":[[[2,0,0,0],[1,0,0,0]],[[1,0,0,0],[0,1,0,0]]],"
    "\"root\":[[0,90,0],[0,90,1]],\"rate\":30,\"first\":1},"
    "\"clip_b\":{\"rotations\":[[[1,0,0,0],[1,0,0,0]]],\"root\":[[0,90,2]]}}";

static void test_rotation_clips(void) {
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    /* the first quaternion has norm 2: refused */
    expect_refused("norm 2", ROTREQ, MDC_PROTO_ERANGE, "complete.clip_a.rotations[0][0]",
                   "quaternion norm 2 is not 1 (tolerance 0.001)");
    char ok[1024];
    snprintf(ok, sizeof ok, "%s", ROTREQ);
    char *p = strstr(ok, "[[2,0,0,0]");
    p[2] = '1';
    T_CHECK(mdc_proto_parse_client(ok, strlen(ok), NULL, &m, &e) == 0, "%s", e.msg);
    const mdc_proto_clip_t *a = &m.req.clips[0];
    T_CHECK(a->n_rig_joints == 2 && a->n_frames == 2 && a->trim_first == 1 && a->trim_count == 1 &&
                !a->frames && a->root[5] == 1.0f && a->rotations[4 * 3 + 1] == 1.0f &&
                m.req.output == MDC_PROTO_OUT_BOTH && m.req.contacts == 1,
            "rotation clip fields");
    /* and it round-trips through the client encoder */
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    T_CHECK(mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, "r", &m.req) == 0, "encode");
    mdc_proto_msg_t m2;
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m2, &e) == 0 &&
                m2.req.clips[0].n_rig_joints == 2 && m2.req.output == MDC_PROTO_OUT_BOTH &&
                m2.req.contacts == 1,
            "re-parse: %s", e.msg);
    mdc_proto_msg_free(&m2);
    mdc_proto_buf_free(&b);
    /* against a rig: the joint count and the root bound */
    T_CHECK(mdc_proto_check_rig_clip(a, 2, 0.01, NULL, "complete.clip_a", "r", &e) == 0, "%s",
            e.msg);
    T_CHECK(mdc_proto_check_rig_clip(a, 22, 0.01, NULL, "complete.clip_a", "r", &e) ==
                    MDC_PROTO_EBAD_FIELD &&
                !strcmp(e.path, "complete.clip_a.rotations[0]") &&
                strstr(e.msg, "expected 22 quaternions (the declared rig), got 2"),
            "joint count: %s", e.msg);
    T_CHECK(mdc_proto_check_rig_clip(a, 2, 2.0, NULL, "complete.clip_a", "r", &e) ==
                    MDC_PROTO_ERANGE &&
                !strcmp(e.path, "complete.clip_a.root[0][1]"),
            "root bound: %s", e.msg);
    printf("  rig checks: %s\n", e.msg);
    mdc_proto_msg_free(&m);
    /* refusals of the clip itself */
    char t[1024];
    snprintf(t, sizeof t, "%s", ok);
    p = strstr(t, "\"root\":[[0,90,0],[0,90,1]]");
    memcpy(p, "\"root\":[[0,90,0]]         ", 26);
    expect_refused("root shorter", t, MDC_PROTO_EBAD_FIELD, "complete.clip_a.root",
                   "expected one per frame of rotations (2)");
    expect_refused(
        "units with rotations",
        "{\"type\":\"complete\",\"id\":\"r\",\"gap\":10,\"clip_a\":{\"rotations\":[[[1,0,0,0]]],"
        "\"root\":[[0,0,0]],\"units\":\"cm\"},\"clip_b\":{\"rotations\":[[[1,0,0,0]]],\"root\":[[0,"
        "0,0]]}}",
        MDC_PROTO_EBAD_FIELD, "complete.clip_a.units", "rig's units");
    expect_refused(
        "frame 1 shorter",
        "{\"type\":\"complete\",\"id\":\"r\",\"gap\":10,\"clip_a\":{\"rotations\":[[[1,0,0,0],[1,0,"
        "0,0]],[[1,0,0,0]]],"
        "\"root\":[[0,0,0],[0,0,0]]},\"clip_b\":{\"rotations\":[[[1,0,0,0]]],\"root\":[[0,0,0]]}}",
        MDC_PROTO_EBAD_FIELD, "complete.clip_a.rotations[1]", "as frame 0");
    char mixed[2048];
    snprintf(
        mixed, sizeof mixed,
        "{\"type\":\"complete\",\"id\":\"r\",\"gap\":10,\"clip_a\":{\"rotations\":[[[1,0,0,0]]],"
        "\"root\":[[0,0,0]]},\"clip_b\":{\"frames\":[[");
    for (int j = 0; j < 17; j++) strcat(mixed, j ? ",[0,1,0]" : "[0,1,0]");
    strcat(mixed, "]]}}");
    expect_refused("rotation and position clips", mixed, MDC_PROTO_EBAD_FIELD, "complete.clip_b",
                   "all clips of a request");
    /* output rotations with position clips */
    mdc_proto_request_t r = mdc_proto_request_defaults(NULL);
    float fr[51] = {0};
    mdc_proto_clip_t c[2] = {{.n_frames = 1, .frames = fr, .trim_count = 1},
                             {.n_frames = 1, .frames = fr, .trim_count = 1}};
    int g[1] = {5};
    r.n_clips = 2, r.clips = c, r.n_gaps = 1, r.gaps = g, r.output = MDC_PROTO_OUT_ROTATIONS;
    mdc_proto_buf_init(&b, 0);
    T_CHECK(mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, "r", &r) == 0, "encode");
    expect_refused("rotations out of positions", b.data, MDC_PROTO_EUNSUPPORTED, "complete.output",
                   "needs rotation clips");
    mdc_proto_buf_free(&b);
}

static void test_frames(void) {
    float rot[2 * 3 * 4], root[6], pos[2 * 51];
    for (int i = 0; i < 6; i++) {
        float *q = rot + 4 * i;
        double a = 0.3 * i;
        q[0] = (float) cos(a), q[1] = (float) sin(a), q[2] = 0, q[3] = 0;
    }
    for (int i = 0; i < 6; i++) root[i] = 0.5f * (float) i;
    for (int i = 0; i < 102; i++) pos[i] = 0.01f * (float) i;
    unsigned char ct[2] = {1, 3};
    mdc_proto_frames_t f = {.handle = 9,
                            .sample = 1,
                            .first = 4,
                            .count = 2,
                            .rate = 50,
                            .data = pos,
                            .n_rig_joints = 3,
                            .rotations = rot,
                            .root = root,
                            .contacts = ct};
    snprintf(f.id, sizeof f.id, "w");
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    /* JSON: every field back */
    T_CHECK(mdc_proto_encode_frames(&b, &f) == 0, "encode json");
    mdc_proto_smsg_t s;
    mdc_proto_err_t e;
    T_CHECK(mdc_proto_parse_server(b.data, b.len, NULL, &s, &e) == 0, "%s", e.msg);
    T_CHECK(s.frames.n_rig_joints == 3 && !memcmp(s.frames.rotations, rot, sizeof rot) &&
                !memcmp(s.frames.root, root, sizeof root) &&
                !memcmp(s.frames.data, pos, sizeof pos) && s.frames.contacts &&
                s.frames.contacts[0] == 1 && s.frames.contacts[1] == 3,
            "json round trip");
    T_CHECK(strstr(b.data, "\"contacts\":[[1,0],[1,1]]") != NULL, "contacts as [left, right]");
    mdc_proto_smsg_free(&s);
    /* rotations only: no "frames" field */
    f.data = NULL;
    T_CHECK(mdc_proto_encode_frames(&b, &f) == 0 && !strstr(b.data, "\"frames\":["),
            "no positions");
    T_CHECK(mdc_proto_parse_server(b.data, b.len, NULL, &s, &e) == 0 && !s.frames.data, "%s",
            e.msg);
    mdc_proto_smsg_free(&s);
    /* binary kind 3: header, exact length, values, contact bytes */
    T_CHECK(mdc_proto_encode_rigframes_bin(&b, &f) == 0, "encode kind 3");
    size_t want = 32 + 2 * (3 + 3 * 4) * 4 + 2;
    const unsigned char *h = (const unsigned char *) b.data;
    T_CHECK(b.len == want && h[5] == 3 && h[14] == 0xfe && h[15] == 0xff && h[24] == 3 &&
                h[26] == 4 && h[b.len - 2] == 1 && h[b.len - 1] == 3,
            "kind 3 layout: %zu bytes (want %zu)", b.len, want);
    T_CHECK(mdc_proto_decode_bin(b.data, b.len, NULL, &s, &e) == 0, "%s", e.msg);
    T_CHECK(s.type == MDC_PROTO_T_FRAMES && s.frames.n_rig_joints == 3 && s.frames.handle == 9 &&
                s.frames.first == 4 && !memcmp(s.frames.rotations, rot, sizeof rot) &&
                !memcmp(s.frames.root, root, sizeof root) && s.frames.contacts[1] == 3,
            "kind 3 decoded");
    mdc_proto_smsg_free(&s);
    char x[1024];
    memcpy(x, b.data, b.len);
    size_t n = b.len;
    x[n - 1] = 4; /* a contact bit that does not exist */
    T_CHECK(mdc_proto_decode_bin(x, n, NULL, &s, &e) == MDC_PROTO_EBAD_BINARY, "bad contact bit");
    printf("  kind 3 refusals: %s\n", e.msg);
    T_CHECK(mdc_proto_decode_bin(b.data, n - 1, NULL, &s, &e) == MDC_PROTO_EBAD_BINARY,
            "one byte short");
    printf("  kind 3 refusals: %s\n", e.msg);
    memcpy(x, b.data, n), x[14] = 0x00; /* flags other than ffff / fffe */
    T_CHECK(mdc_proto_decode_bin(x, n, NULL, &s, &e) == MDC_PROTO_EBAD_BINARY, "bad flags");
    memcpy(x, b.data, n), x[26] = 3;
    T_CHECK(mdc_proto_decode_bin(x, n, NULL, &s, &e) == MDC_PROTO_EBAD_BINARY, "dim2 3");
    /* no contacts: 0xffff and no trailing bytes */
    f.contacts = NULL;
    T_CHECK(mdc_proto_encode_rigframes_bin(&b, &f) == 0 && b.len == want - 2 &&
                (unsigned char) b.data[14] == 0xff,
            "kind 3 without contacts");
    /* kind 1 with contacts */
    f.data = pos, f.contacts = ct;
    T_CHECK(mdc_proto_encode_frames_bin(&b, &f) == 0 && b.len == 32 + 2 * 51 * 4 + 2 &&
                (unsigned char) b.data[14] == 0xfe,
            "kind 1 with contacts: %zu bytes", b.len);
    T_CHECK(mdc_proto_decode_bin(b.data, b.len, NULL, &s, &e) == 0 && s.frames.contacts &&
                s.frames.contacts[1] == 3 && !memcmp(s.frames.data, pos, sizeof pos),
            "%s", e.msg);
    mdc_proto_smsg_free(&s);
    mdc_proto_buf_free(&b);
}

static void test_done_and_reply(void) {
    int layout[3] = {25, 30, 25};
    mdc_proto_seam_t seams[2] = {{0.01, 0.1, 1}, {0.02, 0.2, 2}};
    mdc_proto_rig_seam_t rs[2] = {{100, 2000, "LeftHand", 0.8}, {120, 2600, "Head", 1.1}};
    mdc_proto_rig_p95_t p95 = {210, 4800};
    mdc_proto_done_t d = {.handle = 3,
                          .samples = 1,
                          .frames = 80,
                          .rate = 50,
                          .n_layout = 3,
                          .layout = layout,
                          .n_seams = 2,
                          .seams = seams,
                          .rig_seams = rs,
                          .rig_p95 = &p95};
    snprintf(d.id, sizeof d.id, "w");
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    T_CHECK(mdc_proto_encode_done(&b, &d) == 0, "encode done");
    mdc_proto_smsg_t s;
    mdc_proto_err_t e;
    T_CHECK(mdc_proto_parse_server(b.data, b.len, NULL, &s, &e) == 0, "%s", e.msg);
    T_CHECK(s.done.rig_seams && s.done.rig_seams[1].acc == 2600 &&
                !strcmp(s.done.rig_seams[0].joint, "LeftHand") && s.done.rig_p95[0].vel == 210,
            "rig seams back");
    mdc_proto_smsg_free(&s);
    /* the rig reply */
    const char names[3][MDC_PROTO_RIG_NAME_MAX + 1] = {"Hips", "Spine", "Head"};
    int parents[3] = {-1, 0, 1}, unm[1] = {1};
    mdc_proto_rig_reply_t r = {.n_joints = 3,
                               .names = names,
                               .parents = parents,
                               .scale = 0.01,
                               .n_mapping = 17,
                               .n_unmapped = 1,
                               .unmapped = unm};
    snprintf(r.root_joint, sizeof r.root_joint, "Hips");
    snprintf(r.family, sizeof r.family, "Mixamo");
    for (int h = 0; h < 17; h++) {
        snprintf(r.mapping[h].rule, sizeof r.mapping[h].rule, "joint");
        r.mapping[h].n_from = 1;
        snprintf(r.mapping[h].from[0], sizeof r.mapping[h].from[0], "%s", names[h % 3]);
        snprintf(r.mapping[h].why, sizeof r.mapping[h].why, "because %d", h);
    }
    T_CHECK(mdc_proto_encode_rig(&b, &r) == 0, "encode rig reply");
    T_CHECK(mdc_proto_parse_server(b.data, b.len, NULL, &s, &e) == 0, "%s", e.msg);
    T_CHECK(s.type == MDC_PROTO_T_RIG && s.rig.n_joints == 3 && !strcmp(s.rig.names[2], "Head") &&
                s.rig.parents[2] == 1 && s.rig.n_mapping == 17 &&
                !strcmp(s.rig.mapping[16].why, "because 16") && s.rig.n_unmapped == 1 &&
                s.rig.unmapped[0] == 1 && s.rig.scale == 0.01,
            "rig reply back");
    mdc_proto_smsg_free(&s);
    mdc_proto_buf_free(&b);
    T_CHECK(!strcmp(mdc_proto_code_name(MDC_PROTO_ENO_RIG), "no_rig") &&
                mdc_proto_code_parse("rig_conflict") == MDC_PROTO_ERIG_CONFLICT &&
                mdc_proto_code_parse("bad_rig") == MDC_PROTO_EBAD_RIG,
            "the new codes");
}

int main(void) {
    T_RUN(test_rig_parse);
    T_RUN(test_rig_refusals);
    T_RUN(test_rotation_clips);
    T_RUN(test_frames);
    T_RUN(test_done_and_reply);
    return T_DONE();
}
