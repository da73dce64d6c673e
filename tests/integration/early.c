/*
 * early.c - early frames (PROTOCOL.md "Early frames") against a real mdcd on loopback: the
 * first frames of a request with "early" arrive before the last sampler step (a progress
 * message below the total comes after them) and before done; the whole stream equals the
 * same transition run in-process with the same early frames, bit for bit, so what was played
 * first is what the final result has; without "early" nothing arrives before the last step;
 * early frames the model's first window cannot hold are refused naming the field.
 */
#include <signal.h>

#include "testutil.h"
#include "transition.h"
#include "wsclient.h"
#include "itest.h"

static char g_dir[256], g_model[512];
static mdcd_t g_d;

enum { GAP = 24, STEPS = 40, K = 6, E = 10, HIS = 4, FUT = 3 };
enum { SRV_MAX_SKIP_TEST = 4 }; /* server/sched.h SRV_MAX_SKIP */

/* The request JSON of itest.h with an "early" field added (NULL: none). */
static char *request(const char *id, const itest_opt_t *o, const char *early) {
    char *base = itest_request_json(id, o);
    if (!base || !early) return base;
    size_t n = strlen(base);
    char *s = malloc(n + strlen(early) + 16);
    memcpy(s, base, n - 1); /* without the closing brace */
    sprintf(s + n - 1, ",\"early\":%s}", early);
    free(base);
    return s;
}

typedef struct seen {
    itest_result_t r;
    int progress_after_frames; /* progress messages below the total after the first frames */
    int progress_before_frames;
    int last_progress_total;
} seen_t;

static int collect(wsc_t *c, const char *id, seen_t *sn) {
    memset(sn, 0, sizeof *sn);
    itest_result_init(&sn->r);
    double end = itest_now() + 30.0 * itest_scale();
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
        if (m.opcode == WSC_TEXT) {
            mdc_proto_smsg_t s;
            mdc_proto_err_t e;
            if (mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0) {
                if (s.type == MDC_PROTO_T_PROGRESS && !strcmp(s.progress.id, id) &&
                    s.progress.step < s.progress.total) {
                    if (sn->r.n_frame_msgs > 0)
                        sn->progress_after_frames++;
                    else
                        sn->progress_before_frames++;
                }
                mdc_proto_smsg_free(&s);
            }
        }
        int ended = itest_feed(&sn->r, id, &m);
        wsc_msg_free(&m);
        if (ended) return 0;
    }
}

/* The same transition in-process (the daemon's defaults, the request's seed). */
static mdc_motion_t *in_process(const itest_opt_t *o, int early_steps, int early_frames) {
    mdc_engine_t *eng = NULL;
    mdc_error_t err = {{0}};
    if (mdc_engine_load(g_model, &eng, &err) < 0) return NULL;
    float *fa = itest_clip(o->frames_a, 0.0, 1.0);
    float *fb = itest_clip(o->frames_b, (o->frames_a + o->gap) / 50.0, 1.0);
    mdc_motion_t *a = mdc_motion_new(o->frames_a, 17, 50), *b = mdc_motion_new(o->frames_b, 17, 50);
    memcpy(a->pos, fa, sizeof(float) * 51 * (size_t) o->frames_a);
    memcpy(b->pos, fb, sizeof(float) * 51 * (size_t) o->frames_b);
    free(fa), free(fb);
    mdc_transition_params_t p = mdc_transition_default_params();
    p.gap = o->gap;
    p.n_samples = o->samples;
    p.sample.steps = o->steps;
    p.sample.seed = o->seed;
    p.early_steps = early_steps;
    p.early_frames = early_frames;
    mdc_transition_t *tr = NULL;
    mdc_motion_t *out = NULL;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 4);
    if (mdc_transition_new(eng, a, b, &p, &tr, &err) == 0 &&
        mdc_transition_run(eng, ctx, tr, NULL, NULL, NULL, &err) == 0)
        mdc_transition_result(tr, 0, &out, &err);
    if (!out) fprintf(stderr, "in-process run: %s\n", err.msg);
    mdc_transition_free(tr);
    mdc_ctx_free(ctx);
    mdc_motion_free(a), mdc_motion_free(b);
    mdc_engine_free(eng);
    return out;
}

static itest_opt_t opts(void) {
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 12;
    o.gap = GAP;
    o.steps = STEPS;
    o.seed = 42;
    o.chunk = 5;
    return o;
}

static void run_case(int binary, int samples) {
    itest_opt_t o = opts();
    o.binary = binary;
    o.samples = samples;
    const int total = HIS + GAP + FUT;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    char early[64];
    snprintf(early, sizeof early, "{\"steps\":%d,\"frames\":%d}", K, E);
    char *req = request("e1", &o, early);
    wsc_send_text(&c, req, -1);
    free(req);
    seen_t sn;
    int rc = collect(&c, "e1", &sn);
    T_CHECK(rc == 0 && sn.r.done, "early request ended rc %d done %d: %s %s", rc, sn.r.done,
            sn.r.code, sn.r.message);
    T_CHECK(sn.r.frames_ok, "frames in order and finite");
    T_CHECK(sn.progress_after_frames > 0 && sn.progress_before_frames > 0,
            "progress below the total: %d before the first frames, %d after (frames must come "
            "after step %d of %d, before the last)",
            sn.progress_before_frames, sn.progress_after_frames, K, STEPS);
    T_CHECK(sn.r.t_first_frame > 0 && sn.r.t_first_frame < sn.r.t_end, "first frame before done");
    for (int s = 0; s < samples; s++)
        T_CHECK(sn.r.next_frame[s] == total, "sample %d: %d frames, expected %d", s,
                sn.r.next_frame[s], total);
    T_CHECK(sn.r.d.frames_sent == (long long) total * samples, "done.counts.frames %lld",
            sn.r.d.frames_sent);
    T_CHECK(sn.r.d.first_frame_ms > 0 && sn.r.d.first_frame_ms < sn.r.d.total_ms,
            "done: first_frame_ms %.1f, total_ms %.1f", sn.r.d.first_frame_ms, sn.r.d.total_ms);
    mdc_motion_t *mine = in_process(&o, K, E), *whole = in_process(&o, 0, 0);
    T_CHECK(mine && whole && mine->n_frames == total, "in-process runs");
    if (mine && whole && sn.r.sample0 && sn.r.next_frame[0] == total) {
        int first_diff = -1;
        for (int f = 0; f < total && first_diff < 0; f++)
            if (memcmp(sn.r.sample0 + 51 * f, mine->pos + 51 * f, sizeof(float) * 51))
                first_diff = f;
        T_CHECK(first_diff < 0,
                "the streamed frames differ from the in-process early result from frame %d",
                first_diff);
        T_CHECK(memcmp(sn.r.sample0, whole->pos, sizeof(float) * 51 * total) != 0,
                "the streamed frames equal the whole-window result: early did nothing");
    }
    mdc_motion_free(mine);
    mdc_motion_free(whole);
    printf("  %s, %d sample(s): first frame %.1f ms, done %.1f ms, %d progress before / %d after\n",
           binary ? "binary" : "json", samples, sn.r.d.first_frame_ms, sn.r.d.total_ms,
           sn.progress_before_frames, sn.progress_after_frames);
    itest_result_free(&sn.r);
    wsc_close(&c);
}

static void test_early_json(void) {
    run_case(0, 1);
}

static void test_early_binary_samples(void) {
    run_case(1, 2);
}

/* Without "early" the frames come after the last step: no progress below the total after
 * them. */
static void test_whole_window(void) {
    itest_opt_t o = opts();
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    char *req = request("w1", &o, NULL);
    wsc_send_text(&c, req, -1);
    free(req);
    seen_t sn;
    int rc = collect(&c, "w1", &sn);
    T_CHECK(rc == 0 && sn.r.done, "whole-window request ended: %s", sn.r.message);
    T_CHECK(sn.progress_after_frames == 0 && sn.progress_before_frames > 0,
            "whole window: %d progress after the first frames", sn.progress_after_frames);
    itest_result_free(&sn.r);
    wsc_close(&c);
}

static void expect_error(const char *early, int gap, const char *code, const char *words) {
    itest_opt_t o = opts();
    o.gap = gap;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    char *req = request("x1", &o, early);
    wsc_send_text(&c, req, -1);
    free(req);
    seen_t sn;
    int rc = collect(&c, "x1", &sn);
    T_CHECK(rc == 0 && sn.r.error && !strcmp(sn.r.code, code) && strstr(sn.r.message, words),
            "early %s gap %d: rc %d, code '%s', message '%s' (expected %s, '%s')", early, gap, rc,
            sn.r.code, sn.r.message, code, words);
    itest_result_free(&sn.r);
    wsc_close(&c);
}

static void test_refused(void) {
    /* the model's first window generates 40 - 4 - 3 = 33 frames of a longer gap */
    expect_error("{\"steps\":5,\"frames\":33}", 60, "unsupported", "complete.early:");
    expect_error("{\"steps\":5,\"frames\":24}", 24, "out_of_range", "complete.early.frames");
    expect_error("{\"steps\":40,\"frames\":5}", 24, "out_of_range", "complete.early.steps");
}

/* Latency scheduling (sched.h): on daemon d, a long whole-window request w1 runs; an early
 * request e1 joins. Returns how many steps w1 advanced between e1's acceptance and e1's
 * first frames (-1 on failure); both must finish (no starvation). */
static int steps_while_early(mdcd_t *d) {
    wsc_t c;
    if (wsc_connect(&c, d->port, MDC_PROTO_SUBPROTOCOL, 2000) < 0) return -1;
    itest_opt_t o = opts();
    o.steps = 120;
    char *w = request("w1", &o, NULL);
    char *e = request("e1", &o, "{\"steps\":10,\"frames\":10}");
    wsc_send_text(&c, w, -1);
    int w_step = 0, p0 = -1, p1 = -1, done = 0, sent_e = 0;
    double end = itest_now() + 60.0 * itest_scale();
    while (done < 2 && itest_now() < end) {
        wsc_msg_t m;
        if (wsc_recv(&c, 1000, &m) < 0) continue;
        mdc_proto_smsg_t s;
        mdc_proto_err_t er;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &s, &er) == 0) {
            if (s.type == MDC_PROTO_T_PROGRESS && !strcmp(s.progress.id, "w1")) {
                w_step = s.progress.step;
                if (!sent_e && w_step >= 3) {
                    wsc_send_text(&c, e, -1);
                    sent_e = 1;
                }
            }
            if (s.type == MDC_PROTO_T_ACCEPTED && !strcmp(s.accepted.id, "e1")) p0 = w_step;
            if (s.type == MDC_PROTO_T_FRAMES && !strcmp(s.frames.id, "e1") && p1 < 0) p1 = w_step;
            if (s.type == MDC_PROTO_T_DONE) done++;
            if (s.type == MDC_PROTO_T_ERROR) {
                fprintf(stderr, "error: %s\n", s.error.msg);
                done = 99;
            }
            mdc_proto_smsg_free(&s);
        }
        wsc_msg_free(&m);
    }
    free(w), free(e);
    wsc_close(&c);
    T_CHECK(done == 2, "both requests finished (%d done)", done);
    if (done != 2 || p0 < 0 || p1 < 0) return -1;
    return p1 - p0;
}

static void test_latency_scheduling(void) {
    /* latency scheduling off (the default): both step every time, w1 does ~10 steps */
    int all = steps_while_early(&g_d);
    mdcd_t d;
    const char *extra[] = {"--workers", "1", "--progress_every", "1", "--latency_rows", "1", NULL};
    T_CHECK(mdcd_start(&d, g_dir, g_model, extra) == 0, "second daemon");
    int lat = steps_while_early(&d);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    printf(
        "  w1 steps while e1 reached its early frames: %d stepping all, %d with latency_rows 1\n",
        all, lat);
    T_CHECK(all >= 8, "stepping all: w1 advanced %d steps during e1's 10 (expected ~10)", all);
    T_CHECK(lat >= 0 && lat <= 6,
            "latency_rows 1: w1 advanced %d steps during e1's 10 (expected about 10 / (1 + %d))",
            lat, SRV_MAX_SKIP_TEST);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_slow_model(g_dir, g_model, sizeof g_model) < 0) {
        fprintf(stderr, "could not write the test model\n");
        return 1;
    }
    const char *extra[] = {"--workers", "1", "--progress_every", "1", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    T_RUN(test_early_json);
    T_RUN(test_early_binary_samples);
    T_RUN(test_whole_window);
    T_RUN(test_refused);
    T_RUN(test_latency_scheduling);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    return T_DONE();
}
