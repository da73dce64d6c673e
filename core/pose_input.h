/*
 * pose_input.h - motions from any supported file, including the 17-joint position arrays of
 * video 3D pose estimators (VideoPose3D, MotionBERT), with their rate, units and axes.
 *
 * mdc_motion_read_opts() is the one reader the CLI commands use. By extension:
 *   .bvh   through the skeleton tables (motion.h / bvh.h), resampled at the channel level
 *   .json  the motion object of docs/MOTION.md {"rate", "joints", "frames"}; or a bare array
 *          [[[x,y,z] x 17] x N] / [[51 numbers] x N]; or an object holding such an array under
 *          "keypoints_3d" or "poses" (with an optional "rate" or "fps")
 *   .csv   the headered "frame,time,<joint>_x,..." format; or headerless rows of 51 numbers
 *   .npy   (frames, 17, 3) or (frames, 51), float32/float64 (a leading axis of 1 is dropped)
 *   .npz   a zip of .npy members (np.savez, np.savez_compressed); o->key picks the member,
 *          else the only one, else the first of positions_3d, pose, poses, keypoints, kpts,
 *          arr_0 present
 * Joints are in Human3.6M order (skeleton.h) -- the order both estimators output.
 *
 *   mdc_read_opts_t o = mdc_read_opts_default();
 *   o.rate = 30; o.axes = MDC_AXES_CAMERA; o.scale = 1; o.smooth = 6;
 *   mdc_motion_t *m = NULL;
 *   int rc = mdc_motion_read_opts("X3D.npy", &o, 50.0, &m, &err);   // at 50 Hz, our axes
 *
 * What is applied, in order: units (scale), axes (a proper rotation into ours: metres,
 * right-handed, +Y up, the character's left at +X), smoothing at the file's own rate, the
 * ground and centre shifts, then resampling to model_rate (> 0; 0 keeps the file's rate).
 * Files without a rate (npy, npz, bare JSON arrays, headerless CSV) take o->rate; with none
 * they are refused ("unknown rate"). Files with their own rate keep it (o->rate is ignored).
 * BVH files are converted by their skeleton table: units and axes are refused for them;
 * smoothing (after the channel-level resampling) and centring apply.
 *
 * Axis conventions (file (x, y, z) -> ours; each a rotation, determinant +1):
 *   MDC_AXES_YUP     ( x,  y,  z)  already ours
 *   MDC_AXES_ZUP     ( x,  z, -y)  world Z up (x right, y forward): 90 deg about X
 *   MDC_AXES_CAMERA  ( x, -y, -z)  camera x right, y down, z forward (VideoPose3D/MotionBERT
 *                                  camera space): 180 deg about X. A person facing the camera
 *                                  then faces +Z with their left at +X, our canonical frame.
 * Camera-frame clips have no floor and are often root-relative, so by default (ground = 0)
 * they are also shifted vertically to put the lowest ankle of the whole clip (the minimum over
 * frames of both ankle heights) at y = MDC_GROUND_ANKLE_M, the ankle joint's height above the
 * floor when a foot is flat in the mocap data (Bandai 0.116 m, CMU 0.081 m), so such clips
 * stand on the same floor as the training data and BVH clips they are composed with.
 * center = 1 moves the first frame's pelvis to x = z = 0 (any input).
 *
 * Errors name the file and what is wrong: "X.npy: has 25 joints per frame, expected 17
 * (Human3.6M layout)", "frame 12 joint 3 (r_ankle) y is NaN", "unknown rate: ... pass
 * --rate HZ". The reader allocates; the caller frees *out with mdc_motion_free. Reentrant.
 */
#ifndef MDC_POSE_INPUT_H
#define MDC_POSE_INPUT_H

#include <stddef.h>

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

enum mdc_axes {
    MDC_AXES_YUP = 0,    /* ours: +Y up */
    MDC_AXES_ZUP = 1,    /* world frame, +Z up */
    MDC_AXES_CAMERA = 2, /* x right, y down, z forward */
};

/* Ground shift (mdc_read_opts_t.ground). */
#define MDC_GROUND_AUTO 0  /* on for MDC_AXES_CAMERA, off otherwise */
#define MDC_GROUND_ON 1
#define MDC_GROUND_OFF -1

/* Height of the lowest ankle after the ground shift (metres). */
#define MDC_GROUND_ANKLE_M 0.10

typedef struct mdc_read_opts {
    double rate;     /* Hz of files that carry no rate; 0 = unknown (those files are refused) */
    double scale;    /* file units -> metres: m 1, cm 0.01, mm 0.001 */
    int axes;        /* enum mdc_axes */
    const char *key; /* .npz member (with or without ".npy"); NULL = automatic */
    double smooth;   /* 0 off, else the cut-off in Hz of the zero-phase low-pass (smooth.h);
                        lower is stronger: 6 for everyday motion, 4 harder, 8-10 for sport */
    int ground;      /* MDC_GROUND_AUTO / _ON / _OFF: lowest ankle of the clip to y = 0 */
    int center;      /* 1: first frame's pelvis to x = z = 0 */
} mdc_read_opts_t;

/* rate 0, scale 1, MDC_AXES_YUP, key NULL, smooth 0, ground auto, center 0. */
mdc_read_opts_t mdc_read_opts_default(void);

/* Reads any supported motion file (list above) and applies o (NULL = defaults); resamples to
 * model_rate when model_rate > 0. Statuses: MDC_EIO (cannot read), MDC_EFORMAT/EPARSE
 * (malformed), MDC_ESHAPE (wrong joint count or dimension), MDC_ENUMERIC (NaN/Inf),
 * MDC_EINVAL (unknown rate, bad option), MDC_EUNSUPPORTED (extension, dtype), MDC_ENOTFOUND
 * (no such .npz member). */
int mdc_motion_read_opts(const char *path, const mdc_read_opts_t *o, double model_rate,
                         mdc_motion_t **out, mdc_error_t *err);

/* The option steps of mdc_motion_read_opts on a motion already read (for callers that read
 * BVH themselves, e.g. with a chosen skeleton table): position_file = 1 applies units, axes,
 * smoothing, ground and centre; 0 (BVH) refuses units/axes/ground and applies smoothing and
 * centre. No resampling. */
int mdc_motion_apply_opts(mdc_motion_t *m, const mdc_read_opts_t *o, int position_file,
                          mdc_error_t *err);

/* Memory readers for the rate-less position formats (used by the file reader and tests).
 * `what` names the source in messages; rate <= 0 gives a motion with rate 0 that the caller
 * must set. Each returns a 17-joint motion, values exactly as stored (no units or axes). */
int mdc_pose_parse_npy(const void *buf, size_t len, const char *what, double rate,
                       mdc_motion_t **out, mdc_error_t *err);
int mdc_pose_parse_npz(const void *buf, size_t len, const char *what, const char *key,
                       double rate, mdc_motion_t **out, mdc_error_t *err);
/* JSON: bare array or {"keypoints_3d"|"poses": [...], "rate"|"fps": R}. *has_rate is set to
 * 1 when the object carried a rate (then (*out)->rate is it). */
int mdc_pose_parse_json(const char *text, size_t len, const char *what, double rate,
                        mdc_motion_t **out, int *has_rate, mdc_error_t *err);
/* Headerless CSV, 51 numbers per row. */
int mdc_pose_parse_csv(const char *text, size_t len, const char *what, double rate,
                       mdc_motion_t **out, mdc_error_t *err);

/* Rotates every position of m from `axes` into ours, in place (MDC_EINVAL on a bad enum). */
int mdc_pose_axes_to_ours(mdc_motion_t *m, int axes, mdc_error_t *err);
/* The 3x3 row-major matrix R of that conversion (p_ours = R p_file); NULL on a bad enum. */
const double *mdc_pose_axes_matrix(int axes);

#ifdef __cplusplus
}
#endif
#endif
