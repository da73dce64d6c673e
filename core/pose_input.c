/*
 * pose_input.c - the position formats of video 3D pose estimators, and the one motion reader
 * with options (pose_input.h).
 *
 * Design. Every rate-less format (.npy, .npz, bare JSON arrays, headerless CSV) is parsed into
 * one flat float array of N x 51 values, checked once by make_motion: joint count, finite
 * values (naming frame, joint and axis) and float range. Shape errors are phrased in the
 * user's terms ("has 25 joints per frame, expected 17 (Human3.6M layout)") because the usual
 * cause is a pose estimator with another skeleton (COCO 17 2D keypoints, SMPL 24, OpenPose
 * 25), not a corrupt file. Files that already have a format of their own (the motion object
 * JSON, the headered CSV, BVH) go to the existing readers unchanged; the dispatch peeks at
 * the content (first character of the JSON, a "frames" key, whether the first CSV field is a
 * number), never at anything a user must declare.
 *
 * mdc_motion_read_opts applies the options in a fixed order: units, axes, smoothing at the
 * file's own rate (the jitter is per source frame), ground and centre shifts (constant
 * offsets, so they commute with the linear filter and with resampling), resampling last.
 * The ground is found after smoothing so single-frame jitter cannot sink the floor.
 *
 * The JSON reader here is separate from motion_io.c's, which reads exactly one object
 * shape; it is small and strict the same way (NaN/Infinity, trailing text and ragged frames
 * are errors with line and column).
 */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "json_scan.h"
#include "motion_internal.h"
#include "npy.h"
#include "pose_input.h"
#include "skeleton.h"
#include "smooth.h"

#define PJ MDC_H36M_JOINTS
#define PV (3 * MDC_H36M_JOINTS) /* values per frame */
#define MAX_FRAMES 10000000L
#define MAX_FILE ((size_t) 1 << 30)

mdc_read_opts_t mdc_read_opts_default(void) {
    mdc_read_opts_t o = {0};
    o.scale = 1.0;
    o.axes = MDC_AXES_YUP;
    o.ground = MDC_GROUND_AUTO;
    return o;
}

/* ==================================================================== shared checks ===== */

/* Growable float buffer for the parsers. */
typedef struct fbuf {
    float *v;
    size_t n, cap;
} fbuf_t;

static int fbuf_push(fbuf_t *b, float x) {
    if (b->n == b->cap) {
        size_t nc = b->cap ? b->cap * 2 : (size_t) PV * 256;
        if (nc > ((size_t) 1 << 30)) return -1;
        float *nv = realloc(b->v, nc * sizeof *nv);
        if (!nv) return -1;
        b->v = nv, b->cap = nc;
    }
    b->v[b->n++] = x;
    return 0;
}

/* Text from a file, as messages show it: printable ASCII, other bytes as '?'. */
static void shown(const char *s, size_t n, char *out, size_t cap) {
    size_t k = 0;
    for (size_t i = 0; i < n && k + 1 < cap; i++)
        out[k++] = (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : '?';
    out[k] = 0;
}

static const char *axis_name(int k) {
    static const char *const n[3] = {"x", "y", "z"};
    return n[k % 3];
}

/* "frame 12 joint 3 (r_ankle) y" for flat value index i. */
static void where(size_t i, char *buf, size_t cap) {
    size_t f = i / PV;
    int j = (int) (i % PV) / 3;
    snprintf(buf, cap, "frame %zu joint %d (%s) %s", f, j, mdc_h36m_names[j],
             axis_name((int) (i % 3)));
}

/* Checks a joint count in the user's words. values_per_frame is reported when the data were
 * flat (frames, K). */
static int shape_error(mdc_error_t *err, const char *what, long joints, long dim, long flat) {
    if (flat >= 0) {
        if (flat % 3 == 0)
            return mdc_error_set(err, MDC_ESHAPE,
                                 "%s: has %ld values per frame (%ld joints x 3), expected 51 "
                                 "(17 joints x 3, Human3.6M layout)",
                                 what, flat, flat / 3);
        return mdc_error_set(err, MDC_ESHAPE,
                             "%s: has %ld values per frame, expected 51 (17 joints x 3, "
                             "Human3.6M layout)",
                             what, flat);
    }
    if (dim != 3)
        return mdc_error_set(err, MDC_ESHAPE,
                             "%s: the last dimension is %ld, expected 3 (x, y, z)%s", what, dim,
                             dim == 2 ? ": 2D keypoints cannot be used, run the 3D lifting" : "");
    return mdc_error_set(err, MDC_ESHAPE,
                         "%s: has %ld joints per frame, expected 17 (Human3.6M layout)", what,
                         joints);
}

/* N x 51 values -> a 17-joint motion at rate (<= 0: rate 0, set by the caller). Takes the
 * values as doubles through get(i) so float64 input is range-checked before narrowing. */
static int make_motion(size_t n_frames, double (*get)(const void *, size_t), const void *src,
                       const char *what, double rate, mdc_motion_t **out, mdc_error_t *err) {
    if (n_frames == 0) return mdc_error_set(err, MDC_ESHAPE, "%s: has no frames", what);
    if (n_frames > (size_t) MAX_FRAMES)
        return mdc_error_set(err, MDC_ERANGE, "%s: more than %ld frames", what, MAX_FRAMES);
    mdc_motion_t *m = mdc_motion_new((int) n_frames, PJ, rate > 0 ? rate : 1.0);
    if (!m) return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", what);
    if (!(rate > 0)) m->rate = 0;
    size_t nv = n_frames * PV;
    for (size_t i = 0; i < nv; i++) {
        double v = get(src, i);
        if (!isfinite(v) || fabs(v) > 3.4e38) {
            char w[96];
            where(i, w, sizeof w);
            mdc_motion_free(m);
            if (!isfinite(v))
                return mdc_error_set(err, MDC_ENUMERIC, "%s: %s is %s (NaN/Inf are refused)",
                                     what, w, isnan(v) ? "NaN" : "Inf");
            return mdc_error_set(err, MDC_ERANGE, "%s: %s = %g does not fit a float", what, w, v);
        }
        m->pos[i] = (float) v;
    }
    *out = m;
    return MDC_OK;
}

static double get_float(const void *src, size_t i) {
    return ((const float *) src)[i];
}
static double get_npy(const void *src, size_t i) {
    return mdc_npy_get((const mdc_npy_t *) src, i);
}

/* ============================================================================ .npy ===== */

int mdc_pose_parse_npy(const void *buf, size_t len, const char *what, double rate,
                       mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "npy: no output pointer");
    *out = NULL;
    if (!what) what = "npy";
    mdc_npy_t a;
    int rc = mdc_npy_parse(buf, len, what, &a, err);
    if (rc < 0) return rc;
    if (a.kind != 'f' || a.itemsize < 2)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: dtype '%s' is not a float type (expected float32 '<f4' or "
                             "float64 '<f8')",
                             what, a.descr);
    int64_t s[MDC_NPY_MAX_DIMS];
    int nd = a.ndim;
    memcpy(s, a.shape, sizeof s);
    /* (1, frames, 17, 3): one person, as some exporters write; drop the leading axis. */
    if (nd == 4 && s[0] == 1) {
        memmove(s, s + 1, 3 * sizeof *s);
        nd = 3;
    } else if (nd == 4) {
        return mdc_error_set(err, MDC_ESHAPE,
                             "%s: shape (%lld, %lld, %lld, %lld) holds %lld people; save one "
                             "(frames, 17, 3) array per person",
                             what, (long long) s[0], (long long) s[1], (long long) s[2],
                             (long long) s[3], (long long) s[0]);
    }
    if (nd == 3) {
        if (s[2] != 3 || s[1] != PJ) return shape_error(err, what, (long) s[1], (long) s[2], -1);
    } else if (nd == 2) {
        if (s[1] != PV) return shape_error(err, what, 0, 0, (long) s[1]);
    } else {
        char sh[128] = "";
        int k = 0;
        for (int i = 0; i < nd && k < 100; i++)
            k += snprintf(sh + k, sizeof sh - (size_t) k, "%s%lld", i ? ", " : "",
                          (long long) s[i]);
        return mdc_error_set(err, MDC_ESHAPE,
                             "%s: shape (%s) has %d dimensions, expected (frames, 17, 3) or "
                             "(frames, 51)",
                             what, sh, nd);
    }
    return make_motion((size_t) s[0], get_npy, &a, what, rate, out, err);
}

/* ============================================================================ .npz ===== */

static const char *const npz_default_keys[] = {"positions_3d", "pose", "poses",
                                               "keypoints",    "kpts", "arr_0"};

/* Member name without its ".npy" suffix matches key (given with or without it). */
static int member_is(const char *name, const char *key) {
    size_t n = strlen(name), k = strlen(key);
    if (n == k && !strcmp(name, key)) return 1;
    return n == k + 4 && !strncmp(name, key, k) && !strcmp(name + k, ".npy");
}

int mdc_pose_parse_npz(const void *buf, size_t len, const char *what, const char *key,
                       double rate, mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "npz: no output pointer");
    *out = NULL;
    if (!what) what = "npz";
    mdc_zip_entry_t *es = NULL;
    int n = 0;
    int rc = mdc_zip_list(buf, len, what, &es, &n, err);
    if (rc < 0) return rc;
    int pick = -1;
    if (key) {
        for (int i = 0; i < n && pick < 0; i++)
            if (member_is(es[i].name, key)) pick = i;
    } else if (n == 1) {
        pick = 0;
    } else {
        for (size_t k = 0; k < sizeof npz_default_keys / sizeof *npz_default_keys && pick < 0; k++)
            for (int i = 0; i < n && pick < 0; i++)
                if (member_is(es[i].name, npz_default_keys[k])) pick = i;
    }
    if (pick < 0) {
        char list[300] = "";
        size_t k = 0;
        for (int i = 0; i < n && k < sizeof list - 40; i++) {
            size_t L = strlen(es[i].name);
            if (L > 4 && !strcmp(es[i].name + L - 4, ".npy")) L -= 4;
            char nm[64];
            shown(es[i].name, L, nm, sizeof nm);
            k += (size_t) snprintf(list + k, sizeof list - k, "%s%s", i ? ", " : "", nm);
        }
        if (k >= sizeof list - 40) snprintf(list + k, sizeof list - k, ", ...");
        rc = key ? mdc_error_set(err, MDC_ENOTFOUND, "%s: no member '%s'; it holds: %s", what,
                                 key, list)
                 : mdc_error_set(err, MDC_ENOTFOUND,
                                 "%s: holds %d arrays (%s) and none has a known name; pick one "
                                 "with --key NAME",
                                 what, n, list);
        free(es);
        return rc;
    }
    unsigned char *mem = NULL;
    size_t mlen = 0;
    rc = mdc_zip_extract(buf, len, what, &es[pick], MDC_NPZ_MAX_MEMBER, &mem, &mlen, err);
    if (rc == MDC_OK) {
        char name[600], nm[256];
        shown(es[pick].name, strlen(es[pick].name), nm, sizeof nm);
        snprintf(name, sizeof name, "%s[%s]", what, nm);
        rc = mdc_pose_parse_npy(mem, mlen, name, rate, out, err);
    }
    free(mem);
    free(es);
    return rc;
}

/* =========================================================================== JSON ===== */

typedef struct jr {
    const char *s, *p, *end, *what;
    mdc_error_t *err;
} jr_t;

static int jfail(jr_t *r, int status, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int jfail(jr_t *r, int status, const char *fmt, ...) {
    if (!r->err) return status;
    char msg[300], got[16];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int line, col;
    mdc__json_where(r->s, r->p, r->end, &line, &col, got, sizeof got);
    size_t k = strlen(got);
    return mdc_error_set(r->err, status, "%s: json line %d col %d: %s, got %s%s%s", r->what,
                         line, col, msg, k ? "'" : "end of input", got, k ? "'" : "");
}

static void jws(jr_t *r) { r->p = mdc__json_ws(r->p, r->end); }

static int jpeek(jr_t *r) {
    jws(r);
    return r->p < r->end ? (unsigned char) *r->p : -1;
}

/* Strict JSON number. NaN/Infinity (as Python's json writes them) -> MDC_ENUMERIC naming
 * `name`, or when it is NULL "frame f joint j (name) axis" (built only on error: this is the
 * inner loop of the reader). */
/* After a value inside an array or object: consumes ',' (returns 1: another value follows)
 * or `close` (returns 0: the container ended); anything else is left for the caller's error
 * (returns -1). */
static int jsep(jr_t *r, int close) {
    int e = jpeek(r);
    if (e != ',' && e != close) return -1;
    r->p++;
    return e == ',';
}

static const char *label(char *buf, size_t cap, const char *name, size_t f, int j, int a) {
    if (name)
        snprintf(buf, cap, "%s", name);
    else if (j < PJ)
        snprintf(buf, cap, "frame %zu joint %d (%s) %s", f, j, mdc_h36m_names[j], axis_name(a));
    else
        snprintf(buf, cap, "frame %zu joint %d %s", f, j, axis_name(a));
    return buf;
}

static int jnum(jr_t *r, double *out, const char *name, size_t f, int j, int a) {
    char what[96];
#define JNUM_WHAT() label(what, sizeof what, name, f, j, a)
    jws(r);
    double v = 0;
    const char *q = r->p;
    switch (mdc__json_number(r->p, r->end, &v, &q)) {
    case MDC__JSON_NONFINITE:
        return jfail(r, MDC_ENUMERIC, "%s is %s (NaN/Inf are refused)", JNUM_WHAT(),
                     *r->p == 'N' ? "NaN" : "Inf");
    case MDC__JSON_NODIGIT:
        return jfail(r, MDC_EPARSE, "expected a number for %s", JNUM_WHAT());
    case MDC__JSON_NOFRAC:
        return jfail(r, MDC_EPARSE, "expected digits after '.' in %s", JNUM_WHAT());
    case MDC__JSON_NOEXP:
        return jfail(r, MDC_EPARSE, "expected an exponent in %s", JNUM_WHAT());
    case MDC__JSON_TOOLONG:
        return jfail(r, MDC_EPARSE, "number too long (%s)", JNUM_WHAT());
    default:
        break;
    }
    if (!isfinite(v) || fabs(v) > 3.4e38)
        return jfail(r, MDC_ERANGE, "%s does not fit a float", JNUM_WHAT());
    r->p = q;
    *out = v;
    return 0;
#undef JNUM_WHAT
}

/* A string; escapes are kept as the escaped character (keys are compared, never shown). */
static int jstr(jr_t *r, char *buf, size_t cap) {
    jws(r);
    if (r->p >= r->end || *r->p != '"') return jfail(r, MDC_EPARSE, "expected a string");
    r->p++;
    size_t n = 0;
    while (r->p < r->end && *r->p != '"') {
        if ((unsigned char) *r->p < 0x20) return jfail(r, MDC_EPARSE, "control character");
        if (*r->p == '\\' && ++r->p >= r->end) break;
        if (n + 1 < cap) buf[n++] = *r->p;
        r->p++;
    }
    if (r->p >= r->end) return jfail(r, MDC_EPARSE, "unterminated string");
    r->p++;
    buf[n] = 0;
    return 0;
}

static int jskip(jr_t *r, int depth) {
    if (depth > 64) return jfail(r, MDC_EPARSE, "nesting deeper than 64");
    int c = jpeek(r);
    char tmp[8];
    double d;
    if (c == '"') return jstr(r, tmp, sizeof tmp);
    if (c == '[' || c == '{') {
        char close = c == '[' ? ']' : '}';
        r->p++;
        if (jpeek(r) == close) {
            r->p++;
            return 0;
        }
        while (1) {
            int rc;
            if (c == '{') {
                if ((rc = jstr(r, tmp, sizeof tmp)) < 0) return rc;
                if (jpeek(r) != ':') return jfail(r, MDC_EPARSE, "expected ':' after a key");
                r->p++;
            }
            if ((rc = jskip(r, depth + 1)) < 0) return rc;
            int sep = jsep(r, close);
            if (sep == 1) continue;
            if (sep == 0) return 0;
            return jfail(r, MDC_EPARSE, "expected ',' or '%c'", close);
        }
    }
    static const char *const words[] = {"true", "false", "null"};
    for (int k = 0; k < 3; k++) {
        size_t L = strlen(words[k]);
        if ((size_t) (r->end - r->p) >= L && !strncmp(r->p, words[k], L)) {
            r->p += L;
            return 0;
        }
    }
    return jnum(r, &d, "a value", 0, 0, 0);
}

/* [[[x,y,z] x 17] x N] or [[51 numbers] x N] into b. */
static int jframes(jr_t *r, fbuf_t *b, size_t *n_frames) {
    if (jpeek(r) != '[') return jfail(r, MDC_EPARSE, "expected '[' to open the frames array");
    r->p++;
    if (jpeek(r) == ']') return jfail(r, MDC_ESHAPE, "the frames array is empty (no frames)");
    int mode = 0; /* 1 nested [x, y, z] joints, 2 flat rows of 51 */
    size_t f = 0;
    while (1) {
        if (f >= (size_t) MAX_FRAMES) return jfail(r, MDC_ERANGE, "more than %ld frames", MAX_FRAMES);
        if (jpeek(r) != '[') return jfail(r, MDC_EPARSE, "expected '[' to open frame %zu", f);
        r->p++;
        int c = jpeek(r);
        if (c == ']') return jfail(r, MDC_ESHAPE, "frame %zu is empty", f);
        int m = c == '[' ? 1 : 2;
        if (mode && m != mode)
            return jfail(r, MDC_ESHAPE,
                         "frame %zu is %s but frame 0 is %s", f,
                         m == 1 ? "a list of [x, y, z] joints" : "a flat list of numbers",
                         mode == 1 ? "a list of [x, y, z] joints" : "a flat list of numbers");
        mode = m;
        int k = 0; /* values in this frame */
        if (m == 1) {
            int j = 0;
            while (1) {
                if (jpeek(r) != '[')
                    return jfail(r, MDC_EPARSE, "expected '[' to open joint %d of frame %zu", j,
                                 f);
                r->p++;
                int a = 0;
                while (1) {
                    double v;
                    if (a >= 3)
                        return jfail(r, MDC_ESHAPE,
                                     "frame %zu joint %d has more than 3 values, expected 3 "
                                     "(x, y, z)",
                                     f, j);
                    int rc = jnum(r, &v, NULL, f, j, a);
                    if (rc < 0) return rc;
                    if (j < PJ && fbuf_push(b, (float) v) < 0)
                        return jfail(r, MDC_ENOMEM, "out of memory");
                    a++;
                    int sep = jsep(r, ']');
                    if (sep == 1) continue;
                    if (sep == 0) break;
                    return jfail(r, MDC_EPARSE, "expected ',' or ']' in joint %d of frame %zu", j,
                                 f);
                }
                if (a != 3)
                    return jfail(r, MDC_ESHAPE,
                                 "frame %zu joint %d has %d values, expected 3 (x, y, z)%s", f, j,
                                 a, a == 2 ? ": 2D keypoints cannot be used" : "");
                j++;
                int sep = jsep(r, ']');
                if (sep == 1) continue;
                if (sep == 0) break;
                return jfail(r, MDC_EPARSE, "expected ',' or ']' after joint %d of frame %zu",
                             j - 1, f);
            }
            if (j != PJ)
                return jfail(r, MDC_ESHAPE,
                             "has %d joints per frame, expected 17 (Human3.6M layout) (frame %zu)",
                             j, f);
        } else {
            while (1) {
                double v;
                if (k >= PV)
                    return jfail(r, MDC_ESHAPE,
                                 "frame %zu has more than 51 values, expected 51 (17 joints x 3, "
                                 "Human3.6M layout)",
                                 f);
                int rc = jnum(r, &v, NULL, f, k / 3, k % 3);
                if (rc < 0) return rc;
                if (fbuf_push(b, (float) v) < 0) return jfail(r, MDC_ENOMEM, "out of memory");
                k++;
                int sep = jsep(r, ']');
                if (sep == 1) continue;
                if (sep == 0) break;
                return jfail(r, MDC_EPARSE, "expected ',' or ']' in frame %zu", f);
            }
            if (k != PV)
                return jfail(r, MDC_ESHAPE,
                             "frame %zu has %d values, expected 51 (17 joints x 3, Human3.6M "
                             "layout)",
                             f, k);
        }
        f++;
        int sep = jsep(r, ']');
        if (sep == 1) continue;
        if (sep == 0) break;
        return jfail(r, MDC_EPARSE, "expected ',' or ']' after frame %zu", f - 1);
    }
    *n_frames = f;
    return 0;
}

/* Scans the top-level keys of an object for "frames" (the motion object of motion.h). */
static int has_frames_key(const char *text, size_t len) {
    jr_t R = {text, text, text + len, "", NULL}, *r = &R;
    if (jpeek(r) != '{') return 0;
    r->p++;
    if (jpeek(r) == '}') return 0;
    while (1) {
        char key[64];
        if (jstr(r, key, sizeof key) < 0) return 0;
        if (!strcmp(key, "frames")) return 1;
        if (jpeek(r) != ':') return 0;
        r->p++;
        if (jskip(r, 1) < 0) return 0;
        if (jpeek(r) != ',') return 0;
        r->p++;
    }
}

int mdc_pose_parse_json(const char *text, size_t len, const char *what, double rate,
                        mdc_motion_t **out, int *has_rate, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "json: no output pointer");
    *out = NULL;
    if (has_rate) *has_rate = 0;
    if (!what) what = "json";
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "%s: no text", what);
    if (has_frames_key(text, len)) {
        int rc = mdc_motion_parse_json(text, len, out, err);
        if (rc < 0) return mdc_error_prefix(err, rc, "%s", what);
        if (has_rate) *has_rate = 1;
        return rc;
    }
    jr_t R = {text, text, text + len, what, err}, *r = &R;
    if (len >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3)) r->p += 3;
    fbuf_t b = {0};
    size_t n = 0;
    int rc = 0, have_arr = 0;
    double file_rate = 0;
    int c = jpeek(r);
    if (c == '[') {
        rc = jframes(r, &b, &n);
        have_arr = 1;
    } else if (c == '{') {
        r->p++;
        if (jpeek(r) == '}') r->p++;
        else
            while (rc == 0) {
                char key[64];
                if ((rc = jstr(r, key, sizeof key)) < 0) break;
                if (jpeek(r) != ':') {
                    rc = jfail(r, MDC_EPARSE, "expected ':' after a key");
                    break;
                }
                r->p++;
                if (!strcmp(key, "keypoints_3d") || !strcmp(key, "poses")) {
                    if (have_arr) {
                        rc = jfail(r, MDC_EPARSE, "a second frames array (\"%s\")", key);
                        break;
                    }
                    if ((rc = jframes(r, &b, &n)) < 0) break;
                    have_arr = 1;
                } else if (!strcmp(key, "rate") || !strcmp(key, "fps")) {
                    if (file_rate > 0) {
                        rc = jfail(r, MDC_EPARSE, "a second rate (\"%s\")", key);
                        break;
                    }
                    if ((rc = jnum(r, &file_rate, key, 0, 0, 0)) < 0) break;
                    if (!(file_rate > 0 && file_rate <= 10000)) {
                        rc = jfail(r, MDC_ERANGE, "\"%s\" %g Hz is outside (0, 10000]", key,
                                   file_rate);
                        break;
                    }
                } else if ((rc = jskip(r, 1)) < 0) {
                    break;
                }
                int sep = jsep(r, '}');
                if (sep == 1) continue;
                if (sep == 0) break;
                rc = jfail(r, MDC_EPARSE, "expected ',' or '}' in the object");
            }
        if (rc == 0 && !have_arr)
            rc = mdc_error_set(err, MDC_EPARSE,
                               "%s: json object has no \"frames\" (motion object, "
                               "docs/MOTION.md), \"keypoints_3d\" or \"poses\" array",
                               what);
    } else {
        rc = jfail(r, MDC_EPARSE, "expected '[' (an array of frames) or '{'");
    }
    if (rc == 0 && jpeek(r) >= 0) rc = jfail(r, MDC_EPARSE, "expected end of input");
    if (rc == 0) {
        rc = make_motion(n, get_float, b.v, what, file_rate > 0 ? file_rate : rate, out, err);
        if (rc == 0 && has_rate) *has_rate = file_rate > 0;
    }
    free(b.v);
    return rc;
}

/* ============================================================================ CSV ===== */

int mdc_pose_parse_csv(const char *text, size_t len, const char *what, double rate,
                       mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "csv: no output pointer");
    *out = NULL;
    if (!what) what = "csv";
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "%s: no text", what);
    const char *p = text, *end = text + len;
    if (len >= 3 && !memcmp(p, "\xEF\xBB\xBF", 3)) p += 3;
    fbuf_t b = {0};
    size_t n = 0;
    int line = 0, rc = 0;
    while (p < end && rc == 0) {
        line++;
        const char *le = memchr(p, '\n', (size_t) (end - p));
        if (!le) le = end;
        const char *q = p;
        while (q < le && isspace((unsigned char) *q)) q++;
        if (q == le) {
            p = le < end ? le + 1 : end;
            continue;
        }
        int k = 0;
        for (q = p; q <= le && rc == 0; k++) {
            const char *fe = q;
            while (fe < le && *fe != ',') fe++;
            const char *fs = q, *fz = fe;
            while (fs < fz && isspace((unsigned char) *fs)) fs++;
            while (fz > fs && isspace((unsigned char) fz[-1])) fz--;
            char tmp[64];
            size_t L = (size_t) (fz - fs);
            char *e = NULL;
            double v = 0;
            int ok = L > 0 && L < sizeof tmp;
            if (ok) {
                memcpy(tmp, fs, L);
                tmp[L] = 0;
                v = strtod(tmp, &e);
                ok = *e == 0;
            }
            if (k < PV && ok && !isfinite(v)) {
                char w[96];
                where(n * PV + (size_t) k, w, sizeof w);
                rc = mdc_error_set(err, MDC_ENUMERIC,
                                   "%s: csv line %d field %d (%s): %s (NaN/Inf are refused)",
                                   what, line, k + 1, w, isnan(v) ? "NaN" : "Inf");
            } else if (!ok) {
                char got[44];
                shown(fs, L < 40 ? L : 40, got, sizeof got);
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "%s: csv line %d field %d: expected a number, got '%s'", what,
                                   line, k + 1, got);
            } else if (fabs(v) > 3.4e38) {
                rc = mdc_error_set(err, MDC_ERANGE, "%s: csv line %d field %d: does not fit a float",
                                   what, line, k + 1);
            } else if (k < PV && fbuf_push(&b, (float) v) < 0) {
                rc = mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", what);
            }
            q = fe + 1;
            if (fe >= le) {
                k++;
                break;
            }
        }
        if (rc == 0 && k != PV) {
            b.n = n * PV;
            if (k % 3 == 0)
                rc = mdc_error_set(err, MDC_ESHAPE,
                                   "%s: csv line %d has %d numbers (%d joints x 3): has %d joints "
                                   "per frame, expected 17 (Human3.6M layout, 51 numbers a row)",
                                   what, line, k, k / 3, k / 3);
            else
                rc = mdc_error_set(err, MDC_ESHAPE,
                                   "%s: csv line %d has %d numbers, expected 51 (17 joints x 3, "
                                   "Human3.6M layout)",
                                   what, line, k);
        }
        if (rc == 0 && ++n > (size_t) MAX_FRAMES)
            rc = mdc_error_set(err, MDC_ERANGE, "%s: more than %ld rows", what, MAX_FRAMES);
        p = le < end ? le + 1 : end;
    }
    if (rc == 0) rc = make_motion(n, get_float, b.v, what, rate, out, err);
    free(b.v);
    return rc;
}

/* ============================================================================ axes ===== */

static const double axes_mat[3][9] = {
    {1, 0, 0, 0, 1, 0, 0, 0, 1},   /* yup: identity */
    {1, 0, 0, 0, 0, 1, 0, -1, 0},  /* zup: (x, y, z) -> (x, z, -y), 90 deg about X */
    {1, 0, 0, 0, -1, 0, 0, 0, -1}, /* camera: (x, y, z) -> (x, -y, -z), 180 deg about X */
};

const double *mdc_pose_axes_matrix(int axes) {
    return axes >= 0 && axes < 3 ? axes_mat[axes] : NULL;
}

int mdc_pose_axes_to_ours(mdc_motion_t *m, int axes, mdc_error_t *err) {
    const double *R = mdc_pose_axes_matrix(axes);
    if (!R) return mdc_error_set(err, MDC_EINVAL, "unknown axis convention %d", axes);
    if (axes == MDC_AXES_YUP) return MDC_OK;
    size_t n = (size_t) m->n_frames * m->n_joints;
    for (size_t i = 0; i < n; i++) {
        float *p = m->pos + 3 * i;
        double x = p[0], y = p[1], z = p[2];
        /* The matrices hold only 0 and +-1, so this is exact in float. */
        p[0] = (float) (R[0] * x + R[1] * y + R[2] * z);
        p[1] = (float) (R[3] * x + R[4] * y + R[5] * z);
        p[2] = (float) (R[6] * x + R[7] * y + R[8] * z);
    }
    return MDC_OK;
}

/* ====================================================================== the reader ===== */


/* First non-blank character of a CSV starts a number: the headerless layout. */
static int csv_is_headerless(const char *t, size_t len) {
    size_t i = 0;
    if (len >= 3 && !memcmp(t, "\xEF\xBB\xBF", 3)) i = 3;
    while (i < len && isspace((unsigned char) t[i])) i++;
    return i < len && (isdigit((unsigned char) t[i]) || strchr("+-.", t[i]));
}

/* Lowest ankle of the clip to y = MDC_GROUND_ANKLE_M. */
static void ground(mdc_motion_t *m) {
    double lo = INFINITY;
    for (int f = 0; f < m->n_frames; f++) {
        double l = mdc_motion_at(m, f, MDC_J_L_ANKLE)[1], r = mdc_motion_at(m, f, MDC_J_R_ANKLE)[1];
        if (l < lo) lo = l;
        if (r < lo) lo = r;
    }
    lo -= MDC_GROUND_ANKLE_M;
    size_t n = (size_t) m->n_frames * m->n_joints;
    for (size_t i = 0; i < n; i++) m->pos[3 * i + 1] = (float) (m->pos[3 * i + 1] - lo);
}

static void center(mdc_motion_t *m) {
    const float *p0 = mdc_motion_at(m, 0, MDC_J_PELVIS);
    double x0 = p0[0], z0 = p0[2];
    size_t n = (size_t) m->n_frames * m->n_joints;
    for (size_t i = 0; i < n; i++) {
        m->pos[3 * i] = (float) (m->pos[3 * i] - x0);
        m->pos[3 * i + 2] = (float) (m->pos[3 * i + 2] - z0);
    }
}

static int read_positions(const char *path, const mdc_read_opts_t *o, mdc_motion_t **out,
                          mdc_error_t *err) {
    const char *ext = mdc__motion_ext_name(path);
    mdc__motion_ext_t kind = mdc__motion_ext(path);
    int npy = kind == MDC__EXT_NPY, npz = kind == MDC__EXT_NPZ;
    int json = kind == MDC__EXT_JSON, csv = kind == MDC__EXT_CSV;
    if (!npy && !npz && !json && !csv)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: unknown motion file extension '.%s' (use .bvh, .json, .csv, "
                             ".npy or .npz)",
                             path, ext);
    char *data = NULL;
    size_t len = 0;
    int rc = mdc__read_file(path, MAX_FILE, &data, &len, err);
    if (rc < 0) return rc;
    int has_rate = 0;
    if (npy) {
        rc = mdc_pose_parse_npy(data, len, path, o->rate, out, err);
    } else if (npz) {
        rc = mdc_pose_parse_npz(data, len, path, o->key, o->rate, out, err);
    } else if (json) {
        rc = mdc_pose_parse_json(data, len, path, o->rate, out, &has_rate, err);
    } else if (csv_is_headerless(data, len)) {
        rc = mdc_pose_parse_csv(data, len, path, o->rate, out, err);
    } else {
        rc = mdc_motion_parse_csv(data, len, out, err);
        if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
        has_rate = 1;
    }
    free(data);
    if (rc == MDC_OK && !has_rate && !(o->rate > 0)) {
        mdc_motion_free(*out);
        *out = NULL;
        return mdc_error_set(err, MDC_EINVAL,
                             "%s: unknown rate: .%s position files carry no frame rate; pass the "
                             "rate the video was recorded at (--rate HZ; mdc imu: --in-rate HZ)",
                             path, ext);
    }
    return rc;
}

static int check_opts(const mdc_read_opts_t *o, double model_rate, mdc_error_t *err) {
    if (!(o->rate >= 0) || !(o->rate <= 10000))
        return mdc_error_set(err, MDC_EINVAL, "input rate %g Hz is outside (0, 10000]", o->rate);
    if (!(o->scale > 0) || !isfinite(o->scale))
        return mdc_error_set(err, MDC_EINVAL, "units scale %g must be a positive number",
                             o->scale);
    if (!mdc_pose_axes_matrix(o->axes))
        return mdc_error_set(err, MDC_EINVAL, "unknown axis convention %d", o->axes);
    if (!(o->smooth >= 0) || !isfinite(o->smooth))
        return mdc_error_set(err, MDC_EINVAL, "smoothing cut-off %g Hz must be >= 0", o->smooth);
    if (!(model_rate >= 0) || !isfinite(model_rate))
        return mdc_error_set(err, MDC_EINVAL, "invalid target rate %g", model_rate);
    return MDC_OK;
}

int mdc_motion_apply_opts(mdc_motion_t *m, const mdc_read_opts_t *opts, int position_file,
                          mdc_error_t *err) {
    if (!m) return mdc_error_set(err, MDC_EINVAL, "motion options: no motion");
    mdc_read_opts_t o = opts ? *opts : mdc_read_opts_default();
    int rc = check_opts(&o, 0, err);
    if (rc < 0) return rc;
    int do_ground = o.ground == MDC_GROUND_ON ||
                    (o.ground == MDC_GROUND_AUTO && o.axes == MDC_AXES_CAMERA);
    if (!position_file && (o.scale != 1.0 || o.axes != MDC_AXES_YUP || o.ground == MDC_GROUND_ON))
        return mdc_error_set(err, MDC_EINVAL,
                             "units, axes and ground apply to position files; a .bvh is "
                             "converted by its skeleton table (metres, +Y up)");
    if ((o.center || do_ground) && m->n_joints != PJ)
        return mdc_error_set(err, MDC_ESHAPE,
                             "has %d joints per frame, expected 17 (Human3.6M layout) for the "
                             "ground and centre shifts",
                             m->n_joints);
    if (o.scale != 1.0) {
        size_t n = (size_t) m->n_frames * m->n_joints * 3;
        for (size_t i = 0; i < n; i++) m->pos[i] = (float) (m->pos[i] * o.scale);
    }
    if ((rc = mdc_pose_axes_to_ours(m, o.axes, err)) < 0) return rc;
    if (o.smooth > 0) {
        mdc_smooth_params_t sp = mdc_smooth_default_params();
        sp.cutoff_hz = o.smooth;
        if ((rc = mdc_motion_smooth(m, &sp, err)) < 0)
            return mdc_error_prefix(err, rc, "--smooth %g on %g Hz data", o.smooth, m->rate);
    }
    if (do_ground) ground(m);
    if (o.center) center(m);
    return MDC_OK;
}

int mdc_motion_read_opts(const char *path, const mdc_read_opts_t *opts, double model_rate,
                         mdc_motion_t **out, mdc_error_t *err) {
    if (!path || !out) return mdc_error_set(err, MDC_EINVAL, "motion read: no path or output");
    *out = NULL;
    mdc_read_opts_t o = opts ? *opts : mdc_read_opts_default();
    int rc = check_opts(&o, model_rate, err);
    if (rc < 0) return mdc_error_prefix(err, rc, "%s", path);
    mdc_motion_t *m = NULL;
    int bvh = mdc__motion_ext(path) == MDC__EXT_BVH;
    if (bvh) {
        /* Refuse before the (slow) BVH read. */
        if (o.scale != 1.0 || o.axes != MDC_AXES_YUP || o.ground == MDC_GROUND_ON)
            return mdc_error_set(err, MDC_EINVAL,
                                 "%s: units, axes and ground apply to position files; a .bvh is "
                                 "converted by its skeleton table (metres, +Y up)",
                                 path);
        /* Channel-level resampling first (exact bone lengths), options at the new rate. */
        rc = mdc_motion_read_rate(path, model_rate, &m, err);
    } else {
        rc = read_positions(path, &o, &m, err);
    }
    if (rc < 0) return rc;
    if ((rc = mdc_motion_apply_opts(m, &o, !bvh, err)) < 0) {
        mdc_error_prefix(err, rc, "%s", path);
        goto fail;
    }
    if (!bvh && model_rate > 0 && fabs(m->rate - model_rate) > 1e-9 * model_rate) {
        mdc_motion_t *r = NULL;
        rc = mdc_motion_resample(m, model_rate, &r, err);
        if (rc < 0) {
            mdc_error_prefix(err, rc, "%s", path);
            goto fail;
        }
        mdc_motion_free(m);
        m = r;
    }
    *out = m;
    return MDC_OK;
fail:
    mdc_motion_free(m);
    return rc;
}
