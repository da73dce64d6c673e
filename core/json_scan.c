/* core/json_scan.c - the JSON scanning of core's two JSON readers (json_scan.h). */
#include "json_scan.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

const char *mdc__json_ws(const char *p, const char *end) {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) p++;
    return p;
}

int mdc__json_number(const char *p, const char *end, double *v, const char **after) {
    const char *q = p;
    if (q < end && (*q == 'N' || *q == 'I' || (*q == '-' && q + 1 < end && q[1] == 'I')))
        return MDC__JSON_NONFINITE;
    if (q < end && *q == '-') q++;
    if (q >= end || !isdigit((unsigned char) *q)) return MDC__JSON_NODIGIT;
    if (*q == '0')
        q++;
    else
        while (q < end && isdigit((unsigned char) *q)) q++;
    if (q < end && *q == '.') {
        q++;
        if (q >= end || !isdigit((unsigned char) *q)) return MDC__JSON_NOFRAC;
        while (q < end && isdigit((unsigned char) *q)) q++;
    }
    if (q < end && (*q == 'e' || *q == 'E')) {
        q++;
        if (q < end && (*q == '+' || *q == '-')) q++;
        if (q >= end || !isdigit((unsigned char) *q)) return MDC__JSON_NOEXP;
        while (q < end && isdigit((unsigned char) *q)) q++;
    }
    char buf[64];
    if ((size_t) (q - p) >= sizeof buf) return MDC__JSON_TOOLONG;
    memcpy(buf, p, (size_t) (q - p));
    buf[q - p] = 0;
    *v = strtod(buf, NULL);
    *after = q;
    return MDC__JSON_NUMBER;
}

void mdc__json_where(const char *text, const char *at, const char *end, int *line, int *col,
                     char *got, size_t got_cap) {
    int l = 1;
    const char *ls = text;
    for (const char *q = text; q < at && q < end; q++)
        if (*q == '\n') l++, ls = q + 1;
    *line = l, *col = (int) (at - ls) + 1;
    size_t k = 0;
    for (const char *q = at; q < end && k < 12 && k + 1 < got_cap; q++, k++)
        got[k] = (*q >= 0x20 && *q < 0x7f) ? *q : ' ';
    got[k] = 0;
}
