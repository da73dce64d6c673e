/*
 * safetensors.c - strict safetensors reader and atomic writer (format in safetensors.h).
 *
 * Design. core/ may not depend on a JSON library, and a general JSON DOM is more than the
 * format needs, so the header is read by a recursive-descent parser that knows the schema:
 * a top-level object whose members are either "__metadata__" (an object of strings) or a
 * tensor entry (exactly dtype, shape, data_offsets). Parsing the schema directly lets every
 * error say what was expected where ("header byte 57: tensor 'out.weight': expected an
 * unsigned integer in shape, got '-'"). After parsing, the data buffer must be tiled exactly
 * by the tensors; that single check catches truncation, overlap, holes and stray bytes.
 *
 * The whole file is read into memory: model files are tens of MB and the loader copies
 * every tensor anyway. It is read (not mapped: a file truncated while mapped would raise
 * SIGBUS) into a bigbuf, an anonymous mapping that the free returns to the system, so a
 * daemon that reloads its model does not keep the old file's pages (bigbuf.h).
 */
#include "safetensors.h"

#include "bigbuf.h"

#include <errno.h>
#include <stdarg.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const struct {
    const char *name;
    size_t size;
} dtypes[MDC_ST_N_DTYPES] = {
    [MDC_ST_BOOL] = {"BOOL", 1}, [MDC_ST_U8] = {"U8", 1},         [MDC_ST_I8] = {"I8", 1},
    [MDC_ST_I16] = {"I16", 2},   [MDC_ST_U16] = {"U16", 2},       [MDC_ST_F16] = {"F16", 2},
    [MDC_ST_BF16] = {"BF16", 2}, [MDC_ST_I32] = {"I32", 4},       [MDC_ST_U32] = {"U32", 4},
    [MDC_ST_F32] = {"F32", 4},   [MDC_ST_F64] = {"F64", 8},       [MDC_ST_I64] = {"I64", 8},
    [MDC_ST_U64] = {"U64", 8},   [MDC_ST_F8_E4M3] = {"F8_E4M3", 1}, [MDC_ST_F8_E5M2] = {"F8_E5M2", 1},
};

const char *mdc_st_dtype_name(int dtype) {
    return dtype >= 0 && dtype < MDC_ST_N_DTYPES ? dtypes[dtype].name : NULL;
}

size_t mdc_st_dtype_size(int dtype) {
    return dtype >= 0 && dtype < MDC_ST_N_DTYPES ? dtypes[dtype].size : 0;
}

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
#define HOST_BIG_ENDIAN 1
#else
#define HOST_BIG_ENDIAN 0
#endif

/* Copies n elements of size sz, reversing each element's bytes on big-endian hosts. */
static void copy_le(void *dst, const void *src, size_t n, size_t sz) {
    if (!HOST_BIG_ENDIAN || sz == 1) {
        memcpy(dst, src, n * sz);
        return;
    }
    const uint8_t *s = src;
    uint8_t *d = dst;
    for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < sz; k++) d[i * sz + k] = s[i * sz + sz - 1 - k];
}

/* ================================================================== header parser */

typedef struct parser {
    const char *s;
    size_t n, pos;
    mdc_error_t *err;
    mdc_safetensors_t *st;
    int cap_tensors, cap_meta;
} parser_t;

static int fail(parser_t *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(parser_t *p, const char *fmt, ...) {
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return mdc_error_set(p->err, MDC_EFORMAT, "safetensors header byte %zu: %s", p->pos, msg);
}

/* A printable excerpt of what is at the cursor, for messages. */
static const char *got(parser_t *p) {
    static _Thread_local char buf[16];
    if (p->pos >= p->n) return "end of header";
    size_t k = 0;
    buf[k++] = '\'';
    for (size_t i = p->pos; i < p->n && k < 10; i++) {
        unsigned char c = (unsigned char) p->s[i];
        buf[k++] = c >= 0x20 && c < 0x7f ? (char) c : '?';
    }
    buf[k++] = '\'';
    buf[k] = 0;
    return buf;
}

static void skip_ws(parser_t *p) {
    while (p->pos < p->n &&
           (p->s[p->pos] == ' ' || p->s[p->pos] == '\t' || p->s[p->pos] == '\n' ||
            p->s[p->pos] == '\r'))
        p->pos++;
}

static int expect(parser_t *p, char c, const char *what) {
    skip_ws(p);
    if (p->pos >= p->n || p->s[p->pos] != c)
        return fail(p, "expected '%c' %s, got %s", c, what, got(p));
    p->pos++;
    return 0;
}

/* Next non-space char is c (consumed) -> 1, else 0. */
static int accept(parser_t *p, char c) {
    skip_ws(p);
    if (p->pos < p->n && p->s[p->pos] == c) {
        p->pos++;
        return 1;
    }
    return 0;
}

static int hex4(parser_t *p, unsigned *out) {
    unsigned v = 0;
    for (int i = 0; i < 4; i++) {
        if (p->pos >= p->n) return fail(p, "truncated \\u escape");
        char c = p->s[p->pos++];
        v <<= 4;
        if (c >= '0' && c <= '9') v |= (unsigned) (c - '0');
        else if (c >= 'a' && c <= 'f') v |= (unsigned) (c - 'a' + 10);
        else if (c >= 'A' && c <= 'F') v |= (unsigned) (c - 'A' + 10);
        else return fail(p, "bad hex digit '%c' in \\u escape", c);
    }
    *out = v;
    return 0;
}

static size_t put_utf8(char *d, unsigned cp) {
    if (cp < 0x80) {
        d[0] = (char) cp;
        return 1;
    }
    if (cp < 0x800) {
        d[0] = (char) (0xC0 | (cp >> 6));
        d[1] = (char) (0x80 | (cp & 0x3F));
        return 2;
    }
    if (cp < 0x10000) {
        d[0] = (char) (0xE0 | (cp >> 12));
        d[1] = (char) (0x80 | ((cp >> 6) & 0x3F));
        d[2] = (char) (0x80 | (cp & 0x3F));
        return 3;
    }
    d[0] = (char) (0xF0 | (cp >> 18));
    d[1] = (char) (0x80 | ((cp >> 12) & 0x3F));
    d[2] = (char) (0x80 | ((cp >> 6) & 0x3F));
    d[3] = (char) (0x80 | (cp & 0x3F));
    return 4;
}

/* Length of the valid UTF-8 sequence at s[0..n), 0 if invalid (overlong, surrogate, > U+10FFFF). */
static size_t utf8_len(const unsigned char *s, size_t n) {
    unsigned c = s[0];
    size_t len;
    unsigned cp;
    if (c < 0x80) return 1;
    if (c >= 0xC2 && c <= 0xDF) len = 2, cp = c & 0x1F;
    else if (c >= 0xE0 && c <= 0xEF) len = 3, cp = c & 0x0F;
    else if (c >= 0xF0 && c <= 0xF4) len = 4, cp = c & 0x07;
    else return 0;
    if (n < len) return 0;
    for (size_t i = 1; i < len; i++) {
        if ((s[i] & 0xC0) != 0x80) return 0;
        cp = (cp << 6) | (s[i] & 0x3F);
    }
    if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
        return 0;
    return len;
}

/* A JSON string into a fresh NUL-terminated buffer (escapes decoded, UTF-8 checked). */
static int parse_string(parser_t *p, char **out, const char *what) {
    *out = NULL;
    skip_ws(p);
    if (p->pos >= p->n || p->s[p->pos] != '"')
        return fail(p, "expected a string (%s), got %s", what, got(p));
    p->pos++;
    size_t start = p->pos;
    /* decoded text is never longer than the source */
    size_t end = start;
    while (end < p->n && p->s[end] != '"') end += p->s[end] == '\\' ? 2 : 1;
    if (end >= p->n) return fail(p, "unterminated string (%s)", what);
    char *d = malloc(end - start + 1);
    if (!d) return mdc_error_set(p->err, MDC_ENOMEM, "out of memory");
    size_t k = 0;
    while (p->s[p->pos] != '"') {
        unsigned char c = (unsigned char) p->s[p->pos];
        if (c < 0x20) {
            free(d);
            return fail(p, "control character 0x%02x inside a string (%s)", c, what);
        }
        if (c != '\\') {
            size_t l = utf8_len((const unsigned char *) p->s + p->pos, p->n - p->pos);
            if (!l) {
                free(d);
                return fail(p, "invalid UTF-8 in a string (%s)", what);
            }
            memcpy(d + k, p->s + p->pos, l);
            k += l;
            p->pos += l;
            continue;
        }
        p->pos++;
        char e = p->s[p->pos++];
        switch (e) {
        case '"': d[k++] = '"'; break;
        case '\\': d[k++] = '\\'; break;
        case '/': d[k++] = '/'; break;
        case 'b': d[k++] = '\b'; break;
        case 'f': d[k++] = '\f'; break;
        case 'n': d[k++] = '\n'; break;
        case 'r': d[k++] = '\r'; break;
        case 't': d[k++] = '\t'; break;
        case 'u': {
            unsigned cp, lo;
            if (hex4(p, &cp) < 0) {
                free(d);
                return MDC_EFORMAT;
            }
            if (cp >= 0xD800 && cp <= 0xDBFF) {
                if (p->pos + 2 > p->n || p->s[p->pos] != '\\' || p->s[p->pos + 1] != 'u') {
                    free(d);
                    return fail(p, "unpaired surrogate in \\u escape (%s)", what);
                }
                p->pos += 2;
                if (hex4(p, &lo) < 0) {
                    free(d);
                    return MDC_EFORMAT;
                }
                if (lo < 0xDC00 || lo > 0xDFFF) {
                    free(d);
                    return fail(p, "bad low surrogate in \\u escape (%s)", what);
                }
                cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
            } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
                free(d);
                return fail(p, "unpaired surrogate in \\u escape (%s)", what);
            }
            if (cp == 0) {
                free(d);
                return fail(p, "\\u0000 is not allowed in a string (%s)", what);
            }
            /* a \u escape takes >= 6 source bytes and decodes to <= 4 */
            k += put_utf8(d + k, cp);
            break;
        }
        default:
            free(d);
            p->pos--;
            return fail(p, "unknown escape '\\%c' (%s)", e, what);
        }
    }
    p->pos++; /* closing quote */
    d[k] = 0;
    *out = d;
    return 0;
}

/* An unsigned integer: digits only, no sign, fraction, exponent or leading zero. */
static int parse_uint(parser_t *p, uint64_t *out, const char *what) {
    skip_ws(p);
    if (p->pos >= p->n || p->s[p->pos] < '0' || p->s[p->pos] > '9')
        return fail(p, "expected an unsigned integer (%s), got %s", what, got(p));
    if (p->s[p->pos] == '0' && p->pos + 1 < p->n && p->s[p->pos + 1] >= '0' &&
        p->s[p->pos + 1] <= '9')
        return fail(p, "leading zero in an integer (%s)", what);
    uint64_t v = 0;
    while (p->pos < p->n && p->s[p->pos] >= '0' && p->s[p->pos] <= '9') {
        unsigned dgt = (unsigned) (p->s[p->pos] - '0');
        if (v > (UINT64_MAX - dgt) / 10) return fail(p, "integer too large (%s)", what);
        v = v * 10 + dgt;
        p->pos++;
    }
    if (p->pos < p->n && (p->s[p->pos] == '.' || p->s[p->pos] == 'e' || p->s[p->pos] == 'E'))
        return fail(p, "expected an integer (%s), got a fraction or exponent", what);
    *out = v;
    return 0;
}

static int parse_metadata(parser_t *p) {
    mdc_safetensors_t *st = p->st;
    if (st->meta_keys) return fail(p, "duplicate \"__metadata__\"");
    p->cap_meta = 8;
    st->meta_keys = calloc((size_t) p->cap_meta, sizeof(char *));
    st->meta_values = calloc((size_t) p->cap_meta, sizeof(char *));
    if (!st->meta_keys || !st->meta_values) return mdc_error_set(p->err, MDC_ENOMEM, "out of memory");
    int rc;
    if ((rc = expect(p, '{', "to open __metadata__")) < 0) return rc;
    if (accept(p, '}')) return 0;
    for (;;) {
        char *k = NULL, *v = NULL;
        if ((rc = parse_string(p, &k, "metadata key")) < 0) return rc;
        for (int i = 0; i < st->n_meta; i++)
            if (!strcmp(st->meta_keys[i], k)) {
                rc = fail(p, "duplicate metadata key \"%s\"", k);
                free(k);
                return rc;
            }
        if ((rc = expect(p, ':', "after a metadata key")) < 0 ||
            (rc = parse_string(p, &v, "metadata value (metadata values must be strings)")) < 0) {
            free(k);
            return rc;
        }
        if (st->n_meta == p->cap_meta) {
            int cap = p->cap_meta * 2;
            char **nk = realloc(st->meta_keys, (size_t) cap * sizeof(char *));
            if (nk) st->meta_keys = nk;
            char **nv = realloc(st->meta_values, (size_t) cap * sizeof(char *));
            if (nv) st->meta_values = nv;
            if (!nk || !nv) {
                free(k), free(v);
                return mdc_error_set(p->err, MDC_ENOMEM, "out of memory");
            }
            p->cap_meta = cap;
        }
        st->meta_keys[st->n_meta] = k;
        st->meta_values[st->n_meta++] = v;
        if (accept(p, '}')) return 0;
        if ((rc = expect(p, ',', "or '}' in __metadata__")) < 0) return rc;
    }
}

static int parse_tensor(parser_t *p, mdc_st_tensor_t *t) {
    int rc, have_dtype = 0, have_shape = 0, have_off = 0;
    if ((rc = expect(p, '{', "to open a tensor entry")) < 0) return rc;
    for (;;) {
        char *k = NULL;
        if ((rc = parse_string(p, &k, "tensor field")) < 0) return rc;
        if ((rc = expect(p, ':', "after a tensor field")) < 0) {
            free(k);
            return rc;
        }
        if (!strcmp(k, "dtype")) {
            free(k);
            if (have_dtype++) return fail(p, "tensor '%s': duplicate \"dtype\"", t->name);
            char *v = NULL;
            if ((rc = parse_string(p, &v, "dtype")) < 0) return rc;
            t->dtype = -1;
            for (int d = 0; d < MDC_ST_N_DTYPES; d++)
                if (!strcmp(dtypes[d].name, v)) t->dtype = d;
            if (t->dtype < 0) {
                rc = fail(p, "tensor '%s': unknown dtype \"%s\"", t->name, v);
                free(v);
                return rc;
            }
            free(v);
        } else if (!strcmp(k, "shape")) {
            free(k);
            if (have_shape++) return fail(p, "tensor '%s': duplicate \"shape\"", t->name);
            if ((rc = expect(p, '[', "to open shape")) < 0) return rc;
            t->ndim = 0;
            if (!accept(p, ']')) {
                for (;;) {
                    if (t->ndim == MDC_ST_MAX_DIMS)
                        return fail(p, "tensor '%s': more than %d dimensions", t->name,
                                    MDC_ST_MAX_DIMS);
                    if ((rc = parse_uint(p, &t->shape[t->ndim], "shape")) < 0) return rc;
                    t->ndim++;
                    if (accept(p, ']')) break;
                    if ((rc = expect(p, ',', "or ']' in shape")) < 0) return rc;
                }
            }
        } else if (!strcmp(k, "data_offsets")) {
            free(k);
            if (have_off++) return fail(p, "tensor '%s': duplicate \"data_offsets\"", t->name);
            if ((rc = expect(p, '[', "to open data_offsets")) < 0 ||
                (rc = parse_uint(p, &t->begin, "data_offsets begin")) < 0 ||
                (rc = expect(p, ',', "between the two data_offsets")) < 0 ||
                (rc = parse_uint(p, &t->end, "data_offsets end")) < 0 ||
                (rc = expect(p, ']', "after the two data_offsets")) < 0)
                return rc;
        } else {
            rc = fail(p, "tensor '%s': unknown field \"%s\" (expected dtype, shape, data_offsets)",
                      t->name, k);
            free(k);
            return rc;
        }
        if (accept(p, '}')) break;
        if ((rc = expect(p, ',', "or '}' in a tensor entry")) < 0) return rc;
    }
    if (!have_dtype || !have_shape || !have_off)
        return fail(p, "tensor '%s': missing \"%s\"", t->name,
                    !have_dtype ? "dtype" : !have_shape ? "shape" : "data_offsets");
    return 0;
}

static int parse_header(parser_t *p) {
    mdc_safetensors_t *st = p->st;
    int rc;
    if ((rc = expect(p, '{', "at the start of the header")) < 0) return rc;
    if (!accept(p, '}')) {
        for (;;) {
            char *key = NULL;
            if ((rc = parse_string(p, &key, "tensor name")) < 0) return rc;
            if ((rc = expect(p, ':', "after a tensor name")) < 0) {
                free(key);
                return rc;
            }
            if (!strcmp(key, "__metadata__")) {
                free(key);
                if ((rc = parse_metadata(p)) < 0) return rc;
            } else {
                for (int i = 0; i < st->n_tensors; i++)
                    if (!strcmp(st->tensors[i].name, key)) {
                        rc = fail(p, "duplicate tensor name '%s'", key);
                        free(key);
                        return rc;
                    }
                if (st->n_tensors == p->cap_tensors) {
                    int cap = p->cap_tensors ? 2 * p->cap_tensors : 64;
                    mdc_st_tensor_t *nt = realloc(st->tensors, (size_t) cap * sizeof *nt);
                    if (!nt) {
                        free(key);
                        return mdc_error_set(p->err, MDC_ENOMEM, "out of memory");
                    }
                    st->tensors = nt;
                    p->cap_tensors = cap;
                }
                mdc_st_tensor_t *t = &st->tensors[st->n_tensors++];
                memset(t, 0, sizeof *t);
                t->name = key;
                if ((rc = parse_tensor(p, t)) < 0) return rc;
            }
            if (accept(p, '}')) break;
            if ((rc = expect(p, ',', "or '}' between header entries")) < 0) return rc;
        }
    }
    skip_ws(p);
    if (p->pos != p->n) return fail(p, "unexpected %s after the header object", got(p));
    return 0;
}

/* ================================================================== validation */

typedef struct span {
    uint64_t begin, end;
    int i;
} span_t;

static int cmp_span(const void *a, const void *b) {
    const span_t *x = a, *y = b;
    if (x->begin != y->begin) return x->begin < y->begin ? -1 : 1;
    if (x->end != y->end) return x->end < y->end ? -1 : 1;
    return 0;
}

static int validate(mdc_safetensors_t *st, mdc_error_t *err) {
    const uint64_t data_size = st->size - st->data_start;
    for (int i = 0; i < st->n_tensors; i++) {
        mdc_st_tensor_t *t = &st->tensors[i];
        uint64_t n = 1;
        for (int d = 0; d < t->ndim; d++) {
            if (t->shape[d] && n > UINT64_MAX / t->shape[d])
                return mdc_error_set(err, MDC_EFORMAT, "tensor '%s': shape overflows", t->name);
            n *= t->shape[d];
        }
        t->numel = n;
        uint64_t sz = mdc_st_dtype_size(t->dtype);
        if (n > UINT64_MAX / sz)
            return mdc_error_set(err, MDC_EFORMAT, "tensor '%s': byte size overflows", t->name);
        if (t->end < t->begin)
            return mdc_error_set(err, MDC_EFORMAT,
                                 "tensor '%s': data_offsets [%llu, %llu] end before they begin",
                                 t->name, (unsigned long long) t->begin,
                                 (unsigned long long) t->end);
        if (t->end - t->begin != n * sz)
            return mdc_error_set(err, MDC_EFORMAT,
                                 "tensor '%s': data_offsets [%llu, %llu] span %llu bytes but "
                                 "%llu elements of %s need %llu",
                                 t->name, (unsigned long long) t->begin,
                                 (unsigned long long) t->end,
                                 (unsigned long long) (t->end - t->begin), (unsigned long long) n,
                                 mdc_st_dtype_name(t->dtype), (unsigned long long) (n * sz));
        if (t->end > data_size)
            return mdc_error_set(err, MDC_EFORMAT,
                                 "tensor '%s': data_offsets [%llu, %llu] run past the end of the "
                                 "data (%llu bytes after the header): file truncated?",
                                 t->name, (unsigned long long) t->begin,
                                 (unsigned long long) t->end, (unsigned long long) data_size);
    }
    /* the tensors must tile [0, data_size) exactly */
    span_t *sp = malloc(sizeof *sp * (size_t) (st->n_tensors ? st->n_tensors : 1));
    if (!sp) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int i = 0; i < st->n_tensors; i++)
        sp[i] = (span_t){st->tensors[i].begin, st->tensors[i].end, i};
    qsort(sp, (size_t) st->n_tensors, sizeof *sp, cmp_span);
    uint64_t at = 0;
    int rc = 0;
    for (int k = 0; k < st->n_tensors && !rc; k++) {
        const mdc_st_tensor_t *t = &st->tensors[sp[k].i];
        if (t->begin < at)
            rc = mdc_error_set(err, MDC_EFORMAT,
                               "tensor '%s': data_offsets [%llu, %llu] overlap tensor '%s' "
                               "(which ends at %llu)",
                               t->name, (unsigned long long) t->begin,
                               (unsigned long long) t->end, st->tensors[sp[k - 1].i].name,
                               (unsigned long long) at);
        else if (t->begin > at)
            rc = mdc_error_set(err, MDC_EFORMAT,
                               "data bytes [%llu, %llu) before tensor '%s' belong to no tensor",
                               (unsigned long long) at, (unsigned long long) t->begin, t->name);
        at = t->end;
    }
    free(sp);
    if (!rc && at != data_size)
        rc = mdc_error_set(err, MDC_EFORMAT,
                           "%llu trailing data bytes after the last tensor belong to no tensor",
                           (unsigned long long) (data_size - at));
    return rc;
}

/* ================================================================== public reader */

void mdc_safetensors_free(mdc_safetensors_t *st) {
    if (!st) return;
    for (int i = 0; i < st->n_tensors; i++) free(st->tensors[i].name);
    free(st->tensors);
    for (int i = 0; i < st->n_meta; i++) free(st->meta_keys[i]), free(st->meta_values[i]);
    free(st->meta_keys);
    free(st->meta_values);
    if (st->bytes_big) mdc_bigbuf_free(st->bytes, st->size);
    else free(st->bytes);
    free(st);
}

/* Takes ownership of bytes (from malloc, or from mdc_bigbuf_alloc(size) when big). */
static int parse_owned(uint8_t *bytes, size_t size, int big, mdc_safetensors_t **out,
                       mdc_error_t *err) {
    *out = NULL;
    mdc_safetensors_t *st = calloc(1, sizeof *st);
    if (!st) {
        if (big) mdc_bigbuf_free(bytes, size);
        else free(bytes);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    st->bytes = bytes;
    st->size = size;
    st->bytes_big = big;
    if (size < 8) {
        mdc_safetensors_free(st);
        return mdc_error_set(err, MDC_EFORMAT,
                             "file is %zu bytes, shorter than the 8-byte header length", size);
    }
    uint64_t n = 0;
    for (int i = 7; i >= 0; i--) n = (n << 8) | bytes[i];
    if (n > size - 8) {
        mdc_safetensors_free(st);
        return mdc_error_set(err, MDC_EFORMAT,
                             "header length %llu is larger than the %zu bytes that follow it: "
                             "truncated or not a safetensors file",
                             (unsigned long long) n, size - 8);
    }
    if (n > MDC_ST_MAX_HEADER) {
        mdc_safetensors_free(st);
        return mdc_error_set(err, MDC_EFORMAT, "header length %llu exceeds the %u-byte limit",
                             (unsigned long long) n, MDC_ST_MAX_HEADER);
    }
    if (n < 2) {
        mdc_safetensors_free(st);
        return mdc_error_set(err, MDC_EFORMAT, "header length %llu is too short for a JSON object",
                             (unsigned long long) n);
    }
    st->data_start = 8 + (size_t) n;
    parser_t p = {.s = (const char *) bytes + 8, .n = (size_t) n, .err = err, .st = st};
    int rc = parse_header(&p);
    if (rc == 0) rc = validate(st, err);
    if (rc < 0) {
        mdc_safetensors_free(st);
        return rc;
    }
    *out = st;
    return 0;
}

int mdc_safetensors_parse(const void *bytes, size_t size, mdc_safetensors_t **out,
                          mdc_error_t *err) {
    uint8_t *copy = malloc(size ? size : 1);
    if (!copy) return mdc_error_set(err, MDC_ENOMEM, "out of memory for %zu bytes", size);
    if (size) memcpy(copy, bytes, size);
    return parse_owned(copy, size, 0, out, err);
}

int mdc_safetensors_open(const char *path, mdc_safetensors_t **out, mdc_error_t *err) {
    *out = NULL;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) return mdc_error_set(err, MDC_EIO, "%s: %s", path, strerror(errno));
    struct stat sb;
    if (fstat(fd, &sb) < 0 || !S_ISREG(sb.st_mode)) {
        int e = errno;
        close(fd);
        return mdc_error_set(err, MDC_EIO, "%s: %s", path,
                             S_ISREG(sb.st_mode) ? strerror(e) : "not a regular file");
    }
    size_t size = (size_t) sb.st_size;
    /* A bigbuf, so that a daemon reloading its model gets these pages back at the free. */
    uint8_t *buf = mdc_bigbuf_alloc(size);
    if (!buf) {
        close(fd);
        return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory for %zu bytes", path, size);
    }
    size_t got_n = 0;
    while (got_n < size) {
        ssize_t r = read(fd, buf + got_n, size - got_n);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) {
            int e = errno;
            close(fd);
            mdc_bigbuf_free(buf, size);
            return mdc_error_set(err, MDC_EIO, "%s: read failed: %s", path,
                                 r < 0 ? strerror(e) : "file shrank while reading");
        }
        got_n += (size_t) r;
    }
    close(fd);
    int rc = parse_owned(buf, size, 1, out, err);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    return rc;
}

const mdc_st_tensor_t *mdc_safetensors_find(const mdc_safetensors_t *st, const char *name) {
    for (int i = 0; i < st->n_tensors; i++)
        if (!strcmp(st->tensors[i].name, name)) return &st->tensors[i];
    return NULL;
}

const char *mdc_safetensors_meta(const mdc_safetensors_t *st, const char *key) {
    for (int i = 0; i < st->n_meta; i++)
        if (!strcmp(st->meta_keys[i], key)) return st->meta_values[i];
    return NULL;
}

const void *mdc_safetensors_data(const mdc_safetensors_t *st, const mdc_st_tensor_t *t) {
    return st->bytes + st->data_start + t->begin;
}

int mdc_safetensors_read_f32(const mdc_safetensors_t *st, const mdc_st_tensor_t *t, float *dst) {
    if (t->dtype != MDC_ST_F32) return MDC_EFORMAT;
    copy_le(dst, mdc_safetensors_data(st, t), (size_t) t->numel, 4);
    return 0;
}

/* ================================================================== writer */

typedef struct sbuf {
    char *s;
    size_t n, cap;
    int oom;
} sbuf_t;

static void sb_put(sbuf_t *b, const char *s, size_t n) {
    if (b->oom) return;
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 1024;
        while (cap < b->n + n + 1) cap *= 2;
        char *ns = realloc(b->s, cap);
        if (!ns) {
            b->oom = 1;
            return;
        }
        b->s = ns;
        b->cap = cap;
    }
    memcpy(b->s + b->n, s, n);
    b->n += n;
    b->s[b->n] = 0;
}

static void sb_str(sbuf_t *b, const char *s) {
    sb_put(b, s, strlen(s));
}

static void sb_json(sbuf_t *b, const char *s) {
    sb_put(b, "\"", 1);
    for (; *s; s++) {
        unsigned char c = (unsigned char) *s;
        char esc[8];
        if (c == '"' || c == '\\') {
            esc[0] = '\\';
            esc[1] = (char) c;
            sb_put(b, esc, 2);
        } else if (c < 0x20) {
            snprintf(esc, sizeof esc, "\\u%04x", c);
            sb_put(b, esc, 6);
        } else {
            sb_put(b, (const char *) &c, 1);
        }
    }
    sb_put(b, "\"", 1);
}

static int write_all(int fd, const void *p, size_t n) {
    const uint8_t *s = p;
    while (n) {
        ssize_t w = write(fd, s, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return -1;
        s += w;
        n -= (size_t) w;
    }
    return 0;
}

int mdc_safetensors_write(const char *path, const mdc_st_entry_t *tensors, int n_tensors,
                          const char *const *meta, int n_meta, mdc_error_t *err) {
    /* The write goes to a temporary file renamed over path; over a device or fifo that would
     * replace it with a regular file (as root, /dev/null), so those are refused. */
    struct stat pst;
    if (stat(path, &pst) == 0 && !S_ISREG(pst.st_mode))
        return mdc_error_set(err, MDC_EINVAL, "%s: not a regular file (weights are written "
                                              "atomically through a rename)",
                             path);
    for (int i = 0; i < n_tensors; i++) {
        if (!tensors[i].name || !mdc_st_dtype_name(tensors[i].dtype) || tensors[i].ndim < 0 ||
            tensors[i].ndim > MDC_ST_MAX_DIMS || !strcmp(tensors[i].name, "__metadata__"))
            return mdc_error_set(err, MDC_EINVAL, "tensor %d: bad name, dtype or ndim", i);
        for (int j = 0; j < i; j++)
            if (!strcmp(tensors[i].name, tensors[j].name))
                return mdc_error_set(err, MDC_EINVAL, "duplicate tensor name '%s'",
                                     tensors[i].name);
    }
    for (int i = 0; i < n_meta; i++)
        for (int j = 0; j < i; j++)
            if (!strcmp(meta[2 * i], meta[2 * j]))
                return mdc_error_set(err, MDC_EINVAL, "duplicate metadata key '%s'", meta[2 * i]);

    sbuf_t h = {0};
    char num[64];
    sb_str(&h, "{");
    if (n_meta) {
        sb_str(&h, "\"__metadata__\":{");
        for (int i = 0; i < n_meta; i++) {
            if (i) sb_str(&h, ",");
            sb_json(&h, meta[2 * i]);
            sb_str(&h, ":");
            sb_json(&h, meta[2 * i + 1]);
        }
        sb_str(&h, "}");
    }
    uint64_t off = 0;
    size_t *nbytes = malloc(sizeof(size_t) * (size_t) (n_tensors ? n_tensors : 1));
    if (!nbytes) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int i = 0; i < n_tensors; i++) {
        const mdc_st_entry_t *t = &tensors[i];
        uint64_t n = 1;
        for (int d = 0; d < t->ndim; d++) n *= t->shape[d];
        nbytes[i] = (size_t) (n * mdc_st_dtype_size(t->dtype));
        if (n_meta || i) sb_str(&h, ",");
        sb_json(&h, t->name);
        sb_str(&h, ":{\"dtype\":\"");
        sb_str(&h, mdc_st_dtype_name(t->dtype));
        sb_str(&h, "\",\"shape\":[");
        for (int d = 0; d < t->ndim; d++) {
            snprintf(num, sizeof num, "%s%llu", d ? "," : "", (unsigned long long) t->shape[d]);
            sb_str(&h, num);
        }
        snprintf(num, sizeof num, "],\"data_offsets\":[%llu,%llu]}", (unsigned long long) off,
                 (unsigned long long) (off + nbytes[i]));
        sb_str(&h, num);
        off += nbytes[i];
    }
    sb_str(&h, "}");
    while ((8 + h.n) % 8) sb_str(&h, " "); /* data starts 8-byte aligned */
    if (h.oom) {
        free(h.s);
        free(nbytes);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for the header");
    }

    size_t plen = strlen(path);
    char *tmp = malloc(plen + 16);
    if (!tmp) {
        free(h.s);
        free(nbytes);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    snprintf(tmp, plen + 16, "%s.tmp.XXXXXX", path);
    int fd = mkstemp(tmp);
    int rc = 0;
    const char *step = "create temp file";
    if (fd < 0) {
        rc = mdc_error_set(err, MDC_EIO, "%s: cannot %s %s: %s", path, step, tmp, strerror(errno));
        free(tmp);
        free(h.s);
        free(nbytes);
        return rc;
    }
    uint8_t len8[8];
    for (int i = 0; i < 8; i++) len8[i] = (uint8_t) ((uint64_t) h.n >> (8 * i));
    step = "write";
    int bad = write_all(fd, len8, 8) < 0 || write_all(fd, h.s, h.n) < 0;
    uint8_t *conv = NULL;
    for (int i = 0; i < n_tensors && !bad; i++) {
        size_t sz = mdc_st_dtype_size(tensors[i].dtype);
        if (HOST_BIG_ENDIAN && sz > 1) {
            free(conv);
            conv = malloc(nbytes[i] ? nbytes[i] : 1);
            if (!conv) {
                bad = 1;
                break;
            }
            copy_le(conv, tensors[i].data, nbytes[i] / sz, sz);
            bad = write_all(fd, conv, nbytes[i]) < 0;
        } else {
            bad = write_all(fd, tensors[i].data, nbytes[i]) < 0;
        }
    }
    free(conv);
    if (!bad) {
        step = "fsync";
        bad = fsync(fd) < 0;
    }
    if (!bad) {
        step = "set permissions on";
        bad = fchmod(fd, 0644) < 0;
    }
    int e = errno;
    if (close(fd) < 0 && !bad) {
        e = errno;
        step = "close";
        bad = 1;
    }
    if (!bad) {
        step = "rename";
        bad = rename(tmp, path) < 0;
        e = errno;
    }
    if (bad) {
        unlink(tmp);
        rc = mdc_error_set(err, MDC_EIO, "%s: cannot %s %s: %s", path, step, tmp, strerror(e));
    } else {
        /* make the rename itself durable */
        char *dir = strdup(path);
        if (dir) {
            char *slash = strrchr(dir, '/');
            const char *d = ".";
            if (slash) {
                *slash = 0;
                d = slash == dir ? "/" : dir;
            }
            int dfd = open(d, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
            if (dfd >= 0) {
                fsync(dfd);
                close(dfd);
            }
            free(dir);
        }
    }
    free(tmp);
    free(h.s);
    free(nbytes);
    return rc;
}
