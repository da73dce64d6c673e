/*
 * diffusion.h - noise schedules, DDPM/DDIM sampling and masked completion (reference §2, §4).
 *
 * A completion task says which entries of a W x F window are known (a time-domain mask, per
 * frame and per feature) and their values. One job samples one completion of one task: it
 * starts from x ~ N(0, I) in the DCT domain (K x F) and, at every sampler step, takes the
 * network's eps for its current x and t, applies the DDIM (any eta) or DDPM update, then
 * re-imposes the known part noised to the new level with fresh noise, in the time domain,
 * and projects back to K coefficients.
 *
 * Jobs are step-level state machines so that a scheduler can batch many of them (different
 * requests, different step counts) into one network evaluation and let them join or leave
 * at step boundaries:
 *
 *   mdc_schedule_t s;   mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, &err);
 *   mdc_task_t task;    mdc_task_init(&task, W, F, K); ... fill task.known, task.mask ...
 *   mdc_sample_params_t sp = mdc_sample_default_params();   sp.seed = 7;
 *   mdc_job_t *job = NULL;
 *   mdc_job_new(&s, &dct, &task, &sp, &job, &err);
 *   while (!mdc_job_done(job)) {
 *       // gather mdc_job_x(job), mdc_job_timestep(job), mdc_job_cond(job) from many jobs,
 *       // run mdc_model_forward once, hand each job its row of eps:
 *       mdc_job_step(job, eps_row);
 *   }
 *   mdc_job_result(job, out_frames);                 // (W, F) time domain
 *   mdc_job_free(job); mdc_task_close(&task); mdc_schedule_close(&s);
 *
 * mdc_sample_jobs() is that loop for a set of jobs on one model and context, with progress
 * and cancel callbacks (never called when it fails before starting).
 *
 * Ownership and threads: a schedule and a task are immutable once built and may be shared by
 * threads; a job copies what it needs from the task and belongs to one thread at a time.
 */
#ifndef MDC_DIFFUSION_H
#define MDC_DIFFUSION_H

#include <stddef.h>
#include <stdint.h>

#include "dct.h"
#include "model.h"
#include "rng.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------ schedules */

typedef struct mdc_schedule {
    int kind;            /* mdc_schedule_kind_t (model.h) */
    int n_steps;         /* T (1000) */
    double *beta;        /* (T) */
    double *alpha_bar;   /* (T) cumprod of (1 - beta), 0-indexed: alpha_bar[0] < 1 */
} mdc_schedule_t;

/* Cosine (s = 0.008, betas clipped at 0.999), linear (1e-4 .. 0.02 scaled to T), sigmoid and
 * sqrt schedules as HumanMAC's diffusion.py defines them. */
int mdc_schedule_init(mdc_schedule_t *s, int kind, int n_steps, mdc_error_t *err);
void mdc_schedule_close(mdc_schedule_t *s);
/* Parses "cosine", "linear", "sigmoid", "sqrt"; -1 when unknown. */
int mdc_schedule_kind_parse(const char *name);
const char *mdc_schedule_kind_name(int kind);

/* ------------------------------------------------------------------ tasks */

/* How the condition and the known signal fill unknown frames before the DCT (reference §4,
 * HumanMAC utils/util.py, MDC-Net generate_pad). Applied per feature column, so per-joint
 * masks pad each column from its own known frames. */
typedef enum mdc_pad {
    MDC_PAD_ZERO = 0,       /* unknown entries are 0 */
    MDC_PAD_REPEAT = 1,     /* the known frames repeated cyclically */
    MDC_PAD_LAST_FRAME = 2, /* hold the previous known frame (HumanMAC LastFrame) */
    MDC_PAD_BOTH_ENDS = 3,  /* nearest known frame on either side (MDC-Net LastFrame) */
    MDC_PAD_LINEAR = 4,     /* linear interpolation between the known frames around a gap */
} mdc_pad_t;
int mdc_pad_parse(const char *name); /* "zero", "repeat", "last", "both", "linear"; -1 */
const char *mdc_pad_name(int pad);

/* What is known about one window. */
typedef struct mdc_task {
    int n_frames;  /* W */
    int n_feat;    /* F */
    int n_coef;    /* K */
    float *known;  /* (W, F) known values; entries where mask == 0 are ignored */
    float *mask;   /* (W, F) 1 = known, 0 = generate */
    int pad;       /* mdc_pad_t used for the condition and the known signal */
    int use_cond;  /* 1: pass the DCT of the padded known signal as the condition */
    float *relax;  /* (W, F) or NULL: 1 where a known entry is released during the sampler's
                    * final relax_steps (HumanMAC switch mode relaxes the end clip) */
} mdc_task_t;

/* Allocates known and mask zeroed (nothing known), relax NULL, pad = BOTH_ENDS,
 * use_cond = 1. */
int mdc_task_init(mdc_task_t *task, int n_frames, int n_feat, int n_coef);
void mdc_task_close(mdc_task_t *task);
/* Marks frames [first, first + count) known for every feature, copying values (count x F). */
int mdc_task_set_frames(mdc_task_t *task, int first, int count, const float *values);
/* Marks feature columns [col, col + n_cols) known over all W frames (part-body control). */
int mdc_task_set_columns(mdc_task_t *task, int col, int n_cols, const float *values_wf);
/* out (W, F) <- known with unknown entries filled by the task's padding strategy. */
int mdc_task_padded(const mdc_task_t *task, float *out);

/* ------------------------------------------------------------------ sampling */

typedef enum mdc_sampler_kind {
    MDC_SAMPLER_DDIM = 0,
    MDC_SAMPLER_DDPM = 1,
} mdc_sampler_kind_t;

/* Fills n floats with N(0,1) noise; used instead of the job's seeded generator when set
 * (golden tests replay PyTorch's noise). Returns 0, or a negative status to abort.
 * Draw order (seeded generator and callback alike; every draw is K*F values, row-major):
 * the initial x at mdc_job_new; then per step, in sampler order, z iff the update is
 * stochastic (DDIM eta > 0, DDPM) and eps' iff params.complete, both only when the step's
 * target level tp >= 0 (none at DDPM's t = 0 or DDIM's steps = T last step). */
typedef int (*mdc_noise_fn)(void *user_data, float *out, size_t n);

typedef struct mdc_sample_params {
    int sampler;        /* mdc_sampler_kind_t */
    int steps;          /* DDIM: sampler steps over the schedule (100); DDPM: ignored (T) */
    double eta;         /* DDIM stochasticity, 0 = deterministic */
    uint64_t seed;      /* seeds this job's generator */
    int relax_steps;    /* final steps during which end constraints (mask_relax) are released */
    int complete;       /* 1: masked completion at each step (default), 0: plain sampling */
    mdc_noise_fn noise; /* optional noise source, see above */
    void *noise_user;
    /* DDIM front-loaded timesteps (early frames, core/transition.h): with front_steps k > 0,
     * the first k steps go from the top level down to front_level evenly and the other
     * steps - k from there to 0 evenly, so the clean estimate after k steps is taken at
     * front_level (a low noise level) instead of at 1 - k/steps of the way. front_level is
     * clamped to what leaves every step a distinct level; 0 (default): even steps. */
    int front_steps;
    int front_level;
    /* Sampling temperature: the initial x is drawn as temperature * N(0, I) (the draws
     * themselves, their order and the per-step noise are unchanged). 1 (default here): the
     * model's prior, the reference sampler; below 1 starts nearer the mode. The transitions'
     * default is MDC_TRANSITION_TEMPERATURE (core/transition.h), chosen on the validation
     * split. Range [0, 2]. */
    double temperature;
} mdc_sample_params_t;

mdc_sample_params_t mdc_sample_default_params(void);

/* The DDIM timestep pairs for `steps` over T: tau = [1, 1+T/steps, ...], tau_prev = [0, ...]
 * (HumanMAC: T=1000, steps=100 -> 1, 11, ..., 991). Writes `steps` values into each. */
int mdc_ddim_timesteps(int n_steps, int steps, int *tau, int *tau_prev);
/* The same with the first k sampler steps (indices steps-1 .. steps-k) over [level, top] and
 * the rest over [1, level) (sample params front_steps/front_level); level is clamped so that
 * all levels are distinct. k = 0, or a level that cannot be met: mdc_ddim_timesteps. */
int mdc_ddim_timesteps_front(int n_steps, int steps, int k, int level, int *tau, int *tau_prev);

typedef struct mdc_job mdc_job_t;

int mdc_job_new(const mdc_schedule_t *s, const mdc_dct_t *dct, const mdc_task_t *task,
                const mdc_sample_params_t *params, mdc_job_t **out, mdc_error_t *err);
void mdc_job_free(mdc_job_t *job);
int mdc_job_done(const mdc_job_t *job);
/* Current x (K, F), the timestep the network must see now, and the condition (K, F) or NULL. */
const float *mdc_job_x(const mdc_job_t *job);
int mdc_job_timestep(const mdc_job_t *job);
const float *mdc_job_cond(const mdc_job_t *job);
/* Steps done and total, for progress. */
int mdc_job_steps_done(const mdc_job_t *job);
int mdc_job_steps_total(const mdc_job_t *job);
/* Advances one sampler step given eps (K, F) for mdc_job_x at mdc_job_timestep. */
int mdc_job_step(mdc_job_t *job, const float *eps);
/* out (W, F) <- IDCT of the current x (the final sample once done). */
int mdc_job_result(const mdc_job_t *job, float *out);
/* out (W, F) <- IDCT of the network's clean estimate x0 = (x - sqrt(1 - a_t) eps) / sqrt(a_t)
 * at the last step (before that step's update and completion): what the whole window would
 * be if sampling stopped now. MDC_EINVAL before the first step. */
int mdc_job_x0(const mdc_job_t *job, float *out);
/* Gives an unfinished job new known frames mid-way: task (same W, F, K; typically the job's
 * own task with more frames marked known) replaces the known signal, the condition and the
 * completion mask from the next step on, built as mdc_job_new builds them. The current x,
 * the steps done and the noise stream are kept, so a job retasked with its own unchanged
 * task goes on bit for bit as before. Early frames (core/transition.h) use it to make
 * committed frames known for the remaining steps. */
int mdc_job_retask(mdc_job_t *job, const mdc_task_t *task, mdc_error_t *err);

/* Progress: called after every batched step with (steps done, total) of the slowest job.
 * Cancel: return non-zero to stop at the next step boundary (then MDC_ECANCELED). */
typedef void (*mdc_progress_fn)(void *user_data, int done, int total);
typedef int (*mdc_cancel_fn)(void *user_data);

/* Runs all jobs to completion on one model and context, batching up to the context's
 * max_batch jobs per network evaluation. */
int mdc_sample_jobs(const mdc_model_t *m, mdc_ctx_t *ctx, mdc_job_t **jobs, int n_jobs,
                    mdc_progress_fn progress, mdc_cancel_fn cancel, void *user_data,
                    mdc_error_t *err);
/* The same, but no job steps past `until` steps done: returns once every job is done or has
 * `until` steps (early frames stop there to commit, core/transition.h). */
int mdc_sample_jobs_until(const mdc_model_t *m, mdc_ctx_t *ctx, mdc_job_t **jobs, int n_jobs,
                          int until, mdc_progress_fn progress, mdc_cancel_fn cancel,
                          void *user_data, mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
