/*
 * conns.c - many connections: 500 clients each send a request at the same moment and every
 * one gets its complete, in-order stream (the requests share batched network evaluations:
 * the largest batch seen must exceed 1); then 1000 idle connections, whose cost in resident
 * memory is measured and bounded (issue 5: at most 50 MB for 1000 idle connections).
 *
 * Then a daemon with tight limits: max_connections, max_inflight (`limit`), more workers x
 * threads than cores (clamped, logged, still serving), `compose` accepted (issue 8).
 *
 * The soft open-files limit is raised for this process (the daemon inherits it); the test
 * skips when the hard limit is too low.
 */
#include "itest.h"
#include "testutil.h"

#define N_BUSY 500
#define N_IDLE 1000

static char g_dir[256], g_model[512];
static mdcd_t g_d;

static void test_500_concurrent(void) {
    static wsc_t c[N_BUSY];
    int connected = 0;
    double t0 = itest_now();
    for (int i = 0; i < N_BUSY; i++) {
        if (wsc_connect(&c[i], g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) < 0) break;
        connected++;
    }
    T_CHECK(connected == N_BUSY, "connected %d of %d", connected, N_BUSY);
    double open_conns = itest_get_metric(g_d.port, "mdcd_connections");
    T_CHECK(open_conns == connected, "mdcd_connections %g, expected %d", open_conns, connected);
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 6;
    o.steps = 4;
    char id[32];
    for (int i = 0; i < connected; i++) {
        snprintf(id, sizeof id, "c%d", i);
        o.seed = (uint64_t) i + 1;
        char *req = itest_request_json(id, &o);
        wsc_send_text(&c[i], req, -1);
        free(req);
    }
    double t_sent = itest_now();
    int done = 0, ordered = 0;
    for (int i = 0; i < connected; i++) {
        snprintf(id, sizeof id, "c%d", i);
        itest_result_t r;
        int rc = itest_collect(&c[i], id, 30000, &r);
        if (rc == 0 && r.done) done++;
        if (r.frames_ok && r.next_frame[0] == 4 + o.gap + 3) ordered++;
        else if (ordered + 5 > i) fprintf(stderr, "c%d: rc %d done %d frames %d %s %s\n", i, rc,
                                          r.done, r.next_frame[0], r.code, r.message);
        itest_result_free(&r);
    }
    double t_end = itest_now();
    T_CHECK(done == connected && ordered == connected, "done %d, complete streams %d, of %d", done,
            ordered, connected);
    int st;
    char *body = NULL;
    itest_http_get(g_d.port, "/metrics", &st, &body);
    double rows = itest_metric(body, "mdcd_rows_total"), steps = itest_metric(body, "mdcd_steps_total");
    double b1 = itest_metric(body, "mdcd_batch_size_bucket{le=\"1\"}");
    free(body);
    T_CHECK(steps > 0 && rows / steps > 1.5, "mean batch %.2f (rows %g / steps %g)", rows / steps, rows, steps);
    printf("  %d connections opened in %.2f s; %d requests served in %.2f s (%.0f/s); "
           "%g evaluations, mean batch %.1f, %g at batch 1\n",
           connected, t_sent - t0, done, t_end - t_sent, done / (t_end - t_sent), steps,
           rows / steps, b1);
    for (int i = 0; i < connected; i++) wsc_close(&c[i]);
    double end = itest_now() + 5;
    double left = -1;
    while (itest_now() < end && (left = itest_get_metric(g_d.port, "mdcd_connections")) != 0)
        itest_sleep_ms(20);
    T_CHECK(left == 0, "connections left open: %g", left);
}

static void test_1000_idle(void) {
    static wsc_t c[N_IDLE];
    long rss0 = itest_rss_kb(g_d.pid);
    int connected = 0;
    for (int i = 0; i < N_IDLE; i++) {
        if (wsc_connect(&c[i], g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) < 0) break;
        connected++;
    }
    T_CHECK(connected == N_IDLE, "connected %d of %d", connected, N_IDLE);
    /* every connection has spoken once (a hello), as a real idle client would have */
    for (int i = 0; i < connected; i++) wsc_send_text(&c[i], "{\"type\":\"hello\",\"version\":1}", -1);
    int replies = 0;
    for (int i = 0; i < connected; i++) {
        wsc_msg_t m;
        if (wsc_recv(&c[i], 5000, &m) == 0 && m.opcode == WSC_TEXT) replies++;
        wsc_msg_free(&m);
    }
    T_CHECK(replies == connected, "hello replies %d of %d", replies, connected);
    itest_sleep_ms(200);
    long rss1 = itest_rss_kb(g_d.pid);
    double mb = (rss1 - rss0) / 1024.0;
    printf("  %d idle connections: RSS %ld kB -> %ld kB (+%.1f MB, %.1f kB per connection)\n",
           connected, rss0, rss1, mb, (rss1 - rss0) / (double) (connected ? connected : 1));
    T_CHECK(mb <= 50.0, "1000 idle connections cost %.1f MB (> 50 MB)", mb);
    for (int i = 0; i < connected; i++) wsc_close(&c[i]);
}

/* A daemon with tight limits: 3 connections, 2 requests in flight per connection, and more
 * workers and threads than cores (clamped and logged). Its requests still complete. */
static void test_limits_and_cpu_budget(void) {
    mdcd_t d;
    const char *extra[] = {"--max_connections", "3", "--max_inflight", "2", "--workers", "64",
                           "--threads", "64", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start");
        return;
    }
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    T_CHECK(mdcd_log_count(&d, "msg=\"clamped workers x threads to the cores\"") == 1, "clamp logged");
    char want[96];
    snprintf(want, sizeof want, "workers=64->%ld threads=64->1", cores);
    T_CHECK(cores < 1 || mdcd_log_count(&d, want) == 1, "clamp to %ld cores: '%s' not in the log", cores, want);
    wsc_t c[4];
    int ok = 0;
    for (int i = 0; i < 3; i++) ok += wsc_connect(&c[i], d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0;
    T_CHECK(ok == 3, "3 connections allowed (%d)", ok);
    int fourth = wsc_connect(&c[3], d.port, MDC_PROTO_SUBPROTOCOL, 2000);
    T_CHECK(fourth < 0, "a 4th connection is refused at the handshake");
    if (fourth == 0) wsc_abort(&c[3]);
    T_CHECK(itest_get_metric(d.port, "mdcd_connections_refused_total") == 1, "refusal counted");
    /* three requests on one connection: the third exceeds max_inflight */
    itest_opt_t o = itest_default_opt();
    o.steps = 200;
    o.samples = 4;
    const char *ids[3] = {"l-1", "l-2", "l-3"};
    for (int i = 0; i < 3; i++) {
        char *req = itest_request_json(ids[i], &o);
        wsc_send_text(&c[0], req, -1);
        free(req);
    }
    itest_result_t r[3];
    for (int i = 0; i < 3; i++) itest_result_init(&r[i]);
    int ended = 0;
    double end = itest_now() + 20.0 * itest_scale();
    while (ended < 3 && itest_now() < end) {
        wsc_msg_t m;
        if (wsc_recv(&c[0], 5000, &m) < 0) break;
        for (int i = 0; i < 3; i++) ended += itest_feed(&r[i], ids[i], &m);
        wsc_msg_free(&m);
    }
    T_CHECK(r[0].done && r[1].done, "the first two complete: %d %d", r[0].done, r[1].done);
    T_CHECK(r[2].error && strcmp(r[2].code, "limit") == 0, "the third: '%s'", r[2].code);
    for (int i = 0; i < 3; i++) itest_result_free(&r[i]);
    /* compose is served (tests/integration/compose.c covers it): accepted here */
    mdc_proto_smsg_t s;
    char *req = itest_request_json("cmp", &o);
    char *p = strstr(req, "\"type\":\"complete\"");
    char *cmp = NULL;
    if (p) {
        /* {"type":"compose","clips":[A,B],"gaps":[g], ...} from the complete's fields */
        char *a = strstr(req, "\"clip_a\":"), *b = strstr(req, ",\"clip_b\":"), *g = strstr(req, ",\"gap\":");
        if (a && b && g) {
            size_t n = strlen(req) + 64;
            cmp = malloc(n);
            int k = snprintf(cmp, n, "{\"type\":\"compose\",\"id\":\"cmp\",\"clips\":[%.*s,%.*s],\"gaps\":[8]",
                             (int) (b - a - 9), a + 9, (int) (g - b - 10), b + 10);
            const char *rest = strchr(g + 1, ',');
            snprintf(cmp + k, n - (size_t) k, "%s", rest ? rest : "}");
        }
    }
    T_CHECK(cmp && itest_roundtrip(&c[1], cmp, -1, &s, 5000) == 0 && s.type == MDC_PROTO_T_ACCEPTED,
            "compose -> type %d (%s)", s.type, s.type == MDC_PROTO_T_ERROR ? s.error.msg : "");
    mdc_proto_smsg_free(&s);
    free(cmp);
    free(req);
    for (int i = 0; i < 3; i++) wsc_close(&c[i]);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    long lim = itest_raise_nofile(N_IDLE + N_BUSY + 200);
    if (lim < N_IDLE + 200) T_SKIP("open-files limit %ld is too low for %d connections", lim, N_IDLE);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_model(g_dir, "tiny", 1, "tiny.safetensors", g_model, sizeof g_model) < 0) return 1;
    const char *extra[] = {"--queue_size", "1000", "--max_batch", "64", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    T_RUN(test_500_concurrent);
    T_RUN(test_1000_idle);
    T_RUN(test_limits_and_cpu_budget);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    if (t_failures_) t_failed_++;
    return T_DONE();
}
