/*
 * compose.c - mdcd `compose` end to end on loopback: many clips, every junction generated,
 * streamed part by part with IMU.
 *
 * One daemon (the small random "slow" model the other integration tests use, 1 worker,
 * max_batch 32, max_clips 60) serves every case. What is compared:
 *   - a 3-clip, 2-sample compose (clip rates 50/50/30 Hz, one trimmed, different gaps so the
 *     junctions finish at different steps) against an offline composition built from the
 *     same parsed request with core/compose.h: layout, frame count (= sum(layout) = done.frames
 *     = accepted.frames), clip bodies bit for bit, generated frames within 1e-4 m (batch
 *     shapes differ, as in stream.c's batching test), seams recomputed on the streamed result;
 *   - the streamed IMU (bmi160 with noise at 100 Hz, and an ideal 9-channel sensor at the frame
 *     rate) against mdc_imu_synth on the finished streamed sequence: bit for bit;
 *   - streaming is incremental: frames arrive before the last progress, IMU before the last
 *     frames;
 *   - `place`: none keeps clip 1 where it was (bit for bit), an unknown value is refused;
 *   - 50 clips finish within a bounded time; cancel and deadline mid-stream; bad inputs
 *     answered with errors naming the clip, connection still usable; duplicate_id;
 *   - a compose bigger than max_batch and a complete from another connection at once: both
 *     finish, the complete first (the compose yields rows);
 *   - on a second daemon (one queue slot, max_batch 1, max_frames 20): `busy` for a compose
 *     while one runs and one waits, and max_frames applied to each clip.
 */
#include <cjson/cJSON.h>

#include "compose.h"
#include "imu.h"
#include "itest.h"
#include "testutil.h"

static char g_dir[256], g_model[512];
static mdcd_t g_d;

#define MAX_S 4
#define MAX_IMU 4

/* ------------------------------------------------------------------ requests */

/* A clip of n frames: the test skeleton walking at `speed` m/s with a phase, turned by yaw
 * about +Y and moved by (x0, z0), sampled at `rate` Hz. */
static float *make_clip(int n, double rate, double speed, double phase, double yaw, double x0,
                        double z0) {
    float *f = malloc(sizeof(float) * (size_t) n * 51);
    double c = cos(yaw), s = sin(yaw);
    for (int i = 0; i < n; i++) {
        float *p = f + (size_t) i * 51;
        itest_pose(p, i / rate, speed, phase);
        for (int j = 0; j < 17; j++) {
            double x = p[3 * j], z = p[3 * j + 2];
            p[3 * j] = (float) (c * x + s * z + x0);
            p[3 * j + 2] = (float) (-s * x + c * z + z0);
        }
    }
    return f;
}

typedef struct cspec {
    int n_clips;
    int frames[64];
    double rate[64];
    int first[64], count[64]; /* trims (count 0: all) */
    int gaps[64];
    int samples, steps, chunk, binary;
    uint64_t seed;
    double deadline_ms;
    int n_imu;
    mdc_proto_imu_spec_t imu[MAX_IMU];
} cspec_t;

static cspec_t spec_default(int n_clips, int frames, int gap) {
    cspec_t s;
    memset(&s, 0, sizeof s);
    s.n_clips = n_clips;
    for (int k = 0; k < n_clips; k++) s.frames[k] = frames, s.rate[k] = 50, s.gaps[k] = gap;
    s.samples = 1;
    s.steps = 10;
    s.seed = 3;
    return s;
}

/* The JSON of a compose (malloc'd); `extra` (e.g. "\"place\":\"none\"") is spliced in. */
static char *compose_json(const char *id, const cspec_t *sp, const char *extra) {
    mdc_proto_request_t r = mdc_proto_request_defaults(NULL);
    mdc_proto_clip_t clips[64];
    memset(clips, 0, sizeof clips);
    for (int k = 0; k < sp->n_clips; k++) {
        clips[k].n_frames = sp->frames[k];
        clips[k].frames = make_clip(sp->frames[k], sp->rate[k], 0.4 + 0.3 * (k % 4), 0.7 * k,
                                    k % 3 == 2 ? M_PI / 2 : 0.2 * k, 0.5 * k, -0.3 * k);
        clips[k].rate = sp->rate[k];
        clips[k].trim_first = sp->first[k];
        clips[k].trim_count = sp->count[k] ? sp->count[k] : sp->frames[k] - sp->first[k];
    }
    r.n_clips = sp->n_clips;
    r.clips = clips;
    r.n_gaps = sp->n_clips - 1;
    r.gaps = (int *) sp->gaps;
    r.samples = sp->samples;
    r.steps = sp->steps;
    r.has_seed = 1;
    r.seed = sp->seed;
    r.chunk = sp->chunk;
    r.deadline_ms = sp->deadline_ms;
    r.encoding = sp->binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
    r.n_imu = sp->n_imu;
    r.imu = sp->n_imu ? (mdc_proto_imu_spec_t *) sp->imu : NULL;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int rc = mdc_proto_encode_request(&b, MDC_PROTO_T_COMPOSE, id, &r);
    for (int k = 0; k < sp->n_clips; k++) free(clips[k].frames);
    if (rc < 0) {
        fprintf(stderr, "encode_request failed: %s\n", mdc_proto_code_name(rc));
        mdc_proto_buf_free(&b);
        return NULL;
    }
    size_t n = b.len + (extra ? strlen(extra) + 2 : 0) + 1;
    char *s = malloc(n);
    if (extra && b.len > 1 && b.data[b.len - 1] == '}')
        snprintf(s, n, "%.*s,%s}", (int) b.len - 1, b.data, extra);
    else
        snprintf(s, n, "%s", b.data);
    mdc_proto_buf_free(&b);
    return s;
}

/* ------------------------------------------------------------------ collecting replies */

typedef struct cres {
    int accepted, done, error, accepted_frames;
    uint32_t handle;
    char code[48], message[512];
    int n_progress;
    int frames_ok;
    int next[MAX_S];     /* frames received per sample, in order */
    float *seq[MAX_S];   /* (cap, 17, 3) frames per sample */
    int cap[MAX_S];
    int imu_next[MAX_S][MAX_IMU];
    float *imu[MAX_S][MAX_IMU]; /* (rows, 9) channels as sent (6 or 9 used) */
    int imu_cap[MAX_S][MAX_IMU], imu_ch[MAX_IMU];
    int frames_before_last_progress, imu_before_last_frames, n_frame_msgs, n_binary;
    long long imu_rows_total;
    int done_frames, done_samples, n_layout, layout[128], n_seams;
    double seams[MAX_S][128][3];
    long long steps, frames_sent, imu_sent;
    double batch_mean, first_frame_ms, total_ms;
    int after_end;       /* messages for this request after its final one */
    double t_end;
} cres_t;

static void cres_free(cres_t *r) {
    for (int s = 0; s < MAX_S; s++) {
        free(r->seq[s]);
        for (int i = 0; i < MAX_IMU; i++) free(r->imu[s][i]);
    }
    memset(r, 0, sizeof *r);
}

static void take_frames(cres_t *r, const mdc_proto_frames_t *f) {
    r->n_frame_msgs++;
    if (f->sample < 0 || f->sample >= MAX_S || f->first != r->next[f->sample] || f->count <= 0) {
        fprintf(stderr, "frames out of order: sample %d first %d count %d\n", f->sample, f->first,
                f->count);
        r->frames_ok = 0;
        return;
    }
    int s = f->sample, need = f->first + f->count;
    if (need > r->cap[s]) {
        r->cap[s] = need * 2;
        r->seq[s] = realloc(r->seq[s], sizeof(float) * 51 * (size_t) r->cap[s]);
    }
    memcpy(r->seq[s] + (size_t) f->first * 51, f->data, sizeof(float) * 51 * (size_t) f->count);
    r->next[s] = need;
    r->imu_before_last_frames = (int) r->imu_rows_total;
}

static void take_imu(cres_t *r, const mdc_proto_imu_chunk_t *c) {
    if (c->sample < 0 || c->sample >= MAX_S || c->sensor < 0 || c->sensor >= MAX_IMU ||
        c->first != r->imu_next[c->sample][c->sensor] || c->count <= 0) {
        fprintf(stderr, "imu out of order: sample %d sensor %d first %d\n", c->sample, c->sensor,
                c->first);
        r->frames_ok = 0;
        return;
    }
    int s = c->sample, i = c->sensor, need = c->first + c->count;
    if (need > r->imu_cap[s][i]) {
        r->imu_cap[s][i] = need * 2;
        r->imu[s][i] = realloc(r->imu[s][i], sizeof(float) * 9 * (size_t) r->imu_cap[s][i]);
    }
    for (int k = 0; k < c->count; k++)
        memcpy(r->imu[s][i] + (size_t) (c->first + k) * 9, c->data + (size_t) k * c->channels,
               sizeof(float) * (size_t) c->channels);
    r->imu_ch[i] = c->channels;
    r->imu_next[s][i] = need;
    r->imu_rows_total += c->count;
}

/* Feeds one message; 1 when request id ended. */
static int feed(cres_t *r, const char *id, const wsc_msg_t *m) {
    mdc_proto_smsg_t s;
    mdc_proto_err_t e;
    int ended = 0;
    if (m->opcode == WSC_BINARY) {
        if (mdc_proto_decode_bin(m->data, m->len, NULL, &s, &e) < 0) {
            r->frames_ok = 0;
            return 0;
        }
        if (s.type == MDC_PROTO_T_FRAMES && s.frames.handle == r->handle)
            r->n_binary++, take_frames(r, &s.frames);
        if (s.type == MDC_PROTO_T_IMU && s.imu.handle == r->handle) r->n_binary++, take_imu(r, &s.imu);
        mdc_proto_smsg_free(&s);
        return 0;
    }
    if (m->opcode != WSC_TEXT) return 0;
    if (mdc_proto_parse_server(m->data, m->len, NULL, &s, &e) < 0) {
        fprintf(stderr, "unparseable: %s\n", e.msg);
        r->frames_ok = 0;
        return 0;
    }
    switch (s.type) {
    case MDC_PROTO_T_ACCEPTED:
        if (strcmp(s.accepted.id, id) == 0)
            r->accepted = 1, r->handle = s.accepted.handle, r->accepted_frames = s.accepted.frames;
        break;
    case MDC_PROTO_T_PROGRESS:
        if (strcmp(s.progress.id, id) == 0) {
            r->n_progress++;
            r->frames_before_last_progress = r->next[0];
        }
        break;
    case MDC_PROTO_T_FRAMES:
        if (strcmp(s.frames.id, id) == 0) take_frames(r, &s.frames);
        break;
    case MDC_PROTO_T_IMU:
        if (strcmp(s.imu.id, id) == 0) take_imu(r, &s.imu);
        break;
    case MDC_PROTO_T_DONE:
        if (strcmp(s.done.id, id) == 0) {
            const mdc_proto_done_t *d = &s.done;
            r->done = 1;
            r->done_frames = d->frames;
            r->done_samples = d->samples;
            r->n_layout = d->n_layout < 128 ? d->n_layout : 128;
            for (int i = 0; i < r->n_layout; i++) r->layout[i] = d->layout[i];
            r->n_seams = d->n_seams < 128 ? d->n_seams : 128;
            for (int smp = 0; smp < d->samples && smp < MAX_S; smp++)
                for (int k = 0; k < r->n_seams; k++) {
                    const mdc_proto_seam_t *q = &d->seams[(size_t) smp * d->n_seams + k];
                    r->seams[smp][k][0] = q->pos, r->seams[smp][k][1] = q->vel,
                    r->seams[smp][k][2] = q->acc;
                }
            r->steps = d->steps;
            r->frames_sent = d->frames_sent;
            r->imu_sent = d->imu_sent;
            r->batch_mean = d->batch_mean;
            r->first_frame_ms = d->first_frame_ms;
            r->total_ms = d->total_ms;
            ended = 1;
        }
        break;
    case MDC_PROTO_T_ERROR:
        if (s.error.has_id && strcmp(s.error.id, id) == 0) {
            r->error = 1;
            snprintf(r->code, sizeof r->code, "%s", mdc_proto_code_name(s.error.code));
            snprintf(r->message, sizeof r->message, "%s", s.error.msg);
            ended = 1;
        }
        break;
    default: break;
    }
    mdc_proto_smsg_free(&s);
    if (ended) r->t_end = itest_now();
    return ended;
}

static int collect(wsc_t *c, const char *id, int timeout_ms, cres_t *r) {
    memset(r, 0, sizeof *r);
    r->frames_ok = 1;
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
        int ended = feed(r, id, &m);
        wsc_msg_free(&m);
        if (ended) return 0;
    }
}

/* Reads for ms milliseconds and counts messages about request `id` / handle. */
static int count_late(wsc_t *c, const char *id, uint32_t handle, int ms) {
    int n = 0;
    double end = itest_now() + ms * 1e-3;
    for (;;) {
        int left = (int) ((end - itest_now()) * 1e3);
        if (left <= 0) break;
        wsc_msg_t m;
        if (wsc_recv(c, left, &m) < 0) break;
        if (m.opcode == WSC_BINARY && m.len >= 12) {
            uint32_t h;
            memcpy(&h, m.data + 8, 4);
            n += h == handle;
        } else if (m.opcode == WSC_TEXT) {
            char pat[100];
            snprintf(pat, sizeof pat, "\"id\":\"%s\"", id);
            n += strstr(m.data, pat) != NULL;
        }
        wsc_msg_free(&m);
    }
    return n;
}

/* One request on connection c: sends json, collects into r. */
static int run_on(wsc_t *c, const char *id, const char *json, int timeout_ms, cres_t *r) {
    if (!json || wsc_send_text(c, json, -1) < 0) return -1;
    return collect(c, id, timeout_ms, r);
}

/* ------------------------------------------------------------------ offline reference */

/* The composition mdcd builds for `json`, from the same parse, run offline. */
static mdc_compose_t *offline(const mdc_engine_t *eng, const char *json, uint64_t seed,
                              mdc_motion_t ***inputs_out, int *n_out) {
    mdc_proto_msg_t msg;
    mdc_proto_err_t perr;
    mdc_proto_limits_t lim = mdc_proto_default_limits();
    lim.max_clips = 64;
    if (mdc_proto_parse_client(json, strlen(json), &lim, &msg, &perr) < 0) {
        fprintf(stderr, "offline parse: %s\n", perr.msg);
        return NULL;
    }
    const mdc_proto_request_t *q = &msg.req;
    const double mr = mdc_model_get_config(eng->model)->rate_hz;
    mdc_motion_t **in = calloc((size_t) q->n_clips, sizeof *in);
    mdc_compose_clip_t *clips = calloc((size_t) q->n_clips, sizeof *clips);
    for (int k = 0; k < q->n_clips; k++) {
        const mdc_proto_clip_t *cl = &q->clips[k];
        in[k] = mdc_motion_new(cl->n_frames, 17, cl->rate > 0 ? cl->rate : mr);
        memcpy(in[k]->pos, cl->frames, sizeof(float) * 51 * (size_t) cl->n_frames);
        clips[k] = (mdc_compose_clip_t){in[k], cl->trim_first, cl->trim_count};
    }
    mdc_compose_params_t p = mdc_compose_default_params();
    p.tp.n_samples = q->samples;
    p.tp.sample.steps = q->steps;
    p.tp.sample.seed = seed;
    p.place = q->place == MDC_PROTO_PLACE_NONE        ? MDC_PLACE_NONE
              : q->place == MDC_PROTO_PLACE_TRANSLATE ? MDC_PLACE_TRANSLATE
                                                      : MDC_PLACE_ALIGN;
    mdc_compose_t *c = NULL;
    mdc_error_t err = {{0}};
    int rc = mdc_compose_new(eng, clips, q->n_clips, q->gaps, &p, &c, &err);
    mdc_ctx_t *ctx = rc == 0 ? mdc_ctx_new(eng->model, (q->n_clips - 1) * q->samples) : NULL;
    if (rc == 0 && ctx) rc = mdc_compose_run(eng, ctx, c, NULL, NULL, NULL, &err);
    if (rc < 0) fprintf(stderr, "offline compose: %s\n", err.msg);
    mdc_ctx_free(ctx);
    *n_out = q->n_clips;
    *inputs_out = in;
    free(clips);
    mdc_proto_msg_free(&msg);
    if (rc < 0) {
        mdc_compose_free(c);
        return NULL;
    }
    return c;
}

/* The sensor mdcd builds for spec i of the request (scompose.c srv_imu_setup, sample smp). */
static void ref_sensor(const mdc_proto_imu_spec_t *sp, int smp, mdc_imu_sensor_t *s,
                       mdc_imu_params_t *p) {
    mdc_imu_sensor_init(s, sp->joint, NULL);
    snprintf(s->name, sizeof s->name, "%s", sp->name);
    mdc_imu_hw_preset(sp->preset, &s->hw, NULL);
    s->hw.temperature = sp->temperature;
    *p = mdc_imu_default_params();
    p->seed = sp->seed + 0xD1B54A32D192ED03ull * (uint64_t) smp;
    p->magnetometer = sp->mag;
}

/* ------------------------------------------------------------------ cases */

static void add_imu(cspec_t *sp, const char *joint, const char *preset, double rate, int mag,
                    uint64_t seed) {
    mdc_proto_imu_spec_t *s = &sp->imu[sp->n_imu++];
    *s = mdc_proto_imu_spec_defaults(mdc_proto_joint_index(joint));
    snprintf(s->preset, sizeof s->preset, "%s", preset);
    s->rate = rate;
    s->mag = mag;
    s->has_seed = 1;
    s->seed = seed;
}

static void test_three_clips(void) {
    cspec_t sp = spec_default(3, 60, 20);
    sp.frames[1] = 70, sp.first[1] = 10, sp.count[1] = 45; /* trimmed */
    sp.frames[2] = 50, sp.rate[2] = 30;                    /* resampled: 82 frames at 50 Hz */
    sp.gaps[0] = 20, sp.gaps[1] = 50; /* 1 and 2 windows: junction 0 finishes first */
    sp.samples = 2;
    sp.steps = 12;
    sp.seed = 11;
    sp.chunk = 16;
    add_imu(&sp, "l_wrist", "bmi160", 100, 0, 1234);
    add_imu(&sp, "pelvis", "ideal", 0, 1, 99);
    char *json = compose_json("three", &sp, NULL);
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    cres_t r;
    int rc = run_on(&c, "three", json, 30000, &r);
    T_CHECK(rc == 0 && r.done, "ended rc %d done %d: %s %s", rc, r.done, r.code, r.message);
    T_CHECK(r.frames_ok, "frames and imu in order, well-formed");
    T_CHECK(r.n_layout == 5, "layout has %d parts", r.n_layout);
    int sum = 0;
    for (int i = 0; i < r.n_layout; i++) sum += r.layout[i];
    T_CHECK(sum == r.done_frames && r.accepted_frames == sum, "sum(layout) %d, done.frames %d, "
            "accepted.frames %d", sum, r.done_frames, r.accepted_frames);
    for (int s = 0; s < 2; s++)
        T_CHECK(r.next[s] == sum, "sample %d: %d frames received, layout says %d", s, r.next[s], sum);
    T_CHECK(r.n_seams == 4 && r.done_samples == 2, "seams per sample %d, samples %d", r.n_seams,
            r.done_samples);
    T_CHECK(r.frames_sent == 2LL * sum, "done.counts.frames %lld", r.frames_sent);

    /* offline: the same request through core/compose.h */
    mdc_engine_t *eng = NULL;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_engine_load(g_model, &eng, &err) == 0, "engine: %s", err.msg);
    mdc_motion_t **in = NULL;
    int n_in = 0;
    mdc_compose_t *off = eng ? offline(eng, json, sp.seed, &in, &n_in) : NULL;
    T_CHECK(off != NULL, "offline composition");
    if (off && r.done) {
        int parts[8];
        int total = mdc_compose_layout(off, parts);
        T_CHECK(total == sum, "offline total %d, streamed %d", total, sum);
        for (int i = 0; i < 5; i++)
            T_CHECK(parts[i] == r.layout[i], "part %d: offline %d, streamed %d", i, parts[i],
                    r.layout[i]);
        for (int s = 0; s < 2 && total == sum; s++) {
            int at = 0, body_diff = 0;
            double worst_gap = 0;
            mdc_motion_t *res = NULL;
            mdc_compose_result(off, s, &res, &err);
            for (int i = 0; i < 5; i++) {
                size_t off_f = (size_t) at * 51, nf = (size_t) parts[i] * 51;
                if (i % 2 == 0) {
                    const mdc_motion_t *cl = mdc_compose_clip(off, i / 2);
                    body_diff += memcmp(r.seq[s] + off_f, cl->pos, sizeof(float) * nf) != 0;
                } else {
                    for (size_t k = 0; k < nf; k++)
                        worst_gap = fmax(worst_gap, fabs(r.seq[s][off_f + k] - res->pos[off_f + k]));
                }
                at += parts[i];
            }
            T_CHECK(body_diff == 0, "sample %d: %d clip bodies differ from mdc_compose_clip", s,
                    body_diff);
            T_CHECK(worst_gap <= 1e-4, "sample %d: generated frames differ from offline by %.3g m",
                    s, worst_gap);
            /* seams: what done reports, recomputed on the streamed sequence */
            mdc_motion_t view = {sum, 17, 50.0, r.seq[s]};
            mdc_seam_stats_t st[2];
            mdc_compose_seams(off, &view, st, &err);
            double wseam = 0;
            for (int j = 0; j < 2; j++)
                for (int e = 0; e < 2; e++) {
                    wseam = fmax(wseam, fabs(st[j].pos_jump[e] - r.seams[s][2 * j + e][0]));
                    wseam = fmax(wseam, fabs(st[j].vel_jump[e] - r.seams[s][2 * j + e][1]) * 1e-2);
                    wseam = fmax(wseam, fabs(st[j].acc_jump[e] - r.seams[s][2 * j + e][2]) * 1e-4);
                }
            T_CHECK(wseam <= 1e-6, "sample %d: seams differ from the streamed sequence's (%.3g)", s,
                    wseam);
            printf("  three: sample %d: %d frames (layout %d,%d,%d,%d,%d), bodies bit-identical, "
                   "generated worst diff vs offline %.2g m, seam pos %.3f/%.3f %.3f/%.3f m\n",
                   s, sum, parts[0], parts[1], parts[2], parts[3], parts[4], worst_gap,
                   r.seams[s][0][0], r.seams[s][1][0], r.seams[s][2][0], r.seams[s][3][0]);
            mdc_motion_free(res);
        }
    }
    /* IMU: streamed == mdc_imu_synth on the finished streamed sequence, bit for bit */
    for (int s = 0; s < 2 && r.done && sum > 0; s++) {
        mdc_motion_t whole = {sum, 17, 50.0, r.seq[s]};
        for (int i = 0; i < sp.n_imu; i++) {
            mdc_imu_sensor_t sen;
            mdc_imu_params_t ip;
            ref_sensor(&sp.imu[i], s, &sen, &ip);
            mdc_imu_output_t o;
            double rate = sp.imu[i].rate > 0 ? sp.imu[i].rate : 50.0;
            T_CHECK(mdc_imu_synth(&whole, &sen, 1, rate, &ip, &o, &err) == 0, "synth: %s", err.msg);
            int ch = sp.imu[i].mag ? 9 : 6, differ = 0, first_diff = -1;
            double worst = 0;
            T_CHECK(r.imu_next[s][i] == o.n_samples, "sample %d sensor %d: %d rows streamed, %d "
                    "expected", s, i, r.imu_next[s][i], o.n_samples);
            T_CHECK(r.imu_ch[i] == ch, "sensor %d channels %d", i, r.imu_ch[i]);
            for (int k = 0; k < o.n_samples && k < r.imu_next[s][i]; k++) {
                const float *a = r.imu[s][i] + (size_t) k * 9, *b = mdc_imu_at(&o, 0, k);
                if (memcmp(a, b, sizeof(float) * (size_t) ch)) {
                    differ++;
                    if (first_diff < 0) first_diff = k;
                    for (int q = 0; q < ch; q++) worst = fmax(worst, fabs(a[q] - b[q]));
                }
            }
            T_CHECK(differ == 0, "sample %d sensor %s: %d of %d IMU rows differ from mdc_imu_synth "
                    "on the whole sequence (first %d, worst %.3g)", s, sp.imu[i].name, differ,
                    o.n_samples, first_diff, worst);
            printf("  three: sample %d IMU %s (%s, %g Hz, %d ch): %d rows, all equal to "
                   "mdc_imu_synth of the whole sequence: %s\n",
                   s, sp.imu[i].name, sp.imu[i].preset, rate, ch, o.n_samples,
                   differ ? "NO" : "yes");
            mdc_imu_output_close(&o);
        }
    }
    T_CHECK(r.imu_before_last_frames > 0, "IMU streamed with the parts (%d rows before the last "
            "frames)", r.imu_before_last_frames);
    T_CHECK(r.imu_sent == r.imu_rows_total, "done.counts.imu %lld, received %lld", r.imu_sent,
            r.imu_rows_total);
    cres_free(&r);
    mdc_compose_free(off);
    for (int k = 0; k < n_in; k++) mdc_motion_free(in[k]);
    free(in);
    mdc_engine_free(eng);
    free(json);
    wsc_close(&c);
}

static void test_place(void) {
    cspec_t sp = spec_default(2, 30, 10);
    sp.binary = 1;
    char *json = compose_json("place-none", &sp, "\"place\":\"none\"");
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    cres_t r;
    T_CHECK(run_on(&c, "place-none", json, 20000, &r) == 0 && r.done, "none: %s %s", r.code,
            r.message);
    T_CHECK(r.n_binary > 0 && r.frames_ok, "binary frames %d", r.n_binary);
    mdc_proto_msg_t msg;
    mdc_proto_err_t perr;
    T_CHECK(mdc_proto_parse_client(json, strlen(json), NULL, &msg, &perr) == 0 &&
                msg.req.place == MDC_PROTO_PLACE_NONE,
            "place parsed: %s", perr.msg);
    if (r.done && r.next[0] == 70)
        T_CHECK(memcmp(r.seq[0] + 40 * 51, msg.req.clips[1].frames, sizeof(float) * 30 * 51) == 0,
                "place none: clip 1 streamed as given");
    mdc_proto_msg_free(&msg);
    cres_free(&r);
    free(json);
    json = compose_json("place-bad", &sp, "\"place\":\"sideways\"");
    T_CHECK(run_on(&c, "place-bad", json, 5000, &r) == 0 && r.error &&
                strcmp(r.code, "bad_field") == 0 && strstr(r.message, "place"),
            "place sideways -> %s %s", r.code, r.message);
    printf("  place: none keeps clip 1 bit for bit; 'sideways' -> %s: %s\n", r.code, r.message);
    free(json);
    wsc_close(&c);
}

static void test_fifty(void) {
    cspec_t sp = spec_default(50, 8, 10);
    sp.steps = 10;
    add_imu(&sp, "r_ankle", "ideal", 0, 0, 5);
    char *json = compose_json("fifty", &sp, NULL);
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    double t0 = itest_now();
    cres_t r;
    T_CHECK(run_on(&c, "fifty", json, 60000, &r) == 0 && r.done, "fifty: %s %s", r.code, r.message);
    double dt = itest_now() - t0;
    int want = 50 * 8 + 49 * 10;
    T_CHECK(r.done_frames == want && r.next[0] == want && r.n_layout == 99, "frames %d/%d, "
            "layout %d", r.done_frames, r.next[0], r.n_layout);
    T_CHECK(r.frames_ok, "in order");
    T_CHECK(dt < 30.0 * itest_scale(), "50 clips took %.1f s", dt);
    /* 49 rows over max_batch 32: two rounds of junctions, so frames before the last progress */
    T_CHECK(r.frames_before_last_progress > 8 && r.frames_before_last_progress < want,
            "frames streamed before the last progress: %d", r.frames_before_last_progress);
    T_CHECK(r.n_seams == 98, "seams %d", r.n_seams);
    printf("  fifty: 50 clips, 49 junctions, %d frames + %d IMU rows in %.2f s (first frame "
           "%.1f ms, mean batch %.1f, %d frames out before the last progress)\n",
           want, r.imu_next[0][0], dt, r.first_frame_ms, r.batch_mean,
           r.frames_before_last_progress);
    cres_free(&r);
    free(json);
    wsc_close(&c);
}

static void test_cancel_deadline(void) {
    cspec_t sp = spec_default(10, 20, 30);
    sp.steps = 1000;
    sp.samples = 2;
    add_imu(&sp, "head", "ideal", 0, 0, 1);
    char *json = compose_json("long", &sp, NULL);
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    wsc_send_text(&c, json, -1);
    /* wait for clip 0 and some progress, then cancel */
    cres_t r;
    memset(&r, 0, sizeof r);
    r.frames_ok = 1;
    double end = itest_now() + 10.0 * itest_scale();
    while (itest_now() < end && !(r.next[0] > 0 && r.n_progress >= 2)) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        feed(&r, "long", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(r.next[0] == 20 && r.n_progress >= 2, "clip 0 streamed (%d frames) before the "
            "junctions finished, %d progress", r.next[0], r.n_progress);
    /* status while clip 0 is out and the junctions run: "running", with its progress */
    wsc_send_text(&c, "{\"type\":\"status\",\"id\":\"long\"}", -1);
    int st_state = -1, st_step = -1, st_total = -1;
    end = itest_now() + 5.0 * itest_scale();
    while (itest_now() < end && st_state < 0) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        mdc_proto_smsg_t sm;
        mdc_proto_err_t e;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &sm, &e) == 0) {
            if (sm.type == MDC_PROTO_T_STATUS && sm.status.n_requests == 1)
                st_state = sm.status.requests[0].state, st_step = sm.status.requests[0].step,
                st_total = sm.status.requests[0].total;
            mdc_proto_smsg_free(&sm);
        }
        feed(&r, "long", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(st_state == MDC_PROTO_STATE_RUNNING && st_step > 0 && st_step < st_total,
            "status of a compose with clip 0 out: state %d, step %d of %d", st_state, st_step,
            st_total);
    double t0 = itest_now();
    wsc_send_text(&c, "{\"type\":\"cancel\",\"id\":\"long\"}", -1);
    int next0 = r.next[0];
    end = itest_now() + 10.0 * itest_scale();
    while (itest_now() < end && !r.error && !r.done) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        feed(&r, "long", &m);
        wsc_msg_free(&m);
    }
    double dt = itest_now() - t0;
    T_CHECK(r.error && strcmp(r.code, "cancelled") == 0, "cancel -> %s (done %d)", r.code, r.done);
    T_CHECK(dt < 2.0 * itest_scale(), "cancel took %.2f s", dt);
    int late = count_late(&c, "long", r.handle, 300);
    T_CHECK(late == 0, "%d messages after the cancel's error", late);
    printf("  cancel: status 'running' at step %d/%d with clip 0 out; %d frames streamed "
           "before, ended `cancelled` %.0f ms after cancel, %d messages after\n",
           st_step, st_total, next0, dt * 1e3, late);
    free(json);
    cres_free(&r);

    sp.deadline_ms = 400;
    json = compose_json("late", &sp, NULL);
    t0 = itest_now();
    T_CHECK(run_on(&c, "late", json, 10000, &r) == 0 && r.error && strcmp(r.code, "deadline") == 0,
            "deadline -> %s %s", r.code, r.message);
    printf("  deadline: 400 ms -> `deadline` after %.0f ms\n", (itest_now() - t0) * 1e3);
    cres_free(&r);
    free(json);
    wsc_close(&c);
}

/* Replaces the first occurrence of `from` in s (malloc'd) by `to`. */
static char *replace1(const char *s, const char *from, const char *to) {
    const char *p = strstr(s, from);
    if (!p) return strdup(s);
    size_t n = strlen(s) - strlen(from) + strlen(to) + 1;
    char *o = malloc(n);
    snprintf(o, n, "%.*s%s%s", (int) (p - s), s, to, p + strlen(from));
    return o;
}

/* A cJSON edit of a valid compose: fn changes the tree. */
static char *edit_json(const char *json, void (*fn)(cJSON *)) {
    cJSON *root = cJSON_Parse(json);
    fn(root);
    char *s = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    return s;
}

static void drop_joint(cJSON *root) { /* clip 1, frame 0: 16 joints */
    cJSON *f = cJSON_GetArrayItem(cJSON_GetObjectItem(cJSON_GetArrayItem(
                                      cJSON_GetObjectItem(root, "clips"), 1), "frames"), 0);
    cJSON_DeleteItemFromArray(f, 16);
}

static void mark_value(cJSON *root) { /* clip 2, frame 3, joint 5, y := 12345.5 */
    cJSON *f = cJSON_GetArrayItem(cJSON_GetObjectItem(cJSON_GetArrayItem(
                                      cJSON_GetObjectItem(root, "clips"), 2), "frames"), 3);
    cJSON_ReplaceItemInArray(cJSON_GetArrayItem(f, 5), 1, cJSON_CreateNumber(12345.5));
}

static void bad_trim(cJSON *root) { /* clip 1 first beyond its 12 frames */
    cJSON *c = cJSON_GetArrayItem(cJSON_GetObjectItem(root, "clips"), 1);
    cJSON_DeleteItemFromObject(c, "first");
    cJSON_DeleteItemFromObject(c, "count");
    cJSON_AddNumberToObject(c, "first", 15);
}

static void big_gap(cJSON *root) {
    cJSON_ReplaceItemInArray(cJSON_GetObjectItem(root, "gaps"), 1, cJSON_CreateNumber(1001));
}

static void test_bad_inputs(void) {
    cspec_t sp = spec_default(3, 12, 8);
    char *ok = compose_json("bad", &sp, NULL);
    cspec_t sshort = sp;
    sshort.frames[2] = 2; /* the model needs 3 frames after each gap (t_fut) */
    char *cases[7];
    const char *want_code[7] = {"bad_field", "not_finite", "out_of_range", "out_of_range",
                                "unsupported", "too_large", "bad_field"};
    const char *want_text[7] = {"clips[1]", "clips[2]", "clips[1]", "gaps[1]", "clip 2",
                                "clips", "place"};
    cases[0] = edit_json(ok, drop_joint);
    char *marked = edit_json(ok, mark_value);
    cases[1] = replace1(marked, "12345.5", "NaN");
    free(marked);
    cases[2] = edit_json(ok, bad_trim);
    cases[3] = edit_json(ok, big_gap);
    cases[4] = compose_json("bad", &sshort, NULL);
    cspec_t many = spec_default(61, 6, 5); /* over --max_clips 60 */
    cases[5] = compose_json("bad", &many, NULL);
    /* `place` belongs to compose only */
    cases[6] = strdup("{\"type\":\"complete\",\"id\":\"bad\",\"gap\":5,\"place\":\"none\","
                      "\"clip_a\":{\"frames\":[]},\"clip_b\":{\"frames\":[]}}");
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    for (int i = 0; i < 7; i++) {
        cres_t r;
        int rc = run_on(&c, "bad", cases[i], 10000, &r);
        T_CHECK(rc == 0 && r.error && strcmp(r.code, want_code[i]) == 0 &&
                    strstr(r.message, want_text[i]),
                "case %d: %s '%s' (wanted %s naming %s)", i, r.code, r.message, want_code[i],
                want_text[i]);
        printf("  bad input %d -> %s: %s\n", i, r.code, r.message);
        cres_free(&r);
        free(cases[i]);
    }
    /* duplicate_id while one runs, then the connection still serves a compose */
    cspec_t slow = spec_default(4, 12, 8);
    slow.steps = 1000;
    char *lj = compose_json("dup", &slow, NULL);
    wsc_send_text(&c, lj, -1);
    cres_t r2;
    T_CHECK(run_on(&c, "dup", lj, 5000, &r2) == 0 && r2.error &&
                strcmp(r2.code, "duplicate_id") == 0,
            "second 'dup' -> %s", r2.code);
    wsc_send_text(&c, "{\"type\":\"cancel\",\"id\":\"dup\"}", -1);
    cres_t r3;
    collect(&c, "dup", 10000, &r3);
    T_CHECK(r3.error && strcmp(r3.code, "cancelled") == 0, "dup cancelled: %s", r3.code);
    free(lj);
    cres_free(&r3);
    cres_free(&r2);
    cres_t r;
    T_CHECK(run_on(&c, "bad", ok, 20000, &r) == 0 && r.done, "valid compose after the errors: %s %s",
            r.code, r.message);
    cres_free(&r);
    free(ok);
    wsc_close(&c);
}

static void test_with_complete(void) {
    cspec_t sp = spec_default(40, 10, 12); /* 39 rows: more than max_batch 32 */
    sp.steps = 60;
    char *json = compose_json("big", &sp, NULL);
    wsc_t a, b;
    T_CHECK(wsc_connect(&a, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect a");
    T_CHECK(wsc_connect(&b, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect b");
    wsc_send_text(&a, json, -1);
    itest_sleep_ms(100);
    itest_opt_t o = itest_default_opt();
    o.steps = 20;
    o.samples = 2;
    char *cj = itest_request_json("small", &o);
    wsc_send_text(&b, cj, -1);
    itest_result_t rc;
    T_CHECK(itest_collect(&b, "small", 30000, &rc) == 0 && rc.done, "complete: %s", rc.code);
    double t_complete = itest_now();
    cres_t rb;
    T_CHECK(collect(&a, "big", 60000, &rb) == 0 && rb.done, "compose: %s %s", rb.code, rb.message);
    T_CHECK(rc.t_end < rb.t_end, "the complete finished first (%.3f s before the compose)",
            rb.t_end - rc.t_end);
    T_CHECK(rc.d.batch_mean > 2.0, "complete shared its batches (mean %.1f)", rc.d.batch_mean);
    printf("  compose (39 junctions) + complete at once: complete done %.2f s before the "
           "compose; complete mean batch %.1f, compose mean batch %.1f\n",
           rb.t_end - t_complete, rc.d.batch_mean, rb.batch_mean);
    itest_result_free(&rc);
    cres_free(&rb);
    free(cj);
    free(json);
    wsc_close(&a);
    wsc_close(&b);
}

/* A second daemon with one queue slot and one row per batch: a running compose, a queued one,
 * then `busy`; and its max_frames (20) applied to every clip of a compose. */
static void test_busy_and_max_frames(void) {
    mdcd_t d;
    const char *extra[] = {"--workers", "1", "--queue_size", "1", "--max_batch", "1",
                           "--max_samples", "1", "--max_frames", "20", NULL};
    T_CHECK(mdcd_start(&d, g_dir, g_model, extra) == 0, "second mdcd");
    wsc_t c;
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    cspec_t sp = spec_default(3, 12, 8);
    sp.steps = 1000;
    char *a = compose_json("q-1", &sp, NULL), *b = compose_json("q-2", &sp, NULL),
         *x = compose_json("q-3", &sp, NULL);
    cspec_t big = spec_default(3, 12, 8);
    big.frames[1] = 25;
    char *y = compose_json("q-4", &big, NULL);
    wsc_send_text(&c, a, -1);
    /* q-1 must be running (admitted) before q-2 takes the one queue slot */
    cres_t r1;
    memset(&r1, 0, sizeof r1);
    double end = itest_now() + 5.0 * itest_scale();
    while (itest_now() < end && r1.next[0] == 0) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        feed(&r1, "q-1", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(r1.accepted && r1.next[0] > 0, "q-1 running (clip 0 streamed: %d frames)", r1.next[0]);
    wsc_send_text(&c, b, -1);
    cres_t r3, r4;
    T_CHECK(run_on(&c, "q-3", x, 5000, &r3) == 0 && r3.error && strcmp(r3.code, "busy") == 0,
            "third compose -> %s (%s)", r3.code, r3.message);
    T_CHECK(run_on(&c, "q-4", y, 5000, &r4) == 0 && r4.error &&
                strcmp(r4.code, "too_large") == 0 && strstr(r4.message, "clips[1]"),
            "a 25-frame clip over max_frames 20 -> %s (%s)", r4.code, r4.message);
    printf("  busy: %s; max_frames: %s\n", r3.message, r4.message);
    wsc_send_text(&c, "{\"type\":\"cancel\",\"id\":\"q-1\"}", -1);
    wsc_send_text(&c, "{\"type\":\"cancel\",\"id\":\"q-2\"}", -1);
    cres_free(&r1);
    cres_free(&r3);
    cres_free(&r4);
    free(a), free(b), free(x), free(y);
    wsc_close(&c);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_slow_model(g_dir, g_model, sizeof g_model) < 0) {
        fprintf(stderr, "could not write the model\n");
        return 1;
    }
    const char *extra[] = {"--workers", "1", "--progress_every", "3", "--max_clips", "60", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    printf("mdcd pid %d on port %d (log %s)\n", (int) g_d.pid, g_d.port, g_d.log);
    T_RUN(test_three_clips);
    T_RUN(test_place);
    T_RUN(test_fifty);
    T_RUN(test_cancel_deadline);
    T_RUN(test_bad_inputs);
    T_RUN(test_with_complete);
    T_RUN(test_busy_and_max_frames);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    return T_DONE();
}
