/*
 * compose.h - one continuous performance from many clips: every junction generated.
 *
 * A composition takes n >= 2 clips (17-joint motions, any rate, optionally trimmed) and n - 1
 * gaps, places each clip after the previous one (see placement below), and builds one
 * transition (transition.h) per junction. All junctions are independent once the clips are
 * placed, so their sampler jobs run together, one batch per network call:
 *
 *   mdc_compose_clip_t clips[3] = {{walk, 0, 0}, {wave, 25, 100}, {bow, 0, 0}};
 *   int gaps[2] = {60, 90};
 *   mdc_compose_params_t p = mdc_compose_default_params();
 *   p.tp.sample.seed = 7;
 *   mdc_compose_t *c = NULL;
 *   mdc_compose_new(eng, clips, 3, gaps, &p, &c, &err);
 *   mdc_compose_run(eng, ctx, c, NULL, NULL, NULL, &err);   // or step the jobs yourself:
 *   //   do { n = mdc_compose_jobs(c, &jobs); ...step them... } while (mdc_compose_next(c) == 1)
 *   mdc_motion_t *out = NULL;
 *   mdc_compose_result(c, 0, &out, &err);      // clip 0, gap 0, clip 1, gap 1, clip 2
 *   mdc_compose_free(c);
 *
 * Output: at the model rate, parts in order clip 0, gap 0, clip 1, ..., clip n-1
 * (mdc_compose_layout gives their frame counts). A clip's part is the whole trimmed clip,
 * resampled to the model rate and placed; each gap part is the generated frames of its
 * junction. The clip frames in the output are the placed clip frames bit for bit; with
 * MDC_PLACE_NONE they are the resampled input frames bit for bit.
 *
 * Placement (clips come from different takes and stand anywhere in their own world):
 *   MDC_PLACE_NONE       clips stay where they are; the junction walks from A's end to B.
 *   MDC_PLACE_TRANSLATE  clip k+1 is moved on the ground plane (x, z) so that its first pelvis
 *                        is where the previous clip's motion would carry it over the gap.
 *   MDC_PLACE_ALIGN      (default) also turned about +Y so its first heading (the hips' facing
 *                        direction) equals the previous clip's last heading.
 * The carry distance is the mean of the previous clip's final and the next clip's initial
 * ground velocity (pelvis, over the last / first 0.2 s), times the gap duration capped at
 * MDC_COMPOSE_CARRY_S seconds, so a long gap after a walk does not push the next clip far
 * away. Heights are never changed (all clips share the floor). Each placement is a rigid
 * motion in the ground plane computed in double precision: distances between joints inside a
 * clip are kept to float rounding.
 *
 * Seeds: junction k uses sample seed mix(p.tp.sample.seed, k), so a composition is
 * reproducible and junctions do not share noise.
 *
 * Threads: a composition belongs to one thread at a time; the engine is shared.
 */
#ifndef MDC_COMPOSE_H
#define MDC_COMPOSE_H

#include "motion.h"
#include "status.h"
#include "transition.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Clips and junctions accepted (a bound on memory, not on the method). */
#define MDC_COMPOSE_MAX_CLIPS 1024
/* Longest stretch of the previous clip's velocity carried across a gap, seconds. */
#define MDC_COMPOSE_CARRY_S 2.0

typedef enum mdc_place {
    MDC_PLACE_NONE = 0,
    MDC_PLACE_TRANSLATE = 1,
    MDC_PLACE_ALIGN = 2,
} mdc_place_t;

/* "none", "translate", "align" -> mdc_place_t; < 0 when unknown. */
int mdc_place_parse(const char *name);
const char *mdc_place_name(int place);

/* The rigid ground-plane motion a placement applied: p' = R(yaw) p + (dx, 0, dz), with
 * x' = cos(yaw) x + sin(yaw) z, z' = -sin(yaw) x + cos(yaw) z (rig.h's convention); all 0
 * for MDC_PLACE_NONE. */
typedef struct mdc_placement {
    double yaw, dx, dz;
} mdc_placement_t;

/* Places next after prev across a gap of `gap` frames (both at the same rate) as
 * mdc_compose_new does, in place; how (may be NULL) gets the motion applied. For a caller
 * with one junction (`mdc complete`). */
int mdc_compose_place(const mdc_motion_t *prev, mdc_motion_t *next, int gap, int place,
                      mdc_placement_t *how, mdc_error_t *err);
/* How far apart two clips are at the junction: ground distance (m) from a's last pelvis to
 * b's first, and the turn (degrees, 0..180) between their headings. */
void mdc_compose_apart(const mdc_motion_t *a, const mdc_motion_t *b, double *dist,
                       double *turn_deg);

/* One input clip: frames [first, first + count) of m at m's own rate (count 0: to the end). */
typedef struct mdc_compose_clip {
    const mdc_motion_t *m;
    int first, count;
} mdc_compose_clip_t;

typedef struct mdc_compose_params {
    mdc_transition_params_t tp; /* samples, context, padding, sampler; tp.gap is ignored */
    int place;                  /* mdc_place_t (MDC_PLACE_ALIGN) */
} mdc_compose_params_t;

mdc_compose_params_t mdc_compose_default_params(void);

typedef struct mdc_compose mdc_compose_t;

/* Validates every clip (named by index in errors: "clip 3: ..."), trims, resamples, places
 * and builds every junction's first stage. gaps has n_clips - 1 entries. */
int mdc_compose_new(const mdc_engine_t *eng, const mdc_compose_clip_t *clips, int n_clips,
                    const int *gaps, const mdc_compose_params_t *p, mdc_compose_t **out,
                    mdc_error_t *err);
void mdc_compose_free(mdc_compose_t *c);

int mdc_compose_n_clips(const mdc_compose_t *c);
int mdc_compose_n_samples(const mdc_compose_t *c);
double mdc_compose_rate(const mdc_compose_t *c);
/* The placement clip k got (mdc_placement_t: p' = R(yaw) p + (dx, 0, dz) on its input's
 * coordinates; all 0 for clip 0 and with MDC_PLACE_NONE). MDC_EINVAL for a bad k. */
int mdc_compose_placement(const mdc_compose_t *c, int k, mdc_placement_t *out);
/* Clip k after trim, resampling and placement (owned by the composition). */
const mdc_motion_t *mdc_compose_clip(const mdc_compose_t *c, int k);
/* The transition of junction k (between clips k and k+1), owned by the composition. A caller
 * may drive junctions one by one (a server streaming them in order) instead of using
 * mdc_compose_jobs/next. */
mdc_transition_t *mdc_compose_junction(mdc_compose_t *c, int k);

/* Frame counts of the 2n - 1 parts (clip, gap, clip, ...) into parts; returns the total. */
int mdc_compose_layout(const mdc_compose_t *c, int *parts);

/* Jobs of every junction that is not finished, in junction order (array owned by the
 * composition, valid until the next call). Returns their count (0 when all are finished). */
int mdc_compose_jobs(mdc_compose_t *c, mdc_job_t ***jobs);
/* After every job returned by mdc_compose_jobs is done: advances each junction to its next
 * stage. 1 when some junction has another stage, 0 when all are finished, < 0 on error. */
int mdc_compose_next(mdc_compose_t *c, mdc_error_t *err);
/* Sampler steps for one sample of the whole composition, and done so far. */
int mdc_compose_steps_total(const mdc_compose_t *c);
int mdc_compose_steps_done(const mdc_compose_t *c);

/* The generated frames of junction k, sample s (gap frames only; caller frees). */
int mdc_compose_gap(const mdc_compose_t *c, int k, int sample, mdc_motion_t **out,
                    mdc_error_t *err);
/* The whole sequence of sample s (caller frees); every junction must be finished. */
int mdc_compose_result(const mdc_compose_t *c, int sample, mdc_motion_t **out, mdc_error_t *err);
/* Seam figures of every junction of a result (seams has n_clips - 1 entries). */
int mdc_compose_seams(const mdc_compose_t *c, const mdc_motion_t *result, mdc_seam_stats_t *seams,
                      mdc_error_t *err);

/* Offline: runs all junctions together on ctx, one batch per network call, stage by stage. */
int mdc_compose_run(const mdc_engine_t *eng, mdc_ctx_t *ctx, mdc_compose_t *c,
                    mdc_progress_fn progress, mdc_cancel_fn cancel, void *user_data,
                    mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
