/*
 * core/json_scan.h - the JSON scanning both of core's JSON readers share: the motion reader
 * (core/motion_io.c, {"rate":..,"frames":..}) and the pose-array reader (core/pose_input.c,
 * bare [[[x,y,z],...]] and object forms). Same strictness rules in both by construction.
 *
 *   p = mdc__json_ws(p, end);                       // skip JSON whitespace
 *   int k = mdc__json_number(p, end, &v, &q);       // 0: v parsed, q after the number
 *   if (k == MDC__JSON_NONFINITE) ...               // NaN / Infinity / -Infinity (refused)
 *   mdc__json_where(text, p, end, &line, &col, got, sizeof got);   // for a message
 *
 * Only the scanning lives here; each reader keeps its own grammar and its own messages (their
 * wording is part of the interface, checked by tests/unit/core/motion.c and pose_input.c).
 * Numbers are strict RFC 8259: optional '-', no leading zeros, digits after '.', an exponent
 * with digits; NaN and Infinity are told apart so they can be refused with their own message.
 * The value may still be out of a reader's range (strtod gives +-inf): the reader checks.
 * Internal to core (double underscore); reentrant.
 */
#ifndef MDC_JSON_SCAN_H
#define MDC_JSON_SCAN_H

#include <stddef.h>

enum {
    MDC__JSON_NUMBER = 0,    /* a number: *v, *after set */
    MDC__JSON_NONFINITE = 1, /* NaN, Infinity or -Infinity as Python's json writes them */
    MDC__JSON_NODIGIT = 2,   /* no digit where the number starts */
    MDC__JSON_NOFRAC = 3,    /* '.' without digits after it */
    MDC__JSON_NOEXP = 4,     /* 'e' without exponent digits */
    MDC__JSON_TOOLONG = 5,   /* more than 63 characters */
};

/* The first non-whitespace character at or after p (or end). */
const char *mdc__json_ws(const char *p, const char *end);

/* Scans a number starting at p (no whitespace skipped): MDC__JSON_NUMBER with *v and *after,
 * else one of the other codes and *v, *after untouched. */
int mdc__json_number(const char *p, const char *end, double *v, const char **after);

/* Line and column (1-based) of `at` in text, and up to 12 characters from there in got
 * (controls and non-ASCII as spaces; "" at the end of input). got_cap >= 13. */
void mdc__json_where(const char *text, const char *at, const char *end, int *line, int *col,
                     char *got, size_t got_cap);

#endif
