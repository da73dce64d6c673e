/*
 * wsclient.h - header-only helpers for the integration tests: start the real mdcd, make a
 * tiny model, speak WebSocket (RFC 6455) and HTTP over loopback with blocking sockets.
 *
 *   char dir[256]; itest_tmpdir(dir, sizeof dir);
 *   char model[300]; itest_make_model(dir, "tiny", model, sizeof model);
 *   mdcd_t d; mdcd_start(&d, dir, model, (const char *[]){"--workers", "1", NULL});
 *   wsc_t c; wsc_connect(&c, d.port, "mdc.v1", 2000);
 *   wsc_send_text(&c, "{\"type\":\"hello\",\"version\":1}", -1);
 *   wsc_msg_t m; wsc_recv(&c, 5000, &m);  ...  wsc_msg_free(&m);
 *   wsc_close(&c);
 *   int code; mdcd_stop(&d, SIGTERM, 10000, &code);
 *
 * MDC_ITEST_WRAP (e.g. "valgrind --error-exitcode=99 --leak-check=full") runs the daemon under
 * a tool; its exit code then shows up in mdcd_stop.
 *
 * The client is deliberately minimal and blocking (poll with timeouts), so a test reads
 * top to bottom and hundreds of connections cost one fd each. It masks what it sends, answers
 * pings, reassembles fragments and reports close frames. Every wait has a timeout: a hung
 * daemon fails the test instead of hanging ctest. Loopback only.
 *
 * The tests tests/CMakeLists.txt builds from this folder include this header; it is not a
 * test itself (only .c files become tests). Everything is static.
 */
#ifndef MDC_TESTS_WSCLIENT_H
#define MDC_TESTS_WSCLIENT_H

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "model.h"

#define ITEST_UNUSED __attribute__((unused))

static ITEST_UNUSED double itest_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

/* Timeouts stretch when the daemon runs under a tool (MDC_ITEST_WRAP): valgrind is ~30x slower. */
static ITEST_UNUSED int itest_scale(void) {
    const char *w = getenv("MDC_ITEST_WRAP");
    return w && *w ? 30 : 1;
}

static ITEST_UNUSED void itest_sleep_ms(int ms) {
    struct timespec ts = {ms / 1000, (long) (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* ------------------------------------------------------------------ files and the model */

static ITEST_UNUSED int itest_tmpdir(char *out, size_t n) {
    const char *base = getenv("TMPDIR");
    snprintf(out, n, "%s/mdcd-itest-XXXXXX", base && *base ? base : "/tmp");
    return mkdtemp(out) ? 0 : -1;
}

/* Writes a randomly initialised model of config cfg to dir/NAME. */
static ITEST_UNUSED int itest_make_model_cfg(const char *dir, const mdc_model_config_t *cfg_in,
                                             uint64_t seed, const char *name, char *path, size_t n) {
    mdc_model_config_t cfg = *cfg_in;
    mdc_error_t err = {{0}};
    mdc_model_t *m = NULL;
    if (mdc_model_new(&cfg, &m, &err) < 0) {
        fprintf(stderr, "model new: %s\n", err.msg);
        return -1;
    }
    mdc_model_init(m, seed);
    snprintf(path, n, "%s/%s", dir, name);
    int rc = mdc_model_save(m, path, &err);
    if (rc < 0) fprintf(stderr, "model save %s: %s\n", path, err.msg);
    mdc_model_free(m);
    return rc < 0 ? -1 : 0;
}

/* The same for a named config (core/model.h: "tiny", "paper", ...). */
static ITEST_UNUSED int itest_make_model(const char *dir, const char *config, uint64_t seed,
                                         const char *name, char *path, size_t n) {
    mdc_model_config_t cfg;
    mdc_error_t err = {{0}};
    if (mdc_model_config_named(config, &cfg, &err) < 0) {
        fprintf(stderr, "model config %s: %s\n", config, err.msg);
        return -1;
    }
    return itest_make_model_cfg(dir, &cfg, seed, name, path, n);
}

/* A "slow" variant of the tiny model: wider and with K = 20, so one step at batch 8 takes
 * milliseconds and a 1000-step request lasts seconds (long enough to interrupt). */
static ITEST_UNUSED int itest_make_slow_model(const char *dir, char *path, size_t n) {
    mdc_model_config_t cfg;
    if (mdc_model_config_named("tiny", &cfg, NULL) < 0) return -1;
    cfg.latent = itest_scale() > 1 ? 32 : 256; /* under valgrind: same shapes, less work */
    cfg.ffn = itest_scale() > 1 ? 64 : 512;
    cfg.n_blocks = 4;
    cfg.heads = 4;
    cfg.n_coef = 20;
    cfg.window = 40;
    cfg.t_his = 4;
    cfg.t_fut = 3;
    return itest_make_model_cfg(dir, &cfg, 2, "slow.safetensors", path, n);
}

static ITEST_UNUSED char *itest_read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 4096, n = 0;
    char *b = malloc(cap);
    for (;;) {
        if (n + 2048 > cap) b = realloc(b, cap *= 2);
        size_t k = fread(b + n, 1, cap - n - 1, f);
        if (k == 0) break;
        n += k;
    }
    fclose(f);
    b[n] = 0;
    if (len) *len = n;
    return b;
}

/* ------------------------------------------------------------------ the daemon */

typedef struct mdcd {
    pid_t pid;
    int port;
    char log[512];
} mdcd_t;

/* Counts occurrences of needle in the daemon's log. */
static ITEST_UNUSED int mdcd_log_count(const mdcd_t *d, const char *needle) {
    char *t = itest_read_file(d->log, NULL);
    if (!t) return 0;
    int c = 0;
    for (char *p = t; (p = strstr(p, needle)); p += strlen(needle)) c++;
    free(t);
    return c;
}

/* Waits until the log holds `count` occurrences of needle; 0, or -1 on timeout. */
static ITEST_UNUSED int mdcd_wait_log(const mdcd_t *d, const char *needle, int count, int timeout_ms) {
    double end = itest_now() + timeout_ms * 1e-3 * itest_scale();
    while (itest_now() < end) {
        if (mdcd_log_count(d, needle) >= count) return 0;
        itest_sleep_ms(20);
    }
    return -1;
}

/* Starts $MDC_BUILD_DIR/server/mdcd on 127.0.0.1, a free port (--port 0), the given model
 * and extra flags (NULL-terminated); waits for "model loaded". Logs go to dir/mdcd-N.log. */
static ITEST_UNUSED int mdcd_start(mdcd_t *d, const char *dir, const char *model,
                                   const char *const *extra) {
    static int seq = 0;
    memset(d, 0, sizeof *d);
    const char *bd = getenv("MDC_BUILD_DIR");
    char bin[512];
    snprintf(bin, sizeof bin, "%s/server/mdcd", bd && *bd ? bd : "build");
    snprintf(d->log, sizeof d->log, "%s/mdcd-%d.log", dir, seq++);
    const char *argv[80];
    int n = 0;
    /* MDC_ITEST_WRAP="valgrind --error-exitcode=99 --leak-check=full" runs mdcd under a tool */
    static char wrap[512];
    const char *w = getenv("MDC_ITEST_WRAP");
    int wrapped = w && *w;
    if (wrapped) {
        snprintf(wrap, sizeof wrap, "%s", w);
        for (char *tok = strtok(wrap, " "); tok && n < 16; tok = strtok(NULL, " ")) argv[n++] = tok;
    }
    argv[n++] = bin;
    argv[n++] = "--listen";
    argv[n++] = "127.0.0.1";
    argv[n++] = "--port";
    argv[n++] = "0";
    argv[n++] = "--model";
    argv[n++] = model;
    argv[n++] = "--web_root";
    argv[n++] = dir; /* a folder without index.html */
    if (wrapped) { /* OpenBLAS's spinning threads crawl under valgrind's serialising core */
        argv[n++] = "--threads";
        argv[n++] = "1";
    }
    for (int i = 0; extra && extra[i] && n < 76; i++) argv[n++] = extra[i];
    argv[n] = NULL;
    pid_t pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) {
        /* MDC_ITEST_NOFILE=N: the daemon runs as under `ulimit -n N` (soft and hard) */
        const char *nf = getenv("MDC_ITEST_NOFILE");
        if (nf && atoi(nf) > 0) {
            struct rlimit rl = {(rlim_t) atoi(nf), (rlim_t) atoi(nf)};
            setrlimit(RLIMIT_NOFILE, &rl);
        }
        int fd = open(d->log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, 2);
            dup2(fd, 1);
            close(fd);
        }
        execvp(argv[0], (char *const *) argv);
        fprintf(stderr, "exec %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    d->pid = pid;
    double end = itest_now() + (wrapped ? 120.0 : 20.0);
    while (itest_now() < end) {
        char *t = itest_read_file(d->log, NULL);
        const char *p = t ? strstr(t, "msg=\"listening\"") : NULL;
        const char *q = p ? strstr(p, " port=") : NULL;
        if (q && !d->port) d->port = atoi(q + 6);
        int loaded = t && strstr(t, "msg=\"model loaded\"") != NULL;
        free(t);
        if (d->port > 0 && loaded) return 0;
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            fprintf(stderr, "mdcd exited during start-up; log %s:\n", d->log);
            char *l = itest_read_file(d->log, NULL);
            fprintf(stderr, "%s\n", l ? l : "");
            free(l);
            d->pid = 0;
            return -1;
        }
        itest_sleep_ms(20);
    }
    fprintf(stderr, "mdcd did not become ready within 20 s (log %s)\n", d->log);
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
    d->pid = 0;
    return -1;
}

/* Sends sig (0: none) and waits for the exit; *code is the exit status, or 128 + signal.
 * Kills it after timeout_ms and returns -1. */
static ITEST_UNUSED int mdcd_stop(mdcd_t *d, int sig, int timeout_ms, int *code) {
    if (!d->pid) return -1;
    if (sig) kill(d->pid, sig);
    double end = itest_now() + timeout_ms * 1e-3;
    int st = 0;
    while (itest_now() < end) {
        pid_t r = waitpid(d->pid, &st, WNOHANG);
        if (r == d->pid) {
            d->pid = 0;
            if (code) *code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            return 0;
        }
        itest_sleep_ms(20);
    }
    kill(d->pid, SIGKILL);
    waitpid(d->pid, NULL, 0);
    d->pid = 0;
    if (code) *code = -1;
    return -1;
}

/* Resident memory of a process in kB (from /proc), or -1. */
static ITEST_UNUSED long itest_rss_kb(pid_t pid) {
    char path[64];
    snprintf(path, sizeof path, "/proc/%d/status", (int) pid);
    char *t = itest_read_file(path, NULL);
    if (!t) return -1;
    const char *p = strstr(t, "VmRSS:");
    long kb = p ? atol(p + 6) : -1;
    free(t);
    return kb;
}

/* Raises the soft open-files limit to at least want (up to the hard limit); returns it. */
static ITEST_UNUSED long itest_raise_nofile(long want) {
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0) return -1;
    if ((long) rl.rlim_cur < want) {
        rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || (long) rl.rlim_max > want ? (rlim_t) want : rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
        getrlimit(RLIMIT_NOFILE, &rl);
    }
    return (long) rl.rlim_cur;
}

/* ------------------------------------------------------------------ sockets */

static ITEST_UNUSED int itest_dial(int port, int timeout_ms) {
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t) port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    struct timeval tv = {timeout_ms / 1000, (timeout_ms % 1000) * 1000};
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    if (connect(fd, (struct sockaddr *) &a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

static ITEST_UNUSED int itest_write_all(int fd, const void *p, size_t n) {
    const char *c = p;
    while (n) {
        ssize_t k = send(fd, c, n, MSG_NOSIGNAL);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return -1;
        c += k;
        n -= (size_t) k;
    }
    return 0;
}

/* Reads exactly n bytes within the deadline; 0, -1 closed/error, -2 timeout. */
static ITEST_UNUSED int itest_read_exact(int fd, void *p, size_t n, double deadline) {
    char *c = p;
    while (n) {
        int left = (int) ((deadline - itest_now()) * 1e3);
        if (left <= 0) return -2;
        struct pollfd pf = {fd, POLLIN, 0};
        int r = poll(&pf, 1, left);
        if (r < 0 && errno == EINTR) continue;
        if (r == 0) return -2;
        ssize_t k = recv(fd, c, n, 0);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return -1;
        c += k;
        n -= (size_t) k;
    }
    return 0;
}

/* GET path; *status and a malloc'd NUL-terminated body. 0 or -1. */
static ITEST_UNUSED int itest_http_get(int port, const char *path, int *status, char **body) {
    *status = 0;
    *body = NULL;
    int fd = itest_dial(port, 2000);
    if (fd < 0) return -1;
    char req[512];
    int n = snprintf(req, sizeof req,
                     "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", path);
    if (itest_write_all(fd, req, (size_t) n) < 0) {
        close(fd);
        return -1;
    }
    size_t cap = 65536, len = 0;
    char *b = malloc(cap);
    double end = itest_now() + 5.0;
    for (;;) {
        if (len + 4096 > cap) b = realloc(b, cap *= 2);
        int left = (int) ((end - itest_now()) * 1e3);
        if (left <= 0) break;
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, left) <= 0) break;
        ssize_t k = recv(fd, b + len, cap - len - 1, 0);
        if (k <= 0) break;
        len += (size_t) k;
        b[len] = 0;
        /* stop at Content-Length if the server keeps the connection open */
        char *h = strstr(b, "\r\n\r\n");
        char *cl = h ? strstr(b, "content-length:") : NULL;
        if (h && !cl) cl = strstr(b, "Content-Length:");
        if (h && cl && cl < h && len >= (size_t) (h + 4 - b) + (size_t) atol(cl + 15)) break;
    }
    close(fd);
    b[len] = 0;
    if (sscanf(b, "HTTP/1.%*d %d", status) != 1) {
        free(b);
        return -1;
    }
    char *h = strstr(b, "\r\n\r\n");
    *body = strdup(h ? h + 4 : "");
    free(b);
    return 0;
}

/* Value of a metric line "name{labels} value" (name with labels as printed), or -1. */
static ITEST_UNUSED double itest_metric(const char *text, const char *name) {
    size_t n = strlen(name);
    for (const char *p = text; p && *p; p = strchr(p, '\n') ? strchr(p, '\n') + 1 : NULL) {
        if (strncmp(p, name, n) == 0 && p[n] == ' ') return atof(p + n + 1);
    }
    return -1;
}

static ITEST_UNUSED double itest_get_metric(int port, const char *name) {
    int st;
    char *body;
    if (itest_http_get(port, "/metrics", &st, &body) < 0 || st != 200) return -1;
    double v = itest_metric(body, name);
    free(body);
    return v;
}

/* ------------------------------------------------------------------ WebSocket client */

enum { WSC_TEXT = 1, WSC_BINARY = 2, WSC_CLOSE = 8, WSC_PING = 9, WSC_PONG = 10 };

typedef struct wsc {
    int fd;
    uint32_t mask_state;
    int pings;      /* pings received (and answered) */
    int no_pong;    /* 1: ignore pings (a dead peer) */
    /* Bytes received and not yet returned: a wsc_recv that times out part-way through a
     * message keeps what it read, so the next call finds the stream where it left it. */
    unsigned char *rb;
    size_t rlen, rcap;
} wsc_t;

typedef struct wsc_msg {
    int opcode;  /* WSC_TEXT, WSC_BINARY or WSC_CLOSE */
    char *data;  /* NUL-terminated */
    size_t len;
    int close_code;
} wsc_msg_t;

static ITEST_UNUSED void wsc_msg_free(wsc_msg_t *m) {
    free(m->data);
    m->data = NULL;
    m->len = 0;
}

/* Upgrades an already connected stream fd (a TCP socket, or one end of a socketpair whose
 * other end a TLS tunnel holds); `headers` are extra request header lines, each ending in
 * "\r\n" (NULL: none). *status (may be NULL) gets the HTTP status of the answer, 0 when none
 * came. 0 when it switched protocols, else -1 (c->fd closed). */
static ITEST_UNUSED int wsc_upgrade_fd(wsc_t *c, int fd, int port, const char *subprotocol,
                                       const char *headers, int timeout_ms, int *status) {
    timeout_ms *= itest_scale();
    memset(c, 0, sizeof *c);
    c->fd = fd;
    c->mask_state = 0x12345678u ^ (uint32_t) port;
    if (status) *status = 0;
    if (c->fd < 0) return -1;
    char req[2048], proto[96] = "";
    if (subprotocol) snprintf(proto, sizeof proto, "Sec-WebSocket-Protocol: %s\r\n", subprotocol);
    int n = snprintf(req, sizeof req,
                     "GET / HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\n"
                     "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                     "Sec-WebSocket-Version: 13\r\n%s%s\r\n",
                     port, proto, headers ? headers : "");
    if (n < 0 || (size_t) n >= sizeof req) goto fail;
    if (itest_write_all(c->fd, req, (size_t) n) < 0) goto fail;
    /* read the response head byte by byte: it must not swallow the first frame */
    char head[2048];
    size_t len = 0;
    double end = itest_now() + timeout_ms * 1e-3;
    while (len < sizeof head - 1) {
        if (itest_read_exact(c->fd, head + len, 1, end) < 0) break;
        len++;
        if (len >= 4 && memcmp(head + len - 4, "\r\n\r\n", 4) == 0) break;
    }
    head[len] = 0;
    int st = 0;
    if (sscanf(head, "HTTP/1.%*d %d", &st) == 1 && status) *status = st;
    if (st != 101) goto fail;
    return 0;
fail:
    close(c->fd);
    c->fd = -1;
    return -1;
}

/* Connects and upgrades with extra header lines (see wsc_upgrade_fd). */
static ITEST_UNUSED int wsc_connect_ex(wsc_t *c, int port, const char *subprotocol,
                                       const char *headers, int timeout_ms, int *status) {
    int fd = itest_dial(port, timeout_ms * itest_scale());
    return wsc_upgrade_fd(c, fd, port, subprotocol, headers, timeout_ms, status);
}

/* Connects and upgrades; subprotocol may be NULL (no header). 0 or -1. */
static ITEST_UNUSED int wsc_connect(wsc_t *c, int port, const char *subprotocol, int timeout_ms) {
    return wsc_connect_ex(c, port, subprotocol, NULL, timeout_ms, NULL);
}

/* One frame (fin, opcode), masked as clients must. */
static ITEST_UNUSED int wsc_send_frame(wsc_t *c, int opcode, int fin, const void *p, size_t n) {
    unsigned char hdr[14];
    size_t h = 0;
    hdr[h++] = (unsigned char) ((fin ? 0x80 : 0) | (opcode & 0x0f));
    if (n < 126) {
        hdr[h++] = (unsigned char) (0x80 | n);
    } else if (n < 65536) {
        hdr[h++] = 0x80 | 126;
        hdr[h++] = (unsigned char) (n >> 8);
        hdr[h++] = (unsigned char) n;
    } else {
        hdr[h++] = 0x80 | 127;
        for (int i = 7; i >= 0; i--) hdr[h++] = (unsigned char) ((uint64_t) n >> (8 * i));
    }
    c->mask_state = c->mask_state * 1103515245u + 12345u;
    unsigned char mask[4];
    memcpy(mask, &c->mask_state, 4);
    memcpy(hdr + h, mask, 4);
    h += 4;
    unsigned char *buf = malloc(h + n);
    if (!buf) return -1;
    memcpy(buf, hdr, h);
    const unsigned char *src = p;
    for (size_t i = 0; i < n; i++) buf[h + i] = src[i] ^ mask[i & 3];
    int rc = itest_write_all(c->fd, buf, h + n);
    free(buf);
    return rc;
}

static ITEST_UNUSED int wsc_send_text(wsc_t *c, const char *s, long n) {
    return wsc_send_frame(c, WSC_TEXT, 1, s, n < 0 ? strlen(s) : (size_t) n);
}

/* Reads until c->rb holds at least `need` bytes: 0, -2 at the deadline, -1 closed/error. */
static ITEST_UNUSED int wsc_fill(wsc_t *c, size_t need, double end) {
    while (c->rlen < need) {
        int left = (int) ((end - itest_now()) * 1e3);
        if (left <= 0) return -2;
        struct pollfd pf = {c->fd, POLLIN, 0};
        int r = poll(&pf, 1, left);
        if (r < 0 && errno == EINTR) continue;
        if (r == 0) return -2;
        if (r < 0) return -1;
        size_t want = need > c->rlen + 65536 ? need : c->rlen + 65536;
        if (want > c->rcap) {
            unsigned char *nb = realloc(c->rb, want);
            if (!nb) return -1;
            c->rb = nb;
            c->rcap = want;
        }
        ssize_t k = recv(c->fd, c->rb + c->rlen, c->rcap - c->rlen, 0);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return -1;
        c->rlen += (size_t) k;
    }
    return 0;
}

/* Drops n buffered bytes at off. */
static ITEST_UNUSED void wsc_consume(wsc_t *c, size_t off, size_t n) {
    memmove(c->rb + off, c->rb + off + n, c->rlen - off - n);
    c->rlen -= n;
}

/* Receives one whole message (answers pings, joins fragments). 0, -1 error/closed,
 * -2 timeout. A close frame is returned as opcode WSC_CLOSE. Nothing of a message is
 * consumed until all of it has arrived, so a timeout loses no bytes. */
static ITEST_UNUSED int wsc_recv(wsc_t *c, int timeout_ms, wsc_msg_t *m) {
    memset(m, 0, sizeof *m);
    double end = itest_now() + timeout_ms * 1e-3 * itest_scale();
    size_t cap = 0, pos = 0; /* pos: the first byte after this message's frames so far */
    int rc = 0;
    for (;;) {
        if ((rc = wsc_fill(c, pos + 2, end)) < 0) goto fail_rc;
        const unsigned char *h = c->rb + pos;
        int fin = h[0] & 0x80, op = h[0] & 0x0f;
        uint64_t n = h[1] & 0x7f;
        size_t hl = 2;
        if (h[1] & 0x80) { rc = -1; goto fail_rc; } /* servers never mask */
        if (n == 126) hl = 4;
        else if (n == 127) hl = 10;
        if ((rc = wsc_fill(c, pos + hl, end)) < 0) goto fail_rc;
        h = c->rb + pos;
        if (n == 126) n = ((uint64_t) h[2] << 8) | h[3];
        else if (n == 127) {
            n = 0;
            for (int i = 0; i < 8; i++) n = (n << 8) | h[2 + i];
        }
        if (n > (1u << 30)) { rc = -1; goto fail_rc; }
        if ((rc = wsc_fill(c, pos + hl + (size_t) n, end)) < 0) goto fail_rc;
        const char *payload = (const char *) c->rb + pos + hl;
        if (op == WSC_PING || op == WSC_PONG) {
            if (op == WSC_PING) {
                c->pings++;
                if (!c->no_pong) wsc_send_frame(c, WSC_PONG, 1, payload, (size_t) n);
            }
            wsc_consume(c, pos, hl + (size_t) n); /* answered once, even if this call times out */
            continue;
        }
        if (op == WSC_CLOSE) {
            wsc_msg_free(m);
            m->opcode = WSC_CLOSE;
            m->close_code = n >= 2 ? ((unsigned char) payload[0] << 8) | (unsigned char) payload[1] : 0;
            m->data = malloc((size_t) n + 1);
            memcpy(m->data, payload, (size_t) n);
            m->data[n] = 0;
            m->len = (size_t) n;
            wsc_consume(c, 0, pos + hl + (size_t) n);
            return 0;
        }
        if (op != 0) m->opcode = op;
        if (m->len + n + 1 > cap) {
            cap = (m->len + (size_t) n + 1) * 2;
            m->data = realloc(m->data, cap);
        }
        memcpy(m->data + m->len, payload, (size_t) n);
        m->len += (size_t) n;
        m->data[m->len] = 0;
        pos += hl + (size_t) n;
        if (fin) {
            wsc_consume(c, 0, pos);
            return 0;
        }
    }
fail_rc:
    wsc_msg_free(m);
    return rc;
}

static ITEST_UNUSED void wsc_close(wsc_t *c) {
    if (c->fd >= 0) {
        unsigned char code[2] = {0x03, 0xe8}; /* 1000 */
        wsc_send_frame(c, WSC_CLOSE, 1, code, 2);
        close(c->fd);
    }
    c->fd = -1;
    free(c->rb);
    c->rb = NULL;
    c->rlen = c->rcap = 0;
}

/* Drops the TCP connection without a close frame (a vanished client). */
static ITEST_UNUSED void wsc_abort(wsc_t *c) {
    if (c->fd >= 0) {
        struct linger lg = {1, 0};
        setsockopt(c->fd, SOL_SOCKET, SO_LINGER, &lg, sizeof lg);
        close(c->fd);
    }
    c->fd = -1;
    free(c->rb);
    c->rb = NULL;
    c->rlen = c->rcap = 0;
}

#endif
