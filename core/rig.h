/*
 * rig.h - output on a rig: a transition or composition written on a full BVH skeleton (the
 * clips' own, or any humanoid BVH) instead of mdcd's 17-joint one.
 *
 * The network speaks 17 joint positions; an avatar is driven by the local rotations of its own
 * skeleton (fingers, toes, extra spine links, twist about every bone). A rig is a BVH
 * hierarchy plus the skeleton table (skelmap.h) that maps it onto the 17 joints. A sequence is
 * a list of parts in time order, clip, gap, clip, ...: clip parts come from BVH files (their
 * own channel values) or from position-only files, gap parts are generated positions.
 *
 *   mdc_rig_t *rig = NULL;
 *   if (mdc_rig_new(bvh_a, map_a, "A.bvh", &rig, &err) < 0) puts(err.msg);  // names the joint
 *   mdc_rig_part_t parts[3] = {
 *       {.pos = a_tail, .bvh = bvh_a, .map = map_a, .t0 = 3.2},   // clip A's frames
 *       {.pos = gap},                                               // generated
 *       {.pos = b_head, .bvh = bvh_b, .map = map_b},               // clip B's frames
 *   };
 *   mdc_rig_params_t p = mdc_rig_default_params();
 *   mdc_rig_seq_t *seq = NULL;
 *   mdc_rig_sequence(rig, parts, 3, 50.0, &p, &seq, &err);
 *   mdc_bvh_save(seq->bvh, "T.bvh", 9, &err);                      // the rig's hierarchy
 *   mdc_rig_rot_stats_t rs;
 *   mdc_rig_seams(seq, &rs, NULL);                                 // rotation-space seams
 *   mdc_rig_seq_free(seq); mdc_rig_free(rig);
 *
 * Frames. The output runs at the rig's own frame rate. A clip part whose BVH has the rig's
 * hierarchy (names, parents, channels, offsets) and rate is written as that file's own rows,
 * value for value (only the root's channels change when the clip was placed, compose.h); at
 * another rate its rows are interpolated (slerp per joint). A clip on another skeleton, or a
 * position-only clip, is solved onto the rig like a generated frame and retargeted (below).
 * Generated frames are solved (rig.c explains how): the mapped joints follow the generated
 * positions (bone directions; limbs exactly), while every joint the network does not know and
 * the twist about every bone move smoothly from the previous clip's last pose to the next
 * clip's first (slerp, carrying each end's angular velocity for 0.1 s so the seams do not
 * kink).
 *
 * Retargeting. Each clip has a scale s = (rig leg length) / (clip leg length), hip to knee to
 * ankle through the tables (1 for a clip on the rig itself). Positions are scaled by s about
 * the ground point below the first pelvis of the sequence, so root height and stride follow
 * leg length and feet on the floor (y = 0) stay there; across a gap s moves smoothly from one
 * clip's to the next. The rig's bone lengths are its own; only directions come from the
 * motion, and the root height of a solved frame is corrected so the lower ankle is where the
 * scaled motion has it.
 *
 * Ownership: mdc_rig_new copies what it needs (bvh and map may be freed afterwards); a rig is
 * immutable and may be shared by threads; a sequence is the caller's (mdc_rig_seq_free).
 * Nothing here prints.
 */
#ifndef MDC_RIG_H
#define MDC_RIG_H

#include "bvh.h"
#include "motion.h"
#include "skelmap.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_rig mdc_rig_t;

/* A rig from a BVH's hierarchy (its frames give the reference pose of unmapped joints for
 * clips solved onto it: the first frame after the table's drop) and the table that maps it.
 * name is used in messages ("rig walk.bvh: ..."). MDC_ENOTFOUND names each mapped joint the
 * hierarchy lacks, or the chain (e.g. "r_hip -> r_knee") no joint of it can rotate. */
int mdc_rig_new(const mdc_bvh_t *bvh, const mdc_skelmap_t *map, const char *name, mdc_rig_t **out,
                mdc_error_t *err);
void mdc_rig_free(mdc_rig_t *rig);

/* Joints (End Sites included) of the rig and the frame rate it is written at (Hz). */
int mdc_rig_n_joints(const mdc_rig_t *rig);
double mdc_rig_rate(const mdc_rig_t *rig);
/* 1 when bvh has the rig's hierarchy: same names, parents, channels, translation rule and
 * offsets (to 1e-5 of the rig's summed offsets; End Sites and offset axes that position
 * channels replace are not compared, they carry no motion); its rows can then be copied. */
int mdc_rig_matches(const mdc_rig_t *rig, const mdc_bvh_t *bvh, const mdc_skelmap_t *map);
/* Leg length of the rig (metres: mean of both legs, hip-knee-ankle, reference pose). */
double mdc_rig_leg_length(const mdc_rig_t *rig);
/* The rig joint whose rotation aims the bone from the parent of 17-joint j to j, or -1. */
int mdc_rig_driver(const mdc_rig_t *rig, int j);
/* 1 when rig joint k is one the tables name (its position feeds a 17-joint point). */
int mdc_rig_is_mapped(const mdc_rig_t *rig, int k);

/* One part of a sequence (clip, gap, clip, ...). */
typedef struct mdc_rig_part {
    const mdc_motion_t *pos;  /* 17 joints at the model rate, output world (placed) */
    const mdc_bvh_t *bvh;     /* clip part: its BVH, or NULL (position-only clip, or a gap) */
    const mdc_skelmap_t *map; /* bvh's table */
    double t0;     /* clip part: seconds into bvh (after the table's drop) of pos's first frame */
    double yaw;    /* clip part: rotation about +Y (radians) that placed it, then ... */
    double dx, dz; /* ... this shift on the ground (metres); all 0 for an unplaced clip */
} mdc_rig_part_t;

typedef struct mdc_rig_params {
    int passes;     /* sweeps of the rotation solve over the rig per retargeted frame (default
                     * 2); a frame on the rig's own layout gets one, then the torso fit */
    double carry_s; /* how long each clip's end angular velocity carries into a gap (0.1 s) */
    /* Held prefix (default none): the sequence's first n_prefix rows are prefix's rows, value
     * for value, and only the frames after them are solved. prefix is a bvh on this rig's
     * hierarchy (same channels; e.g. the bvh of an earlier mdc_rig_sequence on the same rig),
     * with at least n_prefix frames. The held rows act as the clip before the rest of the gap
     * they end in: its remaining frames start from the last held pose and carry its angular
     * velocity (carry_s), as a gap does from a clip's end, while their position targets, the
     * retarget scale and the torso holds stay those of the whole gap, so the solve goes on
     * from the held frames without a seam. Used for early frames sent before the rest of the
     * gap was generated (docs/SERVER.md). n_prefix 0: nothing differs, bit for bit. */
    const mdc_bvh_t *prefix;
    int n_prefix;
} mdc_rig_params_t;

mdc_rig_params_t mdc_rig_default_params(void);

typedef struct mdc_rig_seq {
    mdc_bvh_t *bvh; /* the rig's hierarchy with the sequence's frames at the rig's rate */
    int n_parts;
    int *first;    /* (n_parts + 1): frame where each part starts; first[n_parts] = frames */
    int *copied;   /* (n_parts): 1 when a clip part's rows are its file's rows */
    int *row0;     /* (n_parts): the file row (0-based, dropped frames counted) a copied part
                    * starts at; -1 for other parts */
    double *scale; /* (n_parts): retarget scale of each clip part (gaps: 0) */
    float *target; /* (frames, 17, 3): the positions each solved frame was solved for
                    * (metres, +Y up, retargeted); copied frames: NaN */
} mdc_rig_seq_t;

/* Builds the sequence on the rig. parts alternate clip and gap, starting and ending with a
 * clip (n_parts odd, >= 1); model_rate is the rate of every part's pos. */
int mdc_rig_sequence(const mdc_rig_t *rig, const mdc_rig_part_t *parts, int n_parts,
                     double model_rate, const mdc_rig_params_t *p, mdc_rig_seq_t **out,
                     mdc_error_t *err);
void mdc_rig_seq_free(mdc_rig_seq_t *seq);

/* ---- Seams in rotation space -------------------------------------------------------------- */

/* Angular velocity (deg/s, |log(q_f^-1 q_f+1)| x rate) and acceleration (deg/s^2, the change
 * of that rotation vector x rate) of every joint's local rotation, the root's translation
 * left out. At each seam (a clip's last frame -> the gap's first, the gap's last -> the next
 * clip's first) the worst over joints of the figures whose stencil straddles it; the clip
 * parts' own 95th percentile over all joints and frames inside them; and the joint that was
 * worst relative to its own clip 95th percentile. */
typedef struct mdc_rig_seam {
    double vel, acc;    /* worst over joints at this seam */
    int worst_joint;    /* rig joint of the worst acc / own p95 ratio */
    double worst_ratio; /* that ratio */
} mdc_rig_seam_t;

typedef struct mdc_rig_rot_stats {
    int n_seams;                       /* 2 per gap */
    mdc_rig_seam_t *seam;              /* (n_seams), heap: free with mdc_rig_rot_stats_free */
    double clip_vel_p95, clip_acc_p95; /* inside the clip parts, all joints */
} mdc_rig_rot_stats_t;

int mdc_rig_seams(const mdc_rig_seq_t *seq, mdc_rig_rot_stats_t *out, mdc_error_t *err);
void mdc_rig_rot_stats_free(mdc_rig_rot_stats_t *rs);

/* The figures of one seam at frame f of seq (the frames f - 1 -> f, e.g. the end of a held
 * prefix): worst over joints of the angular velocity whose stencil straddles it and of the
 * accelerations that do, and the worst joint relative to its own 95th percentile inside the
 * clip parts (floored as mdc_rig_seams does). clip_vel_p95 and clip_acc_p95 (each may be
 * NULL) get the clip parts' p95 over all joints, the yardstick. 1 <= f <= frames - 1. */
int mdc_rig_seam_at(const mdc_rig_seq_t *seq, int f, mdc_rig_seam_t *out, double *clip_vel_p95,
                    double *clip_acc_p95, mdc_error_t *err);

/* Per-frame angular speed (deg/s) and acceleration (deg/s^2) of joint k of a BVH (its local
 * rotations): vel (n_frames - 1), acc (n_frames - 2). For tests and mdc eval. */
int mdc_rig_joint_rates(const mdc_bvh_t *bvh, int k, double *vel, double *acc);

/* 95th percentiles of angular speed (deg/s) and acceleration (deg/s^2) over every joint
 * with rotation channels and every frame from first on: a clip's own yardstick. */
int mdc_rig_clip_p95(const mdc_bvh_t *bvh, int first, double *vel95, double *acc95);

/* ---- Internals shared with bvh_write.c ---------------------------------------------------- */

/* Euler angles (degrees) of unit quaternion q in the axis order ax (0 X, 1 Y, 2 Z; R =
 * R_ax0 R_ax1 R_ax2), the solution nearest prev (NULL: none) unwrapped by 360 degrees. */
void mdc__euler_continuous(const double q[4], const int ax[3], const double *prev, double out[3]);

#ifdef __cplusplus
}
#endif
#endif
