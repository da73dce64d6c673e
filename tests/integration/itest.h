/*
 * itest.h - protocol-level helpers shared by the integration tests (on top of wsclient.h).
 *
 *   char *json = itest_request_json("r1", &opt);            // a valid `complete`
 *   wsc_send_text(&c, json, -1); free(json);
 *   itest_result_t res; itest_collect(&c, "r1", 20000, &res);   // until done or error
 *   T_CHECK(res.done && res.frames_ok);  itest_result_free(&res);
 *
 * Requests are built with proto's client encoder (the documented wire format) from a
 * synthetic walking skeleton; replies are decoded with proto's server parser and binary
 * decoder, and itest_collect checks the stream's invariants as it goes: frames of each
 * sample arrive in index order without gaps or overlaps and are finite.
 */
#ifndef MDC_TESTS_ITEST_H
#define MDC_TESTS_ITEST_H

#include <math.h>

#include "proto.h"
#include "wsclient.h"

typedef struct itest_opt {
    int frames_a, frames_b; /* input clip lengths (default 12) */
    int gap;                /* default 8 */
    int samples;            /* default 1 */
    int steps;              /* default 10 */
    uint64_t seed;          /* default 1 */
    int binary;             /* encoding binary */
    double deadline_ms;
    int chunk;
    double temperature;     /* default -1: not sent (the server's default) */
    int n_imu;                        /* IMU sensors wanted */
    mdc_proto_imu_spec_t imu[4];
} itest_opt_t;

static ITEST_UNUSED itest_opt_t itest_default_opt(void) {
    itest_opt_t o;
    memset(&o, 0, sizeof o);
    o.frames_a = o.frames_b = 12;
    o.gap = 8;
    o.samples = 1;
    o.steps = 10;
    o.seed = 1;
    o.temperature = -1;
    return o;
}

/* Adds a sensor at `joint` (wire name) with a preset ("" = ideal), rate (0 = frame rate). */
static ITEST_UNUSED void itest_add_imu(itest_opt_t *o, const char *joint, const char *preset,
                                       double rate, int mag) {
    mdc_proto_imu_spec_t *s = &o->imu[o->n_imu++];
    memset(s, 0, sizeof *s);
    snprintf(s->name, sizeof s->name, "%s", joint);
    s->joint = mdc_proto_joint_index(joint);
    snprintf(s->preset, sizeof s->preset, "%s", preset && *preset ? preset : "ideal");
    s->rate = rate;
    s->mag = mag;
    s->rotation[0] = 1;
    s->segment = -1; /* the joint's default segment */
    s->temperature = 25;
}

/* A standing skeleton (metres, +Y up, facing +Z, +X its left) walking forward at `speed`. */
static ITEST_UNUSED void itest_pose(float *out, double t, double speed, double phase) {
    static const float rest[17][3] = {
        {0, 0.90f, 0},        {-0.13f, 0.90f, 0},  {-0.13f, 0.50f, 0}, {-0.13f, 0.08f, 0},
        {0.13f, 0.90f, 0},    {0.13f, 0.50f, 0},   {0.13f, 0.08f, 0},  {0, 1.10f, 0},
        {0, 1.35f, 0},        {0, 1.50f, 0.05f},   {0, 1.65f, 0},      {0.18f, 1.35f, 0},
        {0.20f, 1.10f, 0},    {0.22f, 0.85f, 0},   {-0.18f, 1.35f, 0}, {-0.20f, 1.10f, 0},
        {-0.22f, 0.85f, 0}};
    double swing = 0.15 * sin(2 * M_PI * 1.5 * t + phase);
    for (int j = 0; j < 17; j++) {
        out[j * 3 + 0] = rest[j][0];
        out[j * 3 + 1] = rest[j][1];
        out[j * 3 + 2] = rest[j][2] + (float) (speed * t);
    }
    out[2 * 3 + 2] += (float) swing, out[3 * 3 + 2] += (float) (2 * swing);
    out[5 * 3 + 2] -= (float) swing, out[6 * 3 + 2] -= (float) (2 * swing);
    out[13 * 3 + 2] += (float) swing, out[16 * 3 + 2] -= (float) swing;
}

static ITEST_UNUSED float *itest_clip(int n, double t0, double speed) {
    float *f = malloc(sizeof(float) * (size_t) n * 51);
    for (int i = 0; i < n; i++) itest_pose(f + (size_t) i * 51, t0 + i / 50.0, speed, 0);
    return f;
}

/* The JSON text of a `complete` (malloc'd). */
static ITEST_UNUSED char *itest_request_json(const char *id, const itest_opt_t *o) {
    mdc_proto_request_t r = mdc_proto_request_defaults(NULL);
    mdc_proto_clip_t clips[2];
    memset(clips, 0, sizeof clips);
    clips[0].n_frames = o->frames_a;
    clips[0].frames = itest_clip(o->frames_a, 0.0, 1.0);
    clips[0].rate = 50;
    clips[0].trim_first = 0;
    clips[0].trim_count = o->frames_a;
    clips[1].n_frames = o->frames_b;
    clips[1].frames = itest_clip(o->frames_b, (o->frames_a + o->gap) / 50.0, 1.0);
    clips[1].rate = 50;
    clips[1].trim_first = 0;
    clips[1].trim_count = o->frames_b;
    int gap = o->gap;
    r.n_clips = 2;
    r.clips = clips;
    r.n_gaps = 1;
    r.gaps = &gap;
    r.samples = o->samples;
    r.steps = o->steps;
    r.has_seed = 1;
    r.seed = o->seed;
    r.encoding = o->binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
    r.deadline_ms = o->deadline_ms;
    r.chunk = o->chunk;
    r.temperature = o->temperature;
    r.n_imu = o->n_imu;
    r.imu = o->n_imu ? (mdc_proto_imu_spec_t *) o->imu : NULL;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int rc = mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, id, &r);
    free(clips[0].frames);
    free(clips[1].frames);
    if (rc < 0) {
        fprintf(stderr, "encode_request failed: %s\n", mdc_proto_code_name(rc));
        mdc_proto_buf_free(&b);
        return NULL;
    }
    char *s = strdup(b.data);
    mdc_proto_buf_free(&b);
    return s;
}

#define ITEST_MAX_SAMPLES 16

typedef struct itest_result {
    int accepted, done, error;
    uint32_t handle;
    int position;
    char code[48];       /* error code */
    char message[512];
    int n_progress;
    int next_frame[ITEST_MAX_SAMPLES]; /* frames received so far per sample, in order */
    int frames_ok;       /* 1 while every chunk was in order, finite and well-formed */
    int n_frame_msgs, n_binary;
    int done_frames, done_samples; /* from done */
    int next_imu[ITEST_MAX_SAMPLES][4];  /* IMU rows received per sample and sensor */
    int imu_channels[4];
    int n_imu_msgs;
    float *sample0;      /* frames of sample 0, (done_frames, 17, 3) when complete */
    int sample0_cap;
    mdc_proto_done_t d;  /* copy of done's scalars (pointers cleared) */
    int n_feet;          /* done.quality.feet rows copied (minor 4) */
    mdc_proto_feet_t feet[ITEST_MAX_SAMPLES];
    double t_first_frame, t_end;
} itest_result_t;

static ITEST_UNUSED void itest_result_free(itest_result_t *r) {
    free(r->sample0);
    r->sample0 = NULL;
}

static ITEST_UNUSED void itest_take_frames(itest_result_t *res, const mdc_proto_frames_t *f) {
    res->n_frame_msgs++;
    if (!res->t_first_frame) res->t_first_frame = itest_now();
    if (f->sample < 0 || f->sample >= ITEST_MAX_SAMPLES || f->first != res->next_frame[f->sample] ||
        f->count <= 0) {
        fprintf(stderr, "frames out of order: sample %d first %d count %d (expected first %d)\n",
                f->sample, f->first, f->count,
                f->sample >= 0 && f->sample < ITEST_MAX_SAMPLES ? res->next_frame[f->sample] : -1);
        res->frames_ok = 0;
        return;
    }
    for (int i = 0; i < f->count * 51; i++)
        if (!isfinite(f->data[i])) res->frames_ok = 0;
    if (f->sample == 0) {
        int need = f->first + f->count;
        if (need > res->sample0_cap) {
            res->sample0_cap = need * 2;
            res->sample0 = realloc(res->sample0, sizeof(float) * 51 * (size_t) res->sample0_cap);
        }
        memcpy(res->sample0 + (size_t) f->first * 51, f->data, sizeof(float) * 51 * (size_t) f->count);
    }
    res->next_frame[f->sample] += f->count;
}

static ITEST_UNUSED void itest_take_imu(itest_result_t *res, const mdc_proto_imu_chunk_t *c) {
    res->n_imu_msgs++;
    if (c->sample < 0 || c->sample >= ITEST_MAX_SAMPLES || c->sensor < 0 || c->sensor >= 4 ||
        c->first != res->next_imu[c->sample][c->sensor] || c->count <= 0 ||
        (c->channels != 6 && c->channels != 9)) {
        fprintf(stderr, "imu out of order: sample %d sensor %d first %d count %d channels %d\n",
                c->sample, c->sensor, c->first, c->count, c->channels);
        res->frames_ok = 0;
        return;
    }
    for (int i = 0; i < c->count * c->channels; i++)
        if (!isfinite(c->data[i])) res->frames_ok = 0;
    res->imu_channels[c->sensor] = c->channels;
    res->next_imu[c->sample][c->sensor] += c->count;
}

/* Feeds one received message into res; returns 1 when the request `id` ended. Messages of
 * other requests (and hello/status replies) are ignored, binary frames are matched by
 * res->handle. */
static ITEST_UNUSED int itest_feed(itest_result_t *res, const char *id, const wsc_msg_t *m) {
    mdc_proto_smsg_t s;
    mdc_proto_err_t e;
    if (m->opcode == WSC_BINARY) {
        if (mdc_proto_decode_bin(m->data, m->len, NULL, &s, &e) < 0) {
            fprintf(stderr, "bad binary message: %s\n", e.msg);
            res->frames_ok = 0;
            return 0;
        }
        if (s.type == MDC_PROTO_T_FRAMES && s.frames.handle == res->handle) {
            res->n_binary++;
            itest_take_frames(res, &s.frames);
        }
        if (s.type == MDC_PROTO_T_IMU && s.imu.handle == res->handle) {
            res->n_binary++;
            itest_take_imu(res, &s.imu);
        }
        mdc_proto_smsg_free(&s);
        return 0;
    }
    if (m->opcode != WSC_TEXT) return 0;
    if (mdc_proto_parse_server(m->data, m->len, NULL, &s, &e) < 0) {
        fprintf(stderr, "unparseable server message (%s): %.200s\n", e.msg, m->data);
        res->frames_ok = 0;
        return 0;
    }
    int ended = 0;
    switch (s.type) {
    case MDC_PROTO_T_ACCEPTED:
        if (strcmp(s.accepted.id, id) == 0) {
            res->accepted = 1;
            res->handle = s.accepted.handle;
            res->position = s.accepted.position;
        }
        break;
    case MDC_PROTO_T_PROGRESS:
        if (strcmp(s.progress.id, id) == 0) res->n_progress++;
        break;
    case MDC_PROTO_T_FRAMES:
        if (strcmp(s.frames.id, id) == 0) itest_take_frames(res, &s.frames);
        break;
    case MDC_PROTO_T_IMU:
        if (strcmp(s.imu.id, id) == 0) itest_take_imu(res, &s.imu);
        break;
    case MDC_PROTO_T_DONE:
        if (strcmp(s.done.id, id) == 0) {
            res->done = 1;
            res->done_frames = s.done.frames;
            res->done_samples = s.done.samples;
            res->d = s.done;
            res->d.layout = NULL;
            res->d.seams = NULL;
            for (int k = 0; s.done.feet && k < s.done.samples && k < ITEST_MAX_SAMPLES; k++)
                res->feet[res->n_feet++] = s.done.feet[k];
            res->d.feet = NULL;
            ended = 1;
        }
        break;
    case MDC_PROTO_T_ERROR:
        if (strcmp(s.error.id, id) == 0) {
            res->error = 1;
            snprintf(res->code, sizeof res->code, "%s", mdc_proto_code_name(s.error.code));
            snprintf(res->message, sizeof res->message, "%s", s.error.msg);
            ended = 1;
        }
        break;
    default: break;
    }
    mdc_proto_smsg_free(&s);
    if (ended) res->t_end = itest_now();
    return ended;
}

static ITEST_UNUSED void itest_result_init(itest_result_t *r) {
    memset(r, 0, sizeof *r);
    r->frames_ok = 1;
}

/* Reads until request id ends (done or error) or timeout; 0 when it ended. */
static ITEST_UNUSED int itest_collect(wsc_t *c, const char *id, int timeout_ms, itest_result_t *res) {
    itest_result_init(res);
    double end = itest_now() + timeout_ms * 1e-3 * itest_scale();
    for (;;) {
        int left = (int) ((end - itest_now()) * 1e3);
        if (left <= 0) return -2;
        wsc_msg_t m;
        int rc = wsc_recv(c, left, &m);
        if (rc < 0) return rc;
        if (m.opcode == WSC_CLOSE) {
            wsc_msg_free(&m);
            return -1;
        }
        int ended = itest_feed(res, id, &m);
        wsc_msg_free(&m);
        if (ended) return 0;
    }
}

/* Sends text and returns the next text reply decoded (caller frees with smsg_free). */
static ITEST_UNUSED int itest_roundtrip(wsc_t *c, const char *text, long n, mdc_proto_smsg_t *out,
                                        int timeout_ms) {
    memset(out, 0, sizeof *out);
    if (wsc_send_text(c, text, n) < 0) return -1;
    wsc_msg_t m;
    int rc = wsc_recv(c, timeout_ms, &m);
    if (rc < 0) return rc;
    mdc_proto_err_t e;
    rc = m.opcode == WSC_TEXT ? mdc_proto_parse_server(m.data, m.len, NULL, out, &e) : -1;
    if (rc < 0) fprintf(stderr, "reply not parseable: %.300s\n", m.data ? m.data : "");
    wsc_msg_free(&m);
    return rc;
}

#endif
