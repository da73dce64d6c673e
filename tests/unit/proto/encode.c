/*
 * Tests proto/encode.c with proto/parse_server.c and parse_client.c: every encoder produces
 * JSON that parses back (server messages with mdc_proto_parse_server, requests with
 * mdc_proto_parse_client) to the same values, floats bit for bit; encoders refuse values the
 * protocol cannot carry and leave no half message; the buffer keeps its headroom.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "proto_internal.h" /* mdc__w_float, the float formatter under test */
#include "testutil.h"

static uint64_t rs = 0x9e3779b97f4a7c15ull;
static uint32_t rnd(void) {
    rs ^= rs << 13, rs ^= rs >> 7, rs ^= rs << 17;
    return (uint32_t) (rs >> 11);
}
/* A float from random bits (any finite value, subnormals and -0 included), or a "typical"
 * coordinate; |v| <= maxabs. */
static float rnd_float(double maxabs) {
    for (;;) {
        uint32_t u = rnd();
        float f;
        if (u % 4 == 0) {
            f = (float) ((rnd() / 4294967296.0 - 0.5) * 2 * maxabs);
        } else {
            memcpy(&f, &u, 4);
        }
        if (isfinite(f) && fabsf(f) <= maxabs) return f;
    }
}

static int parse_s(const mdc_proto_buf_t *b, mdc_proto_smsg_t *m, mdc_proto_err_t *e) {
    /* the buffer holds a NUL after the text but len excludes it */
    if (b->data[b->len] != '\0') return -100;
    return mdc_proto_parse_server(b->data, b->len, NULL, m, e);
}

static void test_hello_reply(void) {
    mdc_proto_hello_reply_t h;
    memset(&h, 0, sizeof h);
    snprintf(h.server, sizeof h.server, "mdcd/0.1.0");
    h.rate = 50;
    snprintf(h.model.name, sizeof h.model.name, "mdcnet-h36m");
    h.model.window = 125, h.model.coefs = 20, h.model.features = 51, h.model.blocks = 4;
    h.model.latent = 512, h.model.heads = 8, h.model.params = 16838704, h.model.his = 25;
    h.model.fut = 10, h.model.diffusion_steps = 1000;
    snprintf(h.model.schedule, sizeof h.model.schedule, "cosine");
    h.limits = mdc_proto_default_limits();
    h.limits.queue_size = 77;
    h.limits.min_rate = 0.5;
    h.n_presets = 3;
    snprintf(h.presets[0], sizeof h.presets[0], "ideal");
    snprintf(h.presets[1], sizeof h.presets[1], "bmi160");
    snprintf(h.presets[2], sizeof h.presets[2], "mpu6050");
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 16);
    int rc = mdc_proto_encode_hello(&b, &h);
    T_CHECK(rc == 0, "rc %d", rc);
    printf("  %s\n", b.data);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_HELLO, "rc %d: %s", rc, e.msg);
    const mdc_proto_hello_reply_t *g = &m.hello;
    T_CHECK(strcmp(g->server, "mdcd/0.1.0") == 0 && g->version == MDC_PROTO_VERSION &&
                g->rate == 50,
            "server %s version %d rate %g", g->server, g->version, g->rate);
    T_CHECK(g->model.params == 16838704 && g->model.window == 125 && g->model.fut == 10 &&
                strcmp(g->model.schedule, "cosine") == 0 &&
                strcmp(g->model.name, "mdcnet-h36m") == 0,
            "model");
    T_CHECK(memcmp(&g->limits, &h.limits, sizeof h.limits) == 0, "limits differ");
    T_CHECK(g->n_presets == 3 && strcmp(g->presets[2], "mpu6050") == 0, "presets %d", g->n_presets);
    T_CHECK(strstr(b.data, "\"joints\":[\"pelvis\",\"r_hip\"") != NULL &&
                strstr(b.data, "\"parents\":[-1,0,1,2,0,4,5,0,7,8,9,8,11,12,8,14,15]") != NULL,
            "skeleton in the hello");
    mdc_proto_smsg_free(&m);
    /* a client refuses a hello whose skeleton is not the protocol's */
    char *p = strstr(b.data, "\"r_hip\"");
    memcpy(p, "\"R_hip\"", 7);
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == MDC_PROTO_EBAD_FIELD && strcmp(e.path, "hello.skeleton.joints[1]") == 0,
            "rc %d path %s", rc, e.path);
    mdc_proto_buf_free(&b);
}

static void test_small_messages(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    uint64_t seeds[] = {0, 7, 9007199254740991ull, 9007199254740992ull, UINT64_MAX};
    for (size_t i = 0; i < sizeof seeds / sizeof seeds[0]; i++) {
        mdc_proto_accepted_t a = {
            .handle = 4000000000u, .position = 3, .seed = seeds[i], .frames = 140, .rate = 50};
        snprintf(a.id, sizeof a.id, "req-%zu", i);
        int rc = mdc_proto_encode_accepted(&b, &a);
        T_CHECK(rc == 0, "rc %d", rc);
        rc = parse_s(&b, &m, &e);
        T_CHECK(rc == 0 && m.type == MDC_PROTO_T_ACCEPTED, "rc %d: %s", rc, e.msg);
        const mdc_proto_accepted_t *g = &m.accepted;
        T_CHECK(strcmp(g->id, a.id) == 0 && g->handle == a.handle && g->position == 3 &&
                    g->seed == a.seed && g->frames == 140 && g->rate == 50,
                "accepted differs: %s", b.data);
        if (i == 4) printf("  %s\n", b.data);
        mdc_proto_smsg_free(&m);
    }
    mdc_proto_progress_t p = {.step = 10, .total = 100};
    snprintf(p.id, sizeof p.id, "r1");
    T_CHECK(mdc_proto_encode_progress(&b, &p) == 0, "progress");
    T_CHECK(parse_s(&b, &m, &e) == 0 && m.type == MDC_PROTO_T_PROGRESS &&
                strcmp(m.progress.id, "r1") == 0 && m.progress.step == 10 &&
                m.progress.total == 100,
            "progress: %s", e.msg);
    printf("  %s\n", b.data);
    mdc_proto_smsg_free(&m);

    mdc_proto_req_state_t rq[2] = {
        {.handle = 1,
         .state = MDC_PROTO_STATE_RUNNING,
         .position = -1,
         .step = 5,
         .total = 50,
         .age_ms = 12.25},
        {.handle = 2, .state = MDC_PROTO_STATE_QUEUED, .position = 0, .age_ms = 1.0 / 3}};
    snprintf(rq[0].id, sizeof rq[0].id, "a");
    snprintf(rq[1].id, sizeof rq[1].id, "b");
    mdc_proto_status_reply_t st = {.queue_depth = 1,
                                   .queue_size = 64,
                                   .active = 1,
                                   .workers = 2,
                                   .connections = 3,
                                   .draining = 1,
                                   .n_requests = 2,
                                   .requests = rq};
    T_CHECK(mdc_proto_encode_status(&b, &st) == 0, "status");
    printf("  %s\n", b.data);
    int rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_STATUS && m.status.n_requests == 2, "rc %d %s", rc,
            e.msg);
    if (rc == 0) {
        for (int i = 0; i < 2; i++) {
            const mdc_proto_req_state_t *x = &m.status.requests[i], *y = &rq[i];
            T_CHECK(strcmp(x->id, y->id) == 0 && x->handle == y->handle && x->state == y->state &&
                        x->position == y->position && x->step == y->step && x->total == y->total &&
                        x->age_ms == y->age_ms,
                    "request %d differs", i);
        }
        T_CHECK(m.status.draining == 1 && m.status.workers == 2 && m.status.connections == 3,
                "status fields");
    }
    mdc_proto_smsg_free(&m);
    mdc_proto_buf_free(&b);
}

static void test_frames_imu(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 10);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    enum { N = 40 };
    static float fr[N * 17 * 3], im[N * 9];
    for (size_t i = 0; i < sizeof fr / sizeof fr[0]; i++) fr[i] = rnd_float(3e38);
    fr[0] = -0.0f;
    fr[1] = 1e-45f;         /* smallest subnormal */
    fr[2] = 3.40282347e38f; /* FLT_MAX */
    for (size_t i = 0; i < sizeof im / sizeof im[0]; i++) im[i] = rnd_float(1e6);
    mdc_proto_frames_t f = {
        .handle = 9, .sample = 2, .first = 100, .count = N, .rate = 50, .data = fr};
    snprintf(f.id, sizeof f.id, "r1");
    int rc = mdc_proto_encode_frames(&b, &f);
    T_CHECK(rc == 0, "rc %d", rc);
    printf("  frames: %d frames -> %zu bytes of JSON (%.1f bytes per value)\n", N, b.len,
           (double) b.len / (N * 51));
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_FRAMES, "rc %d: %s", rc, e.msg);
    if (rc == 0) {
        int bad = 0;
        for (int i = 0; i < N * 51; i++) {
            uint32_t x, y;
            memcpy(&x, &fr[i], 4);
            memcpy(&y, &m.frames.data[i], 4);
            bad += x != y;
        }
        printf("  frames JSON round trip: %d of %d floats differ in their bits\n", bad, N * 51);
        T_CHECK(bad == 0, "%d floats differ", bad);
        T_CHECK(m.frames.first == 100 && m.frames.count == N && m.frames.sample == 2 &&
                    m.frames.handle == 9 && m.frames.rate == 50 && strcmp(m.frames.id, "r1") == 0,
                "frames header");
    }
    mdc_proto_smsg_free(&m);
    for (int ch = 6; ch <= 9; ch += 3) {
        mdc_proto_imu_chunk_t c = {.handle = 9,
                                   .sample = 0,
                                   .sensor = 1,
                                   .first = 7,
                                   .count = N,
                                   .channels = ch,
                                   .rate = 100,
                                   .data = im};
        snprintf(c.id, sizeof c.id, "r1");
        snprintf(c.name, sizeof c.name, "l_wrist");
        rc = mdc_proto_encode_imu(&b, &c);
        T_CHECK(rc == 0, "rc %d", rc);
        rc = parse_s(&b, &m, &e);
        T_CHECK(rc == 0 && m.type == MDC_PROTO_T_IMU && m.imu.channels == ch, "rc %d: %s", rc,
                e.msg);
        if (rc == 0) {
            T_CHECK(memcmp(m.imu.data, im, (size_t) N * ch * 4) == 0, "imu data differs");
            T_CHECK(strcmp(m.imu.name, "l_wrist") == 0 && m.imu.sensor == 1 && m.imu.first == 7,
                    "imu header");
        }
        mdc_proto_smsg_free(&m);
    }
    /* a frames message whose count disagrees with its array is refused */
    float two[2 * 51] = {0};
    mdc_proto_frames_t f2 = {.count = 2, .rate = 50, .data = two};
    snprintf(f2.id, sizeof f2.id, "r1");
    mdc_proto_encode_frames(&b, &f2);
    char *p = strstr(b.data, "\"count\":2");
    p[8] = '3';
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == MDC_PROTO_EBAD_FIELD && strstr(e.msg, "2 rows, but \"count\" says 3"),
            "rc %d: %s", rc, e.msg);
    mdc_proto_buf_free(&b);
}

static void test_done(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int layout[3] = {25, 90, 10};
    mdc_proto_seam_t seams[4] = {
        {0.01, 0.2, 3.5}, {0.02, 0.25, 1e-9}, {0, 0, 0}, {1.0 / 3, 2.0 / 3, 1e300}};
    mdc_proto_done_t d = {.handle = 3,
                          .samples = 2,
                          .frames = 125,
                          .rate = 50,
                          .n_layout = 3,
                          .layout = layout,
                          .queue_ms = 1.5,
                          .first_frame_ms = 80.25,
                          .compute_ms = 700,
                          .total_ms = 702.125,
                          .n_seams = 2,
                          .seams = seams,
                          .steps = 200,
                          .frames_sent = 250,
                          .imu_sent = 1000,
                          .batch_mean = 7.5};
    snprintf(d.id, sizeof d.id, "r1");
    int rc = mdc_proto_encode_done(&b, &d);
    T_CHECK(rc == 0, "rc %d", rc);
    printf("  %s\n", b.data);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_DONE, "rc %d: %s", rc, e.msg);
    if (rc == 0) {
        const mdc_proto_done_t *g = &m.done;
        T_CHECK(g->n_layout == 3 && memcmp(g->layout, layout, sizeof layout) == 0, "layout");
        T_CHECK(g->n_seams == 2 && memcmp(g->seams, seams, sizeof seams) == 0, "seams");
        T_CHECK(g->queue_ms == 1.5 && g->first_frame_ms == 80.25 && g->compute_ms == 700 &&
                    g->total_ms == 702.125,
                "timings");
        T_CHECK(g->steps == 200 && g->frames_sent == 250 && g->imu_sent == 1000 &&
                    g->batch_mean == 7.5 && g->samples == 2 && g->frames == 125,
                "counts");
    }
    mdc_proto_smsg_free(&m);
    seams[1].vel = NAN;
    rc = mdc_proto_encode_done(&b, &d);
    T_CHECK(rc == MDC_PROTO_ENOT_FINITE && b.len == 0, "NaN seam: rc %d len %zu", rc, b.len);
    mdc_proto_buf_free(&b);
}

/* quality.feet (minor 4): encoded per sample, parsed back, absent when NULL, NaN refused. */
static void test_done_feet(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int layout[3] = {20, 30, 15};
    mdc_proto_seam_t seams[4] = {{0.01, 0.2, 3.5}, {0.02, 0.25, 1}, {0, 0, 0}, {0.5, 1, 2}};
    mdc_proto_feet_t feet[2] = {{0.0125, 0.25, 0.5}, {0, 0, 1.0 / 3}};
    mdc_proto_done_t d = {.handle = 1, .samples = 2, .frames = 65, .rate = 50, .n_layout = 3,
                          .layout = layout, .n_seams = 2, .seams = seams, .feet = feet};
    snprintf(d.id, sizeof d.id, "f1");
    int rc = mdc_proto_encode_done(&b, &d);
    T_CHECK(rc == 0 && strstr((const char *) b.data, "\"feet\":[{\"floor_depth\":0.0125"),
            "rc %d: %s", rc, b.data);
    printf("  %s\n", b.data);
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && m.type == MDC_PROTO_T_DONE, "rc %d: %s", rc, e.msg);
    if (rc == 0)
        T_CHECK(m.done.feet && memcmp(m.done.feet, feet, sizeof feet) == 0, "feet round trip");
    mdc_proto_smsg_free(&m);
    d.feet = NULL;
    rc = mdc_proto_encode_done(&b, &d);
    T_CHECK(rc == 0 && !strstr((const char *) b.data, "feet"), "no feet when NULL: %s", b.data);
    rc = parse_s(&b, &m, &e);
    T_CHECK(rc == 0 && !m.done.feet, "parsed without feet: rc %d", rc);
    mdc_proto_smsg_free(&m);
    d.feet = feet;
    feet[1].skating = NAN;
    rc = mdc_proto_encode_done(&b, &d);
    T_CHECK(rc == MDC_PROTO_ENOT_FINITE && b.len == 0, "NaN skating: rc %d len %zu", rc, b.len);
    mdc_proto_buf_free(&b);
}

static void test_errors_roundtrip(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int n = 0;
    for (int code = 0; code > -MDC_PROTO_CODE_COUNT; code--) {
        mdc_proto_err_t e;
        memset(&e, 0, sizeof e);
        mdc_proto_err_set(&e, code, code % 2 ? "r1" : NULL, "line \"%d\"\n\ttab \\ \xc3\xa9 \xff",
                          code);
        int rc = mdc_proto_encode_error(&b, &e);
        T_CHECK(rc == 0, "rc %d", rc);
        mdc_proto_smsg_t m;
        mdc_proto_err_t pe;
        rc = parse_s(&b, &m, &pe);
        T_CHECK(rc == 0 && m.type == MDC_PROTO_T_ERROR, "rc %d: %s (%s)", rc, pe.msg, b.data);
        T_CHECK(m.error.code == code, "code %d -> %d (%s)", code, m.error.code, b.data);
        T_CHECK(strcmp(mdc_proto_code_name(code), mdc_proto_code_name(m.error.code)) == 0, "name");
        T_CHECK(m.error.has_id == (code % 2 != 0), "has_id %d for %d", m.error.has_id, code);
        /* the invalid byte \xff became '?', everything else survived */
        char want[128];
        snprintf(want, sizeof want, "line \"%d\"\n\ttab \\ \xc3\xa9 ?", code);
        T_CHECK(strcmp(m.error.msg, want) == 0, "msg '%s'", m.error.msg);
        T_CHECK(mdc_proto_code_parse(mdc_proto_code_name(code)) == code, "parse %d", code);
        if (code == MDC_PROTO_EBUSY) printf("  %s\n", b.data);
        mdc_proto_smsg_free(&m);
        n++;
    }
    printf("  %d error codes encoded and decoded\n", n);
    T_CHECK(n == MDC_PROTO_CODE_COUNT, "n %d", n);
    T_CHECK(strcmp(mdc_proto_code_name(-999), "internal") == 0, "unknown code name");
    T_CHECK(mdc_proto_code_parse("nope") == 1, "unknown wire name");
    /* a newer server's unknown code reads as internal, message kept */
    const char *s = "{\"type\":\"error\",\"id\":null,\"code\":\"quota\",\"message\":\"m\"}";
    mdc_proto_smsg_t m;
    mdc_proto_err_t pe;
    int rc = mdc_proto_parse_server(s, strlen(s), NULL, &m, &pe);
    T_CHECK(rc == 0 && m.error.code == MDC_PROTO_EINTERNAL && !m.error.has_id, "rc %d", rc);
    mdc_proto_buf_free(&b);
}

static void test_request_roundtrip(void) {
    mdc_proto_limits_t lim = mdc_proto_default_limits();
    for (int type = MDC_PROTO_T_COMPLETE; type <= MDC_PROTO_T_COMPOSE; type++) {
        mdc_proto_request_t r = mdc_proto_request_defaults(&lim);
        int nc = type == MDC_PROTO_T_COMPLETE ? 2 : 5;
        mdc_proto_clip_t clips[5];
        int gaps[4] = {90, 1, 1000, 45};
        memset(clips, 0, sizeof clips);
        for (int c = 0; c < nc; c++) {
            clips[c].n_frames = 3 + c * 7;
            clips[c].frames = malloc((size_t) clips[c].n_frames * 51 * sizeof(float));
            for (int i = 0; i < clips[c].n_frames * 51; i++)
                clips[c].frames[i] = rnd_float(lim.max_coord);
            clips[c].rate = c ? 29.97 : 0;
            clips[c].trim_first = c == 1 ? 2 : 0;
            clips[c].trim_count = c == 1 ? 5 : clips[c].n_frames;
        }
        mdc_proto_imu_spec_t imu[3] = {mdc_proto_imu_spec_defaults(13),
                                       mdc_proto_imu_spec_defaults(0),
                                       mdc_proto_imu_spec_defaults(16)};
        imu[1].rate = 100, imu[1].mag = 1, imu[1].has_seed = 1, imu[1].seed = UINT64_MAX - 1;
        imu[1].offset[1] = 0.125f, imu[1].segment = 2, imu[1].temperature = 40;
        imu[1].free_accel = 1, imu[1].acc_range_g = 16, imu[1].gyro_range_dps = 2000;
        snprintf(imu[1].name, sizeof imu[1].name, "hip.2");
        snprintf(imu[2].preset, sizeof imu[2].preset, "lsm6dsox");
        r.n_clips = nc, r.clips = clips, r.n_gaps = nc - 1, r.gaps = gaps;
        r.samples = 3, r.steps = 37, r.eta = 0.1, r.has_seed = 1, r.seed = 123456789;
        r.sampler = MDC_PROTO_SAMPLER_DDPM, r.padding = MDC_PROTO_PAD_REPEAT;
        r.context_a = 20, r.context_b = 5, r.deadline_ms = 1234.5;
        r.encoding = MDC_PROTO_ENC_BINARY, r.chunk = 17, r.n_imu = 3, r.imu = imu;
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        int rc = mdc_proto_encode_request(&b, type, "rt-1", &r);
        T_CHECK(rc == 0, "rc %d", rc);
        mdc_proto_msg_t m;
        mdc_proto_err_t e;
        rc = mdc_proto_parse_client(b.data, b.len, &lim, &m, &e);
        T_CHECK(rc == 0 && m.type == type && strcmp(m.id, "rt-1") == 0, "rc %d: %s", rc, e.msg);
        if (rc == 0) {
            const mdc_proto_request_t *g = &m.req;
            T_CHECK(g->n_clips == nc && g->n_gaps == nc - 1, "clips %d", g->n_clips);
            int bad = 0;
            for (int c = 0; c < nc && c < g->n_clips; c++) {
                bad += g->clips[c].n_frames != clips[c].n_frames ||
                       memcmp(g->clips[c].frames, clips[c].frames,
                              (size_t) clips[c].n_frames * 51 * 4) != 0 ||
                       g->clips[c].rate != clips[c].rate ||
                       g->clips[c].trim_first != clips[c].trim_first ||
                       g->clips[c].trim_count != clips[c].trim_count;
                if (c < nc - 1) bad += g->gaps[c] != gaps[c];
            }
            T_CHECK(bad == 0, "%d clips/gaps differ", bad);
            T_CHECK(g->samples == 3 && g->steps == 37 && g->eta == 0.1 && g->seed == 123456789 &&
                        g->sampler == r.sampler && g->padding == r.padding && g->context_a == 20 &&
                        g->context_b == 5 && g->deadline_ms == 1234.5 &&
                        g->encoding == r.encoding && g->chunk == 17,
                    "scalars");
            T_CHECK(g->n_imu == 3, "imu %d", g->n_imu);
            for (int i = 0; i < 3 && i < g->n_imu; i++)
                T_CHECK(memcmp(&g->imu[i], &imu[i], sizeof imu[i]) == 0, "imu %d differs", i);
        }
        printf("  %s with %d clips: %zu bytes, parses back equal\n", mdc_proto_type_name(type), nc,
               b.len);
        mdc_proto_msg_free(&m);
        /* refusals: NaN frame, bad id; the buffer is left empty */
        clips[0].frames[5] = NAN;
        rc = mdc_proto_encode_request(&b, type, "rt-1", &r);
        T_CHECK(rc == MDC_PROTO_ENOT_FINITE && b.len == 0, "NaN: rc %d", rc);
        clips[0].frames[5] = 0;
        rc = mdc_proto_encode_request(&b, type, "bad id", &r);
        T_CHECK(rc == MDC_PROTO_ERANGE && b.len == 0, "bad id: rc %d", rc);
        for (int c = 0; c < nc; c++) free(clips[c].frames);
        mdc_proto_buf_free(&b);
    }
}

static void test_client_small(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    mdc_proto_msg_t m;
    mdc_proto_err_t e;
    mdc_proto_hello_t h = {.version = 1, .minor = 0};
    snprintf(h.client, sizeof h.client, "mdc-load/0.1");
    T_CHECK(mdc_proto_encode_hello_c(&b, &h) == 0, "hello");
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m, &e) == 0 &&
                m.type == MDC_PROTO_T_HELLO && strcmp(m.hello.client, "mdc-load/0.1") == 0,
            "hello: %s", e.msg);
    T_CHECK(mdc_proto_encode_cancel(&b, "x1") == 0, "cancel");
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m, &e) == 0 &&
                m.type == MDC_PROTO_T_CANCEL && strcmp(m.id, "x1") == 0,
            "cancel");
    T_CHECK(mdc_proto_encode_status_c(&b, NULL) == 0, "status");
    T_CHECK(mdc_proto_parse_client(b.data, b.len, NULL, &m, &e) == 0 &&
                m.type == MDC_PROTO_T_STATUS && m.id[0] == 0,
            "status");
    T_CHECK(mdc_proto_encode_cancel(&b, "") == MDC_PROTO_ERANGE, "empty id refused");
    mdc_proto_buf_free(&b);
}

static void test_buffer(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 16); /* like LWS_PRE */
    mdc_proto_progress_t p = {.step = 1, .total = 2};
    snprintf(p.id, sizeof p.id, "r1");
    T_CHECK(mdc_proto_encode_progress(&b, &p) == 0, "encode");
    char *base = b.data - 16;
    memset(base, 0xab, 16); /* the headroom is ours to write */
    size_t len = b.len;
    char *taken = mdc_proto_buf_take(&b);
    T_CHECK(taken == base && b.data == NULL && b.headroom == 16, "take");
    T_CHECK(strncmp(taken + 16, "{\"type\":\"progress\"", 18) == 0 && len > 18, "message at +16");
    free(taken);
    mdc_proto_buf_free(&b); /* empty: fine */
}

/* The float formatter: 400k random-bit floats and 400k coordinate-like ones read back (the way
 * cJSON reads: strtod, then to float) to the same bits, and the output is short. */
static void test_float_format(void) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    long bad = 0, n = 0;
    size_t chars[2] = {0, 0};
    for (int kind = 0; kind < 2; kind++) {
        for (int i = 0; i < 400000; i++) {
            float v;
            if (kind == 0) {
                uint32_t u = rnd();
                memcpy(&v, &u, 4);
                if (!isfinite(v)) continue;
            } else {
                v = (float) ((rnd() / 4294967296.0 - 0.5) * 4.0);           /* metres */
                if (i % 3 == 0) v = (float) (llround(v * 1000.0) / 1000.0); /* mm grid */
            }
            mdc_proto_buf_reset(&b);
            mdc__w_float(&b, v);
            float back = (float) strtod(b.data, NULL);
            uint32_t x, y;
            memcpy(&x, &v, 4);
            memcpy(&y, &back, 4);
            if (x != y) {
                if (bad < 5) printf("  %.9g (%08x) -> '%s' -> %08x\n", v, x, b.data, y);
                bad++;
            }
            chars[kind] += b.len;
            n++;
        }
    }
    printf("  %ld floats formatted, %ld do not read back; mean %.2f chars (random bits), %.2f "
           "(coordinates)\n",
           n, bad, chars[0] / 4e5, chars[1] / 4e5);
    T_CHECK(bad == 0, "%ld floats do not round-trip", bad);
    mdc_proto_buf_free(&b);
}

int main(void) {
    T_RUN(test_float_format);
    T_RUN(test_hello_reply);
    T_RUN(test_small_messages);
    T_RUN(test_frames_imu);
    T_RUN(test_done);
    T_RUN(test_done_feet);
    T_RUN(test_errors_roundtrip);
    T_RUN(test_request_roundtrip);
    T_RUN(test_client_small);
    T_RUN(test_buffer);
    return T_DONE();
}
