/*
 * tests/unit/core/pose_input.c - the video pose-estimator inputs of core/pose_input.h and the
 * .npy/.npz codec of core/npy.h.
 *
 * Files are written here byte by byte (npy headers of versions 1.0/2.0/3.0, float32/float64,
 * both byte orders; zips with stored and zlib-deflated members, built with this file's own
 * zip writer) and read back through mdc_motion_read_opts: values must come back bit-exact.
 * Every bad input the issue names is refused, and each message is checked for the words that
 * tell the user what is wrong. The axis conversions are checked on known points, as proper
 * rotations (orthonormal, determinant +1), and on a real CMU clip taken into the camera frame
 * of a video estimator by the inverse rotation plus a camera offset, then read back.
 */
#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "motion.h"
#include "npy.h"
#include "pose_input.h"
#include "rng.h"
#include "skeleton.h"
#include "testutil.h"

static char tmpdir[512];

static const char *tmp(const char *name) {
    return t_path(tmpdir, name);
}

static int write_bytes(const char *path, const void *data, size_t n) {
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    size_t w = fwrite(data, 1, n, f);
    fclose(f);
    return w == n ? 0 : -1;
}

/* ------------------------------------------------------------------ byte builders ----- */

typedef struct bytes {
    unsigned char *b;
    size_t n, cap;
} bytes_t;

static void put(bytes_t *o, const void *p, size_t n) {
    if (o->n + n > o->cap) {
        o->cap = (o->n + n) * 2 + 256;
        o->b = realloc(o->b, o->cap);
    }
    memcpy(o->b + o->n, p, n);
    o->n += n;
}
static void put16(bytes_t *o, unsigned v) {
    unsigned char c[2] = {(unsigned char) v, (unsigned char) (v >> 8)};
    put(o, c, 2);
}
static void put32(bytes_t *o, uint32_t v) {
    unsigned char c[4] = {(unsigned char) v, (unsigned char) (v >> 8), (unsigned char) (v >> 16),
                          (unsigned char) (v >> 24)};
    put(o, c, 4);
}

/* An .npy image: version major, header dict text, n values as descr ('<f4', '>f8', ...). */
static bytes_t npy_image(int major, const char *dict, const double *v, size_t n, const char *descr) {
    bytes_t o = {0};
    put(&o, "\x93NUMPY", 6);
    unsigned char ver[2] = {(unsigned char) major, 0};
    put(&o, ver, 2);
    size_t pre = major == 1 ? 10 : 12, dl = strlen(dict);
    size_t hlen = dl + 1 + (64 - (pre + dl + 1) % 64) % 64;
    if (major == 1)
        put16(&o, (unsigned) hlen);
    else
        put32(&o, (uint32_t) hlen);
    put(&o, dict, dl);
    for (size_t i = dl; i + 1 < hlen; i++) put(&o, " ", 1);
    put(&o, "\n", 1);
    int big = descr[0] == '>', size = descr[2] - '0';
    for (size_t i = 0; i < n; i++) {
        unsigned char c[8];
        if (size == 4) {
            float f = (float) v[i];
            memcpy(c, &f, 4);
        } else {
            memcpy(c, &v[i], 8);
        }
        if (big)
            for (int k = 0; k < size / 2; k++) {
                unsigned char t = c[k];
                c[k] = c[size - 1 - k], c[size - 1 - k] = t;
            }
        put(&o, c, (size_t) size);
    }
    return o;
}

typedef struct zmember {
    const char *name;
    bytes_t data;
    int deflate;
} zmember_t;

/* A zip of the members (stored or raw deflate), as Python's zipfile lays one out. */
static bytes_t zip_image(const zmember_t *m, int n) {
    bytes_t o = {0}, cd = {0};
    for (int i = 0; i < n; i++) {
        uint32_t crc = (uint32_t) crc32(crc32(0L, Z_NULL, 0), m[i].data.b, (uInt) m[i].data.n);
        bytes_t body = {0};
        if (m[i].deflate) {
            z_stream z;
            memset(&z, 0, sizeof z);
            deflateInit2(&z, 6, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY);
            uLong bound = deflateBound(&z, (uLong) m[i].data.n);
            body.b = malloc(bound), body.cap = bound;
            z.next_in = m[i].data.b, z.avail_in = (uInt) m[i].data.n;
            z.next_out = body.b, z.avail_out = (uInt) bound;
            deflate(&z, Z_FINISH);
            body.n = z.total_out;
            deflateEnd(&z);
        } else {
            put(&body, m[i].data.b, m[i].data.n);
        }
        uint32_t off = (uint32_t) o.n;
        size_t nl = strlen(m[i].name);
        put32(&o, 0x04034b50u), put16(&o, 20), put16(&o, 0), put16(&o, m[i].deflate ? 8 : 0);
        put16(&o, 0), put16(&o, 0x21), put32(&o, crc), put32(&o, (uint32_t) body.n);
        put32(&o, (uint32_t) m[i].data.n), put16(&o, (unsigned) nl), put16(&o, 0);
        put(&o, m[i].name, nl);
        put(&o, body.b, body.n);
        put32(&cd, 0x02014b50u), put16(&cd, 20), put16(&cd, 20), put16(&cd, 0);
        put16(&cd, m[i].deflate ? 8 : 0), put16(&cd, 0), put16(&cd, 0x21), put32(&cd, crc);
        put32(&cd, (uint32_t) body.n), put32(&cd, (uint32_t) m[i].data.n), put16(&cd, (unsigned) nl);
        put16(&cd, 0), put16(&cd, 0), put16(&cd, 0), put16(&cd, 0), put32(&cd, 0), put32(&cd, off);
        put(&cd, m[i].name, nl);
        free(body.b);
    }
    uint32_t cd_off = (uint32_t) o.n;
    put(&o, cd.b, cd.n);
    put32(&o, 0x06054b50u), put16(&o, 0), put16(&o, 0), put16(&o, (unsigned) n), put16(&o, (unsigned) n);
    put32(&o, (uint32_t) cd.n), put32(&o, cd_off), put16(&o, 0);
    free(cd.b);
    return o;
}

/* n_frames x 51 seeded values in [-2, 2] with awkward bits (not round decimals). */
static double *random_values(int n_frames, uint64_t seed) {
    double *v = malloc(sizeof(double) * (size_t) n_frames * 51);
    mdc_rng_t r;
    mdc_rng_seed(&r, seed);
    for (size_t i = 0; i < (size_t) n_frames * 51; i++) v[i] = 4 * mdc_rng_uniform(&r) - 2;
    return v;
}

static mdc_read_opts_t opts_rate(double rate) {
    mdc_read_opts_t o = mdc_read_opts_default();
    o.rate = rate;
    return o;
}

/* Reads path with o; returns the status and fills err. */
static int read_with(const char *path, const mdc_read_opts_t *o, mdc_motion_t **m,
                     mdc_error_t *err) {
    memset(err, 0, sizeof *err);
    return mdc_motion_read_opts(path, o, 0, m, err);
}

/* Compares m's positions with v (as floats, as doubles narrowed): count of bit mismatches. */
static long mismatches(const mdc_motion_t *m, const double *v, int n_frames) {
    if (!m || m->n_frames != n_frames || m->n_joints != 17) return -1;
    long bad = 0;
    for (size_t i = 0; i < (size_t) n_frames * 51; i++) {
        float want = (float) v[i];
        if (memcmp(&m->pos[i], &want, 4)) bad++;
    }
    return bad;
}

/* ------------------------------------------------------------------------ .npy ----- */

static void test_npy_roundtrip(void) {
    const int F = 37;
    double *v = random_values(F, 1);
    struct {
        int major;
        const char *dict, *descr;
    } cases[] = {
        {1, "{'descr': '<f4', 'fortran_order': False, 'shape': (37, 17, 3), }", "<f4"},
        {1, "{'descr': '<f8', 'fortran_order': False, 'shape': (37, 17, 3), }", "<f8"},
        {2, "{'descr': '<f4', 'fortran_order': False, 'shape': (37, 51), }", "<f4"},
        {3, "{'shape': (37, 17, 3), 'fortran_order': False, 'descr': '>f4'}", ">f4"},
        {1, "{\"descr\": \">f8\", \"fortran_order\": False, \"shape\": (37L, 17L, 3L)}", ">f8"},
        {1, "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 37, 17, 3), }", "<f4"},
    };
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        bytes_t img = npy_image(cases[c].major, cases[c].dict, v, (size_t) F * 51, cases[c].descr);
        write_bytes(tmp("rt.npy"), img.b, img.n);
        free(img.b);
        mdc_read_opts_t o = opts_rate(30);
        mdc_motion_t *m = NULL;
        mdc_error_t err;
        int rc = read_with(tmp("rt.npy"), &o, &m, &err);
        long bad = rc == MDC_OK ? mismatches(m, v, F) : -1;
        printf("  npy v%d.0 %s %-60s -> %s, %ld values differ\n", cases[c].major, cases[c].descr,
               cases[c].dict, rc == MDC_OK ? "read" : err.msg, bad);
        T_CHECK(rc == MDC_OK && bad == 0 && m->rate == 30, "case %zu: rc %d (%s), %ld mismatches",
                c, rc, err.msg, bad);
        mdc_motion_free(m);
    }
    /* The writer of npy.h reads back too. */
    float *fv = malloc(sizeof(float) * F * 51);
    for (int i = 0; i < F * 51; i++) fv[i] = (float) v[i];
    int64_t shape[3] = {F, 17, 3};
    mdc_error_t err = {{0}};
    T_CHECK(mdc_npy_write_f32(tmp("w.npy"), fv, shape, 3, &err) == MDC_OK, "%s", err.msg);
    mdc_read_opts_t o = opts_rate(25);
    mdc_motion_t *m = NULL;
    int rc = read_with(tmp("w.npy"), &o, &m, &err);
    T_CHECK(rc == MDC_OK && mismatches(m, v, F) == 0, "writer round trip: %s", err.msg);
    mdc_motion_free(m);
    free(fv);
    free(v);
}

/* Writes an npy with the given header and n float32 zeros (or data), reads it, checks that
 * the status is `want` and the message contains `words`. */
static void expect_npy_error(const char *label, const char *dict, const double *data, size_t n,
                             int truncate, int want, const char *words) {
    double *z = data ? NULL : calloc(n ? n : 1, sizeof(double));
    bytes_t img = npy_image(1, dict, data ? data : z, n, "<f4");
    if (truncate) img.n -= (size_t) truncate;
    write_bytes(tmp("bad.npy"), img.b, img.n);
    free(img.b);
    free(z);
    mdc_read_opts_t o = opts_rate(30);
    mdc_motion_t *m = NULL;
    mdc_error_t err;
    int rc = read_with(tmp("bad.npy"), &o, &m, &err);
    printf("  %-26s -> %s: %s\n", label, mdc_status_name(rc), err.msg);
    T_CHECK(rc == want && m == NULL && strstr(err.msg, words), "%s: rc %d (want %d), msg '%s' "
            "lacks '%s'", label, rc, want, err.msg, words);
    mdc_motion_free(m);
}

static void test_npy_refusals(void) {
    expect_npy_error("25 joints", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 25, 3), }",
                     NULL, 4 * 25 * 3, 0, MDC_ESHAPE,
                     "has 25 joints per frame, expected 17 (Human3.6M layout)");
    expect_npy_error("2D keypoints", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 17, 2), }",
                     NULL, 4 * 17 * 2, 0, MDC_ESHAPE, "last dimension is 2, expected 3");
    expect_npy_error("flat 75", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 75), }", NULL,
                     4 * 75, 0, MDC_ESHAPE, "75 values per frame (25 joints x 3), expected 51");
    expect_npy_error("1-d", "{'descr': '<f4', 'fortran_order': False, 'shape': (51,), }", NULL, 51, 0,
                     MDC_ESHAPE, "expected (frames, 17, 3) or (frames, 51)");
    expect_npy_error("two people",
                     "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 4, 17, 3), }", NULL,
                     2 * 4 * 51, 0, MDC_ESHAPE, "holds 2 people");
    expect_npy_error("empty", "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 17, 3), }", NULL,
                     0, 0, MDC_ESHAPE, "has no frames");
    expect_npy_error("truncated", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 17, 3), }",
                     NULL, 4 * 51, 10, MDC_EPARSE, "truncated");
    expect_npy_error("fortran order", "{'descr': '<f4', 'fortran_order': True, 'shape': (4, 17, 3), }",
                     NULL, 4 * 51, 0, MDC_EUNSUPPORTED, "fortran_order is True");
    expect_npy_error("object dtype", "{'descr': '|O', 'fortran_order': False, 'shape': (4, 17, 3), }",
                     NULL, 0, 0, MDC_EUNSUPPORTED, "object array");
    expect_npy_error("bad header", "{'descr': '<f4', 'fortran_order': Maybe, 'shape': (4, 17, 3), }",
                     NULL, 4 * 51, 0, MDC_EFORMAT, "malformed .npy header");
    double *v = calloc(4 * 51, sizeof(double));
    v[2 * 51 + 6 * 3 + 2] = NAN; /* frame 2, l_ankle, z */
    expect_npy_error("NaN", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 17, 3), }", v,
                     4 * 51, 0, MDC_ENUMERIC, "frame 2 joint 6 (l_ankle) z is NaN");
    v[2 * 51 + 6 * 3 + 2] = 0;
    v[3 * 51 + 0] = -INFINITY;
    expect_npy_error("Inf", "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 17, 3), }", v,
                     4 * 51, 0, MDC_ENUMERIC, "frame 3 joint 0 (pelvis) x is Inf");
    free(v);
    /* int dtype, bad magic, unknown rate. */
    bytes_t img = npy_image(1, "{'descr': '<i4', 'fortran_order': False, 'shape': (1, 17, 3), }",
                            (double[51]){0}, 51, "<f4");
    write_bytes(tmp("int.npy"), img.b, img.n);
    free(img.b);
    mdc_read_opts_t o = opts_rate(30);
    mdc_motion_t *m = NULL;
    mdc_error_t err;
    int rc = read_with(tmp("int.npy"), &o, &m, &err);
    T_CHECK(rc == MDC_EUNSUPPORTED && strstr(err.msg, "'<i4' is not a float type"), "int: %s",
            err.msg);
    write_bytes(tmp("magic.npy"), "PK\3\4 not an npy file at all", 28);
    rc = read_with(tmp("magic.npy"), &o, &m, &err);
    T_CHECK(rc == MDC_EFORMAT && strstr(err.msg, "not a NumPy .npy file"), "magic: %s", err.msg);
    img = npy_image(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 17, 3), }",
                    (double[102]){0}, 102, "<f4");
    write_bytes(tmp("norate.npy"), img.b, img.n);
    free(img.b);
    mdc_read_opts_t none = mdc_read_opts_default();
    rc = read_with(tmp("norate.npy"), &none, &m, &err);
    printf("  no rate                    -> %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "unknown rate") && strstr(err.msg, "--rate HZ"),
            "no rate: %s", err.msg);
    T_CHECK(m == NULL, "a motion came back with an error");
}

/* ------------------------------------------------------------------------ .npz ----- */

static void test_npz(void) {
    const int F = 23;
    double *v = random_values(F, 2), *w = random_values(F, 3);
    bytes_t a = npy_image(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (23, 17, 3), }", v,
                          (size_t) F * 51, "<f4");
    bytes_t b = npy_image(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (23, 51), }", w,
                          (size_t) F * 51, "<f8");
    for (int deflate = 0; deflate < 2; deflate++) {
        zmember_t ms[2] = {{"other.npy", b, deflate}, {"poses.npy", a, deflate}};
        bytes_t z = zip_image(ms, 2);
        write_bytes(tmp("x.npz"), z.b, z.n);
        mdc_read_opts_t o = opts_rate(50);
        mdc_motion_t *m = NULL;
        mdc_error_t err;
        int rc = read_with(tmp("x.npz"), &o, &m, &err); /* default: "poses" */
        long bad = rc == MDC_OK ? mismatches(m, v, F) : -1;
        printf("  npz %s (%zu bytes, members other + poses): default member -> %s, %ld differ\n",
               deflate ? "deflated" : "stored", z.n, rc == MDC_OK ? "poses" : err.msg, bad);
        T_CHECK(rc == MDC_OK && bad == 0, "npz default: %s (%ld)", err.msg, bad);
        mdc_motion_free(m), m = NULL;
        o.key = "other";
        rc = read_with(tmp("x.npz"), &o, &m, &err);
        T_CHECK(rc == MDC_OK && mismatches(m, w, F) == 0, "npz --key other: %s", err.msg);
        mdc_motion_free(m), m = NULL;
        o.key = "nope";
        rc = read_with(tmp("x.npz"), &o, &m, &err);
        T_CHECK(rc == MDC_ENOTFOUND && strstr(err.msg, "no member 'nope'") &&
                    strstr(err.msg, "other, poses"),
                "bad key: %s", err.msg);
        /* Corruptions: a flipped data byte (CRC, or deflate error), a cut file. */
        size_t at = 30 + strlen("other.npy") + 60;
        z.b[at] ^= 0x40;
        write_bytes(tmp("crc.npz"), z.b, z.n);
        z.b[at] ^= 0x40;
        o.key = "other";
        rc = read_with(tmp("crc.npz"), &o, &m, &err);
        printf("  corrupt byte (%s)      -> %s: %s\n", deflate ? "deflated" : "stored",
               mdc_status_name(rc), err.msg);
        T_CHECK(rc == MDC_EFORMAT && (strstr(err.msg, "CRC-32 mismatch") ||
                                      strstr(err.msg, "corrupt or truncated deflate")),
                "corrupt: %s", err.msg);
        write_bytes(tmp("cut.npz"), z.b, z.n / 2);
        rc = read_with(tmp("cut.npz"), &o, &m, &err);
        T_CHECK(rc == MDC_EFORMAT && strstr(err.msg, "end-of-directory record not found"), "cut: %s",
                err.msg);
        free(z.b);
    }
    /* Zip bomb: a directory claiming 2 GiB for a member is refused before inflating. */
    {
        zmember_t ms[1] = {{"poses.npy", a, 1}};
        bytes_t z = zip_image(ms, 1);
        size_t cd = z.n - 22 - (46 + strlen("poses.npy"));
        uint32_t big = 0x80000000u;
        memcpy(z.b + cd + 24, &big, 4); /* little-endian host */
        write_bytes(tmp("bomb.npz"), z.b, z.n);
        free(z.b);
        mdc_read_opts_t o = opts_rate(50);
        mdc_motion_t *m = NULL;
        mdc_error_t err;
        int rc = read_with(tmp("bomb.npz"), &o, &m, &err);
        printf("  zip bomb                   -> %s: %s\n", mdc_status_name(rc), err.msg);
        T_CHECK(rc == MDC_ERANGE && strstr(err.msg, "over the 1073741824-byte limit"), "bomb: %s",
                err.msg);
    }
    /* Two members with no known name: refused, listing them. One member: taken. */
    {
        zmember_t ms[2] = {{"a.npy", a, 0}, {"b.npy", b, 1}};
        bytes_t z = zip_image(ms, 2);
        write_bytes(tmp("ab.npz"), z.b, z.n);
        free(z.b);
        mdc_read_opts_t o = opts_rate(50);
        mdc_motion_t *m = NULL;
        mdc_error_t err;
        int rc = read_with(tmp("ab.npz"), &o, &m, &err);
        T_CHECK(rc == MDC_ENOTFOUND && strstr(err.msg, "holds 2 arrays (a, b)") &&
                    strstr(err.msg, "--key NAME"),
                "ab: %s", err.msg);
        zmember_t one[1] = {{"whatever.npy", b, 1}};
        z = zip_image(one, 1);
        write_bytes(tmp("one.npz"), z.b, z.n);
        free(z.b);
        rc = read_with(tmp("one.npz"), &o, &m, &err);
        T_CHECK(rc == MDC_OK && mismatches(m, w, F) == 0, "single member: %s", err.msg);
        mdc_motion_free(m);
    }
    free(a.b), free(b.b), free(v), free(w);
}

/* ---------------------------------------------------------------- JSON and CSV ----- */

/* Writes text to name and reads it with rate; returns status. */
static int read_text(const char *name, const char *text, double rate, mdc_motion_t **m,
                     mdc_error_t *err) {
    write_bytes(tmp(name), text, strlen(text));
    mdc_read_opts_t o = opts_rate(rate);
    return read_with(tmp(name), &o, m, err);
}

static char *frames_text(const double *v, int F, int flat, int joints) {
    size_t cap = (size_t) F * joints * 3 * 32 + 64, n = 0;
    char *s = malloc(cap);
    n += (size_t) snprintf(s + n, cap - n, "[\n");
    for (int f = 0; f < F; f++) {
        n += (size_t) snprintf(s + n, cap - n, "%s[", f ? ",\n " : " ");
        for (int j = 0; j < joints; j++) {
            const double *p = v + ((size_t) f * 17 + j % 17) * 3;
            if (flat)
                n += (size_t) snprintf(s + n, cap - n, "%s%.9g, %.9g, %.9g", j ? ", " : "",
                                       (float) p[0], (float) p[1], (float) p[2]);
            else
                n += (size_t) snprintf(s + n, cap - n, "%s[%.9g, %.9g, %.9g]", j ? ", " : "",
                                       (float) p[0], (float) p[1], (float) p[2]);
        }
        n += (size_t) snprintf(s + n, cap - n, "]");
    }
    snprintf(s + n, cap - n, "\n]\n");
    return s;
}

static void test_json(void) {
    const int F = 9;
    double *v = random_values(F, 4);
    mdc_motion_t *m = NULL;
    mdc_error_t err;
    for (int flat = 0; flat < 2; flat++) {
        char *t = frames_text(v, F, flat, 17);
        int rc = read_text("bare.json", t, 24, &m, &err);
        T_CHECK(rc == MDC_OK && mismatches(m, v, F) == 0 && m->rate == 24, "bare %s: %s",
                flat ? "flat" : "nested", err.msg);
        mdc_motion_free(m), m = NULL;
        size_t L = strlen(t) + 256;
        char *obj = malloc(L);
        snprintf(obj, L, "{\"meta\": {\"model\": \"MotionBERT\", \"x\": [1, null]}, \"fps\": 25, "
                         "\"%s\": %s}",
                 flat ? "poses" : "keypoints_3d", t);
        rc = read_text("obj.json", obj, 0, &m, &err); /* the object's rate, no --rate */
        T_CHECK(rc == MDC_OK && mismatches(m, v, F) == 0 && m->rate == 25, "object: %s", err.msg);
        mdc_motion_free(m), m = NULL;
        free(obj);
        free(t);
    }
    /* The motion object of motion.h still reads, with its own rate (no --rate needed). */
    int rc = read_text("motion.json", "{\"rate\": 50, \"frames\": [[[0,1,2],[0,1,2],[0,1,2],"
                                      "[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2],"
                                      "[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2],[0,1,2]]]}",
                       0, &m, &err);
    T_CHECK(rc == MDC_OK && m->rate == 50 && m->n_frames == 1, "motion object: %s", err.msg);
    mdc_motion_free(m), m = NULL;
    /* Refusals. */
    char *t25 = frames_text(v, 2, 0, 25);
    rc = read_text("j25.json", t25, 30, &m, &err);
    printf("  json 25 joints             -> %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ESHAPE && strstr(err.msg, "has 25 joints per frame, expected 17 (Human3.6M "
                                                "layout)"),
            "json 25: %s", err.msg);
    free(t25);
    char *t = frames_text(v, 3, 0, 17);
    char *nan = strstr(t, ",\n [") + 1; /* frame 1, joint 0, x */
    memcpy(nan + 4, "NaN", 3);
    memset(nan + 7, ' ', (size_t) (strchr(nan + 4, ',') - (nan + 7)));
    rc = read_text("nan.json", t, 30, &m, &err);
    printf("  json NaN                   -> %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ENUMERIC && strstr(err.msg, "frame 1 joint 0 (pelvis) x is NaN") &&
                strstr(err.msg, "line 3"),
            "json NaN: %s", err.msg);
    free(t);
    rc = read_text("empty.json", "[]", 30, &m, &err);
    T_CHECK(rc == MDC_ESHAPE && strstr(err.msg, "empty"), "json empty: %s", err.msg);
    rc = read_text("short.json", "[[[1, 2, 3], [4, 5", 30, &m, &err);
    T_CHECK(rc == MDC_EPARSE && strstr(err.msg, "end of input"), "json truncated: %s", err.msg);
    rc = read_text("2d.json", "[[[1, 2], [3, 4]]]", 30, &m, &err);
    T_CHECK(rc == MDC_ESHAPE && strstr(err.msg, "has 2 values, expected 3"), "json 2d: %s",
            err.msg);
    rc = read_text("nokey.json", "{\"people\": []}", 30, &m, &err);
    T_CHECK(rc == MDC_EPARSE && strstr(err.msg, "\"keypoints_3d\""), "json no key: %s", err.msg);
    t = frames_text(v, 2, 0, 17);
    rc = read_text("norate.json", t, 0, &m, &err);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "unknown rate"), "json no rate: %s", err.msg);
    free(t);
    T_CHECK(m == NULL, "motion returned with an error");
    free(v);
}

static void test_csv(void) {
    const int F = 11;
    double *v = random_values(F, 5);
    size_t cap = (size_t) F * 51 * 20 + 64, n = 0;
    char *s = malloc(cap);
    for (int f = 0; f < F; f++)
        for (int k = 0; k < 51; k++)
            n += (size_t) snprintf(s + n, cap - n, "%.9g%s", (float) v[f * 51 + k],
                                   k < 50 ? ", " : "\r\n");
    mdc_motion_t *m = NULL;
    mdc_error_t err;
    int rc = read_text("h.csv", s, 60, &m, &err);
    T_CHECK(rc == MDC_OK && mismatches(m, v, F) == 0 && m->rate == 60, "headerless: %s", err.msg);
    mdc_motion_free(m), m = NULL;
    /* 25 joints on line 2; NaN; a word. */
    char *l2 = strchr(s, '\n') + 1;
    char bad[4096];
    snprintf(bad, sizeof bad, "%.*s", (int) (l2 - s), s);
    size_t bl = strlen(bad);
    for (int k = 0; k < 75; k++) bl += (size_t) snprintf(bad + bl, sizeof bad - bl, "%s0.5", k ? "," : "");
    rc = read_text("c25.csv", bad, 60, &m, &err);
    printf("  csv 25 joints              -> %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ESHAPE && strstr(err.msg, "line 2") &&
                strstr(err.msg, "has 25 joints per frame, expected 17 (Human3.6M layout"),
            "csv 25: %s", err.msg);
    char *comma = strchr(l2, ',');
    memcpy(l2, "nan", 3);
    memset(l2 + 3, ' ', (size_t) (comma - l2 - 3));
    rc = read_text("cnan.csv", s, 60, &m, &err);
    printf("  csv NaN                    -> %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ENUMERIC && strstr(err.msg, "line 2") &&
                strstr(err.msg, "frame 1 joint 0 (pelvis) x"),
            "csv NaN: %s", err.msg);
    memcpy(l2, "abc", 3);
    rc = read_text("cword.csv", s, 60, &m, &err);
    T_CHECK(rc == MDC_EPARSE && strstr(err.msg, "expected a number, got 'abc"), "csv word: %s",
            err.msg);
    rc = read_text("cnorate.csv", "1,2,3\n", 0, &m, &err);
    T_CHECK(rc == MDC_ESHAPE && strstr(err.msg, "has 1 joints per frame"), "csv 3: %s", err.msg);
    /* The headered format still reads with its own rate. */
    rc = read_text("hdr.csv", "frame,time,a_x,a_y,a_z\n0,0,1,2,3\n1,0.5,1,2,3\n", 0, &m, &err);
    T_CHECK(rc == MDC_OK && m->rate == 2 && m->n_joints == 1, "headered: %s", err.msg);
    mdc_motion_free(m), m = NULL;
    rc = read_text("blank.csv", "\n\n", 60, &m, &err);
    T_CHECK(rc < 0 && m == NULL, "blank csv accepted");
    free(s), free(v);
}

/* ------------------------------------------------------------------------- axes ----- */

static void test_axes_matrices(void) {
    const char *names[3] = {"yup", "zup", "camera"};
    const double p[3] = {1, 2, 3};
    const double want[3][3] = {{1, 2, 3}, {1, 3, -2}, {1, -2, -3}};
    for (int a = 0; a < 3; a++) {
        const double *R = mdc_pose_axes_matrix(a);
        double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
        double orth = 0; /* max |R R^T - I| */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double d = 0;
                for (int k = 0; k < 3; k++) d += R[3 * i + k] * R[3 * j + k];
                orth = fmax(orth, fabs(d - (i == j)));
            }
        double q[3];
        for (int i = 0; i < 3; i++) q[i] = R[3 * i] * p[0] + R[3 * i + 1] * p[1] + R[3 * i + 2] * p[2];
        printf("  %-6s det %+g, |R R^T - I| %g, (1, 2, 3) -> (%g, %g, %g)\n", names[a], det, orth,
               q[0], q[1], q[2]);
        T_CHECK(det == 1 && orth == 0, "%s: det %g orth %g", names[a], det, orth);
        for (int i = 0; i < 3; i++) T_CHECK(q[i] == want[a][i], "%s axis %d: %g != %g", names[a], i, q[i], want[a][i]);
    }
    T_CHECK(mdc_pose_axes_matrix(3) == NULL, "bad enum gave a matrix");
    /* Through the reader: a one-frame camera file with the point at every joint, ground off. */
    double v[51];
    for (int j = 0; j < 17; j++) v[3 * j] = 1, v[3 * j + 1] = 2, v[3 * j + 2] = 3;
    bytes_t img = npy_image(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 17, 3), }", v,
                            51, "<f4");
    write_bytes(tmp("pt.npy"), img.b, img.n);
    free(img.b);
    for (int a = 0; a < 3; a++) {
        mdc_read_opts_t o = opts_rate(30);
        o.axes = a, o.ground = MDC_GROUND_OFF, o.scale = 0.01; /* centimetres */
        mdc_motion_t *m = NULL;
        mdc_error_t err;
        int rc = read_with(tmp("pt.npy"), &o, &m, &err);
        T_CHECK(rc == MDC_OK, "%s", err.msg);
        if (rc < 0) continue;
        for (int i = 0; i < 3; i++)
            T_CLOSE(mdc_motion_at(m, 0, 9)[i], 0.01 * want[a][i], 1e-7);
        mdc_motion_free(m);
    }
}

/* A real clip into a video estimator's camera frame (inverse rotation, camera 3.5 m away,
 * 0.2 m to the side, root 0.9 m below the optical axis), read back with --axes camera: the
 * ground shift and --center must give back the clip, grounded and centred. Also Z-up. */
static void test_real_clip_axes(void) {
    const char *path = t_path(t_shared_dir(), "data/cmu/train/07/07_01.bvh");
    if (!t_file_exists(path)) {
        T_SKIP_CASE("real clip %s absent", path);
        return;
    }
    mdc_motion_t *m = NULL;
    mdc_error_t err = {{0}};
    int rc = mdc_motion_read_rate(path, 0, &m, &err);
    T_CHECK(rc == MDC_OK, "%s", err.msg);
    if (rc < 0) return;
    size_t nv = (size_t) m->n_frames * 51;
    float *cam = malloc(sizeof(float) * nv), *zup = malloc(sizeof(float) * nv);
    const double *Rc = mdc_pose_axes_matrix(MDC_AXES_CAMERA), *Rz = mdc_pose_axes_matrix(MDC_AXES_ZUP);
    const double off[3] = {0.2, 0.9, 3.5};
    for (size_t i = 0; i < nv / 3; i++) {
        const float *p = m->pos + 3 * i;
        for (int r = 0; r < 3; r++) { /* file = R^T ours */
            cam[3 * i + r] = (float) (Rc[r] * p[0] + Rc[3 + r] * p[1] + Rc[6 + r] * p[2] + off[r]);
            zup[3 * i + r] = (float) (Rz[r] * p[0] + Rz[3 + r] * p[1] + Rz[6 + r] * p[2]);
        }
    }
    int64_t shape[3] = {m->n_frames, 17, 3};
    T_CHECK(mdc_npy_write_f32(tmp("cam.npy"), cam, shape, 3, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_npy_write_f32(tmp("zup.npy"), zup, shape, 3, &err) == MDC_OK, "%s", err.msg);
    /* Expected: the clip with the lowest ankle at y = MDC_GROUND_ANKLE_M and the first pelvis
     * at x = z = 0. */
    double lo = INFINITY;
    for (int fr = 0; fr < m->n_frames; fr++)
        lo = fmin(lo, fmin(mdc_motion_at(m, fr, MDC_J_L_ANKLE)[1], mdc_motion_at(m, fr, MDC_J_R_ANKLE)[1]));
    double x0 = mdc_motion_at(m, 0, 0)[0], z0 = mdc_motion_at(m, 0, 0)[2];
    mdc_read_opts_t o = opts_rate(120);
    o.axes = MDC_AXES_CAMERA, o.center = 1;
    mdc_motion_t *back = NULL;
    rc = read_with(tmp("cam.npy"), &o, &back, &err);
    T_CHECK(rc == MDC_OK && back->n_frames == m->n_frames, "camera read: %s", err.msg);
    double worst = 0, lo_back = INFINITY;
    if (rc == MDC_OK) {
        for (size_t i = 0; i < nv; i++) {
            double want =
                m->pos[i] - (i % 3 == 0 ? x0 : i % 3 == 1 ? lo - MDC_GROUND_ANKLE_M : z0);
            worst = fmax(worst, fabs(back->pos[i] - want));
        }
        for (int fr = 0; fr < back->n_frames; fr++)
            lo_back = fmin(lo_back, fmin(mdc_motion_at(back, fr, MDC_J_L_ANKLE)[1],
                                         mdc_motion_at(back, fr, MDC_J_R_ANKLE)[1]));
    }
    /* Facing: the clip walks along +Z in ours, so in the camera frame it walks towards -z
     * (towards the camera) and comes back along +Z. */
    double dz = m->pos[(size_t) (m->n_frames - 1) * 51 + 2] - m->pos[2];
    printf("  CMU 07_01 via camera frame (%d frames): worst error %.3g m, lowest ankle %.3g m "
           "(was %.3f m), walk dz %+.2f m\n",
           m->n_frames, worst, lo_back, lo, dz);
    T_CHECK(worst < 2e-6, "camera round trip worst %g m", worst);
    T_CHECK(fabs(lo_back - MDC_GROUND_ANKLE_M) < 1e-6, "lowest ankle at %g m, expected %g",
            lo_back, MDC_GROUND_ANKLE_M);
    mdc_motion_free(back), back = NULL;
    o = opts_rate(120);
    o.axes = MDC_AXES_ZUP;
    rc = read_with(tmp("zup.npy"), &o, &back, &err);
    long bad = 0;
    if (rc == MDC_OK)
        for (size_t i = 0; i < nv; i++) bad += memcmp(&back->pos[i], &m->pos[i], 4) != 0;
    printf("  CMU 07_01 via Z-up frame: %ld of %zu values differ (bit-exact expected)\n", bad, nv);
    T_CHECK(rc == MDC_OK && bad == 0, "zup: %s, %ld differ", err.msg, bad);
    mdc_motion_free(back);
    free(cam), free(zup);
    mdc_motion_free(m);
}

/* --------------------------------------------------------- options and resampling ----- */

static void test_options(void) {
    const int F = 61; /* 2 s at 30 Hz */
    double *v = random_values(F, 6);
    for (int i = 0; i < F * 51; i++) v[i] *= 0.05; /* small jitter around a pose */
    bytes_t img = npy_image(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (61, 51), }", v,
                            (size_t) F * 51, "<f4");
    write_bytes(tmp("o.npy"), img.b, img.n);
    free(img.b);
    mdc_read_opts_t o = opts_rate(30);
    mdc_motion_t *m = NULL, *s = NULL;
    mdc_error_t err = {{0}};
    int rc = mdc_motion_read_opts(tmp("o.npy"), &o, 50, &m, &err);
    T_CHECK(rc == MDC_OK && m->n_frames == 101 && m->rate == 50, "30 -> 50 Hz: %s (%d frames)",
            err.msg, m ? m->n_frames : -1);
    mdc_motion_free(m), m = NULL;
    o.smooth = 4;
    rc = mdc_motion_read_opts(tmp("o.npy"), &o, 0, &s, &err);
    T_CHECK(rc == MDC_OK, "smooth: %s", err.msg);
    o.smooth = 0;
    rc = mdc_motion_read_opts(tmp("o.npy"), &o, 0, &m, &err);
    if (m && s) {
        double e0 = 0, e1 = 0;
        for (int i = 0; i < F * 51; i++) e0 += v[i] * v[i], e1 += (double) s->pos[i] * s->pos[i];
        printf("  --smooth 4 on 30 Hz white jitter: RMS %.2f mm -> %.2f mm\n",
               1e3 * sqrt(e0 / (F * 51)), 1e3 * sqrt(e1 / (F * 51)));
        T_CHECK(e1 < 0.5 * e0, "smoothing left %.0f %% of the jitter power", 100 * e1 / e0);
    }
    mdc_motion_free(m), m = NULL;
    mdc_motion_free(s), s = NULL;
    o.smooth = 15; /* Nyquist at 30 Hz */
    rc = mdc_motion_read_opts(tmp("o.npy"), &o, 0, &m, &err);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "below half the frame rate"), "smooth 15: %s",
            err.msg);
    /* Units and axes are refused for BVH input. */
    const char *bvh = t_path(t_shared_dir(), "data/cmu/train/07/07_01.bvh");
    o = opts_rate(0);
    o.scale = 0.01;
    rc = mdc_motion_read_opts(bvh, &o, 0, &m, &err);
    T_CHECK(rc == MDC_EINVAL && strstr(err.msg, "skeleton table"), "bvh units: %s", err.msg);
    rc = mdc_motion_read_opts(tmp("o.unknown"), NULL, 0, &m, &err);
    T_CHECK(rc == MDC_EUNSUPPORTED && strstr(err.msg, ".npy or .npz"), "extension: %s", err.msg);
    rc = mdc_motion_read_opts(tmp("missing.npy"), &o, 0, &m, &err);
    T_CHECK(rc == MDC_EIO, "missing file: rc %d %s", rc, err.msg);
    T_CHECK(m == NULL, "motion returned with an error");
    free(v);
}

int main(void) {
    snprintf(tmpdir, sizeof tmpdir, "%s/pose_input_test.%ld", t_build_dir(), (long) getpid());
    if (mkdir(tmpdir, 0755) != 0) {
        printf("cannot create %s\n", tmpdir);
        return 1;
    }
    T_RUN(test_npy_roundtrip);
    T_RUN(test_npy_refusals);
    T_RUN(test_npz);
    T_RUN(test_json);
    T_RUN(test_csv);
    T_RUN(test_axes_matrices);
    T_RUN(test_real_clip_axes);
    T_RUN(test_options);
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0) printf("could not remove %s\n", tmpdir);
    return T_DONE();
}
