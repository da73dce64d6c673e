/*
 * dataset.c - clips, split, augmented windows, features and their DCT for training.
 *
 * Design. Clips are stored whole as 17-joint float motions at the model rate (a few tens of
 * MB for the shared data), so a window is a pointer into a clip and sampling costs one
 * feature pass and two small DCTs per window. Per split, a prefix sum of window counts
 * (len - W + 1 per clip) maps a uniform integer to (clip, start) by binary search: uniform
 * over windows, not over clips (reference §3 notes the authors pick a subject, then an
 * action, then a start; with clips of very different lengths that over-weights short
 * clips, and we have no subjects for the Bandai set). BVH files are resampled at the
 * channel level by the BVH reader (rotations slerped, so bone lengths stay exact); other
 * formats by mdc_motion_resample.
 *
 * The features are computed exactly as transition.c computes them at sampling time (its
 * pose_to_features / canon_from_pose): the canonical frame comes from the hips' left vector
 * projected on the ground, and the pelvis origin on the ground under it. The condition is
 * padded by diffusion.c's mdc_task_padded with the same pad strategy the sampler uses.
 * Sampling allocates nothing but mdc_task_padded's small index array; the per-window
 * scratch lives on the stack (W is capped at MDC_DATASET_MAX_W).
 */
#include "dataset.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "bvh.h"
#include "dct.h"
#include "diffusion.h"
#include "skelmap.h"
#include "skeleton.h"

#define MDC_DATASET_MAX_W 1024
#define J MDC_H36M_JOINTS

typedef struct clip {
    mdc_motion_t *m; /* 17 joints at the dataset rate */
    char *key;
    char *name;        /* file stem, for reports */
    char stratum[96];  /* where the split placed it (assign_auto) */
    int req_split; /* as added: TRAIN, VAL or AUTO */
    int split;     /* TRAIN or VAL */
} clip_t;

struct mdc_dataset {
    mdc_dataset_params_t p;
    int F;
    mdc_dct_t dct;
    clip_t *clips;
    int n_clips, cap;
    int n_short;
    char **short_names; /* (n_short) */
    int *short_frames;  /* (n_short) */
    /* per split: clip indices and window prefix sums (rebuilt lazily) */
    int dirty;
    int *idx[2];
    long *cum[2];  /* (n + 1) windows before clip i */
    long *vcum[2]; /* (n + 1) validation windows before clip i */
    int n_split[2];
};

mdc_dataset_params_t mdc_dataset_default_params(const mdc_model_config_t *cfg) {
    mdc_dataset_params_t p;
    memset(&p, 0, sizeof p);
    p.window = cfg->window;
    p.n_coef = cfg->n_coef;
    p.layout = cfg->layout;
    p.rate = cfg->rate_hz;
    p.his_min = p.his_max = cfg->t_his;
    p.fut_min = p.fut_max = cfg->t_fut;
    p.pad = MDC_PAD_BOTH_ENDS;
    p.val_fraction = 0.1;
    p.rotate = 1;
    p.mirror = 1;
    p.val_stride = cfg->t_his > 0 ? cfg->t_his : 1;
    p.scheme = MDC_SCHEME_STRATIFIED;
    return p;
}

int mdc_dataset_new(const mdc_dataset_params_t *p, mdc_dataset_t **out, mdc_error_t *err) {
    *out = NULL;
    if (p->window < 2 || p->window > MDC_DATASET_MAX_W)
        return mdc_error_set(err, MDC_EINVAL, "dataset: window %d outside 2..%d", p->window,
                             MDC_DATASET_MAX_W);
    if (p->n_coef < 1 || p->n_coef > p->window)
        return mdc_error_set(err, MDC_EINVAL, "dataset: %d DCT coefficients for %d frames",
                             p->n_coef, p->window);
    if (p->layout != MDC_LAYOUT_ROOTREL48 && p->layout != MDC_LAYOUT_TRAJ51)
        return mdc_error_set(err, MDC_EINVAL, "dataset: unknown layout %d", p->layout);
    if (!(p->rate > 0 && p->rate <= 1000))
        return mdc_error_set(err, MDC_EINVAL, "dataset: rate %g Hz", p->rate);
    if (p->his_min < 1 || p->his_max < p->his_min || p->fut_min < 0 || p->fut_max < p->fut_min ||
        p->his_max + p->fut_max >= p->window)
        return mdc_error_set(err, MDC_EINVAL,
                             "dataset: known frames his %d..%d, fut %d..%d do not leave a gap in "
                             "a %d-frame window (need 1 <= his, his_max + fut_max < W)",
                             p->his_min, p->his_max, p->fut_min, p->fut_max, p->window);
    if (!(p->val_fraction >= 0 && p->val_fraction <= 1) || p->val_stride < 1 ||
        p->pad < MDC_PAD_ZERO || p->pad > MDC_PAD_LINEAR)
        return mdc_error_set(err, MDC_EINVAL,
                             "dataset: val_fraction in [0,1], val_stride >= 1, known pad needed");
    if (!mdc_split_scheme_name(p->scheme))
        return mdc_error_set(err, MDC_EINVAL, "dataset: unknown split scheme %d (stratified or hash)",
                             p->scheme);
    mdc_dataset_t *ds = calloc(1, sizeof *ds);
    if (!ds) return mdc_error_set(err, MDC_ENOMEM, "out of memory for the dataset");
    ds->p = *p;
    ds->F = p->layout == MDC_LAYOUT_TRAJ51 ? 51 : 48;
    if (mdc_dct_init(&ds->dct, p->window, p->n_coef) < 0) {
        free(ds);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for the DCT");
    }
    ds->dirty = 1;
    *out = ds;
    return MDC_OK;
}

void mdc_dataset_free(mdc_dataset_t *ds) {
    if (!ds) return;
    for (int i = 0; i < ds->n_clips; i++) {
        mdc_motion_free(ds->clips[i].m);
        free(ds->clips[i].key);
        free(ds->clips[i].name);
    }
    for (int i = 0; i < ds->n_short; i++) free(ds->short_names[i]);
    free(ds->short_names);
    free(ds->short_frames);
    free(ds->clips);
    for (int s = 0; s < 2; s++) free(ds->idx[s]), free(ds->cum[s]), free(ds->vcum[s]);
    mdc_dct_close(&ds->dct);
    free(ds);
}

/* ------------------------------------------------------------------ split */

static uint64_t fnv1a(const char *s) {
    uint64_t h = 1469598103934665603ull;
    for (; *s; s++) h = (h ^ (unsigned char) *s) * 1099511628211ull;
    return h;
}

const char *mdc_split_scheme_name(int scheme) {
    return scheme == MDC_SCHEME_STRATIFIED ? "stratified" : scheme == MDC_SCHEME_HASH ? "hash" : NULL;
}

int mdc_split_scheme_parse(const char *name) {
    if (name && !strcmp(name, "stratified")) return MDC_SCHEME_STRATIFIED;
    if (name && !strcmp(name, "hash")) return MDC_SCHEME_HASH;
    return -1;
}

/* Bandai names: "dataset-<N>_<action>_<style>_<nnn>" (four '_'-separated fields; actions and
 * styles use '-' inside, never '_'). */
void mdc_dataset_key_stratum(const char *key, int level, char *out, size_t n) {
    if (n == 0) return;
    if (!strncmp(key, "cmu:", 4)) {
        snprintf(out, n, "cmu");
        return;
    }
    if (!strncmp(key, "h36m:", 5)) {
        snprintf(out, n, "h36m");
        return;
    }
    const char *f[5];
    size_t len[5];
    int nf = 0;
    for (const char *c = key; nf < 5;) {
        const char *u = strchr(c, '_');
        f[nf] = c, len[nf] = u ? (size_t) (u - c) : strlen(c);
        nf++;
        if (!u) break;
        c = u + 1;
    }
    int digits = 0;
    if (nf == 4 && len[0] > 8 && !strncmp(f[0], "dataset-", 8)) {
        digits = 1;
        for (size_t k = 8; k < len[0]; k++) digits &= f[0][k] >= '0' && f[0][k] <= '9';
        for (size_t k = 0; k < len[3]; k++) digits &= f[3][k] >= '0' && f[3][k] <= '9';
        digits &= len[1] > 0 && len[2] > 0 && len[3] > 0;
    }
    if (!digits) {
        snprintf(out, n, "other");
        return;
    }
    if (level <= 0)
        snprintf(out, n, "bandai%.*s", (int) (len[0] - 8), f[0] + 8);
    else if (level == 1)
        snprintf(out, n, "bandai%.*s:%.*s", (int) (len[0] - 8), f[0] + 8, (int) len[1], f[1]);
    else
        snprintf(out, n, "bandai%.*s:%.*s:%.*s", (int) (len[0] - 8), f[0] + 8, (int) len[1], f[1],
                 (int) len[2], f[2]);
}

uint64_t mdc_dataset_key_rank(const char *key) {
    /* FNV-1a alone orders names that differ only in their last characters by those characters
     * (its last multiply carries them into the high bits in order), so a ranking by it takes
     * neighbouring ids together; the splitmix64 finaliser (Steele, Lea and Flood 2014) mixes
     * every bit into every other. */
    uint64_t x = fnv1a(key);
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

/* One distinct clip key of the AUTO clips, for the split. */
typedef struct keyrank {
    const char *key;
    char stratum[96];
    char lv[3][96]; /* mdc_dataset_key_stratum at levels 0..2 */
    int pending;
    uint64_t hash;
} keyrank_t;

static int cmp_keyrank(const void *a_, const void *b_) {
    const keyrank_t *a = a_, *b = b_;
    int c = strcmp(a->stratum, b->stratum);
    if (c) return c;
    if (a->hash != b->hash) return a->hash < b->hash ? -1 : 1;
    return strcmp(a->key, b->key);
}

/* Keys not yet placed whose stratum at `level` is s, among kr[0..n). */
static int count_left(const keyrank_t *kr, int n, int level, const char *s) {
    int c = 0;
    for (int k = 0; k < n; k++) c += !kr[k].stratum[0] && !strcmp(kr[k].lv[level], s);
    return c;
}

/* Assigns the AUTO clips: the distinct keys are grouped into strata (dataset.h: the hash
 * scheme's strata are the key families "cmu:", "h36m:" and plain names), ranked by hash
 * within a stratum, and the first round(val_fraction * n) of each go to validation (at least
 * one when the stratum has two keys or more, never all unless val_fraction is 1). Ranking by
 * hash makes the choice independent of load order; ranking within a stratum makes a small
 * one (CMU's 8 subjects) still give validation clips. */
static int assign_auto(mdc_dataset_t *ds) {
    keyrank_t *kr = malloc((size_t) (ds->n_clips + 1) * sizeof *kr);
    if (!kr) return MDC_ENOMEM;
    int n = 0;
    for (int i = 0; i < ds->n_clips; i++) {
        if (ds->clips[i].req_split != MDC_SPLIT_AUTO) continue;
        int dup = 0;
        for (int k = 0; k < n && !dup; k++) dup = !strcmp(kr[k].key, ds->clips[i].key);
        if (dup) continue;
        kr[n].key = ds->clips[i].key;
        kr[n].hash = ds->p.scheme == MDC_SCHEME_HASH ? fnv1a(ds->clips[i].key)
                                                     : mdc_dataset_key_rank(ds->clips[i].key);
        kr[n].pending = 0;
        for (int l = 0; l < 3; l++)
            mdc_dataset_key_stratum(kr[n].key, l, kr[n].lv[l], sizeof kr[n].lv[l]);
        n++;
    }
    for (int k = 0; k < n; k++) {
        if (ds->p.scheme == MDC_SCHEME_HASH) {
            const char *colon = strchr(kr[k].key, ':');
            if (colon)
                snprintf(kr[k].stratum, sizeof kr[k].stratum, "%.*s",
                         (int) (colon - kr[k].key + 1), kr[k].key);
            else
                snprintf(kr[k].stratum, sizeof kr[k].stratum, "plain");
            continue;
        }
        kr[k].stratum[0] = 0;
    }
    /* The finest level with enough keys, counting at each level only the keys that a finer
     * level did not take (so a small style stratum's keys join their action's leftovers, not
     * an action whose other styles all have strata of their own). */
    if (ds->p.scheme == MDC_SCHEME_STRATIFIED)
        for (int level = 2; level >= 0; level--) {
            for (int k = 0; k < n; k++)
                if (!kr[k].stratum[0] &&
                    (level == 0 || count_left(kr, n, level, kr[k].lv[level]) >= MDC_STRATUM_MIN))
                    kr[k].pending = 1;
            for (int k = 0; k < n; k++)
                if (kr[k].pending) {
                    memcpy(kr[k].stratum, kr[k].lv[level], sizeof kr[k].stratum);
                    kr[k].pending = 0;
                }
        }
    qsort(kr, (size_t) n, sizeof *kr, cmp_keyrank);
    const double frac = ds->p.val_fraction;
    for (int a = 0; a < n;) {
        int b = a;
        while (b < n && !strcmp(kr[b].stratum, kr[a].stratum)) b++;
        int fam = b - a, n_val = (int) floor(frac * fam + 0.5);
        if (frac > 0 && fam >= 2 && n_val == 0) n_val = 1;
        if (frac < 1 && n_val >= fam) n_val = fam - 1;
        for (int k = a; k < b; k++) {
            int split = k - a < n_val ? MDC_SPLIT_VAL : MDC_SPLIT_TRAIN;
            for (int i = 0; i < ds->n_clips; i++)
                if (ds->clips[i].req_split == MDC_SPLIT_AUTO &&
                    !strcmp(ds->clips[i].key, kr[k].key)) {
                    ds->clips[i].split = split;
                    snprintf(ds->clips[i].stratum, sizeof ds->clips[i].stratum, "%s",
                             kr[k].stratum);
                }
        }
        a = b;
    }
    free(kr);
    return MDC_OK;
}

/* Clip key from a path: CMU "SS_TT.ext" -> "cmu:SS"; ".../S9/x" -> "h36m:S9"; else the stem. */
static void clip_key(const char *path, char *out, size_t n) {
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t len = strcspn(base, ".");
    int digits = 0;
    while (digits < (int) len && base[digits] >= '0' && base[digits] <= '9') digits++;
    if (digits >= 1 && digits < (int) len && base[digits] == '_') {
        int d2 = digits + 1, k = d2;
        while (k < (int) len && base[k] >= '0' && base[k] <= '9') k++;
        if (k == (int) len && k > d2) {
            snprintf(out, n, "cmu:%.*s", digits, base);
            return;
        }
    }
    /* parent folder named S<digits> */
    if (base != path) {
        const char *end = base - 1, *start = end;
        while (start > path && start[-1] != '/') start--;
        if (end - start >= 2 && start[0] == 'S') {
            int ok = 1;
            for (const char *c = start + 1; c < end; c++) ok &= *c >= '0' && *c <= '9';
            if (ok) {
                snprintf(out, n, "h36m:%.*s", (int) (end - start), start);
                return;
            }
        }
    }
    snprintf(out, n, "%.*s", (int) len, base);
}

/* ------------------------------------------------------------------ adding clips */

static int add_named(mdc_dataset_t *ds, const mdc_motion_t *m, const char *key,
                     const char *name, int split, mdc_error_t *err) {
    if (!m || m->n_joints != J)
        return mdc_error_set(err, MDC_ESHAPE, "dataset: clip '%s' has %d joints, expected %d",
                             key ? key : "?", m ? m->n_joints : 0, J);
    int rc = mdc_motion_check_finite(m, err);
    if (rc < 0) return rc;
    mdc_motion_t *r = NULL;
    if (fabs(m->rate - ds->p.rate) > 1e-9) {
        if ((rc = mdc_motion_resample(m, ds->p.rate, &r, err)) < 0) return rc;
    } else if (!(r = mdc_motion_copy(m))) {
        return mdc_error_set(err, MDC_ENOMEM, "out of memory copying a clip");
    }
    if (r->n_frames < ds->p.window) {
        char **nn = realloc(ds->short_names, (size_t) (ds->n_short + 1) * sizeof *nn);
        if (nn) ds->short_names = nn;
        int *nf = realloc(ds->short_frames, (size_t) (ds->n_short + 1) * sizeof *nf);
        if (nf) ds->short_frames = nf;
        char *nm = strdup(name ? name : "clip");
        if (!nn || !nf || !nm) {
            free(nm);
            mdc_motion_free(r);
            return mdc_error_set(err, MDC_ENOMEM, "out of memory");
        }
        ds->short_names[ds->n_short] = nm;
        ds->short_frames[ds->n_short] = r->n_frames;
        ds->n_short++;
        mdc_motion_free(r);
        return MDC_OK;
    }
    if (ds->n_clips == ds->cap) {
        int cap = ds->cap ? 2 * ds->cap : 64;
        clip_t *c = realloc(ds->clips, (size_t) cap * sizeof *c);
        if (!c) {
            mdc_motion_free(r);
            return mdc_error_set(err, MDC_ENOMEM, "out of memory for clips");
        }
        ds->clips = c, ds->cap = cap;
    }
    clip_t *c = &ds->clips[ds->n_clips];
    c->m = r;
    c->key = strdup(key ? key : "clip");
    c->name = strdup(name ? name : c->key ? c->key : "clip");
    c->stratum[0] = 0;
    if (!c->key || !c->name) {
        free(c->key), free(c->name);
        mdc_motion_free(r);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    c->req_split = split;
    c->split = split == MDC_SPLIT_AUTO ? MDC_SPLIT_TRAIN : split;
    ds->n_clips++;
    ds->dirty = 1;
    return MDC_OK;
}

int mdc_dataset_add_motion(mdc_dataset_t *ds, const mdc_motion_t *m, const char *key,
                           int split, mdc_error_t *err) {
    return add_named(ds, m, key, key, split, err);
}

static int ends_with(const char *s, const char *ext) {
    size_t n = strlen(s), e = strlen(ext);
    return n > e && strcasecmp(s + n - e, ext) == 0;
}

static int add_file(mdc_dataset_t *ds, const char *path, int split, mdc_error_t *err) {
    mdc_motion_t *m = NULL;
    int rc;
    if (ends_with(path, ".bvh")) {
        mdc_bvh_t *b = NULL;
        if ((rc = mdc_bvh_load(path, &b, err)) < 0) return rc;
        const mdc_skelmap_t *map = NULL;
        rc = mdc_skelmap_detect(b, &map, err);
        if (rc == MDC_OK) rc = mdc_bvh_to_motion(b, map, ds->p.rate, &m, err);
        mdc_bvh_free(b);
        if (rc < 0) {
            mdc_error_prefix(err, rc, "%s", path);
            return rc;
        }
    } else if ((rc = mdc_motion_read(path, &m, err)) < 0) {
        return rc;
    }
    char key[256], name[256];
    clip_key(path, key, sizeof key);
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    snprintf(name, sizeof name, "%.*s", (int) strcspn(base, "."), base);
    rc = add_named(ds, m, key, name, split, err);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    mdc_motion_free(m);
    return rc;
}

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(char *const *) a, *(char *const *) b);
}

static int add_dir(mdc_dataset_t *ds, const char *dir, int split, int depth, mdc_error_t *err) {
    if (depth > 16) return mdc_error_set(err, MDC_ERANGE, "%s: folders nested too deep", dir);
    DIR *d = opendir(dir);
    if (!d) return mdc_error_set(err, MDC_EIO, "%s: cannot open folder", dir);
    char **names = NULL;
    int n = 0, cap = 0, rc = MDC_OK;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.') continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nn = realloc(names, (size_t) cap * sizeof *nn);
            if (!nn) {
                rc = mdc_error_set(err, MDC_ENOMEM, "out of memory listing %s", dir);
                break;
            }
            names = nn;
        }
        if (!(names[n] = strdup(e->d_name))) {
            rc = mdc_error_set(err, MDC_ENOMEM, "out of memory listing %s", dir);
            break;
        }
        n++;
    }
    closedir(d);
    if (rc == MDC_OK) qsort(names, (size_t) n, sizeof *names, cmp_str);
    for (int i = 0; i < n && rc == MDC_OK; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        struct stat st;
        if (stat(path, &st) != 0) continue;
        if (S_ISDIR(st.st_mode))
            rc = add_dir(ds, path, split, depth + 1, err);
        else if (ends_with(path, ".bvh") || ends_with(path, ".csv"))
            rc = add_file(ds, path, split, err);
    }
    for (int i = 0; i < n; i++) free(names[i]);
    free(names);
    return rc;
}

int mdc_dataset_add_path(mdc_dataset_t *ds, const char *path, int split, mdc_error_t *err) {
    if (split < MDC_SPLIT_TRAIN || split > MDC_SPLIT_AUTO)
        return mdc_error_set(err, MDC_EINVAL, "dataset: bad split %d", split);
    struct stat st;
    if (stat(path, &st) != 0) return mdc_error_set(err, MDC_EIO, "%s: no such file or folder", path);
    if (S_ISDIR(st.st_mode)) return add_dir(ds, path, split, 0, err);
    return add_file(ds, path, split, err);
}

/* ------------------------------------------------------------------ indexing */

static int rebuild(mdc_dataset_t *ds) {
    if (!ds->dirty) return MDC_OK;
    const int W = ds->p.window;
    if (assign_auto(ds) < 0) return MDC_ENOMEM;
    for (int s = 0; s < 2; s++) {
        free(ds->idx[s]), free(ds->cum[s]), free(ds->vcum[s]);
        ds->idx[s] = malloc((size_t) (ds->n_clips + 1) * sizeof(int));
        ds->cum[s] = malloc((size_t) (ds->n_clips + 1) * sizeof(long));
        ds->vcum[s] = malloc((size_t) (ds->n_clips + 1) * sizeof(long));
        if (!ds->idx[s] || !ds->cum[s] || !ds->vcum[s]) return MDC_ENOMEM;
        int n = 0;
        ds->cum[s][0] = ds->vcum[s][0] = 0;
        for (int i = 0; i < ds->n_clips; i++) {
            if (ds->clips[i].split != s) continue;
            long nw = ds->clips[i].m->n_frames - W + 1;
            ds->idx[s][n] = i;
            ds->cum[s][n + 1] = ds->cum[s][n] + nw;
            ds->vcum[s][n + 1] = ds->vcum[s][n] + (nw - 1) / ds->p.val_stride + 1;
            n++;
        }
        ds->n_split[s] = n;
    }
    ds->dirty = 0;
    return MDC_OK;
}

static int split_ok(const mdc_dataset_t *ds, int split) {
    return (split == MDC_SPLIT_TRAIN || split == MDC_SPLIT_VAL) &&
           rebuild((mdc_dataset_t *) ds) == MDC_OK;
}

int mdc_dataset_n_clips(const mdc_dataset_t *ds, int split) {
    return split_ok(ds, split) ? ds->n_split[split] : 0;
}
long mdc_dataset_n_frames(const mdc_dataset_t *ds, int split) {
    if (!split_ok(ds, split)) return 0;
    long n = 0;
    for (int i = 0; i < ds->n_split[split]; i++) n += ds->clips[ds->idx[split][i]].m->n_frames;
    return n;
}
long mdc_dataset_n_windows(const mdc_dataset_t *ds, int split) {
    return split_ok(ds, split) ? ds->cum[split][ds->n_split[split]] : 0;
}
long mdc_dataset_n_val_windows(const mdc_dataset_t *ds, int split) {
    return split_ok(ds, split) ? ds->vcum[split][ds->n_split[split]] : 0;
}
int mdc_dataset_n_short(const mdc_dataset_t *ds) {
    return ds->n_short;
}
const char *mdc_dataset_clip_key(const mdc_dataset_t *ds, int split, int i) {
    if (!split_ok(ds, split) || i < 0 || i >= ds->n_split[split]) return NULL;
    return ds->clips[ds->idx[split][i]].key;
}
const mdc_motion_t *mdc_dataset_clip(const mdc_dataset_t *ds, int split, int i) {
    if (!split_ok(ds, split) || i < 0 || i >= ds->n_split[split]) return NULL;
    return ds->clips[ds->idx[split][i]].m;
}
const char *mdc_dataset_clip_name(const mdc_dataset_t *ds, int split, int i) {
    if (!split_ok(ds, split) || i < 0 || i >= ds->n_split[split]) return NULL;
    return ds->clips[ds->idx[split][i]].name;
}
const char *mdc_dataset_clip_stratum(const mdc_dataset_t *ds, int split, int i) {
    if (!split_ok(ds, split) || i < 0 || i >= ds->n_split[split]) return NULL;
    return ds->clips[ds->idx[split][i]].stratum;
}
const char *mdc_dataset_short_name(const mdc_dataset_t *ds, int i, int *frames) {
    if (i < 0 || i >= ds->n_short) return NULL;
    if (frames) *frames = ds->short_frames[i];
    return ds->short_names[i];
}
int mdc_dataset_n_feat(const mdc_dataset_t *ds) {
    return ds->F;
}

/* Largest n with cum[n] <= w, over n in [0, count). */
static int find_clip(const long *cum, int count, long w) {
    int lo = 0, hi = count - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (cum[mid] <= w)
            lo = mid;
        else
            hi = mid - 1;
    }
    return lo;
}

/* ------------------------------------------------------------------ features */

/* As transition.c: c = R (p - origin), R = [[ca, 0, -sa], [0, 1, 0], [sa, 0, ca]], with the
 * hips' left vector mapped to +X, origin on the ground under the pelvis. */
typedef struct canon {
    double ca, sa, ox, oz;
} canon_t;

static void canon_from_pose(const float *pose, canon_t *c) {
    const float *lh = pose + 3 * MDC_J_L_HIP, *rh = pose + 3 * MDC_J_R_HIP;
    double lx = lh[0] - rh[0], lz = lh[2] - rh[2];
    double n = sqrt(lx * lx + lz * lz);
    if (n < 1e-9) lx = 1, lz = 0, n = 1;
    lx /= n, lz /= n;
    c->ca = lx;
    c->sa = -lz;
    c->ox = pose[3 * MDC_J_PELVIS + 0];
    c->oz = pose[3 * MDC_J_PELVIS + 2];
}

void mdc_dataset_features(const float *poses, int W, int layout, int anchor, float *out) {
    const int F = layout == MDC_LAYOUT_TRAJ51 ? 51 : 48;
    canon_t c = {1, 0, 0, 0};
    if (layout == MDC_LAYOUT_TRAJ51) canon_from_pose(poses + (size_t) anchor * J * 3, &c);
    for (int f = 0; f < W; f++) {
        const float *pose = poses + (size_t) f * J * 3;
        float *feat = out + (size_t) f * F;
        const double root[3] = {pose[0], pose[1], pose[2]};
        for (int j = 1; j < J; j++) {
            double rel[3] = {pose[3 * j] - root[0], pose[3 * j + 1] - root[1],
                             pose[3 * j + 2] - root[2]};
            if (layout == MDC_LAYOUT_TRAJ51) {
                feat[3 * (j - 1) + 0] = (float) (c.ca * rel[0] - c.sa * rel[2]);
                feat[3 * (j - 1) + 1] = (float) rel[1];
                feat[3 * (j - 1) + 2] = (float) (c.sa * rel[0] + c.ca * rel[2]);
            } else {
                for (int a = 0; a < 3; a++) feat[3 * (j - 1) + a] = (float) rel[a];
            }
        }
        if (layout == MDC_LAYOUT_TRAJ51) {
            double x = root[0] - c.ox, z = root[2] - c.oz;
            feat[48] = (float) (c.ca * x - c.sa * z);
            feat[49] = (float) root[1];
            feat[50] = (float) (c.sa * x + c.ca * z);
        }
    }
}

/* Copies W poses from clip at start into out (W, 17, 3), augmented when asked. */
static void window_poses(const mdc_motion_t *m, int start, int W, double yaw, int mirror,
                         float *out) {
    const double cy = cos(yaw), sy = sin(yaw);
    for (int f = 0; f < W; f++)
        for (int j = 0; j < J; j++) {
            const float *p = mdc_motion_at(m, start + f, mirror ? mdc_h36m_mirror[j] : j);
            double x = mirror ? -p[0] : p[0], y = p[1], z = p[2];
            float *o = out + ((size_t) f * J + j) * 3;
            o[0] = (float) (cy * x + sy * z);
            o[1] = (float) y;
            o[2] = (float) (-sy * x + cy * z);
        }
}

/* features (W, F) -> x0 and cond (K, F) for his/fut known frames. */
static int encode(const mdc_dataset_t *ds, const float *feat, int his, int fut, float *x0,
                  float *cond) {
    const int W = ds->p.window, F = ds->F;
    if (x0) mdc_dct_forward(&ds->dct, x0, feat, (size_t) F);
    if (!cond) return MDC_OK;
    float mask[MDC_DATASET_MAX_W * 51], padded[MDC_DATASET_MAX_W * 51];
    mdc_task_t task;
    memset(&task, 0, sizeof task);
    task.n_frames = W, task.n_feat = F, task.n_coef = ds->p.n_coef;
    task.known = (float *) feat;
    task.mask = mask;
    task.pad = ds->p.pad;
    task.use_cond = 1;
    for (int f = 0; f < W; f++) {
        float v = (f < his || f >= W - fut) ? 1.0f : 0.0f;
        for (int k = 0; k < F; k++) mask[(size_t) f * F + k] = v;
    }
    int rc = mdc_task_padded(&task, padded);
    if (rc < 0) return rc;
    mdc_dct_forward(&ds->dct, cond, padded, (size_t) F);
    return MDC_OK;
}

int mdc_dataset_sample(const mdc_dataset_t *ds, int split, int B, mdc_rng_t *rng, float *x0,
                       float *cond, mdc_error_t *err) {
    if (!split_ok(ds, split)) return mdc_error_set(err, MDC_EINVAL, "dataset: bad split");
    const long nw = ds->cum[split][ds->n_split[split]];
    if (nw <= 0)
        return mdc_error_set(err, MDC_ENOTFOUND, "dataset: the %s split has no %d-frame window",
                             split == MDC_SPLIT_TRAIN ? "training" : "validation", ds->p.window);
    const int W = ds->p.window, F = ds->F, K = ds->p.n_coef;
    const mdc_dataset_params_t *p = &ds->p;
    float poses[MDC_DATASET_MAX_W * J * 3], feat[MDC_DATASET_MAX_W * 51];
    for (int b = 0; b < B; b++) {
        /* draw order: window, his, fut, yaw, mirror (fixed, so runs replay) */
        long w = (long) mdc_rng_below(rng, (uint64_t) nw);
        int ci = find_clip(ds->cum[split], ds->n_split[split], w);
        const mdc_motion_t *m = ds->clips[ds->idx[split][ci]].m;
        int start = (int) (w - ds->cum[split][ci]);
        int his = p->his_min + (int) mdc_rng_below(rng, (uint64_t) (p->his_max - p->his_min + 1));
        int fut = p->fut_min + (int) mdc_rng_below(rng, (uint64_t) (p->fut_max - p->fut_min + 1));
        double yaw = 0;
        int mir = 0;
        if (split == MDC_SPLIT_TRAIN) {
            double u1 = mdc_rng_uniform(rng), u2 = mdc_rng_uniform(rng);
            if (p->rotate) yaw = 2 * M_PI * u1;
            if (p->mirror) mir = u2 < 0.5;
        }
        window_poses(m, start, W, yaw, mir, poses);
        mdc_dataset_features(poses, W, p->layout, his - 1, feat);
        int rc = encode(ds, feat, his, fut, x0 ? x0 + (size_t) b * K * F : NULL,
                        cond ? cond + (size_t) b * K * F : NULL);
        if (rc < 0) return mdc_error_set(err, rc, "dataset: padding the condition failed");
    }
    return MDC_OK;
}

int mdc_dataset_window(const mdc_dataset_t *ds, int split, long i, float *frames, float *x0,
                       float *cond, mdc_error_t *err) {
    if (!split_ok(ds, split)) return mdc_error_set(err, MDC_EINVAL, "dataset: bad split");
    const long n = ds->vcum[split][ds->n_split[split]];
    if (i < 0 || i >= n)
        return mdc_error_set(err, MDC_ERANGE, "dataset: window %ld outside 0..%ld", i, n - 1);
    const int W = ds->p.window, F = ds->F;
    int ci = find_clip(ds->vcum[split], ds->n_split[split], i);
    const mdc_motion_t *m = ds->clips[ds->idx[split][ci]].m;
    int start = (int) ((i - ds->vcum[split][ci]) * ds->p.val_stride);
    float poses[MDC_DATASET_MAX_W * J * 3], feat[MDC_DATASET_MAX_W * 51];
    window_poses(m, start, W, 0.0, 0, poses);
    mdc_dataset_features(poses, W, ds->p.layout, ds->p.his_min - 1, feat);
    if (frames) memcpy(frames, feat, (size_t) W * F * sizeof(float));
    int rc = encode(ds, feat, ds->p.his_min, ds->p.fut_min, x0, cond);
    if (rc < 0) return mdc_error_set(err, rc, "dataset: padding the condition failed");
    return MDC_OK;
}
