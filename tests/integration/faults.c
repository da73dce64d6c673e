/*
 * faults.c - mdcd against the faults an operator and a hostile client found (docs/RELIABILITY.md,
 * "Faults found by probing"). Each case failed before its fix:
 *
 * nan_model: a model file with one NaN in out.bias is refused at start (exit 1, the log names
 *   the tensor) and on SIGHUP (the old model keeps serving and a request still completes).
 * overflow_model: finite weights so large that the network overflows to Inf/NaN on every input.
 *   The request ends with model_fault within seconds instead of repeating step 0 forever, and
 *   the daemon keeps serving the next request (also ending it with model_fault).
 * reload_rss: 30 SIGHUP reloads of a 17.5 MB model (the bundled size; every third file corrupt,
 *   so good and failed reloads both happen), a request after each: the resident size ends
 *   within 5% of where it was after the first request (it grew by the model's size at every
 *   reload), and each replaced model is released while the workers are idle.
 * fd_limit: mdcd under `ulimit -n 256` (soft = hard, so it cannot raise it) with 300 WebSocket
 *   connections held open: it lowers max_connections to fit and refuses the rest, /healthz
 *   answers within 100 ms while they are held, the loop does not spin (CPU time over one
 *   second), the log stays under 100 lines, and when they close a request completes. Before,
 *   accept failed with EMFILE on every poll: 94% CPU and 12 MB/s of log.
 * rfc6455: an unmasked client frame (a text message, or a ping) closes with 1002 (it was
 *   served); a handshake without our subprotocol, or with another one, is answered 400 (it
 *   was dropped with no status); a text frame that is not UTF-8 closes with 1007; at the end
 *   of a drain every open connection gets close 1001 before the exit (clients saw 1006).
 * probes_while_loading: the model path is a FIFO, so the load blocks in open() until the test
 *   opens the other end: meanwhile /healthz answers 200 and /readyz 503 "loading model"
 *   (docs/SERVER.md); then the load fails (not a regular file) and mdcd exits 1.
 */
#include <math.h>
#include <signal.h>
#include <string.h>
#include <sys/wait.h>

#include "itest.h"
#include "model.h"
#include "testutil.h"

static char g_dir[512];
static char g_tiny[600];

/* The tiny model with its tensor `name` changed by edit(); saved as dir/file. */
static int make_edited_model(const char *name, void (*edit)(float *, size_t), const char *file,
                             char *path, size_t n) {
    mdc_model_config_t cfg;
    mdc_error_t err = {{0}};
    mdc_model_t *m = NULL;
    if (mdc_model_config_named("tiny", &cfg, &err) < 0 || mdc_model_new(&cfg, &m, &err) < 0)
        return -1;
    mdc_model_init(m, 5);
    mdc_tensor_t t;
    int rc = mdc_model_find_tensor(m, name, &t);
    if (rc >= 0) {
        edit(t.data, t.numel);
        snprintf(path, n, "%s/%s", g_dir, file);
        rc = mdc_model_save(m, path, &err);
    }
    if (rc < 0) fprintf(stderr, "edited model %s: %s\n", file, err.msg);
    mdc_model_free(m);
    return rc < 0 ? -1 : 0;
}

static void one_nan(float *p, size_t n) {
    (void) n;
    p[0] = NAN;
}

static void huge(float *p, size_t n) {
    for (size_t i = 0; i < n; i++) p[i] = (i % 2 ? -3e38f : 3e38f);
}

static int copy_file(const char *src, const char *dst) {
    char tmp[700];
    snprintf(tmp, sizeof tmp, "%s.tmp", dst);
    size_t n = 0;
    char *b = itest_read_file(src, &n);
    if (!b) return -1;
    FILE *f = fopen(tmp, "wb");
    if (!f) {
        free(b);
        return -1;
    }
    fwrite(b, 1, n, f);
    fclose(f);
    free(b);
    return rename(tmp, dst);
}

/* One small request on a new connection: 0 when it ended, with res filled. */
static int one_request(int port, const char *id, itest_result_t *res, int timeout_ms) {
    wsc_t c;
    itest_result_init(res);
    if (wsc_connect(&c, port, MDC_PROTO_SUBPROTOCOL, 2000) < 0) return -1;
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 25; /* the default config's context (20 and 15 frames) fits */
    char *req = itest_request_json(id, &o);
    int rc = wsc_send_text(&c, req, -1);
    free(req);
    if (rc == 0) rc = itest_collect(&c, id, timeout_ms, res);
    wsc_close(&c);
    return rc;
}

static void test_nan_model(void) {
    char nan_path[600], live[600];
    T_CHECK(make_edited_model("out.bias", one_nan, "nan.safetensors", nan_path, sizeof nan_path) == 0,
            "make the NaN model");
    /* at start: refused, exit 1, the tensor named */
    mdcd_t d;
    T_CHECK(mdcd_start(&d, g_dir, nan_path, NULL) < 0, "mdcd must not serve a NaN model");
    T_CHECK(mdcd_log_count(&d, "msg=\"model load failed\"") == 1, "load failure logged");
    T_CHECK(mdcd_log_count(&d, "tensor 'out.bias' element 0 is NaN") == 1,
            "the log names the tensor and element");
    T_CHECK(mdcd_log_count(&d, "status=ENUMERIC") == 1, "status ENUMERIC logged");

    /* on SIGHUP: refused, the old model keeps serving */
    snprintf(live, sizeof live, "%s/live.safetensors", g_dir);
    T_CHECK(copy_file(g_tiny, live) == 0, "install the good model");
    if (mdcd_start(&d, g_dir, live, NULL) < 0) {
        T_CHECK(0, "daemon start");
        return;
    }
    T_CHECK(copy_file(nan_path, live) == 0, "install the NaN model");
    kill(d.pid, SIGHUP);
    T_CHECK(mdcd_wait_log(&d, "model reload failed; keeping the old model", 1, 5000) == 0,
            "failed reload logged");
    T_CHECK(mdcd_log_count(&d, "tensor 'out.bias' element 0 is NaN") == 1, "reason logged");
    T_CHECK(itest_get_metric(d.port, "mdcd_model_reloads_failed_total") == 1, "failure counted");
    itest_result_t r;
    int rc = one_request(d.port, "after-nan", &r, 10000);
    T_CHECK(rc == 0 && r.done && r.frames_ok, "the old model still serves: rc %d done %d code '%s'",
            rc, r.done, r.code);
    itest_result_free(&r);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

static void test_overflow_model(void) {
    char path[600];
    /* The input projection: every activation after it is +-Inf, the norms make NaN of that. */
    if (make_edited_model("joint_embed.weight", huge, "overflow.safetensors", path,
                          sizeof path) < 0) {
        T_CHECK(0, "make the overflowing model");
        return;
    }
    mdcd_t d;
    if (mdcd_start(&d, g_dir, path, (const char *[]){"--workers", "1", NULL}) < 0) {
        T_CHECK(0, "daemon start (finite weights load)");
        return;
    }
    for (int i = 0; i < 2; i++) {
        itest_result_t r;
        double t0 = itest_now();
        char id[16];
        snprintf(id, sizeof id, "nan-%d", i);
        int rc = one_request(d.port, id, &r, 10000);
        double dt = itest_now() - t0;
        T_CHECK(rc == 0 && !r.done && strcmp(r.code, "model_fault") == 0,
                "request %d ends with model_fault: rc %d done %d code '%s'", i, rc, r.done, r.code);
        T_CHECK(dt < 5.0 * itest_scale(), "request %d ended after %.2f s", i, dt);
        itest_result_free(&r);
    }
    T_CHECK(itest_get_metric(d.port, "mdcd_requests_total{outcome=\"model_fault\"}") == 2,
            "outcome counted");
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

static long rss_kb(pid_t pid) {
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int) pid);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    long kb = -1;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "VmRSS: %ld kB", &kb) == 1) break;
    fclose(f);
    return kb;
}

static void test_reload_rss(void) {
    char big[600], live[600], bad[600];
    if (itest_make_model(g_dir, "default", 7, "default.safetensors", big, sizeof big) < 0) {
        T_CHECK(0, "make a default-config model");
        return;
    }
    snprintf(live, sizeof live, "%s/live-rss.safetensors", g_dir);
    snprintf(bad, sizeof bad, "%s/bad.safetensors", g_dir);
    FILE *f = fopen(bad, "wb");
    if (f) {
        size_t n = 0;
        char *b = itest_read_file(big, &n);
        if (b) fwrite(b, 1, n / 2, f); /* truncated: the reader refuses it after reading */
        free(b);
        fclose(f);
    }
    T_CHECK(copy_file(big, live) == 0, "install the model");
    mdcd_t d;
    if (mdcd_start(&d, g_dir, live, (const char *[]){"--workers", "2", NULL}) < 0) {
        T_CHECK(0, "daemon start");
        return;
    }
    itest_result_t r;
    T_CHECK(one_request(d.port, "warm", &r, 20000) == 0 && r.done, "first request");
    itest_result_free(&r);
    long rss0 = rss_kb(d.pid);
    int good = 0, failed = 0;
    for (int i = 0; i < 30; i++) {
        int ok = i % 3 != 2;
        T_CHECK(copy_file(ok ? big : bad, live) == 0, "install file %d", i);
        kill(d.pid, SIGHUP);
        if (ok) good++; else failed++;
        const char *needle = ok ? "msg=\"model reloaded\"" : "model reload failed";
        T_CHECK(mdcd_wait_log(&d, needle, ok ? good : failed, 10000) == 0, "reload %d logged", i);
        char id[16];
        snprintf(id, sizeof id, "r%d", i);
        T_CHECK(one_request(d.port, id, &r, 20000) == 0 && r.done, "request after reload %d", i);
        itest_result_free(&r);
    }
    /* every replaced generation is released, the last one too, with both workers idle */
    T_CHECK(mdcd_wait_log(&d, "msg=\"model released\"", good, 5000) == 0,
            "%d of %d replaced models released", mdcd_log_count(&d, "msg=\"model released\""), good);
    long rss1 = rss_kb(d.pid);
    printf("  30 reloads (%d good, %d failed): RSS %ld kB -> %ld kB (%+.1f%%)\n", good, failed,
           rss0, rss1, 100.0 * (double) (rss1 - rss0) / (double) rss0);
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    /* The sanitizers' allocators keep freed memory in quarantine: no RSS bound there. */
    printf("  RSS bound not checked under a sanitizer\n");
#else
    T_CHECK(rss0 > 0 && rss1 <= rss0 * 1.05, "RSS %ld kB after reloads, %ld kB before", rss1, rss0);
#endif
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

/* User + system CPU seconds of pid (/proc/pid/stat), or -1. */
static double cpu_seconds(pid_t pid) {
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int) pid);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    const char *p = strrchr(buf, ')');
    unsigned long ut = 0, st = 0;
    if (!p || sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2)
        return -1;
    return (double) (ut + st) / (double) sysconf(_SC_CLK_TCK);
}

static int count_lines(const char *path) {
    char *t = itest_read_file(path, NULL);
    int n = 0;
    for (const char *p = t; p && *p; p++) n += *p == '\n';
    free(t);
    return n;
}

static void test_fd_limit(void) {
    enum { N = 300 };
    setenv("MDC_ITEST_NOFILE", "256", 1);
    mdcd_t d;
    int rc = mdcd_start(&d, g_dir, g_tiny, NULL);
    unsetenv("MDC_ITEST_NOFILE");
    if (rc < 0) {
        T_CHECK(0, "daemon start under ulimit -n 256");
        return;
    }
    T_CHECK(mdcd_log_count(&d, "max_connections lowered to fit the descriptor limit") == 1,
            "max_connections clamp logged");
    static wsc_t c[N];
    int open = 0;
    for (int i = 0; i < N; i++) {
        if (wsc_connect(&c[open], d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0) open++;
    }
    T_CHECK(open > 150 && open < N, "%d of %d connections accepted", open, N);
    double worst = 0;
    for (int i = 0; i < 5; i++) {
        int st = 0;
        char *body = NULL;
        double t0 = itest_now();
        rc = itest_http_get(d.port, "/healthz", &st, &body);
        double dt = itest_now() - t0;
        free(body);
        T_CHECK(rc == 0 && st == 200, "/healthz with %d connections open: rc %d status %d", open,
                rc, st);
        if (dt > worst) worst = dt;
    }
    T_CHECK(worst < 0.100 * itest_scale(), "/healthz took up to %.1f ms", worst * 1e3);
    double c0 = cpu_seconds(d.pid);
    itest_sleep_ms(1000);
    double cpu = cpu_seconds(d.pid) - c0;
    T_CHECK(c0 >= 0 && cpu < 0.2, "daemon used %.2f s of CPU in 1 s while at the limit", cpu);
    for (int i = 0; i < open; i++) wsc_close(&c[i]);
    itest_result_t r;
    double end = itest_now() + 5.0;
    do {
        rc = one_request(d.port, "after-limit", &r, 10000);
        if (rc == 0 && r.done) break;
        itest_result_free(&r);
        itest_sleep_ms(100);
    } while (itest_now() < end);
    T_CHECK(rc == 0 && r.done, "a request after the connections closed: rc %d code '%s'", rc, r.code);
    itest_result_free(&r);
    int lines = count_lines(d.log);
    printf("  ulimit -n 256: %d of %d connections held, /healthz worst %.1f ms, %.2f s CPU in 1 s, "
           "%d log lines\n", open, N, worst * 1e3, cpu, lines);
    T_CHECK(lines < 100, "%d log lines", lines);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

/* One unmasked frame (fin, opcode, payload < 126 bytes), as no client may send it. */
static int send_unmasked(wsc_t *c, int opcode, const char *payload) {
    unsigned char buf[160];
    size_t n = strlen(payload);
    if (n >= 126) return -1;
    buf[0] = (unsigned char) (0x80 | opcode);
    buf[1] = (unsigned char) n;
    memcpy(buf + 2, payload, n);
    return itest_write_all(c->fd, buf, n + 2);
}

/* Reads until a close frame: its code, or -1 when the connection ends without one. */
static int close_code(wsc_t *c, int timeout_ms) {
    for (;;) {
        wsc_msg_t m;
        if (wsc_recv(c, timeout_ms, &m) < 0) return -1;
        int op = m.opcode, code = m.close_code;
        wsc_msg_free(&m);
        if (op == WSC_CLOSE) return code;
    }
}

static void test_rfc6455(void) {
    mdcd_t d;
    if (mdcd_start(&d, g_dir, g_tiny, NULL) < 0) {
        T_CHECK(0, "daemon start");
        return;
    }
    wsc_t c;
    /* 1: unmasked text frame */
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    send_unmasked(&c, WSC_TEXT, "{\"type\":\"hello\",\"version\":1}");
    int code = close_code(&c, 3000);
    T_CHECK(code == 1002, "unmasked text frame: close %d (want 1002)", code);
    wsc_close(&c);
    /* 2: unmasked ping (no RECEIVE callback; the sweep closes it) */
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    send_unmasked(&c, WSC_PING, "p");
    code = close_code(&c, 3000);
    T_CHECK(code == 1002, "unmasked ping: close %d (want 1002)", code);
    wsc_close(&c);
    /* 3: masked frames still work on a fresh connection */
    itest_result_t r;
    T_CHECK(one_request(d.port, "masked", &r, 10000) == 0 && r.done, "a masked request completes");
    itest_result_free(&r);
    /* 4: subprotocol missing or wrong: 400 */
    int st = 0;
    int rc = wsc_connect_ex(&c, d.port, NULL, NULL, 2000, &st);
    T_CHECK(rc < 0 && st == 400, "no subprotocol: rc %d HTTP %d (want 400)", rc, st);
    if (rc == 0) wsc_close(&c);
    rc = wsc_connect_ex(&c, d.port, "mdc.v9", NULL, 2000, &st);
    T_CHECK(rc < 0 && st == 400, "subprotocol mdc.v9: rc %d HTTP %d (want 400)", rc, st);
    if (rc == 0) wsc_close(&c);
    rc = wsc_connect_ex(&c, d.port, "chat, mdc.v1", NULL, 2000, &st);
    T_CHECK(rc == 0 && st == 101, "subprotocol list 'chat, mdc.v1': rc %d HTTP %d", rc, st);
    if (rc == 0) wsc_close(&c);
    T_CHECK(mdcd_log_count(&d, "reason=subprotocol") >= 1, "refusal logged with its reason");
    /* 5: invalid UTF-8 in a text frame: 1007 */
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    wsc_send_frame(&c, WSC_TEXT, 1, "{\"type\":\"\xff\xfe\"}", 13);
    code = close_code(&c, 3000);
    T_CHECK(code == 1007, "invalid UTF-8: close %d (want 1007)", code);
    wsc_close(&c);
    /* 6: drain: open idle connections get 1001 before the exit */
    wsc_t idle[3];
    int n_idle = 0;
    for (int i = 0; i < 3; i++)
        if (wsc_connect(&idle[n_idle], d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0) n_idle++;
    T_CHECK(n_idle == 3, "3 idle connections");
    kill(d.pid, SIGTERM);
    int n1001 = 0;
    for (int i = 0; i < n_idle; i++) {
        code = close_code(&idle[i], 5000);
        n1001 += code == 1001;
        if (code != 1001) printf("  connection %d: close %d\n", i, code);
        wsc_close(&idle[i]);
    }
    T_CHECK(n1001 == n_idle, "%d of %d connections got close 1001 at the exit", n1001, n_idle);
    int ec = -1;
    T_CHECK(mdcd_stop(&d, 0, 15000, &ec) == 0 && ec == 0, "exit code %d", ec);
    printf("  RFC 6455: unmasked -> 1002, bad subprotocol -> 400, bad UTF-8 -> 1007, drain -> 1001\n");
}

static void test_probes_while_loading(void) {
    char fifo[600];
    mdcd_t d = {0};
    snprintf(fifo, sizeof fifo, "%s/slow.safetensors", g_dir);
    snprintf(d.log, sizeof d.log, "%.400s/loading.log", g_dir);
    const char *log = d.log;
    if (mkfifo(fifo, 0600) < 0) {
        T_CHECK(0, "mkfifo %s", fifo);
        return;
    }
    const char *bd = getenv("MDC_BUILD_DIR");
    char bin[512];
    snprintf(bin, sizeof bin, "%s/server/mdcd", bd && *bd ? bd : "build");
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 1), dup2(fd, 2), close(fd);
        execl(bin, bin, "--listen", "127.0.0.1", "--port", "0", "--model", fifo, "--web_root",
              g_dir, (char *) NULL);
        _exit(127);
    }
    d.pid = pid;
    double end = itest_now() + 10.0;
    while (!d.port && itest_now() < end) {
        char *t = itest_read_file(log, NULL);
        const char *p = t ? strstr(t, "msg=\"listening\"") : NULL;
        const char *q = p ? strstr(p, " port=") : NULL;
        if (q) d.port = atoi(q + 6);
        free(t);
        itest_sleep_ms(20);
    }
    T_CHECK(d.port > 0, "listening while the model loads");
    int st = 0;
    char *body = NULL;
    T_CHECK(itest_http_get(d.port, "/healthz", &st, &body) == 0 && st == 200,
            "/healthz during the load: %d", st);
    free(body);
    body = NULL;
    T_CHECK(itest_http_get(d.port, "/readyz", &st, &body) == 0 && st == 503 && body &&
                strstr(body, "loading model"),
            "/readyz during the load: %d '%s'", st, body ? body : "");
    free(body);
    int w = open(fifo, O_WRONLY); /* lets the blocked open() return; EOF at once */
    if (w >= 0) close(w);
    int code = -1;
    T_CHECK(mdcd_stop(&d, 0, 15000, &code) == 0 && code == 1, "exit code %d after the failed load",
            code);
    T_CHECK(mdcd_log_count(&d, "not a regular file") == 1, "the failure says why");
    unlink(fifo);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_model(g_dir, "tiny", 3, "tiny.safetensors", g_tiny, sizeof g_tiny) < 0) return 1;
    T_RUN(test_nan_model);
    T_RUN(test_overflow_model);
    T_RUN(test_reload_rss);
    T_RUN(test_fd_limit);
    T_RUN(test_rfc6455);
    T_RUN(test_probes_while_loading);
    return T_DONE();
}
