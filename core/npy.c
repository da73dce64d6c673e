/*
 * npy.c - reading NumPy .npy images and the zip archives (.npz) that hold them.
 *
 * Design. An .npy file is a 6-byte magic, a version, a little-endian header length (2 bytes
 * in 1.0, 4 in 2.0/3.0) and a Python dict literal {'descr': '<f4', 'fortran_order': False,
 * 'shape': (n, 17, 3), } padded with spaces, then the raw array. The header parser accepts
 * exactly the literal grammar numpy writes (strings in either quote, True/False, tuples of
 * integers with optional trailing comma and Python 2 'L' suffixes) and the three keys numpy
 * requires, no more; everything else is refused with what was found. The data length must
 * match the shape exactly, so a truncated download is an error, not a short clip.
 *
 * .npz is a plain zip (np.savez: stored members; np.savez_compressed: deflate), written by
 * Python's zipfile, which marks members ZIP64 in their local headers (force_zip64) and may
 * put the sizes in a data descriptor after the data. So sizes and CRCs are taken from the
 * central directory (with its ZIP64 extra field when present), and the local header is read
 * only for the lengths of its name and extra field, to find where the data start. Inflation
 * is bounded by the directory's size, which is itself capped by the caller before any
 * memory is allocated; the output is checked for the exact length and CRC-32 (zlib).
 */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "motion_internal.h"
#include "npy.h"

/* ============================================================== little-endian fields ===== */

static uint16_t rd16(const unsigned char *p) {
    return (uint16_t) (p[0] | (p[1] << 8));
}
static uint32_t rd32(const unsigned char *p) {
    return (uint32_t) p[0] | ((uint32_t) p[1] << 8) | ((uint32_t) p[2] << 16) |
           ((uint32_t) p[3] << 24);
}
static uint64_t rd64(const unsigned char *p) {
    return (uint64_t) rd32(p) | ((uint64_t) rd32(p + 4) << 32);
}

/* ===================================================================== .npy header ===== */

typedef struct hparse {
    const char *p, *end;
} hparse_t;

static void hspace(hparse_t *h) {
    while (h->p < h->end && (*h->p == ' ' || *h->p == '\t' || *h->p == '\n' || *h->p == '\r'))
        h->p++;
}

/* A quoted string (no escapes: numpy never writes any in these keys). */
static int hstring(hparse_t *h, char *buf, size_t cap) {
    hspace(h);
    if (h->p >= h->end || (*h->p != '\'' && *h->p != '"')) return -1;
    char q = *h->p++;
    size_t n = 0;
    while (h->p < h->end && *h->p != q) {
        if (*h->p == '\\' || n + 1 >= cap) return -1;
        buf[n++] = *h->p++;
    }
    if (h->p >= h->end) return -1;
    h->p++;
    buf[n] = 0;
    return 0;
}

static int hword(hparse_t *h, const char *w) {
    hspace(h);
    size_t n = strlen(w);
    if ((size_t) (h->end - h->p) < n || strncmp(h->p, w, n)) return 0;
    h->p += n;
    return 1;
}

/* Shown in messages: the header text, clipped and with control characters blanked. */
static void header_sample(const char *s, size_t n, char *out, size_t cap) {
    size_t k = 0;
    for (size_t i = 0; i < n && k + 1 < cap; i++)
        out[k++] = (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : ' ';
    while (k > 0 && out[k - 1] == ' ') k--;
    out[k] = 0;
}

static int parse_descr(const char *d, mdc_npy_t *a, const char *what, mdc_error_t *err) {
    static const union {
        uint16_t u;
        unsigned char c[2];
    } probe = {1};
    int host_big = probe.c[0] == 0;
    const char *p = d;
    char order = '=';
    if (*p == '<' || *p == '>' || *p == '|' || *p == '=') order = *p++;
    char kind = *p ? *p++ : 0;
    if (kind == 'O')
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: dtype '%s' is an object array (pickled Python objects), which "
                             "is not read; save a float array (np.asarray(x, np.float32))",
                             what, d);
    char *e = NULL;
    long size = strtol(p, &e, 10);
    if (!strchr("fiub", kind) || e == p || *e || !(size == 1 || size == 2 || size == 4 || size == 8))
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: dtype '%s' is not supported (expected float32 '<f4' or float64 "
                             "'<f8')",
                             what, d);
    if (kind == 'b' && size != 1)
        return mdc_error_set(err, MDC_EUNSUPPORTED, "%s: dtype '%s' is not supported", what, d);
    a->kind = kind;
    a->itemsize = (int) size;
    a->big_endian = order == '>' || (order == '=' && host_big);
    return MDC_OK;
}

int mdc_npy_parse(const void *buf, size_t len, const char *what, mdc_npy_t *out,
                  mdc_error_t *err) {
    if (!out || (!buf && len)) return mdc_error_set(err, MDC_EINVAL, "npy: no buffer or output");
    if (!what) what = "npy";
    memset(out, 0, sizeof *out);
    const unsigned char *b = buf;
    if (len < 10 || memcmp(b, "\x93NUMPY", 6) != 0)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: not a NumPy .npy file (no \\x93NUMPY magic at the start)",
                             what);
    out->major = b[6], out->minor = b[7];
    if (out->major < 1 || out->major > 3)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: .npy format version %d.%d is not supported (1.0, 2.0, 3.0)",
                             what, out->major, out->minor);
    size_t pre = out->major == 1 ? 10 : 12;
    if (len < pre)
        return mdc_error_set(err, MDC_EPARSE, "%s: truncated .npy header", what);
    size_t hlen = out->major == 1 ? rd16(b + 8) : rd32(b + 8);
    if (hlen > len - pre)
        return mdc_error_set(err, MDC_EPARSE,
                             "%s: truncated .npy header (says %zu bytes, file has %zu after the "
                             "prefix)",
                             what, hlen, len - pre);
    const char *hs = (const char *) b + pre;
    char sample[120];
    header_sample(hs, hlen, sample, sizeof sample);
    hparse_t H = {hs, hs + hlen}, *h = &H;
    int have_descr = 0, have_fortran = 0, have_shape = 0, fortran = 0;
    char descr[sizeof out->descr] = "";
    hspace(h);
    if (h->p >= h->end || *h->p != '{') goto bad_header;
    h->p++;
    while (1) {
        hspace(h);
        if (h->p < h->end && *h->p == '}') {
            h->p++;
            break;
        }
        char key[32];
        if (hstring(h, key, sizeof key) < 0) goto bad_header;
        hspace(h);
        if (h->p >= h->end || *h->p != ':') goto bad_header;
        h->p++;
        hspace(h);
        if (!strcmp(key, "descr") && !have_descr) {
            if (h->p < h->end && *h->p == '[')
                return mdc_error_set(err, MDC_EUNSUPPORTED,
                                     "%s: structured dtype (record array) is not supported; save "
                                     "a plain float array",
                                     what);
            if (hstring(h, descr, sizeof descr) < 0) goto bad_header;
            have_descr = 1;
        } else if (!strcmp(key, "fortran_order") && !have_fortran) {
            if (hword(h, "True"))
                fortran = 1;
            else if (!hword(h, "False"))
                goto bad_header;
            have_fortran = 1;
        } else if (!strcmp(key, "shape") && !have_shape) {
            if (h->p >= h->end || *h->p != '(') goto bad_header;
            h->p++;
            while (1) {
                hspace(h);
                if (h->p < h->end && *h->p == ')') {
                    h->p++;
                    break;
                }
                if (out->ndim >= MDC_NPY_MAX_DIMS)
                    return mdc_error_set(err, MDC_EUNSUPPORTED,
                                         "%s: more than %d dimensions", what, MDC_NPY_MAX_DIMS);
                int64_t v = 0;
                int digits = 0;
                while (h->p < h->end && *h->p >= '0' && *h->p <= '9') {
                    if (v > ((int64_t) 1 << 40))
                        return mdc_error_set(err, MDC_ERANGE, "%s: absurd dimension in shape",
                                             what);
                    v = v * 10 + (*h->p++ - '0'), digits++;
                }
                if (!digits) goto bad_header;
                if (h->p < h->end && *h->p == 'L') h->p++;
                out->shape[out->ndim++] = v;
                hspace(h);
                if (h->p < h->end && *h->p == ',') {
                    h->p++;
                    continue;
                }
                if (h->p < h->end && *h->p == ')') {
                    h->p++;
                    break;
                }
                goto bad_header;
            }
            have_shape = 1;
        } else {
            char shown[32];
            header_sample(key, strlen(key), shown, sizeof shown);
            return mdc_error_set(err, MDC_EFORMAT,
                                 "%s: .npy header has an unexpected or repeated key '%s': %s",
                                 what, shown, sample);
        }
        hspace(h);
        if (h->p < h->end && *h->p == ',') {
            h->p++;
            continue;
        }
        if (h->p < h->end && *h->p == '}') {
            h->p++;
            break;
        }
        goto bad_header;
    }
    hspace(h);
    if (h->p != h->end) goto bad_header; /* padding is whitespace only */
    if (!have_descr || !have_fortran || !have_shape)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: .npy header lacks '%s': %s", what,
                             !have_descr ? "descr" : !have_fortran ? "fortran_order" : "shape",
                             sample);
    header_sample(descr, strlen(descr), out->descr, sizeof out->descr); /* shown in messages */
    int rc = parse_descr(out->descr, out, what, err);
    if (rc < 0) return rc;
    if (fortran)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: fortran_order is True (column-major); save a C-order array "
                             "(np.ascontiguousarray(x))",
                             what);
    size_t count = 1;
    for (int i = 0; i < out->ndim; i++) {
        if (out->shape[i] && count > (SIZE_MAX / 16) / (size_t) out->shape[i])
            return mdc_error_set(err, MDC_ERANGE, "%s: shape too large", what);
        count *= (size_t) out->shape[i];
    }
    out->count = count;
    size_t need = count * (size_t) out->itemsize, have = len - pre - hlen;
    if (have < need)
        return mdc_error_set(err, MDC_EPARSE,
                             "%s: truncated: the header's shape needs %zu bytes of data, the file "
                             "has %zu",
                             what, need, have);
    if (have > need)
        return mdc_error_set(err, MDC_EPARSE,
                             "%s: %zu bytes after the array data (corrupt or not one array)",
                             what, have - need);
    out->data = b + pre + hlen;
    return MDC_OK;
bad_header:
    return mdc_error_set(err, MDC_EFORMAT, "%s: malformed .npy header: %s", what, sample);
}

int mdc_npy_readable(const mdc_npy_t *a) {
    return a->kind == 'i' || a->kind == 'u' || a->kind == 'b' ||
           (a->kind == 'f' && a->itemsize != 1);
}

/* IEEE half -> double (subnormals, inf and NaN included). */
static double half_to_double(uint16_t h) {
    int e = (h >> 10) & 31, m = h & 1023;
    double v = e == 0 ? ldexp(m, -24) : e == 31 ? (m ? NAN : INFINITY) : ldexp(m + 1024, e - 25);
    return (h & 0x8000) ? -v : v;
}

double mdc_npy_get(const mdc_npy_t *a, size_t i) {
    const unsigned char *p = a->data + i * (size_t) a->itemsize;
    unsigned char t[8];
    int n = a->itemsize;
    for (int k = 0; k < n; k++) t[k] = a->big_endian ? p[n - 1 - k] : p[k]; /* to LE order */
    uint64_t u = 0;
    for (int k = n - 1; k >= 0; k--) u = (u << 8) | t[k];
    if (a->kind == 'f') {
        if (n == 2) return half_to_double((uint16_t) u);
        if (n == 4) {
            uint32_t w = (uint32_t) u;
            float f;
            memcpy(&f, &w, 4);
            return f;
        }
        double d;
        memcpy(&d, &u, 8);
        return d;
    }
    if (a->kind == 'i') {
        int shift = 64 - 8 * n;
        return (double) ((int64_t) (u << shift) >> shift);
    }
    return (double) u;
}

int mdc_npy_write_f32(const char *path, const float *data, const int64_t *shape, int ndim,
                      mdc_error_t *err) {
    if (!path || (!data && ndim) || ndim < 0 || ndim > MDC_NPY_MAX_DIMS)
        return mdc_error_set(err, MDC_EINVAL, "npy write: bad arguments");
    char hdr[512];
    int n = snprintf(hdr, sizeof hdr, "{'descr': '<f4', 'fortran_order': False, 'shape': (");
    size_t count = 1;
    for (int i = 0; i < ndim; i++) {
        if (shape[i] < 0) return mdc_error_set(err, MDC_EINVAL, "npy write: negative dimension");
        n += snprintf(hdr + n, sizeof hdr - (size_t) n, "%lld%s", (long long) shape[i],
                      ndim == 1 ? "," : i + 1 < ndim ? ", " : "");
        count *= (size_t) shape[i];
    }
    n += snprintf(hdr + n, sizeof hdr - (size_t) n, "), }");
    size_t total = 10 + (size_t) n + 1;
    size_t pad = (64 - total % 64) % 64, hlen = (size_t) n + pad + 1;
    size_t bytes = 10 + hlen + count * 4;
    unsigned char *out = malloc(bytes);
    if (!out) return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", path);
    memcpy(out, "\x93NUMPY\x01\x00", 8);
    out[8] = (unsigned char) (hlen & 0xff), out[9] = (unsigned char) (hlen >> 8);
    memcpy(out + 10, hdr, (size_t) n);
    memset(out + 10 + n, ' ', pad);
    out[10 + hlen - 1] = '\n';
    unsigned char *d = out + 10 + hlen;
    for (size_t i = 0; i < count; i++) {
        uint32_t w;
        memcpy(&w, &data[i], 4);
        for (int k = 0; k < 4; k++) d[4 * i + k] = (unsigned char) (w >> (8 * k));
    }
    int rc = mdc__write_file_atomic(path, (const char *) out, bytes, err);
    free(out);
    return rc;
}

/* ============================================================================= zip ===== */

#define ZIP_MAX_ENTRIES 65535

int mdc_zip_list(const void *buf, size_t len, const char *what, mdc_zip_entry_t **entries,
                 int *n, mdc_error_t *err) {
    if (!entries || !n || (!buf && len))
        return mdc_error_set(err, MDC_EINVAL, "zip: no buffer or output");
    if (!what) what = "zip";
    *entries = NULL, *n = 0;
    const unsigned char *b = buf;
    if (len < 22 || rd32(b) != 0x04034b50u)
        return mdc_error_set(err, MDC_EFORMAT, "%s: not a zip archive (.npz files are zips)",
                             what);
    /* End of central directory: the last signature within the final 22 + 65535 bytes. */
    size_t eocd = SIZE_MAX, lo = len > 22 + 65535 ? len - 22 - 65535 : 0;
    for (size_t i = len - 22 + 1; i-- > lo;)
        if (rd32(b + i) == 0x06054b50u) {
            eocd = i;
            break;
        }
    if (eocd == SIZE_MAX)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: zip end-of-directory record not found (truncated file?)", what);
    uint64_t count = rd16(b + eocd + 10), cd_size = rd32(b + eocd + 12),
             cd_off = rd32(b + eocd + 16);
    if (count == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_off == 0xFFFFFFFFu) {
        /* ZIP64: locator just before the record, pointing at the ZIP64 end record. */
        if (eocd < 20 || rd32(b + eocd - 20) != 0x07064b50u)
            return mdc_error_set(err, MDC_EFORMAT, "%s: ZIP64 locator missing", what);
        uint64_t z = rd64(b + eocd - 20 + 8);
        if (z > len - 56 || rd32(b + z) != 0x06064b50u)
            return mdc_error_set(err, MDC_EFORMAT, "%s: ZIP64 end record missing", what);
        count = rd64(b + z + 32), cd_size = rd64(b + z + 40), cd_off = rd64(b + z + 48);
    }
    if (cd_off > len || cd_size > len - cd_off)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: zip central directory lies outside the file (truncated?)", what);
    if (count > ZIP_MAX_ENTRIES || count * 46 > cd_size)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: zip directory claims %llu members in %llu bytes", what,
                             (unsigned long long) count, (unsigned long long) cd_size);
    if (count == 0) return mdc_error_set(err, MDC_EFORMAT, "%s: the archive is empty", what);
    mdc_zip_entry_t *es = calloc((size_t) count, sizeof *es);
    if (!es) return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", what);
    const unsigned char *p = b + cd_off, *end = b + cd_off + cd_size;
    int rc = MDC_OK;
    for (uint64_t k = 0; k < count; k++) {
        if (end - p < 46 || rd32(p) != 0x02014b50u) {
            rc = mdc_error_set(err, MDC_EFORMAT, "%s: zip directory entry %llu is corrupt", what,
                               (unsigned long long) k);
            break;
        }
        mdc_zip_entry_t *e = &es[k];
        e->flags = rd16(p + 8), e->method = rd16(p + 10);
        e->crc32 = rd32(p + 16);
        e->comp_size = rd32(p + 20), e->size = rd32(p + 24);
        size_t nl = rd16(p + 28), xl = rd16(p + 30), cl = rd16(p + 32);
        e->local_offset = rd32(p + 42);
        if ((size_t) (end - p) < 46 + nl + xl + cl) {
            rc = mdc_error_set(err, MDC_EFORMAT, "%s: zip directory entry %llu is truncated",
                               what, (unsigned long long) k);
            break;
        }
        if (nl >= sizeof e->name) {
            rc = mdc_error_set(err, MDC_EFORMAT, "%s: zip member name longer than %zu bytes",
                               what, sizeof e->name - 1);
            break;
        }
        memcpy(e->name, p + 46, nl);
        e->name[nl] = 0;
        /* ZIP64 extra field: 64-bit values for each 32-bit field that is all ones. */
        const unsigned char *x = p + 46 + nl, *xe = x + xl;
        while (xe - x >= 4) {
            uint16_t id = rd16(x), sz = rd16(x + 2);
            if ((size_t) (xe - x - 4) < sz) break;
            if (id == 0x0001) {
                const unsigned char *q = x + 4, *qe = x + 4 + sz;
                if (e->size == 0xFFFFFFFFu && qe - q >= 8) e->size = rd64(q), q += 8;
                if (e->comp_size == 0xFFFFFFFFu && qe - q >= 8) e->comp_size = rd64(q), q += 8;
                if (e->local_offset == 0xFFFFFFFFu && qe - q >= 8) e->local_offset = rd64(q);
            }
            x += 4 + sz;
        }
        p += 46 + nl + xl + cl;
    }
    if (rc < 0) {
        free(es);
        return rc;
    }
    *entries = es, *n = (int) count;
    return MDC_OK;
}

int mdc_zip_extract(const void *buf, size_t len, const char *what, const mdc_zip_entry_t *e,
                    size_t max_size, unsigned char **out, size_t *out_len, mdc_error_t *err) {
    if (!e || !out || !out_len || (!buf && len))
        return mdc_error_set(err, MDC_EINVAL, "zip: no buffer or output");
    if (!what) what = "zip";
    *out = NULL, *out_len = 0;
    const unsigned char *b = buf;
    mdc_zip_entry_t shown = *e; /* the name as messages print it */
    header_sample(e->name, strlen(e->name), shown.name, sizeof shown.name);
    e = &shown;
    if (e->flags & 1)
        return mdc_error_set(err, MDC_EUNSUPPORTED, "%s: member '%s' is encrypted", what,
                             e->name);
    if (e->method != 0 && e->method != 8)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: member '%s' uses zip compression method %d (only stored and "
                             "deflate are read)",
                             what, e->name, e->method);
    if (e->size > max_size)
        return mdc_error_set(err, MDC_ERANGE,
                             "%s: member '%s' inflates to %llu bytes, over the %zu-byte limit",
                             what, e->name, (unsigned long long) e->size, max_size);
    if (e->local_offset > len || len - e->local_offset < 30 ||
        rd32(b + e->local_offset) != 0x04034b50u)
        return mdc_error_set(err, MDC_EFORMAT, "%s: member '%s': local header not found", what,
                             e->name);
    const unsigned char *lh = b + e->local_offset;
    uint64_t start = e->local_offset + 30 + rd16(lh + 26) + rd16(lh + 28);
    if (start > len || e->comp_size > len - start)
        return mdc_error_set(err, MDC_EPARSE,
                             "%s: member '%s' is truncated (%llu compressed bytes, %llu in the "
                             "file)",
                             what, e->name, (unsigned long long) e->comp_size,
                             (unsigned long long) (start > len ? 0 : len - start));
    if (e->method == 0 && e->comp_size != e->size)
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: stored member '%s' has compressed size %llu != size %llu", what,
                             e->name, (unsigned long long) e->comp_size,
                             (unsigned long long) e->size);
    unsigned char *o = malloc(e->size ? (size_t) e->size : 1);
    if (!o) return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory for '%s'", what, e->name);
    const unsigned char *src = b + start;
    if (e->method == 0) {
        memcpy(o, src, (size_t) e->size);
    } else {
        z_stream z;
        memset(&z, 0, sizeof z);
        if (inflateInit2(&z, -15) != Z_OK) {
            free(o);
            return mdc_error_set(err, MDC_ENOMEM, "%s: zlib init failed", what);
        }
        uint64_t in_left = e->comp_size, out_done = 0;
        int zr = Z_OK, overlong = 0;
        unsigned char extra;
        while (1) {
            if (z.avail_in == 0 && in_left > 0) {
                uInt c = in_left > (1u << 30) ? (1u << 30) : (uInt) in_left;
                z.next_in = (Bytef *) (src + (e->comp_size - in_left));
                z.avail_in = c;
                in_left -= c;
            }
            /* Output goes into the buffer, then into one spare byte: anything landing there
             * means the stream is longer than the directory says. */
            if (out_done < e->size) {
                uint64_t room = e->size - out_done;
                z.next_out = o + out_done;
                z.avail_out = room > (1u << 30) ? (1u << 30) : (uInt) room;
            } else {
                z.next_out = &extra;
                z.avail_out = 1;
            }
            uInt before = z.avail_out;
            zr = inflate(&z, Z_NO_FLUSH);
            uInt made = before - z.avail_out;
            if (out_done >= e->size && made) {
                overlong = 1;
                break;
            }
            out_done += made;
            if (zr == Z_STREAM_END) break;
            if (zr != Z_OK) break;
            if (z.avail_in == 0 && in_left == 0 && made == 0) {
                zr = Z_BUF_ERROR;
                break;
            }
        }
        inflateEnd(&z);
        if (zr != Z_STREAM_END || out_done != e->size) {
            free(o);
            if (overlong)
                return mdc_error_set(err, MDC_EFORMAT,
                                     "%s: member '%s' inflates past its stated %llu bytes", what,
                                     e->name, (unsigned long long) e->size);
            return mdc_error_set(err, MDC_EFORMAT,
                                 "%s: member '%s': corrupt or truncated deflate data (%llu of "
                                 "%llu bytes inflated)",
                                 what, e->name, (unsigned long long) out_done,
                                 (unsigned long long) e->size);
        }
    }
    uLong crc = crc32(0L, Z_NULL, 0);
    for (uint64_t off = 0; off < e->size;) {
        uInt c = e->size - off > (1u << 30) ? (1u << 30) : (uInt) (e->size - off);
        crc = crc32(crc, o + off, c);
        off += c;
    }
    if ((uint32_t) crc != e->crc32) {
        free(o);
        return mdc_error_set(err, MDC_EFORMAT,
                             "%s: member '%s': CRC-32 mismatch (0x%08x, directory says 0x%08x): "
                             "corrupt archive",
                             what, e->name, (unsigned) crc, (unsigned) e->crc32);
    }
    *out = o, *out_len = (size_t) e->size;
    return MDC_OK;
}
