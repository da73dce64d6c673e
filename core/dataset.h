/*
 * dataset.h - training windows cut from motion clips: split, augmentation, features, DCT.
 *
 * A dataset holds whole clips (17 joints, metres, +Y up) resampled to the model's rate, each
 * assigned to the training or the validation split as a whole, so no window crosses the
 * split. It turns a window of W frames into what the trainer consumes: the DCT of the full
 * window (x0, K x F) and the DCT of the window padded from its known frames (the condition:
 * the first `his` frames and the last `fut` frames known, the gap filled by the pad
 * strategy of diffusion.h, BOTH_ENDS by default as MDC-Net's generate_pad).
 *
 *   mdc_dataset_params_t dp = mdc_dataset_default_params(&model_cfg);
 *   mdc_dataset_t *ds = NULL;
 *   mdc_dataset_new(&dp, &ds, &err);
 *   mdc_dataset_add_path(ds, "../shared/data/cmu", MDC_SPLIT_AUTO, &err);  // dirs recurse
 *   mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, B, &rng, x0, cond, &err);      // random, augmented
 *   mdc_dataset_window(ds, MDC_SPLIT_VAL, i, frames, &err);                 // i-th val window
 *   mdc_dataset_free(ds);
 *
 * Files: a directory is walked recursively in sorted order; it contributes its .bvh files
 * (any skeleton the mapping table of skelmap.h detects) and .csv motion files. JSON motion
 * files are read when named directly (the Bandai set keeps unrelated .json labels beside its
 * BVH files). A file that cannot be read is an error naming it; clips shorter than W frames
 * are kept out and counted.
 *
 * Split (MDC_SPLIT_AUTO): by clip key, so all clips of a key fall on one side. The key is the
 * subject for CMU-style names "SS_TT.bvh" ("cmu:SS": every trial of a subject together), for
 * a clip inside a folder named like a Human3.6M subject ("S9/...": "h36m:S9"), else the file
 * name without its extension (the Bandai sets have no actor ids: clip id). Two schemes
 * (mdc_dataset_params_t.scheme), both depending only on which keys are loaded, never on load
 * order:
 *   - MDC_SCHEME_STRATIFIED (the default): keys are grouped into strata and about
 *     val_fraction of each stratum goes to validation. The stratum of a Bandai key
 *     "dataset-N_<action>_<style>_<nnn>" is "bandaiN:<action>:<style>"; one with fewer than
 *     MDC_STRATUM_MIN keys falls back to "bandaiN:<action>", and that, when still too small,
 *     to "bandaiN". CMU keys (subjects) are the stratum "cmu", Human3.6M keys "h36m", any
 *     other key "other". Within a stratum the keys are ranked by mdc_dataset_key_rank (a
 *     mixed hash) and the first round(val_fraction * n) go to validation (at least one when the stratum has two keys
 *     or more, never all unless val_fraction is 1).
 *   - MDC_SCHEME_HASH (what the bundled model was trained on): the same ranking within each
 *     key family (cmu:, h36m:, plain) only, so the plain family (every Bandai clip) is one
 *     stratum and the choice ignores action and style.
 * Models record the scheme in their file (cmd_train.c: "train.split"); tools that evaluate a
 * model use the scheme it was trained with. A path added as MDC_SPLIT_TRAIN or MDC_SPLIT_VAL
 * forces its side.
 *
 * Features of a window (the layouts of transition.c, which the sampler uses at run time):
 * ROOTREL48: joints 1..16 minus the pelvis, world axes; TRAJ51: the same rotated into the
 * canonical frame of the last known frame of A (window frame his - 1: origin on the ground
 * under the pelvis, facing +Z, +X its left), then the pelvis in that frame (channels 48..50).
 *
 * Augmentation (training samples only, per sample): a rotation about +Y by U[0, 2pi) (it
 * changes ROOTREL48 windows; TRAJ51 windows are canonicalised, so it cancels there) and, with
 * probability 1/2, a mirror x -> -x with left/right joints swapped (mdc_h36m_mirror), which
 * keeps the skeleton's chirality (the authors' flip does not swap labels, reference §3).
 * `his`/`fut` may vary per sample in [his_min, his_max] x [fut_min, fut_max] so that a model
 * learns the wider contexts the transition planner gives short gaps.
 *
 * Sampling is uniform over all windows of the split (each start frame of each clip equally
 * likely). Validation windows are deterministic: starts 0, stride, 2 stride, ... per clip.
 * Ownership: a dataset owns its clips; sampling reads it only, so threads may sample
 * concurrently with their own generators and output buffers.
 */
#ifndef MDC_DATASET_H
#define MDC_DATASET_H

#include <stddef.h>

#include "model.h"
#include "motion.h"
#include "rng.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

enum mdc_split {
    MDC_SPLIT_TRAIN = 0,
    MDC_SPLIT_VAL = 1,
    MDC_SPLIT_AUTO = 2, /* only for adding: decide by clip key */
};

/* How MDC_SPLIT_AUTO clips are split (see above). */
typedef enum mdc_split_scheme {
    MDC_SCHEME_STRATIFIED = 0,
    MDC_SCHEME_HASH = 1,
} mdc_split_scheme_t;

/* Strata with fewer keys than this merge into their parent stratum. */
#define MDC_STRATUM_MIN 5

/* "stratified" / "hash"; NULL when out of range. */
const char *mdc_split_scheme_name(int scheme);
/* The scheme called name, or -1. */
int mdc_split_scheme_parse(const char *name);
/* The stratum of a clip key at a level: 0 the source ("bandai2", "cmu", "h36m", "other"),
 * 1 adds the action ("bandai2:walk"), 2 the style too ("bandai2:walk:normal"); keys without
 * an action or style give the coarser name. Writes at most n bytes (NUL included). */
void mdc_dataset_key_stratum(const char *key, int level, char *out, size_t n);
/* The order the stratified scheme ranks keys in within a stratum: a well-mixed 64-bit hash of
 * the key (FNV-1a, then the splitmix64 finaliser), so neighbouring take numbers spread out.
 * Also usable by tools that must pick clips in a fixed, unclustered order (mdc eval). */
uint64_t mdc_dataset_key_rank(const char *key);

typedef struct mdc_dataset_params {
    int window;          /* W frames (model window) */
    int n_coef;          /* K DCT coefficients */
    int layout;          /* mdc_layout_t: 48 or 51 features */
    double rate;         /* Hz clips are resampled to (model rate) */
    int his_min, his_max; /* known frames at the start of a window */
    int fut_min, fut_max; /* known frames at the end */
    int pad;             /* mdc_pad_t for the condition (BOTH_ENDS) */
    double val_fraction; /* share of clip keys in validation (0.1) */
    int rotate;          /* 1: random yaw per training sample */
    int mirror;          /* 1: mirror (with L/R swap) with p = 1/2 per training sample */
    int val_stride;      /* frames between validation window starts (his of the config) */
    int scheme;          /* mdc_split_scheme_t (STRATIFIED) */
} mdc_dataset_params_t;

/* From a model config: W, K, layout, rate; his = t_his, fut = t_fut, BOTH_ENDS, 10 %
 * validation, both augmentations on, validation stride t_his. */
mdc_dataset_params_t mdc_dataset_default_params(const mdc_model_config_t *cfg);

typedef struct mdc_dataset mdc_dataset_t;

int mdc_dataset_new(const mdc_dataset_params_t *p, mdc_dataset_t **out, mdc_error_t *err);
void mdc_dataset_free(mdc_dataset_t *ds);

/* Adds a file or a directory tree (see above); split is enum mdc_split. */
int mdc_dataset_add_path(mdc_dataset_t *ds, const char *path, int split, mdc_error_t *err);
/* Adds one clip (copied and resampled to the dataset rate; 17 joints). key names it. */
int mdc_dataset_add_motion(mdc_dataset_t *ds, const mdc_motion_t *m, const char *key,
                           int split, mdc_error_t *err);

/* Counts per split: clips, frames (at the dataset rate), windows; and clips skipped as
 * shorter than W (both splits together). */
int mdc_dataset_n_clips(const mdc_dataset_t *ds, int split);
long mdc_dataset_n_frames(const mdc_dataset_t *ds, int split);
long mdc_dataset_n_windows(const mdc_dataset_t *ds, int split);     /* all start frames */
long mdc_dataset_n_val_windows(const mdc_dataset_t *ds, int split); /* at val_stride */
int mdc_dataset_n_short(const mdc_dataset_t *ds);
/* Clip key and source of clip i of a split, for logs. */
const char *mdc_dataset_clip_key(const mdc_dataset_t *ds, int split, int i);
/* Clip i's name (its file name without the extension, or the key given to add_motion) and
 * the stratum the split placed it in ("" for a forced split or the hash scheme's families
 * as "cmu:", "h36m:", "plain"). NULL when out of range. */
const char *mdc_dataset_clip_name(const mdc_dataset_t *ds, int split, int i);
const char *mdc_dataset_clip_stratum(const mdc_dataset_t *ds, int split, int i);
/* The i-th clip left out as shorter than W (0 <= i < n_short): its name, and its length in
 * frames at the dataset rate (frames may be NULL). NULL when out of range. */
const char *mdc_dataset_short_name(const mdc_dataset_t *ds, int i, int *frames);
/* Clip i of a split at the dataset rate, owned by the dataset (NULL when out of range); for
 * tools that cut their own windows (mdc eval: longer or shorter than W, any stride). */
const mdc_motion_t *mdc_dataset_clip(const mdc_dataset_t *ds, int split, int i);
/* Features per frame (48 or 51). */
int mdc_dataset_n_feat(const mdc_dataset_t *ds);

/* B random windows of a split with augmentation (TRAIN) or without (VAL):
 * x0 (B, K, F) DCT of each window, cond (B, K, F) DCT of its padded known frames (may be
 * NULL). Draws from rng only. MDC_ENOTFOUND when the split has no window. */
int mdc_dataset_sample(const mdc_dataset_t *ds, int split, int B, mdc_rng_t *rng, float *x0,
                       float *cond, mdc_error_t *err);
/* The i-th deterministic window of a split (0 <= i < n_val_windows): features (W, F), no
 * augmentation, his = his_min; canonical frame at frame his - 1. Optional x0/cond as above
 * (NULL to skip). */
int mdc_dataset_window(const mdc_dataset_t *ds, int split, long i, float *frames, float *x0,
                       float *cond, mdc_error_t *err);

/* Features of W frames of a 17-joint pose sequence (W, 17, 3) starting at pose, with the
 * canonical frame at frame `anchor` (TRAJ51) -> out (W, F). The function the dataset uses;
 * exposed for tests and for tools that must agree with training. */
void mdc_dataset_features(const float *poses, int W, int layout, int anchor, float *out);

#ifdef __cplusplus
}
#endif
#endif
