/*
 * security.c - issue 7 part 4: the bearer token, the Origin allow-list, the per-address
 * connection cap, TLS (plain, mutual, bad paths) and the client-controlled size limits, each
 * with its refusal.
 *
 * Each feature gets its own daemon on a loopback port with only that feature configured, so
 * a refusal can only come from the check under test. Every refusal is checked twice: what the
 * client sees (the HTTP status of the upgrade answer, or no handshake at all for TLS) and
 * that the connection that should work does work (a hello round trip or a whole request).
 *
 * The wss:// client is `openssl s_client` (Debian package openssl) holding one end of a
 * socketpair: the test's own WebSocket code runs unchanged on the other end, so no TLS
 * library is linked into the tests. The test skips when openssl is missing.
 */
#include "itest.h"
#include "testutil.h"

#define TOKEN "s3cret-token-0123456789abcdef"

static char g_dir[256], g_model[512];

/* A hello round trip on an open connection: 1 when the server answered with its hello. */
static int hello_ok(wsc_t *c) {
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(c, "{\"type\":\"hello\",\"version\":1}", -1, &s, 5000);
    int ok = rc == 0 && s.type == MDC_PROTO_T_HELLO;
    mdc_proto_smsg_free(&s);
    return ok;
}

/* One small request to the end: 1 when it ended with `done` and a whole, ordered stream. */
static int request_ok(wsc_t *c, const char *id) {
    itest_opt_t o = itest_default_opt();
    o.steps = 4;
    char *req = itest_request_json(id, &o);
    int sent = req && wsc_send_text(c, req, -1) == 0;
    free(req);
    if (!sent) return 0;
    itest_result_t r;
    int rc = itest_collect(c, id, 20000, &r);
    int ok = rc == 0 && r.done && r.frames_ok && r.next_frame[0] == r.done_frames && r.done_frames > 0;
    if (!ok) fprintf(stderr, "request %s: rc %d done %d error '%s' %s\n", id, rc, r.done, r.code, r.message);
    itest_result_free(&r);
    return ok;
}

static int write_file(const char *path, const char *text) {
    FILE *f = fopen(path, "w");
    if (!f) return -1;
    fputs(text, f);
    return fclose(f);
}

static int run_quiet(const char *cmd) {
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/* ------------------------------------------------------------------ token and Origin */

static void test_token(void) {
    char tok[300];
    snprintf(tok, sizeof tok, "%s/token", g_dir);
    T_CHECK(write_file(tok, TOKEN "\n") == 0, "write %s", tok); /* trailing newline ignored */
    /* readable by others: the daemon starts, and warns naming the mode */
    chmod(tok, 0644);
    mdcd_t w;
    if (mdcd_start(&w, g_dir, g_model, (const char *[]){"--token_file", tok, NULL}) == 0) {
        T_CHECK(mdcd_log_count(&w, "msg=\"token file is readable by other users\"") == 1 &&
                    mdcd_log_count(&w, "mode=0644") == 1,
                "a 0644 token file is warned about");
        int wc = -1;
        T_CHECK(mdcd_stop(&w, SIGTERM, 15000, &wc) == 0 && wc == 0, "exit code %d", wc);
    } else {
        T_CHECK(0, "daemon start with a 0644 token file");
    }
    chmod(tok, 0600);
    mdcd_t d;
    const char *extra[] = {"--token_file", tok, NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with a token");
        return;
    }
    wsc_t c;
    int st = -1;
    int rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    printf("  no token: upgrade -> %d\n", st);
    T_CHECK(rc < 0 && st == 401, "no token: rc %d, HTTP %d (want 401)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL,
                        "Authorization: Bearer s3cret-token-0123456789abcdeX\r\n", 3000, &st);
    printf("  wrong token (last character differs): upgrade -> %d\n", st);
    T_CHECK(rc < 0 && st == 401, "wrong token: rc %d, HTTP %d (want 401)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Authorization: Bearer s3cret\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 401, "a prefix of the token: rc %d, HTTP %d (want 401)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Authorization: Basic " TOKEN "\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 401, "Basic instead of Bearer: rc %d, HTTP %d (want 401)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Authorization: Bearer " TOKEN "\r\n", 3000, &st);
    printf("  right token: upgrade -> %d\n", st);
    T_CHECK(rc == 0 && st == 101, "right token: rc %d, HTTP %d (want 101)", rc, st);
    if (rc == 0) {
        T_CHECK(request_ok(&c, "tok-1"), "a request on the authorised connection completes");
        wsc_close(&c);
    }
    T_CHECK(mdcd_log_count(&d, "msg=\"connection refused\" reason=token status=401") == 4,
            "4 token refusals logged");
    T_CHECK(mdcd_log_count(&d, "token file is readable by other users") == 0,
            "no permission warning for a 0600 token file");
    /* probes stay open, /metrics needs the token */
    char *body = NULL;
    T_CHECK(itest_http_get(d.port, "/healthz", &st, &body) == 0 && st == 200, "/healthz without token: %d", st);
    free(body);
    T_CHECK(itest_http_get(d.port, "/readyz", &st, &body) == 0 && st == 200, "/readyz without token: %d", st);
    free(body);
    T_CHECK(itest_http_get(d.port, "/metrics", &st, &body) == 0 && st == 401, "/metrics without token: %d", st);
    free(body);
    /* /metrics with the token, by hand (itest_http_get sends no headers) */
    int fd = itest_dial(d.port, 2000);
    const char *rq = "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " TOKEN
                     "\r\nConnection: close\r\n\r\n";
    char head[64] = "";
    if (fd >= 0 && itest_write_all(fd, rq, strlen(rq)) == 0)
        itest_read_exact(fd, head, 12, itest_now() + 5);
    if (fd >= 0) close(fd);
    T_CHECK(strncmp(head, "HTTP/1.1 200", 12) == 0, "/metrics with the token: '%.12s'", head);
    /* the token never appears in the log or in --print-config */
    T_CHECK(mdcd_log_count(&d, TOKEN) == 0, "token not in the log");
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);

    /* a token file that is missing or too short stops the start, naming the file */
    char shortf[300];
    snprintf(shortf, sizeof shortf, "%s/short-token", g_dir);
    write_file(shortf, "abc\n");
    const char *bad1[] = {"--token_file", shortf, NULL};
    T_CHECK(mdcd_start(&d, g_dir, g_model, bad1) < 0, "a 3-character token is refused at start");
    T_CHECK(mdcd_log_count(&d, "short-token: the token has 3 characters") == 1, "message names the file");
}

static void test_origin(void) {
    mdcd_t d;
    const char *extra[] = {"--allowed_origins", "https://app.example, http://localhost:8080", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with allowed_origins");
        return;
    }
    wsc_t c;
    int st = -1;
    int rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Origin: https://evil.example\r\n", 3000, &st);
    printf("  Origin https://evil.example: upgrade -> %d\n", st);
    T_CHECK(rc < 0 && st == 403, "unlisted origin: rc %d, HTTP %d (want 403)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Origin: https://app.example.evil\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 403, "a listed origin as a prefix: rc %d, HTTP %d (want 403)", rc, st);
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, "Origin: http://app.example\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 403, "other scheme: rc %d, HTTP %d (want 403)", rc, st);
    const char *good[2] = {"Origin: https://app.example\r\n", "Origin: http://localhost:8080\r\n"};
    for (int i = 0; i < 2; i++) {
        rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, good[i], 3000, &st);
        T_CHECK(rc == 0 && st == 101, "listed origin %d: rc %d, HTTP %d", i, rc, st);
        if (rc == 0) {
            T_CHECK(hello_ok(&c), "hello on listed origin %d", i);
            wsc_close(&c);
        }
    }
    /* no Origin at all: not a browser, allowed (documented) */
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    T_CHECK(rc == 0 && st == 101, "no Origin: rc %d, HTTP %d (want 101)", rc, st);
    if (rc == 0) {
        T_CHECK(request_ok(&c, "org-1"), "a request without Origin completes");
        wsc_close(&c);
    }
    T_CHECK(mdcd_log_count(&d, "reason=origin status=403") == 3, "3 origin refusals logged");
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

/* ------------------------------------------------------------------ per-address cap */

static void test_per_address(void) {
    enum { N = 3 };
    mdcd_t d;
    const char *extra[] = {"--max_connections_per_address", "3", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with max_connections_per_address");
        return;
    }
    wsc_t c[N + 1];
    int ok = 0, st = -1;
    for (int i = 0; i < N; i++) ok += wsc_connect_ex(&c[i], d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st) == 0;
    T_CHECK(ok == N, "%d of %d connections from 127.0.0.1 open", ok, N);
    int rc = wsc_connect_ex(&c[N], d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    printf("  connection %d from 127.0.0.1 with %d open: upgrade -> %d\n", N + 1, N, st);
    T_CHECK(rc < 0 && st == 429, "connection N+1: rc %d, HTTP %d (want 429)", rc, st);
    /* X-Real-IP from an untrusted peer is ignored: it cannot dodge the cap */
    rc = wsc_connect_ex(&c[N], d.port, MDC_PROTO_SUBPROTOCOL, "X-Real-IP: 10.9.9.9\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 429, "forged X-Real-IP: rc %d, HTTP %d (want 429)", rc, st);
    /* the N open ones are unaffected and usable */
    int usable = 0;
    for (int i = 0; i < N && i < ok; i++) usable += hello_ok(&c[i]);
    T_CHECK(usable == N, "%d of %d open connections answer hello", usable, N);
    T_CHECK(request_ok(&c[0], "cap-1"), "a request on an open connection completes");
    T_CHECK(itest_get_metric(d.port, "mdcd_connections_refused_total") == 2, "refusals counted");
    /* closing one frees a place */
    wsc_close(&c[N - 1]);
    double end = itest_now() + 5.0 * itest_scale();
    while (itest_now() < end && itest_get_metric(d.port, "mdcd_connections") != N - 1) itest_sleep_ms(20);
    rc = wsc_connect_ex(&c[N - 1], d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    T_CHECK(rc == 0 && st == 101, "after a close a new connection is allowed: rc %d, HTTP %d", rc, st);
    for (int i = 0; i < N; i++) wsc_close(&c[i]);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

/* Behind a trusted proxy (here 127.0.0.1 itself) the cap counts X-Real-IP addresses. */
static void test_trusted_proxy(void) {
    mdcd_t d;
    const char *extra[] = {"--max_connections_per_address", "2", "--trusted_proxies",
                           "192.0.2.7, 127.0.0.1", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with trusted_proxies");
        return;
    }
    wsc_t a[3], b;
    int st = -1, ok = 0;
    for (int i = 0; i < 2; i++)
        ok += wsc_connect_ex(&a[i], d.port, MDC_PROTO_SUBPROTOCOL, "X-Real-IP: 10.0.0.1\r\n", 3000, &st) == 0;
    T_CHECK(ok == 2, "2 connections for client 10.0.0.1 (%d)", ok);
    int rc = wsc_connect_ex(&a[2], d.port, MDC_PROTO_SUBPROTOCOL, "X-Real-IP: 10.0.0.1\r\n", 3000, &st);
    T_CHECK(rc < 0 && st == 429, "third for 10.0.0.1: rc %d, HTTP %d (want 429)", rc, st);
    rc = wsc_connect_ex(&b, d.port, MDC_PROTO_SUBPROTOCOL, "X-Real-IP: 10.0.0.2\r\n", 3000, &st);
    T_CHECK(rc == 0 && st == 101, "another client through the same proxy: rc %d, HTTP %d", rc, st);
    if (rc == 0) {
        T_CHECK(hello_ok(&b), "hello for 10.0.0.2");
        wsc_close(&b);
    }
    T_CHECK(mdcd_log_count(&d, "detail=\"10.0.0.1 has 2 connections open") == 1, "refusal names the client");
    for (int i = 0; i < ok; i++) wsc_close(&a[i]);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

/* ------------------------------------------------------------------ TLS */

/* A TLS tunnel: `openssl s_client` connected to port, holding one end of a socketpair; the
 * other end (returned) carries plain bytes. extra_args: more s_client arguments (may be ""). */
static int tls_tunnel(int port, const char *extra_args, pid_t *pid) {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) return -1;
    char cmd[1024];
    snprintf(cmd, sizeof cmd,
             "exec openssl s_client -quiet -nocommands -connect 127.0.0.1:%d %s 2>/dev/null", port,
             extra_args);
    *pid = fork();
    if (*pid < 0) return -1;
    if (*pid == 0) {
        dup2(sv[1], 0);
        dup2(sv[1], 1);
        close(sv[0]);
        close(sv[1]);
        execl("/bin/sh", "sh", "-c", cmd, (char *) NULL);
        _exit(127);
    }
    close(sv[1]);
    return sv[0];
}

static void tunnel_end(pid_t pid) {
    if (pid <= 0) return;
    kill(pid, SIGTERM);
    waitpid(pid, NULL, 0);
}

static void test_tls(void) {
    char cert[300], key[300], cmd[1200];
    snprintf(cert, sizeof cert, "%s/cert.pem", g_dir);
    snprintf(key, sizeof key, "%s/key.pem", g_dir);
    snprintf(cmd, sizeof cmd,
             "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=127.0.0.1 -keyout %s "
             "-out %s >/dev/null 2>&1", key, cert);
    if (run_quiet(cmd) != 0) {
        T_CHECK(0, "openssl req failed: %s", cmd);
        return;
    }
    mdcd_t d;
    const char *extra[] = {"--tls_cert", cert, "--tls_key", key, NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with TLS");
        return;
    }
    T_CHECK(mdcd_log_count(&d, "tls=on") == 1, "listening line says tls=on");
    /* wss:// through the tunnel: handshake, hello, a whole request */
    pid_t tp = 0;
    int fd = tls_tunnel(d.port, "", &tp);
    wsc_t c;
    int st = -1;
    int rc = wsc_upgrade_fd(&c, fd, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 5000, &st);
    printf("  wss:// upgrade through TLS -> %d\n", st);
    T_CHECK(rc == 0 && st == 101, "wss:// upgrade: rc %d, HTTP %d", rc, st);
    if (rc == 0) {
        T_CHECK(hello_ok(&c), "hello over TLS");
        T_CHECK(request_ok(&c, "tls-1"), "a request over TLS completes");
        wsc_close(&c);
    }
    tunnel_end(tp);
    /* an unmasked frame over TLS closes with 1002 too (the check reads what SSL_read gives) */
    fd = tls_tunnel(d.port, "", &tp);
    rc = wsc_upgrade_fd(&c, fd, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 5000, &st);
    if (rc == 0) {
        static const unsigned char unmasked[] = {0x81, 2, '{', '}'};
        itest_write_all(c.fd, unmasked, sizeof unmasked);
        int code = -1;
        wsc_msg_t m;
        while (wsc_recv(&c, 5000, &m) == 0) {
            int op = m.opcode;
            if (op == WSC_CLOSE) code = m.close_code;
            wsc_msg_free(&m);
            if (op == WSC_CLOSE) break;
        }
        printf("  unmasked frame over TLS -> close %d\n", code);
        T_CHECK(code == 1002, "unmasked frame over TLS: close %d (want 1002)", code);
        wsc_close(&c);
    } else {
        T_CHECK(0, "second wss:// upgrade: rc %d, HTTP %d", rc, st);
    }
    tunnel_end(tp);
    /* plain ws:// to the TLS port gets no handshake */
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    printf("  plain ws:// to the TLS port: rc %d, HTTP status %d\n", rc, st);
    T_CHECK(rc < 0 && st == 0, "plain ws:// on the TLS port: rc %d, HTTP %d (want no answer)", rc, st);
    if (rc == 0) wsc_abort(&c);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);

    /* mutual TLS: the self-signed certificate is its own CA; without a client certificate
     * the TLS handshake fails, with it the request completes */
    const char *mtls[] = {"--tls_cert", cert, "--tls_key", key, "--tls_ca", cert, NULL};
    if (mdcd_start(&d, g_dir, g_model, mtls) < 0) {
        T_CHECK(0, "daemon start with tls_ca");
        return;
    }
    fd = tls_tunnel(d.port, "", &tp);
    rc = wsc_upgrade_fd(&c, fd, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 3000, &st);
    printf("  mutual TLS without a client certificate: rc %d, HTTP %d\n", rc, st);
    T_CHECK(rc < 0 && st == 0, "mutual TLS, no client cert: rc %d, HTTP %d (want no answer)", rc, st);
    if (rc == 0) wsc_abort(&c);
    tunnel_end(tp);
    char args[700];
    snprintf(args, sizeof args, "-cert %s -key %s", cert, key);
    fd = tls_tunnel(d.port, args, &tp);
    rc = wsc_upgrade_fd(&c, fd, d.port, MDC_PROTO_SUBPROTOCOL, NULL, 5000, &st);
    T_CHECK(rc == 0 && st == 101, "mutual TLS with the client cert: rc %d, HTTP %d", rc, st);
    if (rc == 0) {
        T_CHECK(request_ok(&c, "mtls-1"), "a request over mutual TLS completes");
        wsc_close(&c);
    }
    tunnel_end(tp);
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);

    /* bad paths and bad files stop the start with a message naming the file */
    char missing[300];
    snprintf(missing, sizeof missing, "%s/no-such-cert.pem", g_dir);
    const char *bad[] = {"--tls_cert", missing, "--tls_key", key, NULL};
    T_CHECK(mdcd_start(&d, g_dir, g_model, bad) < 0, "a missing tls_cert is refused at start");
    T_CHECK(mdcd_log_count(&d, "reason=\"tls_cert ") == 1 && mdcd_log_count(&d, "no-such-cert.pem: No such file") == 1,
            "the message names the missing file (log %s)", d.log);
    T_CHECK(mdcd_log_count(&d, "msg=\"exit\" code=1") == 1, "exit code 1 logged");
    const char *notpem[] = {"--tls_cert", key, "--tls_key", key, NULL}; /* a key is no cert */
    T_CHECK(mdcd_start(&d, g_dir, g_model, notpem) < 0, "a key given as tls_cert is refused at start");
    T_CHECK(mdcd_log_count(&d, "msg=\"could not set up TLS\"") == 1, "TLS set-up failure logged (log %s)", d.log);
    const char *half[] = {"--tls_cert", cert, NULL};
    T_CHECK(mdcd_start(&d, g_dir, g_model, half) < 0, "tls_cert without tls_key is refused");
    T_CHECK(mdcd_log_count(&d, "tls_cert and tls_key go together") == 1, "the message says why");
}

/* ------------------------------------------------------------------ sizes */

static void test_limits(void) {
    mdcd_t d;
    const char *extra[] = {"--max_chunk", "50", "--max_sensors", "1", "--max_rate", "200",
                           "--max_deadline_ms", "1000", "--max_header_bytes", "2048",
                           "--max_frames", "12", "--max_gap", "8", "--max_samples", "2",
                           "--max_steps", "8", NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with tight limits");
        return;
    }
    wsc_t c;
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 3000) == 0, "connect");
    enum { NC = 9 };
    struct {
        const char *what;
        itest_opt_t o;
    } cases[NC];
    for (int i = 0; i < NC; i++) cases[i].o = itest_default_opt(), cases[i].o.steps = 4;
    cases[0].what = "chunk 51 > max_chunk 50";
    cases[0].o.chunk = 51;
    cases[1].what = "2 sensors > max_sensors 1";
    itest_add_imu(&cases[1].o, "l_wrist", "", 0, 0);
    itest_add_imu(&cases[1].o, "r_wrist", "", 0, 0);
    cases[2].what = "IMU rate 400 > max_rate 200";
    itest_add_imu(&cases[2].o, "l_wrist", "", 400, 0);
    cases[3].what = "deadline 5000 > max_deadline_ms 1000";
    cases[3].o.deadline_ms = 5000;
    cases[4].what = "clip of 13 frames > max_frames 12";
    cases[4].o.frames_a = 13;
    cases[5].what = "gap 9 > max_gap 8";
    cases[5].o.gap = 9;
    cases[6].what = "3 samples > max_samples 2";
    cases[6].o.samples = 3;
    cases[7].what = "9 steps > max_steps 8";
    cases[7].o.steps = 9;
    cases[8].what = "id of 65 characters > 64";
    for (int i = 0; i < NC; i++) {
        char *req = itest_request_json("ID-PLACEHOLDER", &cases[i].o);
        char *p = req ? strstr(req, "ID-PLACEHOLDER") : NULL;
        T_CHECK(p != NULL, "encode %s", cases[i].what);
        if (!p) {
            free(req);
            continue;
        }
        /* the id is spliced in as text: the client encoder would refuse a 65-character id */
        char id[80];
        if (i == 8) memset(id, 'x', 65), id[65] = 0;
        else snprintf(id, sizeof id, "lim-%d", i);
        size_t n = strlen(req) + 80;
        char *msg = malloc(n);
        snprintf(msg, n, "%.*s%s%s", (int) (p - req), req, id, p + strlen("ID-PLACEHOLDER"));
        free(req);
        mdc_proto_smsg_t r;
        int rc = itest_roundtrip(&c, msg, -1, &r, 10000);
        free(msg);
        const char *code = rc == 0 && r.type == MDC_PROTO_T_ERROR ? mdc_proto_code_name(r.error.code) : "?";
        printf("  %-40s -> %s: %.110s\n", cases[i].what, rc == 0 ? mdc_proto_type_name(r.type) : "no reply",
               rc == 0 && r.type == MDC_PROTO_T_ERROR ? r.error.msg : "");
        int want = i == 8 ? strcmp(code, "bad_field") == 0
                          : strcmp(code, "out_of_range") == 0 || strcmp(code, "too_large") == 0;
        T_CHECK(rc == 0 && r.type == MDC_PROTO_T_ERROR && want, "%s: rc %d, reply %s, code %s",
                cases[i].what, rc, rc == 0 ? mdc_proto_type_name(r.type) : "none", code);
        mdc_proto_smsg_free(&r);
    }
    /* a request at every limit still works (12-frame clips, gap 8, 2 samples, 8 steps,
     * chunk 50, one sensor at 200 Hz, deadline 1 s) */
    itest_opt_t o = itest_default_opt();
    o.steps = 8;
    o.samples = 2;
    o.chunk = 50;
    o.deadline_ms = 1000;
    itest_add_imu(&o, "l_wrist", "", 200, 0);
    char *req = itest_request_json("lim-ok", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    itest_result_t r;
    int rc = itest_collect(&c, "lim-ok", 20000, &r);
    T_CHECK(rc == 0 && r.done, "a request inside the limits completes: '%s' %s", r.code, r.message);
    itest_result_free(&r);
    wsc_close(&c);
    /* headers larger than max_header_bytes: no upgrade */
    char big[3000];
    memset(big, 'a', sizeof big);
    memcpy(big, "X-Pad: ", 7);
    memcpy(big + sizeof big - 3, "\r\n", 3);
    int st = -1;
    rc = wsc_connect_ex(&c, d.port, MDC_PROTO_SUBPROTOCOL, big, 3000, &st);
    printf("  %zu bytes of headers > max_header_bytes 2048: rc %d, HTTP %d\n", sizeof big, rc, st);
    T_CHECK(rc < 0 && st != 101, "oversize headers refused: rc %d, HTTP %d", rc, st);
    if (rc == 0) wsc_abort(&c);
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 3000) == 0 && hello_ok(&c),
            "the daemon still serves after the oversize handshake");
    wsc_close(&c);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_model(g_dir, "tiny", 1, "tiny.safetensors", g_model, sizeof g_model) < 0) return 1;
    T_RUN(test_token);
    T_RUN(test_origin);
    T_RUN(test_per_address);
    T_RUN(test_trusted_proxy);
    T_RUN(test_limits);
    if (run_quiet("openssl version >/dev/null 2>&1") != 0) {
        T_SKIP_RUN(test_tls, "openssl not installed (Debian package openssl)");
    } else {
        T_RUN(test_tls);
    }
    return T_DONE();
}
