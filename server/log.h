/*
 * log.h - structured logs for mdcd: one logfmt line per event on stderr.
 *
 *   srv_log_set_level(SRV_LOG_INFO);
 *   srv_log(SRV_LOG_INFO, "request done", "conn=%llu req=%s steps=%d", c, id, n);
 *   // ts=2026-12-13T01:40:00.123Z level=info msg="request done" conn=7 req="a1" steps=100
 *
 * The message is quoted; the key=value tail is the caller's printf format (use srv_log_quote
 * for values that may hold spaces or quotes, e.g. client-supplied text, which it also clips).
 * Any thread may log: each line is written with one write(2), so lines never interleave.
 */
#ifndef MDC_SERVER_LOG_H
#define MDC_SERVER_LOG_H

#include <stddef.h>

typedef enum srv_log_level {
    SRV_LOG_DEBUG = 0,
    SRV_LOG_INFO = 1,
    SRV_LOG_WARN = 2,
    SRV_LOG_ERROR = 3,
} srv_log_level_t;

void srv_log_set_level(int level);
int srv_log_get_level(void);
/* "debug", "info", "warn", "error" -> level, -1 when unknown. */
int srv_log_level_parse(const char *name);
const char *srv_log_level_name(int level);

/* Writes one line when level >= the current level. fmt may be NULL (no key=value tail). */
void srv_log(int level, const char *msg, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* A condition that can repeat thousands of times a second (a refused connection, accept
 * failing at the descriptor limit) is logged at most `burst` times per interval:
 *   static srv_log_limit_t lim;
 *   unsigned long more;
 *   if (srv_log_allow(&lim, 10.0, 20, &more)) srv_log(..., "suppressed=%lu", more);
 * srv_log_allow returns 1 when a line may be written now and sets *suppressed to the lines
 * held back before it. One limiter per call site; not thread-safe (use it on one thread,
 * e.g. the event loop). */
typedef struct srv_log_limit {
    double window;            /* CLOCK_MONOTONIC start of the current interval, 0 before */
    int lines;                /* written in it */
    unsigned long suppressed; /* held back since the last line written */
} srv_log_limit_t;
int srv_log_allow(srv_log_limit_t *l, double interval_s, int burst, unsigned long *suppressed);

/* Writes s as a logfmt quoted value into buf (escapes quotes, backslashes and control bytes,
 * clips at max_chars with a trailing "..."); returns buf. */
char *srv_log_quote(char *buf, size_t n, const char *s, size_t len, size_t max_chars);

#endif
