/*
 * skelmap.h - skeleton mapping tables: how the joints of a BVH skeleton become the 17-joint
 * Human3.6M layout (skeleton.h).
 *
 * A mapping is data, not code: a small text table (skeletons/<name>.map in the source tree, the
 * same text compiled in for the built-in skeletons) that says which BVH joints must exist, the
 * file's unit (scale to metres), how many leading frames to drop (CMU's synthetic T-pose),
 * how position channels combine with offsets, the axes (for Z-up files), and for each of the
 * 17 joints one rule:
 *
 *   name        cmu-daz                  # identifier, used by --skeleton
 *   describe    CMU mocap, cgspeed Daz-friendly BVH (120 fps, cm)
 *   scale       0.01                     # file units -> metres
 *   drop        1                        # frames dropped at the start
 *   translation replace                  # or add (see bvh.h)
 *   axes        X Y Z                    # output x y z from signed file axes; Z-up: X Z -Y
 *   require     hip chest                # extra names that must exist (detection)
 *   pelvis      joint hip                # that joint's world position
 *   spine       mean abdomen chest       # mean of 2..8 joints
 *   head        offset head 0 17 0       # point in head's local frame, file units
 *   r_hip       lerp rButtock rThigh 1   # a + t (b - a)
 *
 * docs/MOTION.md and skeletons/README.md give the full grammar. Every name a rule uses is
 * required too, so detection is "all referenced joints exist".
 *
 *   const mdc_skelmap_t *map = NULL;
 *   if (mdc_skelmap_detect(bvh, &map, &err) < 0) puts(err.msg);  // lists missing joints
 *   mdc_skelmap_t *mine = NULL;
 *   mdc_skelmap_open("my_rig.map", &mine, &err);    // a built-in name or a table file
 *   mdc_bvh_to_motion(bvh, mine, 50.0, &motion, &err);
 *   mdc_skelmap_free(mine);
 *
 * Ownership: built-in tables are static (never free them) and immutable, shared by all
 * threads; tables from _parse/_load/_open are the caller's (mdc_skelmap_free; NULL is fine).
 */
#ifndef MDC_SKELMAP_H
#define MDC_SKELMAP_H

#include <stddef.h>

#include "bvh.h"
#include "skeleton.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_SKELMAP_MAX_SRC     8  /* joints one rule may name */
#define MDC_SKELMAP_MAX_REQUIRE 64 /* names on require lines */
#define MDC_SKELMAP_MAX_TEXT    (1 << 20)

enum mdc_skelmap_rule_kind {
    MDC_SKELMAP_JOINT = 0, /* src[0]'s world position */
    MDC_SKELMAP_MEAN,      /* mean of src[0..n_src) */
    MDC_SKELMAP_OFFSET,    /* src[0] + R_src[0] vec (vec in file units, src[0]'s frame) */
    MDC_SKELMAP_LERP,      /* src[0] + vec[0] (src[1] - src[0]) */
};

typedef struct mdc_skelmap_rule {
    int kind;  /* enum mdc_skelmap_rule_kind */
    int n_src; /* 1..MDC_SKELMAP_MAX_SRC */
    char src[MDC_SKELMAP_MAX_SRC][MDC_BVH_NAME_MAX];
    double vec[3];
} mdc_skelmap_rule_t;

typedef struct mdc_skelmap {
    char name[64];
    char describe[256];
    double scale;    /* file units -> metres */
    int drop_frames; /* leading frames to drop */
    int translation; /* enum mdc_bvh_translation */
    int axes[3];     /* output axis k = sign(axes[k]) * file axis |axes[k]| - 1 */
    int n_require;
    char require[MDC_SKELMAP_MAX_REQUIRE][MDC_BVH_NAME_MAX];
    mdc_skelmap_rule_t rule[MDC_H36M_JOINTS]; /* indexed by enum mdc_h36m_joint */
} mdc_skelmap_t;

/* Parses a table; messages read "<source> line N: ...". */
int mdc_skelmap_parse(const char *text, size_t len, const char *source, mdc_skelmap_t **out,
                      mdc_error_t *err);
int mdc_skelmap_load(const char *path, mdc_skelmap_t **out, mdc_error_t *err);
/* A copy of the built-in table called spec, else the table file at path spec. */
int mdc_skelmap_open(const char *spec, mdc_skelmap_t **out, mdc_error_t *err);
void mdc_skelmap_free(mdc_skelmap_t *map);

/* Built-in tables ("cmu-daz", "bandai"): NULL for an unknown name. Static, do not free. */
const mdc_skelmap_t *mdc_skelmap_builtin(const char *name);
int mdc_skelmap_builtin_count(void);
const mdc_skelmap_t *mdc_skelmap_builtin_at(int i);
/* The table text a built-in was parsed from (identical to skeletons/<name>.map). */
const char *mdc_skelmap_builtin_text(const char *name);

/* MDC_OK when every joint map needs exists in bvh, else MDC_ENOTFOUND listing the missing. */
int mdc_skelmap_check(const mdc_skelmap_t *map, const mdc_bvh_t *bvh, mdc_error_t *err);
/* The preferred table when one is set (mdc_skelmap_set_preferred), else the first built-in
 * table that fits bvh, else the automatic mapping (mdc_skelmap_auto_interned); MDC_ENOTFOUND
 * says what no table and no automatic mapping could find. */
int mdc_skelmap_detect(const mdc_bvh_t *bvh, const mdc_skelmap_t **out, mdc_error_t *err);

/* The table as text in the grammar above (mdc_skelmap_parse reads it back to the same
 * table): a malloc'ed NUL-terminated string, the caller's. */
int mdc_skelmap_format(const mdc_skelmap_t *map, char **text, mdc_error_t *err);

/* ---- Automatic mapping (rigmap.c) --------------------------------------------------------- */

/* What mdc_skelmap_auto found, in words, for `mdc convert --explain` and error texts. */
typedef struct mdc_skelmap_explain {
    char family[96];  /* naming family recognised ("Mixamo", "Unreal mannequin", ...) or
                         "unknown naming (topology)" */
    char units[96];   /* "centimetres (legs 0.86 m, stature about 1.74 m)" */
    char up[96];      /* "+Y (head above feet in 100% of sampled frames)" */
    char facing[256]; /* "+Z at the first frame (toes)", and whether the file is mirrored */
    char frames[128]; /* frames dropped and why, translation mode */
    int mirrored;     /* 1: the names' left is the geometric right; axes are improper */
    double stature_m; /* estimated standing height, metres */
    char joint[MDC_H36M_JOINTS][512]; /* per joint: rule and why ("RightUpLeg: name says
                                         right thigh") */
} mdc_skelmap_explain_t;

/* Builds a table for any humanoid BVH skeleton: joints from their names (the families of
 * docs/RIGS.md), limbs the names do not give from topology (chains from the hips: two legs,
 * a spine to a three-way branch, two arms and a neck), units from the leg length, up axis
 * and facing from sampled frames, synthetic leading frames detected. ex may be NULL. The
 * table is the caller's (mdc_skelmap_free); its name is "auto". MDC_ENOTFOUND when the
 * skeleton is not humanoid, naming the joint or chain not found and what to pass instead. */
int mdc_skelmap_auto(const mdc_bvh_t *bvh, mdc_skelmap_t **out, mdc_skelmap_explain_t *ex,
                     mdc_error_t *err);

/* The table mdc_skelmap_detect uses when no built-in fits: built by mdc_skelmap_auto once
 * per distinct hierarchy and kept for the life of the process (at most 256 rigs; beyond,
 * MDC_ERANGE asks for --skeleton). Static, do not free. Thread-safe. */
int mdc_skelmap_auto_interned(const mdc_bvh_t *bvh, const mdc_skelmap_t **out, mdc_error_t *err);

/* Process-wide table that mdc_skelmap_detect returns for every BVH instead of detecting
 * (the CLI's --skeleton NAME|FILE; "auto" forces the automatic mapping, NULL clears). A
 * BVH that lacks one of its joints is then refused naming them. Call it before threads
 * read motion (it is not synchronised with detection). */
int mdc_skelmap_set_preferred(const char *spec, mdc_error_t *err);
/* The preferred table's name, or NULL when none is set. */
const char *mdc_skelmap_preferred_name(void);

/* Applies map to one frame of bvh's world poses (pos (J, 3) and rot (J, 9) in file units, as
 * mdc_bvh_fk or mdc_bvh_fk_frame give them; rot may be NULL when no rule is an offset):
 * out (17, 3) in metres, +Y up. For callers that run their own FK; mdc_bvh_to_motion does
 * this for every frame. */
int mdc_skelmap_apply(const mdc_skelmap_t *map, const mdc_bvh_t *bvh, const double *pos,
                      const double *rot, double *out, mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
