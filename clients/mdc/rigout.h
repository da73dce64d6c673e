/*
 * rigout.h - `--rig a|b|none|FILE.bvh` for the commands that write a transition (mdc complete,
 * mdc compose): the output BVH on a full rig (core/rig.h) and its rotation-space seam report.
 *
 *   mdc_cli_bvh_t clip[2] = {{0}};
 *   mdc_cli_bvh_open(path_a, &clip[0], &err);     // loads a .bvh and its table; else nothing
 *   mdc_cli_rig_t r;
 *   if (mdc_cli_rig_open("complete", spec, paths, clip, 2, &r) != 0) return 2;  // printed
 *   ...sample...
 *   mdc_cli_rig_write("complete", &r, parts, 3, 50.0, "T.bvh", clip, 2);  // prints the report
 *   mdc_cli_rig_close(&r); mdc_cli_bvh_close(&clip[0]); ...
 */
#ifndef MDC_CLI_RIGOUT_H
#define MDC_CLI_RIGOUT_H

#include "rig.h"

typedef struct mdc_cli_bvh {
    mdc_bvh_t *bvh;           /* NULL when the clip is not a .bvh file */
    const mdc_skelmap_t *map; /* its table (static, from mdc_skelmap_detect) */
} mdc_cli_bvh_t;

/* Loads path and detects its table when it ends in .bvh; leaves out zeroed otherwise. */
int mdc_cli_bvh_open(const char *path, mdc_cli_bvh_t *out, mdc_error_t *err);
void mdc_cli_bvh_close(mdc_cli_bvh_t *b);
/* 1 when path ends in .bvh (any case). */
int mdc_cli_is_bvh(const char *path);

typedef struct mdc_cli_rig {
    mdc_rig_t *rig;           /* NULL: --rig none (the 17-joint skeleton) */
    char label[64];           /* "clip A's skeleton (walk.bvh)", for the report */
    mdc_cli_bvh_t own;        /* a --rig FILE's BVH */
    const mdc_skelmap_t *map; /* the rig's table */
} mdc_cli_rig_t;

/* Resolves spec: "a" / "b" the first / second clip's BVH, "none", or a .bvh path. Prints
 * "mdc CMD: ..." with what to pass instead and returns 2 when it cannot be used; 0 on
 * success (r->rig NULL for none). */
int mdc_cli_rig_open(const char *cmd, const char *spec, const char *const *paths,
                     const mdc_cli_bvh_t *clips, int n_clips, mdc_cli_rig_t *r);
void mdc_cli_rig_close(mdc_cli_rig_t *r);

/* Builds the sequence on the rig, writes it to path and prints "wrote PATH on the rig ..."
 * with the rotation seams of every junction against the clips' own 95th percentile (of the
 * whole clip files when they are BVH). joints_path (or NULL): also a JSON of every rig
 * joint's world position per frame as mdc computes it (file units and axes), which joints
 * the table maps, which frames were generated, and per frame the 17 points of the output and
 * the 17 targets the solve aimed at (metres, +Y up; null for copied frames). Returns 0, or
 * 1 after printing the error. */
/* What mdc_cli_rig_write measured, for a command's JSON report. */
typedef struct mdc_cli_rig_report {
    int frames;          /* of the written file, at rate */
    double rate;         /* the rig's frame rate (Hz) */
    double vel, acc;     /* worst angular velocity (deg/s) and acceleration (deg/s^2) at a seam */
    double vel95, acc95; /* the clips' own 95th percentiles */
    char worst_joint[96];
    double worst_ratio; /* that joint's acceleration against its own p95 */
} mdc_cli_rig_report_t;

/* As above; the frame layout at the rig's rate also goes beside path (layout.h), and rep (or
 * NULL) gets the figures printed. */
int mdc_cli_rig_write(const char *cmd, const mdc_cli_rig_t *r, const mdc_rig_part_t *parts,
                      int n_parts, double model_rate, const char *path, const char *joints_path,
                      const mdc_cli_bvh_t *clips, int n_clips, int verbose,
                      mdc_cli_rig_report_t *rep);

/* mdc compose: sample s of a finished composition on the rig. clips are the inputs given to
 * mdc_compose_new (unplaced motions and trims at the model rate), bvhs their files. */
struct mdc_compose;
struct mdc_compose_clip;
int mdc_cli_rig_write_compose(const char *cmd, const mdc_cli_rig_t *r, const struct mdc_compose *c,
                              const struct mdc_compose_clip *clips, const mdc_cli_bvh_t *bvhs,
                              int n_clips, int sample, const char *path, const char *joints_path,
                              int verbose);

/* The help of --rig (label MDC_CLI_RIG_LABEL; a command adds its default as a line) and of
 * --rig-joints, as option-row help (clients/common/opts.h). */
#define MDC_CLI_RIG_LABEL "--rig a|b|none|FILE.bvh"
#define MDC_CLI_RIG_HELP                                                                           \
    "skeleton of a .bvh output: clip A's (a) or B's (b) own rig,\n"                                \
    "any humanoid BVH, or none (mdc's 17 joints at the model rate);\n"                             \
    "a rig output runs at the rig's frame rate (docs/RIGS.md)"
#define MDC_CLI_RIG_JOINTS_LABEL "--rig-joints F.json"
#define MDC_CLI_RIG_JOINTS_HELP                                                                    \
    "also every rig joint's position per frame, and the 17 points\n"                               \
    "against the solve's targets (for checks in other tools)"
#endif
