/*
 * rig_wire.h - a rig declared by a client (a joint list or a BVH hierarchy), and the clips
 * and frames it sends and receives as local rotations: the core side of the protocol's
 * "rigs and rotations" (proto/PROTOCOL.md, minor 3). No protocol types here: the daemon
 * copies what the parser read into these plain structs.
 *
 *   mdc_rig_wire_t *w = NULL;
 *   mdc_rig_wire_from_bvh(text, len, "Hips", 0, &w, &err);     // or _from_joints
 *   // w->n_joints wire joints (End Sites left out), w->map maps them, w->ex says how
 *   mdc_bvh_t *clip = NULL;
 *   mdc_rig_wire_clip(w, quats, root, n, 30.0, &clip, &err);  // quaternions -> BVH rows
 *   mdc_bvh_to_motion(clip, w->map, 0, &pos17, &err);          // FK through the table
 *   mdc_rig_t *rig = NULL;
 *   mdc_rig_wire_rig(w, 50.0, &rig, &err);                     // output at 50 Hz
 *   ... mdc_rig_sequence(rig, parts{.bvh = clip, .map = w->map}, ...) -> seq ...
 *   mdc_rig_wire_frame(w, seq->bvh, f, q, root);               // BVH row -> quaternions
 *
 * Conventions (PROTOCOL.md): a quaternion is w, x, y, z, the joint's rotation relative to its
 * parent, composed as BVH channels compose (R_world = R_parent R_local, p = p_parent +
 * R_parent offset). The root translation is the local position of one joint (root_joint), in
 * the rig's units, replacing its offset; other position channels of a BVH hold their offset.
 *
 * The mapping: the first built-in table (skelmap.h) whose joints the hierarchy has, else
 * mdc_skelmap_auto (not the interned cache: a daemon sees unboundedly many rigs). Clips sent
 * over the wire have no synthetic first frame, so the table's drop is 0; declared units
 * replace the inferred scale.
 *
 * Ownership: everything returned is the caller's (the *_free functions; NULL is fine). A
 * mdc_rig_wire_t is immutable after construction and may be shared by threads. Nothing here
 * prints.
 */
#ifndef MDC_RIG_WIRE_H
#define MDC_RIG_WIRE_H

#include "bvh.h"
#include "motion.h"
#include "rig.h"
#include "skelmap.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_RIG_WIRE_MAX_JOINTS 256 /* wire joints (End Sites not counted) */

typedef struct mdc_rig_wire_joint {
    char name[MDC_BVH_NAME_MAX];
    int parent;       /* -1 for the root, else an index into the list (any order) */
    double offset[3]; /* rest offset from the parent, rig units */
    int order; /* Euler order of its BVH channels: 0 XYZ, 1 XZY, 2 YXZ, 3 YZX, 4 ZXY, 5 ZYX */
} mdc_rig_wire_joint_t;

typedef struct mdc_rig_wire {
    mdc_bvh_t *ref;            /* the hierarchy with one frame: the reference pose */
    mdc_skelmap_t *map;        /* its table (drop 0) */
    mdc_skelmap_explain_t *ex; /* units, up, facing, family, per-joint reasons */
    int n_joints;              /* wire joints */
    int *bvh_index;            /* (n_joints) wire joint -> joint of ref */
    int *parent;               /* (n_joints) wire parent, -1 for the root */
    int root_joint;            /* wire index of the joint whose position `root` gives */
    int *mapped;               /* (n_joints) 1 when a table rule uses the joint */
    mdc_rig_t *rig50;          /* the rig at 50 Hz (built to check it; mdc_rig_wire_rig) */
} mdc_rig_wire_t;

/* From a joint list (validated tree: one root, no cycle, unique names; the caller checks the
 * JSON shapes). root_joint NULL or "" = the root. scale > 0: rig units -> metres (declared
 * units), 0: inferred. pose_q (n, 4) and pose_root (3), or NULL: a standing frame to use as
 * the reference pose and to infer up and facing from (default: the rest pose). */
int mdc_rig_wire_from_joints(const mdc_rig_wire_joint_t *joints, int n, const char *root_joint,
                             double scale, const double *pose_q, const double *pose_root,
                             mdc_rig_wire_t **out, mdc_error_t *err);
/* From BVH text starting with HIERARCHY; MOTION may follow (its frames feed the inference and
 * the reference pose), else a rest frame is made. MDC_EPARSE for text that does not parse,
 * MDC_ERANGE for more than 256 joints, MDC_ENOTFOUND for a skeleton nothing maps or a
 * root_joint that is not there, MDC_EINVAL for a root_joint without position channels or a
 * joint with 1 or 2 rotation channels. */
int mdc_rig_wire_from_bvh(const char *text, size_t len, const char *root_joint, double scale,
                          mdc_rig_wire_t **out, mdc_error_t *err);
void mdc_rig_wire_free(mdc_rig_wire_t *w);

/* The rig (rig.h) writing frames at rate Hz; the caller's (mdc_rig_free). */
int mdc_rig_wire_rig(const mdc_rig_wire_t *w, double rate, mdc_rig_t **out, mdc_error_t *err);

/* n frames of quaternions q (n, n_joints, 4) and root translations (n, 3), at rate Hz, as a
 * BVH on the rig's hierarchy (Euler angles continuous from frame to frame). */
int mdc_rig_wire_clip(const mdc_rig_wire_t *w, const float *q, const float *root, int n,
                      double rate, mdc_bvh_t **out, mdc_error_t *err);
/* Frame f of a BVH on the rig's hierarchy as quaternions q (n_joints, 4) and root (3). */
void mdc_rig_wire_frame(const mdc_rig_wire_t *w, const mdc_bvh_t *b, int f, float *q, float *root);

/* Per-frame foot contacts of a 17-joint motion (metres, +Y up) whose frames [0, his) come
 * from one clip, [his, his + gap) are generated and the rest from the next clip: out[f] bit 0
 * the left foot, bit 1 the right. Thresholds are mdc_footfix_default_params()'s; the floor is
 * the lowest ankle of each clip's frames, interpolated across the gap. */
int mdc_rig_wire_contacts(const mdc_motion_t *m, int his, int gap, unsigned char *out,
                          mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
