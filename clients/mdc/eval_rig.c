/*
 * eval_rig.c - `mdc eval --rig` (eval_rig.h).
 *
 * Which files: the dataset knows clips by key, not by path, so the --data paths are walked
 * again for .bvh files and each file's key is computed the way core/dataset.c names clips
 * (CMU "SS_TT.bvh" -> "cmu:SS", a folder "S<digits>" -> "h36m:S..", else the file stem);
 * files whose key is a clip key of the split are scored. Files are taken in sorted order.
 */
#include "eval_rig.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "rig.h"
#include "rigout.h"
#include "skeleton.h"

/* Must name clips as core/dataset.c does (see the top of this file). */
static void key_of(const char *path, char *out, size_t n) {
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t len = strcspn(base, ".");
    int digits = 0;
    while (digits < (int) len && base[digits] >= '0' && base[digits] <= '9') digits++;
    if (digits >= 1 && digits < (int) len && base[digits] == '_') {
        int k = digits + 1;
        while (k < (int) len && base[k] >= '0' && base[k] <= '9') k++;
        if (k == (int) len && k > digits + 1) {
            snprintf(out, n, "cmu:%.*s", digits, base);
            return;
        }
    }
    if (base != path) {
        const char *end = base - 1, *start = end;
        while (start > path && start[-1] != '/') start--;
        int ok = end - start >= 2 && start[0] == 'S';
        for (const char *c = start + 1; ok && c < end; c++) ok = *c >= '0' && *c <= '9';
        if (ok) {
            snprintf(out, n, "h36m:%.*s", (int) (end - start), start);
            return;
        }
    }
    snprintf(out, n, "%.*s", (int) len, base);
}

typedef struct paths {
    char **p;
    int n, cap;
} paths_t;

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(char *const *) a, *(char *const *) b);
}

static void walk(const char *path, paths_t *out) {
    struct stat st;
    if (stat(path, &st) != 0) return;
    if (S_ISREG(st.st_mode)) {
        if (!mdc_cli_is_bvh(path)) return;
        if (out->n == out->cap) {
            int cap = out->cap ? 2 * out->cap : 64;
            char **np = realloc(out->p, (size_t) cap * sizeof *np);
            if (!np) return;
            out->p = np, out->cap = cap;
        }
        out->p[out->n] = strdup(path);
        if (out->p[out->n]) out->n++;
        return;
    }
    if (!S_ISDIR(st.st_mode)) return;
    DIR *d = opendir(path);
    if (!d) return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') continue;
        char sub[4096];
        snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
        walk(sub, out);
    }
    closedir(d);
}

static int in_split(const mdc_dataset_t *ds, int split, const char *key) {
    for (int sp = 0; sp < 2; sp++) {
        if (split != 2 && split != sp) continue;
        for (int i = 0; i < mdc_dataset_n_clips(ds, sp); i++)
            if (!strcmp(mdc_dataset_clip_key(ds, sp, i), key)) return 1;
    }
    return 0;
}

int mdc_cli_eval_rig(const mdc_engine_t *eng, const mdc_dataset_t *ds, const char *const *data,
                     int n_data, int split, const mdc_transition_params_t *tp_in, int windows,
                     int quiet) {
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    double rate = cfg->rate_hz;
    mdc_transition_params_t tp = *tp_in;
    tp.n_samples = 1;
    int his = tp.his ? tp.his : cfg->t_his, fut = tp.fut ? tp.fut : cfg->t_fut, gap = tp.gap;
    int L = his + gap + fut;
    paths_t ps = {0};
    for (int i = 0; i < n_data; i++) walk(data[i], &ps);
    qsort(ps.p, (size_t) ps.n, sizeof *ps.p, cmp_str);
    /* The files of the split, with their clips at the model rate. */
    int n_files = 0;
    for (int i = 0; i < ps.n; i++) {
        char key[256];
        key_of(ps.p[i], key, sizeof key);
        if (in_split(ds, split, key))
            ps.p[n_files++] = ps.p[i];
        else
            free(ps.p[i]);
    }
    ps.n = n_files;
    if (n_files == 0) {
        fprintf(stderr, "mdc eval --rig: no BVH file of the split under the --data paths\n");
        free(ps.p);
        return 1;
    }
    int per_file = windows > n_files ? (windows + n_files - 1) / n_files : 1;
    int max_windows = windows > 0 ? windows : n_files;
    mdc_ctx_t *ctx = mdc_ctx_new(eng->model, 1);
    if (!ctx) {
        fprintf(stderr, "mdc eval --rig: out of memory\n");
        free(ps.p);
        return 1;
    }
    printf("mdc eval --rig: up to %d window(s) of %d+%d+%d frames at %g Hz on the clips' own "
           "rigs, %d file(s) of the split, 1 sample, %d steps, seed %llu\n",
           max_windows, his, gap, fut, rate, n_files, tp.sample.steps,
           (unsigned long long) tp.sample.seed);
    printf("%-44s %5s %13s %13s %13s %13s %-22s %11s\n", "clip @ start (s)", "rate", "A vel/acc",
           "B vel/acc", "real vel/acc", "own p95", "worst joint (x own p95)", "fit mm");
    int n_win = 0, n_seam = 0, n_within = 0, status = 0, n_real = 0, n_real_within = 0;
    double real_acc_max = 0;
    double ratio_max = 0, fit_sum = 0, fit_worst = 0, acc_max = 0, vel_max = 0;
    long fit_n = 0;
    for (int fi = 0; fi < n_files && n_win < max_windows; fi++) {
        mdc_error_t err = {{0}};
        mdc_cli_bvh_t clip = {0};
        mdc_motion_t *m = NULL;
        mdc_rig_t *rig = NULL;
        if (mdc_cli_bvh_open(ps.p[fi], &clip, &err) < 0 ||
            mdc_bvh_to_motion(clip.bvh, clip.map, rate, &m, &err) < 0 ||
            mdc_rig_new(clip.bvh, clip.map, ps.p[fi], &rig, &err) < 0) {
            fprintf(stderr, "mdc eval --rig: %s: %s\n", ps.p[fi], err.msg);
            mdc_cli_bvh_close(&clip);
            mdc_motion_free(m);
            status = 1;
            break;
        }
        double v95 = 0, a95 = 0;
        mdc_rig_clip_p95(clip.bvh, clip.map->drop_frames, &v95, &a95);
        int room = m->n_frames - L;
        for (int w = 0; w < per_file && room >= 0 && n_win < max_windows; w++) {
            int s0 = per_file == 1 ? room / 2
                                   : (int) ((long) room * w / (per_file - 1 ? per_file - 1 : 1));
            mdc_motion_t *a = mdc_motion_slice(m, s0, his);
            mdc_motion_t *b = mdc_motion_slice(m, s0 + his + gap, fut);
            mdc_transition_t *tr = NULL;
            mdc_motion_t *res = NULL;
            mdc_rig_seq_t *seq = NULL;
            int ok = a && b && mdc_transition_new(eng, a, b, &tp, &tr, &err) == 0 &&
                     mdc_transition_run(eng, ctx, tr, NULL, NULL, NULL, &err) == 0 &&
                     mdc_transition_result(tr, 0, &res, &err) == 0;
            if (ok) {
                int h2, g2, f2;
                mdc_transition_layout(tr, &h2, &g2, &f2);
                mdc_motion_t *pa = mdc_motion_slice(res, 0, h2),
                             *pg = mdc_motion_slice(res, h2, g2),
                             *pb = mdc_motion_slice(res, h2 + g2, f2);
                mdc_rig_part_t parts[3] = {
                    {.pos = pa, .bvh = clip.bvh, .map = clip.map, .t0 = (s0 + his - h2) / rate},
                    {.pos = pg},
                    {.pos = pb, .bvh = clip.bvh, .map = clip.map, .t0 = (s0 + his + gap) / rate},
                };
                ok = pa && pg && pb && mdc_rig_sequence(rig, parts, 3, rate, NULL, &seq, &err) == 0;
                mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb);
            }
            mdc_rig_rot_stats_t rs = {0}, real = {0};
            if (ok) ok = mdc_rig_seams(seq, &rs, &err) == 0 && rs.n_seams == 2;
            /* The yardstick of the yardstick: the same figures at the same cuts of the real
             * clip (its own rows over the output's layout, nothing generated). */
            int have_real = 0;
            if (ok) {
                int r0 = (int) (s0 / rate * mdc_rig_rate(rig) + 0.5) + clip.map->drop_frames;
                int n = seq->bvh->n_frames;
                if (r0 + n <= clip.bvh->n_frames) {
                    mdc_bvh_t view = *clip.bvh;
                    view.values = clip.bvh->values + (size_t) r0 * clip.bvh->n_channels;
                    view.n_frames = n;
                    mdc_rig_seq_t fake = *seq;
                    fake.bvh = &view;
                    have_real = mdc_rig_seams(&fake, &real, NULL) == 0 && real.n_seams == 2;
                }
            }
            if (!ok) {
                fprintf(stderr, "mdc eval --rig: %s at frame %d: %s\n", ps.p[fi], s0, err.msg);
                status = 1;
            } else {
                /* The solved frames' 17 points against their targets. */
                mdc_motion_t *o = NULL;
                mdc_bvh_fk_params_t fp = mdc_bvh_fk_default_params();
                fp.translation = clip.map->translation;
                mdc_bvh_frames_t *fr = NULL;
                double fm = 0, fw = 0;
                long fn = 0;
                if (mdc_bvh_fk(seq->bvh, &fp, &fr, &err) == 0) {
                    int nj = seq->bvh->n_joints;
                    for (int f = 0; f < seq->bvh->n_frames; f++) {
                        const float *T = seq->target + (size_t) f * 51;
                        if (isnan(T[0])) continue;
                        double P[51];
                        mdc_skelmap_apply(clip.map, seq->bvh, fr->pos + (size_t) f * nj * 3,
                                          fr->rot + (size_t) f * nj * 9, P, NULL);
                        for (int j = 0; j < 17; j++) {
                            double d =
                                sqrt((P[3 * j] - T[3 * j]) * (P[3 * j] - T[3 * j]) +
                                     (P[3 * j + 1] - T[3 * j + 1]) * (P[3 * j + 1] - T[3 * j + 1]) +
                                     (P[3 * j + 2] - T[3 * j + 2]) * (P[3 * j + 2] - T[3 * j + 2]));
                            fm += d, fw = fmax(fw, d), fn++;
                        }
                    }
                }
                mdc_bvh_frames_free(fr);
                mdc_motion_free(o);
                const char *base = strrchr(ps.p[fi], '/');
                base = base ? base + 1 : ps.p[fi];
                double wr = 0;
                int wj = -1;
                for (int s = 0; s < 2; s++) {
                    if (rs.seam[s].worst_ratio > wr)
                        wr = rs.seam[s].worst_ratio, wj = rs.seam[s].worst_joint;
                    n_seam++;
                    n_within += rs.seam[s].acc <= a95;
                    if (have_real) {
                        n_real++;
                        n_real_within += real.seam[s].acc <= a95;
                        real_acc_max = fmax(real_acc_max, real.seam[s].acc / (a95 > 0 ? a95 : 1));
                    }
                    acc_max = fmax(acc_max, rs.seam[s].acc / (a95 > 0 ? a95 : 1));
                    vel_max = fmax(vel_max, rs.seam[s].vel / (v95 > 0 ? v95 : 1));
                }
                ratio_max = fmax(ratio_max, wr);
                fit_sum += fm, fit_n += fn, fit_worst = fmax(fit_worst, fw);
                char who[128];
                snprintf(who, sizeof who, "%.40s x%.2f", wj >= 0 ? seq->bvh->joints[wj].name : "-",
                         wr);
                printf("%-38.38s %5.2f %5g %6.0f/%-6.0f %6.0f/%-6.0f %6.0f/%-6.0f %6.0f/%-6.0f "
                       "%-22s %5.1f/%-5.1f\n",
                       base, s0 / rate, mdc_rig_rate(rig), rs.seam[0].vel, rs.seam[0].acc,
                       rs.seam[1].vel, rs.seam[1].acc,
                       have_real ? fmax(real.seam[0].vel, real.seam[1].vel) : NAN,
                       have_real ? fmax(real.seam[0].acc, real.seam[1].acc) : NAN, v95, a95, who,
                       fn ? 1000 * fm / fn : 0, 1000 * fw);
                n_win++;
            }
            mdc_rig_rot_stats_free(&rs);
            mdc_rig_rot_stats_free(&real);
            mdc_rig_seq_free(seq);
            mdc_motion_free(res);
            mdc_transition_free(tr);
            mdc_motion_free(a), mdc_motion_free(b);
            if (status) break;
            if (!quiet) fprintf(stderr, "\rmdc eval --rig: %d window(s)", n_win);
        }
        mdc_rig_free(rig);
        mdc_motion_free(m);
        mdc_cli_bvh_close(&clip);
        if (status) break;
    }
    if (!quiet) fprintf(stderr, "\n");
    if (n_win)
        printf("summary: %d window(s), %d seam(s); angular acceleration within the clip's own "
               "p95 at %d of %d seams; worst seam / own p95: velocity x%.2f, acceleration "
               "x%.2f; worst joint against its own p95 x%.2f; 17 points of solved frames from "
               "their targets: mean %.1f mm, worst %.1f mm; the real clips cut at the same "
               "frames: within p95 at %d of %d seams, worst x%.2f\n",
               n_win, n_seam, n_within, n_seam, vel_max, acc_max, ratio_max,
               fit_n ? 1000 * fit_sum / fit_n : 0, 1000 * fit_worst, n_real_within, n_real,
               real_acc_max);
    mdc_ctx_free(ctx);
    for (int i = 0; i < ps.n; i++) free(ps.p[i]);
    free(ps.p);
    return status;
}
