/*
 * backpressure.c - slow and silent clients.
 *
 * Output limit: a client with a tiny receive buffer asks for a large stream (8 samples x 4
 * IMU sensors at 1000 Hz with magnetometers, megabytes of JSON) and never reads. The daemon must close it
 * once max_output_bytes (64 KiB here) is queued, stop its request at once, and keep its own
 * memory bounded; meanwhile another client is served normally.
 *
 * Keepalive: with ping_interval 1 s and ping_timeout 1 s, a client that answers pings stays
 * connected through 3.5 s of silence (and saw pings), while one that ignores them is dropped.
 *
 * Waits are for a condition (a metric, a close) polled until a deadline that only a stalled
 * daemon reaches, so a loaded machine makes the test slower, never wrong (issue 15: the
 * 10 s and 3 s waits here failed 1-3 times in several loaded runs).
 */
#include "itest.h"
#include "testutil.h"

static char g_dir[256], g_model[512];
static mdcd_t g_d;

static void test_slow_reader_closed(void) {
    long rss0 = itest_rss_kb(g_d.pid);
    wsc_t c;
    memset(&c, 0, sizeof c);
    /* a small receive window before connecting, so the kernel holds little for us */
    c.fd = socket(AF_INET, SOCK_STREAM, 0);
    int small = 4096;
    setsockopt(c.fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    close(c.fd);
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    setsockopt(c.fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 6;
    o.gap = 33;
    o.samples = 8;
    o.steps = 2;
    static const char *const joints[] = {"pelvis", "r_wrist", "l_wrist", "r_ankle"};
    for (int i = 0; i < 4; i++) itest_add_imu(&o, joints[i], "", 1000, 1);
    char *req = itest_request_json("flood", &o);
    T_CHECK(req != NULL, "request built");
    wsc_send_text(&c, req, -1);
    free(req);
    /* never read; meanwhile a normal client is served */
    wsc_t ok;
    T_CHECK(wsc_connect(&ok, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "second connect");
    itest_opt_t o2 = itest_default_opt();
    char *r2 = itest_request_json("normal", &o2);
    wsc_send_text(&ok, r2, -1);
    free(r2);
    itest_result_t res;
    int rc = itest_collect(&ok, "normal", 20000, &res);
    T_CHECK(rc == 0 && res.done, "the other client is served: rc %d %s", rc, res.code);
    itest_result_free(&res);
    wsc_close(&ok);
    double closed = -1;
    double end = itest_now() + 120.0 * itest_scale();
    while (itest_now() < end && (closed = itest_get_metric(g_d.port, "mdcd_slow_client_closed_total")) < 1)
        itest_sleep_ms(50);
    T_CHECK(closed == 1, "slow client closed (metric %g)", closed);
    double active = -1;
    end = itest_now() + 60.0 * itest_scale();
    while (itest_now() < end && (active = itest_get_metric(g_d.port, "mdcd_active_requests")) != 0)
        itest_sleep_ms(20);
    T_CHECK(active == 0, "its request stopped: active %g", active);
    /* now read: whatever the kernel held, then the end of the connection */
    int n = 0, got_end = 0;
    for (int i = 0; i < 100000; i++) {
        wsc_msg_t m;
        int r = wsc_recv(&c, 3000, &m);
        if (r == -1 || (r == 0 && m.opcode == WSC_CLOSE)) {
            got_end = 1;
            wsc_msg_free(&m);
            break;
        }
        if (r < 0) break;
        n++;
        wsc_msg_free(&m);
    }
    T_CHECK(got_end, "connection ended after %d messages", n);
    long rss1 = itest_rss_kb(g_d.pid);
    printf("  slow reader: closed after the kernel held %d messages; daemon RSS %ld -> %ld kB\n", n,
           rss0, rss1);
    T_CHECK(rss1 - rss0 < 64 * 1024, "RSS grew by %ld kB", rss1 - rss0);
    wsc_abort(&c);
}

static void test_keepalive(void) {
    wsc_t live, dead;
    T_CHECK(wsc_connect(&live, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect live");
    T_CHECK(wsc_connect(&dead, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect dead");
    dead.no_pong = 1;
    double end = itest_now() + 3.5;
    int live_closed = 0, dead_closed = 0;
    while (itest_now() < end) {
        wsc_msg_t m;
        int r = wsc_recv(&live, 100, &m);
        if (r == -1 || (r == 0 && m.opcode == WSC_CLOSE)) live_closed = 1;
        wsc_msg_free(&m);
        r = wsc_recv(&dead, 100, &m);
        if (r == -1 || (r == 0 && m.opcode == WSC_CLOSE)) dead_closed = 1;
        wsc_msg_free(&m);
        if (live_closed) break;
    }
    /* the dead one: until it is dropped (ping_interval + ping_timeout is 2 s; the deadline is
     * for a daemon whose timers stopped) */
    double end2 = itest_now() + 60.0 * itest_scale();
    while (!dead_closed && itest_now() < end2) {
        wsc_msg_t m;
        int r = wsc_recv(&dead, 200, &m);
        if (r == -1 || (r == 0 && m.opcode == WSC_CLOSE)) dead_closed = 1;
        wsc_msg_free(&m);
    }
    T_CHECK(!live_closed && live.pings >= 1, "answering client: closed %d, pings %d", live_closed, live.pings);
    T_CHECK(dead_closed, "silent client dropped (pings seen %d)", dead.pings);
    printf("  keepalive: live client saw %d pings and stays; silent client dropped: %d\n", live.pings,
           dead_closed);
    mdc_proto_smsg_t s;
    T_CHECK(itest_roundtrip(&live, "{\"type\":\"hello\",\"version\":1}", -1, &s, 3000) == 0 &&
                s.type == MDC_PROTO_T_HELLO,
            "live client still served");
    mdc_proto_smsg_free(&s);
    wsc_close(&live);
    wsc_abort(&dead);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_slow_model(g_dir, g_model, sizeof g_model) < 0) return 1;
    const char *extra[] = {"--max_output_bytes", "65536", "--ping_interval", "1", "--ping_timeout",
                           "1", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    T_RUN(test_slow_reader_closed);
    T_RUN(test_keepalive);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    if (t_failures_) t_failed_++;
    return T_DONE();
}
