/*
 * bvh.h - BVH (Biovision Hierarchy) motion files: parser, forward kinematics, 17-joint writer.
 *
 * A BVH file is a joint tree (HIERARCHY: ROOT/JOINT/End Site blocks with OFFSET and CHANNELS)
 * followed by MOTION: a frame count, a frame time and one row of channel values per frame.
 * This module reads any such file (any tree, any channel order per joint, data spread over
 * any number of lines, CRLF), computes world positions and rotations of every joint, and
 * resamples at the channel level (translations Catmull-Rom, rotations quaternion slerp)
 * before forward kinematics so bone lengths stay exact. Mapping onto the 17-joint Human3.6M
 * layout is skelmap.h's job; mdc_bvh_to_motion() ties the two together.
 *
 *   mdc_error_t err = {0};
 *   mdc_bvh_t *bvh = NULL;
 *   if (mdc_bvh_load("walk.bvh", &bvh, &err) < 0) { puts(err.msg); ... }  // "bvh line 12: ..."
 *   const mdc_skelmap_t *map = NULL;
 *   mdc_skelmap_detect(bvh, &map, &err);                  // built-in table whose joints exist
 *   mdc_motion_t *m = NULL;
 *   mdc_bvh_to_motion(bvh, map, 50.0, &m, &err);          // 17 joints, metres, +Y up, 50 Hz
 *
 *   mdc_bvh_fk_params_t fp = mdc_bvh_fk_default_params();  // every joint, file units
 *   mdc_bvh_frames_t *fr = NULL;
 *   mdc_bvh_fk(bvh, &fp, &fr, &err);                      // fr->pos (F, J, 3), fr->rot (F, J, 9)
 *   mdc_bvh_frames_free(fr);
 *   mdc_bvh_free(bvh);
 *
 *   mdc_bvh_write_motion(m, "out.bvh", NULL, &err);       // 17-joint BVH whose rotations
 *                                                         // reproduce m's joint positions
 * Conventions (docs/MOTION.md has the long version):
 *   - Rotation channels are degrees and compose in the order listed, intrinsically: channels
 *     "Zrotation Xrotation Yrotation" give R_local = Rz(z) Rx(x) Ry(y). A joint's world
 *     rotation is R_parent_world R_local; its world position is
 *     p_parent + R_parent_world t, where t is its OFFSET, with any position channels taking
 *     the place of the OFFSET component on their axis (MDC_BVH_TRANSLATION_REPLACE, what
 *     MotionBuilder-style files with 6-channel joints mean; the Bandai set relies on it) or
 *     added to it (MDC_BVH_TRANSLATION_ADD). Both agree when offsets of moving joints are 0.
 *   - End Sites become joints with no channels, named "<parent>_end" (a second one of the same
 *     parent "<parent>_end2"), flagged is_end_site.
 *   - Joints are stored in file order (depth first), so a parent always precedes its children.
 *
 * Ownership: every *_t returned through an out-pointer is heap-allocated and owned by the
 * caller; the *_free functions accept NULL. Parsed objects are immutable afterwards and may be
 * shared by threads. Nothing here prints or exits; untrusted input gives MDC_EPARSE (or
 * MDC_ERANGE / MDC_ENUMERIC / MDC_ENOMEM) with a message naming the line.
 */
#ifndef MDC_BVH_H
#define MDC_BVH_H

#include <stddef.h>

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Limits that protect against hostile files (sizes are never trusted). */
#define MDC_BVH_MAX_JOINTS 2048       /* joints + End Sites */
#define MDC_BVH_MAX_DEPTH  256        /* nesting of { } */
#define MDC_BVH_MAX_FRAMES 10000000   /* Frames: */
#define MDC_BVH_MAX_VALUES 100000000  /* Frames x channels (800 MB of doubles) */
#define MDC_BVH_NAME_MAX   96         /* bytes of a joint name, including the NUL */
#define MDC_BVH_MAX_FILE   (1u << 30) /* mdc_bvh_load refuses files above 1 GiB */

/* Channel kinds, in the order the 6 names are usually written. */
enum mdc_bvh_channel {
    MDC_BVH_XPOS = 0,
    MDC_BVH_YPOS,
    MDC_BVH_ZPOS,
    MDC_BVH_XROT,
    MDC_BVH_YROT,
    MDC_BVH_ZROT,
};

enum mdc_bvh_translation {
    MDC_BVH_TRANSLATION_REPLACE = 0, /* position channels replace the OFFSET axis (default) */
    MDC_BVH_TRANSLATION_ADD = 1,     /* position channels are added to the OFFSET */
};

typedef struct mdc_bvh_joint {
    char name[MDC_BVH_NAME_MAX];
    int parent;               /* index of the parent joint, -1 for a ROOT */
    int is_end_site;          /* 1 for an End Site (no channels) */
    int line;                 /* line of its ROOT/JOINT/End keyword, for messages */
    double offset[3];         /* OFFSET, file units */
    int n_channels;           /* 0..6 */
    unsigned char channel[6]; /* enum mdc_bvh_channel, in file order */
    int first_channel;        /* column of channel[0] in a frame's row of values */
} mdc_bvh_joint_t;

typedef struct mdc_bvh {
    int n_joints;            /* joints + End Sites */
    mdc_bvh_joint_t *joints; /* (n_joints), file order: parents first */
    int n_channels;          /* values per frame */
    int n_frames;            /* >= 1 */
    double frame_time;       /* seconds, > 0 */
    double *values;          /* (n_frames, n_channels): file units and degrees */
} mdc_bvh_t;

/* ---- Parsing ------------------------------------------------------------------------------ */

/* Parses a BVH file held in memory (len bytes, need not be NUL-terminated). Every failure
 * names the line and what was expected ("bvh line 12: expected '{' after JOINT name, got
 * 'OFFSET'", "bvh line 240: frame 3 has 171 values, expected 174"). NaN/inf are refused. */
int mdc_bvh_parse(const char *text, size_t len, mdc_bvh_t **out, mdc_error_t *err);
/* Reads and parses a file; the message is prefixed with the path. */
int mdc_bvh_load(const char *path, mdc_bvh_t **out, mdc_error_t *err);
void mdc_bvh_free(mdc_bvh_t *bvh);

/* Index of the joint called name (exact, case-sensitive), or -1. */
int mdc_bvh_find(const mdc_bvh_t *bvh, const char *name);
/* Frames per second: 1 / frame_time, snapped to the nearest common rate (24, 25, 30, 50, 60,
 * 100, 120, 240, ...) when within 0.05% (Frame Time 0.0333330 -> 30), else to the whole
 * number it stands for when within 2e-6 relative (0.00833333 -> 120), so resampling grids
 * line up exactly. */
double mdc_bvh_rate(const mdc_bvh_t *bvh);
/* Number of joints that are not End Sites. */
int mdc_bvh_count_joints(const mdc_bvh_t *bvh);

/* ---- Forward kinematics ------------------------------------------------------------------- */

typedef struct mdc_bvh_fk_params {
    double rate_out; /* output rate in Hz; 0 = the file's rate (no resampling) */
    double scale;    /* multiplies positions (file units -> output units); default 1 */
    int translation; /* enum mdc_bvh_translation; default REPLACE */
    int drop_frames; /* frames skipped at the start before anything else; default 0 */
    int want_rot;    /* also fill frames->rot; default 1 */
} mdc_bvh_fk_params_t;

mdc_bvh_fk_params_t mdc_bvh_fk_default_params(void);

/* World pose of every joint (End Sites included) per output frame. */
typedef struct mdc_bvh_frames {
    int n_frames;
    int n_joints;
    double rate; /* Hz */
    double *pos; /* (n_frames, n_joints, 3), file units x scale */
    double *rot; /* (n_frames, n_joints, 9) row-major world rotation matrices, or NULL */
} mdc_bvh_frames_t;

/* Forward kinematics of every frame, after dropping p->drop_frames and resampling to
 * p->rate_out (n_out = floor((n - 1) rate_out / rate) + 1; rotations slerped, translations
 * Catmull-Rom). MDC_EINVAL on bad parameters or when no frame is left. */
int mdc_bvh_fk(const mdc_bvh_t *bvh, const mdc_bvh_fk_params_t *p, mdc_bvh_frames_t **out,
               mdc_error_t *err);
void mdc_bvh_frames_free(mdc_bvh_frames_t *fr);

/* The same, as a float motion holding ALL joints (End Sites included, in file order). */
int mdc_bvh_world(const mdc_bvh_t *bvh, const mdc_bvh_fk_params_t *p, mdc_motion_t **out,
                  mdc_error_t *err);

/* Forward kinematics of one row of channel values (n_channels doubles, e.g. bvh->values +
 * f * n_channels): pos (n_joints, 3) in file units, rot (n_joints, 9) or NULL. Allocates a
 * small scratch per call; for whole clips use mdc_bvh_fk. */
void mdc_bvh_fk_frame(const mdc_bvh_t *bvh, const double *values, int translation, double *pos,
                      double *rot);

/* ---- Mapping to the 17-joint layout (the table is skelmap.h's) ---------------------------- */

struct mdc_skelmap;
/* Drops the table's leading frames, resamples (rate_out 0 = native), runs FK, applies the
 * table's joint rules, scale and axes: 17 joints, metres, +Y up. */
int mdc_bvh_to_motion(const mdc_bvh_t *bvh, const struct mdc_skelmap *map, double rate_out,
                      mdc_motion_t **out, mdc_error_t *err);

/* ---- Writer: the 17-joint skeleton -------------------------------------------------------- */

typedef struct mdc_bvh_write_params {
    double scale;  /* metres -> file units; default 100 (centimetres) */
    int precision; /* significant digits of values; default 9 */
    int links;     /* 1 (default): each child of pelvis and thorax hangs from a zero-length
                    * link joint ("pelvis_r_hip", "thorax_neck", ...) so all 17 positions
                    * are reproduced exactly; 0: exactly 17 joints, and the non-rigid part
                    * of those children's placement becomes position error */
} mdc_bvh_write_params_t;

mdc_bvh_write_params_t mdc_bvh_write_default_params(void);

/* Builds a BVH of the 17-joint skeleton whose rotations reproduce m's joint positions: rest
 * offsets from the clip's median bone lengths along T-pose directions (Y up, facing +Z, +X
 * left), root with 6 channels, the other joints 3 rotation channels, "Zrotation Xrotation
 * Yrotation" unless that order would pass near gimbal lock for the joint in this clip
 * (bvh_write.c explains the solve). m must have MDC_H36M_JOINTS joints. Read it
 * back with the built-in "mdc17" table (auto-detected; assumes the default scale). Segment
 * orientations of a position-only clip (for virtual sensors): mdc_bvh_fk on the result gives
 * every joint's world rotation, continuous over time. */
int mdc_bvh_from_motion(const mdc_motion_t *m, const mdc_bvh_write_params_t *p, mdc_bvh_t **out,
                        mdc_error_t *err);
/* Serialises any mdc_bvh_t as BVH text into a malloc'ed NUL-terminated buffer. */
int mdc_bvh_format(const mdc_bvh_t *bvh, int precision, char **text, size_t *len, mdc_error_t *err);
/* Writes bvh to path atomically (temp file, fsync, rename). */
int mdc_bvh_save(const mdc_bvh_t *bvh, const char *path, int precision, mdc_error_t *err);
/* mdc_bvh_from_motion + mdc_bvh_save (p may be NULL for the defaults). */
int mdc_bvh_write_motion(const mdc_motion_t *m, const char *path, const mdc_bvh_write_params_t *p,
                         mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
