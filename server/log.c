/*
 * log.c - logfmt lines on stderr.
 *
 * Design: the line is formatted into a stack buffer and written with a single write(2), which
 * POSIX keeps atomic enough for pipes (PIPE_BUF) and which journald and docker split on
 * newlines anyway; no lock is needed and no thread ever waits for another's log line. Lines
 * longer than the buffer are clipped, never split. The level is an atomic int so a SIGHUP-time
 * config change could flip it without a lock.
 */
#include "log.h"

#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

static atomic_int g_level = SRV_LOG_INFO;
static const char *const level_names[] = {"debug", "info", "warn", "error"};

void srv_log_set_level(int level) { atomic_store(&g_level, level); }
int srv_log_get_level(void) { return atomic_load(&g_level); }

int srv_log_level_parse(const char *name) {
    for (int i = 0; i < 4; i++)
        if (strcmp(name, level_names[i]) == 0) return i;
    return -1;
}

int srv_log_allow(srv_log_limit_t *l, double interval_s, int burst, unsigned long *suppressed) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    double now = (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
    if (l->window <= 0 || now - l->window >= interval_s) l->window = now, l->lines = 0;
    if (l->lines >= burst) {
        l->suppressed++;
        return 0;
    }
    l->lines++;
    if (suppressed) *suppressed = l->suppressed;
    l->suppressed = 0;
    return 1;
}

const char *srv_log_level_name(int level) {
    return level >= 0 && level < 4 ? level_names[level] : "unknown";
}

char *srv_log_quote(char *buf, size_t n, const char *s, size_t len, size_t max_chars) {
    size_t o = 0;
    if (n < 8) {
        if (n) buf[0] = 0;
        return buf;
    }
    buf[o++] = '"';
    for (size_t i = 0; i < len && s[i]; i++) {
        if (i >= max_chars || o + 8 >= n) {
            memcpy(buf + o, "...", 3);
            o += 3;
            break;
        }
        unsigned char c = (unsigned char) s[i];
        if (c == '"' || c == '\\') {
            buf[o++] = '\\';
            buf[o++] = (char) c;
        } else if (c < 0x20 || c == 0x7f) {
            o += (size_t) snprintf(buf + o, n - o, "\\x%02x", c);
        } else {
            buf[o++] = (char) c;
        }
    }
    buf[o++] = '"';
    buf[o] = 0;
    return buf;
}

void srv_log(int level, const char *msg, const char *fmt, ...) {
    if (level < atomic_load(&g_level)) return;
    char line[2048];
    struct timeval tv;
    gettimeofday(&tv, NULL);
    struct tm tm;
    gmtime_r(&tv.tv_sec, &tm);
    char qmsg[512];
    srv_log_quote(qmsg, sizeof qmsg, msg, strlen(msg), 400);
    int o = snprintf(line, sizeof line, "ts=%04d-%02d-%02dT%02d:%02d:%02d.%03dZ level=%s msg=%s",
                     tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min,
                     tm.tm_sec, (int) (tv.tv_usec / 1000), srv_log_level_name(level), qmsg);
    if (fmt && *fmt && o < (int) sizeof line - 2) {
        line[o++] = ' ';
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(line + o, sizeof line - (size_t) o, fmt, ap);
        va_end(ap);
        o = k < 0 ? o : o + k;
    }
    if (o > (int) sizeof line - 2) o = (int) sizeof line - 2;
    line[o++] = '\n';
    ssize_t w = write(2, line, (size_t) o);
    (void) w;
}
