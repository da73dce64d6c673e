/*
 * motion_internal.h - internal helpers of the motion I/O modules (bvh.c, bvh_write.c,
 * skelmap.c, motion.c, motion_io.c): double-precision quaternion and 3x3 math, whole-file
 * read and atomic write. Not a public API: nothing outside core/ includes it.
 *
 * Quaternions are (w, x, y, z), unit length, and act on column vectors: v' = q v q*.
 * Matrices are row-major 3x3: m[3 * row + col]. Angles are radians unless a name says deg.
 */
#ifndef MDC_MOTION_INTERNAL_H
#define MDC_MOTION_INTERNAL_H

#include <math.h>
#include <stddef.h>

#include "status.h"

/* Reads a whole file (at most max_bytes) into a malloc'ed buffer with a NUL appended. Errors
 * name the path. */
/* A motion file's kind, from its extension (case-insensitive): the one place the readers
 * (core/motion_read.c, core/pose_input.c) and the writer (core/motion.c) decide by name. */
typedef enum mdc__motion_ext {
    MDC__EXT_OTHER = 0,
    MDC__EXT_BVH,
    MDC__EXT_JSON,
    MDC__EXT_CSV,
    MDC__EXT_NPY,
    MDC__EXT_NPZ,
} mdc__motion_ext_t;
/* The text after the last '.' of the file name ("" when none): for messages. */
const char *mdc__motion_ext_name(const char *path);
mdc__motion_ext_t mdc__motion_ext(const char *path);

int mdc__read_file(const char *path, size_t max_bytes, char **data, size_t *len, mdc_error_t *err);
/* Writes len bytes to path atomically: "<path>.tmp.<pid>", fsync, rename. */
int mdc__write_file_atomic(const char *path, const char *data, size_t len, mdc_error_t *err);

/* A growable text buffer for the writers; on allocation failure `failed` is set and further
 * appends are ignored, so writers check once at the end. */
typedef struct mdc__sbuf {
    char *s;
    size_t n, cap;
    int failed;
} mdc__sbuf_t;
void mdc__sbuf_printf(mdc__sbuf_t *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void mdc__sbuf_puts(mdc__sbuf_t *b, const char *s);
/* Shortest "%.Ng" (N = 6..9) that reads back as the same float. */
void mdc__sbuf_float(mdc__sbuf_t *b, float v);

#define MDC__PI 3.14159265358979323846

static inline void mdc__q_identity(double q[4]) {
    q[0] = 1, q[1] = q[2] = q[3] = 0;
}

/* out = a b (apply b first, then a). out may alias a or b. */
static inline void mdc__q_mul(double out[4], const double a[4], const double b[4]) {
    double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    out[0] = w, out[1] = x, out[2] = y, out[3] = z;
}

static inline void mdc__q_conj(double out[4], const double q[4]) {
    out[0] = q[0], out[1] = -q[1], out[2] = -q[2], out[3] = -q[3];
}

static inline void mdc__q_normalize(double q[4]) {
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (n > 0) {
        for (int i = 0; i < 4; i++) q[i] /= n;
    } else {
        mdc__q_identity(q);
    }
}

/* Rotation by angle (radians) about coordinate axis 0 (X), 1 (Y) or 2 (Z). */
static inline void mdc__q_axis(double q[4], int axis, double angle) {
    q[0] = cos(0.5 * angle);
    q[1] = q[2] = q[3] = 0;
    q[1 + axis] = sin(0.5 * angle);
}

/* out = q v q*. out may alias v. */
static inline void mdc__q_rotate(double out[3], const double q[4], const double v[3]) {
    /* t = 2 (q.xyz x v); v' = v + w t + q.xyz x t */
    double tx = 2 * (q[2] * v[2] - q[3] * v[1]);
    double ty = 2 * (q[3] * v[0] - q[1] * v[2]);
    double tz = 2 * (q[1] * v[1] - q[2] * v[0]);
    double x = v[0] + q[0] * tx + (q[2] * tz - q[3] * ty);
    double y = v[1] + q[0] * ty + (q[3] * tx - q[1] * tz);
    double z = v[2] + q[0] * tz + (q[1] * ty - q[2] * tx);
    out[0] = x, out[1] = y, out[2] = z;
}

static inline void mdc__q_to_mat(double m[9], const double q[4]) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    m[0] = 1 - 2 * (y * y + z * z), m[1] = 2 * (x * y - w * z), m[2] = 2 * (x * z + w * y);
    m[3] = 2 * (x * y + w * z), m[4] = 1 - 2 * (x * x + z * z), m[5] = 2 * (y * z - w * x);
    m[6] = 2 * (x * z - w * y), m[7] = 2 * (y * z + w * x), m[8] = 1 - 2 * (x * x + y * y);
}

/* Matrix -> unit quaternion (Shepperd's method: pivot on the largest diagonal term). */
static inline void mdc__mat_to_q(double q[4], const double m[9]) {
    double tr = m[0] + m[4] + m[8];
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        q[0] = 0.25 * s, q[1] = (m[7] - m[5]) / s, q[2] = (m[2] - m[6]) / s,
        q[3] = (m[3] - m[1]) / s;
    } else if (m[0] > m[4] && m[0] > m[8]) {
        double s = sqrt(1.0 + m[0] - m[4] - m[8]) * 2;
        q[0] = (m[7] - m[5]) / s, q[1] = 0.25 * s, q[2] = (m[1] + m[3]) / s,
        q[3] = (m[2] + m[6]) / s;
    } else if (m[4] > m[8]) {
        double s = sqrt(1.0 + m[4] - m[0] - m[8]) * 2;
        q[0] = (m[2] - m[6]) / s, q[1] = (m[1] + m[3]) / s, q[2] = 0.25 * s,
        q[3] = (m[5] + m[7]) / s;
    } else {
        double s = sqrt(1.0 + m[8] - m[0] - m[4]) * 2;
        q[0] = (m[3] - m[1]) / s, q[1] = (m[2] + m[6]) / s, q[2] = (m[5] + m[7]) / s,
        q[3] = 0.25 * s;
    }
    mdc__q_normalize(q);
}

/* Spherical linear interpolation along the shorter arc, u in [0, 1]. */
static inline void mdc__q_slerp(double out[4], const double a[4], const double b[4], double u) {
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double bb[4] = {b[0], b[1], b[2], b[3]};
    if (d < 0) {
        d = -d;
        for (int i = 0; i < 4; i++) bb[i] = -bb[i];
    }
    double wa, wb;
    if (d > 0.9999995) { /* nearly equal: lerp is exact to rounding and avoids 0/0 */
        wa = 1 - u, wb = u;
    } else {
        double th = acos(d), s = sin(th);
        wa = sin((1 - u) * th) / s, wb = sin(u * th) / s;
    }
    for (int i = 0; i < 4; i++) out[i] = wa * a[i] + wb * bb[i];
    mdc__q_normalize(out);
}

static inline double mdc__dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void mdc__cross3(double out[3], const double a[3], const double b[3]) {
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
           z = a[0] * b[1] - a[1] * b[0];
    out[0] = x, out[1] = y, out[2] = z;
}
static inline double mdc__norm3(const double a[3]) {
    return sqrt(mdc__dot3(a, a));
}

#endif
