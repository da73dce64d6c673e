/*
 * clients/common/opts.c - option tables, number parsers and --server for mdc-load and
 * mdc-stream (opts.h).
 *
 * Design. The table is data, so parsing, range checks and the option part of --help cannot
 * drift apart, as in server/config.c. What is not a plain value (a sensor spec, --compose's
 * list, --self-test) stays in the program: as an FN row, or handled before mdcc_opt_take.
 * Every message names the program and the flag, and says what to pass instead.
 */
#include "opts.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skelmap.h"

int mdcc_parse_int(const char *prog, const char *flag, const char *s, long lo, long hi, int *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi) {
        fprintf(stderr, "%s: %s: expected an integer in [%ld, %ld], got '%s'\n", prog, flag, lo, hi,
                s);
        return -1;
    }
    *out = (int) v;
    return 0;
}

int mdcc_parse_double(const char *prog, const char *flag, const char *s, double lo, double hi,
                      double *out) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "%s: %s: expected a number in [%g, %g], got '%s'\n", prog, flag, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

int mdcc_parse_u64(const char *prog, const char *flag, const char *s, uint64_t *out) {
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (end == s || *end || errno || *s == '-' || *s == '+') {
        fprintf(stderr, "%s: %s: expected an unsigned integer, got '%s'\n", prog, flag, s);
        return -1;
    }
    *out = (uint64_t) v;
    return 0;
}

int mdcc_parse_server(const char *prog, const char *s, char *host, size_t host_cap, int *port) {
    const char *given = s;
    if (strncmp(s, "ws://", 5) == 0) s += 5;
    const char *colon = strrchr(s, ':');
    size_t hl = colon ? (size_t) (colon - s) : strlen(s);
    if (hl == 0 || hl >= host_cap) goto bad;
    memcpy(host, s, hl);
    host[hl] = 0;
    if (host[0] == '[' && hl >= 2 && host[hl - 1] == ']') {
        memmove(host, host + 1, hl - 2);
        host[hl - 2] = 0;
    }
    *port = 8700;
    if (colon) {
        char ps[16];
        const char *slash = strchr(colon, '/');
        size_t pl = slash ? (size_t) (slash - colon - 1) : strlen(colon + 1);
        if (pl == 0 || pl >= sizeof ps) goto bad;
        memcpy(ps, colon + 1, pl);
        ps[pl] = 0;
        return mdcc_parse_int(prog, "--server", ps, 1, 65535, port);
    }
    return 0;
bad:
    fprintf(stderr, "%s: --server: expected HOST:PORT or ws://HOST:PORT/, got '%s'\n", prog, given);
    return -1;
}

int mdcc_opt_skeleton(const char *value, void *prog) {
    mdc_error_t err = {{0}};
    if (mdc_skelmap_set_preferred(value, &err) < 0) {
        fprintf(stderr, "%s: --skeleton: %s\n", (const char *) prog, err.msg);
        return -1;
    }
    return 0;
}

/* "a, b or c" */
static void choice_list(const char *const *c, char *buf, size_t n) {
    int k = 0;
    while (c[k]) k++;
    buf[0] = 0;
    for (int i = 0; i < k; i++) {
        size_t l = strlen(buf);
        snprintf(buf + l, n - l, "%s%s", i == 0 ? "" : i == k - 1 ? " or " : ", ", c[i]);
    }
}

int mdcc_opt_take(const char *prog, const mdcc_opt_t *t, int n, int argc, char **argv, int *i) {
    const char *a = argv[*i];
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) return MDCC_OPT_HELP;
    if (strncmp(a, "--", 2) != 0) {
        fprintf(stderr, "%s: %s: unexpected argument (see --help)\n", prog, a);
        return -1;
    }
    const mdcc_opt_t *o = NULL;
    for (int k = 0; k < n && !o; k++)
        if (t[k].name && !strcmp(t[k].name, a)) o = &t[k];
    if (!o) {
        fprintf(stderr, "%s: unknown option %s (see --help)\n", prog, a);
        return -1;
    }
    if (o->kind == MDCC_OPT_FLAG) {
        *(int *) o->dst = 1;
        return 0;
    }
    if (*i + 1 >= argc) {
        fprintf(stderr, "%s: %s: needs a value (see --help)\n", prog, a);
        return -1;
    }
    const char *v = argv[++*i];
    switch (o->kind) {
    case MDCC_OPT_INT:
        return mdcc_parse_int(prog, a, v, (long) o->lo, (long) o->hi, o->dst);
    case MDCC_OPT_DOUBLE:
        return mdcc_parse_double(prog, a, v, o->lo, o->hi, o->dst);
    case MDCC_OPT_U64:
        if (mdcc_parse_u64(prog, a, v, o->dst) < 0) return -1;
        if (o->user) *(int *) o->user = 1;
        return 0;
    case MDCC_OPT_STRING:
        *(const char **) o->dst = v;
        return 0;
    case MDCC_OPT_CHOICE:
        for (int k = 0; o->choices[k]; k++)
            if (!strcmp(v, o->choices[k])) {
                *(int *) o->dst = o->values ? o->values[k] : k;
                return 0;
            }
        {
            char list[256];
            choice_list(o->choices, list, sizeof list);
            fprintf(stderr, "%s: %s: expected %s, got '%s'\n", prog, a, list, v);
        }
        return -1;
    case MDCC_OPT_FN:
        return o->fn(v, o->user);
    default:
        return -1;
    }
}

void mdcc_opt_help(FILE *f, const mdcc_opt_t *t, int n, int width) {
    for (int k = 0; k < n; k++) {
        const char *h = t[k].help ? t[k].help : "";
        if (!t[k].label) {
            if (!t[k].name) fprintf(f, "%s\n", h); /* a heading */
            continue;
        }
        int first = 1;
        for (;;) {
            const char *nl = strchr(h, '\n');
            int len = nl ? (int) (nl - h) : (int) strlen(h);
            fprintf(f, "  %-*s%.*s\n", width, first ? t[k].label : "", len, h);
            first = 0;
            if (!nl) break;
            h = nl + 1;
        }
    }
}
