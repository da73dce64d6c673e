/*
 * rig.c - sequences written on a full BVH rig: copied clip rows, solved generated frames.
 *
 * Design. A pose of the rig is a local rotation q (unit quaternion) and a local translation t
 * (the OFFSET, or the position channels) per joint; a BVH row is the same pose as channel
 * values. Rows of clips that share the rig are copied; every other frame is solved from 17
 * target positions starting from a base pose:
 *
 *   - Drivers. For each bone of the 17-joint skeleton (parent p -> child j) the driver is the
 *     deepest rig joint D with three rotation channels such that every rig joint p's rule
 *     reads lies in D's subtree (D included) and every joint j's rule reads lies strictly
 *     below D (or is D itself for an offset rule, which turns with D). Rotating D then turns
 *     the bone vector rigidly about D's position. Hip -> knee is driven by the thigh joint,
 *     knee -> ankle by the shin; the three bones out of the pelvis share the root (or hips)
 *     joint, the shoulders the chest joint. mdc_rig_new computes this once per rig.
 *   - Solve. Top-down over the drivers (file order, parents first). A driver with one bone
 *     gets the minimal world rotation (swing) that turns its current bone vector onto the
 *     target direction, so the twist about the bone is the base pose's. A branching driver
 *     with a left/right pair (hips, shoulders) turns the line from the right to the left
 *     child exactly onto its target and takes the roll about that line from all its bones
 *     by least squares (one angle, closed form); other multi-bone drivers take Horn's
 *     quaternion fit, with a small pull towards no change. Held points: where a driver also
 *     moves a point whose bone an ancestor driver already aimed (the chest moves the thorax
 *     point the abdomen aimed), that point's position (its parent point plus the target
 *     vector) joins the fit. Links: an unmapped joint with rotation channels between a
 *     branching driver and a child (a collar, a buttock) then swings, at most 20 degrees,
 *     so the child sits on its target relative to its parent point. A second sweep
 *     (params.passes) settles the rest; limbs are exact after the last sweep. After each
 *     sweep the joint that carries the pelvis (the deepest joint with position channels at
 *     or above the pelvis rule's joints) is shifted so the pelvis point is on its target.
 *   - Torso positions. Aiming each bone from its parent point leaves the torso points off
 *     their targets wherever the rig's distances between them change with the pose (a spine
 *     point halfway between two rotating joints, a chest that bends): the errors add up
 *     along the chain (1-3 cm at the shoulders). So a frame on the rig's own layout (not
 *     retargeted) gets one sweep, then a joint fit (fit_torso): the rotations of every torso
 *     driver and of their links (collars, buttocks) and the pelvis carrier's translation,
 *     least squares on the torso points' absolute targets (pelvis, hips, spine to head,
 *     shoulders; Levenberg-Marquardt, each joint held weakly to where the sweep left it),
 *     and the limbs are aimed again, so their directions stay exact (next to a seam the
 *     holds are strong, so joints the clips keep still start moving gently). Fitting one
 *     driver at a time instead (each spine, neck and head driver turned to its own points'
 *     best fit, the chest and collars left as the sweep aimed them) left the CMU shoulders
 *     2.2 cm off on a generated 03_01 -> 03_02; the joint fit 6.2 mm.
 *   - Retargeted frames (a clip not on the rig, and gaps next to one): tables disagree on
 *     what some points mean (the neck point is the skull base in one, the eyes in another;
 *     the hips sit above or below the pelvis joint), so there the thorax -> head-top
 *     direction is aimed instead of neck and head separately, the pelvis roll comes from the
 *     spine alone, the hips get no links, and the lower ankle is put on the scaled motion's
 *     height by moving the pelvis. A gap between a clip on the rig and a retargeted one
 *     blends both solves by how far each frame is from the clip on the rig.
 * Known limits: joints with one or two rotation channels are refused; a bone whose vector
 * no rig joint can turn rigidly (a rule mixing joints of two branches) has no driver and
 * follows the base pose (mdc_rig_driver says which); the rig's bones keep their own lengths,
 * so when proportions differ only directions follow the motion.
 */
#include "rig.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion_internal.h"
#include "skeleton.h"

#define MAX_BONES    8    /* bones per driver */
#define LINK_MAX_DEG 20.0 /* largest swing of a link joint per solve (see the links) */
#define CLIP_PASSES  4    /* sweeps of a retargeted clip's first frame, x params.passes */
/* The torso fit (fit_torso): iterations, the most joints it turns, how strongly (squared
 * metres per squared radian) a driver and a link (collar, buttock) are held to where the
 * sweep left them, and the smallest damping. The holds only keep what the points leave free
 * (a twist about a bone) where it was: a driver's lever arms are 0.1-0.5 m, so 1e-6 is a
 * pull of 1e-4 to 1e-5 against the points' own; a link is held ten times more, so a collar
 * turns where the chest alone cannot place both shoulders. Six iterations: on the generated
 * pairs of tests/cli/rig.sh the worst point is where forty put it to 0.6 mm (CMU 03_01 ->
 * 03_02 9.9 mm with both, the Bandai walk -> bow 2.8 against 2.2 mm). */
#define FIT_ITERS       6
#define FIT_MAX_JOINTS  16
#define FIT_POINTS      9
#define FIT_HOLD_DRIVER 1e-6
#define FIT_HOLD_LINK   1e-5
#define FIT_MU0         3e-4
/* Next to a seam the holds are FIT_SEAM_HOLD times stronger, released quadratically over
 * FIT_SEAM_S seconds of the gap: the fit moves joints the clips hold still (Bandai's Spine,
 * CMU's collars), and starting to move them at the seam's frame is a jolt. Chosen on the
 * validation split (mdc eval --rig --gap 60 --seed 1, 104 Bandai and 10 CMU windows): the
 * worst joint against its own p95 x28.74 -> x10.45 (Bandai) and x10.93 -> x5.46 (CMU), the
 * 17 points unchanged (mean 0.8 / 0.7 mm, worst 13.6 / 6.4 mm). */
#define FIT_SEAM_HOLD 1e5
#define FIT_SEAM_S    0.1

/* The points of the torso fit: the pelvis, hips, spine to head, shoulders. */
static const int fit_point[FIT_POINTS] = {MDC_J_PELVIS, MDC_J_R_HIP,      MDC_J_L_HIP,
                                          MDC_J_SPINE,  MDC_J_THORAX,     MDC_J_NECK,
                                          MDC_J_HEAD,   MDC_J_L_SHOULDER, MDC_J_R_SHOULDER};

typedef struct rule {
    int kind, n;
    int src[MDC_SKELMAP_MAX_SRC];
    double vec[3];
} rule_t;

typedef struct driver {
    int joint;
    int n_bones;
    int bone[MAX_BONES]; /* 17-joint child j of each bone */
    int link[MAX_BONES]; /* unmapped joint between the driver and that child, or -1 */
    int n_held;
    int held[MAX_BONES]; /* points an earlier driver aimed that this one moves (below) */
} driver_t;

struct mdc_rig {
    char name[256];
    int nj;
    mdc_bvh_joint_t *joints; /* (nj) */
    int n_channels;
    int translation;
    double rate;
    double axes_m[9]; /* out = axes_m file (signed permutation), then x scale */
    double scale;
    rule_t rule[MDC_H36M_JOINTS];
    int driver_of[MDC_H36M_JOINTS];
    int n_drivers;
    driver_t drv[MDC_H36M_JOINTS];
    int mover;    /* joint whose translation carries the pelvis */
    int *rot_ax;  /* (nj, 3) rotation axes in channel order */
    int *rot_col; /* (nj, 3) columns of those channels in a row */
    unsigned char *mapped;
    double *ref_row; /* (n_channels) reference pose */
    double *ref_q, *ref_t;
    double size; /* sum of |OFFSET|, file units */
    double leg;  /* metres */
    /* The torso fit (fit_torso): the joints it turns, in file order, how strongly each is
     * held to where the sweeps left it, and for each of them and each torso point the
     * weight of every source joint of that point's rule that the joint's rotation moves. */
    int n_fit;
    int fit_joint[FIT_MAX_JOINTS];
    double fit_hold[FIT_MAX_JOINTS];
    double fit_move[FIT_MAX_JOINTS][FIT_POINTS][MDC_SKELMAP_MAX_SRC];
    double fit_shift[FIT_POINTS][MDC_SKELMAP_MAX_SRC]; /* moved by the mover's translation */
};

mdc_rig_params_t mdc_rig_default_params(void) {
    mdc_rig_params_t p = {0};
    p.passes = 2;
    p.carry_s = 0.1;
    return p;
}

/* ======================================================================= pose helpers ===== */

static void row_to_pose(const mdc_rig_t *rig, const double *row, double *q, double *t) {
    for (int i = 0; i < rig->nj; i++) {
        const mdc_bvh_joint_t *j = &rig->joints[i];
        double *ti = t + 3 * i, *qi = q + 4 * i;
        memcpy(ti, j->offset, 3 * sizeof(double));
        mdc__q_identity(qi);
        for (int c = 0; c < j->n_channels; c++) {
            double v = row[j->first_channel + c];
            int k = j->channel[c];
            if (k < 3) {
                ti[k] = rig->translation == MDC_BVH_TRANSLATION_ADD ? ti[k] + v : v;
            } else {
                double r[4];
                mdc__q_axis(r, k - 3, v * (MDC__PI / 180.0));
                mdc__q_mul(qi, qi, r);
            }
        }
        mdc__q_normalize(qi);
    }
}

/* Channel values of a pose; rotations nearest prev (a row, or NULL). */
static void pose_to_row(const mdc_rig_t *rig, const double *q, const double *t, const double *prev,
                        double *row) {
    for (int i = 0; i < rig->nj; i++) {
        const mdc_bvh_joint_t *j = &rig->joints[i];
        for (int c = 0; c < j->n_channels; c++) {
            int k = j->channel[c];
            if (k < 3)
                row[j->first_channel + c] = rig->translation == MDC_BVH_TRANSLATION_ADD
                                                ? t[3 * i + k] - j->offset[k]
                                                : t[3 * i + k];
        }
        const int *col = rig->rot_col + 3 * i;
        if (col[0] < 0) continue;
        double pv[3], out[3];
        if (prev)
            for (int a = 0; a < 3; a++) pv[a] = prev[col[a]];
        mdc__euler_continuous(q + 4 * i, rig->rot_ax + 3 * i, prev ? pv : NULL, out);
        for (int a = 0; a < 3; a++) row[col[a]] = out[a];
    }
}

static void fk(const mdc_rig_t *rig, const double *q, const double *t, double *wp, double *wq) {
    for (int i = 0; i < rig->nj; i++) {
        int p = rig->joints[i].parent;
        if (p < 0) {
            memcpy(wp + 3 * i, t + 3 * i, 3 * sizeof(double));
            memcpy(wq + 4 * i, q + 4 * i, 4 * sizeof(double));
        } else {
            double v[3];
            mdc__q_rotate(v, wq + 4 * p, t + 3 * i);
            for (int a = 0; a < 3; a++) wp[3 * i + a] = wp[3 * p + a] + v[a];
            mdc__q_mul(wq + 4 * i, wq + 4 * p, q + 4 * i);
        }
    }
}

/* The 17 rule points in file space (file units, file axes). */
static void rule_points(const mdc_rig_t *rig, const double *wp, const double *wq, double *X) {
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        const rule_t *r = &rig->rule[h];
        double *p = X + 3 * h;
        const double *a = wp + 3 * r->src[0];
        switch (r->kind) {
        case MDC_SKELMAP_MEAN:
            p[0] = p[1] = p[2] = 0;
            for (int k = 0; k < r->n; k++)
                for (int c = 0; c < 3; c++) p[c] += wp[3 * r->src[k] + c] / r->n;
            break;
        case MDC_SKELMAP_OFFSET: {
            double v[3];
            mdc__q_rotate(v, wq + 4 * r->src[0], r->vec);
            for (int c = 0; c < 3; c++) p[c] = a[c] + v[c];
            break;
        }
        case MDC_SKELMAP_LERP: {
            const double *b = wp + 3 * r->src[1];
            for (int c = 0; c < 3; c++) p[c] = a[c] + r->vec[0] * (b[c] - a[c]);
            break;
        }
        default:
            memcpy(p, a, 3 * sizeof(double));
        }
    }
}

/* out space (metres, +Y up) <-> file space, vectors (no scale) and points. */
static void to_file_vec(const mdc_rig_t *rig, const double *o, double *f) {
    for (int a = 0; a < 3; a++)
        f[a] = rig->axes_m[a] * o[0] + rig->axes_m[3 + a] * o[1] + rig->axes_m[6 + a] * o[2];
}
static void to_out_vec(const mdc_rig_t *rig, const double *f, double *o) {
    for (int k = 0; k < 3; k++)
        o[k] = rig->axes_m[3 * k] * f[0] + rig->axes_m[3 * k + 1] * f[1] +
               rig->axes_m[3 * k + 2] * f[2];
}

static void q_between(double q[4], const double a[3], const double b[3]) {
    double c[3];
    mdc__cross3(c, a, b);
    double d = mdc__dot3(a, b);
    if (d < -1 + 1e-12) {
        double axis[3] = {0, -a[2], a[1]};
        if (mdc__norm3(axis) < 1e-6) axis[0] = a[2], axis[1] = 0, axis[2] = -a[0];
        double n = mdc__norm3(axis);
        q[0] = 0, q[1] = axis[0] / n, q[2] = axis[1] / n, q[3] = axis[2] / n;
        return;
    }
    q[0] = 1 + d, q[1] = c[0], q[2] = c[1], q[3] = c[2];
    mdc__q_normalize(q);
}

/* Eigenvector of the largest eigenvalue of a symmetric 4x4 matrix (cyclic Jacobi). */
static void sym4_top(double A[4][4], double v[4]) {
    double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 30; sweep++) {
        double off = 0;
        for (int i = 0; i < 4; i++)
            for (int j = i + 1; j < 4; j++) off += A[i][j] * A[i][j];
        if (off < 1e-30) break;
        for (int p = 0; p < 4; p++)
            for (int r = p + 1; r < 4; r++) {
                if (fabs(A[p][r]) < 1e-300) continue;
                double th = 0.5 * (A[r][r] - A[p][p]) / A[p][r];
                double tt = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
                double c = 1 / sqrt(tt * tt + 1), s = tt * c;
                for (int k = 0; k < 4; k++) {
                    double akp = A[k][p], akr = A[k][r];
                    A[k][p] = c * akp - s * akr, A[k][r] = s * akp + c * akr;
                }
                for (int k = 0; k < 4; k++) {
                    double apk = A[p][k], ark = A[r][k];
                    A[p][k] = c * apk - s * ark, A[r][k] = s * apk + c * ark;
                }
                for (int k = 0; k < 4; k++) {
                    double vkp = V[k][p], vkr = V[k][r];
                    V[k][p] = c * vkp - s * vkr, V[k][r] = s * vkp + c * vkr;
                }
            }
    }
    int best = 0;
    for (int i = 1; i < 4; i++)
        if (A[i][i] > A[best][best]) best = i;
    for (int k = 0; k < 4; k++) v[k] = V[k][best];
}

/* Rotation q that best turns vectors v[k] onto u[k] (Horn 1987, closed form by quaternions):
 * maximises sum u . (q v q*). reg adds that much of the identity pairing (no change). */
static void q_fit(double q[4], const double (*v)[3], const double (*u)[3], int n, double reg) {
    double S[3][3] = {{reg, 0, 0}, {0, reg, 0}, {0, 0, reg}};
    for (int k = 0; k < n; k++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) S[a][b] += v[k][a] * u[k][b];
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]},
    };
    sym4_top(N, q);
    if (q[0] < 0)
        for (int k = 0; k < 4; k++) q[k] = -q[k];
    mdc__q_normalize(q);
}

/* q^x for a unit quaternion (shorter arc). */
static void q_pow(double out[4], const double q[4], double x) {
    double w = q[0], s = 1;
    if (w < 0) w = -w, s = -1;
    if (w > 1) w = 1;
    double th = acos(w), sn = sin(th);
    if (sn < 1e-12) {
        mdc__q_identity(out);
        return;
    }
    double a = th * x;
    out[0] = cos(a);
    for (int k = 1; k < 4; k++) out[k] = s * q[k] / sn * sin(a);
}

/* Rotation vector (radians) of a unit quaternion, shorter arc. */
static void q_log(double out[3], const double q[4]) {
    double w = q[0], s = 1;
    if (w < 0) w = -w, s = -1;
    if (w > 1) w = 1;
    double th = 2 * acos(w), sn = sqrt(fmax(0, 1 - w * w));
    double f = sn < 1e-12 ? 2 : th / sn;
    for (int k = 0; k < 3; k++) out[k] = s * q[k + 1] * f;
}

/* ================================================================================ rig ===== */

static int is_anc_or_self(const mdc_rig_t *rig, int a, int b) {
    for (int k = b; k >= 0; k = rig->joints[k].parent)
        if (k == a) return 1;
    return 0;
}

/* 1 for the child of a limb bone (thigh, shin, upper arm, forearm). */
static int limb_bone(int j) {
    return j == MDC_J_R_KNEE || j == MDC_J_R_ANKLE || j == MDC_J_L_KNEE || j == MDC_J_L_ANKLE ||
           j == MDC_J_L_ELBOW || j == MDC_J_L_WRIST || j == MDC_J_R_ELBOW || j == MDC_J_R_WRIST;
}

/* Weight of source e of a rule in its point (a mean, a lerp's two ends, one joint). */
static double rule_weight(const rule_t *r, int e) {
    if (r->kind == MDC_SKELMAP_MEAN) return 1.0 / r->n;
    if (r->kind == MDC_SKELMAP_LERP) return e == 0 ? 1 - r->vec[0] : r->vec[0];
    return e == 0 ? 1.0 : 0.0;
}

/* The deepest joint at or above every source joint of a rule. */
static int rule_top(const mdc_rig_t *rig, const rule_t *r) {
    for (int k = r->src[0]; k >= 0; k = rig->joints[k].parent) {
        int ok = 1;
        for (int s = 1; s < r->n; s++) ok &= is_anc_or_self(rig, k, r->src[s]);
        if (ok) return k;
    }
    return r->src[0];
}

static int depth_of(const mdc_rig_t *rig, int k) {
    int d = 0;
    for (; k >= 0; k = rig->joints[k].parent) d++;
    return d;
}

/* Driver of the bone parent(j) -> j, or -1 (see the design note). */
static int find_driver(const mdc_rig_t *rig, int j) {
    int p = mdc_h36m_parents[j];
    const rule_t *rj = &rig->rule[j], *rp = &rig->rule[p];
    int best = -1, best_depth = -1;
    for (int D = 0; D < rig->nj; D++) {
        if (rig->rot_col[3 * D] < 0) continue;
        int ok = 1;
        for (int k = 0; k < rp->n && ok; k++) ok = is_anc_or_self(rig, D, rp->src[k]);
        for (int k = 0; k < rj->n && ok; k++) {
            int s = rj->src[k];
            if (s == D)
                ok = rj->kind == MDC_SKELMAP_OFFSET;
            else
                ok = is_anc_or_self(rig, D, s);
        }
        if (!ok) continue;
        int d = depth_of(rig, D);
        if (d > best_depth) best = D, best_depth = d;
    }
    return best;
}

void mdc_rig_free(mdc_rig_t *rig) {
    if (!rig) return;
    free(rig->joints);
    free(rig->rot_ax);
    free(rig->rot_col);
    free(rig->mapped);
    free(rig->ref_row);
    free(rig->ref_q);
    free(rig->ref_t);
    free(rig);
}

static double dist3(const double *a, const double *b) {
    double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return mdc__norm3(d);
}

/* Leg length (metres) of one 17-joint pose. */
static double leg_of(const double *P) {
    double r = dist3(P + 3 * MDC_J_R_HIP, P + 3 * MDC_J_R_KNEE) +
               dist3(P + 3 * MDC_J_R_KNEE, P + 3 * MDC_J_R_ANKLE);
    double l = dist3(P + 3 * MDC_J_L_HIP, P + 3 * MDC_J_L_KNEE) +
               dist3(P + 3 * MDC_J_L_KNEE, P + 3 * MDC_J_L_ANKLE);
    return 0.5 * (r + l);
}

static void points_out(const mdc_rig_t *rig, const double *X, double *P) {
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        to_out_vec(rig, X + 3 * h, P + 3 * h);
        for (int a = 0; a < 3; a++) P[3 * h + a] *= rig->scale;
    }
}

int mdc_rig_new(const mdc_bvh_t *bvh, const mdc_skelmap_t *map, const char *name, mdc_rig_t **out,
                mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "rig: no output pointer");
    *out = NULL;
    if (!bvh || !map) return mdc_error_set(err, MDC_EINVAL, "rig: no BVH or table");
    if (!name) name = "BVH";
    int rc = mdc_skelmap_check(map, bvh, err);
    if (rc < 0)
        return mdc_error_prefix(err, rc,
                                "rig %s: its hierarchy lacks joints the table needs (%s); "
                                "pass --rig a, --rig b or a BVH whose joints the table names",
                                name, map->name);
    mdc_rig_t *rig = calloc(1, sizeof *rig);
    if (!rig) return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
    snprintf(rig->name, sizeof rig->name, "%s", name);
    int nj = rig->nj = bvh->n_joints;
    rig->n_channels = bvh->n_channels;
    rig->translation = map->translation;
    rig->rate = mdc_bvh_rate(bvh);
    rig->scale = map->scale;
    for (int k = 0; k < 3; k++) {
        int ax = map->axes[k];
        rig->axes_m[3 * k + abs(ax) - 1] = ax < 0 ? -1 : 1;
    }
    rig->joints = malloc((size_t) nj * sizeof *rig->joints);
    rig->rot_ax = malloc((size_t) nj * 3 * sizeof(int));
    rig->rot_col = malloc((size_t) nj * 3 * sizeof(int));
    rig->mapped = calloc((size_t) nj, 1);
    rig->ref_row = malloc((size_t) (bvh->n_channels ? bvh->n_channels : 1) * sizeof(double));
    rig->ref_q = malloc((size_t) nj * 4 * sizeof(double));
    rig->ref_t = malloc((size_t) nj * 3 * sizeof(double));
    if (!rig->joints || !rig->rot_ax || !rig->rot_col || !rig->mapped || !rig->ref_row ||
        !rig->ref_q || !rig->ref_t) {
        mdc_rig_free(rig);
        return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
    }
    memcpy(rig->joints, bvh->joints, (size_t) nj * sizeof *rig->joints);
    for (int i = 0; i < nj; i++) {
        const mdc_bvh_joint_t *j = &bvh->joints[i];
        rig->size += mdc__norm3(j->offset);
        int n = 0;
        for (int c = 0; c < j->n_channels; c++)
            if (j->channel[c] >= 3) {
                if (n < 3) {
                    rig->rot_ax[3 * i + n] = j->channel[c] - 3;
                    rig->rot_col[3 * i + n] = j->first_channel + c;
                }
                n++;
            }
        if (n != 0 && n != 3) {
            mdc_rig_free(rig);
            return mdc_error_set(err, MDC_EUNSUPPORTED,
                                 "rig %s: joint '%s' has %d rotation channels; only 0 or 3 are "
                                 "supported; pass --rig none for the 17-joint skeleton",
                                 name, j->name, n);
        }
        if (n == 0)
            for (int a = 0; a < 3; a++) rig->rot_ax[3 * i + a] = rig->rot_col[3 * i + a] = -1;
    }
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        const mdc_skelmap_rule_t *r = &map->rule[h];
        rule_t *o = &rig->rule[h];
        o->kind = r->kind, o->n = r->n_src;
        memcpy(o->vec, r->vec, sizeof o->vec);
        for (int k = 0; k < r->n_src; k++) {
            o->src[k] = mdc_bvh_find(bvh, r->src[k]);
            MDC_ASSERT(o->src[k] >= 0); /* mdc_skelmap_check passed */
            rig->mapped[o->src[k]] = 1;
        }
    }
    /* Drivers, grouped by rig joint in file order. */
    rig->driver_of[0] = -1;
    for (int j = 1; j < MDC_H36M_JOINTS; j++) {
        int D = rig->driver_of[j] = find_driver(rig, j);
        int required = j != MDC_J_HEAD && j != MDC_J_NECK; /* a head may be rigid */
        if (D < 0 && required) {
            int p = mdc_h36m_parents[j];
            int rc2 = mdc_error_set(err, MDC_ENOTFOUND,
                                    "rig %s: no joint of its hierarchy turns the chain %s -> %s "
                                    "(table %s: %s from '%s', %s from '%s'); pass --rig a, "
                                    "--rig b or a rig with that chain",
                                    name, mdc_h36m_names[p], mdc_h36m_names[j], map->name,
                                    mdc_h36m_names[p], map->rule[p].src[0], mdc_h36m_names[j],
                                    map->rule[j].src[0]);
            mdc_rig_free(rig);
            return rc2;
        }
    }
    for (int D = 0; D < nj; D++)
        for (int j = 1; j < MDC_H36M_JOINTS; j++) {
            if (rig->driver_of[j] != D) continue;
            driver_t *dv = NULL;
            for (int k = 0; k < rig->n_drivers; k++)
                if (rig->drv[k].joint == D) dv = &rig->drv[k];
            if (!dv) {
                dv = &rig->drv[rig->n_drivers++];
                dv->joint = D, dv->n_bones = 0;
            }
            if (dv->n_bones < MAX_BONES) dv->link[dv->n_bones] = -1, dv->bone[dv->n_bones++] = j;
        }
    /* Held points of a driver D: 17-joint points whose bone an ancestor driver aimed, that
     * D's rotation moves (all their joints below D), while their parent point stays (none of
     * its joints below D, or D itself by position). */
    for (int d = 0; d < rig->n_drivers; d++) {
        driver_t *dv = &rig->drv[d];
        int D = dv->joint;
        dv->n_held = 0;
        for (int j = 1; j < MDC_H36M_JOINTS; j++) {
            int dj = rig->driver_of[j], p = mdc_h36m_parents[j];
            if (dj < 0 || dj == D || !is_anc_or_self(rig, dj, D)) continue;
            int moved = 1, still = 1;
            for (int e = 0; e < rig->rule[j].n; e++) {
                int sj = rig->rule[j].src[e];
                moved &= is_anc_or_self(rig, D, sj); /* D itself is the pivot: it stays */
            }
            for (int e = 0; e < rig->rule[p].n; e++) {
                int sp = rig->rule[p].src[e];
                still &= !is_anc_or_self(rig, D, sp) ||
                         (sp == D && rig->rule[p].kind != MDC_SKELMAP_OFFSET);
            }
            if (moved && still && dv->n_held < MAX_BONES) dv->held[dv->n_held++] = j;
        }
    }
    for (int d = 0; d < rig->n_drivers; d++) {
        driver_t *dv = &rig->drv[d];
        if (dv->n_bones < 2) continue;
        for (int b = 0; b < dv->n_bones; b++) {
            int j = dv->bone[b], p = mdc_h36m_parents[j];
            int src = rig->rule[j].src[0];
            for (int k = rig->joints[src].parent; k >= 0 && k != dv->joint;
                 k = rig->joints[k].parent) {
                int usable = rig->rot_col[3 * k] >= 0 && !rig->mapped[k];
                for (int e = 0; e < rig->n_drivers && usable; e++) usable = rig->drv[e].joint != k;
                for (int e = 0; e < rig->rule[p].n && usable; e++)
                    usable = !is_anc_or_self(rig, k, rig->rule[p].src[e]);
                for (int e = 0; e < rig->rule[j].n && usable; e++)
                    usable =
                        is_anc_or_self(rig, k, rig->rule[j].src[e]) && rig->rule[j].src[e] != k;
                if (usable) {
                    dv->link[b] = k;
                    break;
                }
            }
        }
    }
    /* The joint that carries the pelvis: the deepest joint with position channels above
     * (or at) every joint of the pelvis rule. */
    int top = rule_top(rig, &rig->rule[0]);
    rig->mover = -1;
    for (int k = top; k >= 0 && rig->mover < 0; k = rig->joints[k].parent)
        for (int c = 0; c < rig->joints[k].n_channels; c++)
            if (rig->joints[k].channel[c] < 3) rig->mover = k;
    if (rig->mover < 0) {
        int rc2 = mdc_error_set(err, MDC_EUNSUPPORTED,
                                "rig %s: no joint at or above '%s' (the pelvis) has position "
                                "channels, so the rig cannot move; pass --rig a, --rig b or a "
                                "rig whose root has Xposition Yposition Zposition",
                                name, rig->joints[top].name);
        mdc_rig_free(rig);
        return rc2;
    }
    /* The torso fit's joints: the drivers of the torso bones (the pelvis's three, spine to
     * head, the shoulders) and their links, in file order (parents first). */
    for (int k = 0; k < nj; k++) {
        double hold = 0;
        for (int d = 0; d < rig->n_drivers; d++) {
            const driver_t *dv = &rig->drv[d];
            for (int b = 0; b < dv->n_bones; b++) {
                if (limb_bone(dv->bone[b])) continue;
                if (dv->joint == k) hold = FIT_HOLD_DRIVER;
                if (dv->link[b] == k && hold == 0) hold = FIT_HOLD_LINK;
            }
        }
        if (hold == 0 || rig->n_fit >= FIT_MAX_JOINTS) continue;
        int c = rig->n_fit++;
        rig->fit_joint[c] = k, rig->fit_hold[c] = hold;
        for (int i = 0; i < FIT_POINTS; i++) {
            const rule_t *r = &rig->rule[fit_point[i]];
            for (int e = 0; e < r->n; e++) {
                double w = rule_weight(r, e);
                int src = r->src[e];
                /* A rotation of k moves a joint strictly below it, and a point offset from
                 * k itself. */
                int moves = src != k ? is_anc_or_self(rig, k, src) : r->kind == MDC_SKELMAP_OFFSET;
                rig->fit_move[c][i][e] = moves ? w : 0;
            }
        }
    }
    for (int i = 0; i < FIT_POINTS; i++) {
        const rule_t *r = &rig->rule[fit_point[i]];
        for (int e = 0; e < r->n; e++) {
            rig->fit_shift[i][e] =
                is_anc_or_self(rig, rig->mover, r->src[e]) ? rule_weight(r, e) : 0;
        }
    }
    /* Reference pose: the first frame after the table's drop. */
    int f0 = map->drop_frames < bvh->n_frames ? map->drop_frames : bvh->n_frames - 1;
    if (bvh->n_channels)
        memcpy(rig->ref_row, bvh->values + (size_t) f0 * bvh->n_channels,
               (size_t) bvh->n_channels * sizeof(double));
    row_to_pose(rig, rig->ref_row, rig->ref_q, rig->ref_t);
    double *wp = malloc((size_t) nj * 7 * sizeof(double));
    if (!wp) {
        mdc_rig_free(rig);
        return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
    }
    double X[3 * MDC_H36M_JOINTS], P[3 * MDC_H36M_JOINTS];
    fk(rig, rig->ref_q, rig->ref_t, wp, wp + 3 * nj);
    rule_points(rig, wp, wp + 3 * nj, X);
    free(wp);
    points_out(rig, X, P);
    rig->leg = leg_of(P);
    if (!(rig->leg > 1e-3)) {
        mdc_rig_free(rig);
        return mdc_error_set(err, MDC_EINVAL,
                             "rig %s: its legs have no length in the reference pose (hip, knee "
                             "and ankle coincide); pass --rig a, --rig b or another rig",
                             name);
    }
    *out = rig;
    return MDC_OK;
}

int mdc_rig_n_joints(const mdc_rig_t *rig) {
    return rig->nj;
}
double mdc_rig_rate(const mdc_rig_t *rig) {
    return rig->rate;
}
double mdc_rig_leg_length(const mdc_rig_t *rig) {
    return rig->leg;
}
int mdc_rig_driver(const mdc_rig_t *rig, int j) {
    return j > 0 && j < MDC_H36M_JOINTS ? rig->driver_of[j] : -1;
}
int mdc_rig_is_mapped(const mdc_rig_t *rig, int k) {
    return k >= 0 && k < rig->nj && rig->mapped[k];
}

int mdc_rig_matches(const mdc_rig_t *rig, const mdc_bvh_t *bvh, const mdc_skelmap_t *map) {
    if (!bvh || bvh->n_joints != rig->nj || bvh->n_channels != rig->n_channels) return 0;
    if (map && map->translation != rig->translation) return 0;
    double tol = 1e-5 * (rig->size > 0 ? rig->size : 1);
    for (int i = 0; i < rig->nj; i++) {
        const mdc_bvh_joint_t *a = &rig->joints[i], *b = &bvh->joints[i];
        if (strcmp(a->name, b->name) || a->parent != b->parent ||
            a->is_end_site != b->is_end_site || a->n_channels != b->n_channels ||
            memcmp(a->channel, b->channel, (size_t) a->n_channels))
            return 0;
        /* End Sites carry no motion (only a bone tail), and an offset axis that a position
         * channel replaces is the row's value, not the offset. */
        if (a->is_end_site) continue;
        int replaced[3] = {0, 0, 0};
        if (rig->translation == MDC_BVH_TRANSLATION_REPLACE)
            for (int c = 0; c < a->n_channels; c++)
                if (a->channel[c] < 3) replaced[a->channel[c]] = 1;
        for (int k = 0; k < 3; k++)
            if (!replaced[k] && fabs(a->offset[k] - b->offset[k]) > tol) return 0;
    }
    return 1;
}

/* =============================================================================== solve ===== */

typedef struct scratch {
    double *q, *t, *wp, *wq; /* (nj, 4), (nj, 3), (nj, 3), (nj, 4) */
    double *sq, *st;         /* (nj, 4), (nj, 3): the torso fit's best pose so far */
    double hold_scale;       /* factor on the torso fit's holds (1; more next to a seam) */
} scratch_t;

static void place_pelvis(const mdc_rig_t *rig, const double *target_f, scratch_t *s) {
    double X[3 * MDC_H36M_JOINTS];
    fk(rig, s->q, s->t, s->wp, s->wq);
    rule_points(rig, s->wp, s->wq, X);
    double d[3], dl[3], inv[4];
    for (int a = 0; a < 3; a++) d[a] = target_f[a] - X[a];
    int par = rig->joints[rig->mover].parent;
    if (par >= 0) {
        mdc__q_conj(inv, s->wq + 4 * par);
        mdc__q_rotate(dl, inv, d);
    } else {
        memcpy(dl, d, sizeof dl);
    }
    for (int a = 0; a < 3; a++) s->t[3 * rig->mover + a] += dl[a];
}

/* Turns the subtree of rig joint D by the world rotation dq about D's position:
 * local' = Rp^-1 dq Rp local (Rp the parent's world rotation, current in s->wq). */
static void turn_joint(const mdc_rig_t *rig, scratch_t *s, int D, const double dq[4]) {
    int par = rig->joints[D].parent;
    double nq[4];
    if (par >= 0) {
        double inv[4], tmp[4];
        mdc__q_conj(inv, s->wq + 4 * par);
        mdc__q_mul(tmp, inv, dq);
        mdc__q_mul(tmp, tmp, s->wq + 4 * par);
        mdc__q_mul(nq, tmp, s->q + 4 * D);
    } else {
        mdc__q_mul(nq, dq, s->q + 4 * D);
    }
    mdc__q_normalize(nq);
    memcpy(s->q + 4 * D, nq, sizeof nq);
}

/* Rotation of a branching driver with a left/right pair among its bones (hips, shoulders):
 * the line from the right to the left child (xc -> xt) exactly onto its target, then the
 * roll about that line that best aligns every pair v[k] -> u[k] (closed form for one angle:
 * theta = atan2(sum n . (v x u), sum v . u) over the parts perpendicular to the line n). */
static int pair_fit(const double xc_in[3], const double xt_in[3], const double (*v)[3],
                    const double (*u)[3], int n, double dq[4]) {
    double xc[3], xt[3];
    double nc = mdc__norm3(xc_in), nt = mdc__norm3(xt_in);
    if (nc < 1e-9 || nt < 1e-9) return 0;
    for (int a = 0; a < 3; a++) xc[a] = xc_in[a] / nc, xt[a] = xt_in[a] / nt;
    double q1[4];
    q_between(q1, xc, xt);
    double sc = 0, ss = 0;
    for (int k = 0; k < n; k++) {
        double vv[3], uu[3], w[3];
        mdc__q_rotate(vv, q1, v[k]);
        double dv_ = mdc__dot3(vv, xt), du = mdc__dot3(u[k], xt);
        for (int a = 0; a < 3; a++) vv[a] -= dv_ * xt[a], uu[a] = u[k][a] - du * xt[a];
        mdc__cross3(w, vv, uu);
        sc += mdc__dot3(vv, uu), ss += mdc__dot3(xt, w);
    }
    double th = atan2(ss, sc), q2[4] = {cos(0.5 * th), 0, 0, 0};
    for (int a = 0; a < 3; a++) q2[1 + a] = sin(0.5 * th) * xt[a];
    mdc__q_mul(dq, q2, q1);
    mdc__q_normalize(dq);
    return 1;
}

/* The left/right pair among a driver's bones: 1 with l, r set, else 0. */
static int lr_pair(const driver_t *dv, int *l, int *r) {
    for (int b = 0; b < dv->n_bones; b++)
        for (int c = 0; c < dv->n_bones; c++)
            if (b != c && mdc_h36m_mirror[dv->bone[b]] == dv->bone[c] &&
                mdc_h36m_names[dv->bone[b]][0] == 'l') {
                *l = dv->bone[b], *r = dv->bone[c];
                return 1;
            }
    return 0;
}

/* 1 for a driver of limb bones only (thigh, shin, upper arm, forearm). */
static int limb_driver(const driver_t *dv) {
    for (int b = 0; b < dv->n_bones; b++)
        if (!limb_bone(dv->bone[b])) return 0;
    return dv->n_bones > 0;
}

/* Solves the n x n symmetric positive definite system A x = b in place (Cholesky; A's lower
 * triangle becomes the factor, b becomes x). 0 when A is not positive definite. */
static int spd_solve(double *A, double *b, int n) {
    for (int j = 0; j < n; j++) {
        double d = A[j * n + j];
        for (int k = 0; k < j; k++) d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0)) return 0;
        d = sqrt(d);
        A[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double v = A[i * n + j];
            for (int k = 0; k < j; k++) v -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = v / d;
        }
    }
    for (int i = 0; i < n; i++) {
        double v = b[i];
        for (int k = 0; k < i; k++) v -= A[i * n + k] * b[k];
        b[i] = v / A[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double v = b[i];
        for (int k = i + 1; k < n; k++) v -= A[k * n + i] * b[k];
        b[i] = v / A[i * n + i];
    }
    return 1;
}

/* Position fit of the torso: the rotations of the torso's drivers and links (rig->fit_joint)
 * and the mover's translation that carry the torso points (pelvis, hips, spine to head,
 * shoulders) nearest their absolute targets, least squares in metres, each joint held to
 * where the sweeps left it by rig->fit_hold (a prior on the accumulated change, so what the
 * points do not decide, such as a twist, stays). Levenberg-Marquardt from that pose: a
 * rotation of joint k about world axis e moves every point source it carries by
 * e x (x - p_k), so the Jacobian comes from one forward pass per iteration; a step that
 * raises the cost is undone and the damping raised. Only for frames whose targets are on the
 * rig's own layout (not retargeted); the limbs are aimed again afterwards, so their
 * directions stay exact. */
static void fit_torso(const mdc_rig_t *rig, const double *Tf, scratch_t *s) {
    enum { NR = 3 * FIT_POINTS, MAXD = 3 * FIT_MAX_JOINTS + 3 };
    int nf = rig->n_fit, nd = 3 * nf + 3, nj = rig->nj;
    if (nf == 0) return;
    double X[3 * MDC_H36M_JOINTS], res[NR], A[MAXD * MAXD], g[MAXD];
    double dev[MAXD], dev0[MAXD], sc = rig->scale, best = INFINITY, mu = FIT_MU0;
    memset(dev, 0, sizeof dev);
    for (int it = 0; it <= FIT_ITERS; it++) {
        fk(rig, s->q, s->t, s->wp, s->wq);
        rule_points(rig, s->wp, s->wq, X);
        double cost = 0;
        for (int i = 0; i < FIT_POINTS; i++)
            for (int a = 0; a < 3; a++) {
                int h = fit_point[i];
                res[3 * i + a] = sc * (X[3 * h + a] - Tf[3 * h + a]);
                cost += res[3 * i + a] * res[3 * i + a];
            }
        for (int p = 0; p < 3 * nf; p++)
            cost += s->hold_scale * rig->fit_hold[p / 3] * dev[p] * dev[p];
        if (it > 0 && !(cost <= best)) {
            /* Worse: back to the best pose, damped harder. */
            memcpy(s->q, s->sq, (size_t) nj * 4 * sizeof(double));
            memcpy(s->t, s->st, (size_t) nj * 3 * sizeof(double));
            memcpy(dev, dev0, sizeof dev);
            mu *= 10;
            if (it == FIT_ITERS) break;
            fk(rig, s->q, s->t, s->wp, s->wq);
            rule_points(rig, s->wp, s->wq, X);
            for (int i = 0; i < FIT_POINTS; i++)
                for (int a = 0; a < 3; a++) {
                    int h = fit_point[i];
                    res[3 * i + a] = sc * (X[3 * h + a] - Tf[3 * h + a]);
                }
        } else {
            best = cost;
            memcpy(s->sq, s->q, (size_t) nj * 4 * sizeof(double));
            memcpy(s->st, s->t, (size_t) nj * 3 * sizeof(double));
            memcpy(dev0, dev, sizeof dev);
            mu = fmax(FIT_MU0, 0.3 * mu);
            if (it == FIT_ITERS) break;
        }
        /* Normal equations point by point, over the columns that move the point. */
        memset(A, 0, (size_t) nd * nd * sizeof(double));
        for (int p = 0; p < nd; p++)
            g[p] = p < 3 * nf ? -s->hold_scale * rig->fit_hold[p / 3] * dev[p] : 0;
        for (int i = 0; i < FIT_POINTS; i++) {
            int h = fit_point[i], col[MAXD], nc = 0;
            const rule_t *r = &rig->rule[h];
            double Ji[3][MAXD];
            for (int c = 0; c < nf; c++) {
                const double *pk = s->wp + 3 * rig->fit_joint[c];
                double m[3] = {0, 0, 0};
                int any = 0;
                for (int e = 0; e < r->n; e++) {
                    double w = rig->fit_move[c][i][e];
                    if (w == 0) continue;
                    const double *y =
                        r->kind == MDC_SKELMAP_OFFSET ? X + 3 * h : s->wp + 3 * r->src[e];
                    for (int a = 0; a < 3; a++) m[a] += sc * w * (y[a] - pk[a]);
                    any = 1;
                }
                if (!any) continue;
                /* Columns e_x x m, e_y x m, e_z x m. */
                double cols[3][3] = {{0, -m[2], m[1]}, {m[2], 0, -m[0]}, {-m[1], m[0], 0}};
                for (int a = 0; a < 3; a++) {
                    for (int b = 0; b < 3; b++) Ji[b][nc] = cols[a][b];
                    col[nc++] = 3 * c + a;
                }
            }
            double f = 0;
            for (int e = 0; e < r->n; e++) f += rig->fit_shift[i][e];
            if (f != 0)
                for (int a = 0; a < 3; a++) {
                    for (int b = 0; b < 3; b++) Ji[b][nc] = a == b ? f : 0;
                    col[nc++] = 3 * nf + a;
                }
            for (int x = 0; x < nc; x++) {
                const double jx[3] = {Ji[0][x], Ji[1][x], Ji[2][x]};
                g[col[x]] -= jx[0] * res[3 * i] + jx[1] * res[3 * i + 1] + jx[2] * res[3 * i + 2];
                for (int y = 0; y <= x; y++) {
                    double v = jx[0] * Ji[0][y] + jx[1] * Ji[1][y] + jx[2] * Ji[2][y];
                    int p = col[x], q = col[y];
                    A[p * nd + q] += v;
                    if (p != q) A[q * nd + p] += v;
                }
            }
        }
        for (int p = 0; p < nd; p++)
            A[p * nd + p] += (p < 3 * nf ? s->hold_scale * rig->fit_hold[p / 3] : 0) + mu;
        if (!spd_solve(A, g, nd)) break;
        for (int p = 0; p < nd; p++) dev[p] += g[p];
        /* The mover's shift (world, metres) in its parent's frame, then the rotations,
         * children first, so each turn reads its parent's world rotation as the Jacobian
         * saw it. */
        double d[3] = {g[3 * nf] / sc, g[3 * nf + 1] / sc, g[3 * nf + 2] / sc}, dl[3];
        int par = rig->joints[rig->mover].parent;
        if (par >= 0) {
            double inv[4];
            mdc__q_conj(inv, s->wq + 4 * par);
            mdc__q_rotate(dl, inv, d);
        } else {
            memcpy(dl, d, sizeof dl);
        }
        for (int a = 0; a < 3; a++) s->t[3 * rig->mover + a] += dl[a];
        for (int c = nf - 1; c >= 0; c--) {
            const double *v = g + 3 * c;
            double th = mdc__norm3(v), dq[4] = {1, 0, 0, 0};
            if (th > 1e-12) {
                double k = sin(0.5 * th) / th;
                dq[0] = cos(0.5 * th), dq[1] = k * v[0], dq[2] = k * v[1], dq[3] = k * v[2];
            }
            turn_joint(rig, s, rig->fit_joint[c], dq);
        }
    }
    place_pelvis(rig, Tf, s);
}

/* One driver of the top-down sweep (the design note: swing, pair fit, Horn's fit, held
 * points, links) towards the targets Tf (file axes and units). */
static void aim_driver(const mdc_rig_t *rig, const driver_t *dv, const double *Tf, int retarget,
                       scratch_t *s) {
    double X[3 * MDC_H36M_JOINTS];
    fk(rig, s->q, s->t, s->wp, s->wq);
    rule_points(rig, s->wp, s->wq, X);
    double v[2 * MAX_BONES][3], u[2 * MAX_BONES][3];
    int n = 0;
    double wsum = 0;
    /* Held points: where the earlier drivers put them relative to their parent
     * point, which this driver does not move; as vectors from the pivot. */
    const double *pivot = s->wp + 3 * dv->joint;
    for (int b = 0; b < dv->n_held; b++) {
        int j = dv->held[b], p = mdc_h36m_parents[j];
        if (retarget && (j == MDC_J_NECK || j == MDC_J_HEAD)) continue;
        double vv[3], uu[3];
        for (int a = 0; a < 3; a++)
            vv[a] = X[3 * j + a] - pivot[a],
            uu[a] = X[3 * p + a] + Tf[3 * j + a] - Tf[3 * p + a] - pivot[a];
        double nv = mdc__norm3(vv);
        if (nv < 1e-9 || mdc__norm3(uu) < 1e-9) continue;
        memcpy(v[n], vv, sizeof vv), memcpy(u[n], uu, sizeof uu);
        wsum += nv * nv;
        n++;
    }
    int n_held = n, n_roll = 0;
    double vr[2 * MAX_BONES][3], ur[2 * MAX_BONES][3];
    for (int b = 0; b < dv->n_bones; b++) {
        int j = dv->bone[b], p = mdc_h36m_parents[j];
        /* Retargeted: tables disagree on where the neck point is (skull base, eyes,
         * nose), so the head top is aimed from the thorax and the head keeps the
         * base pose's attitude on the neck. */
        if (retarget && j == MDC_J_HEAD) continue;
        if (retarget && j == MDC_J_NECK) j = MDC_J_HEAD;
        double vv[3], uu[3];
        for (int a = 0; a < 3; a++)
            vv[a] = X[3 * j + a] - X[3 * p + a], uu[a] = Tf[3 * j + a] - Tf[3 * p + a];
        double nv = mdc__norm3(vv), nu = mdc__norm3(uu);
        if (nv < 1e-9 || nu < 1e-9) continue;
        for (int a = 0; a < 3; a++) v[n][a] = vv[a], u[n][a] = uu[a] / nu * nv;
        /* Retargeted: the left/right children's offsets from their parent point are
         * layout (hips above or below the pelvis joint), not pose; they do not roll. */
        if (!retarget || mdc_h36m_mirror[j] == j) {
            memcpy(vr[n_roll], v[n], sizeof vv), memcpy(ur[n_roll], u[n], sizeof uu);
            n_roll++;
        }
        wsum += nv * nv;
        n++;
    }
    if (n_roll == 0 || !retarget) {
        memcpy(vr, v, sizeof vr), memcpy(ur, u, sizeof ur);
        n_roll = n;
    }
    if (n == 0) return;
    double dq[4];
    int l = 0, r = 0;
    double xc[3] = {0, 0, 0}, xt[3] = {0, 0, 0};
    if (lr_pair(dv, &l, &r))
        for (int a = 0; a < 3; a++)
            xc[a] = X[3 * l + a] - X[3 * r + a], xt[a] = Tf[3 * l + a] - Tf[3 * r + a];
    if (n == 1 && n_held == 0) {
        double a1[3], b1[3], nv = mdc__norm3(v[0]);
        for (int a = 0; a < 3; a++) a1[a] = v[0][a] / nv, b1[a] = u[0][a] / nv;
        q_between(dq, a1, b1);
    } else if (!lr_pair(dv, &l, &r) ||
               !pair_fit(xc, xt, (const double(*)[3]) vr, (const double(*)[3]) ur, n_roll, dq)) {
        q_fit(dq, (const double(*)[3]) v, (const double(*)[3]) u, n,
              (n == 2 ? 0.05 : 0.002) * wsum);
    }
    turn_joint(rig, s, dv->joint, dq);
    /* Links: an unmapped joint between a branching driver and a child (a collar, a
     * buttock) swings so the child sits on its target relative to the parent. */
    for (int b = 0; b < dv->n_bones; b++) {
        int L = dv->link[b];
        /* Retargeted: where the hips sit on the pelvis is the table's layout. */
        if (L < 0 || (retarget && mdc_h36m_parents[dv->bone[b]] == MDC_J_PELVIS)) continue;
        fk(rig, s->q, s->t, s->wp, s->wq);
        rule_points(rig, s->wp, s->wq, X);
        int j = dv->bone[b], p = mdc_h36m_parents[j];
        double c[3], t[3];
        for (int a = 0; a < 3; a++) {
            c[a] = X[3 * j + a] - s->wp[3 * L + a];
            t[a] = X[3 * p + a] + Tf[3 * j + a] - Tf[3 * p + a] - s->wp[3 * L + a];
        }
        double nc = mdc__norm3(c), nt = mdc__norm3(t);
        if (nc < 1e-9 || nt < 1e-9) continue;
        for (int a = 0; a < 3; a++) c[a] /= nc, t[a] /= nt;
        q_between(dq, c, t);
        /* At most LINK_MAX_DEG: a link absorbs the network's small departures from
         * the rig's layout, it does not fold a collar. */
        double half = acos(fmin(1, fabs(dq[0])));
        if (half > 0.5 * LINK_MAX_DEG * MDC__PI / 180) {
            double k = sin(0.5 * LINK_MAX_DEG * MDC__PI / 180) / sin(half);
            dq[0] = cos(0.5 * LINK_MAX_DEG * MDC__PI / 180) * (dq[0] < 0 ? -1 : 1);
            for (int a = 1; a < 4; a++) dq[a] *= k;
        }
        turn_joint(rig, s, L, dq);
    }
}

/* Solves s->q / s->t (holding the base pose) so the rule points follow T (17 x 3, metres,
 * output space). floor_w in [0, 1]: how much of the lower ankle's height error is removed by
 * moving the pelvis (retargeted frames). */
static void solve_frame(const mdc_rig_t *rig, const double *T, int passes, double floor_w,
                        int retarget, scratch_t *s) {
    double Tf[3 * MDC_H36M_JOINTS], X[3 * MDC_H36M_JOINTS];
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        to_file_vec(rig, T + 3 * h, Tf + 3 * h);
        for (int a = 0; a < 3; a++) Tf[3 * h + a] /= rig->scale;
    }
    place_pelvis(rig, Tf, s);
    for (int pass = 0; pass < (retarget ? passes : 1); pass++) {
        for (int d = 0; d < rig->n_drivers; d++) aim_driver(rig, &rig->drv[d], Tf, retarget, s);
        place_pelvis(rig, Tf, s);
    }
    if (!retarget) {
        fit_torso(rig, Tf, s);
        for (int d = 0; d < rig->n_drivers; d++)
            if (limb_driver(&rig->drv[d])) aim_driver(rig, &rig->drv[d], Tf, retarget, s);
    }
    if (floor_w > 0) {
        fk(rig, s->q, s->t, s->wp, s->wq);
        rule_points(rig, s->wp, s->wq, X);
        double P[3 * MDC_H36M_JOINTS];
        points_out(rig, X, P);
        double have = fmin(P[3 * MDC_J_R_ANKLE + 1], P[3 * MDC_J_L_ANKLE + 1]);
        double want = fmin(T[3 * MDC_J_R_ANKLE + 1], T[3 * MDC_J_L_ANKLE + 1]);
        double Tp[3 * MDC_H36M_JOINTS];
        memcpy(Tp, Tf, sizeof Tp);
        double up[3] = {0, floor_w * (want - have), 0}, upf[3];
        to_file_vec(rig, up, upf);
        /* Move the pelvis target up by the ankle error; place_pelvis applies it. */
        for (int a = 0; a < 3; a++) Tp[a] = X[a] + upf[a] / rig->scale;
        place_pelvis(rig, Tp, s);
    }
}

/* ============================================================================ sequence ===== */

/* Uniform Catmull-Rom through n frames of 17 x 3 (doubles) at fractional index x, by bones:
 * the pelvis point and every bone vector (parent to child) are interpolated, and each bone
 * gets the length interpolated linearly between its two neighbouring frames. Interpolating
 * the points themselves would cut the chord of a bone that turns fast between two frames
 * (a forearm whipping 30-40 degrees in one model frame comes out 1-2 cm short at 120 Hz),
 * a length no rig can reach; on the frames themselves both are the frames. */
static void smooth_chain_at(const double *chain, int n, double x, double *out) {
    if (x <= 0) x = 0;
    if (x >= n - 1) x = n - 1;
    int i = (int) floor(x);
    if (i >= n - 1) i = n - 2;
    if (i < 0) i = 0;
    double u = x - i;
    if (n == 1) {
        memcpy(out, chain, 3 * MDC_H36M_JOINTS * sizeof(double));
        return;
    }
    int i0 = i > 0 ? i - 1 : i, i3 = i + 2 < n ? i + 2 : i + 1;
    const double *p[4] = {chain + (size_t) i0 * 51, chain + (size_t) i * 51,
                          chain + (size_t) (i + 1) * 51, chain + (size_t) i3 * 51};
    double u2 = u * u, u3 = u2 * u;
    double w[4] = {0.5 * (-u + 2 * u2 - u3), 0.5 * (2 - 5 * u2 + 3 * u3),
                   0.5 * (u + 4 * u2 - 3 * u3), 0.5 * (-u2 + u3)};
    for (int a = 0; a < 3; a++)
        out[a] = w[0] * p[0][a] + w[1] * p[1][a] + w[2] * p[2][a] + w[3] * p[3][a];
    for (int h = 1; h < MDC_H36M_JOINTS; h++) {
        int par = mdc_h36m_parents[h];
        double v[3] = {0, 0, 0}, len[2];
        for (int k = 0; k < 4; k++) {
            double b[3];
            for (int a = 0; a < 3; a++) b[a] = p[k][3 * h + a] - p[k][3 * par + a];
            for (int a = 0; a < 3; a++) v[a] += w[k] * b[a];
            if (k == 1 || k == 2) len[k - 1] = mdc__norm3(b);
        }
        double nv = mdc__norm3(v), l = len[0] + u * (len[1] - len[0]);
        for (int a = 0; a < 3; a++)
            out[3 * h + a] = out[3 * par + a] + (nv > 1e-9 ? v[a] / nv * l : v[a]);
    }
}

static void motion_frame(const mdc_motion_t *m, int f, double *out) {
    const float *p = mdc_motion_at(m, f, 0);
    for (int k = 0; k < 51; k++) out[k] = p[k];
}

static void retarget(double *P, const double O[3], double s) {
    for (int h = 0; h < MDC_H36M_JOINTS; h++) {
        P[3 * h] = O[0] + s * (P[3 * h] - O[0]);
        P[3 * h + 1] = s * P[3 * h + 1];
        P[3 * h + 2] = O[2] + s * (P[3 * h + 2] - O[2]);
    }
}

void mdc_rig_seq_free(mdc_rig_seq_t *seq) {
    if (!seq) return;
    mdc_bvh_free(seq->bvh);
    free(seq->first);
    free(seq->copied);
    free(seq->row0);
    free(seq->scale);
    free(seq->target);
    free(seq);
}

/* Applies a ground-plane placement (yaw about output +Y, then dx, dz metres) to the root
 * joint of a pose. */
static void place_root(const mdc_rig_t *rig, double *q, double *t, double yaw, double dx,
                       double dz) {
    /* File-space rotation: A^T Ry A, A the signed permutation out <- file. */
    double c = cos(yaw), sn = sin(yaw);
    double Ry[9] = {c, 0, sn, 0, 1, 0, -sn, 0, c};
    const double *A = rig->axes_m;
    double M[9], R[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            M[3 * i + j] = 0;
            for (int k = 0; k < 3; k++) M[3 * i + j] += Ry[3 * i + k] * A[3 * k + j];
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            R[3 * i + j] = 0;
            for (int k = 0; k < 3; k++) R[3 * i + j] += A[3 * k + i] * M[3 * k + j];
        }
    double qr[4];
    mdc__mat_to_q(qr, R);
    for (int i = 0; i < rig->nj; i++) {
        if (rig->joints[i].parent >= 0) continue;
        double po[3], pr[3];
        to_out_vec(rig, t + 3 * i, po);
        for (int a = 0; a < 3; a++) po[a] *= rig->scale;
        pr[0] = c * po[0] + sn * po[2] + dx, pr[1] = po[1], pr[2] = -sn * po[0] + c * po[2] + dz;
        to_file_vec(rig, pr, t + 3 * i);
        for (int a = 0; a < 3; a++) t[3 * i + a] /= rig->scale;
        mdc__q_mul(q + 4 * i, qr, q + 4 * i);
        mdc__q_normalize(q + 4 * i);
    }
}

int mdc_rig_sequence(const mdc_rig_t *rig, const mdc_rig_part_t *parts, int n_parts,
                     double model_rate, const mdc_rig_params_t *p_in, mdc_rig_seq_t **out,
                     mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "rig: no output pointer");
    *out = NULL;
    mdc_rig_params_t p = p_in ? *p_in : mdc_rig_default_params();
    if (!rig || !parts || n_parts < 1 || n_parts % 2 == 0 || !(model_rate > 0))
        return mdc_error_set(err, MDC_EINVAL,
                             "rig: a sequence needs an odd number of parts (clip, gap, clip)");
    if (p.passes < 1) p.passes = 1;
    for (int k = 0; k < n_parts; k++)
        if (!parts[k].pos || parts[k].pos->n_joints != MDC_H36M_JOINTS ||
            parts[k].pos->n_frames < 1)
            return mdc_error_set(err, MDC_EINVAL, "rig: part %d has no 17-joint frames", k);
    double r = rig->rate;
    int nj = rig->nj, nc = rig->n_channels;
    mdc_rig_seq_t *seq = calloc(1, sizeof *seq);
    if (!seq) return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
    seq->n_parts = n_parts;
    seq->first = calloc((size_t) n_parts + 1, sizeof(int));
    seq->copied = calloc((size_t) n_parts, sizeof(int));
    seq->row0 = malloc((size_t) n_parts * sizeof(int));
    seq->scale = calloc((size_t) n_parts, sizeof(double));
    int *i0 = calloc((size_t) n_parts, sizeof(int));
    if (!seq->first || !seq->copied || !seq->row0 || !seq->scale || !i0) {
        free(i0);
        mdc_rig_seq_free(seq);
        return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
    }
    /* Frame counts. */
    int total = 0;
    for (int k = 0; k < n_parts; k++) {
        const mdc_rig_part_t *pt = &parts[k];
        int n;
        seq->row0[k] = -1;
        if (k % 2 == 0) {
            double dur = (pt->pos->n_frames - 1) / model_rate;
            int same = pt->bvh && mdc_rig_matches(rig, pt->bvh, pt->map) &&
                       fabs(mdc_bvh_rate(pt->bvh) - r) < 1e-6 * r;
            seq->copied[k] = same;
            if (same) {
                int drop = pt->map ? pt->map->drop_frames : 0;
                int a = (int) floor(pt->t0 * r + 0.5), b = (int) floor((pt->t0 + dur) * r + 0.5);
                if (a + drop >= pt->bvh->n_frames) a = pt->bvh->n_frames - 1 - drop;
                if (b + drop >= pt->bvh->n_frames) b = pt->bvh->n_frames - 1 - drop;
                if (a < 0) a = 0;
                if (b < a) b = a;
                i0[k] = a + drop;
                seq->row0[k] = i0[k];
                n = b - a + 1;
            } else {
                n = (int) floor(dur * r + 1e-6) + 1;
            }
        } else {
            n = (int) floor((pt->pos->n_frames + 1) * r / model_rate + 0.5) - 1;
            if (n < 1) n = 1;
        }
        seq->first[k] = total;
        total += n;
    }
    seq->first[n_parts] = total;
    if (p.n_prefix < 0 ||
        (p.n_prefix > 0 && (!p.prefix || p.prefix->n_joints != nj || p.prefix->n_channels != nc ||
                            p.prefix->n_frames < p.n_prefix || p.n_prefix > total))) {
        free(i0);
        mdc_rig_seq_free(seq);
        return mdc_error_set(err, MDC_EINVAL,
                             "rig: a held prefix of %d frames needs a bvh on the rig's hierarchy "
                             "with that many frames, and at most the sequence's %d",
                             p.n_prefix, total);
    }
    seq->target = malloc((size_t) total * 51 * sizeof(float));
    if (!seq->target) {
        free(i0);
        mdc_rig_seq_free(seq);
        return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory for %d frames", total);
    }
    for (size_t k = 0; k < (size_t) total * 51; k++) seq->target[k] = NAN;
    double O[3] = {parts[0].pos->pos[0], 0, parts[0].pos->pos[2]};
    mdc_bvh_t *bv = calloc(1, sizeof *bv);
    double *work = malloc((size_t) nj * 14 * 5 * sizeof(double));
    double *chain = NULL;
    if (bv) {
        bv->joints = malloc((size_t) nj * sizeof *bv->joints);
        bv->values = malloc((size_t) total * (nc ? nc : 1) * sizeof(double));
    }
    if (!bv || !bv->joints || !bv->values || !work) {
        if (bv) free(bv->joints), free(bv->values), free(bv);
        free(work), free(i0);
        mdc_rig_seq_free(seq);
        return mdc_error_set(err, MDC_ENOMEM, "rig: out of memory for %d frames", total);
    }
    memcpy(bv->joints, rig->joints, (size_t) nj * sizeof *bv->joints);
    bv->n_joints = nj, bv->n_channels = nc, bv->n_frames = total, bv->frame_time = 1.0 / r;
    seq->bvh = bv;
    double *qa = work + 14 * nj, *qa1 = qa + 4 * nj, *qb = qa1 + 4 * nj, *qb1 = qb + 4 * nj;
    double *ta = qb1 + 4 * nj, *tb = ta + 3 * nj;
    double *tmpq = tb + 3 * nj, *tmpt = tmpq + 4 * nj;
    double *qx = tmpt + 3 * nj, *tx = qx + 4 * nj;
    scratch_t s = {work, work + 4 * nj, work + 7 * nj, work + 10 * nj, tx + 3 * nj, tx + 7 * nj,
                   1.0};
    int rc = MDC_OK;
    /* Clip parts first: the gaps start from their poses. */
    for (int k = 0; k < n_parts; k += 2) {
        const mdc_rig_part_t *pt = &parts[k];
        int n = seq->first[k + 1] - seq->first[k];
        double *rows = bv->values + (size_t) seq->first[k] * nc;
        int placed = pt->yaw != 0 || pt->dx != 0 || pt->dz != 0;
        if (seq->copied[k]) {
            seq->scale[k] = 1;
            memcpy(rows, pt->bvh->values + (size_t) i0[k] * nc, (size_t) n * nc * sizeof(double));
            if (placed) {
                /* Only the roots' channels change; they are rewritten from the placed pose. */
                double *nr = malloc((size_t) nc * sizeof(double));
                if (!nr) {
                    rc = mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
                    goto fail;
                }
                for (int f = 0; f < n; f++) {
                    double *row = rows + (size_t) f * nc;
                    row_to_pose(rig, row, s.q, s.t);
                    place_root(rig, s.q, s.t, pt->yaw, pt->dx, pt->dz);
                    memcpy(nr, row, (size_t) nc * sizeof(double));
                    pose_to_row(rig, s.q, s.t, f > 0 ? row - nc : row, nr);
                    for (int i = 0; i < nj; i++) {
                        const mdc_bvh_joint_t *j = &rig->joints[i];
                        if (j->parent >= 0) continue;
                        for (int c = 0; c < j->n_channels; c++)
                            row[j->first_channel + c] = nr[j->first_channel + c];
                    }
                }
                free(nr);
            }
            continue;
        }
        /* Solved: interpolated own rows when the clip shares the hierarchy at another rate,
         * else from the positions, retargeted. */
        int shares = pt->bvh && mdc_rig_matches(rig, pt->bvh, pt->map);
        double leg = 0;
        {
            double P0[51];
            motion_frame(pt->pos, 0, P0);
            leg = leg_of(P0);
        }
        double sc = shares || !(leg > 1e-3) ? 1 : rig->leg / leg;
        seq->scale[k] = sc;
        int nm = pt->pos->n_frames;
        double *pc = malloc((size_t) nm * 51 * sizeof(double));
        if (!pc) {
            rc = mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
            goto fail;
        }
        for (int f = 0; f < nm; f++) motion_frame(pt->pos, f, pc + (size_t) f * 51);
        for (int f = 0; f < n; f++) {
            double *row = rows + (size_t) f * nc;
            double tm = f / r;
            if (shares) {
                int drop = pt->map ? pt->map->drop_frames : 0;
                double x = (pt->t0 + tm) * mdc_bvh_rate(pt->bvh) + drop;
                int nf = pt->bvh->n_frames;
                if (x > nf - 1) x = nf - 1;
                int a = (int) floor(x), b = a + 1 < nf ? a + 1 : a;
                double u = x - a;
                row_to_pose(rig, pt->bvh->values + (size_t) a * nc, s.q, s.t);
                row_to_pose(rig, pt->bvh->values + (size_t) b * nc, tmpq, tmpt);
                for (int i = 0; i < nj; i++) {
                    mdc__q_slerp(s.q + 4 * i, s.q + 4 * i, tmpq + 4 * i, u);
                    for (int c = 0; c < 3; c++)
                        s.t[3 * i + c] += u * (tmpt[3 * i + c] - s.t[3 * i + c]);
                }
                if (placed) place_root(rig, s.q, s.t, pt->yaw, pt->dx, pt->dz);
            } else {
                double P[51];
                smooth_chain_at(pc, nm, tm * model_rate, P);
                retarget(P, O, sc);
                for (int c = 0; c < 51; c++)
                    seq->target[(size_t) (seq->first[k] + f) * 51 + c] = (float) P[c];
                /* From the previous frame's solution (the reference pose at the first), so
                 * the twist the swings leave is carried from frame to frame. */
                if (f == 0) {
                    memcpy(s.q, rig->ref_q, (size_t) nj * 4 * sizeof(double));
                    memcpy(s.t, rig->ref_t, (size_t) nj * 3 * sizeof(double));
                }
                /* The solve is not idempotent (held points and links settle over sweeps):
                 * the first frame, far from its base, gets CLIP_PASSES times the sweeps, so
                 * the frames after it start from a settled pose and do not drift. */
                solve_frame(rig, P, f == 0 ? CLIP_PASSES * p.passes : p.passes, 1.0, 1, &s);
            }
            pose_to_row(rig, s.q, s.t, f > 0 ? row - nc : rig->ref_row, row);
        }
        free(pc);
    }
    /* The held prefix: its rows, value for value (the gaps below solve only what follows). */
    if (p.n_prefix > 0)
        memcpy(bv->values, p.prefix->values, (size_t) p.n_prefix * nc * sizeof(double));
    /* Gaps. */
    for (int k = 1; k < n_parts; k += 2) {
        const mdc_motion_t *pa = parts[k - 1].pos, *pg = parts[k].pos, *pb = parts[k + 1].pos;
        int n = seq->first[k + 1] - seq->first[k];
        /* h frames of this gap are held (the prefix ends in it): the rest starts from the
         * last held frame as from a clip's end */
        int h = p.n_prefix - seq->first[k];
        if (h < 0) h = 0;
        if (h >= n) continue;
        int fa = seq->first[k] + h - 1, fb = seq->first[k + 1];
        int na = fa + 1 - seq->first[k - 1];
        int nb = seq->first[k + 2] - seq->first[k + 1];
        const double *ra = bv->values + (size_t) fa * nc, *rb = bv->values + (size_t) fb * nc;
        row_to_pose(rig, ra, qa, ta);
        row_to_pose(rig, na > 1 ? ra - nc : ra, qa1, tmpt); /* the frame before A's last */
        row_to_pose(rig, rb, qb, tb);
        row_to_pose(rig, nb > 1 ? rb + nc : rb, qb1, tmpt); /* the frame after B's first */
        /* Per-frame rotation at each end: dA = qa1^-1 qa, dB = qb^-1 qb1. */
        for (int i = 0; i < nj; i++) {
            double inv[4];
            mdc__q_conj(inv, qa1 + 4 * i);
            mdc__q_mul(qa1 + 4 * i, inv, qa + 4 * i);
            mdc__q_conj(inv, qb + 4 * i);
            mdc__q_mul(qb1 + 4 * i, inv, qb1 + 4 * i);
        }
        int ca = pa->n_frames >= 2 ? 2 : 1, cb = pb->n_frames >= 2 ? 2 : 1;
        int g = pg->n_frames, nch = ca + g + cb;
        chain = malloc((size_t) nch * 51 * sizeof(double));
        if (!chain) {
            rc = mdc_error_set(err, MDC_ENOMEM, "rig: out of memory");
            goto fail;
        }
        for (int f = 0; f < ca; f++) motion_frame(pa, pa->n_frames - ca + f, chain + f * 51);
        for (int f = 0; f < g; f++) motion_frame(pg, f, chain + (size_t) (ca + f) * 51);
        for (int f = 0; f < cb; f++) motion_frame(pb, f, chain + (size_t) (ca + g + f) * 51);
        double sa = seq->scale[k - 1], sb = seq->scale[k + 1];
        double wa = seq->copied[k - 1] ? 0 : 1, wb = seq->copied[k + 1] ? 0 : 1;
        double T = (n + 1) / r, Th = (n - h + 1) / r;
        int retg = !seq->copied[k - 1] || !seq->copied[k + 1];
        for (int f = h; f < n; f++) {
            /* u, w, tau_a: the whole gap's (targets, scale, holds); uh, wh, th_a: from the
             * start of the solved frames (the rotation base); the same without a prefix */
            double u = (f + 1.0) / (n + 1);
            double w = u * u * (3 - 2 * u);
            double tau_a = (f + 1) / r, tau_b = T - tau_a;
            double uh = (f - h + 1.0) / (n - h + 1);
            double wh = uh * uh * (3 - 2 * uh);
            double th_a = (f - h + 1) / r, th_b = Th - th_a;
            double ea = p.carry_s > 0 ? p.carry_s * (1 - exp(-th_a / p.carry_s)) : 0;
            double eb = p.carry_s > 0 ? p.carry_s * (1 - exp(-th_b / p.carry_s)) : 0;
            for (int i = 0; i < nj; i++) {
                double d[4], x[4], y[4];
                q_pow(d, qa1 + 4 * i, ea * r);
                mdc__q_mul(x, qa + 4 * i, d);
                q_pow(d, qb1 + 4 * i, -eb * r);
                mdc__q_mul(y, qb + 4 * i, d);
                mdc__q_slerp(s.q + 4 * i, x, y, wh);
                for (int c = 0; c < 3; c++)
                    s.t[3 * i + c] = ta[3 * i + c] + wh * (tb[3 * i + c] - ta[3 * i + c]);
            }
            double P[51];
            smooth_chain_at(chain, nch, ca - 1 + u * (g + 1), P);
            retarget(P, O, sa + w * (sb - sa));
            for (int c = 0; c < 51; c++)
                seq->target[(size_t) (seq->first[k] + f) * 51 + c] = (float) P[c];
            double rw = wa + w * (wb - wa);
            /* Next to a seam the torso fit is held to the sweep's pose, released over
             * FIT_SEAM_S (see FIT_SEAM_HOLD). */
            double xs = fmax(0, 1 - fmin(tau_a, tau_b) / FIT_SEAM_S);
            s.hold_scale = 1 + FIT_SEAM_HOLD * xs * xs;
            if (!retg || rw >= 1) {
                solve_frame(rig, P, p.passes, rw, retg, &s);
            } else {
                /* Between a clip on the rig and a retargeted one: both solves from the same
                 * base, blended by how far the frame is from the copied clip. */
                memcpy(tmpq, s.q, (size_t) nj * 4 * sizeof(double));
                memcpy(tmpt, s.t, (size_t) nj * 3 * sizeof(double));
                solve_frame(rig, P, p.passes, rw, 0, &s);
                memcpy(qx, s.q, (size_t) nj * 4 * sizeof(double));
                memcpy(tx, s.t, (size_t) nj * 3 * sizeof(double));
                memcpy(s.q, tmpq, (size_t) nj * 4 * sizeof(double));
                memcpy(s.t, tmpt, (size_t) nj * 3 * sizeof(double));
                solve_frame(rig, P, p.passes, rw, 1, &s);
                for (int i = 0; i < nj; i++) {
                    mdc__q_slerp(s.q + 4 * i, qx + 4 * i, s.q + 4 * i, rw);
                    for (int c = 0; c < 3; c++)
                        s.t[3 * i + c] = tx[3 * i + c] + rw * (s.t[3 * i + c] - tx[3 * i + c]);
                }
            }
            double *row = bv->values + (size_t) (seq->first[k] + f) * nc;
            pose_to_row(rig, s.q, s.t, row - nc, row);
        }
        free(chain);
        chain = NULL;
    }
    free(work);
    free(i0);
    *out = seq;
    return MDC_OK;
fail:
    free(chain);
    free(work);
    free(i0);
    mdc_rig_seq_free(seq);
    return rc;
}

/* ====================================================================== rotation seams ===== */

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *) a, y = *(const double *) b;
    return x < y ? -1 : x > y;
}

static double p95(double *v, int n) {
    if (n <= 0) return 0;
    qsort(v, (size_t) n, sizeof *v, cmp_double);
    int i = (int) ceil(0.95 * n) - 1;
    return v[i < 0 ? 0 : i];
}

/* Rotation vectors w (n - 1, 3, rad per frame) of joint k's local rotation in a bvh. */
static void joint_omega(const mdc_bvh_t *b, int k, double *w) {
    const mdc_bvh_joint_t *j = &b->joints[k];
    double prev[4] = {1, 0, 0, 0};
    for (int f = 0; f < b->n_frames; f++) {
        double q[4];
        mdc__q_identity(q);
        const double *row = b->values + (size_t) f * b->n_channels;
        for (int c = 0; c < j->n_channels; c++)
            if (j->channel[c] >= 3) {
                double r[4];
                mdc__q_axis(r, j->channel[c] - 3, row[j->first_channel + c] * (MDC__PI / 180.0));
                mdc__q_mul(q, q, r);
            }
        if (f > 0) {
            double inv[4], d[4];
            mdc__q_conj(inv, prev);
            mdc__q_mul(d, inv, q);
            q_log(w + 3 * (f - 1), d);
        }
        memcpy(prev, q, sizeof prev);
    }
}

static int has_rot(const mdc_bvh_joint_t *j) {
    for (int c = 0; c < j->n_channels; c++)
        if (j->channel[c] >= 3) return 1;
    return 0;
}

int mdc_rig_joint_rates(const mdc_bvh_t *bvh, int k, double *vel, double *acc) {
    if (!bvh || k < 0 || k >= bvh->n_joints || bvh->n_frames < 2) return MDC_EINVAL;
    int n = bvh->n_frames;
    double *w = malloc((size_t) (n - 1) * 3 * sizeof(double));
    if (!w) return MDC_ENOMEM;
    double r = 1.0 / bvh->frame_time, deg = 180.0 / MDC__PI;
    joint_omega(bvh, k, w);
    for (int f = 0; f < n - 1; f++) vel[f] = mdc__norm3(w + 3 * f) * r * deg;
    for (int f = 0; f + 2 < n; f++) {
        double d[3] = {w[3 * f + 3] - w[3 * f], w[3 * f + 4] - w[3 * f + 1],
                       w[3 * f + 5] - w[3 * f + 2]};
        acc[f] = mdc__norm3(d) * r * r * deg;
    }
    free(w);
    return MDC_OK;
}

void mdc_rig_rot_stats_free(mdc_rig_rot_stats_t *rs) {
    if (!rs) return;
    free(rs->seam);
    rs->seam = NULL;
}

int mdc_rig_seams(const mdc_rig_seq_t *seq, mdc_rig_rot_stats_t *out, mdc_error_t *err) {
    if (!seq || !out) return mdc_error_set(err, MDC_EINVAL, "rig seams: no sequence");
    memset(out, 0, sizeof *out);
    const mdc_bvh_t *b = seq->bvh;
    int n = b->n_frames, nj = b->n_joints;
    int n_gaps = seq->n_parts / 2;
    out->n_seams = 2 * n_gaps;
    if (n < 3 || n_gaps == 0) return MDC_OK;
    out->seam = calloc((size_t) out->n_seams, sizeof *out->seam);
    double *vel = malloc((size_t) n * sizeof(double)), *acc = malloc((size_t) n * sizeof(double));
    double *allv = malloc((size_t) n * nj * sizeof(double));
    double *alla = malloc((size_t) n * nj * sizeof(double));
    double *own = malloc((size_t) n * sizeof(double));
    double *jp95 = calloc((size_t) nj, sizeof(double));
    if (!out->seam || !vel || !acc || !allv || !alla || !own || !jp95) {
        free(vel), free(acc), free(allv), free(alla), free(own), free(jp95);
        mdc_rig_rot_stats_free(out);
        return mdc_error_set(err, MDC_ENOMEM, "rig seams: out of memory");
    }
    int nv = 0, na = 0;
    /* Inside the clip parts: velocity stencils f..f+1, acceleration f..f+2. */
    for (int k = 0; k < nj; k++) {
        if (!has_rot(&b->joints[k])) continue;
        mdc_rig_joint_rates(b, k, vel, acc);
        int no = 0;
        for (int c = 0; c < seq->n_parts; c += 2) {
            int a = seq->first[c], e = seq->first[c + 1];
            for (int f = a; f + 1 < e; f++) allv[nv++] = vel[f];
            for (int f = a; f + 2 < e; f++) alla[na++] = acc[f], own[no++] = acc[f];
        }
        jp95[k] = p95(own, no);
        for (int g = 0; g < n_gaps; g++)
            for (int side = 0; side < 2; side++) {
                mdc_rig_seam_t *sm = &out->seam[2 * g + side];
                int sidx = side ? seq->first[2 * g + 2] : seq->first[2 * g + 1];
                if (sidx - 1 >= 0 && sidx - 1 < n - 1) sm->vel = fmax(sm->vel, vel[sidx - 1]);
                double am = 0;
                for (int f = sidx - 2; f <= sidx - 1; f++)
                    if (f >= 0 && f < n - 2) am = fmax(am, acc[f]);
                sm->acc = fmax(sm->acc, am);
            }
    }
    out->clip_vel_p95 = p95(allv, nv);
    out->clip_acc_p95 = p95(alla, na);
    /* Worst joint relative to its own p95 (floored at a tenth of the overall p95 so joints
     * that hardly move in the clips do not dominate). */
    double floor_p = 0.1 * out->clip_acc_p95;
    for (int sidx = 0; sidx < out->n_seams; sidx++) out->seam[sidx].worst_joint = -1;
    for (int k = 0; k < nj; k++) {
        if (!has_rot(&b->joints[k])) continue;
        mdc_rig_joint_rates(b, k, vel, acc);
        double ref = fmax(jp95[k], floor_p);
        if (!(ref > 0)) continue;
        for (int g = 0; g < n_gaps; g++)
            for (int side = 0; side < 2; side++) {
                mdc_rig_seam_t *sm = &out->seam[2 * g + side];
                int sidx = side ? seq->first[2 * g + 2] : seq->first[2 * g + 1];
                double am = 0;
                for (int f = sidx - 2; f <= sidx - 1; f++)
                    if (f >= 0 && f < n - 2) am = fmax(am, acc[f]);
                if (am / ref > sm->worst_ratio) sm->worst_ratio = am / ref, sm->worst_joint = k;
            }
    }
    free(vel), free(acc), free(allv), free(alla), free(own), free(jp95);
    return MDC_OK;
}

int mdc_rig_seam_at(const mdc_rig_seq_t *seq, int f, mdc_rig_seam_t *out, double *clip_vel_p95,
                    double *clip_acc_p95, mdc_error_t *err) {
    if (!seq || !out) return mdc_error_set(err, MDC_EINVAL, "rig seam: no sequence");
    const mdc_bvh_t *b = seq->bvh;
    int n = b->n_frames, nj = b->n_joints;
    if (f < 1 || f > n - 1)
        return mdc_error_set(err, MDC_ERANGE, "rig seam: frame %d outside [1, %d]", f, n - 1);
    memset(out, 0, sizeof *out);
    out->worst_joint = -1;
    double *vel = malloc((size_t) n * sizeof(double)), *acc = malloc((size_t) n * sizeof(double));
    double *allv = malloc((size_t) n * nj * sizeof(double));
    double *alla = malloc((size_t) n * nj * sizeof(double));
    double *jp95 = calloc((size_t) nj, sizeof(double)), *am = calloc((size_t) nj, sizeof(double));
    if (!vel || !acc || !allv || !alla || !jp95 || !am) {
        free(vel), free(acc), free(allv), free(alla), free(jp95), free(am);
        return mdc_error_set(err, MDC_ENOMEM, "rig seam: out of memory");
    }
    int nv = 0, na = 0;
    for (int k = 0; k < nj; k++) {
        if (!has_rot(&b->joints[k])) continue;
        mdc_rig_joint_rates(b, k, vel, acc);
        int na0 = na;
        for (int c = 0; c < seq->n_parts; c += 2) {
            int a = seq->first[c], e = seq->first[c + 1];
            for (int g = a; g + 1 < e; g++) allv[nv++] = vel[g];
            for (int g = a; g + 2 < e; g++) alla[na++] = acc[g];
        }
        jp95[k] = p95(alla + na0, na - na0);
        out->vel = fmax(out->vel, vel[f - 1]);
        for (int g = f - 2; g <= f - 1; g++)
            if (g >= 0 && g < n - 2) am[k] = fmax(am[k], acc[g]);
        out->acc = fmax(out->acc, am[k]);
    }
    double v95 = p95(allv, nv), a95 = p95(alla, na);
    for (int k = 0; k < nj; k++) {
        if (!has_rot(&b->joints[k])) continue;
        double ref = fmax(jp95[k], 0.1 * a95);
        if (ref > 0 && am[k] / ref > out->worst_ratio)
            out->worst_ratio = am[k] / ref, out->worst_joint = k;
    }
    if (clip_vel_p95) *clip_vel_p95 = v95;
    if (clip_acc_p95) *clip_acc_p95 = a95;
    free(vel), free(acc), free(allv), free(alla), free(jp95), free(am);
    return MDC_OK;
}

int mdc_rig_clip_p95(const mdc_bvh_t *bvh, int first, double *vel95, double *acc95) {
    *vel95 = *acc95 = 0;
    if (!bvh || first < 0 || bvh->n_frames - first < 3) return MDC_EINVAL;
    mdc_bvh_t view = *bvh;
    view.n_frames = bvh->n_frames - first;
    view.values = bvh->values + (size_t) first * bvh->n_channels;
    int n = view.n_frames, nj = bvh->n_joints, nr = 0;
    for (int k = 0; k < nj; k++) nr += has_rot(&bvh->joints[k]);
    double *v = malloc((size_t) n * (nr + 1) * sizeof(double));
    double *a = malloc((size_t) n * (nr + 1) * sizeof(double));
    if (!v || !a) {
        free(v), free(a);
        return MDC_ENOMEM;
    }
    size_t iv = 0, ia = 0;
    for (int k = 0; k < nj; k++) {
        if (!has_rot(&bvh->joints[k])) continue;
        mdc_rig_joint_rates(&view, k, v + iv, a + ia);
        iv += (size_t) (n - 1), ia += (size_t) (n - 2);
    }
    *vel95 = p95(v, (int) iv);
    *acc95 = p95(a, (int) ia);
    free(v), free(a);
    return MDC_OK;
}
