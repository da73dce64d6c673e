/*
 * rig.c - the minor-3 rig messages: the `rig` declaration, rotation clips, the rig reply.
 *
 * Design. proto knows nothing of BVH or of the mapper (core/), so it checks what needs no
 * skeleton knowledge: the JSON shapes, names, the tree of a joint list (one root, parents in
 * range, no cycle: a cycle is found by walking up from every joint at most n steps, and
 * reported with its members), unit quaternions (normalised here, so later code never sees a
 * norm off by the tolerance) and the counts of arrays. A BVH text is carried as it came; the
 * server parses and maps it. The joint count of a rotation clip is checked against the
 * connection's rig by the server (mdc_proto_check_rig_clip), which is the only one who knows it.
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define NELEM(a) ((int) (sizeof(a) / sizeof((a)[0])))

const char *const mdc_proto_rig_orders[6] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
static const char *const unit_names[] = {"m", "cm", "mm", "in"};

void mdc_proto_rig_free(mdc_proto_rig_t *r) {
    if (!r) return;
    free(r->bvh);
    free(r->joints);
    free(r->pose_rot);
    memset(r, 0, sizeof *r);
}

int mdc_proto_rig_same(const mdc_proto_rig_t *a, const mdc_proto_rig_t *b) {
    if (!!a->bvh != !!b->bvh || a->n_joints != b->n_joints || a->units != b->units ||
        a->has_pose != b->has_pose || strcmp(a->root_joint, b->root_joint) != 0)
        return 0;
    if (a->bvh) return a->bvh_len == b->bvh_len && memcmp(a->bvh, b->bvh, a->bvh_len) == 0;
    for (int i = 0; i < a->n_joints; i++) {
        const mdc_proto_rig_joint_t *x = &a->joints[i], *y = &b->joints[i];
        if (strcmp(x->name, y->name) || x->parent != y->parent || x->order != y->order ||
            memcmp(x->offset, y->offset, sizeof x->offset))
            return 0;
    }
    if (a->has_pose &&
        (memcmp(a->pose_rot, b->pose_rot, sizeof(float) * 4 * (size_t) a->n_joints) ||
         memcmp(a->pose_root, b->pose_root, sizeof a->pose_root)))
        return 0;
    return 1;
}

/* 1 when s is a usable rig joint name: 1..63 printable ASCII, no space, quote, backslash or
 * brace (a BVH hierarchy must be able to carry it). */
int mdc__proto_valid_rig_name(const char *s) {
    size_t n = strlen(s);
    if (n < 1 || n > MDC_PROTO_RIG_NAME_MAX) return 0;
    for (size_t i = 0; i < n; i++) {
        unsigned char ch = (unsigned char) s[i];
        if (ch <= 32 || ch >= 127 || ch == '"' || ch == '\\' || ch == '{' || ch == '}') return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------ quaternion blocks */

/* Reads one frame of j quaternions (row, path already pushed) into out (j, 4), normalising
 * each. first: the row is frame 0 (the count it must have is the rig's, else frame 0's). */
static int read_quat_row(mdc__pctx_t *c, const cJSON *row, int j, int first, float *out) {
    if (!cJSON_IsArray(row))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                         "expected an array of quaternions [w, x, y, z], got %s", mdc__jtype(row));
    int m = mdc__count(row);
    if (m != j)
        return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected %d quaternions (%s), got %d", j,
                         first ? "one per rig joint" : "as frame 0, one per rig joint", m);
    int k = 0;
    for (const cJSON *q = row->child; q; q = q->next, k++) {
        size_t o2 = mdc__push_idx(c, k);
        if (!cJSON_IsArray(q))
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a quaternion [w, x, y, z], got %s",
                             mdc__jtype(q));
        if (mdc__count(q) != 4)
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                             "expected a quaternion of 4 numbers [w, x, y, z], got %d",
                             mdc__count(q));
        double v[4], nn = 0;
        int e = 0;
        for (const cJSON *x = q->child; x; x = x->next, e++) {
            size_t o3 = mdc__push_idx(c, e);
            int rc = mdc__num(c, x, &v[e]);
            if (rc < 0) return rc;
            mdc__pop(c, o3);
            nn += v[e] * v[e];
        }
        nn = sqrt(nn);
        if (!(fabs(nn - 1.0) <= MDC_PROTO_RIG_QUAT_TOL))
            return mdc__fail(c, MDC_PROTO_ERANGE, "quaternion norm %.6g is not 1 (tolerance %g)",
                             nn, MDC_PROTO_RIG_QUAT_TOL);
        for (e = 0; e < 4; e++) out[4 * k + e] = (float) (v[e] / nn);
        mdc__pop(c, o2);
    }
    return 0;
}

/* n frames of j quaternions from arr (counted) into out (n, j, 4). */
static int read_quats(mdc__pctx_t *c, const cJSON *arr, int n, int j, float *out) {
    int i = 0;
    for (const cJSON *row = arr->child; row && i < n; row = row->next, i++) {
        size_t o1 = mdc__push_idx(c, i);
        int rc = read_quat_row(c, row, j, i == 0, out + (size_t) i * (size_t) j * 4);
        if (rc < 0) return rc;
        mdc__pop(c, o1);
    }
    return 0;
}

/* ------------------------------------------------------------------ rotation clips */

int mdc__parse_rot_clip(mdc__pctx_t *c, const cJSON *it, mdc_proto_clip_t *clip) {
    static const char *const fields[] = {"rotations", "root", "rate", "first", "count"};
    if (mdc__field(it, "frames") || mdc__field(it, "units")) {
        size_t old = mdc__push_key(c, mdc__field(it, "frames") ? "frames" : "units");
        int rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                           mdc__field(it, "frames")
                               ? "a clip has \"frames\" (positions) or \"rotations\", not both"
                               : "\"units\" belongs to position clips; rotation clips are in "
                                 "the rig's units");
        mdc__pop(c, old);
        return rc;
    }
    int rc = mdc__check_fields(c, it, fields, NELEM(fields));
    if (rc < 0) return rc;
    double rate = 0;
    if (mdc__field(it, "rate") &&
        (rc = mdc__get_num(c, it, "rate", 1, c->lim->min_rate, c->lim->max_rate, 0, &rate)) < 0)
        return rc;
    const cJSON *ro = mdc__field(it, "rotations");
    size_t old = mdc__push_key(c, "rotations");
    int n = 0, j = 0;
    if (!cJSON_IsArray(ro))
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of frames, got %s",
                       mdc__jtype(ro));
    else if ((n = mdc__count(ro)) == 0)
        rc = mdc__fail(c, MDC_PROTO_ERANGE, "no frames: a clip needs at least 1 frame");
    else if (n > c->lim->max_frames)
        rc = mdc__fail(c, MDC_PROTO_ETOO_LARGE, "%d frames, more than the limit of %d", n,
                       c->lim->max_frames);
    else if (!cJSON_IsArray(ro->child))
        rc = 0; /* read_quats names the type */
    else if ((j = mdc__count(ro->child)) == 0) {
        size_t o2 = mdc__push_idx(c, 0);
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "no quaternions: one per rig joint is needed");
        mdc__pop(c, o2);
    } else if (j > MDC_PROTO_RIG_MAX_JOINTS) {
        size_t o2 = mdc__push_idx(c, 0);
        rc = mdc__fail(c, MDC_PROTO_ETOO_LARGE,
                       "%d quaternions, more than the limit of %d rig "
                       "joints",
                       j, MDC_PROTO_RIG_MAX_JOINTS);
        mdc__pop(c, o2);
    }
    float *q = NULL, *root = NULL;
    if (rc == 0) {
        if (j == 0) j = 1; /* the first frame is not an array: read_quats reports it */
        q = malloc((size_t) n * (size_t) j * 4 * sizeof *q);
        root = malloc((size_t) n * 3 * sizeof *root);
        if (!q || !root)
            rc = mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory for %d frames", n);
        else
            rc = read_quats(c, ro, n, j, q);
    }
    mdc__pop(c, old);
    if (rc == 0) {
        const cJSON *rt = mdc__field(it, "root");
        old = mdc__push_key(c, "root");
        if (!rt)
            rc = mdc__fail(c, MDC_PROTO_EMISSING,
                           "required field is missing (one [x, y, z] per frame of rotations)");
        else if (!cJSON_IsArray(rt))
            rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of [x, y, z], got %s",
                           mdc__jtype(rt));
        else if (mdc__count(rt) != n)
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                           "%d entries, expected one per frame of rotations (%d)", mdc__count(rt),
                           n);
        else
            rc = mdc__read_block(c, rt, n, 3, 0, 1.0, 1e9, root);
        mdc__pop(c, old);
    }
    if (rc == 0) {
        long long first = 0, count = 0;
        if ((rc = mdc__get_int(c, it, "first", 0, 0, n - 1, 0, &first)) == 0 &&
            (rc = mdc__get_int(c, it, "count", 0, 1, n - first, n - first, &count)) == 0) {
            clip->n_frames = n;
            clip->n_rig_joints = j;
            clip->rotations = q;
            clip->root = root;
            clip->rate = rate;
            clip->trim_first = (int) first;
            clip->trim_count = (int) count;
            return 0;
        }
    }
    free(q);
    free(root);
    return rc;
}

int mdc_proto_check_rig_clip(const mdc_proto_clip_t *clip, int n_joints, double scale,
                             const mdc_proto_limits_t *lim, const char *path, const char *id,
                             mdc_proto_err_t *err) {
    mdc_proto_limits_t dl;
    if (!lim) dl = mdc_proto_default_limits(), lim = &dl;
    mdc_proto_err_t scratch;
    if (!err) err = &scratch;
    if (clip->n_rig_joints != n_joints) {
        mdc_proto_err_set(err, MDC_PROTO_EBAD_FIELD, id,
                          "%s.rotations[0]: expected %d quaternions (the declared rig), got %d",
                          path, n_joints, clip->n_rig_joints);
        snprintf(err->path, sizeof err->path, "%s.rotations[0]", path);
        return MDC_PROTO_EBAD_FIELD;
    }
    for (int i = 0; i < clip->n_frames; i++)
        for (int k = 0; k < 3; k++) {
            double v = (double) clip->root[3 * i + k] * scale;
            if (!(fabs(v) <= lim->max_coord)) {
                mdc_proto_err_set(err, MDC_PROTO_ERANGE, id,
                                  "%s.root[%d][%d]: %.6g m after the rig's scale is out of range "
                                  "[-%g, %g]",
                                  path, i, k, v, lim->max_coord, lim->max_coord);
                snprintf(err->path, sizeof err->path, "%s.root[%d][%d]", path, i, k);
                return MDC_PROTO_ERANGE;
            }
        }
    return 0;
}

/* ------------------------------------------------------------------ the rig declaration */

static int parse_joint(mdc__pctx_t *c, const cJSON *it, int n, mdc_proto_rig_joint_t *j) {
    static const char *const fields[] = {"name", "parent", "offset", "order"};
    if (!cJSON_IsObject(it))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                         "expected an object {\"name\": ..., \"parent\": index, \"offset\": "
                         "[x, y, z]}, got %s",
                         mdc__jtype(it));
    int rc = mdc__check_fields(c, it, fields, NELEM(fields));
    if (rc < 0) return rc;
    const cJSON *nm = mdc__field(it, "name");
    size_t old = mdc__push_key(c, "name");
    if (!nm)
        rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    else if (!cJSON_IsString(nm) || !nm->valuestring)
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a string, got %s", mdc__jtype(nm));
    else if (!mdc__proto_valid_rig_name(nm->valuestring)) {
        char clip[48];
        mdc__proto_clip(clip, sizeof clip, nm->valuestring, strlen(nm->valuestring));
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                       "'%s' is not valid: expected 1 to 63 printable ASCII characters without "
                       "space, quote, backslash or brace",
                       clip);
    } else
        snprintf(j->name, sizeof j->name, "%s", nm->valuestring);
    mdc__pop(c, old);
    if (rc < 0) return rc;
    long long p;
    const cJSON *pv = mdc__field(it, "parent");
    if (pv && cJSON_IsNumber(pv) && isfinite(pv->valuedouble) &&
        pv->valuedouble == floor(pv->valuedouble) &&
        (pv->valuedouble < -1 || pv->valuedouble > n - 1)) {
        old = mdc__push_key(c, "parent");
        rc = mdc__fail(c, MDC_PROTO_EBAD_RIG,
                       "%.0f is not the index of another joint (0..%d, or -1 for the root)",
                       pv->valuedouble, n - 1);
        mdc__pop(c, old);
        return rc;
    }
    if ((rc = mdc__get_int(c, it, "parent", 1, -1, n - 1, 0, &p)) < 0) return rc;
    j->parent = (int) p;
    const cJSON *of = mdc__field(it, "offset");
    old = mdc__push_key(c, "offset");
    if (!of)
        rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    else if (!cJSON_IsArray(of))
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected [x, y, z], got %s", mdc__jtype(of));
    else if (mdc__count(of) != 3)
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected 3 numbers [x, y, z], got %d",
                       mdc__count(of));
    else {
        int k = 0;
        for (const cJSON *v = of->child; v && rc == 0; v = v->next, k++) {
            size_t o2 = mdc__push_idx(c, k);
            rc = mdc__num(c, v, &j->offset[k]);
            if (rc == 0 && !(fabs(j->offset[k]) <= 1e6))
                rc = mdc__fail(c, MDC_PROTO_ERANGE, "%.9g is out of range [-1e6, 1e6]",
                               j->offset[k]);
            mdc__pop(c, o2);
        }
    }
    mdc__pop(c, old);
    if (rc < 0) return rc;
    return mdc__get_enum(c, it, "order", mdc_proto_rig_orders, 6, MDC_PROTO_RIG_ORDER_ZXY,
                         &j->order);
}

/* The tree checks of a joint list (PROTOCOL.md "rig" errors), after every joint was read. */
static int check_tree(mdc__pctx_t *c, const mdc_proto_rig_t *r) {
    int n = r->n_joints, root = -1;
    size_t old = mdc__push_key(c, "joints");
    for (int i = 0; i < n; i++) {
        const mdc_proto_rig_joint_t *j = &r->joints[i];
        size_t o2 = mdc__push_idx(c, i);
        for (int k = 0; k < i; k++)
            if (strcmp(r->joints[k].name, j->name) == 0) {
                mdc__push_key(c, "name");
                return mdc__fail(c, MDC_PROTO_EBAD_RIG,
                                 "'%s' is also the name of joint %d; joint names must be unique",
                                 j->name, k);
            }
        if (j->parent == i) {
            mdc__push_key(c, "parent");
            return mdc__fail(c, MDC_PROTO_EBAD_RIG,
                             "%d is the joint itself; give the index of its parent (or -1 for "
                             "the root)",
                             i);
        }
        if (j->parent < 0) {
            if (root >= 0) {
                mdc__push_key(c, "parent");
                return mdc__fail(c, MDC_PROTO_EBAD_RIG,
                                 "-1 again (joint %d '%s' is the root); a rig has one root", root,
                                 r->joints[root].name);
            }
            root = i;
        }
        mdc__pop(c, o2);
    }
    /* Cycles: from every joint, n steps up must reach the root. */
    for (int i = 0; i < n; i++) {
        int k = i, steps = 0;
        while (k >= 0 && steps <= n) k = r->joints[k].parent, steps++;
        if (k < 0) continue;
        /* k is now inside the cycle: list it from its smallest index */
        int lo = k;
        for (int m = r->joints[k].parent; m != k; m = r->joints[m].parent) lo = m < lo ? m : lo;
        char list[160];
        size_t len = 0;
        int m = lo, cnt = 0;
        do {
            len += (size_t) snprintf(list + len, sizeof list - len, "%d -> ", m);
            m = r->joints[m].parent;
        } while (m != lo && ++cnt < 12 && len < sizeof list - 24);
        snprintf(list + len, sizeof list - len, m == lo ? "%d" : "...", lo);
        mdc__push_idx(c, lo);
        mdc__push_key(c, "parent");
        return mdc__fail(c, MDC_PROTO_EBAD_RIG,
                         "joints %s form a cycle; parents must form a tree with one root", list);
    }
    mdc__pop(c, old);
    if (root < 0) /* unreachable: no root means every walk ends in a cycle */
        return mdc__fail(c, MDC_PROTO_EBAD_RIG, "no joint has parent -1; a rig needs a root");
    return 0;
}

int mdc__parse_rig(mdc__pctx_t *c, const cJSON *obj, mdc_proto_rig_t *r) {
    static const char *const fields[] = {"type", "bvh", "joints", "root_joint", "units", "pose"};
    int rc = mdc__check_fields(c, obj, fields, NELEM(fields));
    if (rc < 0) return rc;
    const cJSON *bv = mdc__field(obj, "bvh"), *js = mdc__field(obj, "joints");
    if (!!bv == !!js)
        return mdc__fail(c, bv ? MDC_PROTO_EBAD_FIELD : MDC_PROTO_EMISSING,
                         bv ? "\"bvh\" and \"joints\" are both given; send one of them"
                            : "expected \"bvh\" (a BVH hierarchy as text) or \"joints\" (a "
                              "joint list)");
    r->units = -1;
    if (mdc__field(obj, "units") &&
        (rc = mdc__get_enum(c, obj, "units", unit_names, NELEM(unit_names), -1, &r->units)) < 0)
        return rc;
    const cJSON *rj = mdc__field(obj, "root_joint");
    if (rj) {
        size_t old = mdc__push_key(c, "root_joint");
        if (!cJSON_IsString(rj) || !rj->valuestring)
            rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a joint name, got %s", mdc__jtype(rj));
        else if (!mdc__proto_valid_rig_name(rj->valuestring)) {
            char clip[48];
            mdc__proto_clip(clip, sizeof clip, rj->valuestring, strlen(rj->valuestring));
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "'%s' is not a valid joint name", clip);
        } else
            snprintf(r->root_joint, sizeof r->root_joint, "%s", rj->valuestring);
        mdc__pop(c, old);
        if (rc < 0) return rc;
    }
    if (bv) {
        size_t old = mdc__push_key(c, "bvh");
        if (mdc__field(obj, "pose")) {
            mdc__pop(c, old);
            mdc__push_key(c, "pose");
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                             "\"pose\" belongs to the joints form; a BVH carries its pose as "
                             "its first MOTION frame");
        }
        if (!cJSON_IsString(bv) || !bv->valuestring)
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected BVH text, got %s", mdc__jtype(bv));
        const char *t = bv->valuestring;
        while (*t == ' ' || *t == '\t' || *t == '\r' || *t == '\n') t++;
        if (strncmp(t, "HIERARCHY", 9) != 0)
            return mdc__fail(c, MDC_PROTO_EBAD_RIG, "expected BVH text that starts with HIERARCHY");
        size_t n = strlen(bv->valuestring);
        r->bvh = malloc(n + 1);
        if (!r->bvh) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
        memcpy(r->bvh, bv->valuestring, n + 1);
        r->bvh_len = n;
        mdc__pop(c, old);
        return 0;
    }
    size_t old = mdc__push_key(c, "joints");
    int n = 0;
    if (!cJSON_IsArray(js))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of joints, got %s",
                         mdc__jtype(js));
    if ((n = mdc__count(js)) == 0)
        return mdc__fail(c, MDC_PROTO_EBAD_RIG, "no joints: a rig needs a root and its limbs");
    if (n > MDC_PROTO_RIG_MAX_JOINTS)
        return mdc__fail(c, MDC_PROTO_ETOO_LARGE, "%d joints, more than the limit of %d", n,
                         MDC_PROTO_RIG_MAX_JOINTS);
    r->joints = calloc((size_t) n, sizeof *r->joints);
    if (!r->joints) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    r->n_joints = n;
    int i = 0;
    for (const cJSON *it = js->child; it; it = it->next, i++) {
        size_t o2 = mdc__push_idx(c, i);
        if ((rc = parse_joint(c, it, n, &r->joints[i])) < 0) return rc;
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    if ((rc = check_tree(c, r)) < 0) return rc;
    if (r->root_joint[0]) {
        int found = 0;
        for (i = 0; i < n; i++) found |= strcmp(r->joints[i].name, r->root_joint) == 0;
        if (!found) {
            old = mdc__push_key(c, "root_joint");
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                             "no joint called '%s' (names are case-sensitive)", r->root_joint);
        }
    }
    const cJSON *po = mdc__field(obj, "pose");
    if (!po) return 0;
    old = mdc__push_key(c, "pose");
    static const char *const pf[] = {"rotations", "root"};
    if (!cJSON_IsObject(po))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                         "expected {\"rotations\": [[w, x, y, z] per joint], \"root\": [x, y, z]}, "
                         "got %s",
                         mdc__jtype(po));
    if ((rc = mdc__check_fields(c, po, pf, NELEM(pf))) < 0) return rc;
    const cJSON *pr = mdc__field(po, "rotations");
    size_t o2 = mdc__push_key(c, "rotations");
    if (!pr) return mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    if (!cJSON_IsArray(pr))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of quaternions, got %s",
                         mdc__jtype(pr));
    r->pose_rot = malloc(sizeof(float) * 4 * (size_t) n);
    if (!r->pose_rot) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    if ((rc = read_quat_row(c, pr, n, 1, r->pose_rot)) < 0) return rc;
    mdc__pop(c, o2);
    const cJSON *pt = mdc__field(po, "root");
    o2 = mdc__push_key(c, "root");
    if (!pt) return mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    if (!cJSON_IsArray(pt) || mdc__count(pt) != 3)
        return mdc__fail(c, cJSON_IsArray(pt) ? MDC_PROTO_EBAD_FIELD : MDC_PROTO_EBAD_TYPE,
                         "expected [x, y, z]");
    int k = 0;
    for (const cJSON *v = pt->child; v; v = v->next, k++) {
        double x;
        size_t o3 = mdc__push_idx(c, k);
        if ((rc = mdc__num(c, v, &x)) < 0) return rc;
        if (!(fabs(x) <= 1e9)) return mdc__fail(c, MDC_PROTO_ERANGE, "%.9g is out of range", x);
        r->pose_root[k] = (float) x;
        mdc__pop(c, o3);
    }
    mdc__pop(c, o2);
    r->has_pose = 1;
    mdc__pop(c, old);
    return 0;
}

/* ------------------------------------------------------------------ encoders */

static void w_q(mdc_proto_buf_t *b, const float *q, int n) {
    mdc__w_lit(b, "[");
    for (int i = 0; i < n; i++) {
        if (i) mdc__w_lit(b, ",");
        mdc__w_float(b, q[i]);
    }
    mdc__w_lit(b, "]");
}

static int finite_f(const float *v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

int mdc_proto_encode_rig_c(mdc_proto_buf_t *b, const mdc_proto_rig_t *r) {
    mdc_proto_buf_reset(b);
    if (!!r->bvh == !!(r->n_joints > 0) || r->n_joints < 0 ||
        r->n_joints > MDC_PROTO_RIG_MAX_JOINTS || (r->n_joints && !r->joints) || r->units < -1 ||
        r->units > 3 || (r->has_pose && (!r->pose_rot || r->bvh)) ||
        (r->root_joint[0] && !mdc__proto_valid_rig_name(r->root_joint)))
        return MDC_PROTO_ERANGE;
    for (int i = 0; i < r->n_joints; i++) {
        const mdc_proto_rig_joint_t *j = &r->joints[i];
        if (!mdc__proto_valid_rig_name(j->name) || j->order < 0 || j->order > 5)
            return MDC_PROTO_ERANGE;
        for (int k = 0; k < 3; k++)
            if (!isfinite(j->offset[k])) return MDC_PROTO_ENOT_FINITE;
    }
    if (r->has_pose &&
        (!finite_f(r->pose_rot, 4 * (size_t) r->n_joints) || !finite_f(r->pose_root, 3)))
        return MDC_PROTO_ENOT_FINITE;
    mdc__w_lit(b, "{\"type\":\"rig\"");
    if (r->bvh) {
        mdc__w_key(b, "bvh");
        mdc__w_str(b, r->bvh);
    } else {
        mdc__w_key(b, "joints");
        mdc__w_lit(b, "[");
        for (int i = 0; i < r->n_joints; i++) {
            const mdc_proto_rig_joint_t *j = &r->joints[i];
            mdc__w_lit(b, i ? ",{" : "{");
            mdc__w_key(b, "name");
            mdc__w_str(b, j->name);
            mdc__w_key(b, "parent");
            mdc__w_int(b, j->parent);
            mdc__w_key(b, "offset");
            mdc__w_lit(b, "[");
            for (int k = 0; k < 3; k++) {
                if (k) mdc__w_lit(b, ",");
                mdc__w_double(b, j->offset[k]);
            }
            mdc__w_lit(b, "]");
            if (j->order != MDC_PROTO_RIG_ORDER_ZXY) {
                mdc__w_key(b, "order");
                mdc__w_str(b, mdc_proto_rig_orders[j->order]);
            }
            mdc__w_lit(b, "}");
        }
        mdc__w_lit(b, "]");
    }
    if (r->root_joint[0]) {
        mdc__w_key(b, "root_joint");
        mdc__w_str(b, r->root_joint);
    }
    if (r->units >= 0) {
        mdc__w_key(b, "units");
        mdc__w_str(b, unit_names[r->units]);
    }
    if (r->has_pose) {
        mdc__w_key(b, "pose");
        mdc__w_lit(b, "{\"rotations\":[");
        for (int i = 0; i < r->n_joints; i++) {
            if (i) mdc__w_lit(b, ",");
            w_q(b, r->pose_rot + 4 * i, 4);
        }
        mdc__w_lit(b, "],\"root\":");
        w_q(b, r->pose_root, 3);
        mdc__w_lit(b, "}");
    }
    mdc__w_lit(b, "}");
    if (b->failed) {
        mdc_proto_buf_reset(b);
        return MDC_PROTO_EINTERNAL;
    }
    return 0;
}

static void w_text(mdc_proto_buf_t *b, const char *k, const char *v) {
    mdc__w_key(b, k);
    mdc__w_str(b, v);
}

int mdc_proto_encode_rig(mdc_proto_buf_t *b, const mdc_proto_rig_reply_t *m) {
    mdc_proto_buf_reset(b);
    if (m->n_joints < 1 || m->n_joints > MDC_PROTO_RIG_MAX_JOINTS || !m->names || !m->parents ||
        m->n_mapping < 0 || m->n_mapping > MDC_PROTO_JOINTS || m->n_unmapped < 0 ||
        m->n_unmapped > m->n_joints || (m->n_unmapped && !m->unmapped))
        return MDC_PROTO_ERANGE;
    if (!isfinite(m->scale)) return MDC_PROTO_ENOT_FINITE;
    for (int i = 0; i < m->n_joints; i++)
        if (m->parents[i] < -1 || m->parents[i] >= m->n_joints) return MDC_PROTO_ERANGE;
    for (int i = 0; i < m->n_unmapped; i++)
        if (m->unmapped[i] < 0 || m->unmapped[i] >= m->n_joints) return MDC_PROTO_ERANGE;
    for (int i = 0; i < m->n_mapping; i++)
        if (m->mapping[i].n_from < 0 || m->mapping[i].n_from > 8) return MDC_PROTO_ERANGE;
    mdc__w_lit(b, "{\"type\":\"rig\"");
    mdc__w_key(b, "joints");
    mdc__w_lit(b, "[");
    for (int i = 0; i < m->n_joints; i++) {
        if (i) mdc__w_lit(b, ",");
        mdc__w_str(b, m->names[i]);
    }
    mdc__w_lit(b, "]");
    mdc__w_key(b, "parents");
    mdc__w_lit(b, "[");
    for (int i = 0; i < m->n_joints; i++) {
        if (i) mdc__w_lit(b, ",");
        mdc__w_int(b, m->parents[i]);
    }
    mdc__w_lit(b, "]");
    w_text(b, "root_joint", m->root_joint);
    mdc__w_key(b, "scale");
    mdc__w_double(b, m->scale);
    w_text(b, "units", m->units);
    w_text(b, "up", m->up);
    w_text(b, "facing", m->facing);
    w_text(b, "family", m->family);
    mdc__w_key(b, "mapping");
    mdc__w_lit(b, "[");
    for (int i = 0; i < m->n_mapping; i++) {
        const mdc_proto_rig_rule_t *r = &m->mapping[i];
        mdc__w_lit(b, i ? ",{" : "{");
        w_text(b, "joint", mdc_proto_joint_names[i]);
        w_text(b, "rule", r->rule);
        mdc__w_key(b, "from");
        mdc__w_lit(b, "[");
        for (int k = 0; k < r->n_from; k++) {
            if (k) mdc__w_lit(b, ",");
            mdc__w_str(b, r->from[k]);
        }
        mdc__w_lit(b, "]");
        w_text(b, "why", r->why);
        mdc__w_lit(b, "}");
    }
    mdc__w_lit(b, "]");
    mdc__w_key(b, "unmapped");
    mdc__w_lit(b, "[");
    for (int i = 0; i < m->n_unmapped; i++) {
        if (i) mdc__w_lit(b, ",");
        mdc__w_str(b, m->names[m->unmapped[i]]);
    }
    mdc__w_lit(b, "]}");
    if (b->failed) {
        mdc_proto_buf_reset(b);
        return MDC_PROTO_EINTERNAL;
    }
    return 0;
}

/* ------------------------------------------------------------------ the rig reply (clients) */

static int get_text(mdc__pctx_t *c, const cJSON *o, const char *k, char *out, size_t cap) {
    const cJSON *it = mdc__field(o, k);
    if (!it) return 0;
    if (!cJSON_IsString(it) || !it->valuestring) {
        size_t old = mdc__push_key(c, k);
        int rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected a string, got %s", mdc__jtype(it));
        mdc__pop(c, old);
        return rc;
    }
    snprintf(out, cap, "%s", it->valuestring);
    return 0;
}

/* Index of name in names[0..n), or -1. */
static int find_name(const char (*names)[MDC_PROTO_RIG_NAME_MAX + 1], int n, const char *s) {
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], s) == 0) return i;
    return -1;
}

int mdc__parse_rig_reply(mdc__pctx_t *c, const cJSON *o, mdc_proto_smsg_t *out) {
    mdc_proto_rig_reply_t *r = &out->rig;
    const cJSON *js = mdc__field(o, "joints"), *ps = mdc__field(o, "parents");
    size_t old = mdc__push_key(c, "joints");
    int n = js && cJSON_IsArray(js) ? mdc__count(js) : -1;
    if (n < 1 || n > MDC_PROTO_RIG_MAX_JOINTS)
        return mdc__fail(c, js ? MDC_PROTO_EBAD_FIELD : MDC_PROTO_EMISSING,
                         "expected an array of 1..%d joint names", MDC_PROTO_RIG_MAX_JOINTS);
    char(*names)[MDC_PROTO_RIG_NAME_MAX + 1] = calloc((size_t) n, sizeof *names);
    int *parents = calloc((size_t) n, sizeof *parents);
    int *unm = calloc((size_t) n, sizeof *unm);
    out->own_[0] = names, out->own_[1] = parents, out->own_[2] = unm;
    if (!names || !parents || !unm) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    int i = 0;
    for (const cJSON *it = js->child; it; it = it->next, i++) {
        if (!cJSON_IsString(it) || !mdc__proto_valid_rig_name(it->valuestring)) {
            mdc__push_idx(c, i);
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected a joint name");
        }
        snprintf(names[i], sizeof names[i], "%s", it->valuestring);
    }
    mdc__pop(c, old);
    old = mdc__push_key(c, "parents");
    if (!ps || !cJSON_IsArray(ps) || mdc__count(ps) != n)
        return mdc__fail(c, ps ? MDC_PROTO_EBAD_FIELD : MDC_PROTO_EMISSING,
                         "expected %d parent indices", n);
    i = 0;
    for (const cJSON *it = ps->child; it; it = it->next, i++) {
        long long v;
        size_t o2 = mdc__push_idx(c, i);
        int rc = mdc__int(c, it, -1, n - 1, &v);
        if (rc < 0) return rc;
        parents[i] = (int) v;
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    r->names = (const char(*)[MDC_PROTO_RIG_NAME_MAX + 1]) names;
    r->parents = parents;
    r->n_joints = n;
    int rc;
    if ((rc = get_text(c, o, "root_joint", r->root_joint, sizeof r->root_joint)) < 0 ||
        (rc = mdc__get_num(c, o, "scale", 0, 0, 1e9, 0, &r->scale)) < 0 ||
        (rc = get_text(c, o, "units", r->units, sizeof r->units)) < 0 ||
        (rc = get_text(c, o, "up", r->up, sizeof r->up)) < 0 ||
        (rc = get_text(c, o, "facing", r->facing, sizeof r->facing)) < 0 ||
        (rc = get_text(c, o, "family", r->family, sizeof r->family)) < 0)
        return rc;
    const cJSON *mp = mdc__field(o, "mapping");
    if (mp) {
        old = mdc__push_key(c, "mapping");
        if (!cJSON_IsArray(mp) || mdc__count(mp) > MDC_PROTO_JOINTS)
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected an array of at most 17 rules");
        i = 0;
        for (const cJSON *it = mp->child; it; it = it->next, i++) {
            size_t o2 = mdc__push_idx(c, i);
            mdc_proto_rig_rule_t *x = &r->mapping[i];
            if (!cJSON_IsObject(it))
                return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s",
                                 mdc__jtype(it));
            if ((rc = get_text(c, it, "rule", x->rule, sizeof x->rule)) < 0 ||
                (rc = get_text(c, it, "why", x->why, sizeof x->why)) < 0)
                return rc;
            const cJSON *fr = mdc__field(it, "from");
            if (fr) {
                if (!cJSON_IsArray(fr) || mdc__count(fr) > 8) {
                    mdc__push_key(c, "from");
                    return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected at most 8 joint names");
                }
                int k = 0;
                for (const cJSON *f = fr->child; f; f = f->next, k++) {
                    if (!cJSON_IsString(f) || !f->valuestring) {
                        mdc__push_key(c, "from");
                        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected joint names");
                    }
                    snprintf(x->from[k], sizeof x->from[k], "%s", f->valuestring);
                }
                x->n_from = k;
            }
            mdc__pop(c, o2);
        }
        r->n_mapping = i;
        mdc__pop(c, old);
    }
    const cJSON *um = mdc__field(o, "unmapped");
    if (um) {
        old = mdc__push_key(c, "unmapped");
        if (!cJSON_IsArray(um) || mdc__count(um) > n)
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected at most %d joint names", n);
        i = 0;
        for (const cJSON *it = um->child; it; it = it->next, i++) {
            int k =
                cJSON_IsString(it) && it->valuestring ? find_name(names, n, it->valuestring) : -1;
            if (k < 0) {
                mdc__push_idx(c, i);
                return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "not one of the rig's joints");
            }
            unm[i] = k;
        }
        r->n_unmapped = i;
        r->unmapped = unm;
        mdc__pop(c, old);
    }
    return 0;
}
