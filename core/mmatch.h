/*
 * mmatch.h - a motion-matching baseline for transitions: the database segment whose two ends
 * best match the frames around a gap, placed and blended in.
 *
 * What a game team would use instead of a generative model. For a gap of G frames between
 * the last frame a of context A and the first frame b = a + G + 1 of context B, every
 * candidate segment of the database (frames s-1 .. s+G+2 of a clip, s on a coarse stride) is
 * described in the canonical frame of its own start s (core/dataset.h: origin on the ground
 * under the pelvis, the hips' left vector on +X) by a feature vector: the root-relative pose
 * and joint velocities at s, the same at its end e = s + G + 1, the pelvis's position at e
 * and its velocity at both ends. The query is the same vector built from a and b in the
 * canonical frame of a. The best candidate minimises the squared feature distance, found for
 * a batch of queries with one sgemm per block of candidates (|q|^2 - 2 q.f + |f|^2).
 *
 * The chosen segment is rotated about the vertical and moved on the ground so that its start
 * frame coincides with a, and written over the gap frames; what still differs is blended
 * away: the pose difference at a and at b (each joint relative to the pelvis) fades out over
 * `blend` frames from each seam (smoothstep), the pelvis difference at b is spread linearly
 * over the whole gap (a trajectory warp: a few centimetres over the gap, never a slide at the
 * seam).
 *
 *   mdc_mmatch_params_t p = mdc_mmatch_default_params();
 *   mdc_mmatch_t *mm = NULL;
 *   mdc_mmatch_new(train_clips, n, gap, &p, &mm, &err);      // builds the feature matrix
 *   float *q = malloc(n_q * mdc_mmatch_dim() * sizeof *q);
 *   mdc_mmatch_query(mm, window, his - 1, q + i * dim);      // per query window
 *   mdc_mmatch_search(mm, q, n_q, exclude, best, cost, &err); // exclude: windows or NULL
 *   mdc_mmatch_apply(mm, best[i], window, his, gap);          // fills frames his .. his+gap-1
 *   mdc_mmatch_free(mm);
 *
 * Ownership: the index borrows the clips (they must outlive it) and owns its feature matrix.
 * Search and apply only read it: any thread may call them concurrently on distinct outputs.
 */
#ifndef MDC_MMATCH_H
#define MDC_MMATCH_H

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_mmatch_params {
    int stride;         /* frames between candidate starts (2) */
    double vel_weight;  /* velocities (m/s) are scaled by this before the distance (0.1) */
    double traj_weight; /* the end pelvis position (m) by this (1.0) */
    int blend;          /* frames of the pose crossfade at each seam (10: 0.2 s at 50 Hz) */
} mdc_mmatch_params_t;

mdc_mmatch_params_t mdc_mmatch_default_params(void);

typedef struct mdc_mmatch mdc_mmatch_t;

/* Indexes every segment of G = gap frames (plus a frame before and two after) of n 17-joint
 * clips at the stride. MDC_EINVAL for a bad parameter, MDC_ENOTFOUND when no clip is long
 * enough (gap + 4 frames), MDC_ENOMEM. */
int mdc_mmatch_new(const mdc_motion_t *const *clips, int n, int gap, const mdc_mmatch_params_t *p,
                   mdc_mmatch_t **out, mdc_error_t *err);
void mdc_mmatch_free(mdc_mmatch_t *mm);
/* Floats per feature vector. */
int mdc_mmatch_dim(void);
/* Candidates indexed. */
long mdc_mmatch_n_candidates(const mdc_mmatch_t *mm);
/* The clip and start frame s of candidate c. */
const mdc_motion_t *mdc_mmatch_candidate(const mdc_mmatch_t *mm, long c, int *start);

/* q (dim) <- the query of the index's gap after frame a of m, with the index's weights, from
 * frames a - 1, a, b and b + 1 (b = a + gap + 1 < n_frames; a missing frame a - 1 or b + 1
 * counts as a zero velocity). */
void mdc_mmatch_query(const mdc_mmatch_t *mm, const mdc_motion_t *m, int a, float *q);
/* Frames of one clip a query must not be answered from: its own window, when the clip is in
 * the database (clip NULL: nothing excluded). */
typedef struct mdc_mmatch_exclude {
    const mdc_motion_t *clip;
    int from, to; /* frames [from, to) */
} mdc_mmatch_exclude_t;

/* For n queries q (n, dim): best[i] <- the candidate of least cost, cost[i] (may be NULL)
 * <- its squared feature distance. exclude (may be NULL, else n entries): no candidate whose
 * frames s - 1 .. s + gap + 2 overlap exclude[i]'s range of its clip answers query i.
 * MDC_ENOTFOUND when every candidate is excluded, MDC_ENOMEM. */
int mdc_mmatch_search(const mdc_mmatch_t *mm, const float *q, int n,
                      const mdc_mmatch_exclude_t *exclude, long *best, double *cost,
                      mdc_error_t *err);
/* Writes candidate c into frames [first, first + gap) of m (17 joints), placed on frame
 * first - 1 and blended into frames first - 1 and first + gap as described above. Needs
 * first >= 1 and first + gap < n_frames. MDC_ENOMEM (m unchanged) or 0. */
int mdc_mmatch_apply(const mdc_mmatch_t *mm, long c, mdc_motion_t *m, int first, int gap);

#ifdef __cplusplus
}
#endif
#endif
