/*
 * binary.c - frames and IMU chunks as binary WebSocket messages (little-endian float32).
 *
 * Design: a fixed 32-byte header (layout in proto.h and PROTOCOL.md) followed by the values
 * row-major. Every field is written and read byte by byte through le16/le32 helpers, so the
 * format is the same on any host and nothing depends on struct padding or alignment (the
 * payload at offset 32 need not be aligned in the receiver's buffer). The decoder trusts no
 * field: the length must be exactly header + count * dims * 4, computed in 64 bits so a huge
 * count cannot wrap; the header size field lets a later version append header fields that
 * this decoder skips. Binary messages carry the server-assigned u32 handle instead of the
 * client's string id (see "accepted").
 */
#include "proto_internal.h"

#include <math.h>
#include <string.h>

static void put16(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t) v, p[1] = (uint8_t) (v >> 8);
}
static void put32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t) v, p[1] = (uint8_t) (v >> 8), p[2] = (uint8_t) (v >> 16),
    p[3] = (uint8_t) (v >> 24);
}
static uint32_t get16(const uint8_t *p) {
    return (uint32_t) p[0] | (uint32_t) p[1] << 8;
}
static uint32_t get32(const uint8_t *p) {
    return (uint32_t) p[0] | (uint32_t) p[1] << 8 | (uint32_t) p[2] << 16 | (uint32_t) p[3] << 24;
}
static void putf(uint8_t *p, float f) {
    uint32_t u;
    memcpy(&u, &f, 4);
    put32(p, u);
}
static float getf(const uint8_t *p) {
    uint32_t u = get32(p);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* The header and count x d1 x d2 values of data; kind 3 (rig frames) instead writes each row
 * as root (3) then d1 x 4 quaternion values from rot, and contacts (count bytes) follow the
 * values when not NULL (then sensor must be MDC_PROTO_BIN_CONTACT). */
static int encode_bin_rows(mdc_proto_buf_t *b, int kind, uint32_t handle, int sample, int sensor,
                           int first, int count, int d1, int d2, double rate, const float *data,
                           const float *root, const unsigned char *contacts) {
    mdc_proto_buf_reset(b);
    if (sample < 0 || sample > 0xffff || sensor < 0 || sensor > 0xffff || first < 0 || count < 0 ||
        !isfinite(rate) || (count > 0 && !data) || fabs(rate) > 3.0e38 ||
        (kind == MDC_PROTO_BIN_RIG && count > 0 && !root))
        return MDC_PROTO_ERANGE;
    size_t n = (size_t) count * (size_t) d1 * (size_t) d2;
    size_t nr = kind == MDC_PROTO_BIN_RIG ? (size_t) count * 3 : 0;
    size_t nc = contacts ? (size_t) count : 0;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(data[i])) return MDC_PROTO_ENOT_FINITE;
    for (size_t i = 0; i < nr; i++)
        if (!isfinite(root[i])) return MDC_PROTO_ENOT_FINITE;
    for (size_t i = 0; i < nc; i++)
        if (contacts[i] > 3) return MDC_PROTO_ERANGE;
    mdc_proto_buf_reset(b);
    if (mdc__buf_reserve(b, MDC_PROTO_BIN_HEADER + 4 * (n + nr) + nc) < 0) {
        mdc_proto_buf_reset(b);
        return MDC_PROTO_EINTERNAL;
    }
    uint8_t *p = (uint8_t *) b->data;
    memcpy(p, MDC_PROTO_BIN_MAGIC, 4);
    p[4] = MDC_PROTO_BIN_VERSION;
    p[5] = (uint8_t) kind;
    put16(p + 6, MDC_PROTO_BIN_HEADER);
    put32(p + 8, handle);
    put16(p + 12, (uint32_t) sample);
    put16(p + 14, (uint32_t) sensor);
    put32(p + 16, (uint32_t) first);
    put32(p + 20, (uint32_t) count);
    put16(p + 24, (uint32_t) d1);
    put16(p + 26, (uint32_t) d2);
    putf(p + 28, (float) rate);
    uint8_t *v = p + MDC_PROTO_BIN_HEADER;
    if (kind == MDC_PROTO_BIN_RIG) {
        size_t row = (size_t) d1 * (size_t) d2;
        for (int f = 0; f < count; f++) {
            for (int k = 0; k < 3; k++, v += 4) putf(v, root[3 * f + k]);
            for (size_t i = 0; i < row; i++, v += 4) putf(v, data[(size_t) f * row + i]);
        }
    } else {
        for (size_t i = 0; i < n; i++, v += 4) putf(v, data[i]);
    }
    if (nc) memcpy(v, contacts, nc);
    b->len = MDC_PROTO_BIN_HEADER + 4 * (n + nr) + nc;
    b->data[b->len] = '\0';
    return 0;
}

static int encode_bin(mdc_proto_buf_t *b, int kind, uint32_t handle, int sample, int sensor,
                      int first, int count, int d1, int d2, double rate, const float *data) {
    return encode_bin_rows(b, kind, handle, sample, sensor, first, count, d1, d2, rate, data, NULL,
                           NULL);
}

int mdc_proto_encode_frames_bin(mdc_proto_buf_t *b, const mdc_proto_frames_t *m) {
    if (!m->contacts)
        return encode_bin(b, MDC_PROTO_BIN_FRAMES, m->handle, m->sample, MDC_PROTO_BIN_NOFLAGS,
                          m->first, m->count, MDC_PROTO_JOINTS, 3, m->rate, m->data);
    return encode_bin_rows(b, MDC_PROTO_BIN_FRAMES, m->handle, m->sample, MDC_PROTO_BIN_CONTACT,
                           m->first, m->count, MDC_PROTO_JOINTS, 3, m->rate, m->data, NULL,
                           m->contacts);
}

int mdc_proto_encode_rigframes_bin(mdc_proto_buf_t *b, const mdc_proto_frames_t *m) {
    mdc_proto_buf_reset(b);
    if (m->n_rig_joints < 1 || m->n_rig_joints > MDC_PROTO_RIG_MAX_JOINTS) return MDC_PROTO_ERANGE;
    return encode_bin_rows(b, MDC_PROTO_BIN_RIG, m->handle, m->sample,
                           m->contacts ? MDC_PROTO_BIN_CONTACT : MDC_PROTO_BIN_NOFLAGS, m->first,
                           m->count, m->n_rig_joints, 4, m->rate, m->rotations, m->root,
                           m->contacts);
}

int mdc_proto_encode_imu_bin(mdc_proto_buf_t *b, const mdc_proto_imu_chunk_t *m) {
    mdc_proto_buf_reset(b);
    if (m->channels != 6 && m->channels != 9) return MDC_PROTO_ERANGE;
    if (m->sensor == 0xffff) return MDC_PROTO_ERANGE; /* reserved for frames */
    return encode_bin(b, MDC_PROTO_BIN_IMU, m->handle, m->sample, m->sensor, m->first, m->count,
                      m->channels, 1, m->rate, m->data);
}

static int bad(mdc_proto_err_t *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int bad(mdc_proto_err_t *err, int code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    mdc__proto_errv(err, code, "binary", fmt, ap);
    va_end(ap);
    return code;
}

int mdc_proto_decode_bin(const void *buf, size_t len, const mdc_proto_limits_t *lim,
                         mdc_proto_smsg_t *out, mdc_proto_err_t *err) {
    mdc_proto_err_t scratch;
    if (!err) err = &scratch;
    memset(err, 0, sizeof *err);
    memset(out, 0, sizeof *out);
    (void) lim; /* the length bounds everything: the payload must be in the buffer */
    const uint8_t *p = buf;
    if (!p || len < 8)
        return bad(err, MDC_PROTO_EBAD_BINARY, "%zu bytes, shorter than the 32-byte header", len);
    if (memcmp(p, MDC_PROTO_BIN_MAGIC, 4) != 0)
        return bad(err, MDC_PROTO_EBAD_BINARY, "bad magic %02x %02x %02x %02x (expected \"MDCB\")",
                   p[0], p[1], p[2], p[3]);
    if (p[4] != MDC_PROTO_BIN_VERSION)
        return bad(err, MDC_PROTO_EVERSION, "binary version %u not supported (expected %d)", p[4],
                   MDC_PROTO_BIN_VERSION);
    uint32_t hdr = get16(p + 6);
    if (hdr < MDC_PROTO_BIN_HEADER || hdr % 4 != 0)
        return bad(err, MDC_PROTO_EBAD_BINARY, "header size %u (expected >= 32, a multiple of 4)",
                   hdr);
    if (len < hdr)
        return bad(err, MDC_PROTO_EBAD_BINARY, "%zu bytes, shorter than the %u-byte header", len,
                   hdr);
    int kind = p[5];
    uint32_t handle = get32(p + 8), sample = get16(p + 12), sensor = get16(p + 14);
    uint32_t first = get32(p + 16), count = get32(p + 20), d1 = get16(p + 24), d2 = get16(p + 26);
    float rate = getf(p + 28);
    if (kind == MDC_PROTO_BIN_FRAMES) {
        if (d1 != MDC_PROTO_JOINTS || d2 != 3)
            return bad(err, MDC_PROTO_EBAD_BINARY, "frames with dims %u x %u (expected 17 x 3)", d1,
                       d2);
        if (sensor != MDC_PROTO_BIN_NOFLAGS && sensor != MDC_PROTO_BIN_CONTACT)
            return bad(err, MDC_PROTO_EBAD_BINARY,
                       "frames with sensor %u (expected 0xffff, or 0xfffe with contacts)", sensor);
    } else if (kind == MDC_PROTO_BIN_RIG) {
        if (d1 < 1 || d1 > MDC_PROTO_RIG_MAX_JOINTS || d2 != 4)
            return bad(err, MDC_PROTO_EBAD_BINARY,
                       "rig frames with dims %u x %u (expected 1..256 joints x 4)", d1, d2);
        if (sensor != MDC_PROTO_BIN_NOFLAGS && sensor != MDC_PROTO_BIN_CONTACT)
            return bad(err, MDC_PROTO_EBAD_BINARY,
                       "rig frames with flags 0x%04x (expected 0xffff or 0xfffe)", sensor);
    } else if (kind == MDC_PROTO_BIN_IMU) {
        if ((d1 != 6 && d1 != 9) || d2 != 1)
            return bad(err, MDC_PROTO_EBAD_BINARY, "imu with dims %u x %u (expected 6 or 9 x 1)",
                       d1, d2);
        if (sensor == 0xffff)
            return bad(err, MDC_PROTO_EBAD_BINARY, "imu with the frames sensor tag 0xffff");
    } else {
        return bad(err, MDC_PROTO_EBAD_BINARY, "unknown kind %d (1 frames, 2 imu, 3 rig frames)",
                   kind);
    }
    if (!isfinite(rate) || rate < 0)
        return bad(err, MDC_PROTO_ENOT_FINITE, "rate is not a finite, non-negative number");
    if (first > INT32_MAX || count > INT32_MAX)
        return bad(err, MDC_PROTO_ERANGE, "first %u / count %u beyond 2^31", first, count);
    int rig = kind == MDC_PROTO_BIN_RIG;
    uint64_t n = (uint64_t) count * d1 * d2, nr = rig ? (uint64_t) count * 3 : 0;
    uint64_t nc = kind != MDC_PROTO_BIN_IMU && sensor == MDC_PROTO_BIN_CONTACT ? count : 0;
    uint64_t want = (uint64_t) hdr + 4 * (n + nr) + nc;
    if (want != (uint64_t) len)
        return bad(err, MDC_PROTO_EBAD_BINARY,
                   "%zu bytes, but the header says %u + %u x (%s%u x %u) x 4%s = %llu", len, hdr,
                   count, rig ? "3 + " : "", d1, d2, nc ? " + contacts" : "",
                   (unsigned long long) want);
    const uint8_t *cb = p + hdr + 4 * (n + nr);
    for (uint64_t i = 0; i < nc; i++)
        if (cb[i] > 3)
            return bad(err, MDC_PROTO_EBAD_BINARY, "contact byte %llu is 0x%02x (bits 0-1 only)",
                       (unsigned long long) i, cb[i]);
    float *data = NULL, *root = NULL;
    unsigned char *ct = NULL;
    if (n) {
        data = malloc((size_t) n * sizeof *data);
        root = nr ? malloc((size_t) nr * sizeof *root) : NULL;
        ct = nc ? malloc((size_t) nc) : NULL;
        if (!data || (nr && !root) || (nc && !ct)) {
            free(data), free(root), free(ct);
            return bad(err, MDC_PROTO_EINTERNAL, "out of memory for %u rows", count);
        }
        uint64_t row = (uint64_t) d1 * d2 + (rig ? 3 : 0);
        for (uint64_t i = 0; i < n + nr; i++) {
            float x = getf(p + hdr + 4 * i);
            if (!isfinite(x)) {
                free(data), free(root), free(ct);
                return bad(err, MDC_PROTO_ENOT_FINITE, "value %llu (row %llu) is not finite",
                           (unsigned long long) i, (unsigned long long) (i / row));
            }
            uint64_t r = i / row, k = i % row;
            if (!rig)
                data[i] = x;
            else if (k < 3)
                root[r * 3 + k] = x;
            else
                data[r * (row - 3) + k - 3] = x;
        }
        if (nc) memcpy(ct, cb, (size_t) nc);
    }
    out->own_[0] = data;
    out->own_[1] = root;
    out->own_[2] = ct;
    if (rig) {
        out->type = MDC_PROTO_T_FRAMES;
        mdc_proto_frames_t *f = &out->frames;
        f->handle = handle, f->sample = (int) sample, f->first = (int) first;
        f->count = (int) count, f->rate = rate, f->n_rig_joints = (int) d1;
        f->rotations = data, f->root = root, f->contacts = ct;
    } else if (kind == MDC_PROTO_BIN_FRAMES) {
        out->type = MDC_PROTO_T_FRAMES;
        mdc_proto_frames_t *f = &out->frames;
        f->handle = handle, f->sample = (int) sample, f->first = (int) first;
        f->count = (int) count, f->rate = rate, f->data = data, f->contacts = ct;
    } else {
        out->type = MDC_PROTO_T_IMU;
        mdc_proto_imu_chunk_t *m = &out->imu;
        m->handle = handle, m->sample = (int) sample, m->sensor = (int) sensor;
        m->first = (int) first, m->count = (int) count, m->channels = (int) d1;
        m->rate = rate, m->data = data;
    }
    return 0;
}
