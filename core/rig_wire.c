/*
 * rig_wire.c - rigs declared over the wire and rotation clips on them (rig_wire.h).
 *
 * Design. A joint list becomes BVH text (each joint a JOINT with its offset and three
 * rotation channels in its order, the root joint six) and goes through mdc_bvh_parse, so both
 * declaration forms end as the same parsed hierarchy and the mapping, FK and the rig solve
 * (rig.c) see nothing new. Quaternions become Euler channel values with
 * mdc__euler_continuous (the solution nearest the previous frame, so slerp on the channels
 * inside rig.c never takes the long way) and come back as the product of the channel
 * rotations in channel order, which is how bvh.c composes them. A BVH joint with one or two
 * rotation channels cannot hold an arbitrary rotation and is refused; one with none keeps
 * the identity.
 *
 * Limits: the rest frame of a joint list whose rest pose does not stand (bones along +X) makes
 * the up and facing inference guess; PROTOCOL.md asks such clients for a pose.
 */
#include "rig_wire.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "footfix.h"
#include "motion_internal.h"

static const char *const order_names[6] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};

void mdc_rig_wire_free(mdc_rig_wire_t *w) {
    if (!w) return;
    mdc_bvh_free(w->ref);
    mdc_skelmap_free(w->map);
    free(w->ex);
    free(w->bvh_index);
    free(w->parent);
    free(w->mapped);
    mdc_rig_free(w->rig50);
    free(w);
}

/* Rotation channel columns and axes of joint k: 0 or 3 of them (n returned). */
static int rot_channels(const mdc_bvh_joint_t *j, int col[3], int ax[3]) {
    int n = 0;
    for (int c = 0; c < j->n_channels; c++)
        if (j->channel[c] >= MDC_BVH_XROT && n < 3)
            col[n] = j->first_channel + c, ax[n] = j->channel[c] - MDC_BVH_XROT, n++;
    return n;
}

static void q_from_row(const mdc_bvh_joint_t *j, const double *row, double q[4]) {
    mdc__q_identity(q);
    for (int c = 0; c < j->n_channels; c++) {
        if (j->channel[c] < MDC_BVH_XROT) continue;
        double r[4];
        mdc__q_axis(r, j->channel[c] - MDC_BVH_XROT, row[j->first_channel + c] * MDC__PI / 180.0);
        mdc__q_mul(q, q, r);
    }
}

/* Writes quaternion q into joint k's rotation channels of row (prev: the same joint's angles
 * in the previous frame, or NULL). */
static void q_to_row(const mdc_bvh_joint_t *j, const double q[4], const double *prev_row,
                     double *row) {
    int col[3], ax[3];
    if (rot_channels(j, col, ax) != 3) return;
    double pv[3], out[3];
    if (prev_row)
        for (int a = 0; a < 3; a++) pv[a] = prev_row[col[a]];
    mdc__euler_continuous(q, ax, prev_row ? pv : NULL, out);
    for (int a = 0; a < 3; a++) row[col[a]] = out[a];
}

/* Position channels of joint k: a local position p (rig units) -> channel values. */
static void pos_to_row(const mdc_bvh_joint_t *j, int translation, const double p[3], double *row) {
    for (int c = 0; c < j->n_channels; c++)
        if (j->channel[c] <= MDC_BVH_ZPOS) {
            int a = j->channel[c];
            row[j->first_channel + c] =
                translation == MDC_BVH_TRANSLATION_ADD ? p[a] - j->offset[a] : p[a];
        }
}

static void row_to_pos(const mdc_bvh_joint_t *j, int translation, const double *row, double p[3]) {
    for (int a = 0; a < 3; a++) p[a] = j->offset[a];
    for (int c = 0; c < j->n_channels; c++)
        if (j->channel[c] <= MDC_BVH_ZPOS) {
            int a = j->channel[c];
            double v = row[j->first_channel + c];
            p[a] = translation == MDC_BVH_TRANSLATION_ADD ? j->offset[a] + v : v;
        }
}

/* ------------------------------------------------------------------ construction */

static int pick_table(const mdc_bvh_t *b, double scale, mdc_rig_wire_t *w, mdc_error_t *err) {
    w->ex = calloc(1, sizeof *w->ex);
    if (!w->ex) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    mdc_skelmap_t *autom = NULL;
    mdc_error_t aerr = {{0}};
    int arc = mdc_skelmap_auto(b, &autom, w->ex, &aerr);
    const mdc_skelmap_t *bi = NULL;
    for (int i = 0; i < mdc_skelmap_builtin_count() && !bi; i++)
        if (mdc_skelmap_check(mdc_skelmap_builtin_at(i), b, NULL) == MDC_OK)
            bi = mdc_skelmap_builtin_at(i);
    if (bi) {
        w->map = malloc(sizeof *w->map);
        if (!w->map) {
            mdc_skelmap_free(autom);
            return mdc_error_set(err, MDC_ENOMEM, "out of memory");
        }
        memcpy(w->map, bi, sizeof *w->map);
        char fam[sizeof w->ex->family];
        snprintf(fam, sizeof fam, "built-in table %.24s (%.40s)", bi->name, bi->describe);
        memcpy(w->ex->family, fam, sizeof fam);
        if (arc < 0) { /* the table is the authority; say what it states */
            snprintf(w->ex->units, sizeof w->ex->units, "scale %g to metres (table %.24s)",
                     bi->scale, bi->name);
            snprintf(w->ex->up, sizeof w->ex->up, "axes %s%c %s%c %s%c (table %.24s)",
                     bi->axes[0] < 0 ? "-" : "", "XYZ"[abs(bi->axes[0]) - 1],
                     bi -> axes[1] < 0 ? "-" : "", "XYZ"[abs(bi->axes[1]) - 1],
                     bi -> axes[2] < 0 ? "-" : "", "XYZ"[abs(bi->axes[2]) - 1], bi -> name);
            snprintf(w->ex->facing, sizeof w->ex->facing, "as table %.24s states", bi->name);
        }
        mdc_skelmap_free(autom);
    } else if (arc < 0) {
        return mdc_error_set(err, arc, "%s", aerr.msg);
    } else {
        w->map = autom;
    }
    if (scale > 0) w->map->scale = scale;
    return MDC_OK;
}

/* Everything after the hierarchy is known: wire order, root joint, checks, the rig. ref has
 * the reference pose as its only frame. */
static int finish(mdc_rig_wire_t *w, const char *root_joint, const mdc_rig_wire_joint_t *decl,
                  mdc_error_t *err) {
    const mdc_bvh_t *b = w->ref;
    int n = mdc_bvh_count_joints(b);
    if (n > MDC_RIG_WIRE_MAX_JOINTS)
        return mdc_error_set(err, MDC_ERANGE, "%d joints, more than the limit of %d", n,
                             MDC_RIG_WIRE_MAX_JOINTS);
    w->n_joints = n;
    w->bvh_index = malloc(sizeof(int) * (size_t) n);
    w->parent = malloc(sizeof(int) * (size_t) n);
    w->mapped = calloc((size_t) n, sizeof(int));
    int *wire_of = malloc(sizeof(int) * (size_t) b->n_joints);
    if (!w->bvh_index || !w->parent || !w->mapped || !wire_of) {
        free(wire_of);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    /* wire order: the declared list's, else the hierarchy's (End Sites left out) */
    int k = 0;
    for (int i = 0; i < b->n_joints; i++) {
        wire_of[i] = -1;
        if (b->joints[i].is_end_site) continue;
        wire_of[i] = k;
        w->bvh_index[k] = i;
        k++;
    }
    for (k = 0; decl && k < n; k++) {
        int i = mdc_bvh_find(b, decl[k].name);
        MDC_ASSERT(i >= 0 && !b->joints[i].is_end_site);
        w->bvh_index[k] = i;
        wire_of[i] = k;
    }
    for (k = 0; k < n; k++) {
        int p = b->joints[w->bvh_index[k]].parent;
        w->parent[k] = p < 0 ? -1 : wire_of[p];
    }
    free(wire_of);
    w->root_joint = 0;
    if (root_joint && root_joint[0]) {
        int j = mdc_bvh_find(b, root_joint);
        if (j < 0 || b->joints[j].is_end_site)
            return mdc_error_set(err, MDC_ENOTFOUND,
                                 "root_joint: no joint called '%.60s' (names are case-sensitive)",
                                 root_joint);
        for (k = 0; k < n; k++)
            if (w->bvh_index[k] == j) w->root_joint = k;
    }
    for (k = 0; k < n; k++) {
        const mdc_bvh_joint_t *j = &b->joints[w->bvh_index[k]];
        int col[3], ax[3], npos = 0;
        int nr = rot_channels(j, col, ax);
        for (int c = 0; c < j->n_channels; c++) npos += j->channel[c] <= MDC_BVH_ZPOS;
        if (nr != 0 && nr != 3)
            return mdc_error_set(err, MDC_EINVAL,
                                 "joint '%s' has %d rotation channels; a rig for rotations needs "
                                 "0 or 3 per joint",
                                 j->name, nr);
        if (k == w->root_joint && npos != 3)
            return mdc_error_set(err, MDC_EINVAL,
                                 "root_joint '%s' has %d position channels, so it cannot carry "
                                 "the root translation; name the joint that moves (the hips) "
                                 "as root_joint",
                                 j->name, npos);
    }
    for (int h = 0; h < MDC_H36M_JOINTS; h++)
        for (int s = 0; s < w->map->rule[h].n_src; s++) {
            int j = mdc_bvh_find(b, w->map->rule[h].src[s]);
            for (k = 0; j >= 0 && k < n; k++)
                if (w->bvh_index[k] == j) w->mapped[k] = 1;
        }
    return mdc_rig_wire_rig(w, 50.0, &w->rig50, err);
}

int mdc_rig_wire_rig(const mdc_rig_wire_t *w, double rate, mdc_rig_t **out, mdc_error_t *err) {
    if (!(rate > 0)) return mdc_error_set(err, MDC_EINVAL, "rig rate %g Hz", rate);
    mdc_bvh_t b = *w->ref; /* the rig writes at the hierarchy's frame rate */
    b.frame_time = 1.0 / rate;
    return mdc_rig_new(&b, w->map, "rig", out, err);
}

/* The reference frame: row `drop` of the parsed BVH (the first real frame), as a 1-frame copy
 * of it that owns its arrays. */
static int one_frame(const mdc_bvh_t *src, int row, mdc_bvh_t **out, mdc_error_t *err) {
    mdc_bvh_t *b = calloc(1, sizeof *b);
    if (!b) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    *b = *src;
    b->joints = malloc(sizeof *b->joints * (size_t) src->n_joints);
    b->values = malloc(sizeof *b->values * (size_t) (src->n_channels ? src->n_channels : 1));
    if (!b->joints || !b->values) {
        free(b->joints), free(b->values), free(b);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    memcpy(b->joints, src->joints, sizeof *b->joints * (size_t) src->n_joints);
    memcpy(b->values, src->values + (size_t) row * src->n_channels,
           sizeof *b->values * (size_t) src->n_channels);
    b->n_frames = 1;
    b->frame_time = 1.0 / 50.0;
    *out = b;
    return MDC_OK;
}

static int from_parsed(mdc_bvh_t *parsed, const char *root_joint, double scale,
                       const mdc_rig_wire_joint_t *decl, mdc_rig_wire_t **out, mdc_error_t *err) {
    mdc_rig_wire_t *w = calloc(1, sizeof *w);
    if (!w) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    int n = mdc_bvh_count_joints(parsed);
    int rc = n > MDC_RIG_WIRE_MAX_JOINTS
                 ? mdc_error_set(err, MDC_ERANGE, "%d joints, more than the limit of %d", n,
                                 MDC_RIG_WIRE_MAX_JOINTS)
                 : pick_table(parsed, scale, w, err);
    if (rc == MDC_OK) {
        int drop = w->map->drop_frames < parsed->n_frames ? w->map->drop_frames : 0;
        w->map->drop_frames = 0;
        rc = one_frame(parsed, drop, &w->ref, err);
    }
    if (rc == MDC_OK) rc = finish(w, root_joint, decl, err);
    if (rc < 0) {
        mdc_rig_wire_free(w);
        return rc;
    }
    *out = w;
    return MDC_OK;
}

int mdc_rig_wire_from_bvh(const char *text, size_t len, const char *root_joint, double scale,
                          mdc_rig_wire_t **out, mdc_error_t *err) {
    *out = NULL;
    /* A hierarchy alone gets a rest frame: every channel 0 (position channels: the offset's
     * value, as replace mode reads them), added after parsing the hierarchy once. */
    int has_motion = 0;
    for (size_t i = 0; i + 6 <= len; i++)
        if (memcmp(text + i, "MOTION", 6) == 0) has_motion = 1;
    if (has_motion) {
        mdc_bvh_t *b = NULL;
        int rc = mdc_bvh_parse(text, len, &b, err);
        if (rc == MDC_OK) rc = from_parsed(b, root_joint, scale, NULL, out, err);
        mdc_bvh_free(b);
        return rc;
    }
    static const char tail[] = "\nMOTION\nFrames: 1\nFrame Time: 0.02\n";
    /* count the channels: parse once with a dummy row of the right length */
    size_t cap = len + sizeof tail + 16;
    char *t = malloc(cap);
    if (!t) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    memcpy(t, text, len);
    memcpy(t + len, tail, sizeof tail);
    size_t tl = len + sizeof tail - 1;
    /* channels = the CHANNELS counts of the text */
    long nch = 0;
    for (const char *p = t; (p = strstr(p, "CHANNELS")) != NULL; p += 8)
        nch += strtol(p + 8, NULL, 10);
    if (nch < 0 || nch > 6L * 4096) {
        free(t);
        return mdc_error_set(err, MDC_EPARSE, "bvh: CHANNELS counts do not add up");
    }
    char *t2 = realloc(t, tl + (size_t) nch * 2 + 4);
    if (!t2) {
        free(t);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    t = t2;
    for (long i = 0; i < nch; i++) t[tl++] = '0', t[tl++] = ' ';
    t[tl++] = '\n';
    mdc_bvh_t *b = NULL;
    int rc = mdc_bvh_parse(t, tl, &b, err);
    free(t);
    if (rc == MDC_OK) {
        /* rest frame: position channels hold the offset in replace mode (bvh.h) */
        for (int j = 0; j < b->n_joints; j++) {
            const mdc_bvh_joint_t *jj = &b->joints[j];
            pos_to_row(jj, MDC_BVH_TRANSLATION_REPLACE, jj->offset, b->values);
        }
        rc = from_parsed(b, root_joint, scale, NULL, out, err);
    }
    mdc_bvh_free(b);
    return rc;
}

/* Depth-first text of joint k and its subtree. */
static void put_joint(mdc__sbuf_t *s, const mdc_rig_wire_joint_t *j, int n, int k, int rootj,
                      int depth) {
    static const char *const axn[3] = {"Xrotation", "Yrotation", "Zrotation"};
    const char *o = order_names[j[k].order >= 0 && j[k].order < 6 ? j[k].order : 4];
    mdc__sbuf_printf(s, "%*s%s %s\n%*s{\n%*sOFFSET %.17g %.17g %.17g\n", depth, "",
                     j[k].parent < 0 ? "ROOT" : "JOINT", j[k].name, depth, "", depth + 1, "",
                     j[k].offset[0], j[k].offset[1], j[k].offset[2]);
    if (k == rootj)
        mdc__sbuf_printf(s, "%*sCHANNELS 6 Xposition Yposition Zposition %s %s %s\n", depth + 1, "",
                         axn[o[0] - 'X'], axn[o[1] - 'X'], axn[o[2] - 'X']);
    else
        mdc__sbuf_printf(s, "%*sCHANNELS 3 %s %s %s\n", depth + 1, "", axn[o[0] - 'X'],
                         axn[o[1] - 'X'], axn[o[2] - 'X']);
    for (int c = 0; c < n; c++)
        if (j[c].parent == k) put_joint(s, j, n, c, rootj, depth + 1);
    mdc__sbuf_printf(s, "%*s}\n", depth, "");
}

int mdc_rig_wire_from_joints(const mdc_rig_wire_joint_t *joints, int n, const char *root_joint,
                             double scale, const double *pose_q, const double *pose_root,
                             mdc_rig_wire_t **out, mdc_error_t *err) {
    *out = NULL;
    if (n < 1 || n > MDC_RIG_WIRE_MAX_JOINTS)
        return mdc_error_set(err, MDC_ERANGE, "%d joints (1..%d)", n, MDC_RIG_WIRE_MAX_JOINTS);
    int root = -1, rootj = -1;
    for (int k = 0; k < n; k++) {
        if (joints[k].parent < 0) root = k;
        if (joints[k].parent >= n || joints[k].parent == k)
            return mdc_error_set(err, MDC_EINVAL, "joint %d: parent %d", k, joints[k].parent);
    }
    if (root < 0) return mdc_error_set(err, MDC_EINVAL, "no root joint");
    rootj = root;
    if (root_joint && root_joint[0]) {
        rootj = -1;
        for (int k = 0; k < n; k++)
            if (strcmp(joints[k].name, root_joint) == 0) rootj = k;
        if (rootj < 0)
            return mdc_error_set(err, MDC_ENOTFOUND, "root_joint: no joint called '%.60s'",
                                 root_joint);
    }
    mdc__sbuf_t s = {0};
    mdc__sbuf_puts(&s, "HIERARCHY\n");
    put_joint(&s, joints, n, root, rootj, 0);
    mdc__sbuf_printf(&s, "MOTION\nFrames: 1\nFrame Time: 0.02\n");
    /* the reference row, in the same depth-first order: 0s, filled below from the pose */
    for (int k = 0; k < n; k++) mdc__sbuf_puts(&s, k == rootj ? "0 0 0 0 0 0 " : "0 0 0 ");
    mdc__sbuf_puts(&s, "\n");
    if (s.failed) {
        free(s.s);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    mdc_bvh_t *b = NULL;
    int rc = mdc_bvh_parse(s.s, s.n, &b, err);
    free(s.s);
    if (rc < 0) return mdc_error_prefix(err, rc, "rig");
    for (int k = 0; k < n; k++) {
        int j = mdc_bvh_find(b, joints[k].name);
        MDC_ASSERT(j >= 0);
        const mdc_bvh_joint_t *jj = &b->joints[j];
        double p[3] = {jj->offset[0], jj->offset[1], jj->offset[2]};
        if (k == rootj && pose_root) memcpy(p, pose_root, sizeof p);
        pos_to_row(jj, MDC_BVH_TRANSLATION_REPLACE, p, b->values);
        if (pose_q) {
            double q[4] = {pose_q[4 * k], pose_q[4 * k + 1], pose_q[4 * k + 2], pose_q[4 * k + 3]};
            mdc__q_normalize(q);
            q_to_row(jj, q, NULL, b->values);
        }
    }
    rc = from_parsed(b, joints[rootj].name, scale, joints, out, err);
    mdc_bvh_free(b);
    if (rc == MDC_OK) (*out)->map->translation = MDC_BVH_TRANSLATION_REPLACE;
    return rc;
}

/* ------------------------------------------------------------------ clips and frames */

int mdc_rig_wire_clip(const mdc_rig_wire_t *w, const float *q, const float *root, int n,
                      double rate, mdc_bvh_t **out, mdc_error_t *err) {
    *out = NULL;
    if (n < 1 || !(rate > 0))
        return mdc_error_set(err, MDC_EINVAL, "clip: %d frames at %g Hz", n, rate);
    const mdc_bvh_t *r = w->ref;
    mdc_bvh_t *b = calloc(1, sizeof *b);
    if (!b) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    *b = *r;
    b->joints = malloc(sizeof *b->joints * (size_t) r->n_joints);
    b->values =
        malloc(sizeof *b->values * (size_t) n * (size_t) (r->n_channels ? r->n_channels : 1));
    if (!b->joints || !b->values) {
        mdc_bvh_free(b);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for a %d-frame clip", n);
    }
    memcpy(b->joints, r->joints, sizeof *b->joints * (size_t) r->n_joints);
    b->n_frames = n;
    b->frame_time = 1.0 / rate;
    int tr = w->map->translation;
    for (int f = 0; f < n; f++) {
        double *row = b->values + (size_t) f * r->n_channels;
        memcpy(row, r->values, sizeof *row * (size_t) r->n_channels); /* position channels */
        for (int k = 0; k < w->n_joints; k++) {
            const mdc_bvh_joint_t *j = &r->joints[w->bvh_index[k]];
            /* every position channel but the root joint's holds its offset */
            double off[3] = {j->offset[0], j->offset[1], j->offset[2]};
            if (k == w->root_joint) {
                const float *t = root + 3 * (size_t) f;
                off[0] = t[0], off[1] = t[1], off[2] = t[2];
            }
            pos_to_row(j, tr, off, row);
            const float *qf = q + ((size_t) f * w->n_joints + k) * 4;
            double qd[4] = {qf[0], qf[1], qf[2], qf[3]};
            mdc__q_normalize(qd);
            q_to_row(j, qd, f ? row - r->n_channels : NULL, row);
        }
    }
    *out = b;
    return MDC_OK;
}

/* When the root joint is below the hierarchy's ROOT, the wire carries no translation for the
 * joints above it (they hold their offsets), yet a BVH row may move them (rig.c places a clip
 * by the ROOT's channels). The root joint's local position then absorbs that motion: with the
 * rotations unchanged, its world position is linear in its local one through its parent's
 * world rotation R, so p_local += R^T (actual - as the wire would place it). */
static void absorb_ancestors(const mdc_rig_wire_t *w, const mdc_bvh_t *b, const double *row,
                             double p[3]) {
    int rj = w->bvh_index[w->root_joint], par = b->joints[rj].parent;
    if (par < 0) return;
    int nj = b->n_joints, tr = w->map->translation;
    double *wp = malloc(sizeof(double) * (size_t) nj * 3 * 2 + sizeof(double) * (size_t) nj * 9 +
                        sizeof(double) * (size_t) (b->n_channels ? b->n_channels : 1));
    if (!wp) return;
    double *wp2 = wp + (size_t) nj * 3, *wr = wp2 + (size_t) nj * 3, *row2 = wr + (size_t) nj * 9;
    memcpy(row2, row, sizeof(double) * (size_t) b->n_channels);
    for (int a = par; a >= 0; a = b->joints[a].parent)
        pos_to_row(&b->joints[a], tr, b->joints[a].offset, row2);
    mdc_bvh_fk_frame(b, row, tr, wp, wr);
    mdc_bvh_fk_frame(b, row2, tr, wp2, NULL);
    const double *R = wr + (size_t) par * 9;
    double d[3] = {wp[3 * rj] - wp2[3 * rj], wp[3 * rj + 1] - wp2[3 * rj + 1],
                   wp[3 * rj + 2] - wp2[3 * rj + 2]};
    for (int a = 0; a < 3; a++) p[a] += R[a] * d[0] + R[3 + a] * d[1] + R[6 + a] * d[2];
    free(wp);
}

void mdc_rig_wire_frame(const mdc_rig_wire_t *w, const mdc_bvh_t *b, int f, float *q, float *root) {
    const double *row = b->values + (size_t) f * b->n_channels;
    for (int k = 0; k < w->n_joints; k++) {
        const mdc_bvh_joint_t *j = &b->joints[w->bvh_index[k]];
        double qd[4];
        q_from_row(j, row, qd);
        if (qd[0] < 0) /* one hemisphere, so consecutive frames do not flip sign */
            for (int a = 0; a < 4; a++) qd[a] = -qd[a];
        for (int a = 0; a < 4; a++) q[4 * k + a] = (float) qd[a];
        if (k == w->root_joint) {
            double p[3];
            row_to_pos(j, w->map->translation, row, p);
            absorb_ancestors(w, b, row, p);
            for (int a = 0; a < 3; a++) root[a] = (float) p[a];
        }
    }
}

/* ------------------------------------------------------------------ contacts */

int mdc_rig_wire_contacts(const mdc_motion_t *m, int his, int gap, unsigned char *out,
                          mdc_error_t *err) {
    int n = m->n_frames;
    if (m->n_joints != MDC_H36M_JOINTS || his < 0 || gap < 0 || his + gap > n)
        return mdc_error_set(err, MDC_ESHAPE, "contacts: %d joints, layout %d + %d of %d frames",
                             m->n_joints, his, gap, n);
    mdc_footfix_params_t p = mdc_footfix_default_params();
    static const int ank[2] = {MDC_J_L_ANKLE, MDC_J_R_ANKLE};
    double fa = INFINITY, fb = INFINITY;
    for (int f = 0; f < n; f++)
        for (int s = 0; s < 2; s++) {
            double y = mdc_motion_at(m, f, ank[s])[1];
            if (f < his) fa = fmin(fa, y);
            if (f >= his + gap) fb = fmin(fb, y);
        }
    if (!isfinite(fa)) fa = isfinite(fb) ? fb : 0;
    if (!isfinite(fb)) fb = fa;
    memset(out, 0, (size_t) n);
    for (int s = 0; s < 2; s++) {
        int in = 0;
        for (int f = 0; f < n; f++) {
            double u = gap > 0 ? (f - his + 1.0) / (gap + 1.0) : 0.5;
            u = u < 0 ? 0 : u > 1 ? 1 : u;
            double floor_y = fa + u * (fb - fa);
            const float *a = mdc_motion_at(m, f, ank[s]);
            const float *b = mdc_motion_at(m, f > 0 ? f - 1 : (n > 1 ? 1 : 0), ank[s]);
            double dx = (double) a[0] - b[0], dz = (double) a[2] - b[2];
            double v = n > 1 ? sqrt(dx * dx + dz * dz) * m->rate : 0;
            double h = a[1] - floor_y;
            if (!in)
                in = h < p.on_height && v < p.on_speed;
            else
                in = !(h > p.off_height || v > p.off_speed);
            if (in) out[f] |= (unsigned char) (1u << s);
        }
    }
    return MDC_OK;
}
