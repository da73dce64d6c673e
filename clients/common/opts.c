/*
 * clients/common/opts.c - option tables, number parsers and --server for the clients
 * (opts.h).
 *
 * Design. The table is data, so parsing, range checks and the option part of --help cannot
 * drift apart, as in server/config.c. What is not a plain value (a sensor spec, --compose's
 * list, --self-test) stays in the program: as an FN row, or handled before mdcc_opt_take.
 * Every message names the program and the flag, and says what to pass instead. The wording
 * of the messages is a style, not code, because the `mdc` subcommands had their own before
 * they had tables and their tests check it; a group of rows keeps its own style, so the
 * motion-input flags read the same ("mdc: --rate ...") in every command that takes them.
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

int mdcc_parse_long(const char *prog, const char *flag, const char *s, long lo, long hi,
                    long *out) {
    char *end = NULL;
    errno = 0;
    long v = s ? strtol(s, &end, 10) : 0;
    if (!s || !*s || *end || errno) {
        fprintf(stderr, "%s: %s: expected an integer, got '%s'\n", prog, flag, s ? s : "");
        return -1;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "%s: %s: %ld is out of range [%ld, %ld]\n", prog, flag, v, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

int mdcc_parse_number(const char *prog, const char *flag, const char *s, double lo, double hi,
                      double *out) {
    char *end = NULL;
    errno = 0;
    double v = s ? strtod(s, &end) : 0;
    if (!s || !*s || *end || errno || v != v) {
        fprintf(stderr, "%s: %s: expected a number, got '%s'\n", prog, flag, s ? s : "");
        return -1;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "%s: %s: %g is out of range [%g, %g]\n", prog, flag, v, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

/* mdcc_parse_int's checks and message, into a long. */
static int parse_long_clients(const char *prog, const char *flag, const char *s, long lo, long hi,
                              long *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi) {
        fprintf(stderr, "%s: %s: expected an integer in [%ld, %ld], got '%s'\n", prog, flag, lo, hi,
                s);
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

static const mdcc_opt_style_t clients_style = {
    .numbers = MDCC_NUM_CLIENTS,
    .missing = "%s: %s: needs a value (see --help)\n",
    .unknown = "%s: unknown option %s (see --help)\n",
    .stray = "%s: %s: unexpected argument (see --help)\n",
};

/* The first option row named name[0, len), searched through groups; *os: the style its
 * messages use. */
static const mdcc_opt_t *find(const mdcc_opt_t *t, int n, const char *name, size_t len,
                              const mdcc_opt_style_t *style, const mdcc_opt_style_t **os) {
    for (int k = 0; k < n; k++) {
        if (t[k].kind == MDCC_OPT_GROUP) {
            const mdcc_opt_t *o =
                find(t[k].group, t[k].n_group, name, len, t[k].style ? t[k].style : style, os);
            if (o) return o;
        } else if (t[k].name && strlen(t[k].name) == len && !strncmp(t[k].name, name, len)) {
            *os = style;
            return &t[k];
        }
    }
    return NULL;
}

static int value_row(const mdcc_opt_t *o) {
    return o->kind != MDCC_OPT_FLAG && o->kind != MDCC_OPT_SET && o->kind != MDCC_OPT_TEXT;
}

static int take_int(const mdcc_opt_style_t *os, const mdcc_opt_t *o, const char *v) {
    long x;
    int rc = os->numbers == MDCC_NUM_MDC
                 ? mdcc_parse_long(os->prog, o->name, v, (long) o->lo, (long) o->hi, &x)
                 : parse_long_clients(os->prog, o->name, v, (long) o->lo, (long) o->hi, &x);
    if (rc < 0) return -1;
    if (o->size == 8) {
        int64_t w = x;
        memcpy(o->dst, &w, sizeof w);
    } else {
        *(int *) o->dst = (int) x;
    }
    return 0;
}

int mdcc_opt_take_style(const mdcc_opt_style_t *style, const mdcc_opt_t *t, int n, int argc,
                        char **argv, int *i) {
    const char *a = argv[*i];
    const char *prog = style->prog;
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) return MDCC_OPT_HELP;
    const mdcc_opt_style_t *os = style;
    const mdcc_opt_t *o = NULL;
    const char *v = NULL;
    if (strncmp(a, "--", 2) != 0 && style->stray) {
        fprintf(stderr, style->stray, prog, a);
        return -1;
    }
    if (!strncmp(a, "--", 2)) {
        o = find(t, n, a, strlen(a), style, &os);
        const char *eq = o ? NULL : strchr(a, '=');
        if (eq) {
            o = find(t, n, a, (size_t) (eq - a), style, &os);
            if (o && value_row(o) && os->equals)
                v = eq + 1;
            else
                o = NULL;
        }
    }
    if (!o) {
        if (style->unknown_last_missing && *i + 1 >= argc) {
            fprintf(stderr, style->missing, prog, a);
            if (style->usage && style->usage_on_missing) style->usage(stderr);
            return -1;
        }
        if (!style->unknown) return MDCC_OPT_UNKNOWN;
        fprintf(stderr, style->unknown, prog, a);
        if (style->usage) style->usage(stderr);
        return -1;
    }
    if (o->kind == MDCC_OPT_FLAG || o->kind == MDCC_OPT_SET) {
        *(int *) o->dst = o->kind == MDCC_OPT_FLAG ? 1 : (int) o->lo;
        return 0;
    }
    if (!v) {
        if (*i + 1 >= argc) {
            fprintf(stderr, os->missing ? os->missing : clients_style.missing, os->prog, o->name);
            if (style->usage && style->usage_on_missing) style->usage(stderr);
            return -1;
        }
        v = argv[++*i];
    }
    switch (o->kind) {
    case MDCC_OPT_INT:
        return take_int(os, o, v);
    case MDCC_OPT_DOUBLE:
        return os->numbers == MDCC_NUM_MDC
                   ? mdcc_parse_number(os->prog, o->name, v, o->lo, o->hi, o->dst)
                   : mdcc_parse_double(os->prog, o->name, v, o->lo, o->hi, o->dst);
    case MDCC_OPT_U64:
        if (mdcc_parse_u64(os->prog, o->name, v, o->dst) < 0) return -1;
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
            fprintf(stderr, "%s: %s: expected %s, got '%s'\n", os->prog, o->name, list, v);
        }
        return -1;
    case MDCC_OPT_FN:
        return o->fn(v, o->user);
    default:
        return -1;
    }
}

int mdcc_opt_take(const char *prog, const mdcc_opt_t *t, int n, int argc, char **argv, int *i) {
    mdcc_opt_style_t style = clients_style;
    style.prog = prog;
    return mdcc_opt_take_style(&style, t, n, argc, argv, i);
}

void mdcc_opt_help(FILE *f, const mdcc_opt_t *t, int n, int width) {
    for (int k = 0; k < n; k++) {
        if (t[k].kind == MDCC_OPT_GROUP) {
            mdcc_opt_help(f, t[k].group, t[k].n_group, width);
            continue;
        }
        const char *h = t[k].help ? t[k].help : "";
        if (!t[k].label) {
            if (!t[k].name) fprintf(f, "%s\n", h); /* a heading */
            continue;
        }
        int first = 1;
        int ll = (int) strlen(t[k].label), pad = ll >= width ? ll + 2 : width;
        for (;;) {
            const char *nl = strchr(h, '\n');
            int len = nl ? (int) (nl - h) : (int) strlen(h);
            if (first)
                fprintf(f, "  %-*s%.*s\n", pad, t[k].label, len, h);
            else
                fprintf(f, "  %-*s%.*s\n", width, "", len, h);
            first = 0;
            if (!nl) break;
            h = nl + 1;
        }
    }
}
