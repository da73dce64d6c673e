/*
 * proto_internal.h - helpers shared by the proto sources; not part of the public API.
 *
 * The JSON writer (mdc__w_*) appends to an mdc_proto_buf_t and only ever produces valid JSON:
 * strings are escaped and forced to valid UTF-8, numbers are finite (callers check first).
 */
#ifndef MDC_PROTO_INTERNAL_H
#define MDC_PROTO_INTERNAL_H

#include <stdarg.h>
#include <stdlib.h>

#include "proto.h"

/* Broken invariant inside proto: abort with file:line (never for bad input). */
#define MDC_PROTO_ASSERT(cond)                                                                     \
    do {                                                                                           \
        if (!(cond)) mdc__proto_assert_fail(#cond, __FILE__, __LINE__);                            \
    } while (0)
void mdc__proto_assert_fail(const char *expr, const char *file, int line) __attribute__((noreturn));

/* err setters that also record the JSON path. */
int mdc__proto_errv(mdc_proto_err_t *err, int code, const char *path, const char *fmt, va_list ap);

/* 1 when s is a valid request id / sensor-style name / printable ASCII string. */
int mdc__proto_valid_id(const char *s);
int mdc__proto_valid_label(const char *s);
int mdc__proto_valid_text(const char *s);
/* 1 when buf[0..len) is valid UTF-8 (RFC 3629: no overlongs, no surrogates). */
int mdc__proto_valid_utf8(const char *buf, size_t len);
/* Copies at most 40 bytes of s into out (size >= 48) with non-printable bytes as '?' and
 * a "..." when clipped: user text that goes into error messages. */
void mdc__proto_clip(char *out, size_t out_size, const char *s, size_t n);

/* ---- buffer / JSON writer */
int mdc__buf_reserve(mdc_proto_buf_t *b, size_t extra);
void mdc__w_raw(mdc_proto_buf_t *b, const char *s, size_t n);
void mdc__w_lit(mdc_proto_buf_t *b, const char *s);
void mdc__w_str(mdc_proto_buf_t *b, const char *s); /* quoted, escaped */
void mdc__w_int(mdc_proto_buf_t *b, long long v);
void mdc__w_u64(mdc_proto_buf_t *b, uint64_t v);
void mdc__w_double(mdc_proto_buf_t *b, double v);   /* shortest round-trip, finite only */
void mdc__w_float(mdc_proto_buf_t *b, float v);     /* shortest float32 round-trip */
void mdc__w_key(mdc_proto_buf_t *b, const char *k); /* ,"k": (comma unless after '{') */

/* Largest integer a JSON number carries exactly (2^53 - 1). */
#define MDC_PROTO_MAX_SAFE_INT 9007199254740991.0

/* ---- JSON reading (json_read.c): a cursor that knows the path of the value it reads */
#include <cJSON.h>

typedef struct mdc__pctx {
    const mdc_proto_limits_t *lim;
    mdc_proto_err_t *err;
    char path[128];
    size_t plen;
    int strict; /* 1: unknown fields are errors (client messages); 0: ignored (server) */
} mdc__pctx_t;

int mdc__fail(mdc__pctx_t *c, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
size_t mdc__push_key(mdc__pctx_t *c, const char *k);
size_t mdc__push_idx(mdc__pctx_t *c, long i);
void mdc__pop(mdc__pctx_t *c, size_t old);
void mdc__set_root(mdc__pctx_t *c, const char *name);
const char *mdc__jtype(const cJSON *it);

/* Parses buf as one JSON value (the whole buffer: trailing bytes are an error), checking
 * size and UTF-8; reports NaN / Infinity literals as not_finite with their path. */
int mdc__json_parse(mdc__pctx_t *c, const char *buf, size_t len, cJSON **out);
/* Checks the members of obj against known names (at most 64): duplicates are bad_field;
 * unknown names are bad_field when strict, except "x_*" names, which are always ignored. */
int mdc__check_fields(mdc__pctx_t *c, const cJSON *obj, const char *const *known, int n);
/* Member by name, NULL when absent or null (null counts as absent). */
const cJSON *mdc__field(const cJSON *obj, const char *key);

/* Typed getters: a present field is converted and range-checked; an absent one is an error
 * when `required`, else *out = dflt. The path of errors is the field's. */
int mdc__get_int(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, long long lo,
                 long long hi, long long dflt, long long *out);
int mdc__get_num(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, double lo,
                 double hi, double dflt, double *out);
int mdc__get_bool(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, int dflt,
                  int *out);
/* kind: 0 any printable ASCII (MDC_PROTO_NAME_MAX), 1 request id, 2 label */
int mdc__get_str(mdc__pctx_t *c, const cJSON *obj, const char *key, int required, int kind,
                 const char *dflt, char *out, size_t cap);
/* One of names[0..n) -> its index. */
int mdc__get_enum(mdc__pctx_t *c, const cJSON *obj, const char *key, const char *const *names,
                  int n, int dflt, int *out);
/* A seed: integer number 0..2^53-1 or a string of decimal digits (full uint64). */
int mdc__get_seed(mdc__pctx_t *c, const cJSON *obj, const char *key, int *has, uint64_t *out);
/* Value conversions for array elements (path already pushed by the caller). */
int mdc__num(mdc__pctx_t *c, const cJSON *it, double *out);
int mdc__int(mdc__pctx_t *c, const cJSON *it, long long lo, long long hi, long long *out);
/* Items in an array (walks the list: cJSON_GetArraySize is the same walk). */
int mdc__count(const cJSON *arr);
/* Reads a (n, d1, d2) nested number array (d2 == 0: (n, d1)) into out[n*d1*d2] as float,
 * checking shape, finiteness and |v| * scale <= maxabs. n must already be counted. */
int mdc__read_block(mdc__pctx_t *c, const cJSON *arr, int n, int d1, int d2, double scale,
                    double maxabs, float *out);

/* ---- rigs (rig.c, minor 3) */
int mdc__proto_valid_rig_name(const char *s);
/* The `rig` message's fields (obj is the message). */
int mdc__parse_rig(mdc__pctx_t *c, const cJSON *obj, mdc_proto_rig_t *r);
/* A clip object that has "rotations" (path of the clip pushed). */
int mdc__parse_rot_clip(mdc__pctx_t *c, const cJSON *it, mdc_proto_clip_t *clip);
/* The server's rig reply into out->rig (allocations in out->own_[0..2]). */
struct mdc_proto_smsg;
int mdc__parse_rig_reply(mdc__pctx_t *c, const cJSON *o, struct mdc_proto_smsg *out);

#endif
