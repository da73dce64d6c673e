/*
 * signals.c - operations under signals.
 *
 * SIGTERM under load: 16 clients with requests in flight (some short, some far too long for
 * the drain deadline), SIGTERM, then a new request: it is refused with `shutting_down`,
 * /readyz turns 503, every request accepted before the signal ends with `done` or an
 * explicit `shutting_down` error (none silently lost), and mdcd exits 0 close to its
 * drain_timeout.
 *
 * SIGHUP: the model file is replaced by garbage and SIGHUP sent: the reload fails, the log
 * says why, and the old model keeps serving (same parameter count in hello, a request still
 * completes). Then a different valid model is put in place while a long request runs: the
 * reload succeeds, hello reports the new model, and the running request finishes on the old
 * one.
 *
 * No case depends on how fast the machine is (issue 15: both failed under TSan on a loaded
 * machine). SIGTERM is sent once a short request has ended with done (waited for, not slept
 * for), so "at least one done" holds however slow the steps are; the long ones (1000 steps)
 * cannot finish in a 1.5 s drain on any machine. The exit-time bound adds twice the time a
 * short request took in this run, the machine's speed measured beside it. Waits are for a condition with a deadline
 * that only a stalled daemon reaches: the request across the reload is followed while its
 * messages keep coming (each one restarts a 20 s stall timer), not for a fixed 30 s.
 */
#include <pthread.h>
#include <sys/un.h>

#include "itest.h"
#include "testutil.h"

#define N_CLIENTS 16

static char g_dir[256], g_slow[512], g_tiny[512];

/* A stand-in for systemd's notify socket: a datagram socket whose path goes in NOTIFY_SOCKET. */
static int notify_open(char *path, size_t n) {
    snprintf(path, n, "%.90s/notify.sock", g_dir);
    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    struct sockaddr_un a;
    memset(&a, 0, sizeof a);
    a.sun_family = AF_UNIX;
    snprintf(a.sun_path, sizeof a.sun_path, "%.100s", path);
    unlink(path);
    if (fd < 0 || bind(fd, (struct sockaddr *) &a, sizeof a) != 0) return -1;
    return fd;
}

/* Appends every pending datagram to log (newline-separated). */
static void notify_drain(int fd, char *log, size_t cap) {
    char buf[512];
    for (;;) {
        ssize_t k = recv(fd, buf, sizeof buf - 1, 0);
        if (k <= 0) break;
        buf[k] = 0;
        size_t l = strlen(log);
        snprintf(log + l, cap - l, "%s\n", buf);
    }
}

/* systemd reads its notify socket promptly; so must we, or a full datagram queue (10 by
 * default) would block the daemon's sd_notify. */
typedef struct notify_reader {
    int fd, stop;
    char *log;
    size_t cap;
    pthread_mutex_t lock;
} notify_reader_t;

static void *notify_thread(void *arg) {
    notify_reader_t *nr = arg;
    while (!__atomic_load_n(&nr->stop, __ATOMIC_SEQ_CST)) {
        struct pollfd pf = {nr->fd, POLLIN, 0};
        if (poll(&pf, 1, 50) > 0) {
            pthread_mutex_lock(&nr->lock);
            notify_drain(nr->fd, nr->log, nr->cap);
            pthread_mutex_unlock(&nr->lock);
        }
    }
    return NULL;
}

static void test_sigterm_under_load(void) {
    mdcd_t d;
    char npath[400];
    static char nlog[65536];
    nlog[0] = 0;
    int nfd = notify_open(npath, sizeof npath);
    T_CHECK(nfd >= 0, "notify socket");
    setenv("NOTIFY_SOCKET", npath, 1);
    setenv("WATCHDOG_USEC", "200000", 1);
    const char *extra[] = {"--drain_timeout", "1.5", "--max_batch", "16", NULL};
    notify_reader_t nr = {nfd, 0, nlog, sizeof nlog, PTHREAD_MUTEX_INITIALIZER};
    pthread_t nth;
    int nth_ok = nfd >= 0 && pthread_create(&nth, NULL, notify_thread, &nr) == 0;
    int started = mdcd_start(&d, g_dir, g_slow, extra);
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    if (started < 0) {
        T_CHECK(0, "daemon start");
        if (nth_ok) {
            __atomic_store_n(&nr.stop, 1, __ATOMIC_SEQ_CST);
            pthread_join(nth, NULL);
        }
        return;
    }
    wsc_t c[N_CLIENTS];
    itest_result_t r[N_CLIENTS];
    char id[N_CLIENTS][16];
    double t_send = itest_now();
    for (int i = 0; i < N_CLIENTS; i++) {
        T_CHECK(wsc_connect(&c[i], d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect %d", i);
        itest_opt_t o = itest_default_opt();
        o.frames_a = o.frames_b = 6;
        o.steps = i % 2 ? 1000 : 4; /* odd ones cannot finish before the deadline */
        snprintf(id[i], sizeof id[i], "t%d", i);
        char *req = itest_request_json(id[i], &o);
        wsc_send_text(&c[i], req, -1);
        free(req);
        itest_result_init(&r[i]);
    }
    /* wait until everything is accepted */
    for (int i = 0; i < N_CLIENTS; i++) {
        double end = itest_now() + 5;
        while (!r[i].accepted && itest_now() < end) {
            wsc_msg_t m;
            if (wsc_recv(&c[i], 1000, &m) < 0) break;
            itest_feed(&r[i], id[i], &m);
            wsc_msg_free(&m);
        }
        T_CHECK(r[i].accepted, "t%d accepted", i);
    }
    /* Readiness, not timing: one short (even) request has ended with done before the signal.
     * The deadline is only reached when the daemon has stopped working. */
    int short_done = 0;
    double done_end = itest_now() + 120.0 * itest_scale();
    while (!short_done && itest_now() < done_end) {
        for (int i = 0; i < N_CLIENTS && !short_done; i += 2) {
            if (r[i].done || r[i].error) continue;
            wsc_msg_t m;
            if (wsc_recv(&c[i], 50, &m) < 0) continue;
            itest_feed(&r[i], id[i], &m);
            wsc_msg_free(&m);
            short_done = r[i].done;
        }
    }
    T_CHECK(short_done, "a short request ended with done before SIGTERM");
    double t_sig = itest_now();
    /* The machine's speed in this run: a 4-step request in a full batch, sent to done. A
     * worker stops at its next step boundary, so the exit may come one step (well under this)
     * after the drain deadline. */
    double t_short = t_sig - t_send;
    kill(d.pid, SIGTERM);
    T_CHECK(mdcd_wait_log(&d, "msg=\"draining\"", 1, 3000) == 0, "drain logged");
    int st = 0;
    char *body = NULL;
    T_CHECK(itest_http_get(d.port, "/readyz", &st, &body) == 0 && st == 503, "readyz while draining: %d", st);
    free(body);
    /* a new request during the drain */
    wsc_t late;
    int late_ok = 0;
    if (wsc_connect(&late, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0) {
        itest_opt_t o = itest_default_opt();
        char *req = itest_request_json("late", &o);
        wsc_send_text(&late, req, -1);
        free(req);
        itest_result_t lr;
        if (itest_collect(&late, "late", 5000, &lr) == 0 && lr.error && strcmp(lr.code, "shutting_down") == 0)
            late_ok = 1;
        itest_result_free(&lr);
        wsc_close(&late);
    }
    T_CHECK(late_ok, "a request after SIGTERM is refused with shutting_down");
    int n_done = 0, n_shut = 0, n_lost = 0;
    for (int i = 0; i < N_CLIENTS; i++) {
        int ended = r[i].done || r[i].error;
        double end = itest_now() + 10 * itest_scale();
        while (!ended && itest_now() < end) {
            wsc_msg_t m;
            int rc = wsc_recv(&c[i], 500, &m);
            if (rc == -2) continue; /* silent for now: the bound above decides */
            if (rc < 0) break;
            if (m.opcode == WSC_CLOSE) {
                wsc_msg_free(&m);
                break;
            }
            ended = itest_feed(&r[i], id[i], &m);
            wsc_msg_free(&m);
        }
        if (r[i].done && r[i].frames_ok) n_done++;
        else if (r[i].error && strcmp(r[i].code, "shutting_down") == 0) n_shut++;
        else {
            n_lost++;
            fprintf(stderr, "t%d: done %d error %d code '%s'\n", i, r[i].done, r[i].error, r[i].code);
        }
        itest_result_free(&r[i]);
    }
    int code = -1;
    T_CHECK(mdcd_stop(&d, 0, 15000, &code) == 0 && code == 0, "exit code %d", code);
    double t_exit = itest_now() - t_sig;
    if (nth_ok) {
        __atomic_store_n(&nr.stop, 1, __ATOMIC_SEQ_CST);
        pthread_join(nth, NULL);
    }
    if (nfd >= 0) {
        notify_drain(nfd, nlog, sizeof nlog);
        close(nfd);
        unlink(npath);
        const char *want[] = {"STATUS=loading the model", "READY=1\nSTATUS=serving", "WATCHDOG=1",
                              "STOPPING=1"};
        for (int i = 0; i < 4; i++) T_CHECK(strstr(nlog, want[i]) != NULL, "sd_notify lacks '%s'", want[i]);
        const char *ready = strstr(nlog, "READY=1"), *stop = strstr(nlog, "STOPPING=1");
        T_CHECK(ready && stop && ready < stop, "READY before STOPPING");
        int wd = 0;
        for (const char *p = nlog; (p = strstr(p, "WATCHDOG=1")); p++) wd++;
        printf("  sd_notify: READY, STATUS, STOPPING and %d WATCHDOG pings received\n", wd);
    }
    for (int i = 0; i < N_CLIENTS; i++) wsc_abort(&c[i]);
    T_CHECK(n_lost == 0, "%d requests ended without done or shutting_down", n_lost);
    T_CHECK(n_done >= 1 && n_shut >= 1, "done %d, shutting_down %d", n_done, n_shut);
    double bound = (1.5 + 3.0) * itest_scale() + 2 * t_short;
    T_CHECK(t_exit < bound, "exit %.2f s after SIGTERM (drain_timeout 1.5 s, bound %.2f s)", t_exit,
            bound);
    printf("  SIGTERM with %d in flight: %d done, %d shutting_down, 0 lost; exit 0 after %.2f s "
           "(bound 1.5 + 3 + twice the %.2f s a 4-step request took)\n",
           N_CLIENTS, n_done, n_shut, t_exit, t_short);
}

static long hello_params(int port) {
    wsc_t c;
    if (wsc_connect(&c, port, MDC_PROTO_SUBPROTOCOL, 2000) < 0) return -1;
    mdc_proto_smsg_t s;
    long p = -1;
    if (itest_roundtrip(&c, "{\"type\":\"hello\",\"version\":1}", -1, &s, 5000) == 0 &&
        s.type == MDC_PROTO_T_HELLO)
        p = (long) s.hello.model.params;
    mdc_proto_smsg_free(&s);
    wsc_close(&c);
    return p;
}

static int replace_file(const char *src, const char *dst) {
    char tmp[600];
    snprintf(tmp, sizeof tmp, "%s.tmp", dst);
    size_t n = 0;
    char *b = itest_read_file(src, &n);
    if (!b) return -1;
    FILE *f = fopen(tmp, "wb");
    fwrite(b, 1, n, f);
    fclose(f);
    free(b);
    return rename(tmp, dst);
}

static void test_sighup(void) {
    char live[600];
    snprintf(live, sizeof live, "%s/live.safetensors", g_dir);
    T_CHECK(replace_file(g_slow, live) == 0, "copy model");
    mdcd_t d;
    if (mdcd_start(&d, g_dir, live, NULL) < 0) {
        T_CHECK(0, "daemon start");
        return;
    }
    long p0 = hello_params(d.port);
    /* 1: garbage */
    FILE *f = fopen(live, "wb");
    fputs("this is not a safetensors file", f);
    fclose(f);
    kill(d.pid, SIGHUP);
    T_CHECK(mdcd_wait_log(&d, "model reload failed; keeping the old model", 1, 5000) == 0,
            "failed reload logged");
    long p1 = hello_params(d.port);
    T_CHECK(p0 > 0 && p1 == p0, "params before %ld, after a bad reload %ld", p0, p1);
    T_CHECK(itest_get_metric(d.port, "mdcd_model_reloads_failed_total") == 1, "failure counted");
    int st = 0;
    char *body = NULL;
    T_CHECK(itest_http_get(d.port, "/readyz", &st, &body) == 0 && st == 200, "still ready: %d", st);
    free(body);

    /* 2: a long request on the old model, then a good new model */
    wsc_t c;
    T_CHECK(wsc_connect(&c, d.port, MDC_PROTO_SUBPROTOCOL, 2000) == 0, "connect");
    itest_opt_t o = itest_default_opt();
    o.steps = 150;
    o.samples = 4;
    char *req = itest_request_json("old-model", &o);
    wsc_send_text(&c, req, -1);
    free(req);
    itest_result_t r;
    itest_result_init(&r);
    while (!r.n_progress) {
        wsc_msg_t m;
        if (wsc_recv(&c, 20000, &m) < 0) break;
        itest_feed(&r, "old-model", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(replace_file(g_tiny, live) == 0, "install the new model");
    kill(d.pid, SIGHUP);
    T_CHECK(mdcd_wait_log(&d, "msg=\"model reloaded\"", 1, 5000) == 0, "reload logged");
    long p2 = hello_params(d.port);
    T_CHECK(p2 > 0 && p2 != p0, "params after the good reload %ld (old %ld)", p2, p0);
    /* Followed while it makes progress: each message restarts a 20 s stall timer (wsc_recv's
     * timeout), with 300 s in all as the outer bound. */
    int ended = 0;
    double end = itest_now() + 300.0 * itest_scale();
    while (!ended && itest_now() < end) {
        wsc_msg_t m;
        if (wsc_recv(&c, 20000, &m) < 0) break;
        ended = itest_feed(&r, "old-model", &m);
        wsc_msg_free(&m);
    }
    T_CHECK(ended && r.done && r.frames_ok && r.next_frame[3] == 4 + o.gap + 3,
            "request across the reload: done %d error '%s'", r.done, r.code);
    itest_result_free(&r);
    T_CHECK(mdcd_wait_log(&d, "msg=\"model released\" generation=1", 1, 5000) == 0,
            "old model freed once its last request ended");
    printf("  SIGHUP: bad file kept %ld params; good file -> %ld params; in-flight request finished on the old model\n",
           p1, p2);
    wsc_close(&c);
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

static void test_bad_first_model(void) {
    char bad[600];
    snprintf(bad, sizeof bad, "%s/missing.safetensors", g_dir);
    mdcd_t d;
    T_CHECK(mdcd_start(&d, g_dir, bad, NULL) < 0, "mdcd must not become ready without a model");
    int n = mdcd_log_count(&d, "msg=\"model load failed\"");
    T_CHECK(n == 1, "load failure logged (%d)", n);
    T_CHECK(mdcd_log_count(&d, "msg=\"exit\" code=1") == 1, "exit code 1 logged");
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) T_SKIP("no temp dir");
    if (itest_make_slow_model(g_dir, g_slow, sizeof g_slow) < 0) return 1;
    if (itest_make_model(g_dir, "tiny", 3, "tiny.safetensors", g_tiny, sizeof g_tiny) < 0) return 1;
    T_RUN(test_sigterm_under_load);
    T_RUN(test_sighup);
    T_RUN(test_bad_first_model);
    return T_DONE();
}
