/*
 * fuzz.c - one entry point that feeds bytes to every parser, for libFuzzer and the
 * randomised robustness test.
 *
 * Design: besides "does not crash", it checks the parsers' contracts on every input: a
 * failure returns a code from the table, fills err with that code and a message, and leaves
 * the output zeroed; a successfully parsed request re-encodes and re-parses to the same
 * struct (the encoder and the parser agree on every field). A violated contract aborts, which
 * both libFuzzer and the test report.
 */
#include "proto_internal.h"

#include <math.h>
#include <string.h>

static int zeroed(const void *p, size_t n) {
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i]) return 0;
    return 1;
}

static void check_err(int rc, const mdc_proto_err_t *err) {
    MDC_PROTO_ASSERT(rc <= 0 && rc > -MDC_PROTO_CODE_COUNT);
    if (rc < 0) MDC_PROTO_ASSERT(err->code == rc && err->msg[0] != '\0');
}

static int near(const float *a, const float *b, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!(fabsf(a[i] - b[i]) <= 1e-6f)) return 0;
    return 1;
}

/* mdc_proto_rig_same, except that pose quaternions may differ by float rounding. */
static int same_rig(const mdc_proto_rig_t *a, const mdc_proto_rig_t *b) {
    if (a->has_pose != b->has_pose) return 0;
    if (a->has_pose && !near(a->pose_rot, b->pose_rot, 4 * (size_t) a->n_joints)) return 0;
    mdc_proto_rig_t x = *a, y = *b;
    x.has_pose = y.has_pose = 0;
    return mdc_proto_rig_same(&x, &y);
}

static int same_request(const mdc_proto_request_t *a, const mdc_proto_request_t *b) {
    if (a->n_clips != b->n_clips || a->n_gaps != b->n_gaps || a->samples != b->samples ||
        a->steps != b->steps || a->eta != b->eta || a->has_seed != b->has_seed ||
        a->seed != b->seed || a->sampler != b->sampler || a->padding != b->padding ||
        a->context_a != b->context_a || a->context_b != b->context_b ||
        a->deadline_ms != b->deadline_ms || a->encoding != b->encoding || a->chunk != b->chunk ||
        a->n_imu != b->n_imu || a->output != b->output || a->contacts != b->contacts)
        return 0;
    for (int i = 0; i < a->n_gaps; i++)
        if (a->gaps[i] != b->gaps[i]) return 0;
    for (int i = 0; i < a->n_clips; i++) {
        const mdc_proto_clip_t *x = &a->clips[i], *y = &b->clips[i];
        if (x->n_frames != y->n_frames || x->rate != y->rate || x->trim_first != y->trim_first ||
            x->trim_count != y->trim_count || x->n_rig_joints != y->n_rig_joints)
            return 0;
        if (x->n_rig_joints) {
            /* quaternions are normalised on every parse: equal to float rounding */
            size_t nq = (size_t) x->n_frames * (size_t) x->n_rig_joints * 4;
            if (!near(x->rotations, y->rotations, nq) ||
                memcmp(x->root, y->root, (size_t) x->n_frames * 3 * 4) != 0)
                return 0;
        } else if (memcmp(x->frames, y->frames, (size_t) x->n_frames * MDC_PROTO_JOINTS * 3 * 4))
            return 0;
    }
    for (int i = 0; i < a->n_imu; i++) {
        const mdc_proto_imu_spec_t *x = &a->imu[i], *y = &b->imu[i];
        if (strcmp(x->name, y->name) || x->joint != y->joint || strcmp(x->preset, y->preset) ||
            x->rate != y->rate || x->mag != y->mag || x->has_seed != y->has_seed ||
            x->seed != y->seed || memcmp(x->offset, y->offset, sizeof x->offset) ||
            x->segment != y->segment || x->free_accel != y->free_accel ||
            x->temperature != y->temperature || x->acc_range_g != y->acc_range_g ||
            x->gyro_range_dps != y->gyro_range_dps)
            return 0;
    }
    return 1;
}

int mdc_proto_fuzz_one(const uint8_t *data, size_t size) {
    mdc_proto_limits_t lim = mdc_proto_default_limits();
    mdc_proto_err_t err;
    mdc_proto_msg_t msg;
    int rc = mdc_proto_parse_client((const char *) data, size, &lim, &msg, &err);
    check_err(rc, &err);
    if (rc < 0) {
        MDC_PROTO_ASSERT(zeroed(&msg, sizeof msg));
        /* the error always encodes */
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 16);
        MDC_PROTO_ASSERT(mdc_proto_encode_error(&b, &err) == 0);
        mdc_proto_smsg_t back;
        mdc_proto_err_t e2;
        MDC_PROTO_ASSERT(mdc_proto_parse_server(b.data, b.len, NULL, &back, &e2) == 0);
        MDC_PROTO_ASSERT(back.type == MDC_PROTO_T_ERROR && back.error.code == rc);
        mdc_proto_smsg_free(&back);
        mdc_proto_buf_free(&b);
    } else if (msg.type == MDC_PROTO_T_COMPLETE || msg.type == MDC_PROTO_T_COMPOSE) {
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        MDC_PROTO_ASSERT(mdc_proto_encode_request(&b, msg.type, msg.id, &msg.req) == 0);
        mdc_proto_limits_t big = lim;
        big.max_message_bytes = (size_t) -1;
        mdc_proto_msg_t again;
        int rc2 = mdc_proto_parse_client(b.data, b.len, &big, &again, &err);
        MDC_PROTO_ASSERT(rc2 == 0);
        MDC_PROTO_ASSERT(again.type == msg.type && strcmp(again.id, msg.id) == 0);
        MDC_PROTO_ASSERT(same_request(&msg.req, &again.req));
        mdc_proto_msg_free(&again);
        mdc_proto_buf_free(&b);
    } else if (msg.type == MDC_PROTO_T_RIG) {
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        MDC_PROTO_ASSERT(mdc_proto_encode_rig_c(&b, &msg.rig) == 0);
        mdc_proto_limits_t big = lim;
        big.max_message_bytes = (size_t) -1;
        mdc_proto_msg_t again;
        MDC_PROTO_ASSERT(mdc_proto_parse_client(b.data, b.len, &big, &again, &err) == 0);
        MDC_PROTO_ASSERT(again.type == MDC_PROTO_T_RIG && same_rig(&msg.rig, &again.rig));
        mdc_proto_msg_free(&again);
        mdc_proto_buf_free(&b);
    }
    mdc_proto_msg_free(&msg);

    mdc_proto_smsg_t sm;
    rc = mdc_proto_parse_server((const char *) data, size, &lim, &sm, &err);
    check_err(rc, &err);
    if (rc < 0) MDC_PROTO_ASSERT(zeroed(&sm, sizeof sm));
    mdc_proto_smsg_free(&sm);

    rc = mdc_proto_decode_bin(data, size, &lim, &sm, &err);
    check_err(rc, &err);
    if (rc < 0) MDC_PROTO_ASSERT(zeroed(&sm, sizeof sm));
    mdc_proto_smsg_free(&sm);
    return 0;
}
