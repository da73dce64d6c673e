/*
 * mmatch.c - motion-matching transitions: a feature matrix over database segments, a GEMM
 * search, placement and seam blending (mmatch.h).
 *
 * Design. The feature matrix holds one row of MM_DIM floats per candidate (about 200: poses
 * and velocities at both ends, the end pelvis), so a database of a few hundred thousand
 * frames at stride 2 is some tens of MB, built in one pass. The search is brute force but
 * blocked: for a block of queries and a block of candidates one cblas_sgemm gives every q.f,
 * and the cost |f|^2 - 2 q.f (|q|^2 is the same for every candidate of a query) is scanned
 * for the minimum. Brute force keeps the result exact for the stride chosen (a k-d tree in
 * 200 dimensions prunes little); the cost is measured in docs/RESULTS.md. Costs are compared
 * in float from the GEMM, then the winner's cost is recomputed in double.
 */
#include "mmatch.h"

#include <cblas.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skeleton.h"

#define J MDC_H36M_JOINTS
/* pose_s (48), vel_s (48), pose_e (48), vel_e (48), pelvis velocity at s and e (3 + 3), the
 * pelvis at e (3) */
#define MM_DIM  (4 * 48 + 9)
#define Q_BLOCK 256
#define C_BLOCK 4096

struct mdc_mmatch {
    mdc_mmatch_params_t p;
    int gap;
    const mdc_motion_t *const *clips;
    int n_clips;
    long n;        /* candidates */
    int *clip_of;  /* (n) */
    int *start_of; /* (n) */
    float *feat;   /* (n, MM_DIM) */
    float *norm2;  /* (n) |f|^2 */
};

mdc_mmatch_params_t mdc_mmatch_default_params(void) {
    mdc_mmatch_params_t p = {2, 0.1, 1.0, 10};
    return p;
}

int mdc_mmatch_dim(void) {
    return MM_DIM;
}

long mdc_mmatch_n_candidates(const mdc_mmatch_t *mm) {
    return mm->n;
}

const mdc_motion_t *mdc_mmatch_candidate(const mdc_mmatch_t *mm, long c, int *start) {
    if (c < 0 || c >= mm->n) return NULL;
    if (start) *start = mm->start_of[c];
    return mm->clips[mm->clip_of[c]];
}

/* ------------------------------------------------------------------ canonical frame */

/* c = R (p - o) on the ground plane: x' = ca x - sa z, z' = sa x + ca z (dataset.c). */
typedef struct canon {
    double ca, sa, ox, oz;
} canon_t;

static canon_t canon_at(const mdc_motion_t *m, int f) {
    const float *lh = mdc_motion_at(m, f, MDC_J_L_HIP), *rh = mdc_motion_at(m, f, MDC_J_R_HIP);
    double lx = (double) lh[0] - rh[0], lz = (double) lh[2] - rh[2], n = sqrt(lx * lx + lz * lz);
    if (n < 1e-9) lx = 1, lz = 0, n = 1;
    const float *pel = mdc_motion_at(m, f, MDC_J_PELVIS);
    canon_t c = {lx / n, -lz / n, pel[0], pel[2]};
    return c;
}

static void rot(const canon_t *c, double x, double z, double *ox, double *oz) {
    *ox = c->ca * x - c->sa * z;
    *oz = c->sa * x + c->ca * z;
}

static void rot_inv(const canon_t *c, double x, double z, double *ox, double *oz) {
    *ox = c->ca * x + c->sa * z;
    *oz = -c->sa * x + c->ca * z;
}

/* out (48) <- root-relative pose of frame f rotated by c. */
static void rel_pose(const mdc_motion_t *m, int f, const canon_t *c, double *out) {
    const float *r = mdc_motion_at(m, f, 0);
    for (int j = 1; j < J; j++) {
        const float *p = mdc_motion_at(m, f, j);
        double x, z;
        rot(c, (double) p[0] - r[0], (double) p[2] - r[2], &x, &z);
        out[3 * (j - 1)] = x, out[3 * (j - 1) + 1] = (double) p[1] - r[1], out[3 * (j - 1) + 2] = z;
    }
}

/* The feature vector of frames (a - 1, a, b, b + 1) of m in the canonical frame of a. */
static void features(const mdc_motion_t *m, int a, int b, double wv, double wt, float *out) {
    const canon_t c = canon_at(m, a);
    const double rate = m->rate;
    /* a frame before a or after b that the motion lacks is the end frame itself (velocity 0) */
    const int a0 = a > 0 ? a - 1 : a, b1 = b + 1 < m->n_frames ? b + 1 : b;
    double p0[48], p1[48], p2[48], p3[48];
    rel_pose(m, a0, &c, p0), rel_pose(m, a, &c, p1);
    rel_pose(m, b, &c, p2), rel_pose(m, b1, &c, p3);
    for (int k = 0; k < 48; k++) {
        out[k] = (float) p1[k];
        out[48 + k] = (float) (wv * rate * (p1[k] - p0[k]));
        out[96 + k] = (float) p2[k];
        out[144 + k] = (float) (wv * rate * (p3[k] - p2[k]));
    }
    const int fr[4] = {a0, a, b, b1};
    double pel[4][3];
    for (int i = 0; i < 4; i++) {
        const float *p = mdc_motion_at(m, fr[i], 0);
        rot(&c, (double) p[0] - c.ox, (double) p[2] - c.oz, &pel[i][0], &pel[i][2]);
        pel[i][1] = p[1];
    }
    for (int k = 0; k < 3; k++) {
        out[192 + k] = (float) (wv * rate * (pel[1][k] - pel[0][k]));
        out[195 + k] = (float) (wv * rate * (pel[3][k] - pel[2][k]));
        out[198 + k] = (float) (wt * (k == 1 ? pel[2][1] - pel[1][1] : pel[2][k]));
    }
}

/* ------------------------------------------------------------------ index */

int mdc_mmatch_new(const mdc_motion_t *const *clips, int n, int gap, const mdc_mmatch_params_t *p,
                   mdc_mmatch_t **out, mdc_error_t *err) {
    *out = NULL;
    if (gap < 1 || p->stride < 1 || p->blend < 0 || !(p->vel_weight >= 0) || !(p->traj_weight >= 0))
        return mdc_error_set(err, MDC_EINVAL,
                             "motion matching: gap %d, stride %d, blend %d (need gap >= 1, "
                             "stride >= 1, blend >= 0, weights >= 0)",
                             gap, p->stride, p->blend);
    long total = 0;
    for (int c = 0; c < n; c++) {
        int last = clips[c]->n_frames - gap - 3; /* s in [1, last] */
        if (clips[c]->n_joints == J && last >= 1) total += (last - 1) / p->stride + 1;
    }
    if (total == 0)
        return mdc_error_set(err, MDC_ENOTFOUND,
                             "motion matching: no database clip holds a %d-frame segment", gap + 4);
    mdc_mmatch_t *mm = calloc(1, sizeof *mm);
    if (!mm) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    mm->p = *p, mm->gap = gap, mm->clips = clips, mm->n_clips = n, mm->n = total;
    mm->clip_of = malloc(sizeof(int) * (size_t) total);
    mm->start_of = malloc(sizeof(int) * (size_t) total);
    mm->feat = malloc(sizeof(float) * MM_DIM * (size_t) total);
    mm->norm2 = malloc(sizeof(float) * (size_t) total);
    if (!mm->clip_of || !mm->start_of || !mm->feat || !mm->norm2) {
        mdc_mmatch_free(mm);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for %ld motion-matching candidates",
                             total);
    }
    long k = 0;
    for (int c = 0; c < n; c++) {
        int last = clips[c]->n_frames - gap - 3;
        if (clips[c]->n_joints != J) continue;
        for (int s = 1; s <= last; s += p->stride, k++) {
            mm->clip_of[k] = c, mm->start_of[k] = s;
            float *f = mm->feat + (size_t) k * MM_DIM;
            features(clips[c], s, s + gap + 1, p->vel_weight, p->traj_weight, f);
            double s2 = 0;
            for (int d = 0; d < MM_DIM; d++) s2 += (double) f[d] * f[d];
            mm->norm2[k] = (float) s2;
        }
    }
    *out = mm;
    return MDC_OK;
}

void mdc_mmatch_free(mdc_mmatch_t *mm) {
    if (!mm) return;
    free(mm->clip_of), free(mm->start_of), free(mm->feat), free(mm->norm2);
    free(mm);
}

void mdc_mmatch_query(const mdc_mmatch_t *mm, const mdc_motion_t *m, int a, float *q) {
    features(m, a, a + mm->gap + 1, mm->p.vel_weight, mm->p.traj_weight, q);
}

/* ------------------------------------------------------------------ search */

int mdc_mmatch_search(const mdc_mmatch_t *mm, const float *q, int n,
                      const mdc_mmatch_exclude_t *exclude, long *best, double *cost,
                      mdc_error_t *err) {
    float *dots = malloc(sizeof(float) * Q_BLOCK * C_BLOCK);
    float *bestc = malloc(sizeof(float) * Q_BLOCK);
    int *ex = malloc(sizeof(int) * Q_BLOCK);
    if (!dots || !bestc || !ex) {
        free(dots), free(bestc), free(ex);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for the motion-matching search");
    }
    int rc = MDC_OK;
    for (int q0 = 0; q0 < n && rc == MDC_OK; q0 += Q_BLOCK) {
        const int nq = n - q0 < Q_BLOCK ? n - q0 : Q_BLOCK;
        for (int i = 0; i < nq; i++) {
            bestc[i] = INFINITY, best[q0 + i] = -1, ex[i] = -1;
            if (exclude && exclude[q0 + i].clip)
                for (int c = 0; c < mm->n_clips; c++)
                    if (mm->clips[c] == exclude[q0 + i].clip) ex[i] = c;
        }
        for (long c0 = 0; c0 < mm->n; c0 += C_BLOCK) {
            const int nc = mm->n - c0 < C_BLOCK ? (int) (mm->n - c0) : C_BLOCK;
            /* dots (nq, nc) = Q (nq, D) F^T (D, nc) */
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, nq, nc, MM_DIM, 1.0f,
                        q + (size_t) q0 * MM_DIM, MM_DIM, mm->feat + (size_t) c0 * MM_DIM, MM_DIM,
                        0.0f, dots, nc);
            for (int i = 0; i < nq; i++) {
                const float *row = dots + (size_t) i * nc;
                for (int j = 0; j < nc; j++) {
                    float v = mm->norm2[c0 + j] - 2 * row[j];
                    if (!(v < bestc[i])) continue;
                    if (mm->clip_of[c0 + j] == ex[i]) {
                        /* segment frames [s - 1, s + gap + 3) against [from, to) */
                        const int s0 = mm->start_of[c0 + j] - 1, s1 = s0 + mm->gap + 4;
                        if (s0 < exclude[q0 + i].to && exclude[q0 + i].from < s1) continue;
                    }
                    bestc[i] = v, best[q0 + i] = c0 + j;
                }
            }
        }
        for (int i = 0; i < nq; i++) {
            if (best[q0 + i] < 0) {
                rc = mdc_error_set(err, MDC_ENOTFOUND,
                                   "motion matching: query %d has no candidate outside its own "
                                   "clip",
                                   q0 + i);
                break;
            }
            if (cost) {
                const float *f = mm->feat + (size_t) best[q0 + i] * MM_DIM;
                const float *qq = q + (size_t) (q0 + i) * MM_DIM;
                double s = 0;
                for (int d = 0; d < MM_DIM; d++)
                    s += ((double) f[d] - qq[d]) * ((double) f[d] - qq[d]);
                cost[q0 + i] = s;
            }
        }
    }
    free(dots), free(bestc), free(ex);
    return rc;
}

/* ------------------------------------------------------------------ placement and blending */

static double smooth_weight(int t, int n) {
    if (n <= 0) return 0;
    double x = 1.0 - (double) t / (n + 1);
    if (x <= 0) return 0;
    return x * x * (3 - 2 * x);
}

int mdc_mmatch_apply(const mdc_mmatch_t *mm, long c, mdc_motion_t *m, int first, int gap) {
    const mdc_motion_t *src = mm->clips[mm->clip_of[c]];
    const int s = mm->start_of[c], a = first - 1, b = first + gap;
    const canon_t cs = canon_at(src, s), ca = canon_at(m, a);
    /* placed segment frames s .. s + gap + 1 -> seg (gap + 2, J, 3) */
    double *seg = malloc(sizeof(double) * (size_t) (gap + 2) * J * 3);
    if (!seg) return MDC_ENOMEM; /* nothing written */
    for (int t = 0; t <= gap + 1; t++)
        for (int j = 0; j < J; j++) {
            const float *p = mdc_motion_at(src, s + t, j);
            double x, z, wx, wz;
            rot(&cs, (double) p[0] - cs.ox, (double) p[2] - cs.oz, &x, &z);
            rot_inv(&ca, x, z, &wx, &wz);
            double *o = seg + ((size_t) t * J + j) * 3;
            o[0] = wx + ca.ox, o[1] = p[1], o[2] = wz + ca.oz;
        }
    double dA[J][3], dB[J][3];
    for (int j = 0; j < J; j++)
        for (int k = 0; k < 3; k++) {
            dA[j][k] = mdc_motion_at(m, a, j)[k] - seg[((size_t) 0 * J + j) * 3 + k];
            dB[j][k] = mdc_motion_at(m, b, j)[k] - seg[((size_t) (gap + 1) * J + j) * 3 + k];
        }
    const int nb = mm->p.blend < gap ? mm->p.blend : gap;
    for (int t = 1; t <= gap; t++) {
        const double u = (double) t / (gap + 1);
        const double wa = smooth_weight(t, nb), wb = smooth_weight(gap + 1 - t, nb);
        for (int j = 0; j < J; j++) {
            float *o = mdc_motion_at(m, a + t, j);
            for (int k = 0; k < 3; k++) {
                double root = (1 - u) * dA[0][k] + u * dB[0][k];
                double pose = wa * (dA[j][k] - dA[0][k]) + wb * (dB[j][k] - dB[0][k]);
                o[k] = (float) (seg[((size_t) t * J + j) * 3 + k] + root + pose);
            }
        }
    }
    free(seg);
    return MDC_OK;
}
