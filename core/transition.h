/*
 * transition.h - the engine and the transition task: "join clip A to clip B with N frames".
 *
 * An engine bundles what every request shares: the immutable model, its noise schedule and
 * its DCT matrices. A transition turns two motions (17-joint, any rate) into the model's
 * windows and sampler jobs, and the finished jobs back into a motion:
 *
 *   mdc_engine_t *eng = NULL;
 *   mdc_engine_load("models/default.safetensors", &eng, &err);
 *   mdc_transition_params_t p = mdc_transition_default_params();
 *   p.gap = 90; p.n_samples = 1; p.sample.seed = 7;
 *   mdc_transition_t *tr = NULL;
 *   mdc_transition_new(eng, clip_a, clip_b, &p, &tr, &err);
 *   do {
 *       mdc_job_t **jobs; int n = mdc_transition_jobs(tr, &jobs);
 *       ... step the n jobs to done, batched with other requests' jobs ...
 *   } while (mdc_transition_next(tr, &err) == 1);      // long gaps run in stages
 *   mdc_motion_t *out = NULL;
 *   mdc_transition_result(tr, 0, &out, &err);           // A tail + gap + B head
 *   mdc_transition_free(tr); mdc_engine_free(eng);
 *
 * mdc_transition_run() does the loop above on one context for offline use (`mdc complete`).
 *
 * Frames: inputs are resampled to the model rate on the way in. The output holds the last
 * `his` frames of A, the `gap` generated frames and the first `fut` frames of B, at the model
 * rate, in the world frame of A (the 51-feature models predict the pelvis trajectory in a
 * canonical frame at A's last frame: heading-aligned, on the ground; this module converts).
 * The known frames of A and B in the output are the input frames, bit for bit after
 * resampling; only the gap is generated.
 *
 * Seam blending. The network returns K DCT coefficients for the whole window, so its own
 * version of the known frames lacks their high frequencies, and pasting the real known frames
 * beside its generated ones leaves a small step at each seam (a few millimetres to
 * centimetres, which second differences turn into acceleration jumps). With seam_blend on,
 * the residual r = known - network at the three known frames next to a seam is continued into
 * the gap by the quintic that starts with the value, velocity and acceleration of the
 * quadratic through those three residuals and reaches zero, with zero velocity and
 * acceleration, 24 frames into the gap (or at the far seam of a shorter gap); it is added to
 * the generated frames. Position, velocity and acceleration then carry on across the seam,
 * and the middle of a long gap is the network's own. Every stage of a chained transition
 * blends into the frames before it, the last one also into B.
 *
 * Bone lengths. A generated frame is a set of joint positions, so the network's bones
 * stretch a little. With bone_fix on, each generated frame is walked from the pelvis outwards
 * and every joint is put on its bone's direction at the length interpolated between A's last
 * and B's first frame (the directions stay the network's). First, the pelvis point is put
 * where the clips have it relative to the hips: in a body the pelvis point and both hips are
 * one rigid bone, but the network places them freely, and mid-gap it drifts towards the
 * layout of another dataset's skeletons (on CMU clips, 4 cm above the hip line where the
 * clips have it 2.6 cm below), which no rig can play. Its offset in the frame of the hip line
 * and the spine point is interpolated from A's last to B's first frame; the hips, legs and
 * spine keep their places. This runs after seam blending; next to a seam the blended frames
 * already have the known frames' lengths and layout, so it moves them little there.
 *
 * Foot contacts. With foot_fix on, once every stage is done the whole gap of each sample goes
 * through the contact-aware foot solve (footfix.h): feet near the floor and slow are pinned
 * (contacts at a seam where the clip's foot is), every ankle is kept at or above the clips'
 * floor, and the moved legs are re-solved with two-bone IK from the hips. It runs after
 * seam blending and the bone fix, so what the daemon, `mdc complete`, `mdc compose` and
 * `mdc eval` return already has it. Off, the frames are those of the steps above, bit for bit.
 *
 * Limits. With limits on, the generated frames then go through core/poselimits.h: a knee bent
 * backwards is reflected forwards (hip, ankle and a pinned foot stay), an elbow folded below
 * the real data's range is opened (the wrist moves). Seam blending can fold them so where the
 * network's pose in the gap differs from its pose at the seam.
 *
 * Threads: an engine is shared by all threads; a transition belongs to one at a time.
 */
#ifndef MDC_TRANSITION_H
#define MDC_TRANSITION_H

#include "dct.h"
#include "diffusion.h"
#include "model.h"
#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_engine {
    mdc_model_t *model;
    mdc_schedule_t schedule;
    mdc_dct_t dct;
} mdc_engine_t;

/* Loads weights and builds schedule and DCT from the model's config. */
int mdc_engine_load(const char *path, mdc_engine_t **out, mdc_error_t *err);
/* Wraps an existing model (ownership passes to the engine). */
int mdc_engine_from_model(mdc_model_t *m, mdc_engine_t **out, mdc_error_t *err);
void mdc_engine_free(mdc_engine_t *eng);

typedef struct mdc_transition_params {
    int gap;                    /* frames to generate at the model rate, >= 1 */
    int n_samples;              /* independent samples (>= 1), each its own job and seed stream */
    int his;                    /* frames of A used as context (0: the model's t_his) */
    int fut;                    /* frames of B used as context (0: the model's t_fut) */
    int pad;                    /* mdc_pad_t for condition and known signal (default BOTH_ENDS) */
    mdc_sample_params_t sample; /* sampler, steps, eta, seed, ... */
    int seam_blend; /* 1 (default): blend the generated frames into the known ones at each
                     * seam (below); 0: the network's frames as they are */
    int bone_fix;   /* 1 (default): give generated frames the clips' bone lengths (below) */
    int foot_fix;   /* 1 (default): contact-aware foot solve on the whole gap (below) */
    int limits;     /* 1 (default): no backward knees, no folded elbows (below) */
    int early_steps;  /* early frames (below): commit after this many sampler steps of the
                       * first stage, 1 .. steps - 1; 0 (default): off */
    int early_frames; /* early frames: gap frames committed then, 1 .. the first stage's
                       * generated frames - 1; 0 with early_steps 0 */
    int early_level;  /* early frames: the noise level (of T) the first stage's first
                       * early_steps steps reach (sample params front_level), so the commit
                       * sees a sharp estimate; 0: even steps (MDC_EARLY_LEVEL default) */
} mdc_transition_params_t;

mdc_transition_params_t mdc_transition_default_params(void);

/* The default early_level (of T = 1000), chosen on the validation split (docs/RESULTS.md,
 * "Early frames"). */
#define MDC_EARLY_LEVEL 50

/* The transitions' sampling temperature (sample.temperature: the initial noise's scale),
 * chosen on the validation split (docs/RESULTS.md, "Sampling temperature"); the sampler's
 * own default, 1, is the reference sampler the golden tests replay. */
#define MDC_TRANSITION_TEMPERATURE 0.8

typedef struct mdc_transition mdc_transition_t;

/* Longest gap accepted, in frames at the model rate (60 s at 50 Hz). */
#define MDC_TRANSITION_MAX_GAP 3000

/* Validates the inputs (17 joints, finite, enough frames for his/fut after resampling, gap
 * in range) and builds the first stage's jobs. Errors name the clip and what was wrong. */
int mdc_transition_new(const mdc_engine_t *eng, const mdc_motion_t *a, const mdc_motion_t *b,
                       const mdc_transition_params_t *p, mdc_transition_t **out, mdc_error_t *err);
void mdc_transition_free(mdc_transition_t *tr);
/* Jobs of the current stage (owned by the transition); returns their count. */
int mdc_transition_jobs(mdc_transition_t *tr, mdc_job_t ***jobs);
/* After every job of the stage is done: 1 when a further stage was started, 0 when the
 * transition is complete, < 0 on error. */
int mdc_transition_next(mdc_transition_t *tr, mdc_error_t *err);
/* Total sampler steps over all stages for one sample, and steps done so far (progress). */
int mdc_transition_steps_total(const mdc_transition_t *tr);
int mdc_transition_steps_done(const mdc_transition_t *tr);
/* Output layout: frames [0, his) from A, [his, his + gap) generated, then fut frames of B. */
int mdc_transition_layout(const mdc_transition_t *tr, int *his, int *gap, int *fut);
double mdc_transition_rate(const mdc_transition_t *tr);
/* Windows run one after another for this gap (1 when it fits one window). */
int mdc_transition_n_stages(const mdc_transition_t *tr);
/* The finished motion of sample i (caller frees). */
int mdc_transition_result(const mdc_transition_t *tr, int sample, mdc_motion_t **out,
                          mdc_error_t *err);

/* Early frames (early_steps k > 0, early_frames E). After k steps of the first stage,
 * mdc_transition_early_due() turns 1 and the driver calls mdc_transition_early_commit(): for
 * every sample, the network's clean estimate of the whole window (mdc_job_x0) goes through the
 * post-processing of a finished stage (seam blending, bone fix, foot solve, limits), and its
 * first E gap frames are committed: they are the output's frames [his, his + E) from then on,
 * bit for bit. They become known frames of the job (mdc_job_retask), so the remaining steps
 * denoise the rest of the window around them, and the finished stage treats A and the
 * committed frames as context: seams blend into the committed frames, the foot solve and the
 * limits change only the frames after them. Off (0, 0), nothing differs from before, bit for
 * bit. mdc_transition_run() does this itself. docs/ALGORITHMS.md ("Early frames"). */
int mdc_transition_early_due(const mdc_transition_t *tr);
int mdc_transition_early_commit(mdc_transition_t *tr, mdc_error_t *err);
/* Gap frames committed early so far (0 before the commit or when off). */
int mdc_transition_early_frames(const mdc_transition_t *tr);
/* The output's first his + E frames of sample i (A's context, then the committed frames), once
 * committed (caller frees). They equal the same frames of mdc_transition_result's motion. */
int mdc_transition_early_result(const mdc_transition_t *tr, int sample, mdc_motion_t **out,
                                mdc_error_t *err);

/* Seam quality of a finished motion: at each seam (index 0: last A frame -> first generated
 * frame; 1: last generated -> first B frame) the frame-to-frame change, max over joints, of
 * position (m, |p_s - p_{s-1}|), velocity (m/s, |v_g - v_{g-1}| with v = dp * rate) and
 * acceleration (m/s^2, |a_g - a_{g-1}|), taking the worst difference whose stencil straddles
 * the seam. Compare with the same figures inside real motion (mdc eval does). */
typedef struct mdc_seam_stats {
    double pos_jump[2], vel_jump[2], acc_jump[2];
} mdc_seam_stats_t;
int mdc_transition_seams(const mdc_motion_t *m, int his, int gap, mdc_seam_stats_t *out);

/* Offline convenience: runs every stage on ctx with progress/cancel callbacks. */
int mdc_transition_run(const mdc_engine_t *eng, mdc_ctx_t *ctx, mdc_transition_t *tr,
                       mdc_progress_fn progress, mdc_cancel_fn cancel, void *user_data,
                       mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
