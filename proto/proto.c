/*
 * proto.c - tables (codes, types, joints), limits, errors, the output buffer and the JSON
 * writer shared by every encoder.
 *
 * Design: the writer formats numbers itself instead of building cJSON trees, because frames
 * messages are thousands of floats and a tree per message would double the allocations on the
 * loop thread. Floats are printed with the fewest digits that read back to the same float32
 * (%.6g, then %.7g, %.8g, %.9g), so JSON frames are exact and still short. The buffer keeps
 * `headroom` bytes in front of the message so libwebsockets (LWS_PRE) can write in place.
 * Appends after an allocation failure are no-ops and set `failed`; encoders check it once.
 * Numbers are printed with snprintf, which follows LC_NUMERIC: programs using proto must keep
 * the "C" numeric locale (the default unless they call setlocale).
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------ tables */

const char *const mdc_proto_joint_names[MDC_PROTO_JOINTS] = {
    "pelvis",  "r_hip",   "r_knee",     "r_ankle", "l_hip",   "l_knee",
    "l_ankle", "spine",   "thorax",     "neck",    "head",    "l_shoulder",
    "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
};
const int mdc_proto_joint_parents[MDC_PROTO_JOINTS] = {-1, 0, 1, 2,  0,  4, 5,  0, 7,
                                                       8,  9, 8, 11, 12, 8, 14, 15};

const char *const mdc_proto_segment_names[MDC_PROTO_SEGMENTS] = {
    "pelvis",     "lower_back",  "chest",     "neck",       "head",
    "l_clavicle", "l_upper_arm", "l_forearm", "r_clavicle", "r_upper_arm",
    "r_forearm",  "l_thigh",     "l_shank",   "r_thigh",    "r_shank",
};

int mdc_proto_segment_index(const char *name) {
    if (!name) return -1;
    for (int j = 0; j < MDC_PROTO_SEGMENTS; j++)
        if (strcmp(name, mdc_proto_segment_names[j]) == 0) return j;
    return -1;
}

int mdc_proto_joint_index(const char *name) {
    if (!name) return -1;
    for (int j = 0; j < MDC_PROTO_JOINTS; j++)
        if (strcmp(name, mdc_proto_joint_names[j]) == 0) return j;
    return -1;
}

const char *mdc_proto_code_name(int code) {
    switch (code) {
#define NAME_(name, value, wire, msg)                                                              \
    case value:                                                                                    \
        return wire;
        MDC_PROTO_CODE_MAP(NAME_)
#undef NAME_
    }
    return "internal";
}

const char *mdc_proto_code_text(int code) {
    switch (code) {
#define TEXT_(name, value, wire, msg)                                                              \
    case value:                                                                                    \
        return msg;
        MDC_PROTO_CODE_MAP(TEXT_)
#undef TEXT_
    }
    return "unknown code";
}

int mdc_proto_code_parse(const char *wire) {
    if (!wire) return 1;
#define PARSE_(name, value, w, msg)                                                                \
    if (strcmp(wire, w) == 0) return value;
    MDC_PROTO_CODE_MAP(PARSE_)
#undef PARSE_
    return 1;
}

static const char *const type_names[] = {
    "none",     "hello",  "complete", "compose", "cancel", "status", "accepted",
    "progress", "frames", "imu",      "done",    "error",  "rig",
};

const char *mdc_proto_type_name(int type) {
    if (type < 0 || type >= (int) (sizeof type_names / sizeof type_names[0])) return "none";
    return type_names[type];
}

const char *mdc_proto_sampler_name(int s) {
    return s == MDC_PROTO_SAMPLER_DDPM ? "ddpm" : s == MDC_PROTO_SAMPLER_DDIM ? "ddim" : "?";
}

const char *mdc_proto_pad_name(int p) {
    static const char *const n[] = {"zero", "repeat", "last", "both", "linear"};
    return p >= 0 && p <= 4 ? n[p] : "?";
}

const char *mdc_proto_encoding_name(int e) {
    return e == MDC_PROTO_ENC_BINARY ? "binary" : e == MDC_PROTO_ENC_JSON ? "json" : "?";
}

const char *mdc_proto_output_name(int o) {
    static const char *const n[] = {"positions", "rotations", "both"};
    return o >= 0 && o <= 2 ? n[o] : "?";
}

const char *mdc_proto_state_name(int state) {
    static const char *const n[] = {"queued", "running", "streaming"};
    return state >= 0 && state <= 2 ? n[state] : "?";
}

mdc_proto_limits_t mdc_proto_default_limits(void) {
    mdc_proto_limits_t l;
    memset(&l, 0, sizeof l);
    l.max_message_bytes = 1u << 20;
    l.max_frames = 1000;
    l.max_gap = 1000;
    l.max_samples = 16;
    l.max_steps = 1000;
    l.max_sensors = 16;
    l.max_clips = 64;
    l.min_rate = 1.0;
    l.max_rate = 1000.0;
    l.max_coord = 100.0;
    l.max_deadline_ms = 600000.0;
    l.max_chunk = 1000;
    l.default_steps = 50;
    l.queue_size = 64;
    l.max_in_flight = 16;
    return l;
}

mdc_proto_request_t mdc_proto_request_defaults(const mdc_proto_limits_t *lim) {
    mdc_proto_request_t r;
    memset(&r, 0, sizeof r);
    r.samples = 1;
    r.steps = lim && lim->default_steps > 0 ? lim->default_steps : 50;
    r.sampler = MDC_PROTO_SAMPLER_DDIM;
    r.padding = MDC_PROTO_PAD_BOTH;
    r.encoding = MDC_PROTO_ENC_JSON;
    r.temperature = -1;
    return r;
}

void mdc_proto_early_defaults(int steps, int gap, int *early_steps, int *early_frames) {
    int k = (steps + 2) / 5, e = MDC_PROTO_EARLY_FRAMES;
    if (k < 1) k = 1;
    if (k > steps - 1) k = steps - 1;
    if (e > gap - 1) e = gap - 1;
    if (k < 1 || e < 1) k = e = 0;
    *early_steps = k;
    *early_frames = e;
}

mdc_proto_imu_spec_t mdc_proto_imu_spec_defaults(int joint) {
    mdc_proto_imu_spec_t s;
    memset(&s, 0, sizeof s);
    if (joint < 0 || joint >= MDC_PROTO_JOINTS) joint = 0;
    s.joint = joint;
    snprintf(s.name, sizeof s.name, "%s", mdc_proto_joint_names[joint]);
    snprintf(s.preset, sizeof s.preset, "ideal");
    s.rotation[0] = 1.0f;
    s.segment = -1;
    s.temperature = 25.0;
    return s;
}

void mdc_proto_request_free(mdc_proto_request_t *r) {
    if (!r) return;
    if (r->clips)
        for (int i = 0; i < r->n_clips; i++) {
            free(r->clips[i].frames);
            free(r->clips[i].rotations);
            free(r->clips[i].root);
        }
    free(r->clips);
    free(r->gaps);
    free(r->imu);
    memset(r, 0, sizeof *r);
}

void mdc_proto_msg_free(mdc_proto_msg_t *msg) {
    if (!msg) return;
    mdc_proto_request_free(&msg->req);
    mdc_proto_rig_free(&msg->rig);
    memset(msg, 0, sizeof *msg);
}

void mdc_proto_smsg_free(mdc_proto_smsg_t *m) {
    if (!m) return;
    for (size_t i = 0; i < sizeof m->own_ / sizeof m->own_[0]; i++) free(m->own_[i]);
    memset(m, 0, sizeof *m);
}

/* ------------------------------------------------------------------ errors */

void mdc__proto_assert_fail(const char *expr, const char *file, int line) {
    /* The one output of proto: an invariant is broken and the process is about to abort. */
    fprintf(stderr, "mdc_proto: assertion failed: %s (%s:%d)\n", expr, file, line);
    abort();
}

int mdc__proto_errv(mdc_proto_err_t *err, int code, const char *path, const char *fmt, va_list ap) {
    if (!err) return code;
    err->code = code;
    err->path[0] = '\0';
    size_t n = 0;
    if (path && *path) {
        snprintf(err->path, sizeof err->path, "%s", path);
        n = (size_t) snprintf(err->msg, sizeof err->msg, "%s: ", err->path);
        if (n >= sizeof err->msg) n = sizeof err->msg - 1;
    }
    vsnprintf(err->msg + n, sizeof err->msg - n, fmt, ap);
    return code;
}

int mdc_proto_err_set(mdc_proto_err_t *err, int code, const char *id, const char *fmt, ...) {
    if (!err) return code;
    if (id && mdc__proto_valid_id(id)) {
        snprintf(err->id, sizeof err->id, "%s", id);
        err->has_id = 1;
    } else {
        err->id[0] = '\0';
        err->has_id = 0;
    }
    va_list ap;
    va_start(ap, fmt);
    mdc__proto_errv(err, code, NULL, fmt, ap);
    va_end(ap);
    return code;
}

/* ------------------------------------------------------------------ validators */

int mdc__proto_valid_id(const char *s) {
    size_t n = 0;
    for (; s[n]; n++) {
        unsigned char c = (unsigned char) s[n];
        int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                 c == '_' || c == '.' || c == ':' || c == '-';
        if (!ok || n >= MDC_PROTO_ID_MAX) return 0;
    }
    return n >= 1;
}

int mdc__proto_valid_label(const char *s) {
    size_t n = 0;
    for (; s[n]; n++) {
        unsigned char c = (unsigned char) s[n];
        int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                 c == '_' || c == '.' || c == '-';
        if (!ok || n >= MDC_PROTO_SENSOR_MAX) return 0;
    }
    return n >= 1;
}

int mdc__proto_valid_text(const char *s) {
    size_t n = 0;
    for (; s[n]; n++) {
        unsigned char c = (unsigned char) s[n];
        if (c < 0x20 || c > 0x7e || n >= MDC_PROTO_NAME_MAX) return 0;
    }
    return 1;
}

int mdc__proto_valid_utf8(const char *buf, size_t len) {
    const unsigned char *p = (const unsigned char *) buf, *end = p + len;
    while (p < end) {
        unsigned c = *p;
        if (c < 0x80) {
            p++;
            continue;
        }
        size_t n;
        unsigned cp, min;
        if ((c & 0xe0) == 0xc0)
            n = 2, cp = c & 0x1f, min = 0x80;
        else if ((c & 0xf0) == 0xe0)
            n = 3, cp = c & 0x0f, min = 0x800;
        else if ((c & 0xf8) == 0xf0)
            n = 4, cp = c & 0x07, min = 0x10000;
        else
            return 0;
        if ((size_t) (end - p) < n) return 0;
        for (size_t i = 1; i < n; i++) {
            if ((p[i] & 0xc0) != 0x80) return 0;
            cp = (cp << 6) | (p[i] & 0x3f);
        }
        if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return 0;
        p += n;
    }
    return 1;
}

void mdc__proto_clip(char *out, size_t out_size, const char *s, size_t n) {
    size_t k = 0, lim = n < 40 ? n : 40;
    MDC_PROTO_ASSERT(out_size >= 48);
    for (size_t i = 0; i < lim; i++) {
        unsigned char c = (unsigned char) s[i];
        out[k++] = (c >= 0x20 && c <= 0x7e && c != '"' && c != '\\') ? (char) c : '?';
    }
    if (n > lim) out[k++] = '.', out[k++] = '.', out[k++] = '.';
    out[k] = '\0';
}

/* ------------------------------------------------------------------ buffer */

void mdc_proto_buf_init(mdc_proto_buf_t *b, size_t headroom) {
    memset(b, 0, sizeof *b);
    b->headroom = headroom;
}

void mdc_proto_buf_free(mdc_proto_buf_t *b) {
    if (!b) return;
    if (b->data) free(b->data - b->headroom);
    size_t h = b->headroom;
    memset(b, 0, sizeof *b);
    b->headroom = h;
}

void mdc_proto_buf_reset(mdc_proto_buf_t *b) {
    b->len = 0;
    b->failed = 0;
    if (b->data) b->data[0] = '\0';
}

char *mdc_proto_buf_take(mdc_proto_buf_t *b) {
    char *p = b->data ? b->data - b->headroom : NULL;
    size_t h = b->headroom;
    memset(b, 0, sizeof *b);
    b->headroom = h;
    return p;
}

/* Makes room for `extra` more bytes plus a NUL. Returns 0 or -1 (and sets failed). */
int mdc__buf_reserve(mdc_proto_buf_t *b, size_t extra) {
    if (b->failed) return -1;
    if (extra > ((size_t) -1) / 4 - b->len - b->headroom) {
        b->failed = 1;
        return -1;
    }
    size_t need = b->len + extra + 1;
    if (b->data && need <= b->cap) return 0;
    size_t cap = b->cap ? b->cap : 256;
    while (cap < need) cap *= 2;
    char *base = realloc(b->data ? b->data - b->headroom : NULL, b->headroom + cap);
    if (!base) {
        b->failed = 1;
        return -1;
    }
    b->data = base + b->headroom;
    b->cap = cap;
    return 0;
}

/* ------------------------------------------------------------------ JSON writer */

void mdc__w_raw(mdc_proto_buf_t *b, const char *s, size_t n) {
    if (mdc__buf_reserve(b, n) < 0) return;
    memcpy(b->data + b->len, s, n);
    b->len += n;
    b->data[b->len] = '\0';
}

void mdc__w_lit(mdc_proto_buf_t *b, const char *s) {
    mdc__w_raw(b, s, strlen(s));
}

void mdc__w_str(mdc_proto_buf_t *b, const char *s) {
    static const char hex[] = "0123456789abcdef";
    const unsigned char *p = (const unsigned char *) s;
    size_t n = strlen(s);
    /* Worst case: every byte becomes \u00XX (6 bytes), plus quotes. */
    if (n > ((size_t) -1) / 8 || mdc__buf_reserve(b, 6 * n + 2) < 0) return;
    char *o = b->data + b->len;
    *o++ = '"';
    for (size_t i = 0; i < n;) {
        unsigned char c = p[i];
        if (c == '"' || c == '\\') {
            *o++ = '\\', *o++ = (char) c, i++;
        } else if (c < 0x20) {
            *o++ = '\\';
            if (c == '\n')
                *o++ = 'n';
            else if (c == '\t')
                *o++ = 't';
            else if (c == '\r')
                *o++ = 'r';
            else
                *o++ = 'u', *o++ = '0', *o++ = '0', *o++ = hex[c >> 4], *o++ = hex[c & 15];
            i++;
        } else if (c < 0x80) {
            *o++ = (char) c, i++;
        } else {
            /* Copy a valid UTF-8 sequence whole; replace a stray byte with '?'. */
            size_t k = (c & 0xe0) == 0xc0 ? 2 : (c & 0xf0) == 0xe0 ? 3 : (c & 0xf8) == 0xf0 ? 4 : 0;
            if (k && i + k <= n && mdc__proto_valid_utf8(s + i, k)) {
                memcpy(o, s + i, k);
                o += k, i += k;
            } else {
                *o++ = '?', i++;
            }
        }
    }
    *o++ = '"';
    b->len = (size_t) (o - b->data);
    b->data[b->len] = '\0';
}

void mdc__w_int(mdc_proto_buf_t *b, long long v) {
    char t[32];
    int n = snprintf(t, sizeof t, "%lld", v);
    mdc__w_raw(b, t, (size_t) n);
}

void mdc__w_u64(mdc_proto_buf_t *b, uint64_t v) {
    char t[32];
    int n = snprintf(t, sizeof t, "%llu", (unsigned long long) v);
    mdc__w_raw(b, t, (size_t) n);
}

void mdc__w_double(mdc_proto_buf_t *b, double v) {
    char t[40];
    MDC_PROTO_ASSERT(isfinite(v));
    int n = 0;
    for (int prec = 15; prec <= 17; prec++) {
        n = snprintf(t, sizeof t, "%.*g", prec, v);
        if (strtod(t, NULL) == v) break;
    }
    mdc__w_raw(b, t, (size_t) n);
}

/* Fast path for the common case (coordinates, IMU readings): the fewest decimals d such that
 * q / 10^d, q = round(|v| 10^d), reads back as v. q and 10^d are exact doubles (q < 2^53,
 * d <= 15), so q / 10^d is the correctly rounded double of the decimal we print, which is what
 * strtod returns for it: the check is exact. About 20x faster than snprintf + strtod. Returns
 * the length written to t, or 0 to fall back. */
static int fast_float(char *t, float v) {
    static const double p10[16] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                   1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    double ax = fabs((double) v);
    if (!(ax >= 1e-4 && ax < 1e7)) return 0;
    for (int d = 0; d < 16; d++) {
        double sc = ax * p10[d];
        if (sc >= 9.0e15) return 0;
        long long q = llround(sc);
        if ((float) ((double) q / p10[d]) != (float) ax) continue;
        char dig[24];
        int nd = 0;
        for (unsigned long long u = (unsigned long long) q; u; u /= 10)
            dig[nd++] = (char) ('0' + u % 10);
        while (nd <= d) dig[nd++] = '0'; /* at least one digit before the point */
        int n = 0;
        if (v < 0) t[n++] = '-';
        for (int i = nd - 1; i >= 0; i--) {
            t[n++] = dig[i];
            if (i == d && d > 0) t[n++] = '.';
        }
        return n;
    }
    return 0;
}

void mdc__w_float(mdc_proto_buf_t *b, float v) {
    char t[40];
    MDC_PROTO_ASSERT(isfinite(v));
    int n = fast_float(t, v);
    if (n) {
        mdc__w_raw(b, t, (size_t) n);
        return;
    }
    if (v == 0.0f) {
        mdc__w_lit(b, signbit(v) ? "-0" : "0");
        return;
    }
    for (int prec = 6; prec <= 9; prec++) {
        n = snprintf(t, sizeof t, "%.*g", prec, (double) v);
        if ((float) strtod(t, NULL) == v) break; /* as cJSON reads it */
    }
    mdc__w_raw(b, t, (size_t) n);
}

void mdc__w_key(mdc_proto_buf_t *b, const char *k) {
    if (b->len && b->data[b->len - 1] != '{') mdc__w_raw(b, ",", 1);
    mdc__w_str(b, k);
    mdc__w_raw(b, ":", 1);
}
