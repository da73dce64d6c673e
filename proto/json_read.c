/*
 * json_read.c - strict reading of cJSON trees with the path of every value in the errors.
 *
 * Design: cJSON builds the tree; everything here validates it. The cursor keeps the JSON path
 * of the value being read ("complete.clip_a.frames") so every error names its field. Paths
 * are pushed for fields, but for the elements of big number arrays only when an error is
 * reported, so a 100k-number message costs no formatting. cJSON stops at NaN and Infinity
 * (they are not JSON, but Python's json module writes them); the failure offset is then
 * re-scanned by a small tokenizer (scan_path) that rebuilds the path up to that byte, so the
 * client still learns which number was not finite. Nothing here allocates except cJSON and
 * the caller's float blocks; nothing trusts a count that was not walked.
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------ cursor */

int mdc__fail(mdc__pctx_t *c, int code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    mdc__proto_errv(c->err, code, c->path, fmt, ap);
    va_end(ap);
    return code;
}

static void append(mdc__pctx_t *c, const char *s, size_t n) {
    /* Paths are clipped (never failing) at the buffer size; a "..." marks a clipped tail. */
    size_t room = sizeof c->path - 1 - c->plen;
    if (n > room) {
        n = room;
        if (n >= 3) {
            memcpy(c->path + c->plen, s, n - 3);
            memcpy(c->path + c->plen + n - 3, "...", 3);
            c->plen += n;
            c->path[c->plen] = '\0';
            return;
        }
    }
    memcpy(c->path + c->plen, s, n);
    c->plen += n;
    c->path[c->plen] = '\0';
}

size_t mdc__push_key(mdc__pctx_t *c, const char *k) {
    size_t old = c->plen;
    char clip[48];
    mdc__proto_clip(clip, sizeof clip, k, strlen(k));
    append(c, ".", 1);
    append(c, clip, strlen(clip));
    return old;
}

size_t mdc__push_idx(mdc__pctx_t *c, long i) {
    size_t old = c->plen;
    char t[32];
    int n = snprintf(t, sizeof t, "[%ld]", i);
    append(c, t, (size_t) n);
    return old;
}

void mdc__pop(mdc__pctx_t *c, size_t old) {
    c->plen = old;
    c->path[old] = '\0';
}

void mdc__set_root(mdc__pctx_t *c, const char *name) {
    c->plen = 0;
    c->path[0] = '\0';
    append(c, name, strlen(name));
}

const char *mdc__jtype(const cJSON *it) {
    if (!it || cJSON_IsNull(it)) return "null";
    if (cJSON_IsBool(it)) return "a boolean";
    if (cJSON_IsNumber(it)) return "a number";
    if (cJSON_IsString(it)) return "a string";
    if (cJSON_IsArray(it)) return "an array";
    if (cJSON_IsObject(it)) return "an object";
    return "an invalid value";
}

/* ------------------------------------------------------------------ parsing the text */

/* Rebuilds the JSON path of the value starting at buf[off], assuming buf[0..off) is a valid
 * JSON prefix (cJSON accepted it). Writes "type.key[3][16][2]" into c->path, with the
 * message's "type" as root when it was seen before off, and the top-level "id" into err when
 * it came before off. Returns the nesting depth at off. */
static int scan_path(mdc__pctx_t *c, const char *buf, size_t off) {
    enum { MAXD = 32 };
    struct {
        char arr;     /* 1 array, 0 object */
        long idx;     /* array index */
        char key[48]; /* object: last key */
    } st[MAXD];
    int depth = 0, over = 0; /* over: levels beyond MAXD */
    int want_key = 0;        /* inside an object, the next string is a key */
    char type[48] = "message";
    int last_was_type_key = 0, last_was_id_key = 0;
    char last_sig = 0; /* last significant character before off (strings count as '"') */
    for (size_t i = 0; i < off; i++) {
        char ch = buf[i];
        if (ch != ' ' && ch != '\n' && ch != '\r' && ch != '\t') last_sig = ch;
        if (ch == '{' || ch == '[') {
            if (depth < MAXD) {
                st[depth].arr = ch == '[';
                st[depth].idx = 0;
                st[depth].key[0] = '\0';
                depth++;
            } else {
                over++;
            }
            want_key = ch == '{';
        } else if (ch == '}' || ch == ']') {
            if (over)
                over--;
            else if (depth)
                depth--;
            want_key = 0;
        } else if (ch == ',') {
            if (!over && depth) {
                if (st[depth - 1].arr)
                    st[depth - 1].idx++;
                else
                    want_key = 1;
            }
        } else if (ch == ':') {
            want_key = 0;
        } else if (ch == '"') {
            size_t s = ++i;
            while (i < off && buf[i] != '"') i += buf[i] == '\\' ? 2 : 1;
            size_t n = (i < off ? i : off) - s;
            if (!over && depth && !st[depth - 1].arr && want_key) {
                mdc__proto_clip(st[depth - 1].key, sizeof st[depth - 1].key, buf + s, n);
                last_was_type_key = depth == 1 && n == 4 && memcmp(buf + s, "type", 4) == 0;
                last_was_id_key = depth == 1 && n == 2 && memcmp(buf + s, "id", 2) == 0;
            } else if (last_was_type_key && depth == 1) {
                mdc__proto_clip(type, sizeof type, buf + s, n);
                last_was_type_key = 0;
            } else if (last_was_id_key && depth == 1 && c->err) {
                /* The request id, so even a syntax error can be matched to its request. */
                char id[MDC_PROTO_ID_MAX + 1];
                if (n <= MDC_PROTO_ID_MAX) {
                    memcpy(id, buf + s, n);
                    id[n] = '\0';
                    if (mdc__proto_valid_id(id)) {
                        memcpy(c->err->id, id, n + 1);
                        c->err->has_id = 1;
                    }
                }
                last_was_id_key = 0;
            }
        }
    }
    mdc__set_root(c, type);
    for (int d = 0; d < depth; d++) {
        /* The innermost object's last key names the failing value only when the failure is
         * right after its ':'; otherwise the fault is between members: name the object. */
        int inner = d == depth - 1 && !over;
        if (st[d].arr)
            mdc__push_idx(c, st[d].idx);
        else if (st[d].key[0] && (!inner || last_sig == ':'))
            mdc__push_key(c, st[d].key);
    }
    if (over) append(c, "...", 3);
    return depth + over;
}

static const char *nonfinite_literal(const char *p, size_t n) {
    static const char *const lits[] = {"NaN",       "-NaN", "nan",  "-nan", "Infinity", "-Infinity",
                                       "+Infinity", "inf",  "-inf", "+inf", "+NaN"};
    for (size_t i = 0; i < sizeof lits / sizeof lits[0]; i++) {
        size_t k = strlen(lits[i]);
        if (n >= k && memcmp(p, lits[i], k) == 0) return lits[i];
    }
    return NULL;
}

/* Offset of the opening quote of the first string of valid JSON text that holds a \u0000
 * escape, or len. cJSON decodes it to a NUL that ends the C string, so "a\u0000b" would
 * silently read as "a". */
static size_t find_nul_escape(const char *buf, size_t len) {
    size_t start = 0;
    int in_str = 0;
    for (size_t i = 0; i < len; i++) {
        char ch = buf[i];
        if (!in_str) {
            if (ch == '"') in_str = 1, start = i;
            continue;
        }
        if (ch == '"') {
            in_str = 0;
        } else if (ch == '\\' && i + 1 < len) {
            if (buf[i + 1] == 'u' && i + 5 < len && memcmp(buf + i + 2, "0000", 4) == 0)
                return start;
            i++; /* the escaped character (a quote or backslash included) */
        }
    }
    return len;
}

int mdc__json_parse(mdc__pctx_t *c, const char *buf, size_t len, cJSON **out) {
    *out = NULL;
    mdc__set_root(c, "");
    if (len == 0 || !buf) return mdc__fail(c, MDC_PROTO_EBAD_JSON, "empty message");
    if (len > c->lim->max_message_bytes)
        return mdc__fail(c, MDC_PROTO_ETOO_LARGE,
                         "message is %zu bytes, more than the limit of %zu", len,
                         c->lim->max_message_bytes);
    if (!mdc__proto_valid_utf8(buf, len))
        return mdc__fail(c, MDC_PROTO_EBAD_JSON, "message is not valid UTF-8");
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(buf, len, &end, 0);
    if (!root) {
        size_t off = end && end >= buf && end <= buf + len ? (size_t) (end - buf) : 0;
        /* cJSON points at the first byte it could not take; skip whitespace to the token. */
        while (off < len &&
               (buf[off] == ' ' || buf[off] == '\n' || buf[off] == '\r' || buf[off] == '\t'))
            off++;
        const char *lit = nonfinite_literal(buf + off, len - off);
        if (lit) {
            scan_path(c, buf, off);
            return mdc__fail(c, MDC_PROTO_ENOT_FINITE,
                             "expected a finite number, got %s (JSON has no NaN or Infinity)", lit);
        }
        /* The path (and the request id) up to the fault; line and column help with
         * hand-written messages. */
        int depth = scan_path(c, buf, off);
        long line = 1, col = 1;
        for (size_t i = 0; i < off; i++) {
            if (buf[i] == '\n')
                line++, col = 1;
            else
                col++;
        }
        char near[48];
        mdc__proto_clip(near, sizeof near, buf + off, len - off);
        if (!depth) mdc__set_root(c, ""); /* not inside any value: no path */
        /* cJSON reports a message that ends too early at its last byte. */
        if (off + 1 >= len)
            return mdc__fail(c, MDC_PROTO_EBAD_JSON,
                             "invalid JSON at byte %zu (line %ld, column %ld): the message ends "
                             "early (unclosed string, array or object?)",
                             off, line, col);
        return mdc__fail(c, MDC_PROTO_EBAD_JSON,
                         "invalid JSON at byte %zu (line %ld, column %ld) near '%s'", off, line,
                         col, near);
    }
    size_t off = end ? (size_t) (end - buf) : len;
    while (off < len &&
           (buf[off] == ' ' || buf[off] == '\n' || buf[off] == '\r' || buf[off] == '\t'))
        off++;
    if (off < len) {
        char near[48];
        mdc__proto_clip(near, sizeof near, buf + off, len - off);
        cJSON_Delete(root);
        return mdc__fail(c, MDC_PROTO_EBAD_JSON,
                         "trailing bytes after the JSON value at byte %zu: '%s' (one message "
                         "per WebSocket frame)",
                         off, near);
    }
    size_t nul = find_nul_escape(buf, len);
    if (nul < len) {
        cJSON_Delete(root);
        scan_path(c, buf, nul);
        return mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                         "\\u0000 (U+0000) is not allowed in a string (the string at byte %zu)",
                         nul);
    }
    *out = root;
    return 0;
}

/* ------------------------------------------------------------------ fields */

const cJSON *mdc__field(const cJSON *obj, const char *key) {
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    return it && !cJSON_IsNull(it) ? it : NULL;
}

int mdc__check_fields(mdc__pctx_t *c, const cJSON *obj, const char *const *known, int n) {
    uint64_t seen = 0;
    MDC_PROTO_ASSERT(n <= 64);
    for (const cJSON *it = obj->child; it; it = it->next) {
        const char *k = it->string ? it->string : "";
        int idx = -1;
        for (int i = 0; i < n; i++)
            if (strcmp(k, known[i]) == 0) {
                idx = i;
                break;
            }
        char clip[48];
        if (idx < 0) {
            if (!c->strict || strncmp(k, "x_", 2) == 0) continue;
            char list[512];
            size_t m = 0;
            list[0] = '\0';
            for (int i = 0; i < n && m + 40 < sizeof list; i++)
                m += (size_t) snprintf(list + m, sizeof list - m, "%s%s", i ? ", " : "", known[i]);
            mdc__proto_clip(clip, sizeof clip, k, strlen(k));
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                             "unknown field '%s' (known: %s; names starting with x_ are ignored)",
                             clip, list);
        }
        if (seen & ((uint64_t) 1 << idx)) {
            mdc__proto_clip(clip, sizeof clip, k, strlen(k));
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "duplicate field '%s'", clip);
        }
        seen |= (uint64_t) 1 << idx;
    }
    return 0;
}

int mdc__num(mdc__pctx_t *c, const cJSON *it, double *out) {
    if (!cJSON_IsNumber(it))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a number, got %s", mdc__jtype(it));
    double v = it->valuedouble;
    if (!isfinite(v))
        return mdc__fail(c, MDC_PROTO_ENOT_FINITE,
                         "expected a finite number, got one too large for a double (%s)",
                         v > 0   ? "+inf"
                         : v < 0 ? "-inf"
                                 : "NaN");
    *out = v;
    return 0;
}

int mdc__int(mdc__pctx_t *c, const cJSON *it, long long lo, long long hi, long long *out) {
    double v = 0;
    int rc = mdc__num(c, it, &v);
    if (rc < 0) return rc;
    if (v != floor(v))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an integer, got %.17g", v);
    if (v < (double) lo || v > (double) hi)
        return mdc__fail(c, MDC_PROTO_ERANGE, "%.17g is out of range [%lld, %lld]", v, lo, hi);
    *out = (long long) v;
    return 0;
}

int mdc__get_int(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, long long lo,
                 long long hi, long long dflt, long long *out) {
    const cJSON *it = mdc__field(obj, key);
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    if (!it) {
        if (required)
            rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
        else
            *out = dflt;
    } else {
        rc = mdc__int(c, it, lo, hi, out);
    }
    mdc__pop(c, old);
    return rc;
}

int mdc__get_num(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, double lo,
                 double hi, double dflt, double *out) {
    const cJSON *it = mdc__field(obj, key);
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    double v = dflt;
    if (!it) {
        if (required) rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    } else if ((rc = mdc__num(c, it, &v)) == 0 && (v < lo || v > hi)) {
        rc = mdc__fail(c, MDC_PROTO_ERANGE, "%.17g is out of range [%g, %g]", v, lo, hi);
    }
    if (rc == 0) *out = v;
    mdc__pop(c, old);
    return rc;
}

int mdc__get_bool(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, int dflt,
                  int *out) {
    const cJSON *it = mdc__field(obj, key);
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    if (!it) {
        if (required)
            rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
        else
            *out = dflt;
    } else if (!cJSON_IsBool(it)) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected true or false, got %s", mdc__jtype(it));
    } else {
        *out = cJSON_IsTrue(it) ? 1 : 0;
    }
    mdc__pop(c, old);
    return rc;
}

int mdc__get_str(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, int kind,
                 const char *dflt, char *out, size_t cap) {
    const cJSON *it = mdc__field(obj, key);
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    if (!it) {
        if (required)
            rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
        else
            snprintf(out, cap, "%s", dflt ? dflt : "");
    } else if (!cJSON_IsString(it) || !it->valuestring) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a string, got %s", mdc__jtype(it));
    } else {
        const char *s = it->valuestring;
        int ok = kind == 1   ? mdc__proto_valid_id(s)
                 : kind == 2 ? mdc__proto_valid_label(s)
                             : mdc__proto_valid_text(s);
        char clip[48];
        mdc__proto_clip(clip, sizeof clip, s, strlen(s));
        if (!ok || strlen(s) >= cap) {
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "'%s' is not valid: expected %s", clip,
                           kind == 1   ? "1 to 64 characters of A-Z a-z 0-9 _ . : -"
                           : kind == 2 ? "1 to 31 characters of A-Z a-z 0-9 _ . -"
                                       : "at most 64 printable ASCII characters");
        } else {
            memcpy(out, s, strlen(s) + 1);
        }
    }
    mdc__pop(c, old);
    return rc;
}

int mdc__get_enum(mdc__pctx_t *c, const cJSON *obj, const char *key, const char *const *names,
                  int n, int dflt, int *out) {
    char s[MDC_PROTO_NAME_MAX + 1];
    int rc = mdc__get_str(c, obj, key, 0, 0, "", s, sizeof s);
    if (rc < 0) return rc;
    if (!s[0] && !mdc__field(obj, key)) {
        *out = dflt;
        return 0;
    }
    for (int i = 0; i < n; i++)
        if (strcmp(s, names[i]) == 0) {
            *out = i;
            return 0;
        }
    char list[256];
    size_t m = 0;
    list[0] = '\0';
    for (int i = 0; i < n && m + 40 < sizeof list; i++)
        m += (size_t) snprintf(list + m, sizeof list - m, "%s%s", i ? ", " : "", names[i]);
    size_t old = mdc__push_key(c, key);
    rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "unknown value '%s' (one of: %s)", s, list);
    mdc__pop(c, old);
    return rc;
}

int mdc__get_seed(mdc__pctx_t *c, const cJSON *obj, const char *key, int *has, uint64_t *out) {
    const cJSON *it = mdc__field(obj, key);
    *has = 0;
    *out = 0;
    if (!it) return 0;
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    if (cJSON_IsString(it) && it->valuestring) {
        const char *s = it->valuestring;
        uint64_t v = 0;
        size_t n = strlen(s);
        int ok = n >= 1 && n <= 20;
        for (size_t i = 0; ok && i < n; i++) {
            unsigned d = (unsigned) (s[i] - '0');
            if (d > 9 || v > (UINT64_MAX - d) / 10)
                ok = 0;
            else
                v = v * 10 + d;
        }
        if (!ok) {
            char clip[48];
            mdc__proto_clip(clip, sizeof clip, s, n);
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                           "'%s' is not a seed: expected decimal digits of a 64-bit unsigned "
                           "integer",
                           clip);
        } else {
            *out = v;
            *has = 1;
        }
    } else if (cJSON_IsNumber(it)) {
        long long v;
        rc = mdc__int(c, it, 0, (long long) MDC_PROTO_MAX_SAFE_INT, &v);
        if (rc == MDC_PROTO_ERANGE)
            rc = mdc__fail(c, MDC_PROTO_ERANGE,
                           "%.17g is out of range [0, 2^53-1]; send larger seeds as a string",
                           it->valuedouble);
        if (rc == 0) *out = (uint64_t) v, *has = 1;
    } else {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an integer or a decimal string, got %s",
                       mdc__jtype(it));
    }
    mdc__pop(c, old);
    return rc;
}

int mdc__count(const cJSON *arr) {
    int n = 0;
    for (const cJSON *it = arr ? arr->child : NULL; it; it = it->next) n++;
    return n;
}

/* Error at element [i] or [i][j] or [i][j][k] of the block being read. */
static int fail_at(mdc__pctx_t *c, int depth, int i, int j, int k, int code, const char *msg,
                   const cJSON *it, double v, double maxabs) {
    size_t old = mdc__push_idx(c, i);
    if (depth >= 2) mdc__push_idx(c, j);
    if (depth >= 3) mdc__push_idx(c, k);
    int rc;
    if (code == MDC_PROTO_ERANGE)
        rc = mdc__fail(c, code, "%.9g is out of range [-%g, %g]", v, maxabs, maxabs);
    else
        rc = mdc__fail(c, code, "%s, got %s", msg, mdc__jtype(it));
    mdc__pop(c, old);
    return rc;
}

static int fail_count(mdc__pctx_t *c, int depth, int i, int j, int want, int got,
                      const char *what) {
    size_t old = mdc__push_idx(c, i);
    if (depth >= 2) mdc__push_idx(c, j);
    int rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected %d %s, got %d", want, what, got);
    mdc__pop(c, old);
    return rc;
}

static int read_value(mdc__pctx_t *c, const cJSON *v, int depth, int i, int j, int k, double scale,
                      double maxabs, float *out) {
    if (!cJSON_IsNumber(v))
        return fail_at(c, depth, i, j, k, MDC_PROTO_EBAD_TYPE, "expected a number", v, 0, maxabs);
    double x = v->valuedouble;
    if (!isfinite(x)) {
        size_t old = mdc__push_idx(c, i);
        if (depth >= 2) mdc__push_idx(c, j);
        if (depth >= 3) mdc__push_idx(c, k);
        int rc = mdc__fail(c, MDC_PROTO_ENOT_FINITE,
                           "expected a finite number, got one too large for a double (%s)",
                           x > 0 ? "+inf" : "-inf");
        mdc__pop(c, old);
        return rc;
    }
    x *= scale;
    if (!(fabs(x) <= maxabs))
        return fail_at(c, depth, i, j, k, MDC_PROTO_ERANGE, NULL, v, x, maxabs);
    *out = (float) x;
    return 0;
}

int mdc__read_block(mdc__pctx_t *c, const cJSON *arr, int n, int d1, int d2, double scale,
                    double maxabs, float *out) {
    const char *what1 = d2 ? "joints (the Human3.6M layout)" : "values per row";
    int i = 0;
    for (const cJSON *row = arr->child; row && i < n; row = row->next, i++) {
        if (!cJSON_IsArray(row))
            return fail_at(c, 1, i, 0, 0, MDC_PROTO_EBAD_TYPE,
                           d2 ? "expected an array of joints" : "expected an array of numbers", row,
                           0, maxabs);
        int m = mdc__count(row);
        if (m != d1) return fail_count(c, 1, i, 0, d1, m, what1);
        int j = 0;
        for (const cJSON *col = row->child; col; col = col->next, j++) {
            if (!d2) {
                int rc = read_value(c, col, 2, i, j, 0, scale, maxabs, out + (size_t) i * d1 + j);
                if (rc < 0) return rc;
                continue;
            }
            if (!cJSON_IsArray(col))
                return fail_at(c, 2, i, j, 0, MDC_PROTO_EBAD_TYPE, "expected [x, y, z] coordinates",
                               col, 0, maxabs);
            int q = mdc__count(col);
            if (q != d2) return fail_count(c, 2, i, j, d2, q, "coordinates [x, y, z]");
            int k = 0;
            for (const cJSON *v = col->child; v; v = v->next, k++) {
                int rc = read_value(c, v, 3, i, j, k, scale, maxabs,
                                    out + ((size_t) i * d1 + j) * d2 + k);
                if (rc < 0) return rc;
            }
        }
    }
    MDC_PROTO_ASSERT(i == n);
    return 0;
}
