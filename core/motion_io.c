/*
 * motion_io.c - the JSON and CSV position codecs of motion.h, and the file helpers the motion
 * modules share (whole-file read, atomic write, text buffer).
 *
 * Design. core/ links no JSON library, so this is a small strict reader for exactly the shape
 * motion.h specifies: {"rate": R, "joints": [names], "frames": [[[x,y,z] x J] x N]}. Keys may
 * come in any order; unknown keys are skipped (their values still have to be valid JSON) so a
 * file can carry extra metadata; duplicate keys, NaN/Infinity, ragged frames and trailing
 * garbage are errors that name line and column. CSV is "frame,time,<joint>_x,_y,_z,...", one
 * row per frame, strictly rectangular; the rate comes from the time column.
 *
 * Numbers are written with the shortest "%.{6..9}g" that reads back as the same float, so
 * JSON -> motion -> JSON is exact and files stay compact. Writers build the text in memory and
 * write it atomically (temp file, fsync, rename): a crash never leaves half a file.
 *
 * Joint names: the container has none. A 17-joint file must list the Human3.6M names in order
 * (a file in another order would silently mean something else); files with other joint counts
 * may name joints freely and are written as j0, j1, ...
 */
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "motion.h"
#include "json_scan.h"
#include "motion_internal.h"
#include "skeleton.h"

#define MAX_JOINTS 4096
#define MAX_VALUES ((size_t) 1 << 30)

/* ====================================================================== file helpers ===== */

int mdc__read_file(const char *path, size_t max_bytes, char **data, size_t *len, mdc_error_t *err) {
    *data = NULL, *len = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return mdc_error_set(err, MDC_EIO, "%s: cannot open: %s", path, strerror(errno));
    char *buf = NULL;
    size_t n = 0, cap = 0;
    int rc = MDC_OK;
    while (1) {
        if (n + 1 >= cap) {
            if (cap > max_bytes) {
                rc = mdc_error_set(err, MDC_ERANGE, "%s: larger than %zu bytes (limit)", path,
                                   max_bytes);
                break;
            }
            size_t nc = cap ? cap * 2 : 1 << 16;
            char *nb = realloc(buf, nc + 1);
            if (!nb) {
                rc = mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", path);
                break;
            }
            buf = nb, cap = nc;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f)) rc = mdc_error_set(err, MDC_EIO, "%s: read error", path);
            break;
        }
    }
    fclose(f);
    if (rc == MDC_OK && n > max_bytes)
        rc = mdc_error_set(err, MDC_ERANGE, "%s: larger than %zu bytes (limit)", path, max_bytes);
    if (rc < 0) {
        free(buf);
        return rc;
    }
    if (!buf) buf = calloc(1, 1);
    if (!buf) return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", path);
    buf[n] = 0;
    *data = buf, *len = n;
    return MDC_OK;
}

int mdc__write_file_atomic(const char *path, const char *data, size_t len, mdc_error_t *err) {
    struct stat st;
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
        /* A device or fifo (/dev/null, /dev/stdout, a pipe): write in place; renaming a
         * temporary file over it would replace the device with a regular file. */
        int fd = open(path, O_WRONLY);
        if (fd < 0) return mdc_error_set(err, MDC_EIO, "%s: cannot open: %s", path, strerror(errno));
        size_t off = 0;
        while (off < len) {
            ssize_t w = write(fd, data + off, len - off);
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0) {
                int e = errno;
                close(fd);
                return mdc_error_set(err, MDC_EIO, "%s: write failed: %s", path, strerror(e));
            }
            off += (size_t) w;
        }
        close(fd);
        return MDC_OK;
    }
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long) getpid()) >= (int) sizeof tmp)
        return mdc_error_set(err, MDC_EINVAL, "%s: path too long", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return mdc_error_set(err, MDC_EIO, "%s: cannot create: %s", tmp, strerror(errno));
    size_t off = 0;
    while (off < len) {
        ssize_t w = write(fd, data + off, len - off);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            int e = errno;
            close(fd), unlink(tmp);
            return mdc_error_set(err, MDC_EIO, "%s: write failed: %s", path, strerror(e));
        }
        off += (size_t) w;
    }
    if (fsync(fd) != 0 || close(fd) != 0) {
        int e = errno;
        unlink(tmp);
        return mdc_error_set(err, MDC_EIO, "%s: fsync/close failed: %s", path, strerror(e));
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        unlink(tmp);
        return mdc_error_set(err, MDC_EIO, "%s: rename failed: %s", path, strerror(e));
    }
    return MDC_OK;
}

static void sbuf_reserve(mdc__sbuf_t *b, size_t extra) {
    if (b->failed || b->n + extra + 1 <= b->cap) return;
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->n + extra + 1) cap *= 2;
    char *ns = realloc(b->s, cap);
    if (!ns) {
        b->failed = 1;
        return;
    }
    b->s = ns, b->cap = cap;
}

void mdc__sbuf_printf(mdc__sbuf_t *b, const char *fmt, ...) {
    if (b->failed) return;
    va_list ap;
    va_start(ap, fmt);
    char tmp[256];
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0) {
        b->failed = 1;
        return;
    }
    sbuf_reserve(b, (size_t) n);
    if (b->failed) return;
    if ((size_t) n < sizeof tmp) {
        memcpy(b->s + b->n, tmp, (size_t) n + 1);
    } else {
        va_start(ap, fmt);
        vsnprintf(b->s + b->n, (size_t) n + 1, fmt, ap);
        va_end(ap);
    }
    b->n += (size_t) n;
}

void mdc__sbuf_puts(mdc__sbuf_t *b, const char *s) {
    size_t n = strlen(s);
    sbuf_reserve(b, n);
    if (b->failed) return;
    memcpy(b->s + b->n, s, n + 1);
    b->n += n;
}

void mdc__sbuf_float(mdc__sbuf_t *b, float v) {
    char tmp[32];
    for (int prec = 6; prec <= 9; prec++) {
        snprintf(tmp, sizeof tmp, "%.*g", prec, (double) v);
        if (strtof(tmp, NULL) == v) break;
    }
    if (!strcmp(tmp, "-0")) strcpy(tmp, "0"); /* sign of zero carries no meaning here */
    mdc__sbuf_puts(b, tmp);
}

/* Name of joint j in files. */
static void joint_name(int n_joints, int j, char *buf, size_t cap) {
    if (n_joints == MDC_H36M_JOINTS)
        snprintf(buf, cap, "%s", mdc_h36m_names[j]);
    else
        snprintf(buf, cap, "j%d", j);
}

/* ============================================================================= JSON ===== */

typedef struct jreader {
    const char *s, *p, *end;
    mdc_error_t *err;
} jreader_t;

static int jerr(jreader_t *r, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int jerr(jreader_t *r, int status, const char *fmt, ...) {
    if (r->err) {
        char msg[400], got[24];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        int line, col;
        mdc__json_where(r->s, r->p, r->end, &line, &col, got, sizeof got);
        size_t k = strlen(got);
        mdc_error_set(r->err, status, "json line %d col %d: %s, got %s%s%s", line, col, msg,
                      k ? "'" : "end of input", got, k ? "'" : "");
    }
    return status;
}

static void jspace(jreader_t *r) { r->p = mdc__json_ws(r->p, r->end); }

static int jexpect(jreader_t *r, char c, const char *what) {
    jspace(r);
    if (r->p >= r->end || *r->p != c) return jerr(r, MDC_EPARSE, "expected '%c' %s", c, what);
    r->p++;
    return 0;
}

/* Strict JSON number -> finite double (core/json_scan.h). */
static int jnumber(jreader_t *r, double *out, const char *what) {
    jspace(r);
    double v = 0;
    const char *q = r->p;
    switch (mdc__json_number(r->p, r->end, &v, &q)) {
    case MDC__JSON_NONFINITE:
        return jerr(r, MDC_ENUMERIC, "%s: NaN/Infinity are refused", what);
    case MDC__JSON_NODIGIT:
        return jerr(r, MDC_EPARSE, "expected a number for %s", what);
    case MDC__JSON_NOFRAC:
        return jerr(r, MDC_EPARSE, "expected digits after '.' in %s", what);
    case MDC__JSON_NOEXP:
        return jerr(r, MDC_EPARSE, "expected an exponent in %s", what);
    case MDC__JSON_TOOLONG:
        return jerr(r, MDC_EPARSE, "number too long for %s", what);
    default:
        break;
    }
    if (!isfinite(v)) return jerr(r, MDC_ENUMERIC, "%s: number out of range", what);
    r->p = q;
    *out = v;
    return 0;
}

/* String into buf (escapes decoded; \u to UTF-8). cap includes the NUL. */
static int jstring(jreader_t *r, char *buf, size_t cap, const char *what) {
    jspace(r);
    if (r->p >= r->end || *r->p != '"')
        return jerr(r, MDC_EPARSE, "expected a string for %s", what);
    r->p++;
    size_t n = 0;
    while (1) {
        if (r->p >= r->end) return jerr(r, MDC_EPARSE, "unterminated string in %s", what);
        unsigned char c = (unsigned char) *r->p;
        if (c == '"') {
            r->p++;
            break;
        }
        if (c < 0x20) return jerr(r, MDC_EPARSE, "control character in string (%s)", what);
        unsigned cp = c;
        r->p++;
        if (c == '\\') {
            if (r->p >= r->end) return jerr(r, MDC_EPARSE, "unterminated escape in %s", what);
            char e = *r->p++;
            switch (e) {
            case '"':
                cp = '"';
                break;
            case '\\':
                cp = '\\';
                break;
            case '/':
                cp = '/';
                break;
            case 'b':
                cp = '\b';
                break;
            case 'f':
                cp = '\f';
                break;
            case 'n':
                cp = '\n';
                break;
            case 'r':
                cp = '\r';
                break;
            case 't':
                cp = '\t';
                break;
            case 'u':
                cp = 0;
                for (int k = 0; k < 4; k++) {
                    if (r->p >= r->end || !isxdigit((unsigned char) *r->p))
                        return jerr(r, MDC_EPARSE, "bad \\u escape in %s", what);
                    char h = *r->p++;
                    cp = cp * 16 +
                         (unsigned) (isdigit((unsigned char) h) ? h - '0' : (h | 0x20) - 'a' + 10);
                }
                /* A NUL would end the C string here and silently shorten the value. */
                if (cp == 0)
                    return jerr(r, MDC_EPARSE, "\\u0000 (U+0000) is not allowed in a string (%s)",
                                what);
                break;
            default:
                r->p--;
                return jerr(r, MDC_EPARSE, "bad escape in %s", what);
            }
        }
        char enc[4];
        int k = 0;
        if (cp < 0x80 || c != '\\')
            enc[k++] = (char) cp;
        else if (cp < 0x800)
            enc[k++] = (char) (0xC0 | (cp >> 6)), enc[k++] = (char) (0x80 | (cp & 0x3F));
        else
            enc[k++] = (char) (0xE0 | (cp >> 12)), enc[k++] = (char) (0x80 | ((cp >> 6) & 0x3F)),
            enc[k++] = (char) (0x80 | (cp & 0x3F));
        for (int i = 0; i < k; i++) {
            if (n + 1 >= cap)
                return jerr(r, MDC_EPARSE, "string too long for %s (max %zu bytes)", what, cap - 1);
            buf[n++] = enc[i];
        }
    }
    buf[n] = 0;
    return 0;
}

/* Skips any JSON value (for unknown keys), nesting capped. */
static int jskip(jreader_t *r, int depth) {
    char tmp[1024];
    double d;
    if (depth > 64) return jerr(r, MDC_EPARSE, "nesting deeper than 64");
    jspace(r);
    if (r->p >= r->end) return jerr(r, MDC_EPARSE, "expected a value");
    char c = *r->p;
    if (c == '"') {
        /* Long strings: skip without storing. */
        r->p++;
        while (r->p < r->end && *r->p != '"') {
            if ((unsigned char) *r->p < 0x20)
                return jerr(r, MDC_EPARSE, "control character in string");
            if (*r->p == '\\') r->p++;
            r->p++;
        }
        if (r->p >= r->end) return jerr(r, MDC_EPARSE, "unterminated string");
        r->p++;
        return 0;
    }
    if (c == '{' || c == '[') {
        char close = c == '{' ? '}' : ']';
        r->p++;
        jspace(r);
        if (r->p < r->end && *r->p == close) {
            r->p++;
            return 0;
        }
        while (1) {
            int rc;
            if (c == '{') {
                if ((rc = jstring(r, tmp, sizeof tmp, "a key")) < 0) return rc;
                if ((rc = jexpect(r, ':', "after a key")) < 0) return rc;
            }
            if ((rc = jskip(r, depth + 1)) < 0) return rc;
            jspace(r);
            if (r->p < r->end && *r->p == ',') {
                r->p++;
                continue;
            }
            if (r->p < r->end && *r->p == close) {
                r->p++;
                return 0;
            }
            return jerr(r, MDC_EPARSE, "expected ',' or '%c'", close);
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
    return jnumber(r, &d, "a value");
}

int mdc_motion_parse_json(const char *text, size_t len, mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "json: no output pointer");
    *out = NULL;
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "json: no text");
    jreader_t R = {text, text, text + len, err}, *r = &R;
    double rate = 0;
    int have_rate = 0, have_frames = 0, n_names = -1, J = -1, rc = 0;
    long N = 0;
    float *vals = NULL;
    size_t n_vals = 0, cap_vals = 0;
    char(*names)[64] = calloc(MAX_JOINTS, sizeof *names);
    if (!names) return mdc_error_set(err, MDC_ENOMEM, "json: out of memory");
    if ((rc = jexpect(r, '{', "at the start (a motion object)")) < 0) goto done;
    jspace(r);
    if (r->p < r->end && *r->p == '}') {
        rc = jerr(r, MDC_EPARSE, "expected \"rate\" and \"frames\"");
        goto done;
    }
    while (1) {
        char key[64];
        if ((rc = jstring(r, key, sizeof key, "a key")) < 0) goto done;
        if ((rc = jexpect(r, ':', "after a key")) < 0) goto done;
        if (!strcmp(key, "rate")) {
            if (have_rate) {
                rc = jerr(r, MDC_EPARSE, "duplicate key \"rate\"");
                goto done;
            }
            if ((rc = jnumber(r, &rate, "\"rate\"")) < 0) goto done;
            if (!(rate > 0 && rate <= 10000)) {
                rc = jerr(r, MDC_ERANGE, "\"rate\" %g Hz is outside (0, 10000]", rate);
                goto done;
            }
            have_rate = 1;
        } else if (!strcmp(key, "joints")) {
            if (n_names >= 0) {
                rc = jerr(r, MDC_EPARSE, "duplicate key \"joints\"");
                goto done;
            }
            if ((rc = jexpect(r, '[', "to open \"joints\"")) < 0) goto done;
            n_names = 0;
            jspace(r);
            if (r->p < r->end && *r->p == ']')
                r->p++;
            else
                while (1) {
                    if (n_names >= MAX_JOINTS) {
                        rc = jerr(r, MDC_ERANGE, "more than %d joints", MAX_JOINTS);
                        goto done;
                    }
                    if ((rc = jstring(r, names[n_names], 64, "a joint name")) < 0) goto done;
                    n_names++;
                    jspace(r);
                    if (r->p < r->end && *r->p == ',') {
                        r->p++;
                        continue;
                    }
                    if ((rc = jexpect(r, ']', "or ',' in \"joints\"")) < 0) goto done;
                    break;
                }
        } else if (!strcmp(key, "frames")) {
            if (have_frames) {
                rc = jerr(r, MDC_EPARSE, "duplicate key \"frames\"");
                goto done;
            }
            have_frames = 1;
            if ((rc = jexpect(r, '[', "to open \"frames\"")) < 0) goto done;
            jspace(r);
            if (r->p < r->end && *r->p == ']') {
                rc = jerr(r, MDC_EPARSE, "\"frames\" is empty: expected at least one frame");
                goto done;
            }
            while (1) { /* one frame */
                char what[64];
                snprintf(what, sizeof what, "to open frame %ld", N);
                if ((rc = jexpect(r, '[', what)) < 0) goto done;
                int j = 0;
                while (1) { /* one joint */
                    if (J >= 0 && j >= J) {
                        rc = jerr(r, MDC_ESHAPE, "frame %ld has more than %d joints", N, J);
                        goto done;
                    }
                    if (j >= MAX_JOINTS) {
                        rc = jerr(r, MDC_ERANGE, "more than %d joints", MAX_JOINTS);
                        goto done;
                    }
                    snprintf(what, sizeof what, "to open joint %d of frame %ld", j, N);
                    if ((rc = jexpect(r, '[', what)) < 0) goto done;
                    if (n_vals + 3 > cap_vals) {
                        if (n_vals + 3 > MAX_VALUES) {
                            rc = jerr(r, MDC_ERANGE, "more than %zu values", MAX_VALUES);
                            goto done;
                        }
                        size_t nc = cap_vals ? cap_vals * 2 : 3 * 17 * 64;
                        float *nv = realloc(vals, nc * sizeof *nv);
                        if (!nv) {
                            rc = jerr(r, MDC_ENOMEM, "out of memory");
                            goto done;
                        }
                        vals = nv, cap_vals = nc;
                    }
                    for (int a = 0; a < 3; a++) {
                        double v;
                        snprintf(what, sizeof what, "frame %ld joint %d %c", N, j, "xyz"[a]);
                        if (a > 0 && (rc = jexpect(r, ',', "between x, y and z")) < 0) goto done;
                        if ((rc = jnumber(r, &v, what)) < 0) goto done;
                        if (fabs(v) > 3.4e38) {
                            rc = jerr(r, MDC_ERANGE, "%s does not fit a float", what);
                            goto done;
                        }
                        vals[n_vals++] = (float) v;
                    }
                    snprintf(what, sizeof what, "after z of joint %d in frame %ld ([x, y, z])", j,
                             N);
                    if ((rc = jexpect(r, ']', what)) < 0) goto done;
                    j++;
                    jspace(r);
                    if (r->p < r->end && *r->p == ',') {
                        r->p++;
                        continue;
                    }
                    if (r->p < r->end && *r->p == ']') {
                        r->p++;
                        break;
                    }
                    rc = jerr(r, MDC_EPARSE, "expected ',' or ']' after joint %d of frame %ld",
                              j - 1, N);
                    goto done;
                }
                if (J < 0)
                    J = j;
                else if (j != J) {
                    rc = jerr(r, MDC_ESHAPE, "frame %ld has %d joints, frame 0 has %d", N, j, J);
                    goto done;
                }
                N++;
                if (N > 10000000) {
                    rc = jerr(r, MDC_ERANGE, "more than 10000000 frames");
                    goto done;
                }
                jspace(r);
                if (r->p < r->end && *r->p == ',') {
                    r->p++;
                    continue;
                }
                if ((rc = jexpect(r, ']', "or ',' after a frame")) < 0) goto done;
                break;
            }
        } else {
            if ((rc = jskip(r, 1)) < 0) goto done; /* unknown key: forward compatible */
        }
        jspace(r);
        if (r->p < r->end && *r->p == ',') {
            r->p++;
            continue;
        }
        if ((rc = jexpect(r, '}', "or ',' in the motion object")) < 0) goto done;
        break;
    }
    jspace(r);
    if (r->p < r->end) {
        rc = jerr(r, MDC_EPARSE, "expected end of input after the motion object");
        goto done;
    }
    if (!have_rate || !have_frames) {
        rc = mdc_error_set(err, MDC_EPARSE, "json: missing key \"%s\"",
                           have_rate ? "frames" : "rate");
        goto done;
    }
    if (n_names >= 0 && n_names != J) {
        rc = mdc_error_set(err, MDC_ESHAPE, "json: \"joints\" names %d joints but frames have %d",
                           n_names, J);
        goto done;
    }
    if (n_names == MDC_H36M_JOINTS)
        for (int j = 0; j < J; j++)
            if (strcmp(names[j], mdc_h36m_names[j])) {
                rc =
                    mdc_error_set(err, MDC_EFORMAT,
                                  "json: joints[%d] is '%s', expected '%s' (17-joint files use the "
                                  "Human3.6M order of skeleton.h)",
                                  j, names[j], mdc_h36m_names[j]);
                goto done;
            }
    mdc_motion_t *m = mdc_motion_new((int) N, J, rate);
    if (!m) {
        rc = mdc_error_set(err, MDC_ENOMEM, "json: out of memory for %ld frames", N);
        goto done;
    }
    memcpy(m->pos, vals, n_vals * sizeof *vals);
    *out = m;
done:
    free(vals);
    free(names);
    return rc;
}

int mdc_motion_write_json(const mdc_motion_t *m, const char *path, mdc_error_t *err) {
    int rc = mdc_motion_check_finite(m, err);
    if (rc < 0) return rc;
    mdc__sbuf_t b = {0};
    char name[32];
    mdc__sbuf_printf(&b, "{\n  \"rate\": %.17g,\n  \"joints\": [", m->rate);
    for (int j = 0; j < m->n_joints; j++) {
        joint_name(m->n_joints, j, name, sizeof name);
        mdc__sbuf_printf(&b, "%s\"%s\"", j ? ", " : "", name);
    }
    mdc__sbuf_puts(&b, "],\n  \"frames\": [\n");
    for (int f = 0; f < m->n_frames; f++) {
        mdc__sbuf_puts(&b, "    [");
        for (int j = 0; j < m->n_joints; j++) {
            const float *p = mdc_motion_at(m, f, j);
            mdc__sbuf_puts(&b, j ? ", [" : "[");
            for (int a = 0; a < 3; a++) {
                if (a) mdc__sbuf_puts(&b, ", ");
                mdc__sbuf_float(&b, p[a]);
            }
            mdc__sbuf_puts(&b, "]");
        }
        mdc__sbuf_puts(&b, f + 1 < m->n_frames ? "],\n" : "]\n");
    }
    mdc__sbuf_puts(&b, "  ]\n}\n");
    if (b.failed)
        rc = mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", path);
    else
        rc = mdc__write_file_atomic(path, b.s, b.n, err);
    free(b.s);
    return rc;
}

/* ============================================================================== CSV ===== */

/* Next comma-separated field of the line [p, end); sets *fs and *fn; returns the position after. */
static const char *csv_field(const char *p, const char *end, const char **fs, size_t *fn) {
    const char *q = p;
    while (q < end && *q != ',') q++;
    const char *e = q;
    while (e > p && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) e--;
    while (p < e && (*p == ' ' || *p == '\t')) p++;
    *fs = p, *fn = (size_t) (e - p);
    return q;
}

static int csv_number(const char *s, size_t n, double *out, int *nonfinite) {
    char buf[64];
    *nonfinite = 0;
    if (n == 0 || n >= sizeof buf) return -1;
    memcpy(buf, s, n);
    buf[n] = 0;
    for (size_t i = 0; i < n; i++)
        if (!(isdigit((unsigned char) buf[i]) || strchr("+-.eE", buf[i]))) {
            const char *t = buf + (buf[0] == '-' || buf[0] == '+');
            if (!strncasecmp(t, "nan", 3) || !strncasecmp(t, "inf", 3)) *nonfinite = 1;
            return -1;
        }
    char *e = NULL;
    double v = strtod(buf, &e);
    if (*e) return -1;
    if (!isfinite(v)) {
        *nonfinite = 1;
        return -1;
    }
    *out = v;
    return 0;
}

int mdc_motion_parse_csv(const char *text, size_t len, mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "csv: no output pointer");
    *out = NULL;
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "csv: no text");
    const char *p = text, *end = text + len;
    if (len >= 3 && (unsigned char) p[0] == 0xEF && (unsigned char) p[1] == 0xBB &&
        (unsigned char) p[2] == 0xBF)
        p += 3;
    /* Header. */
    const char *le = memchr(p, '\n', (size_t) (end - p));
    if (!le) le = end;
    const char *fs;
    size_t fn;
    int nf = 0, rc = 0, J = 0, line = 1;
    char(*names)[64] = calloc(MAX_JOINTS, sizeof *names);
    float *vals = NULL;
    double *times = NULL;
    size_t cap = 0;
    long N = 0;
    if (!names) return mdc_error_set(err, MDC_ENOMEM, "csv: out of memory");
    for (const char *q = p; q <= le; nf++) {
        q = csv_field(q, le, &fs, &fn);
        char f[80];
        snprintf(f, sizeof f, "%.*s", (int) (fn < 70 ? fn : 70), fs);
        if (nf == 0 || nf == 1) {
            if (strcmp(f, nf ? "time" : "frame")) {
                rc = mdc_error_set(err, MDC_EPARSE, "csv line 1 field %d: expected '%s', got '%s'",
                                   nf + 1, nf ? "time" : "frame", f);
                goto done;
            }
        } else {
            int a = (nf - 2) % 3, j = (nf - 2) / 3;
            size_t L = strlen(f);
            char want[3] = {'_', (char) ('x' + a), 0};
            if (j >= MAX_JOINTS || L < 3 || strcmp(f + L - 2, want) || L - 2 >= 64) {
                rc = mdc_error_set(
                    err, MDC_EPARSE,
                    "csv line 1 field %d: expected a column named <joint>%s, got '%s'", nf + 1,
                    want, f);
                goto done;
            }
            if (a == 0) {
                memcpy(names[j], f, L - 2);
                names[j][L - 2] = 0;
                J = j + 1;
            } else if (strncmp(f, names[j], L - 2) || names[j][L - 2]) {
                rc =
                    mdc_error_set(err, MDC_EPARSE, "csv line 1 field %d: expected '%s%s', got '%s'",
                                  nf + 1, names[j], want, f);
                goto done;
            }
        }
        if (q >= le) {
            nf++;
            break;
        }
        q++;
    }
    if (nf < 5 || (nf - 2) % 3) {
        rc = mdc_error_set(
            err, MDC_EPARSE,
            "csv line 1: expected frame,time and x,y,z columns per joint, got %d columns", nf);
        goto done;
    }
    if (J == MDC_H36M_JOINTS)
        for (int j = 0; j < J; j++)
            if (strcmp(names[j], mdc_h36m_names[j])) {
                rc =
                    mdc_error_set(err, MDC_EFORMAT,
                                  "csv line 1: joint %d is '%s', expected '%s' (17-joint files use "
                                  "the Human3.6M order of skeleton.h)",
                                  j, names[j], mdc_h36m_names[j]);
                goto done;
            }
    /* Rows. */
    p = le < end ? le + 1 : end;
    while (p < end) {
        line++;
        le = memchr(p, '\n', (size_t) (end - p));
        if (!le) le = end;
        const char *q = p;
        int blank = 1;
        for (const char *c = p; c < le; c++)
            if (!isspace((unsigned char) *c)) blank = 0;
        if (blank) {
            p = le < end ? le + 1 : end;
            continue;
        }
        if ((size_t) (N + 1) * J * 3 > MAX_VALUES || N >= 10000000) {
            rc = mdc_error_set(err, MDC_ERANGE, "csv line %d: too many rows", line);
            goto done;
        }
        if ((size_t) N >= cap) {
            size_t nc = cap ? cap * 2 : 256;
            float *nv = realloc(vals, nc * J * 3 * sizeof *nv);
            if (nv) vals = nv;
            double *nt = nv ? realloc(times, nc * sizeof *nt) : NULL;
            if (!nv || !nt) {
                rc = mdc_error_set(err, MDC_ENOMEM, "csv: out of memory");
                goto done;
            }
            times = nt, cap = nc;
        }
        int k = 0;
        for (; q <= le; k++) {
            q = csv_field(q, le, &fs, &fn);
            if (k >= nf) {
                rc = mdc_error_set(err, MDC_ESHAPE, "csv line %d: more than the header's %d fields",
                                   line, nf);
                goto done;
            }
            double v;
            int nonfinite = 0;
            if (csv_number(fs, fn, &v, &nonfinite) < 0) {
                char col[80];
                if (k < 2)
                    snprintf(col, sizeof col, "%s", k ? "time" : "frame");
                else
                    snprintf(col, sizeof col, "%s_%c", names[(k - 2) / 3], "xyz"[(k - 2) % 3]);
                rc = mdc_error_set(err, nonfinite ? MDC_ENUMERIC : MDC_EPARSE,
                                   "csv line %d field %d (%s): %s, got '%.*s'", line, k + 1, col,
                                   nonfinite ? "non-finite number (NaN/inf are refused)"
                                             : "expected a number",
                                   (int) (fn < 40 ? fn : 40), fs);
                goto done;
            }
            if (k == 0 && v != (double) N) {
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "csv line %d field 1 (frame): expected %ld, got %.*s", line, N,
                                   (int) (fn < 40 ? fn : 40), fs);
                goto done;
            }
            if (k == 1) times[N] = v;
            if (k >= 2) {
                if (fabs(v) > 3.4e38) {
                    rc = mdc_error_set(err, MDC_ERANGE,
                                       "csv line %d field %d: value does not fit a float", line,
                                       k + 1);
                    goto done;
                }
                vals[(size_t) N * J * 3 + (k - 2)] = (float) v;
            }
            if (q >= le) {
                k++;
                break;
            }
            q++;
        }
        if (k != nf) {
            rc = mdc_error_set(err, MDC_ESHAPE, "csv line %d: %d fields, the header has %d", line,
                               k, nf);
            goto done;
        }
        N++;
        p = le < end ? le + 1 : end;
    }
    if (N == 0) {
        rc = mdc_error_set(err, MDC_EPARSE, "csv: no data rows after the header");
        goto done;
    }
    /* Rate from the time column: mean step, snapped to 1e-6 Hz, then every row checked. */
    double rate = 50.0;
    if (N > 1) {
        double span = times[N - 1] - times[0];
        if (!(span > 0)) {
            rc = mdc_error_set(err, MDC_EPARSE, "csv: the time column does not increase");
            goto done;
        }
        rate = (N - 1) / span;
        double snapped = floor(rate * 1e6 + 0.5) / 1e6;
        if (fabs(snapped - rate) <= 1e-7 * rate) rate = snapped;
        if (!(rate > 0 && rate <= 10000)) {
            rc = mdc_error_set(err, MDC_ERANGE,
                               "csv: time column gives a rate of %g Hz, outside (0, 10000]", rate);
            goto done;
        }
        for (long f = 0; f < N; f++) {
            double want = times[0] + f / rate;
            if (fabs(times[f] - want) > 1e-4 / rate + 1e-6 * fabs(want)) {
                rc = mdc_error_set(
                    err, MDC_EPARSE,
                    "csv line %ld: time %.9g is not on the %.6g Hz grid (expected %.9g); "
                    "resample irregular data first",
                    f + 2, times[f], rate, want);
                goto done;
            }
        }
    }
    mdc_motion_t *m = mdc_motion_new((int) N, J, rate);
    if (!m) {
        rc = mdc_error_set(err, MDC_ENOMEM, "csv: out of memory");
        goto done;
    }
    memcpy(m->pos, vals, (size_t) N * J * 3 * sizeof(float));
    *out = m;
done:
    free(names);
    free(vals);
    free(times);
    return rc;
}

int mdc_motion_write_csv(const mdc_motion_t *m, const char *path, mdc_error_t *err) {
    int rc = mdc_motion_check_finite(m, err);
    if (rc < 0) return rc;
    mdc__sbuf_t b = {0};
    char name[32];
    mdc__sbuf_puts(&b, "frame,time");
    for (int j = 0; j < m->n_joints; j++) {
        joint_name(m->n_joints, j, name, sizeof name);
        mdc__sbuf_printf(&b, ",%s_x,%s_y,%s_z", name, name, name);
    }
    mdc__sbuf_puts(&b, "\n");
    for (int f = 0; f < m->n_frames; f++) {
        mdc__sbuf_printf(&b, "%d,%.10g", f, f / m->rate);
        for (int j = 0; j < m->n_joints; j++) {
            const float *p = mdc_motion_at(m, f, j);
            for (int a = 0; a < 3; a++) {
                mdc__sbuf_puts(&b, ",");
                mdc__sbuf_float(&b, p[a]);
            }
        }
        mdc__sbuf_puts(&b, "\n");
    }
    if (b.failed)
        rc = mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", path);
    else
        rc = mdc__write_file_atomic(path, b.s, b.n, err);
    free(b.s);
    return rc;
}
