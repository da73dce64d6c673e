/*
 * rigout.c - the --rig flag of mdc complete and mdc compose (rigout.h).
 *
 * The rig is resolved and checked before any sampling, so a rig that cannot be used costs
 * nothing and writes nothing. The report's yardstick is each clip's own motion: the 95th
 * percentile of angular speed and acceleration over all joints of the whole clip files (for
 * position-only clips, the clip frames of the output).
 */
#include "rigout.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "compose.h"
#include "layout.h"

int mdc_cli_is_bvh(const char *path) {
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    return dot && (!slash || dot > slash) && strcasecmp(dot + 1, "bvh") == 0;
}

int mdc_cli_bvh_open(const char *path, mdc_cli_bvh_t *out, mdc_error_t *err) {
    memset(out, 0, sizeof *out);
    if (!mdc_cli_is_bvh(path)) return 0;
    int rc = mdc_bvh_load(path, &out->bvh, err);
    if (rc == MDC_OK) rc = mdc_skelmap_detect(out->bvh, &out->map, err);
    if (rc < 0) mdc_cli_bvh_close(out);
    return rc;
}

void mdc_cli_bvh_close(mdc_cli_bvh_t *b) {
    mdc_bvh_free(b->bvh);
    memset(b, 0, sizeof *b);
}

static const char *base(const char *p) {
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

int mdc_cli_rig_open(const char *cmd, const char *spec, const char *const *paths,
                     const mdc_cli_bvh_t *clips, int n_clips, mdc_cli_rig_t *r) {
    memset(r, 0, sizeof *r);
    if (!spec || !strcmp(spec, "none")) return 0;
    mdc_error_t err = {{0}};
    const mdc_bvh_t *bvh = NULL;
    const mdc_skelmap_t *map = NULL;
    const char *name = spec;
    if (!strcmp(spec, "a") || !strcmp(spec, "b")) {
        int k = spec[0] - 'a';
        if (k >= n_clips || !clips[k].bvh) {
            fprintf(stderr,
                    "mdc %s: --rig %s: clip %c (%s) is not a BVH file, so it has no rig; pass "
                    "--rig %s, --rig FILE.bvh or --rig none\n",
                    cmd, spec, 'A' + k, k < n_clips ? paths[k] : "absent", k == 0 ? "b" : "a");
            return 2;
        }
        bvh = clips[k].bvh, map = clips[k].map, name = paths[k];
        r->map = map;
        snprintf(r->label, sizeof r->label, "clip %c's skeleton (%.40s)", 'A' + k, base(name));
    } else {
        if (!mdc_cli_is_bvh(spec)) {
            fprintf(stderr, "mdc %s: --rig %s: expected a, b, none or a .bvh file\n", cmd, spec);
            return 2;
        }
        if (mdc_cli_bvh_open(spec, &r->own, &err) < 0) {
            fprintf(stderr, "mdc %s: --rig %s: %s\n", cmd, spec, err.msg);
            return 2;
        }
        bvh = r->own.bvh, map = r->own.map;
        r->map = map;
        snprintf(r->label, sizeof r->label, "%.60s", base(spec));
    }
    if (mdc_rig_new(bvh, map, name, &r->rig, &err) < 0) {
        fprintf(stderr, "mdc %s: %s\n", cmd, err.msg);
        mdc_cli_rig_close(r);
        return 2;
    }
    return 0;
}

void mdc_cli_rig_close(mdc_cli_rig_t *r) {
    mdc_rig_free(r->rig);
    mdc_cli_bvh_close(&r->own);
    r->rig = NULL;
}

static void put_vec(FILE *f, const double *v, int first) {
    fprintf(f, "%s[%.6g,%.6g,%.6g]", first ? "" : ",", v[0], v[1], v[2]);
}

/* The --rig-joints JSON (rigout.h). */
static int write_joints(const mdc_cli_rig_t *r, const mdc_rig_seq_t *seq, const char *path,
                        mdc_error_t *err) {
    const mdc_bvh_t *b = seq->bvh;
    mdc_bvh_fk_params_t fp = mdc_bvh_fk_default_params();
    fp.translation = r->map->translation;
    mdc_bvh_frames_t *fr = NULL;
    int rc = mdc_bvh_fk(b, &fp, &fr, err);
    if (rc < 0) return rc;
    FILE *f = fopen(path, "w");
    if (!f) {
        mdc_bvh_frames_free(fr);
        return mdc_error_set(err, MDC_EIO, "cannot write %s", path);
    }
    int nj = b->n_joints;
    fprintf(f, "{\"rate\": %.9g, \"scale\": %.9g, \"joints\": [", 1.0 / b->frame_time,
            r->map->scale);
    for (int k = 0; k < nj; k++) fprintf(f, "%s\"%s\"", k ? "," : "", b->joints[k].name);
    fprintf(f, "],\n\"mapped\": [");
    for (int k = 0; k < nj; k++) fprintf(f, "%s%d", k ? "," : "", mdc_rig_is_mapped(r->rig, k));
    fprintf(f, "],\n\"end_site\": [");
    for (int k = 0; k < nj; k++) fprintf(f, "%s%d", k ? "," : "", b->joints[k].is_end_site);
    fprintf(f, "],\n\"generated\": [");
    for (int i = 0; i < b->n_frames; i++)
        fprintf(f, "%s%d", i ? "," : "", !isnan(seq->target[(size_t) i * 51]));
    fprintf(f, "],\n\"positions\": [");
    for (int i = 0; i < b->n_frames; i++) {
        fprintf(f, "%s\n[", i ? "," : "");
        for (int k = 0; k < nj; k++) put_vec(f, fr->pos + ((size_t) i * nj + k) * 3, k == 0);
        fprintf(f, "]");
    }
    fprintf(f, "],\n\"points17\": [");
    for (int i = 0; i < b->n_frames; i++) {
        double out[51];
        mdc_skelmap_apply(r->map, b, fr->pos + (size_t) i * nj * 3, fr->rot + (size_t) i * nj * 9,
                          out, NULL);
        fprintf(f, "%s\n[", i ? "," : "");
        for (int h = 0; h < 17; h++) put_vec(f, out + 3 * h, h == 0);
        fprintf(f, "]");
    }
    fprintf(f, "],\n\"target17\": [");
    for (int i = 0; i < b->n_frames; i++) {
        const float *t = seq->target + (size_t) i * 51;
        fprintf(f, "%s\n", i ? "," : "");
        if (isnan(t[0])) {
            fprintf(f, "null");
            continue;
        }
        fprintf(f, "[");
        for (int h = 0; h < 17; h++) {
            double v[3] = {t[3 * h], t[3 * h + 1], t[3 * h + 2]};
            put_vec(f, v, h == 0);
        }
        fprintf(f, "]");
    }
    fprintf(f, "]}\n");
    mdc_bvh_frames_free(fr);
    if (fclose(f) != 0) return mdc_error_set(err, MDC_EIO, "cannot write %s", path);
    return MDC_OK;
}

int mdc_cli_rig_write(const char *cmd, const mdc_cli_rig_t *r, const mdc_rig_part_t *parts,
                      int n_parts, double model_rate, const char *path, const char *joints_path,
                      const mdc_cli_bvh_t *clips, int n_clips, int verbose,
                      mdc_cli_rig_report_t *rep) {
    mdc_error_t err = {{0}};
    mdc_rig_seq_t *seq = NULL;
    mdc_rig_params_t p = mdc_rig_default_params();
    if (mdc_rig_sequence(r->rig, parts, n_parts, model_rate, &p, &seq, &err) < 0 ||
        mdc_bvh_save(seq->bvh, path, 9, &err) < 0) {
        fprintf(stderr, "mdc %s: %s: %s\n", cmd, path, err.msg);
        mdc_rig_seq_free(seq);
        return 1;
    }
    if (joints_path && write_joints(r, seq, joints_path, &err) < 0) {
        fprintf(stderr, "mdc %s: %s: %s\n", cmd, joints_path, err.msg);
        mdc_rig_seq_free(seq);
        return 1;
    }
    mdc_rig_rot_stats_t rs;
    if (mdc_rig_seams(seq, &rs, &err) < 0) {
        fprintf(stderr, "mdc %s: %s\n", cmd, err.msg);
        mdc_rig_seq_free(seq);
        return 1;
    }
    /* The yardstick: the clip files' own motion when they are BVH. */
    double v95 = 0, a95 = 0;
    int n_own = 0;
    for (int k = 0; k < n_clips; k++) {
        double v, a;
        if (!clips[k].bvh) continue;
        if (mdc_rig_clip_p95(clips[k].bvh, clips[k].map ? clips[k].map->drop_frames : 0, &v, &a) ==
            MDC_OK)
            v95 = v > v95 ? v : v95, a95 = a > a95 ? a : a95, n_own++;
    }
    if (n_own == 0) v95 = rs.clip_vel_p95, a95 = rs.clip_acc_p95;
    int n_copied = 0;
    for (int k = 0; k < n_parts; k += 2) n_copied += seq->copied[k];
    printf("wrote %s on %s: %d frames at %g Hz, %d joints; %d of %d clip parts are their "
           "file's own rows",
           path, r->label, seq->bvh->n_frames, mdc_rig_rate(r->rig), mdc_rig_n_joints(r->rig),
           n_copied, (n_parts + 1) / 2);
    for (int k = 0; k < n_parts; k += 2)
        if (!seq->copied[k]) printf(", clip %d retargeted x%.3f", k / 2, seq->scale[k]);
    for (int k = 0; k < n_parts; k += 2)
        if (seq->copied[k])
            printf("%s clip %d = rows %d..%d of its file", k ? "," : ";", k / 2, seq->row0[k],
                   seq->row0[k] + seq->first[k + 1] - seq->first[k] - 1);
    int *counts = malloc(sizeof(int) * (size_t) n_parts);
    if (!counts) {
        fprintf(stderr, "\nmdc %s: out of memory\n", cmd);
        mdc_rig_rot_stats_free(&rs);
        mdc_rig_seq_free(seq);
        return 1;
    }
    printf("\nrig layout ");
    for (int k = 0; k < n_parts; k++) {
        counts[k] = seq->first[k + 1] - seq->first[k];
        printf("%s%d", k ? "," : "", counts[k]);
    }
    char lpath[4096];
    mdc_cli_layout_path(path, lpath, sizeof lpath);
    printf(" (frames at %g Hz; in %s, which mdc render reads)\n", mdc_rig_rate(r->rig), lpath);
    int lrc = mdc_cli_layout_write(path, mdc_rig_rate(r->rig), counts, n_parts, NULL, &err);
    free(counts);
    if (lrc < 0) {
        fprintf(stderr, "mdc %s: %s\n", cmd, err.msg);
        mdc_rig_rot_stats_free(&rs);
        mdc_rig_seq_free(seq);
        return 1;
    }
    double wv = 0, wa = 0, wr = 0;
    int wj = -1;
    for (int s = 0; s < rs.n_seams; s++) {
        wv = rs.seam[s].vel > wv ? rs.seam[s].vel : wv;
        wa = rs.seam[s].acc > wa ? rs.seam[s].acc : wa;
        if (rs.seam[s].worst_ratio > wr) wr = rs.seam[s].worst_ratio, wj = rs.seam[s].worst_joint;
    }
    printf("rig seams (rotation, every joint): worst angular velocity %.0f deg/s, acceleration "
           "%.0f deg/s^2; the clips' own p95 %.0f deg/s, %.0f deg/s^2; worst joint relative to "
           "its own p95: %s (x%.2f)\n",
           wv, wa, v95, a95, wj >= 0 ? seq->bvh->joints[wj].name : "-", wr);
    if (rep) {
        *rep = (mdc_cli_rig_report_t){.frames = seq->bvh->n_frames,
                                      .rate = mdc_rig_rate(r->rig),
                                      .vel = wv,
                                      .acc = wa,
                                      .vel95 = v95,
                                      .acc95 = a95,
                                      .worst_ratio = wr};
        snprintf(rep->worst_joint, sizeof rep->worst_joint, "%s",
                 wj >= 0 ? seq->bvh->joints[wj].name : "-");
    }
    if (verbose)
        for (int s = 0; s < rs.n_seams; s++)
            printf("  seam %d (%s of junction %d): vel %.0f deg/s, acc %.0f deg/s^2, worst "
                   "joint %s (x%.2f its p95)\n",
                   s, s % 2 ? "into the next clip" : "out of the clip", s / 2, rs.seam[s].vel,
                   rs.seam[s].acc,
                   rs.seam[s].worst_joint >= 0 ? seq->bvh->joints[rs.seam[s].worst_joint].name
                                               : "-",
                   rs.seam[s].worst_ratio);
    mdc_rig_rot_stats_free(&rs);
    mdc_rig_seq_free(seq);
    return 0;
}

int mdc_cli_rig_write_compose(const char *cmd, const mdc_cli_rig_t *r, const mdc_compose_t *c,
                              const mdc_compose_clip_t *clips, const mdc_cli_bvh_t *bvhs,
                              int n_clips, int sample, const char *path, const char *joints_path,
                              int verbose) {
    int n_parts = 2 * n_clips - 1, status = 1;
    double rate = mdc_compose_rate(c);
    mdc_rig_part_t *parts = calloc((size_t) n_parts, sizeof *parts);
    mdc_motion_t **gaps = calloc((size_t) n_clips, sizeof *gaps);
    mdc_error_t err = {{0}};
    if (!parts || !gaps) {
        fprintf(stderr, "mdc %s: out of memory\n", cmd);
        goto done;
    }
    for (int k = 0; k < n_clips; k++) {
        const mdc_motion_t *placed = mdc_compose_clip(c, k);
        mdc_rig_part_t *pt = &parts[2 * k];
        pt->pos = placed;
        pt->bvh = bvhs[k].bvh;
        pt->map = bvhs[k].map;
        pt->t0 = clips[k].first / rate;
        mdc_placement_t how = {0};
        mdc_compose_placement(c, k, &how); /* k is in range: no error */
        pt->yaw = how.yaw, pt->dx = how.dx, pt->dz = how.dz;
        if (k + 1 < n_clips) {
            if (mdc_compose_gap(c, k, sample, &gaps[k], &err) < 0) {
                fprintf(stderr, "mdc %s: junction %d: %s\n", cmd, k, err.msg);
                goto done;
            }
            parts[2 * k + 1].pos = gaps[k];
        }
    }
    status = mdc_cli_rig_write(cmd, r, parts, n_parts, rate, path, joints_path, bvhs, n_clips,
                               verbose, NULL);
done:
    for (int k = 0; gaps && k < n_clips; k++) mdc_motion_free(gaps[k]);
    free(gaps);
    free(parts);
    return status;
}
