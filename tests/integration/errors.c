/*
 * errors.c - bad input never kills a connection: malformed JSON, wrong types, NaN and
 * overflowing numbers, unknown types and fields, oversize messages (whole and fragmented),
 * binary from the client. Each is answered with its documented error code
 * (proto/PROTOCOL.md), and the SAME connection then still answers a hello and runs a full
 * request. A valid request split into fragments is reassembled and served. The one
 * exception is a text frame that is not UTF-8: RFC 6455 section 8.1 makes that a close with
 * 1007, checked on a connection of its own.
 */
#include "itest.h"
#include "testutil.h"

static char g_dir[256], g_model[512];
static mdcd_t g_d;
static wsc_t g_c;

/* Replaces the first occurrence of `from` in s with `to` (malloc'd result). */
static char *replace(const char *s, const char *from, const char *to) {
    const char *p = strstr(s, from);
    if (!p) return strdup(s);
    size_t a = (size_t) (p - s), fl = strlen(from), tl = strlen(to), n = strlen(s);
    char *r = malloc(n - fl + tl + 1);
    memcpy(r, s, a);
    memcpy(r + a, to, tl);
    memcpy(r + a + tl, p + fl, n - a - fl + 1);
    return r;
}

/* The connection still works: a hello gets its reply. */
static int still_alive(void) {
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(&g_c, "{\"type\":\"hello\",\"version\":1}", -1, &s, 5000);
    int ok = rc == 0 && s.type == MDC_PROTO_T_HELLO;
    mdc_proto_smsg_free(&s);
    return ok;
}

/* Sends text and expects one error whose code is one of `codes` (comma-separated). */
static void expect_error(const char *what, const char *text, long n, const char *codes) {
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(&g_c, text, n, &s, 5000);
    const char *got = rc == 0 && s.type == MDC_PROTO_T_ERROR ? mdc_proto_code_name(s.error.code) : "(none)";
    char list[128];
    snprintf(list, sizeof list, ",%s,", codes);
    char needle[64];
    snprintf(needle, sizeof needle, ",%s,", got);
    T_CHECK(strstr(list, needle) != NULL, "%s: expected %s, got %s (%s)", what, codes, got,
            rc == 0 ? s.error.msg : "no reply");
    printf("  %-28s -> %-14s %.90s\n", what, got, rc == 0 ? s.error.msg : "");
    mdc_proto_smsg_free(&s);
    T_CHECK(still_alive(), "%s: connection no longer answers", what);
}

static char *valid_request(const char *id) {
    itest_opt_t o = itest_default_opt();
    o.frames_a = 6;
    o.frames_b = 6;
    return itest_request_json(id, &o);
}

static void test_malformed(void) {
    expect_error("not json", "hello there", -1, "bad_json");
    expect_error("truncated", "{\"type\":\"complete\",\"id\":", -1, "bad_json");
    expect_error("array, not object", "[1,2,3]", -1, "bad_json");
    expect_error("trailing bytes", "{\"type\":\"status\"} xyz", -1, "bad_json");
    /* invalid UTF-8 in a text frame: close 1007, on its own connection */
    wsc_t u;
    if (wsc_connect(&u, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0) {
        const char *bad = "{\"type\":\"hello\",\"client\":\"\xc3\x28\",\"version\":1}";
        wsc_send_text(&u, bad, -1);
        wsc_msg_t m;
        int code = -1;
        while (wsc_recv(&u, 5000, &m) == 0) {
            int op = m.opcode;
            if (op == WSC_CLOSE) code = m.close_code;
            wsc_msg_free(&m);
            if (op == WSC_CLOSE) break;
        }
        printf("  %-28s -> close %d\n", "invalid utf-8", code);
        T_CHECK(code == 1007, "invalid utf-8: close %d, want 1007", code);
        wsc_close(&u);
    } else {
        T_CHECK(0, "connect for the UTF-8 case");
    }
    expect_error("empty message", "", 0, "bad_json");
    expect_error("unknown type", "{\"type\":\"dance\",\"id\":\"d1\"}", -1, "unknown_type");
    expect_error("no type", "{\"id\":\"d1\"}", -1, "missing_field");
}

static void test_fields(void) {
    char *req = valid_request("f1");
    char *bad = replace(req, "\"samples\":1", "\"samples\":\"one\"");
    expect_error("samples is a string", bad, -1, "bad_type");
    free(bad);
    bad = replace(req, "\"samples\":1", "\"samples\":0");
    expect_error("samples 0", bad, -1, "out_of_range");
    free(bad);
    bad = replace(req, "\"samples\":1", "\"samples\":9"); /* max_samples 8 */
    expect_error("samples over the limit", bad, -1, "out_of_range");
    free(bad);
    bad = replace(req, "\"steps\":10", "\"steps\":10,\"colour\":\"red\"");
    expect_error("unknown field", bad, -1, "bad_field");
    free(bad);
    bad = replace(req, "\"steps\":10", "\"steps\":10,\"steps\":11");
    expect_error("duplicate field", bad, -1, "bad_field");
    free(bad);
    bad = replace(req, "\"gap\":8,", "");
    expect_error("gap missing", bad, -1, "missing_field");
    free(bad);
    bad = replace(req, "[0,0.9,0]", "[0,NaN,0]");
    expect_error("NaN literal", bad, -1, "not_finite");
    free(bad);
    bad = replace(req, "[0,0.9,0]", "[0,1e400,0]");
    expect_error("1e400", bad, -1, "not_finite");
    free(bad);
    bad = replace(req, "[0,0.9,0]", "[0,0.9]");
    expect_error("joint with 2 coords", bad, -1, "bad_field");
    free(bad);
    bad = replace(req, "\"id\":\"f1\"", "\"id\":\"has space\"");
    expect_error("bad id", bad, -1, "bad_field");
    free(bad);
    free(req);
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 6;
    itest_add_imu(&o, "l_wrist", "nosuchpart", 0, 0);
    req = itest_request_json("imu-bad", &o);
    expect_error("unknown IMU preset", req, -1, "unsupported");
    free(req);
    /* valid protocol, but clip A is shorter than the tiny model's 4 context frames */
    o = itest_default_opt();
    o.frames_a = 2;
    o.frames_b = 6;
    o.gap = 8;
    req = itest_request_json("gap-long", &o);
    wsc_send_text(&g_c, req, -1);
    free(req);
    itest_result_t r;
    int rc = itest_collect(&g_c, "gap-long", 10000, &r);
    T_CHECK(rc == 0 && r.accepted && r.error && strcmp(r.code, "unsupported") == 0,
            "clip shorter than the context: accepted %d code '%s' (%s)", r.accepted, r.code, r.message);
    printf("  %-28s -> %-14s %.90s\n", "clip shorter than context", r.code, r.message);
    itest_result_free(&r);
    T_CHECK(still_alive(), "alive after an engine refusal");
}

static void test_oversize(void) {
    /* max_message_bytes is 65536 for this daemon */
    size_t n = 100000;
    char *big = malloc(n + 1);
    memset(big, ' ', n);
    memcpy(big, "{\"type\":\"status\",\"x_pad\":\"", 26);
    memcpy(big + n - 2, "\"}", 2);
    big[n] = 0;
    expect_error("oversize (one frame)", big, (long) n, "too_large");
    /* the same split into 10 fragments */
    size_t part = n / 10;
    for (int i = 0; i < 10; i++)
        wsc_send_frame(&g_c, i == 0 ? WSC_TEXT : 0, i == 9, big + i * part,
                       i == 9 ? n - 9 * part : part);
    wsc_msg_t m;
    int rc = wsc_recv(&g_c, 5000, &m);
    mdc_proto_smsg_t s;
    mdc_proto_err_t e;
    int ok = rc == 0 && mdc_proto_parse_server(m.data, m.len, NULL, &s, &e) == 0 &&
             s.type == MDC_PROTO_T_ERROR && s.error.code == MDC_PROTO_ETOO_LARGE;
    T_CHECK(ok, "fragmented oversize answered too_large (rc %d: %.100s)", rc, m.data ? m.data : "");
    if (ok) mdc_proto_smsg_free(&s);
    wsc_msg_free(&m);
    T_CHECK(still_alive(), "alive after fragmented oversize (and exactly one error for it)");
    free(big);
}

static void test_binary_from_client(void) {
    wsc_send_frame(&g_c, WSC_BINARY, 1, "MDCB\x01\x01", 6);
    wsc_msg_t m;
    int rc = wsc_recv(&g_c, 5000, &m);
    T_CHECK(rc == 0 && m.data && strstr(m.data, "\"bad_binary\""), "binary -> %.120s",
            m.data ? m.data : "(none)");
    wsc_msg_free(&m);
    T_CHECK(still_alive(), "alive after a binary message");
}

static void test_fragmented_valid_and_full_request(void) {
    char *req = valid_request("frag-1");
    size_t n = strlen(req), k = n / 3;
    wsc_send_frame(&g_c, WSC_TEXT, 0, req, k);
    wsc_send_frame(&g_c, 0, 0, req + k, k);
    wsc_send_frame(&g_c, 0, 1, req + 2 * k, n - 2 * k);
    itest_result_t r;
    int rc = itest_collect(&g_c, "frag-1", 20000, &r);
    T_CHECK(rc == 0 && r.done && r.frames_ok, "fragmented request: rc %d done %d %s %s", rc, r.done,
            r.code, r.message);
    T_CHECK(r.next_frame[0] == 4 + 8 + 3, "frames %d", r.next_frame[0]);
    itest_result_free(&r);
    free(req);
    double errs = itest_get_metric(g_d.port, "mdcd_protocol_errors_total");
    T_CHECK(errs >= 20, "protocol errors counted: %g", errs);
    printf("  mdcd_protocol_errors_total = %g\n", errs);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_model(g_dir, "tiny", 1, "tiny.safetensors", g_model, sizeof g_model) < 0) return 1;
    const char *extra[] = {"--max_message_bytes", "65536", NULL};
    if (mdcd_start(&g_d, g_dir, g_model, extra) < 0) return 1;
    if (wsc_connect(&g_c, g_d.port, MDC_PROTO_SUBPROTOCOL, 2000) < 0) {
        fprintf(stderr, "cannot connect\n");
        return 1;
    }
    T_RUN(test_malformed);
    T_RUN(test_fields);
    T_RUN(test_oversize);
    T_RUN(test_binary_from_client);
    T_RUN(test_fragmented_valid_and_full_request);
    wsc_close(&g_c);
    int code = -1;
    T_CHECK(mdcd_stop(&g_d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
    if (t_failures_) t_failed_++;
    return T_DONE();
}
