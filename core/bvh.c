/*
 * bvh.c - BVH parser and forward kinematics (see bvh.h).
 *
 * Design. The parser is a hand-written tokenizer over a length-bounded buffer (no NUL needed,
 * no allocation per token) feeding an iterative recursive-descent reader with an explicit
 * stack, so nesting depth, joint count, channel count and frame count are all capped before
 * anything is allocated: the file will be fuzzed, and a header that lies about Frames: must
 * not make us allocate gigabytes (we check the claim against the bytes actually left). Every
 * error names the line where it was noticed and what was expected there.
 *
 * MOTION rows: the usual layout is one frame per line, and then a short or long line is
 * reported as "frame N has K values, expected C". Files that wrap rows over several lines
 * (or put everything on one) are read as a plain stream of numbers; the layout is decided by
 * the first data line (C values: one frame per line).
 *
 * Forward kinematics works on local poses (unit quaternion + translation per joint) decoded
 * from the channel values, so resampling can slerp rotations and spline translations at the
 * channel level BEFORE FK: bone lengths stay exactly what the file says, whatever the rate.
 * Everything is double; rotations are quaternions until the output matrices.
 */
#include "bvh.h"

#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "motion_internal.h"

/* ======================================================================== tokenizer ===== */

typedef struct lexer {
    const char *p, *end;
    int line;
} lexer_t;

typedef struct token {
    const char *s;
    size_t n; /* 0 at end of input */
    int line;
} token_t;

static int is_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

/* Skips whitespace, counting lines (LF, CRLF and lone CR all end a line). */
static void skip_space(lexer_t *lx) {
    while (lx->p < lx->end && is_space(*lx->p)) {
        if (*lx->p == '\n')
            lx->line++;
        else if (*lx->p == '\r' && (lx->p + 1 >= lx->end || lx->p[1] != '\n'))
            lx->line++;
        lx->p++;
    }
}

/* Braces are tokens of their own even when glued to a word ("hip{"). */
static token_t next_token(lexer_t *lx) {
    skip_space(lx);
    token_t t = {lx->p, 0, lx->line};
    if (lx->p >= lx->end) return t;
    if (*lx->p == '{' || *lx->p == '}') {
        lx->p++;
        t.n = 1;
        return t;
    }
    while (lx->p < lx->end && !is_space(*lx->p) && *lx->p != '{' && *lx->p != '}') lx->p++;
    t.n = (size_t) (lx->p - t.s);
    return t;
}

static int tok_is(token_t t, const char *word) {
    size_t n = strlen(word);
    return t.n == n && strncasecmp(t.s, word, n) == 0;
}

/* Printable, clipped copy of a token for messages ("end of file" when there is none). */
static const char *tok_show(token_t t, char *buf, size_t cap) {
    if (t.n == 0) return "end of file";
    size_t n = t.n < cap - 4 ? t.n : cap - 4, k = 0;
    buf[k++] = '\'';
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char) t.s[i];
        buf[k++] = (c >= 0x20 && c < 0x7f) ? (char) c : '?';
    }
    if (n < t.n) buf[k - 1] = '~'; /* marks a clipped token */
    buf[k++] = '\'';
    buf[k] = 0;
    return buf;
}

/* Exact powers of ten (all exactly representable as doubles). */
static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* Clinger's fast path: a decimal with at most 15 significant digits and a decimal exponent
 * within +-22 is mantissa * or / an exact power of ten, ONE correctly rounded operation, so
 * the result equals strtod's. Covers nearly every number in mocap files and is several times
 * faster than strtod (no copy, no locale). -1: not on the fast path (the caller uses strtod). */
static int fast_number(const char *s, size_t n, double *out) {
    size_t i = 0;
    int neg = 0, digits = 0, exp10 = 0, any = 0;
    uint64_t mant = 0;
    if (i < n && (s[i] == '+' || s[i] == '-')) neg = s[i] == '-', i++;
    for (; i < n && s[i] >= '0' && s[i] <= '9'; i++, any = 1) {
        if (mant == 0 && s[i] == '0') continue; /* leading zeros are not significant */
        if (digits++ >= 15) return -1;
        mant = mant * 10 + (uint64_t) (s[i] - '0');
    }
    if (i < n && s[i] == '.') {
        for (i++; i < n && s[i] >= '0' && s[i] <= '9'; i++, any = 1) {
            exp10--;
            if (mant == 0 && s[i] == '0') continue;
            if (digits++ >= 15) return -1;
            mant = mant * 10 + (uint64_t) (s[i] - '0');
        }
    }
    if (!any) return -1;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        int eneg = 0, e = 0, ed = 0;
        i++;
        if (i < n && (s[i] == '+' || s[i] == '-')) eneg = s[i] == '-', i++;
        for (; i < n && s[i] >= '0' && s[i] <= '9'; i++, ed++)
            if (e < 100000) e = e * 10 + (s[i] - '0');
        if (!ed) return -1;
        exp10 += eneg ? -e : e;
    }
    if (i != n) return -1;
    if (mant == 0) {
        *out = neg ? -0.0 : 0.0;
        return 0;
    }
    if (exp10 < -22 || exp10 > 22) return -1;
    double v = (double) mant; /* exact: mant < 10^15 < 2^53 */
    v = exp10 < 0 ? v / pow10_exact[-exp10] : v * pow10_exact[exp10];
    *out = neg ? -v : v;
    return 0;
}

/* Number token -> finite double. Returns 0, or MDC_EPARSE / MDC_ENUMERIC with a short reason
 * in why (the caller adds the line and the context). */
static int tok_number(token_t t, double *out, const char **why) {
    char buf[72];
    if (t.n == 0) {
        *why = "expected a number";
        return MDC_EPARSE;
    }
    if (t.n >= sizeof buf) {
        *why = "number too long";
        return MDC_EPARSE;
    }
    size_t i = 0;
    if (t.s[0] == '+' || t.s[0] == '-') i = 1;
    if (t.n - i >= 3 &&
        (strncasecmp(t.s + i, "nan", 3) == 0 || strncasecmp(t.s + i, "inf", 3) == 0)) {
        *why = "non-finite number (NaN/inf are refused)";
        return MDC_ENUMERIC;
    }
    for (size_t k = 0; k < t.n; k++) {
        char c = t.s[k];
        if (!((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')) {
            *why = "expected a number";
            return MDC_EPARSE;
        }
    }
    if (fast_number(t.s, t.n, out) == 0) return 0;
    memcpy(buf, t.s, t.n);
    buf[t.n] = 0;
    char *end = NULL;
    double v = strtod(buf, &end);
    if (end != buf + t.n) {
        *why = "expected a number";
        return MDC_EPARSE;
    }
    if (!isfinite(v)) {
        *why = "number out of range (non-finite)";
        return MDC_ENUMERIC;
    }
    *out = v;
    return 0;
}

/* Non-negative integer token. */
static int tok_int(token_t t, long max, long *out) {
    if (t.n == 0 || t.n > 18) return -1;
    long v = 0;
    for (size_t i = 0; i < t.n; i++) {
        if (t.s[i] < '0' || t.s[i] > '9') return -1;
        v = v * 10 + (t.s[i] - '0');
        if (v > max) return -2;
    }
    *out = v;
    return 0;
}

/* =========================================================================== parser ===== */

typedef struct parser {
    lexer_t lx;
    mdc_bvh_t *b;
    int cap_joints;
    mdc_error_t *err;
} parser_t;

/* Fills the error as "bvh line N: <message>" and returns status. */
static int perr(parser_t *P, int status, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int perr(parser_t *P, int status, int line, const char *fmt, ...) {
    if (P->err) {
        char msg[448];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        mdc_error_set(P->err, status, "bvh line %d: %s", line, msg);
    }
    return status;
}
#define PERR perr

static const char *const channel_names[6] = {"Xposition", "Yposition", "Zposition",
                                             "Xrotation", "Yrotation", "Zrotation"};

static int add_joint(parser_t *P, int parent, int line, int *index) {
    mdc_bvh_t *b = P->b;
    if (b->n_joints >= MDC_BVH_MAX_JOINTS)
        return PERR(P, MDC_ERANGE, line, "more than %d joints (limit)", MDC_BVH_MAX_JOINTS);
    if (b->n_joints == P->cap_joints) {
        int cap = P->cap_joints ? P->cap_joints * 2 : 64;
        mdc_bvh_joint_t *nj = realloc(b->joints, (size_t) cap * sizeof *nj);
        if (!nj) return PERR(P, MDC_ENOMEM, line, "out of memory for joints");
        b->joints = nj;
        P->cap_joints = cap;
    }
    mdc_bvh_joint_t *j = &b->joints[b->n_joints];
    memset(j, 0, sizeof *j);
    j->parent = parent;
    j->line = line;
    j->first_channel = b->n_channels;
    *index = b->n_joints++;
    return 0;
}

static int read_name(parser_t *P, mdc_bvh_joint_t *j, const char *kw) {
    char show[64];
    token_t t = next_token(&P->lx);
    if (t.n == 0 || tok_is(t, "{") || tok_is(t, "}"))
        return PERR(P, MDC_EPARSE, t.n ? t.line : P->lx.line, "expected a name after %s, got %s",
                    kw, tok_show(t, show, sizeof show));
    if (t.n >= MDC_BVH_NAME_MAX)
        return PERR(P, MDC_EPARSE, t.line, "joint name %s is longer than %d bytes",
                    tok_show(t, show, sizeof show), MDC_BVH_NAME_MAX - 1);
    /* Control bytes (a NUL among them) would make the name differ from what is written
     * back, and no exporter produces them. */
    for (size_t i = 0; i < t.n; i++)
        if ((unsigned char) t.s[i] < 0x20 || t.s[i] == 0x7f)
            return PERR(P, MDC_EPARSE, t.line,
                        "joint name after %s contains a control byte (0x%02x at offset %zu)",
                        kw, (unsigned char) t.s[i], i);
    memcpy(j->name, t.s, t.n);
    j->name[t.n] = 0;
    /* Names identify joints in mapping tables, so they must be unique. */
    for (int i = 0; i < P->b->n_joints - 1; i++)
        if (!P->b->joints[i].is_end_site && strcmp(P->b->joints[i].name, j->name) == 0)
            return PERR(P, MDC_EPARSE, t.line, "duplicate joint name '%s' (first at line %d)",
                        j->name, P->b->joints[i].line);
    return 0;
}

static int expect_open(parser_t *P, const char *after) {
    char show[64];
    token_t t = next_token(&P->lx);
    if (!tok_is(t, "{"))
        return PERR(P, MDC_EPARSE, t.n ? t.line : P->lx.line, "expected '{' after %s, got %s",
                    after, tok_show(t, show, sizeof show));
    return 0;
}

static int read_offset(parser_t *P, mdc_bvh_joint_t *j) {
    char show[64];
    for (int a = 0; a < 3; a++) {
        token_t t = next_token(&P->lx);
        const char *why = NULL;
        int rc = tok_number(t, &j->offset[a], &why);
        if (rc < 0)
            return PERR(P, rc, t.n ? t.line : P->lx.line, "OFFSET of '%s': %s, got %s", j->name,
                        why, tok_show(t, show, sizeof show));
    }
    return 0;
}

static int read_channels(parser_t *P, mdc_bvh_joint_t *j) {
    char show[64];
    token_t t = next_token(&P->lx);
    long n = 0;
    if (tok_int(t, 6, &n) != 0)
        return PERR(P, MDC_EPARSE, t.n ? t.line : P->lx.line,
                    "CHANNELS of '%s': expected a count from 0 to 6, got %s", j->name,
                    tok_show(t, show, sizeof show));
    int seen_pos[3] = {0, 0, 0};
    for (long i = 0; i < n; i++) {
        token_t c = next_token(&P->lx);
        int kind = -1;
        for (int k = 0; k < 6; k++)
            if (tok_is(c, channel_names[k])) kind = k;
        if (kind < 0)
            return PERR(P, MDC_EPARSE, c.n ? c.line : P->lx.line,
                        "CHANNELS of '%s': expected channel %ld of %ld (Xposition, Yposition, "
                        "Zposition, Xrotation, Yrotation or Zrotation), got %s",
                        j->name, i + 1, n, tok_show(c, show, sizeof show));
        if (kind < 3) {
            if (seen_pos[kind])
                return PERR(P, MDC_EPARSE, c.line, "CHANNELS of '%s': %s given twice", j->name,
                            channel_names[kind]);
            seen_pos[kind] = 1;
        }
        j->channel[i] = (unsigned char) kind;
    }
    j->n_channels = (int) n;
    j->first_channel = P->b->n_channels;
    P->b->n_channels += (int) n;
    return 0;
}

/* One ROOT block (the ROOT keyword has been read), iteratively. */
static int parse_root(parser_t *P, int root_line) {
    char show[64];
    int stack[MDC_BVH_MAX_DEPTH];
    int seen_offset[MDC_BVH_MAX_DEPTH], seen_channels[MDC_BVH_MAX_DEPTH];
    int depth = 0, idx, rc;
    if ((rc = add_joint(P, -1, root_line, &idx)) < 0) return rc;
    if ((rc = read_name(P, &P->b->joints[idx], "ROOT")) < 0) return rc;
    if ((rc = expect_open(P, "ROOT name")) < 0) return rc;
    stack[0] = idx, seen_offset[0] = seen_channels[0] = 0, depth = 1;
    while (depth > 0) {
        int top = stack[depth - 1];
        mdc_bvh_joint_t *j = &P->b->joints[top];
        token_t t = next_token(&P->lx);
        if (tok_is(t, "OFFSET")) {
            if (seen_offset[depth - 1])
                return PERR(P, MDC_EPARSE, t.line, "second OFFSET in '%s'", j->name);
            seen_offset[depth - 1] = 1;
            if ((rc = read_offset(P, j)) < 0) return rc;
        } else if (tok_is(t, "CHANNELS")) {
            if (j->is_end_site)
                return PERR(P, MDC_EPARSE, t.line, "End Site of '%s' cannot have CHANNELS",
                            P->b->joints[j->parent].name);
            if (seen_channels[depth - 1])
                return PERR(P, MDC_EPARSE, t.line, "second CHANNELS in '%s'", j->name);
            /* Channel columns follow the order CHANNELS lines appear in the file. */
            seen_channels[depth - 1] = 1;
            if ((rc = read_channels(P, j)) < 0) return rc;
        } else if (tok_is(t, "JOINT") || tok_is(t, "End")) {
            int end = tok_is(t, "End");
            if (j->is_end_site)
                return PERR(P, MDC_EPARSE, t.line, "End Site of '%s' cannot contain %s",
                            P->b->joints[j->parent].name, end ? "an End Site" : "a JOINT");
            if (depth >= MDC_BVH_MAX_DEPTH)
                return PERR(P, MDC_ERANGE, t.line, "joints nested deeper than %d (limit)",
                            MDC_BVH_MAX_DEPTH);
            if ((rc = add_joint(P, top, t.line, &idx)) < 0) return rc;
            mdc_bvh_joint_t *c = &P->b->joints[idx];
            if (end) {
                token_t s = next_token(&P->lx);
                if (!tok_is(s, "Site"))
                    return PERR(P, MDC_EPARSE, s.n ? s.line : P->lx.line,
                                "expected 'Site' after 'End', got %s",
                                tok_show(s, show, sizeof show));
                c->is_end_site = 1;
                /* "<parent>_end", then "_end2", ... for further End Sites of one parent. */
                int nth = 1;
                for (int i = 0; i < idx; i++)
                    if (P->b->joints[i].is_end_site && P->b->joints[i].parent == top) nth++;
                const char *pn = P->b->joints[top].name;
                if (nth == 1)
                    snprintf(c->name, sizeof c->name, "%.*s_end", MDC_BVH_NAME_MAX - 16, pn);
                else
                    snprintf(c->name, sizeof c->name, "%.*s_end%d", MDC_BVH_NAME_MAX - 16, pn,
                             nth % 100000);
                if ((rc = expect_open(P, "End Site")) < 0) return rc;
            } else {
                if ((rc = read_name(P, c, "JOINT")) < 0) return rc;
                if ((rc = expect_open(P, "JOINT name")) < 0) return rc;
            }
            stack[depth] = idx, seen_offset[depth] = seen_channels[depth] = 0, depth++;
        } else if (tok_is(t, "}")) {
            if (!seen_offset[depth - 1])
                return PERR(P, MDC_EPARSE, t.line, "'%s' (line %d) closes without an OFFSET",
                            j->name, j->line);
            depth--;
        } else if (t.n == 0) {
            return PERR(P, MDC_EPARSE, P->lx.line,
                        "file ends inside '%s' (opened at line %d): expected '}'", j->name,
                        j->line);
        } else {
            return PERR(P, MDC_EPARSE, t.line,
                        "expected OFFSET, CHANNELS, JOINT, End Site or '}' in '%s', got %s",
                        j->name, tok_show(t, show, sizeof show));
        }
    }
    return 0;
}

/* Reads "KEY: value" where the colon may be glued to KEY, to the value or stand alone, and
 * the value may be glued to the colon ("Frames:317"). */
static int read_key(parser_t *P, const char *key, token_t *value) {
    char show[64];
    token_t t = next_token(&P->lx);
    size_t kn = strlen(key);
    int line = t.n ? t.line : P->lx.line;
    if (t.n < kn || strncasecmp(t.s, key, kn) != 0)
        return PERR(P, MDC_EPARSE, line, "expected '%s:', got %s", key,
                    tok_show(t, show, sizeof show));
    token_t rest = {t.s + kn, t.n - kn, t.line};
    if (rest.n == 0) { /* "Frames" then ":" or ":317" */
        rest = next_token(&P->lx);
        if (rest.n == 0 || rest.s[0] != ':')
            return PERR(P, MDC_EPARSE, rest.n ? rest.line : line, "expected ':' after '%s', got %s",
                        key, tok_show(rest, show, sizeof show));
    } else if (rest.s[0] != ':') {
        return PERR(P, MDC_EPARSE, line, "expected '%s:', got %s", key,
                    tok_show(t, show, sizeof show));
    }
    rest.s++, rest.n--;
    if (rest.n == 0) rest = next_token(&P->lx);
    *value = rest;
    return 0;
}

/* Describes column col of a row ("'hip' Xposition") for messages. */
static void column_name(const mdc_bvh_t *b, int col, char *buf, size_t cap) {
    for (int i = 0; i < b->n_joints; i++) {
        const mdc_bvh_joint_t *j = &b->joints[i];
        if (col >= j->first_channel && col < j->first_channel + j->n_channels) {
            snprintf(buf, cap, "'%s' %s", j->name,
                     channel_names[j->channel[col - j->first_channel]]);
            return;
        }
    }
    snprintf(buf, cap, "column %d", col);
}

static int parse_motion(parser_t *P) {
    char show[64], colname[160];
    mdc_bvh_t *b = P->b;
    token_t v;
    int rc;
    if ((rc = read_key(P, "Frames", &v)) < 0) return rc;
    long nf = 0;
    int ir = tok_int(v, MDC_BVH_MAX_FRAMES, &nf);
    if (ir == -2)
        return PERR(P, MDC_ERANGE, v.line, "Frames: more than %d (limit)", MDC_BVH_MAX_FRAMES);
    if (ir != 0 || nf < 1)
        return PERR(P, MDC_EPARSE, v.n ? v.line : P->lx.line,
                    "Frames: expected a whole number of frames >= 1, got %s",
                    tok_show(v, show, sizeof show));
    int frames_line = v.line;
    token_t fw = next_token(&P->lx);
    if (!tok_is(fw, "Frame"))
        return PERR(P, MDC_EPARSE, fw.n ? fw.line : P->lx.line, "expected 'Frame Time:', got %s",
                    tok_show(fw, show, sizeof show));
    if ((rc = read_key(P, "Time", &v)) < 0) return rc;
    const char *why = NULL;
    if ((rc = tok_number(v, &b->frame_time, &why)) < 0)
        return PERR(P, rc, v.n ? v.line : P->lx.line, "Frame Time: %s, got %s", why,
                    tok_show(v, show, sizeof show));
    if (!(b->frame_time >= 1e-6 && b->frame_time <= 3600))
        return PERR(P, MDC_ERANGE, v.line, "Frame Time: %g s is outside [1e-6, 3600]",
                    b->frame_time);

    const int C = b->n_channels;
    const long total = nf * (long) C;
    if (total > MDC_BVH_MAX_VALUES)
        return PERR(P, MDC_ERANGE, frames_line,
                    "%ld frames x %d channels exceed the limit of %d values", nf, C,
                    MDC_BVH_MAX_VALUES);
    /* Never trust the count: each value needs at least one character and one separator, so
     * no more than left / 2 + 1 values can follow. Allocating only that much keeps a lying
     * header cheap, and the loop below still reports exactly how many frames there were. */
    size_t left = (size_t) (P->lx.end - P->lx.p);
    size_t cap = (size_t) total < left / 2 + 1 ? (size_t) total : left / 2 + 1;
    b->n_frames = (int) nf;
    b->values = malloc((cap > 0 ? cap : 1) * sizeof *b->values);
    if (!b->values) return PERR(P, MDC_ENOMEM, frames_line, "out of memory for %ld values", total);

    /* Line by line: count a line's tokens first, then decide (one frame per line or stream). */
    lexer_t *lx = &P->lx;
    long idx = 0;
    int mode = 0; /* 0 undecided, 1 one frame per line, 2 stream */
    while (1) {
        /* Skip blank space up to the first token of the next non-empty line. */
        skip_space(lx);
        if (lx->p >= lx->end) break;
        int line = lx->line;
        const char *q = lx->p;
        long k = 0;
        while (q < lx->end && *q != '\n' && *q != '\r') {
            while (q < lx->end && (*q == ' ' || *q == '\t' || *q == '\f' || *q == '\v')) q++;
            if (q >= lx->end || *q == '\n' || *q == '\r') break;
            k++;
            while (q < lx->end && !is_space(*q)) q++;
        }
        if (mode == 0) mode = (k == C) ? 1 : 2;
        if (mode == 1) {
            if (idx / (C ? C : 1) >= nf || C == 0)
                return PERR(P, MDC_EPARSE, line, "more frames than 'Frames: %ld' declares", nf);
            if (k != C)
                return PERR(P, MDC_EPARSE, line, "frame %ld has %ld values, expected %d", idx / C,
                            k, C);
        } else if (idx + k > total) {
            return PERR(P, MDC_EPARSE, line,
                        "more values than 'Frames: %ld' x %d channels declares (%ld extra)", nf, C,
                        idx + k - total);
        }
        for (long i = 0; i < k; i++) {
            token_t t = next_token(lx);
            if ((rc = tok_number(t, &b->values[idx], &why)) < 0) {
                column_name(b, (int) (idx % C), colname, sizeof colname);
                return PERR(P, rc, t.line, "frame %ld, %s: %s, got %s", idx / C, colname, why,
                            tok_show(t, show, sizeof show));
            }
            idx++;
        }
    }
    if (idx < total) {
        if (mode == 1 || idx % (C ? C : 1) == 0)
            return PERR(P, MDC_EPARSE, lx->line,
                        "'Frames: %ld' (line %d) but the data has %ld frames", nf, frames_line,
                        idx / C);
        return PERR(P, MDC_EPARSE, lx->line,
                    "data ends inside frame %ld (%ld of %d values); 'Frames: %ld' at line %d",
                    idx / C, idx % C, C, nf, frames_line);
    }
    return 0;
}

int mdc_bvh_parse(const char *text, size_t len, mdc_bvh_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "bvh: no output pointer");
    *out = NULL;
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "bvh: no text");
    parser_t P = {{text, text + len, 1}, NULL, 0, err};
    /* UTF-8 byte order mark, as some Windows tools write it. */
    if (len >= 3 && (unsigned char) text[0] == 0xEF && (unsigned char) text[1] == 0xBB &&
        (unsigned char) text[2] == 0xBF)
        P.lx.p += 3;
    P.b = calloc(1, sizeof *P.b);
    if (!P.b) return mdc_error_set(err, MDC_ENOMEM, "bvh: out of memory");
    char show[64];
    int rc = 0;
    token_t t = next_token(&P.lx);
    if (!tok_is(t, "HIERARCHY")) {
        rc = PERR(&P, MDC_EPARSE, t.n ? t.line : P.lx.line, "expected 'HIERARCHY', got %s",
                  tok_show(t, show, sizeof show));
        goto fail;
    }
    while (1) {
        t = next_token(&P.lx);
        if (tok_is(t, "ROOT")) {
            if ((rc = parse_root(&P, t.line)) < 0) goto fail;
        } else if (tok_is(t, "MOTION")) {
            break;
        } else {
            rc = PERR(&P, MDC_EPARSE, t.n ? t.line : P.lx.line,
                      P.b->n_joints ? "expected ROOT or MOTION, got %s"
                                    : "expected ROOT after HIERARCHY, got %s",
                      tok_show(t, show, sizeof show));
            goto fail;
        }
    }
    if (P.b->n_joints == 0) {
        rc = PERR(&P, MDC_EPARSE, t.line, "MOTION before any ROOT joint");
        goto fail;
    }
    if ((rc = parse_motion(&P)) < 0) goto fail;
    *out = P.b;
    return MDC_OK;
fail:
    mdc_bvh_free(P.b);
    return rc;
}

int mdc_bvh_load(const char *path, mdc_bvh_t **out, mdc_error_t *err) {
    if (!out || !path) return mdc_error_set(err, MDC_EINVAL, "bvh: no path or output pointer");
    *out = NULL;
    char *buf = NULL;
    size_t n = 0;
    int rc = mdc__read_file(path, MDC_BVH_MAX_FILE, &buf, &n, err);
    if (rc < 0) return rc;
    rc = mdc_bvh_parse(buf, n, out, err);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    free(buf);
    return rc;
}

void mdc_bvh_free(mdc_bvh_t *bvh) {
    if (!bvh) return;
    free(bvh->joints);
    free(bvh->values);
    free(bvh);
}

int mdc_bvh_find(const mdc_bvh_t *bvh, const char *name) {
    if (!bvh || !name) return -1;
    for (int i = 0; i < bvh->n_joints; i++)
        if (strcmp(bvh->joints[i].name, name) == 0) return i;
    return -1;
}

double mdc_bvh_rate(const mdc_bvh_t *bvh) {
    if (!bvh || !(bvh->frame_time > 0)) return 0;
    /* Frame Time is usually printed with 6 digits (0.00833333 for 120 fps), some exporters
     * round harder (0.0333330 for 30 fps, 0.001% off): snap to the common rate it stands for
     * when within 0.05%, else to a whole number within 2e-6, so clips resample onto exact
     * grids. */
    static const double common[] = {24, 25, 30, 48, 50, 60, 72, 90, 100, 120, 144, 150, 180, 200,
                                    240, 250, 300, 360, 400, 480, 500, 600, 960, 1000};
    double r = 1.0 / bvh->frame_time, n = floor(r + 0.5);
    for (size_t i = 0; i < sizeof common / sizeof *common; i++)
        if (fabs(r - common[i]) <= 5e-4 * common[i]) return common[i];
    return n >= 1 && fabs(r - n) <= 2e-6 * r ? n : r;
}

int mdc_bvh_count_joints(const mdc_bvh_t *bvh) {
    int n = 0;
    for (int i = 0; bvh && i < bvh->n_joints; i++) n += !bvh->joints[i].is_end_site;
    return n;
}

/* ================================================================ forward kinematics ===== */

/* Local pose of joint j from its channels in one row: translation t and rotation q. The
 * rotation channels compose in file order, intrinsically: q = q_c1 q_c2 q_c3. */
static void joint_local(const mdc_bvh_joint_t *j, const double *row, int translation, double t[3],
                        double q[4]) {
    t[0] = j->offset[0], t[1] = j->offset[1], t[2] = j->offset[2];
    mdc__q_identity(q);
    for (int c = 0; c < j->n_channels; c++) {
        double v = row[j->first_channel + c];
        int k = j->channel[c];
        if (k < 3) {
            if (translation == MDC_BVH_TRANSLATION_ADD)
                t[k] += v;
            else
                t[k] = v;
        } else {
            double r[4];
            mdc__q_axis(r, k - 3, v * (MDC__PI / 180.0));
            mdc__q_mul(q, q, r);
        }
    }
}

/* World poses from local poses (parents precede children). */
static void fk_pose(const mdc_bvh_t *b, const double *lt, const double *lq, double *wp,
                    double *wq) {
    for (int i = 0; i < b->n_joints; i++) {
        int p = b->joints[i].parent;
        if (p < 0) {
            memcpy(wp + 3 * i, lt + 3 * i, 3 * sizeof(double));
            memcpy(wq + 4 * i, lq + 4 * i, 4 * sizeof(double));
        } else {
            double v[3];
            mdc__q_rotate(v, wq + 4 * p, lt + 3 * i);
            for (int a = 0; a < 3; a++) wp[3 * i + a] = wp[3 * p + a] + v[a];
            mdc__q_mul(wq + 4 * i, wq + 4 * p, lq + 4 * i);
            mdc__q_normalize(wq + 4 * i);
        }
    }
}

void mdc_bvh_fk_frame(const mdc_bvh_t *bvh, const double *values, int translation, double *pos,
                      double *rot) {
    int J = bvh->n_joints;
    if (J <= 0) return;
    double *buf = malloc((size_t) J * 14 * sizeof(double));
    MDC_ASSERT(buf != NULL); /* a few KB: failing here means the process is already lost */
    double *lt = buf, *lq = buf + 3 * J, *wq = buf + 7 * J, *wp = buf + 11 * J;
    for (int i = 0; i < J; i++)
        joint_local(&bvh->joints[i], values, translation, lt + 3 * i, lq + 4 * i);
    fk_pose(bvh, lt, lq, wp, wq);
    memcpy(pos, wp, (size_t) J * 3 * sizeof(double));
    if (rot)
        for (int i = 0; i < J; i++) mdc__q_to_mat(rot + 9 * i, wq + 4 * i);
    free(buf);
}

mdc_bvh_fk_params_t mdc_bvh_fk_default_params(void) {
    mdc_bvh_fk_params_t p = {0};
    p.rate_out = 0;
    p.scale = 1.0;
    p.translation = MDC_BVH_TRANSLATION_REPLACE;
    p.drop_frames = 0;
    p.want_rot = 1;
    return p;
}

void mdc_bvh_frames_free(mdc_bvh_frames_t *fr) {
    if (!fr) return;
    free(fr->pos);
    free(fr->rot);
    free(fr);
}

/* Uniform Catmull-Rom through p1 (u = 0) and p2 (u = 1). Constant input stays exactly constant,
 * which keeps fixed bone offsets bit-exact. */
static double catmull_rom(double p0, double p1, double p2, double p3, double u) {
    if (p0 == p1 && p1 == p2 && p2 == p3) return p1;
    return 0.5 * (2 * p1 + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u * u +
                  (-p0 + 3 * p1 - 3 * p2 + p3) * u * u * u);
}

int mdc_bvh_fk(const mdc_bvh_t *bvh, const mdc_bvh_fk_params_t *p_in, mdc_bvh_frames_t **out,
               mdc_error_t *err) {
    if (!bvh || !out) return mdc_error_set(err, MDC_EINVAL, "bvh fk: no input or output");
    *out = NULL;
    mdc_bvh_fk_params_t p = p_in ? *p_in : mdc_bvh_fk_default_params();
    double rate_in = mdc_bvh_rate(bvh);
    if (p.rate_out == 0) p.rate_out = rate_in;
    if (!(p.rate_out > 0 && p.rate_out <= 10000))
        return mdc_error_set(err, MDC_EINVAL, "bvh fk: output rate %g Hz is outside (0, 10000]",
                             p.rate_out);
    if (!(isfinite(p.scale) && p.scale != 0))
        return mdc_error_set(err, MDC_EINVAL, "bvh fk: scale %g must be finite and non-zero",
                             p.scale);
    if (p.drop_frames < 0 || p.drop_frames >= bvh->n_frames)
        return mdc_error_set(err, MDC_EINVAL,
                             "bvh fk: dropping %d frames leaves none of the %d frames",
                             p.drop_frames, bvh->n_frames);
    const int J = bvh->n_joints, C = bvh->n_channels;
    const int ns = bvh->n_frames - p.drop_frames;
    const double *rows = bvh->values + (size_t) p.drop_frames * C;
    int same = fabs(p.rate_out - rate_in) <= 1e-9 * rate_in;
    double n_out_d = same ? ns : floor((ns - 1) * p.rate_out / rate_in + 1e-9) + 1;
    if (n_out_d * J > (double) MDC_BVH_MAX_VALUES)
        return mdc_error_set(err, MDC_ERANGE, "bvh fk: %g output frames x %d joints is too many",
                             n_out_d, J);
    int n_out = (int) n_out_d;

    mdc_bvh_frames_t *fr = calloc(1, sizeof *fr);
    double *scratch = malloc((size_t) J * 4 * 11 * sizeof(double));
    if (fr) {
        fr->pos = malloc((size_t) n_out * J * 3 * sizeof(double));
        if (p.want_rot) fr->rot = malloc((size_t) n_out * J * 9 * sizeof(double));
    }
    if (!fr || !scratch || !fr->pos || (p.want_rot && !fr->rot)) {
        mdc_bvh_frames_free(fr);
        free(scratch);
        return mdc_error_set(err, MDC_ENOMEM, "bvh fk: out of memory for %d frames", n_out);
    }
    fr->n_frames = n_out, fr->n_joints = J, fr->rate = same ? rate_in : p.rate_out;
    /* Scratch: 4 local poses (frames i-1..i+2), the interpolated one, and the world pose. */
    double *lt[4], *lq[4];
    for (int k = 0; k < 4; k++) lt[k] = scratch + (size_t) J * 7 * k, lq[k] = lt[k] + 3 * J;
    double *it = scratch + (size_t) J * 28, *iq = it + 3 * J;
    double *wp = scratch + (size_t) J * 35, *wq = wp + 3 * J;

    for (int f = 0; f < n_out; f++) {
        double s = same ? f : f * rate_in / p.rate_out;
        int i = (int) floor(s);
        double u = s - i;
        if (i >= ns - 1) i = ns - 1, u = 0;
        if (u < 1e-12) u = 0;
        if (u == 0) {
            const double *row = rows + (size_t) i * C;
            for (int j = 0; j < J; j++)
                joint_local(&bvh->joints[j], row, p.translation, it + 3 * j, iq + 4 * j);
        } else {
            int idx[4] = {i > 0 ? i - 1 : 0, i, i + 1, i + 2 < ns ? i + 2 : ns - 1};
            for (int k = 0; k < 4; k++)
                for (int j = 0; j < J; j++)
                    joint_local(&bvh->joints[j], rows + (size_t) idx[k] * C, p.translation,
                                lt[k] + 3 * j, lq[k] + 4 * j);
            for (int j = 0; j < J; j++) {
                for (int a = 0; a < 3; a++) {
                    /* Past either end, extrapolate quadratically rather than repeat the
                     * end value, which would flatten the spline's slope there. */
                    double p1 = lt[1][3 * j + a], p2 = lt[2][3 * j + a];
                    double p0 = lt[0][3 * j + a], p3 = lt[3][3 * j + a];
                    if (i == 0) p0 = ns >= 3 ? 3 * p1 - 3 * p2 + p3 : 2 * p1 - p2;
                    if (i + 2 >= ns) p3 = ns >= 3 ? 3 * p2 - 3 * p1 + p0 : 2 * p2 - p1;
                    it[3 * j + a] = catmull_rom(p0, p1, p2, p3, u);
                }
                mdc__q_slerp(iq + 4 * j, lq[1] + 4 * j, lq[2] + 4 * j, u);
            }
        }
        fk_pose(bvh, it, iq, wp, wq);
        double *po = fr->pos + (size_t) f * J * 3;
        for (int k = 0; k < 3 * J; k++) po[k] = wp[k] * p.scale;
        if (fr->rot)
            for (int j = 0; j < J; j++)
                mdc__q_to_mat(fr->rot + ((size_t) f * J + j) * 9, wq + 4 * j);
    }
    free(scratch);
    *out = fr;
    return MDC_OK;
}

int mdc_bvh_world(const mdc_bvh_t *bvh, const mdc_bvh_fk_params_t *p_in, mdc_motion_t **out,
                  mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "bvh world: no output pointer");
    *out = NULL;
    mdc_bvh_fk_params_t p = p_in ? *p_in : mdc_bvh_fk_default_params();
    p.want_rot = 0;
    mdc_bvh_frames_t *fr = NULL;
    int rc = mdc_bvh_fk(bvh, &p, &fr, err);
    if (rc < 0) return rc;
    mdc_motion_t *m = mdc_motion_new(fr->n_frames, fr->n_joints, fr->rate);
    if (!m) {
        mdc_bvh_frames_free(fr);
        return mdc_error_set(err, MDC_ENOMEM, "bvh world: out of memory");
    }
    size_t n = (size_t) fr->n_frames * fr->n_joints * 3;
    for (size_t k = 0; k < n; k++) m->pos[k] = (float) fr->pos[k];
    mdc_bvh_frames_free(fr);
    *out = m;
    return MDC_OK;
}
