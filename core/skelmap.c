/*
 * skelmap.c - mapping tables from BVH skeletons to the 17-joint layout (see skelmap.h), and
 * mdc_bvh_to_motion, which ties BVH forward kinematics to a table.
 *
 * Design. A table is a line-oriented text file ("keyword args...", '#' comments), parsed
 * strictly: unknown keywords, missing or repeated joints, bad numbers and improper axes are
 * errors naming the line. The built-in tables are the very same text compiled in
 * (skelmap_builtin.c), parsed once on first use under pthread_once, so users see exactly the
 * table the program uses and can copy it to make their own.
 *
 * Applying a table needs world positions, and world rotations only for `offset` rules (a point
 * fixed in a joint's local frame, like a head top 17 cm above the skull base). Scale and axes
 * are applied last, so offsets are written in the file's own units and axes.
 */
#include "skelmap.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "motion_internal.h"

extern const char *const mdc__skelmap_builtin_texts[];
extern const int mdc__skelmap_builtin_n;

/* ========================================================================== parsing ===== */

#define MAX_WORDS 16

typedef struct line_words {
    int n;
    char w[MAX_WORDS][MDC_BVH_NAME_MAX];
} line_words_t;

/* Splits one line into words; '#' starts a comment. -1 when a word or the count is too big. */
static int split_line(const char *s, size_t n, line_words_t *lw, const char **bad) {
    lw->n = 0;
    size_t i = 0;
    while (i < n) {
        while (i < n && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) i++;
        if (i >= n || s[i] == '#') break;
        size_t b = i;
        while (i < n && s[i] != ' ' && s[i] != '\t' && s[i] != '\r' && s[i] != '#') i++;
        if (lw->n >= MAX_WORDS || i - b >= MDC_BVH_NAME_MAX) {
            *bad = s + b;
            return -1;
        }
        memcpy(lw->w[lw->n], s + b, i - b);
        lw->w[lw->n][i - b] = 0;
        lw->n++;
    }
    return 0;
}

static int parse_num(const char *w, double *out) {
    char *end = NULL;
    errno = 0;
    double v = strtod(w, &end);
    if (!*w || *end || errno || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

static int parse_axis(const char *w, int *out) {
    int sign = 1;
    if (*w == '-')
        sign = -1, w++;
    else if (*w == '+')
        w++;
    if (strlen(w) != 1) return -1;
    char c = (char) (*w | 0x20);
    if (c < 'x' || c > 'z') return -1;
    *out = sign * (c - 'x' + 1);
    return 0;
}

int mdc_skelmap_parse(const char *text, size_t len, const char *source, mdc_skelmap_t **out,
                      mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "skelmap: no output pointer");
    *out = NULL;
    if (!source) source = "skelmap";
    if (!text && len) return mdc_error_set(err, MDC_EINVAL, "%s: no text", source);
    if (len > MDC_SKELMAP_MAX_TEXT)
        return mdc_error_set(err, MDC_ERANGE, "%s: table larger than %d bytes", source,
                             MDC_SKELMAP_MAX_TEXT);
    mdc_skelmap_t *m = calloc(1, sizeof *m);
    line_words_t *lw = malloc(sizeof *lw);
    if (!m || !lw) {
        free(m), free(lw);
        return mdc_error_set(err, MDC_ENOMEM, "%s: out of memory", source);
    }
    m->scale = 1.0;
    m->translation = MDC_BVH_TRANSLATION_REPLACE;
    m->axes[0] = 1, m->axes[1] = 2, m->axes[2] = 3;
    int defined[MDC_H36M_JOINTS] = {0};
    int rc = MDC_OK, line = 0;
    size_t i = 0;
    while (i < len && rc == MDC_OK) {
        size_t b = i;
        while (i < len && text[i] != '\n') i++;
        line++;
        const char *bad = NULL;
        if (memchr(text + b, 0, i - b)) {
            rc = mdc_error_set(err, MDC_EPARSE, "%s line %d: NUL byte in the table", source, line);
            break;
        }
        if (split_line(text + b, i - b, lw, &bad) < 0) {
            rc = mdc_error_set(err, MDC_EPARSE, "%s line %d: word too long or more than %d words",
                               source, line, MAX_WORDS);
            break;
        }
        if (i < len) i++; /* the '\n' */
        if (lw->n == 0) continue;
        const char *kw = lw->w[0];
        int na = lw->n - 1;
        int h = mdc_h36m_joint_index(kw);
        if (!strcmp(kw, "name") || !strcmp(kw, "describe")) {
            if (na < 1) {
                rc = mdc_error_set(err, MDC_EPARSE, "%s line %d: '%s' needs a value", source, line,
                                   kw);
                break;
            }
            if (!strcmp(kw, "name")) {
                if (na != 1 || strlen(lw->w[1]) >= sizeof m->name) {
                    rc = mdc_error_set(err, MDC_EPARSE,
                                       "%s line %d: name must be one word of at most %zu bytes",
                                       source, line, sizeof m->name - 1);
                    break;
                }
                strcpy(m->name, lw->w[1]);
            } else {
                /* The rest of the line, as written (comment stripped). */
                m->describe[0] = 0;
                for (int k = 1; k <= na; k++) {
                    size_t used = strlen(m->describe);
                    snprintf(m->describe + used, sizeof m->describe - used, "%s%s",
                             k > 1 ? " " : "", lw->w[k]);
                }
            }
        } else if (!strcmp(kw, "scale")) {
            if (na != 1 || parse_num(lw->w[1], &m->scale) < 0 || !(m->scale > 0)) {
                rc = mdc_error_set(
                    err, MDC_EPARSE,
                    "%s line %d: scale needs one positive number (file units -> metres)", source,
                    line);
                break;
            }
        } else if (!strcmp(kw, "drop")) {
            double d = 0;
            if (na != 1 || parse_num(lw->w[1], &d) < 0 || d < 0 || d > 1e6 || d != floor(d)) {
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "%s line %d: drop needs a whole number of frames >= 0", source,
                                   line);
                break;
            }
            m->drop_frames = (int) d;
        } else if (!strcmp(kw, "translation")) {
            if (na == 1 && !strcmp(lw->w[1], "replace"))
                m->translation = MDC_BVH_TRANSLATION_REPLACE;
            else if (na == 1 && !strcmp(lw->w[1], "add"))
                m->translation = MDC_BVH_TRANSLATION_ADD;
            else {
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "%s line %d: translation must be 'replace' or 'add'", source,
                                   line);
                break;
            }
        } else if (!strcmp(kw, "axes") || !strcmp(kw, "up")) {
            int ax[3] = {1, 2, 3};
            int ok = 1;
            if (!strcmp(kw, "up")) {
                /* Shorthand: "up z" is "axes X Z -Y" (a right-handed turn of Z-up into Y-up). */
                if (na == 1 && !strcasecmp(lw->w[1], "y"))
                    ax[0] = 1, ax[1] = 2, ax[2] = 3;
                else if (na == 1 && !strcasecmp(lw->w[1], "z"))
                    ax[0] = 1, ax[1] = 3, ax[2] = -2;
                else
                    ok = 0;
            } else {
                ok = na == 3;
                for (int k = 0; ok && k < 3; k++) ok = parse_axis(lw->w[k + 1], &ax[k]) == 0;
                if (ok)
                    ok = abs(ax[0]) != abs(ax[1]) && abs(ax[1]) != abs(ax[2]) &&
                         abs(ax[0]) != abs(ax[2]);
            }
            if (!ok) {
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "%s line %d: expected 'axes' with a signed permutation of X Y Z "
                                   "(e.g. 'axes X Z -Y' for a Z-up file) or 'up y|z'",
                                   source, line);
                break;
            }
            memcpy(m->axes, ax, sizeof ax);
        } else if (!strcmp(kw, "require")) {
            for (int k = 1; k <= na; k++) {
                if (m->n_require >= MDC_SKELMAP_MAX_REQUIRE) {
                    rc = mdc_error_set(err, MDC_EPARSE, "%s line %d: more than %d required names",
                                       source, line, MDC_SKELMAP_MAX_REQUIRE);
                    break;
                }
                strcpy(m->require[m->n_require++], lw->w[k]);
            }
        } else if (h >= 0) {
            if (defined[h]) {
                rc = mdc_error_set(err, MDC_EPARSE,
                                   "%s line %d: joint '%s' already mapped at line %d", source, line,
                                   kw, defined[h]);
                break;
            }
            mdc_skelmap_rule_t *r = &m->rule[h];
            const char *kind = na >= 1 ? lw->w[1] : "";
            int nargs = na - 1;
            const char *usage = NULL;
            if (!strcmp(kind, "joint")) {
                r->kind = MDC_SKELMAP_JOINT;
                if (nargs != 1)
                    usage = "joint NAME";
                else
                    r->n_src = 1, strcpy(r->src[0], lw->w[2]);
            } else if (!strcmp(kind, "mean")) {
                r->kind = MDC_SKELMAP_MEAN;
                if (nargs < 1 || nargs > MDC_SKELMAP_MAX_SRC)
                    usage = "mean NAME NAME ... (1 to 8 names)";
                else {
                    r->n_src = nargs;
                    for (int k = 0; k < nargs; k++) strcpy(r->src[k], lw->w[2 + k]);
                }
            } else if (!strcmp(kind, "offset")) {
                r->kind = MDC_SKELMAP_OFFSET;
                if (nargs != 4 || parse_num(lw->w[3], &r->vec[0]) < 0 ||
                    parse_num(lw->w[4], &r->vec[1]) < 0 || parse_num(lw->w[5], &r->vec[2]) < 0)
                    usage = "offset NAME X Y Z (numbers in file units, in NAME's local frame)";
                else
                    r->n_src = 1, strcpy(r->src[0], lw->w[2]);
            } else if (!strcmp(kind, "lerp")) {
                r->kind = MDC_SKELMAP_LERP;
                if (nargs != 3 || parse_num(lw->w[4], &r->vec[0]) < 0)
                    usage = "lerp NAME NAME T";
                else
                    r->n_src = 2, strcpy(r->src[0], lw->w[2]), strcpy(r->src[1], lw->w[3]);
            } else {
                usage = "joint NAME | mean NAME NAME... | offset NAME X Y Z | lerp NAME NAME T";
            }
            if (usage) {
                rc = mdc_error_set(err, MDC_EPARSE, "%s line %d: %s: expected '%s %s'", source,
                                   line, kw, kw, usage);
                break;
            }
            defined[h] = line;
        } else {
            rc = mdc_error_set(err, MDC_EPARSE,
                               "%s line %d: unknown keyword '%s' (expected name, describe, scale, "
                               "drop, translation, axes, up, require or a joint name such as "
                               "'pelvis')",
                               source, line, kw);
        }
    }
    free(lw);
    if (rc == MDC_OK) {
        char missing[400] = "";
        for (int h = 0; h < MDC_H36M_JOINTS; h++)
            if (!defined[h]) {
                size_t u = strlen(missing);
                snprintf(missing + u, sizeof missing - u, "%s%s", u ? ", " : "", mdc_h36m_names[h]);
            }
        if (missing[0])
            rc = mdc_error_set(err, MDC_EPARSE, "%s: no rule for joint(s) %s", source, missing);
        else if (!m->name[0])
            rc = mdc_error_set(err, MDC_EPARSE, "%s: missing 'name' line", source);
    }
    if (rc < 0) {
        free(m);
        return rc;
    }
    *out = m;
    return MDC_OK;
}

int mdc_skelmap_load(const char *path, mdc_skelmap_t **out, mdc_error_t *err) {
    if (!out || !path) return mdc_error_set(err, MDC_EINVAL, "skelmap: no path or output");
    *out = NULL;
    char *text = NULL;
    size_t len = 0;
    int rc = mdc__read_file(path, MDC_SKELMAP_MAX_TEXT, &text, &len, err);
    if (rc < 0) return rc;
    rc = mdc_skelmap_parse(text, len, path, out, err);
    free(text);
    return rc;
}

void mdc_skelmap_free(mdc_skelmap_t *map) {
    free(map);
}

int mdc_skelmap_format(const mdc_skelmap_t *m, char **text, mdc_error_t *err) {
    if (!m || !text) return mdc_error_set(err, MDC_EINVAL, "skelmap format: no table or output");
    *text = NULL;
    mdc__sbuf_t b = {0};
    mdc__sbuf_printf(&b, "name        %s\n", m->name);
    if (m->describe[0]) mdc__sbuf_printf(&b, "describe    %s\n", m->describe);
    mdc__sbuf_printf(&b, "scale       %.17g\n", m->scale);
    mdc__sbuf_printf(&b, "drop        %d\n", m->drop_frames);
    mdc__sbuf_printf(&b, "translation %s\n",
                     m->translation == MDC_BVH_TRANSLATION_ADD ? "add" : "replace");
    mdc__sbuf_puts(&b, "axes       ");
    for (int k = 0; k < 3; k++)
        mdc__sbuf_printf(&b, " %s%c", m->axes[k] < 0 ? "-" : "", 'X' + abs(m->axes[k]) - 1);
    mdc__sbuf_puts(&b, "\n");
    if (m->n_require) {
        mdc__sbuf_puts(&b, "require    ");
        for (int r = 0; r < m->n_require; r++) mdc__sbuf_printf(&b, " %s", m->require[r]);
        mdc__sbuf_puts(&b, "\n");
    }
    mdc__sbuf_puts(&b, "\n");
    static const char *const kinds[] = {"joint", "mean", "offset", "lerp"};
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        const mdc_skelmap_rule_t *r = &m->rule[h];
        mdc__sbuf_printf(&b, "%-11s %s", mdc_h36m_names[h], kinds[r->kind]);
        for (int k = 0; k < r->n_src; k++) mdc__sbuf_printf(&b, " %s", r->src[k]);
        if (r->kind == MDC_SKELMAP_OFFSET)
            mdc__sbuf_printf(&b, " %.9g %.9g %.9g", r->vec[0], r->vec[1], r->vec[2]);
        else if (r->kind == MDC_SKELMAP_LERP)
            mdc__sbuf_printf(&b, " %.9g", r->vec[0]);
        mdc__sbuf_puts(&b, "\n");
    }
    if (b.failed) {
        free(b.s);
        return mdc_error_set(err, MDC_ENOMEM, "skelmap format: out of memory");
    }
    *text = b.s;
    return MDC_OK;
}

/* ========================================================================= built-ins ===== */

static mdc_skelmap_t *builtins[8];
static pthread_once_t builtins_once = PTHREAD_ONCE_INIT;

static void init_builtins(void) {
    MDC_ASSERT(mdc__skelmap_builtin_n <= 8);
    for (int i = 0; i < mdc__skelmap_builtin_n; i++) {
        mdc_error_t e = {{0}};
        const char *t = mdc__skelmap_builtin_texts[i];
        int rc = mdc_skelmap_parse(t, strlen(t), "built-in table", &builtins[i], &e);
        MDC_ASSERT(rc == MDC_OK); /* compiled-in text: a failure is a bug, not input */
    }
}

int mdc_skelmap_builtin_count(void) {
    return mdc__skelmap_builtin_n;
}

const mdc_skelmap_t *mdc_skelmap_builtin_at(int i) {
    if (i < 0 || i >= mdc__skelmap_builtin_n) return NULL;
    pthread_once(&builtins_once, init_builtins);
    return builtins[i];
}

const mdc_skelmap_t *mdc_skelmap_builtin(const char *name) {
    if (!name) return NULL;
    for (int i = 0; i < mdc__skelmap_builtin_n; i++) {
        const mdc_skelmap_t *m = mdc_skelmap_builtin_at(i);
        if (!strcmp(m->name, name)) return m;
    }
    return NULL;
}

const char *mdc_skelmap_builtin_text(const char *name) {
    for (int i = 0; name && i < mdc__skelmap_builtin_n; i++)
        if (!strcmp(mdc_skelmap_builtin_at(i)->name, name)) return mdc__skelmap_builtin_texts[i];
    return NULL;
}

int mdc_skelmap_open(const char *spec, mdc_skelmap_t **out, mdc_error_t *err) {
    if (!out || !spec) return mdc_error_set(err, MDC_EINVAL, "skelmap: no table name or output");
    *out = NULL;
    const mdc_skelmap_t *b = mdc_skelmap_builtin(spec);
    if (b) {
        *out = malloc(sizeof **out);
        if (!*out) return mdc_error_set(err, MDC_ENOMEM, "skelmap: out of memory");
        memcpy(*out, b, sizeof **out);
        return MDC_OK;
    }
    int rc = mdc_skelmap_load(spec, out, err);
    if (rc == MDC_EIO && !strchr(spec, '/') && !strchr(spec, '.')) {
        char names[256] = "";
        for (int i = 0; i < mdc__skelmap_builtin_n; i++) {
            size_t u = strlen(names);
            snprintf(names + u, sizeof names - u, "%s%s", i ? ", " : "",
                     mdc_skelmap_builtin_at(i)->name);
        }
        return mdc_error_set(err, MDC_ENOTFOUND,
                             "skeleton '%s' is neither a built-in table (%s) nor a readable file",
                             spec, names);
    }
    return rc;
}

/* ========================================================================= applying ===== */

/* Adds name to the comma-separated list miss unless it is there; 1 when it was added. */
static int note_missing(char *miss, size_t cap, const char *name) {
    size_t L = strlen(name);
    for (const char *s = miss; (s = strstr(s, name)) != NULL; s++)
        if ((s == miss || s[-1] == ' ') && (s[L] == ',' || s[L] == 0)) return 0;
    size_t u = strlen(miss);
    snprintf(miss + u, cap - u, "%s%s", u ? ", " : "", name);
    return 1;
}

/* Joint indices of every rule source (idx may be NULL); returns how many distinct names are
 * missing and lists them into miss. */
static int resolve(const mdc_skelmap_t *map, const mdc_bvh_t *bvh, int idx[][MDC_SKELMAP_MAX_SRC],
                   char *miss, size_t cap) {
    char local[400];
    if (!miss) miss = local, cap = sizeof local;
    miss[0] = 0;
    int n_missing = 0;
    for (int r = 0; r < map->n_require; r++)
        if (mdc_bvh_find(bvh, map->require[r]) < 0)
            n_missing += note_missing(miss, cap, map->require[r]);
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        const mdc_skelmap_rule_t *rule = &map->rule[h];
        for (int k = 0; k < rule->n_src; k++) {
            int j = mdc_bvh_find(bvh, rule->src[k]);
            if (idx) idx[h][k] = j;
            if (j < 0) n_missing += note_missing(miss, cap, rule->src[k]);
        }
    }
    return n_missing;
}

int mdc_skelmap_check(const mdc_skelmap_t *map, const mdc_bvh_t *bvh, mdc_error_t *err) {
    if (!map || !bvh) return mdc_error_set(err, MDC_EINVAL, "skelmap: no table or bvh");
    char miss[400];
    int n = resolve(map, bvh, NULL, miss, sizeof miss);
    if (n)
        return mdc_error_set(err, MDC_ENOTFOUND,
                             "skeleton table '%s' does not fit: missing %d joint(s): %s", map->name,
                             n, miss);
    return MDC_OK;
}

/* The --skeleton table of this process (mdc_skelmap_set_preferred); "auto" is a flag. */
static mdc_skelmap_t *preferred;
static int preferred_auto;

int mdc_skelmap_set_preferred(const char *spec, mdc_error_t *err) {
    mdc_skelmap_t *m = NULL;
    if (spec && strcmp(spec, "auto") != 0) {
        int rc = mdc_skelmap_open(spec, &m, err);
        if (rc < 0) return rc;
    }
    mdc_skelmap_free(preferred);
    preferred = m;
    preferred_auto = spec && !strcmp(spec, "auto");
    return MDC_OK;
}

const char *mdc_skelmap_preferred_name(void) {
    return preferred ? preferred->name : preferred_auto ? "auto" : NULL;
}

int mdc_skelmap_detect(const mdc_bvh_t *bvh, const mdc_skelmap_t **out, mdc_error_t *err) {
    if (!bvh || !out) return mdc_error_set(err, MDC_EINVAL, "skelmap: no bvh or output");
    *out = NULL;
    if (preferred) {
        int rc = mdc_skelmap_check(preferred, bvh, err);
        if (rc < 0)
            return mdc_error_prefix(err, rc, "--skeleton %s", preferred->name);
        *out = preferred;
        return MDC_OK;
    }
    if (preferred_auto) return mdc_skelmap_auto_interned(bvh, out, err);
    for (int i = 0; i < mdc__skelmap_builtin_n; i++) {
        const mdc_skelmap_t *m = mdc_skelmap_builtin_at(i);
        if (resolve(m, bvh, NULL, NULL, 0) == 0) {
            *out = m;
            return MDC_OK;
        }
    }
    /* No built-in fits: the automatic mapping, whose message says what it did not find. */
    return mdc_skelmap_auto_interned(bvh, out, err);
}

/* One frame, with rule sources already resolved. */
static void apply_frame(const mdc_skelmap_t *map, const int idx[][MDC_SKELMAP_MAX_SRC],
                        const double *pos, const double *rot, double *out) {
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        const mdc_skelmap_rule_t *r = &map->rule[h];
        double p[3] = {0, 0, 0};
        const double *a = pos + 3 * idx[h][0];
        switch (r->kind) {
        case MDC_SKELMAP_JOINT:
            memcpy(p, a, sizeof p);
            break;
        case MDC_SKELMAP_MEAN:
            for (int k = 0; k < r->n_src; k++)
                for (int c = 0; c < 3; c++) p[c] += pos[3 * idx[h][k] + c] / r->n_src;
            break;
        case MDC_SKELMAP_OFFSET: {
            const double *R = rot + 9 * idx[h][0];
            for (int c = 0; c < 3; c++)
                p[c] = a[c] + R[3 * c] * r->vec[0] + R[3 * c + 1] * r->vec[1] +
                       R[3 * c + 2] * r->vec[2];
            break;
        }
        case MDC_SKELMAP_LERP: {
            const double *b = pos + 3 * idx[h][1];
            for (int c = 0; c < 3; c++) p[c] = a[c] + r->vec[0] * (b[c] - a[c]);
            break;
        }
        }
        for (int k = 0; k < 3; k++) {
            int ax = map->axes[k];
            double v = p[abs(ax) - 1];
            out[3 * h + k] = (ax < 0 ? -v : v) * map->scale;
        }
    }
}

static int needs_rot(const mdc_skelmap_t *map) {
    for (int h = 0; h < MDC_H36M_JOINTS; h++)
        if (map->rule[h].kind == MDC_SKELMAP_OFFSET) return 1;
    return 0;
}

int mdc_skelmap_apply(const mdc_skelmap_t *map, const mdc_bvh_t *bvh, const double *pos,
                      const double *rot, double *out, mdc_error_t *err) {
    int rc = mdc_skelmap_check(map, bvh, err);
    if (rc < 0) return rc;
    if (!pos || !out || (needs_rot(map) && !rot))
        return mdc_error_set(err, MDC_EINVAL,
                             "skelmap apply: missing positions, rotations or output");
    int idx[MDC_H36M_JOINTS][MDC_SKELMAP_MAX_SRC];
    resolve(map, bvh, idx, NULL, 0);
    apply_frame(map, (const int(*)[MDC_SKELMAP_MAX_SRC]) idx, pos, rot, out);
    return MDC_OK;
}

int mdc_bvh_to_motion(const mdc_bvh_t *bvh, const mdc_skelmap_t *map, double rate_out,
                      mdc_motion_t **out, mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "bvh to motion: no output pointer");
    *out = NULL;
    if (!bvh || !map) return mdc_error_set(err, MDC_EINVAL, "bvh to motion: no bvh or table");
    int rc = mdc_skelmap_check(map, bvh, err);
    if (rc < 0) return rc;
    if (map->drop_frames >= bvh->n_frames)
        return mdc_error_set(err, MDC_EINVAL,
                             "skeleton table '%s' drops %d frame(s) but the file has only %d",
                             map->name, map->drop_frames, bvh->n_frames);
    int idx[MDC_H36M_JOINTS][MDC_SKELMAP_MAX_SRC];
    resolve(map, bvh, idx, NULL, 0);
    mdc_bvh_fk_params_t p = mdc_bvh_fk_default_params();
    p.rate_out = rate_out;
    p.translation = map->translation;
    p.drop_frames = map->drop_frames;
    p.want_rot = needs_rot(map);
    mdc_bvh_frames_t *fr = NULL;
    if ((rc = mdc_bvh_fk(bvh, &p, &fr, err)) < 0) return rc;
    mdc_motion_t *m = mdc_motion_new(fr->n_frames, MDC_H36M_JOINTS, fr->rate);
    if (!m) {
        mdc_bvh_frames_free(fr);
        return mdc_error_set(err, MDC_ENOMEM, "bvh to motion: out of memory");
    }
    const int J = fr->n_joints;
    double o[MDC_H36M_JOINTS * 3];
    for (int f = 0; f < fr->n_frames; f++) {
        apply_frame(map, (const int(*)[MDC_SKELMAP_MAX_SRC]) idx, fr->pos + (size_t) f * J * 3,
                    fr->rot ? fr->rot + (size_t) f * J * 9 : NULL, o);
        float *dst = mdc_motion_at(m, f, 0);
        for (int k = 0; k < MDC_H36M_JOINTS * 3; k++) dst[k] = (float) o[k];
    }
    mdc_bvh_frames_free(fr);
    *out = m;
    return MDC_OK;
}
