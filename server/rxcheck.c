/* rxcheck.c - the mask-bit check on what libwebsockets reads (see rxcheck.h). */
#define _GNU_SOURCE
#include "rxcheck.h"

#include <ctype.h>
#include <dlfcn.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

enum { M_OFF = 0, M_HTTP, M_WS };
enum { F_HDR0 = 0, F_HDR1, F_EXT, F_MASK, F_PAYLOAD };

typedef struct track {
    uint8_t mode, tls, unmasked;
    uint8_t blank;   /* bytes of "\r\n\r\n" matched */
    uint8_t up;      /* bytes of "\nupgrade:" matched (case-insensitive) */
    uint8_t upgrade; /* this request has an Upgrade header */
    uint8_t fstate, need;
    uint64_t left; /* extended length being read, then payload bytes to skip */
} track_t;

static track_t *g_tab;
static int g_n;
static pthread_t g_loop;
static int g_init, g_active;

void srv_rxcheck_init(void) {
    g_loop = pthread_self();
    g_init = 1;
}

void srv_rxcheck_free(void) {
    free(g_tab);
    g_tab = NULL;
    g_n = 0;
    g_init = 0;
}

void srv_rxcheck_track(int fd, int tls) {
    if (!g_init || fd < 0 || fd > (1 << 22)) return;
    if (fd >= g_n) {
        int n = g_n ? g_n : 256;
        while (n <= fd) n *= 2;
        track_t *t = realloc(g_tab, sizeof *t * (size_t) n);
        if (!t) return; /* untracked: lws alone judges this connection */
        memset(t + g_n, 0, sizeof *t * (size_t) (n - g_n));
        g_tab = t;
        g_n = n;
    }
    memset(&g_tab[fd], 0, sizeof g_tab[fd]);
    g_tab[fd].mode = M_HTTP;
    g_tab[fd].tls = (uint8_t) (tls != 0);
}

int srv_rxcheck_unmasked(int fd) {
    return fd >= 0 && fd < g_n && g_tab[fd].unmasked;
}

int srv_rxcheck_active(void) {
    return g_active;
}

static void http_byte(track_t *t, unsigned char c) {
    static const char blank[] = "\r\n\r\n", up[] = "\nupgrade:";
    t->blank = (uint8_t) (c == (unsigned char) blank[t->blank] ? t->blank + 1 : (c == '\r'));
    if (t->up < sizeof up - 1)
        t->up = (uint8_t) (tolower(c) == up[t->up] ? t->up + 1 : (c == '\n'));
    if (t->up == sizeof up - 1) t->upgrade = 1;
    if (t->blank == 4) { /* end of a request's head */
        t->mode = t->upgrade ? M_WS : M_HTTP;
        t->blank = t->up = t->upgrade = 0;
        t->fstate = F_HDR0;
    }
}

static void scan(track_t *t, const unsigned char *p, size_t n) {
    g_active = 1;
    for (size_t i = 0; i < n && !t->unmasked; i++) {
        if (t->mode == M_HTTP) {
            http_byte(t, p[i]);
            continue;
        }
        switch (t->fstate) {
        case F_HDR0: t->fstate = F_HDR1; break;
        case F_HDR1: {
            if (!(p[i] & 0x80)) t->unmasked = 1;
            unsigned len7 = p[i] & 0x7f;
            t->left = len7;
            if (len7 >= 126) {
                t->need = len7 == 126 ? 2 : 8;
                t->left = 0;
                t->fstate = F_EXT;
            } else {
                t->need = 4;
                t->fstate = F_MASK;
            }
            break;
        }
        case F_EXT:
            t->left = (t->left << 8) | p[i];
            if (--t->need == 0) t->need = 4, t->fstate = F_MASK;
            break;
        case F_MASK:
            if (--t->need == 0) t->fstate = t->left ? F_PAYLOAD : F_HDR0;
            break;
        case F_PAYLOAD: {
            size_t skip = n - i;
            if ((uint64_t) skip > t->left) skip = (size_t) t->left;
            t->left -= skip;
            i += skip - 1;
            if (t->left == 0) t->fstate = F_HDR0;
            break;
        }
        }
    }
}

static track_t *tracked(int fd, int tls) {
    if (!g_init || fd < 0 || fd >= g_n || !pthread_equal(pthread_self(), g_loop)) return NULL;
    track_t *t = &g_tab[fd];
    return t->mode != M_OFF && t->tls == tls ? t : NULL;
}

typedef ssize_t (*recv_fn)(int, void *, size_t, int);
typedef int (*ssl_read_fn)(void *, void *, int);
typedef int (*ssl_get_fd_fn)(const void *);

ssize_t recv(int fd, void *buf, size_t len, int flags) {
    static recv_fn next;
    if (!next) next = (recv_fn) dlsym(RTLD_NEXT, "recv");
    ssize_t n = next ? next(fd, buf, len, flags)
                     : (ssize_t) syscall(SYS_recvfrom, fd, buf, len, flags, NULL, NULL);
    track_t *t;
    if (n > 0 && !(flags & MSG_PEEK) && (t = tracked(fd, 0))) scan(t, buf, (size_t) n);
    return n;
}

/* libssl's signature is int SSL_read(SSL *, void *, int); SSL is opaque here. */
int SSL_read(void *ssl, void *buf, int num);
int SSL_read(void *ssl, void *buf, int num) {
    static ssl_read_fn next;
    static ssl_get_fd_fn get_fd;
    if (!next) {
        next = (ssl_read_fn) dlsym(RTLD_NEXT, "SSL_read");
        get_fd = (ssl_get_fd_fn) dlsym(RTLD_NEXT, "SSL_get_fd");
    }
    if (!next) return -1; /* unreachable: only lws's TLS code calls it, with libssl loaded */
    int n = next(ssl, buf, num);
    track_t *t;
    if (n > 0 && get_fd && (t = tracked(get_fd(ssl), 1))) scan(t, buf, (size_t) n);
    return n;
}
