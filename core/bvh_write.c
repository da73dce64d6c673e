/*
 * bvh_write.c - BVH output: any mdc_bvh_t as text, and the 17-joint skeleton built from a
 * position-only motion so that its ROTATIONS reproduce the joint positions (bvh.h).
 *
 * Design. Blender, MotionBuilder and game engines import BVH as a rest skeleton plus per-frame
 * joint rotations; positions alone mean nothing to them. So mdc_bvh_from_motion solves
 * rotations:
 *
 *   - Rest pose: a T-pose, +Y up, facing +Z, +X the character's left (legs down, spine and neck
 *     up, arms out along +-X). Bone lengths are the clip's median lengths.
 *   - Pelvis and thorax have three children each. Their rotation is a two-vector body frame
 *     (x along the hip line or the shoulder line from right to left, y towards the spine or
 *     neck, orthogonalised; z = x cross y, forward). The three children's offsets are the
 *     median of their vectors expressed in that body frame.
 *   - Real data is not rigid there: a neck bends relative to the shoulders, a lower back
 *     relative to the hips (up to 6 cm of change in CMU clips), and no single rotation of a
 *     joint can move three children independently. So by default each child of the pelvis and
 *     thorax hangs from a zero-length link joint (pelvis_r_hip, thorax_neck, ...; 3 rotation
 *     channels) whose small rotation puts that child exactly where the motion has it. With
 *     links off (params.links = 0) the file has exactly the 17 joints and the children of the
 *     pelvis and thorax carry the non-rigid residual as position error.
 *   - A joint with one child gets the minimal rotation (swing) that takes the child's rest
 *     direction, as carried by the parent's world rotation, onto the child's actual direction.
 *     Twist is thereby inherited from the parent, which is continuous from frame to frame
 *     (it only breaks if a bone swings through exactly 180 degrees away from its rest pose).
 *     Leaves keep their parent's rotation.
 *   - Rotations are written as Euler degrees, "Zrotation Xrotation Yrotation" (R = Rz Rx Ry)
 *     unless a joint's middle angle would come within ~26 degrees of +-90 somewhere in the
 *     clip (gimbal lock: a knee flexing past 90 degrees about X), in which case that joint
 *     gets the order whose middle angle stays farthest from it. Of the two Euler solutions
 *     the one nearer the previous frame is taken, unwrapped by 360, so importers that
 *     interpolate Euler curves see no jumps.
 *   - The root has OFFSET 0 and 6 channels, so "position replaces offset" and "position adds to
 *     offset" readers agree.
 * With constant bone lengths the round trip (write, parse, FK) reproduces the positions to
 * float precision (tests/unit/core/bvh.c prints the worst error on real clips).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "motion_internal.h"
#include "rig.h"
#include "skeleton.h"

mdc_bvh_write_params_t mdc_bvh_write_default_params(void) {
    mdc_bvh_write_params_t p = {0};
    p.scale = 100.0;
    p.precision = 9;
    p.links = 1;
    return p;
}

/* ======================================================================== text output ===== */

static void put_num(mdc__sbuf_t *b, double v, int prec) {
    if (v == 0) v = 0; /* no "-0" */
    mdc__sbuf_printf(b, "%.*g", prec, v);
}

static void indent(mdc__sbuf_t *b, int depth) {
    for (int i = 0; i < depth; i++) mdc__sbuf_puts(b, "  ");
}

static const char *const chan_name[6] = {"Xposition", "Yposition", "Zposition",
                                         "Xrotation", "Yrotation", "Zrotation"};

static int write_joint(mdc__sbuf_t *b, const mdc_bvh_t *bvh, int j, int depth, int prec) {
    const mdc_bvh_joint_t *jt = &bvh->joints[j];
    if (depth > MDC_BVH_MAX_DEPTH) return -1;
    indent(b, depth);
    if (jt->is_end_site)
        mdc__sbuf_puts(b, "End Site\n");
    else
        mdc__sbuf_printf(b, "%s %s\n", jt->parent < 0 ? "ROOT" : "JOINT", jt->name);
    indent(b, depth);
    mdc__sbuf_puts(b, "{\n");
    indent(b, depth + 1);
    mdc__sbuf_puts(b, "OFFSET");
    for (int a = 0; a < 3; a++) {
        mdc__sbuf_puts(b, " ");
        put_num(b, jt->offset[a], prec);
    }
    mdc__sbuf_puts(b, "\n");
    if (!jt->is_end_site) {
        indent(b, depth + 1);
        mdc__sbuf_printf(b, "CHANNELS %d", jt->n_channels);
        for (int c = 0; c < jt->n_channels; c++)
            mdc__sbuf_printf(b, " %s", chan_name[jt->channel[c]]);
        mdc__sbuf_puts(b, "\n");
    }
    for (int k = j + 1; k < bvh->n_joints; k++)
        if (bvh->joints[k].parent == j && write_joint(b, bvh, k, depth + 1, prec) < 0) return -1;
    indent(b, depth);
    mdc__sbuf_puts(b, "}\n");
    return 0;
}

int mdc_bvh_format(const mdc_bvh_t *bvh, int precision, char **text, size_t *len,
                   mdc_error_t *err) {
    if (!bvh || !text) return mdc_error_set(err, MDC_EINVAL, "bvh format: no bvh or output");
    *text = NULL;
    if (len) *len = 0;
    if (precision < 3 || precision > 17) precision = 9;
    for (int j = 0; j < bvh->n_joints; j++) {
        int p = bvh->joints[j].parent;
        if (p >= j || (p < 0 && bvh->joints[j].is_end_site))
            return mdc_error_set(err, MDC_EINVAL,
                                 "bvh format: joint %d ('%s') must come after its parent", j,
                                 bvh->joints[j].name);
    }
    for (size_t k = 0; k < (size_t) bvh->n_frames * bvh->n_channels; k++)
        if (!isfinite(bvh->values[k]))
            return mdc_error_set(err, MDC_ENUMERIC, "bvh format: value %zu is not finite", k);
    mdc__sbuf_t b = {0};
    mdc__sbuf_puts(&b, "HIERARCHY\n");
    for (int j = 0; j < bvh->n_joints; j++)
        if (bvh->joints[j].parent < 0 && write_joint(&b, bvh, j, 0, precision) < 0) {
            free(b.s);
            return mdc_error_set(err, MDC_ERANGE, "bvh format: nesting deeper than %d",
                                 MDC_BVH_MAX_DEPTH);
        }
    mdc__sbuf_printf(&b, "MOTION\nFrames: %d\nFrame Time: %.9g\n", bvh->n_frames, bvh->frame_time);
    /* Columns in file order: the order CHANNELS lines were written (depth first). */
    int *order = malloc((size_t) (bvh->n_joints > 0 ? bvh->n_joints : 1) * sizeof *order);
    int n_order = 0, *stack = malloc((size_t) (bvh->n_joints + 1) * sizeof *stack), sp = 0;
    if (!order || !stack) {
        free(order), free(stack), free(b.s);
        return mdc_error_set(err, MDC_ENOMEM, "bvh format: out of memory");
    }
    for (int r = bvh->n_joints - 1; r >= 0; r--)
        if (bvh->joints[r].parent < 0) stack[sp++] = r;
    while (sp > 0) {
        int j = stack[--sp];
        order[n_order++] = j;
        for (int k = bvh->n_joints - 1; k > j; k--)
            if (bvh->joints[k].parent == j) stack[sp++] = k;
    }
    for (int f = 0; f < bvh->n_frames; f++) {
        const double *row = bvh->values + (size_t) f * bvh->n_channels;
        int first = 1;
        for (int o = 0; o < n_order; o++) {
            const mdc_bvh_joint_t *jt = &bvh->joints[order[o]];
            for (int c = 0; c < jt->n_channels; c++) {
                if (!first) mdc__sbuf_puts(&b, " ");
                put_num(&b, row[jt->first_channel + c], precision);
                first = 0;
            }
        }
        mdc__sbuf_puts(&b, "\n");
    }
    free(order), free(stack);
    if (b.failed) {
        free(b.s);
        return mdc_error_set(err, MDC_ENOMEM, "bvh format: out of memory");
    }
    *text = b.s;
    if (len) *len = b.n;
    return MDC_OK;
}

int mdc_bvh_save(const mdc_bvh_t *bvh, const char *path, int precision, mdc_error_t *err) {
    char *text = NULL;
    size_t len = 0;
    int rc = mdc_bvh_format(bvh, precision, &text, &len, err);
    if (rc < 0) return rc;
    rc = mdc__write_file_atomic(path, text, len, err);
    free(text);
    return rc;
}

/* ================================================================ rotations from points ===== */

/* Rest directions of the single-child bones: T-pose, Y up, facing +Z, +X left. */
static const double tpose_dir[MDC_H36M_JOINTS][3] = {
    {0, 0, 0},  {-1, 0, 0}, {0, -1, 0}, {0, -1, 0}, /* pelvis, r_hip, r_knee, r_ankle */
    {1, 0, 0},  {0, -1, 0}, {0, -1, 0},             /* l_hip, l_knee, l_ankle */
    {0, 1, 0},  {0, 1, 0},  {0, 1, 0},  {0, 1, 0},  /* spine, thorax, neck, head */
    {1, 0, 0},  {1, 0, 0},  {1, 0, 0},              /* l_shoulder, l_elbow, l_wrist */
    {-1, 0, 0}, {-1, 0, 0}, {-1, 0, 0},             /* r_shoulder, r_elbow, r_wrist */
};

/* End Site offsets of the leaves, metres in the leaf's frame (feet forward, head up, hands
 * along the arm): they only give importers a bone tail. */
static const double leaf_tail[MDC_H36M_JOINTS][3] = {
    [MDC_J_R_ANKLE] = {0, 0, 0.12}, [MDC_J_L_ANKLE] = {0, 0, 0.12},  [MDC_J_HEAD] = {0, 0.05, 0},
    [MDC_J_L_WRIST] = {0.08, 0, 0}, [MDC_J_R_WRIST] = {-0.08, 0, 0},
};

static int is_branch(int j) {
    return j == MDC_J_PELVIS || j == MDC_J_THORAX;
}

/* Minimal rotation q with q a = b for unit a, b (antiparallel: 180 degrees about any axis
 * perpendicular to a). */
static void q_between(double q[4], const double a[3], const double b[3]) {
    double c[3];
    mdc__cross3(c, a, b);
    double d = mdc__dot3(a, b);
    if (d < -1 + 1e-12) {
        double axis[3] = {0, -a[2], a[1]}; /* a x X */
        if (mdc__norm3(axis) < 1e-6) axis[0] = a[2], axis[1] = 0, axis[2] = -a[0];
        double n = mdc__norm3(axis);
        q[0] = 0, q[1] = axis[0] / n, q[2] = axis[1] / n, q[3] = axis[2] / n;
        return;
    }
    q[0] = 1 + d, q[1] = c[0], q[2] = c[1], q[3] = c[2];
    mdc__q_normalize(q);
}

/* Body frame of a branching joint: x from the right child to the left child, y towards the
 * upward child, orthogonalised. prev is used when the frame is degenerate. */
static void body_frame(double q[4], const double *P, int joint, const double prev[4]) {
    int r = joint == MDC_J_PELVIS ? MDC_J_R_HIP : MDC_J_R_SHOULDER;
    int l = joint == MDC_J_PELVIS ? MDC_J_L_HIP : MDC_J_L_SHOULDER;
    int u = joint == MDC_J_PELVIS ? MDC_J_SPINE : MDC_J_NECK;
    double x[3], y[3], z[3];
    for (int a = 0; a < 3; a++)
        x[a] = P[3 * l + a] - P[3 * r + a], y[a] = P[3 * u + a] - P[3 * joint + a];
    double nx = mdc__norm3(x);
    if (nx < 1e-9) {
        memcpy(q, prev, 4 * sizeof(double));
        return;
    }
    for (int a = 0; a < 3; a++) x[a] /= nx;
    double d = mdc__dot3(x, y);
    for (int a = 0; a < 3; a++) y[a] -= d * x[a];
    double ny = mdc__norm3(y);
    if (ny < 1e-9) {
        memcpy(q, prev, 4 * sizeof(double));
        return;
    }
    for (int a = 0; a < 3; a++) y[a] /= ny;
    mdc__cross3(z, x, y);
    double m[9] = {x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]}; /* columns x y z */
    mdc__mat_to_q(q, m);
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *) a, y = *(const double *) b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n) {
    qsort(v, (size_t) n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Tait-Bryan decomposition R = R_i(a) R_j(b) R_k(c) for distinct axes (i, j, k): both
 * solutions (a, b, c) and (a + pi, pi - b, c + pi), radians. With s = +1 for the cyclic
 * orders (XYZ, YZX, ZXY) and -1 otherwise: sin b = s R[i][k], tan a = -s R[j][k] / R[k][k],
 * tan c = -s R[i][j] / R[i][i]. */
static void euler_decompose(const double m[9], const int ax[3], double s1[3], double s2[3]) {
    int i = ax[0], j = ax[1], k = ax[2];
    double s = ((j - i + 3) % 3 == 1) ? 1 : -1;
    double sb = s * m[3 * i + k];
    sb = sb > 1 ? 1 : sb < -1 ? -1 : sb;
    double bb = asin(sb);
    if (cos(bb) > 1e-9) {
        s1[0] = atan2(-s * m[3 * j + k], m[3 * k + k]), s1[1] = bb;
        s1[2] = atan2(-s * m[3 * i + j], m[3 * i + i]);
        s2[0] = s1[0] + MDC__PI, s2[1] = MDC__PI - bb, s2[2] = s1[2] + MDC__PI;
        return;
    }
    /* Gimbal lock: only a combination of a and c is defined. Put it all in a: with c = 0,
     * Q = R R_j(-b) = R_i(a). */
    double qj[4], rj[9], q[9];
    mdc__q_axis(qj, j, -bb);
    mdc__q_to_mat(rj, qj);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            q[3 * r + c] = m[3 * r] * rj[c] + m[3 * r + 1] * rj[3 + c] + m[3 * r + 2] * rj[6 + c];
    int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    s1[0] = atan2(q[3 * i2 + i1], q[3 * i1 + i1]), s1[1] = bb, s1[2] = 0;
    memcpy(s2, s1, 3 * sizeof(double));
}

static double unwrap(double a, double ref) {
    return a + 360.0 * floor((ref - a) / 360.0 + 0.5);
}

/* Euler angles (degrees) of q in axis order ax, the solution nearest prev, unwrapped by 360
 * so importers that interpolate Euler curves see no jumps. */
static void euler_continuous(const double q[4], const int ax[3], const double *prev,
                             double out[3]) {
    double m[9], s[2][3];
    mdc__q_to_mat(m, q);
    euler_decompose(m, ax, s[0], s[1]);
    double best = INFINITY;
    for (int k = 0; k < 2; k++) {
        double d[3], cost = 0;
        for (int a = 0; a < 3; a++) {
            d[a] = s[k][a] * (180.0 / MDC__PI);
            if (prev)
                d[a] = unwrap(d[a], prev[a]), cost += fabs(d[a] - prev[a]);
            else
                d[a] = unwrap(d[a], 0);
        }
        if (cost < best) best = cost, memcpy(out, d, sizeof d);
        if (!prev) break;
    }
}

void mdc__euler_continuous(const double q[4], const int ax[3], const double *prev,
                           double out[3]) {
    euler_continuous(q, ax, prev, out);
}

/* The six rotation orders, the default (ZXY, what CMU-style files use) first. */
static const int euler_orders[6][3] = {{2, 0, 1}, {2, 1, 0}, {0, 1, 2},
                                       {0, 2, 1}, {1, 0, 2}, {1, 2, 0}};

/* Picks the rotation order for one joint over a clip: the default unless its middle angle
 * comes within ~26 degrees of +-90 (gimbal lock, where the outer angles spin wildly), then the
 * order whose middle angle stays farthest from it. q: n local rotations, stride 4 * stride. */
static int pick_order(const double *q, int n, int stride) {
    double worst[6];
    for (int o = 0; o < 6; o++) {
        int i = euler_orders[o][0], k = euler_orders[o][2];
        worst[o] = 0;
        for (int f = 0; f < n; f++) {
            double m[9];
            mdc__q_to_mat(m, q + (size_t) f * 4 * stride);
            worst[o] = fmax(worst[o], fabs(m[3 * i + k]));
        }
    }
    if (worst[0] < 0.9) return 0;
    int best = 0;
    for (int o = 1; o < 6; o++)
        if (worst[o] < worst[best] - 1e-9) best = o;
    return best;
}

int mdc_bvh_from_motion(const mdc_motion_t *m, const mdc_bvh_write_params_t *p_in, mdc_bvh_t **out,
                        mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "bvh writer: no output pointer");
    *out = NULL;
    if (!m) return mdc_error_set(err, MDC_EINVAL, "bvh writer: no motion");
    if (m->n_joints != MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_ESHAPE,
                             "bvh writer: the motion has %d joints; BVH output needs the %d-joint "
                             "Human3.6M layout",
                             m->n_joints, MDC_H36M_JOINTS);
    int rc = mdc_motion_check_finite(m, err);
    if (rc < 0) return rc;
    mdc_bvh_write_params_t p = p_in ? *p_in : mdc_bvh_write_default_params();
    if (!(p.scale > 0 && isfinite(p.scale)))
        return mdc_error_set(err, MDC_EINVAL, "bvh writer: scale %g must be positive", p.scale);
    const int N = m->n_frames, H = MDC_H36M_JOINTS;
    const int *par = mdc_h36m_parents;

    /* ---- joint layout: H36M joints in index order (already depth first), each child of a
     * branching joint preceded by its link joint when links are on, End Sites after leaves. */
    int map_h[MDC_H36M_JOINTS], link_of[MDC_H36M_JOINTS]; /* bvh index of joint / its link */
    mdc_bvh_t *b = calloc(1, sizeof *b);
    if (!b) return mdc_error_set(err, MDC_ENOMEM, "bvh writer: out of memory");
    b->joints = calloc(2 * H + 8, sizeof *b->joints);
    double *P = malloc((size_t) N * H * 3 * sizeof *P);         /* positions, double, file units */
    double *Wq = malloc((size_t) N * (2 * H) * 4 * sizeof *Wq); /* world rotation per bvh joint */
    double *tmp = malloc((size_t) N * 3 * sizeof *tmp);
    if (!b->joints || !P || !Wq || !tmp) {
        rc = mdc_error_set(err, MDC_ENOMEM, "bvh writer: out of memory");
        goto fail;
    }
    for (size_t k = 0; k < (size_t) N * H * 3; k++) P[k] = m->pos[k] * p.scale;

    int nj = 0, nch = 0;
    for (int h = 0; h < H; h++) {
        link_of[h] = -1;
        if (h > 0 && is_branch(par[h]) && p.links) {
            mdc_bvh_joint_t *L = &b->joints[nj];
            snprintf(L->name, sizeof L->name, "%s_%s", mdc_h36m_names[par[h]], mdc_h36m_names[h]);
            L->parent = map_h[par[h]];
            L->n_channels = 3;
            L->channel[0] = MDC_BVH_ZROT, L->channel[1] = MDC_BVH_XROT,
            L->channel[2] = MDC_BVH_YROT;
            L->first_channel = nch;
            nch += 3;
            link_of[h] = nj++;
        }
        mdc_bvh_joint_t *J = &b->joints[nj];
        snprintf(J->name, sizeof J->name, "%s", mdc_h36m_names[h]);
        J->parent = h == 0 ? -1 : (link_of[h] >= 0 ? link_of[h] : map_h[par[h]]);
        J->first_channel = nch;
        if (h == 0) {
            J->n_channels = 6;
            unsigned char ch[6] = {MDC_BVH_XPOS, MDC_BVH_YPOS, MDC_BVH_ZPOS,
                                   MDC_BVH_ZROT, MDC_BVH_XROT, MDC_BVH_YROT};
            memcpy(J->channel, ch, 6);
        } else {
            J->n_channels = 3;
            J->channel[0] = MDC_BVH_ZROT, J->channel[1] = MDC_BVH_XROT,
            J->channel[2] = MDC_BVH_YROT;
        }
        nch += J->n_channels;
        map_h[h] = nj++;
        int leaf = 1;
        for (int c = h + 1; c < H; c++) leaf &= par[c] != h;
        if (leaf) {
            mdc_bvh_joint_t *E = &b->joints[nj++];
            snprintf(E->name, sizeof E->name, "%s_end", mdc_h36m_names[h]);
            E->parent = map_h[h];
            E->is_end_site = 1;
            for (int a = 0; a < 3; a++) E->offset[a] = leaf_tail[h][a] * p.scale;
        }
    }
    b->n_joints = nj, b->n_channels = nch, b->n_frames = N, b->frame_time = 1.0 / m->rate;
    b->values = calloc((size_t) N * nch, sizeof *b->values);
    if (!b->values) {
        rc = mdc_error_set(err, MDC_ENOMEM, "bvh writer: out of memory for %d frames", N);
        goto fail;
    }

    /* ---- body frames of the branching joints, per frame. */
    double *body[2] = {Wq, Wq + (size_t) N * 4}; /* borrow Wq's storage until solved below */
    double *body_store = malloc((size_t) N * 8 * sizeof(double));
    if (!body_store) {
        rc = mdc_error_set(err, MDC_ENOMEM, "bvh writer: out of memory");
        goto fail;
    }
    body[0] = body_store, body[1] = body_store + (size_t) N * 4;
    for (int f = 0; f < N; f++)
        for (int k = 0; k < 2; k++) {
            double id[4] = {1, 0, 0, 0};
            body_frame(body[k] + 4 * f, P + (size_t) f * H * 3, k ? MDC_J_THORAX : MDC_J_PELVIS,
                       f ? body[k] + 4 * (f - 1) : id);
        }

    /* ---- rest offsets (file units) of every H36M joint relative to its parent. */
    double off[MDC_H36M_JOINTS][3] = {{0}};
    for (int h = 1; h < H; h++) {
        int q = par[h];
        for (int f = 0; f < N; f++) {
            const double *a = P + ((size_t) f * H + h) * 3, *o = P + ((size_t) f * H + q) * 3;
            double d[3] = {a[0] - o[0], a[1] - o[1], a[2] - o[2]};
            tmp[f] = mdc__norm3(d);
        }
        double len = median(tmp, N);
        double dir[3] = {tpose_dir[h][0], tpose_dir[h][1], tpose_dir[h][2]};
        if (is_branch(q)) {
            /* Median of the child vector in the parent's body frame, per component. */
            double med[3];
            for (int a = 0; a < 3; a++) {
                for (int f = 0; f < N; f++) {
                    const double *pa = P + ((size_t) f * H + h) * 3,
                                 *po = P + ((size_t) f * H + q) * 3;
                    double d[3] = {pa[0] - po[0], pa[1] - po[1], pa[2] - po[2]}, inv[4], v[3];
                    mdc__q_conj(inv, body[q == MDC_J_THORAX] + 4 * f);
                    mdc__q_rotate(v, inv, d);
                    tmp[f] = v[a];
                }
                med[a] = median(tmp, N);
            }
            double n = mdc__norm3(med);
            if (n > 1e-9)
                for (int a = 0; a < 3; a++) dir[a] = med[a] / n;
        }
        for (int a = 0; a < 3; a++) off[h][a] = dir[a] * len;
        mdc_bvh_joint_t *J = &b->joints[map_h[h]];
        memcpy(J->offset, off[h], sizeof J->offset);
    }

    /* ---- world rotations per frame, then local Euler channels. */
    const int NB = nj;
    for (int f = 0; f < N; f++) {
        const double *Pf = P + (size_t) f * H * 3;
        double *W = Wq + (size_t) f * NB * 4;
        for (int k = 0; k < NB; k++) mdc__q_identity(W + 4 * k);
        for (int h = 0; h < H; h++) {
            int jb = map_h[h];
            int above = b->joints[jb].parent; /* bvh parent: link, H36M parent or -1 */
            double Wa[4] = {1, 0, 0, 0};
            if (above >= 0) memcpy(Wa, W + 4 * above, sizeof Wa);
            if (is_branch(h)) {
                memcpy(W + 4 * jb, body[h == MDC_J_THORAX] + 4 * f, 4 * sizeof(double));
                /* Links: swing from the body frame onto each child's actual direction. */
                for (int c = h + 1; c < H; c++) {
                    if (par[c] != h || link_of[c] < 0) continue;
                    double rest[3], act[3], sw[4];
                    mdc__q_rotate(rest, W + 4 * jb, off[c]);
                    for (int a = 0; a < 3; a++) act[a] = Pf[3 * c + a] - Pf[3 * h + a];
                    double nr = mdc__norm3(rest), na = mdc__norm3(act);
                    double *WL = W + 4 * link_of[c];
                    if (nr < 1e-9 || na < 1e-9) {
                        memcpy(WL, W + 4 * jb, 4 * sizeof(double));
                        continue;
                    }
                    for (int a = 0; a < 3; a++) rest[a] /= nr, act[a] /= na;
                    q_between(sw, rest, act);
                    mdc__q_mul(WL, sw, W + 4 * jb);
                    mdc__q_normalize(WL);
                }
                continue;
            }
            int child = -1;
            for (int c = h + 1; c < H; c++)
                if (par[c] == h) child = c;
            if (child < 0) { /* leaf */
                memcpy(W + 4 * jb, Wa, sizeof Wa);
                continue;
            }
            double rest[3], act[3], sw[4];
            mdc__q_rotate(rest, Wa, off[child]);
            for (int a = 0; a < 3; a++) act[a] = Pf[3 * child + a] - Pf[3 * h + a];
            double nr = mdc__norm3(rest), na = mdc__norm3(act);
            if (nr < 1e-9 || na < 1e-9) { /* zero-length bone: no direction to follow */
                memcpy(W + 4 * jb, Wa, sizeof Wa);
                continue;
            }
            for (int a = 0; a < 3; a++) rest[a] /= nr, act[a] /= na;
            q_between(sw, rest, act);
            mdc__q_mul(W + 4 * jb, sw, Wa);
            mdc__q_normalize(W + 4 * jb);
        }
    }

    /* ---- local rotations (in place of the world ones), one rotation order per joint chosen
     * over the whole clip, then the channels. */
    double *Lq = malloc((size_t) N * NB * 4 * sizeof *Lq);
    if (!Lq) {
        free(body_store);
        rc = mdc_error_set(err, MDC_ENOMEM, "bvh writer: out of memory");
        goto fail;
    }
    for (int f = 0; f < N; f++) {
        const double *W = Wq + (size_t) f * NB * 4;
        for (int k = 0; k < NB; k++) {
            double *loc = Lq + ((size_t) f * NB + k) * 4, inv[4];
            int pk = b->joints[k].parent;
            if (pk >= 0) {
                mdc__q_conj(inv, W + 4 * pk);
                mdc__q_mul(loc, inv, W + 4 * k);
            } else {
                memcpy(loc, W + 4 * k, 4 * sizeof(double));
            }
        }
    }
    int order[2 * MDC_H36M_JOINTS + 8];
    for (int k = 0; k < NB; k++) {
        mdc_bvh_joint_t *J = &b->joints[k];
        if (J->is_end_site) continue;
        order[k] = pick_order(Lq + (size_t) k * 4, N, NB);
        int r0 = J->parent < 0 ? 3 : 0;
        for (int c = 0; c < 3; c++)
            J->channel[r0 + c] = (unsigned char) (MDC_BVH_XROT + euler_orders[order[k]][c]);
    }
    for (int f = 0; f < N; f++) {
        const double *Pf = P + (size_t) f * H * 3;
        double *row = b->values + (size_t) f * nch;
        const double *prow = f ? row - nch : NULL;
        for (int k = 0; k < NB; k++) {
            const mdc_bvh_joint_t *J = &b->joints[k];
            if (J->is_end_site) continue;
            int c0 = J->first_channel;
            if (J->parent < 0) {
                for (int a = 0; a < 3; a++) row[c0 + a] = Pf[a];
                c0 += 3;
            }
            euler_continuous(Lq + ((size_t) f * NB + k) * 4, euler_orders[order[k]],
                             prow ? prow + c0 : NULL, row + c0);
        }
    }
    free(Lq);
    free(body_store);
    free(P), free(Wq), free(tmp);
    *out = b;
    return MDC_OK;
fail:
    free(P), free(Wq), free(tmp);
    mdc_bvh_free(b);
    return rc;
}

int mdc_bvh_write_motion(const mdc_motion_t *m, const char *path, const mdc_bvh_write_params_t *p,
                         mdc_error_t *err) {
    mdc_bvh_t *b = NULL;
    int rc = mdc_bvh_from_motion(m, p, &b, err);
    if (rc < 0) return rc;
    rc = mdc_bvh_save(b, path, p ? p->precision : 9, err);
    mdc_bvh_free(b);
    return rc;
}
