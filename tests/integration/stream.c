/*
 * stream.c - mdcd end to end on loopback: hello, the happy path (JSON and binary), HTTP
 * endpoints, status, cancel, a vanished client, `busy` on a full queue, deadlines.
 *
 * One daemon (a small random model, 1 worker) serves every case, started on a free port; a
 * second one with a one-slot queue and max_batch 1 serves the `busy` case. Each wait is
 * bounded. What is compared: frame index ranges (in order, no gaps), the A-context frames
 * against the client's own input (the engine promises them bit for bit), metrics before and
 * after, the error codes of the protocol table.
 */
#include "itest.h"
#include "testutil.h"

static char g_dir[256], g_model[512];
static mdcd_t g_d;

static void test_http(void) {
    int st = 0;
    char *body = NULL;
    T_CHECK(itest_http_get(g_d.port, "/healthz", &st, &body) == 0 && st == 200, "healthz %d", st);
    free(body);
    T_CHECK(itest_http_get(g_d.port, "/readyz", &st, &body) == 0 && st == 200, "readyz %d", st);
    free(body);
    T_CHECK(itest_http_get(g_d.port, "/metrics", &st, &body) == 0 && st == 200, "metrics %d", st);
    static const char *const names[] = {"mdcd_build_info",
                                        "mdcd_requests_total{outcome=\"done\"}",
                                        "mdcd_queue_depth",
                                        "mdcd_active_requests",
                                        "mdcd_queue_wait_seconds_bucket",
                                        "mdcd_time_to_first_frame_seconds_count",
                                        "mdcd_request_duration_seconds_sum",
                                        "mdcd_batch_size_bucket",
                                        "mdcd_step_seconds_count",
                                        "mdcd_frames_total",
                                        "mdcd_imu_samples_total",
                                        "mdcd_connections"};
    for (size_t i = 0; i < sizeof names / sizeof *names; i++)
        T_CHECK(body && strstr(body, names[i]), "metric %s missing", names[i]);
    free(body);
    T_CHECK(itest_http_get(g_d.port, "/nothing-here.js", &st, &body) == 0 && st == 404, "404 %d",
            st);
    free(body);
    /* a static file from web_root (the test dir) */
    char path[600];
    snprintf(path, sizeof path, "%s/hello.txt", g_dir);
    FILE *f = fopen(path, "w");
    fputs("static ok\n", f);
    fclose(f);
    T_CHECK(itest_http_get(g_d.port, "/hello.txt", &st, &body) == 0 && st == 200, "static %d", st);
    T_CHECK(body && strcmp(body, "static ok\n") == 0, "static body '%s'", body ? body : "");
    free(body);
    T_CHECK(itest_http_get(g_d.port, "/../../etc/passwd", &st, &body) == 0 && st != 200,
            "path escape answered %d", st);
    free(body);
}

static void test_hello(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(&c, "{\"type\":\"hello\",\"version\":1,\"client\":\"itest\"}", -1, &s,
                             5000);
    T_CHECK(rc == 0 && s.type == MDC_PROTO_T_HELLO, "hello reply rc %d type %d", rc, s.type);
    T_CHECK(s.hello.version == 1, "version %d", s.hello.version);
    T_CHECK(s.hello.model.window == 40 && s.hello.model.features == 48, "model window %d F %d",
            s.hello.model.window, s.hello.model.features);
    T_CHECK(s.hello.limits.max_samples == 8, "limits.max_samples %d", s.hello.limits.max_samples);
    int has_bmi = 0;
    for (int i = 0; i < s.hello.n_presets; i++)
        has_bmi |= strcmp(s.hello.presets[i], "bmi160") == 0;
    T_CHECK(s.hello.n_presets >= 2 && has_bmi, "IMU presets offered: %d", s.hello.n_presets);
    printf("  hello: server %s, model %s, %lld params, rate %g\n", s.hello.server,
           s.hello.model.name, s.hello.model.params, s.hello.rate);
    mdc_proto_smsg_free(&s);
    rc = itest_roundtrip(&c, "{\"type\":\"hello\",\"version\":7}", -1, &s, 5000);
    T_CHECK(rc == 0 && s.type == MDC_PROTO_T_ERROR && s.error.code == MDC_PROTO_EVERSION,
            "version 7 -> %s", mdc_proto_code_name(s.error.code));
    mdc_proto_smsg_free(&s);
    wsc_close(&c);
}

/* Runs one request on a fresh connection and checks the stream. */
static void run_one(const itest_opt_t *o, const char *id) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    char *req = itest_request_json(id, o);
    T_CHECK(req != NULL, "request encodes");
    double t0 = itest_now();
    wsc_send_text(&c, req, -1);
    itest_result_t r;
    int rc = itest_collect(&c, id, 20000, &r);
    T_CHECK(rc == 0 && r.done, "request ended rc=%d done=%d error=%s %s", rc, r.done, r.code,
            r.message);
    T_CHECK(r.accepted, "accepted before done");
    T_CHECK(r.frames_ok, "frames well-formed and in order");
    int expect = 4 + o->gap + 3; /* test model: t_his 4, t_fut 3 */
    T_CHECK(r.done_frames == expect, "done.frames %d, expected %d", r.done_frames, expect);
    T_CHECK(r.done_samples == o->samples, "done.samples %d", r.done_samples);
    for (int s = 0; s < o->samples; s++)
        T_CHECK(r.next_frame[s] == expect, "sample %d: %d frames received, expected %d", s,
                r.next_frame[s], expect);
    for (int s = 0; s < o->samples; s++)
        for (int k = 0; k < o->n_imu; k++) {
            double rate = o->imu[k].rate > 0 ? o->imu[k].rate : 50.0;
            int want = (int) floor((expect - 1) * rate / 50.0 + 1e-9) + 1;
            T_CHECK(r.next_imu[s][k] == want, "sample %d sensor %d: %d IMU rows, expected %d", s, k,
                    r.next_imu[s][k], want);
            T_CHECK(r.imu_channels[k] == (o->imu[k].mag ? 9 : 6), "sensor %d channels %d", k,
                    r.imu_channels[k]);
        }
    long long imu_rows = 0;
    for (int s = 0; s < o->samples; s++)
        for (int k = 0; k < o->n_imu; k++) imu_rows += r.next_imu[s][k];
    T_CHECK(r.d.imu_sent == imu_rows, "done.imu_sent %lld, rows received %lld", r.d.imu_sent,
            imu_rows);
    T_CHECK(r.d.frames_sent == (long long) expect * o->samples, "done.frames_sent %lld",
            r.d.frames_sent);
    /* quality.feet (minor 4): one row per sample, shares in [0, 1], depth >= 0 */
    T_CHECK(r.n_feet == o->samples, "done.quality.feet rows %d, samples %d", r.n_feet, o->samples);
    for (int s = 0; s < r.n_feet; s++)
        T_CHECK(r.feet[s].floor_depth >= 0 && r.feet[s].floor_below >= 0 &&
                    r.feet[s].floor_below <= 1 && r.feet[s].skating >= 0 && r.feet[s].skating <= 1,
                "sample %d feet: depth %g below %g skating %g", s, r.feet[s].floor_depth,
                r.feet[s].floor_below, r.feet[s].skating);
    if (o->n_imu)
        T_CHECK(r.n_imu_msgs > 0 && r.d.imu_sent > 0, "imu messages %d, done.imu_sent %lld",
                r.n_imu_msgs, r.d.imu_sent);
    if (o->binary)
        T_CHECK(r.n_binary == r.n_frame_msgs + r.n_imu_msgs && r.n_binary > 0, "binary %d of %d",
                r.n_binary, r.n_frame_msgs + r.n_imu_msgs);
    else
        T_CHECK(r.n_binary == 0, "no binary in json mode");
    /* the 4 context frames of A are the last 4 input frames, exactly */
    if (r.sample0 && r.next_frame[0] >= 4) {
        float *a = itest_clip(o->frames_a, 0.0, 1.0);
        double worst = 0;
        for (int i = 0; i < 4 * 51; i++) {
            double dd = fabs(r.sample0[i] - a[(size_t) (o->frames_a - 4) * 51 + i]);
            if (dd > worst) worst = dd;
        }
        free(a);
        T_CHECK(worst <= 1e-5, "A context differs from the input by %.3g m", worst);
        printf("  %s: %d frames x %d samples, %d frame chunks, %d imu chunks (%lld rows), %d "
               "progress, "
               "A context worst diff %.2g m, %.1f ms, batch mean %.1f\n",
               id, expect, o->samples, r.n_frame_msgs, r.n_imu_msgs, r.d.imu_sent, r.n_progress,
               worst, (r.t_end - t0) * 1e3, r.d.batch_mean);
    }
    T_CHECK(r.d.steps == (long long) o->steps * o->samples || r.d.steps > 0, "steps %lld",
            r.d.steps);
    itest_result_free(&r);
    free(req);
    wsc_close(&c);
}

static void test_happy_json(void) {
    itest_opt_t o = itest_default_opt();
    o.samples = 3;
    o.chunk = 5;
    itest_add_imu(&o, "l_wrist", "bmi160", 100, 0);
    itest_add_imu(&o, "pelvis", "", 0, 1);
    run_one(&o, "happy-json");
}

static void test_happy_binary(void) {
    itest_opt_t o = itest_default_opt();
    o.samples = 2;
    o.binary = 1;
    o.gap = 30;
    itest_add_imu(&o, "r_ankle", "mpu6050", 60, 0);
    run_one(&o, "happy-bin");
}

/* The request's temperature reaches the sampler: the same seeded request at the server's
 * default (absent), at 0.8 (the transitions' default) and at 1 and 0.3. */
static void test_temperature(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    const double t[4] = {-1, 0.8, 1.0, 0.3};
    itest_result_t r[4];
    for (int i = 0; i < 4; i++) {
        itest_opt_t o = itest_default_opt();
        o.gap = 20, o.steps = 12, o.seed = 9, o.temperature = t[i];
        char id[16];
        snprintf(id, sizeof id, "temp-%d", i);
        char *req = itest_request_json(id, &o);
        wsc_send_text(&c, req, -1);
        free(req);
        T_CHECK(itest_collect(&c, id, 30000, &r[i]) == 0 && r[i].done && r[i].sample0,
                "temperature %g: %s", t[i], r[i].code);
    }
    int nf = r[0].next_frame[0];
    double d[4] = {0, 0, 0, 0};
    for (int i = 1; i < 4; i++)
        for (int k = 0; r[0].sample0 && r[i].sample0 && nf == r[i].next_frame[0] && k < nf * 51;
             k++)
            d[i] = fmax(d[i], fabs(r[0].sample0[k] - r[i].sample0[k]));
    printf("  same seed, largest frame difference from the default: at 0.8 %.3g m, at 1 %.3g m, "
           "at 0.3 %.3g m\n",
           d[1], d[2], d[3]);
    T_CHECK(d[1] == 0, "absent and 0.8 differ by %g m", d[1]);
    T_CHECK(d[2] > 1e-6 && d[3] > 1e-6, "1 and 0.3 change the frames (%g, %g)", d[2], d[3]);
    /* out of range: refused by name */
    itest_opt_t o = itest_default_opt();
    o.temperature = 1.5;
    char *req = itest_request_json("temp-bad", &o);
    char *p = strstr(req, "\"temperature\":1.5");
    T_CHECK(p != NULL, "the encoder wrote the field");
    if (p) memcpy(p, "\"temperature\":7.5", 17);
    wsc_send_text(&c, req, -1);
    free(req);
    itest_result_t bad;
    T_CHECK(itest_collect(&c, "temp-bad", 10000, &bad) == 0 && bad.error &&
                strstr(bad.message, "temperature"),
            "7.5 refused naming the field: '%s'", bad.message);
    itest_result_free(&bad);
    for (int i = 0; i < 4; i++) itest_result_free(&r[i]);
    wsc_close(&c);
}

/* Continuous batching must not change results: the same seeded request run alone and run
 * while other requests join and leave the batch around it gives the same frames (up to the
 * float rounding of different GEMM batch shapes). */
static void test_batching_invariance(void) {
    itest_opt_t o = itest_default_opt();
    o.gap = 30;
    o.steps = 40;
    o.samples = 2;
    o.seed = 77;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    char *req = itest_request_json("alone", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    itest_result_t alone;
    T_CHECK(itest_collect(&c, "alone", 30000, &alone) == 0 && alone.done, "alone: %s", alone.code);
    T_CHECK(alone.d.batch_mean == 2.0, "alone ran at batch %.2f", alone.d.batch_mean);

    /* the same request, with neighbours: one running before it, two arriving during it */
    wsc_t n[3];
    itest_opt_t on = itest_default_opt();
    on.gap = 20;
    on.samples = 3;
    char nid[3][16];
    for (int i = 0; i < 3; i++) {
        T_CHECK(wsc_connect(&n[i], g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect %d", i);
        snprintf(nid[i], sizeof nid[i], "nb-%d", i);
    }
    on.steps = 60;
    on.seed = 5;
    req = itest_request_json(nid[0], &on);
    wsc_send_text(&n[0], req, -1);
    free(req);
    itest_sleep_ms(150);
    o.seed = 77;
    req = itest_request_json("crowd", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    for (int i = 1; i < 3; i++) {
        itest_sleep_ms(120);
        on.steps = 15 + 10 * i;
        on.seed = (uint64_t) (100 + i);
        req = itest_request_json(nid[i], &on);
        wsc_send_text(&n[i], req, -1);
        free(req);
    }
    itest_result_t crowd;
    T_CHECK(itest_collect(&c, "crowd", 30000, &crowd) == 0 && crowd.done, "crowd: %s", crowd.code);
    T_CHECK(crowd.d.batch_mean > 2.0, "crowd batch mean %.2f (expected neighbours in the batch)",
            crowd.d.batch_mean);
    int nf = alone.next_frame[0];
    T_CHECK(nf == crowd.next_frame[0] && nf > 0 && alone.sample0 && crowd.sample0,
            "frames %d vs %d", nf, crowd.next_frame[0]);
    double worst = 0;
    for (int i = 0; alone.sample0 && crowd.sample0 && i < nf * 51; i++) {
        double d = fabs(alone.sample0[i] - crowd.sample0[i]);
        if (d > worst) worst = d;
    }
    T_CHECK(worst <= 1e-4, "batched result differs from the lone one by %.3g m", worst);
    printf("  same request alone (batch %.1f) and among neighbours (mean batch %.1f): worst "
           "difference %.2g m over %d frames\n",
           alone.d.batch_mean, crowd.d.batch_mean, worst, nf);
    itest_result_free(&alone);
    itest_result_free(&crowd);
    for (int i = 0; i < 3; i++) {
        itest_result_t r;
        itest_collect(&n[i], nid[i], 30000, &r);
        T_CHECK(r.done, "neighbour %d: %s", i, r.code);
        itest_result_free(&r);
        wsc_close(&n[i]);
    }
    wsc_close(&c);
}

/* A request long enough to interrupt: many stages at the step limit. */
static itest_opt_t long_opt(void) {
    itest_opt_t o = itest_default_opt();
    o.gap = 30;
    o.steps = 1000;
    o.samples = 8;
    return o;
}

static void wait_active_zero(const char *what) {
    double end = itest_now() + 5.0 * itest_scale();
    double a = -1, q = -1;
    while (itest_now() < end) {
        a = itest_get_metric(g_d.port, "mdcd_active_requests");
        q = itest_get_metric(g_d.port, "mdcd_queue_depth");
        if (a == 0 && q == 0) break;
        itest_sleep_ms(10);
    }
    T_CHECK(a == 0 && q == 0, "%s: active %g queued %g after 5 s", what, a, q);
}

static void test_cancel(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    itest_opt_t o = long_opt();
    char *req = itest_request_json("long-1", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    /* wait for progress, then cancel */
    itest_result_t r;
    itest_result_init(&r);
    double end = itest_now() + 10.0 * itest_scale();
    while (r.n_progress == 0 && itest_now() < end) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        itest_feed(&r, "long-1", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(r.accepted && r.n_progress > 0, "accepted %d progress %d", r.accepted, r.n_progress);
    double t0 = itest_now();
    wsc_send_text(&c, "{\"type\":\"cancel\",\"id\":\"long-1\"}", -1);
    int ended = 0;
    while (!ended && itest_now() < t0 + 5.0 * itest_scale()) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        ended = itest_feed(&r, "long-1", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(ended && r.error && strcmp(r.code, "cancelled") == 0, "ended %d code '%s'", ended,
            r.code);
    printf("  cancel answered in %.1f ms\n", (itest_now() - t0) * 1e3);
    /* cancelling again: unknown id */
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(&c, "{\"type\":\"cancel\",\"id\":\"long-1\"}", -1, &s, 5000);
    T_CHECK(rc == 0 && s.type == MDC_PROTO_T_ERROR && s.error.code == MDC_PROTO_EUNKNOWN_ID,
            "second cancel -> %s", mdc_proto_code_name(s.error.code));
    mdc_proto_smsg_free(&s);
    itest_result_free(&r);
    wait_active_zero("after cancel");
    wsc_close(&c);
}

static void test_status_and_dup(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    itest_opt_t o = long_opt();
    char *req = itest_request_json("st-1", &o);
    wsc_send_text(&c, req, -1);
    wsc_send_text(&c, req, -1); /* same id again while running */
    free(req);
    int got_acc = 0, got_dup = 0;
    for (int i = 0; i < 50 && !(got_acc && got_dup); i++) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        mdc_proto_smsg_t s;
        mdc_proto_err_t e;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0) {
            if (s.type == MDC_PROTO_T_ACCEPTED) got_acc = 1;
            if (s.type == MDC_PROTO_T_ERROR && s.error.code == MDC_PROTO_EDUP_ID) got_dup = 1;
            mdc_proto_smsg_free(&s);
        }
        wsc_msg_free(&m);
    }
    T_CHECK(got_acc && got_dup, "accepted %d duplicate_id %d", got_acc, got_dup);
    wsc_send_text(&c, "{\"type\":\"status\"}", -1);
    int got_status = 0;
    for (int i = 0; i < 200 && !got_status; i++) {
        wsc_msg_t m;
        if (wsc_recv(&c, 2000, &m) < 0) break;
        mdc_proto_smsg_t s;
        mdc_proto_err_t e;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0) {
            if (s.type == MDC_PROTO_T_STATUS) {
                got_status = 1;
                T_CHECK(s.status.n_requests == 1 && strcmp(s.status.requests[0].id, "st-1") == 0,
                        "status lists %d requests", s.status.n_requests);
                T_CHECK(s.status.workers == 1, "workers %d", s.status.workers);
            }
            mdc_proto_smsg_free(&s);
        }
        wsc_msg_free(&m);
    }
    T_CHECK(got_status, "status reply");
    /* vanish without a close frame: the work must stop (at the next step) and be freed */
    double steps = itest_get_metric(g_d.port, "mdcd_steps_total");
    double t0 = itest_now();
    wsc_abort(&c);
    wait_active_zero("after disconnect");
    double dt = itest_now() - t0;
    int st = 0;
    char *body = NULL;
    itest_http_get(g_d.port, "/metrics", &st, &body);
    double ssum = itest_metric(body, "mdcd_step_seconds_sum"),
           scount = itest_metric(body, "mdcd_step_seconds_count");
    double steps_after = itest_metric(body, "mdcd_steps_total");
    free(body);
    double mean_step = scount > 0 ? ssum / scount : 0;
    /* between the abort and "active 0": at most a couple of steps (the one running, maybe one
     * more started before the close was seen) plus the metrics polling */
    T_CHECK(steps_after - steps <= 3, "%g steps ran after the disconnect", steps_after - steps);
    printf(
        "  disconnect: active back to 0 in %.1f ms (mean step %.1f ms, %g steps after the abort)\n",
        dt * 1e3, mean_step * 1e3, steps_after - steps);
    T_CHECK(mdcd_wait_log(&g_d, "outcome=disconnected", 1, 3000) == 0, "disconnect logged");
}

static void test_deadline(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    itest_opt_t o = long_opt();
    o.deadline_ms = 50;
    char *req = itest_request_json("dl-1", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    itest_result_t r;
    int rc = itest_collect(&c, "dl-1", 10000, &r);
    T_CHECK(rc == 0 && r.error && strcmp(r.code, "deadline") == 0, "rc %d code '%s'", rc, r.code);
    itest_result_free(&r);
    wsc_close(&c);
}

/* A daemon with queue_size 1 and max_batch 1: one running, one queued, the third is busy. */
static void test_busy(void) {
    mdcd_t d;
    const char *extra[] = {"--queue_size", "1", "--max_batch", "1", "--max_samples", "1", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "second daemon did not start");
        return;
    }
    wsc_t c;
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    itest_opt_t o = long_opt();
    o.samples = 1;
    const char *ids[3] = {"b-1", "b-2", "b-3"};
    for (int i = 0; i < 3; i++) {
        o.deadline_ms = i == 1 ? 1500 : 0; /* b-2 will expire while it waits in the queue */
        char *req = itest_request_json(ids[i], &o);
        wsc_send_text(&c, req, -1);
        free(req);
        if (i == 0) itest_sleep_ms(100); /* let b-1 start so b-2 sits in the queue */
    }
    int busy = 0, acc = 0;
    double t0 = itest_now();
    for (int i = 0; i < 100 && !busy; i++) {
        wsc_msg_t m;
        if (wsc_recv(&c, 3000, &m) < 0) break;
        mdc_proto_smsg_t s;
        mdc_proto_err_t e;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0) {
            if (s.type == MDC_PROTO_T_ACCEPTED) acc++;
            if (s.type == MDC_PROTO_T_ERROR && strcmp(s.error.id, "b-3") == 0)
                busy = s.error.code == MDC_PROTO_EBUSY ? 1 : -1;
            mdc_proto_smsg_free(&s);
        }
        wsc_msg_free(&m);
    }
    T_CHECK(busy == 1 && acc == 2, "busy %d accepted %d", busy, acc);
    printf("  busy answered in %.1f ms\n", (itest_now() - t0) * 1e3);
    T_CHECK(itest_get_metric(d.port, "mdcd_requests_total{outcome=\"busy\"}") == 1, "busy counted");
    /* status: b-1 running, b-2 queued at position 0 */
    wsc_send_text(&c, "{\"type\":\"status\"}", -1);
    int seen = 0, expired = 0;
    double t1 = itest_now(), end = t1 + 10.0 * itest_scale();
    while (itest_now() < end && !(seen && expired)) {
        wsc_msg_t m;
        if (wsc_recv(&c, 3000, &m) < 0) break;
        mdc_proto_smsg_t s;
        mdc_proto_err_t e;
        if (m.opcode == WSC_TEXT && mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0) {
            if (s.type == MDC_PROTO_T_STATUS) {
                seen = 1;
                for (int k = 0; k < s.status.n_requests; k++) {
                    const mdc_proto_req_state_t *q = &s.status.requests[k];
                    if (strcmp(q->id, "b-2") == 0)
                        T_CHECK(q->state == MDC_PROTO_STATE_QUEUED && q->position == 0,
                                "b-2 state %d position %d", q->state, q->position);
                    if (strcmp(q->id, "b-1") == 0)
                        T_CHECK(q->state != MDC_PROTO_STATE_QUEUED && q->position == -1,
                                "b-1 state %d position %d", q->state, q->position);
                }
                T_CHECK(s.status.n_requests == 2, "status lists %d requests", s.status.n_requests);
            }
            if (s.type == MDC_PROTO_T_ERROR && strcmp(s.error.id, "b-2") == 0)
                expired = s.error.code == MDC_PROTO_EDEADLINE ? 1 : -1;
            mdc_proto_smsg_free(&s);
        }
        wsc_msg_free(&m);
    }
    T_CHECK(seen && expired == 1, "status %d, queued request expired %d", seen, expired);
    printf("  queued request with a 1.5 s deadline ended `deadline` %.2f s after the status\n",
           itest_now() - t1);
    wsc_abort(&c);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_slow_model(g_dir, g_model, sizeof g_model) < 0) {
        fprintf(stderr, "could not write the tiny model\n");
        return 1;
    }
    const char *extra[] = {"--workers", "1", "--progress_every", "5", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    printf("mdcd pid %d on port %d (log %s)\n", (int) g_d.pid, g_d.port, g_d.log);
    T_RUN(test_http);
    T_RUN(test_hello);
    T_RUN(test_happy_json);
    T_RUN(test_happy_binary);
    T_RUN(test_batching_invariance);
    T_RUN(test_temperature);
    T_RUN(test_cancel);
    T_RUN(test_status_and_dup);
    T_RUN(test_deadline);
    T_RUN(test_busy);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    return T_DONE();
}
