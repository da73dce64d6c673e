/*
 * diffusion.c - completion tasks, padding, and the DDIM/DDPM sampler as step-level jobs.
 *
 * Design. A job is a small state machine over one K x F DCT sample: the caller (or
 * mdc_sample_jobs) asks it for x and t, runs the network on many jobs at once, and hands each
 * job its eps. Everything a job needs from the task (mask, relaxed mask, the DCT of the padded
 * known signal, the condition) is computed once at mdc_job_new and kept in one allocation, so
 * a step costs two small IDCTs and one DCT (the completion) plus O(K F) arithmetic.
 *
 * Update rules (reference §4; DDIM: Song et al. 2021 eq. 12; DDPM: Ho et al. 2020 eq. 6-7).
 * With a_t = alpha_bar[t], a_p = alpha_bar[tp] (a_p = 1 when tp = -1):
 *   DDIM  x0 = (x - sqrt(1 - a_t) eps) / sqrt(a_t)                 (no clipping, as HumanMAC)
 *         sigma = eta sqrt((1 - a_p)/(1 - a_t)) sqrt(1 - a_t/a_p)
 *         x <- sqrt(a_p) x0 + sqrt(1 - a_p - sigma^2) eps + sigma z
 *   DDPM  t = T-1 .. 0, tp = t - 1:
 *         x <- (x - beta_t / sqrt(1 - a_t) eps) / sqrt(1 - beta_t) + sqrt(beta~_t) z,
 *         beta~_t = beta_t (1 - a_p)/(1 - a_t)  (the posterior variance; 0 at t = 0)
 *   Completion (when params.complete), at the level tp the update just reached:
 *         k = sqrt(a_p) X_known + sqrt(1 - a_p) eps'          (fresh eps' every step)
 *         x <- D [ mask (.) D^T k + (1 - mask) (.) D^T x ]    (time-domain mix, K-projection)
 *     where X_known = D pad(known). At tp = -1 (DDPM's last step, DDIM with steps = T) k is
 *     the clean X_known and no eps' is drawn. During the last relax_steps steps the mask is
 *     mask (.) (1 - relax): HumanMAC's switch mode releases the end clip for its final 20.
 *
 * Noise draw order (one stream per job; the golden fixtures of tests/ref replay PyTorch's
 * noise through params.noise in exactly this order, with the sizes given):
 *   1. at mdc_job_new: the initial x ~ N(0, I), K*F values, row-major (k, f), then scaled
 *      by params.temperature (1: unchanged);
 *   2. at each step, in sampler order (DDIM i = steps-1 .. 0, DDPM t = T-1 .. 0):
 *      a. z, K*F values, iff the update is stochastic and tp >= 0
 *         (DDIM: eta > 0; DDPM: always);
 *      b. eps', K*F values, iff params.complete and tp >= 0.
 *   So DDIM eta = 0 with completion draws K*F, then K*F per step; DDPM draws nothing at its
 *   last step (t = 0). Each draw is one call of params.noise (or mdc_rng_normal_fill on the
 *   job's generator seeded with mdc_rng_seed(params.seed)); a seed gives identical bits.
 *
 * Numbers: the state is float (what the network consumes); each update is evaluated in
 * double per element and rounded once.
 */
#include "diffusion.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "status.h"

/* Declared by the unit test (tests/unit/core/diffusion.c), which checks the mixing directly;
 * not part of the public API. */
void mdc__completion_mix(const mdc_dct_t *dct, size_t n_feat, const float *mask, const float *k,
                         float *x, float *k_time, float *x_time);

/* ------------------------------------------------------------------ padding names */

static const char *const pad_names[] = {"zero", "repeat", "last", "both", "linear"};

int mdc_pad_parse(const char *name) {
    if (!name) return -1;
    for (int i = 0; i < 5; i++)
        if (strcmp(name, pad_names[i]) == 0) return i;
    return -1;
}

const char *mdc_pad_name(int pad) {
    return pad >= 0 && pad < 5 ? pad_names[pad] : "unknown";
}

/* ------------------------------------------------------------------ tasks */

int mdc_task_init(mdc_task_t *task, int n_frames, int n_feat, int n_coef) {
    if (!task) return MDC_EINVAL;
    memset(task, 0, sizeof *task);
    if (n_frames < 1 || n_feat < 1 || n_coef < 1 || n_coef > n_frames ||
        (size_t) n_frames * n_feat > ((size_t) 1 << 28))
        return MDC_EINVAL;
    size_t n = (size_t) n_frames * n_feat;
    task->known = calloc(n, sizeof(float));
    task->mask = calloc(n, sizeof(float));
    if (!task->known || !task->mask) {
        mdc_task_close(task);
        return MDC_ENOMEM;
    }
    task->n_frames = n_frames;
    task->n_feat = n_feat;
    task->n_coef = n_coef;
    task->pad = MDC_PAD_BOTH_ENDS;
    task->use_cond = 1;
    task->relax = NULL;
    return MDC_OK;
}

void mdc_task_close(mdc_task_t *task) {
    if (!task) return;
    free(task->known);
    free(task->mask);
    free(task->relax);
    task->known = task->mask = task->relax = NULL;
}

int mdc_task_set_frames(mdc_task_t *task, int first, int count, const float *values) {
    if (!task || !task->known || !task->mask || (count > 0 && !values)) return MDC_EINVAL;
    if (first < 0 || count < 0 || first > task->n_frames - count) return MDC_ERANGE;
    size_t F = (size_t) task->n_feat;
    memcpy(task->known + (size_t) first * F, values, (size_t) count * F * sizeof(float));
    for (size_t i = (size_t) first * F; i < (size_t) (first + count) * F; i++) task->mask[i] = 1.0f;
    return MDC_OK;
}

/* values_wf is a whole (W, F) window, of which columns [col, col + n_cols) are copied: the
 * caller usually holds the full ground-truth window (HumanMAC's fix_k traj_fix). */
int mdc_task_set_columns(mdc_task_t *task, int col, int n_cols, const float *values_wf) {
    if (!task || !task->known || !task->mask || (n_cols > 0 && !values_wf)) return MDC_EINVAL;
    if (col < 0 || n_cols < 0 || col > task->n_feat - n_cols) return MDC_ERANGE;
    size_t F = (size_t) task->n_feat;
    for (size_t i = 0; i < (size_t) task->n_frames; i++)
        for (size_t c = (size_t) col; c < (size_t) (col + n_cols); c++) {
            task->known[i * F + c] = values_wf[i * F + c];
            task->mask[i * F + c] = 1.0f;
        }
    return MDC_OK;
}

/* Pads one column (stride F) in place of `out`. idx is scratch for W ints. The padding rules
 * for known frames k_0 < ... < k_{n-1} of the column (v_j their values), at an unknown frame i:
 *   ZERO        0
 *   REPEAT      v[(i - k_0) mod n]: the known values, in frame order, extended periodically
 *               from k_0 (HumanMAC 'Repeat' when the known frames are a prefix)
 *   LAST_FRAME  v of the last known frame before i; before k_0, v_0
 *   BOTH_ENDS   v of the nearest known frame, the earlier one on a tie; outside, the end one
 *   LINEAR      linear interpolation between the known frames around i; held outside
 * A column with no known frame pads to 0 under every rule. */
static void pad_column(const mdc_task_t *task, int f, float *out, int *idx) {
    const int W = task->n_frames;
    const size_t F = (size_t) task->n_feat;
    int n = 0;
    for (int i = 0; i < W; i++) {
        size_t e = (size_t) i * F + f;
        if (task->mask[e] != 0.0f) {
            idx[n++] = i;
            out[e] = task->known[e];
        } else {
            out[e] = 0.0f;
        }
    }
    if (n == 0 || n == W || task->pad == MDC_PAD_ZERO) return;
#define V(j) task->known[(size_t) idx[(j)] * F + f]
    if (task->pad == MDC_PAD_REPEAT) {
        for (int i = 0; i < W; i++) {
            size_t e = (size_t) i * F + f;
            if (task->mask[e] != 0.0f) continue;
            int r = ((i - idx[0]) % n + n) % n;
            out[e] = V(r);
        }
        return;
    }
    /* The other rules look at the known frames on either side: walk the frames with j = the
     * index of the first known frame at or after i. */
    int j = 0;
    for (int i = 0; i < W; i++) {
        size_t e = (size_t) i * F + f;
        while (j < n && idx[j] < i) j++;
        if (j < n && idx[j] == i) continue; /* known */
        if (j == 0) {                       /* before the first known frame */
            out[e] = V(0);
            continue;
        }
        if (j == n) { /* after the last known frame */
            out[e] = V(n - 1);
            continue;
        }
        int a = idx[j - 1], b = idx[j];
        switch (task->pad) {
        case MDC_PAD_LAST_FRAME: out[e] = V(j - 1); break;
        case MDC_PAD_BOTH_ENDS: out[e] = (i - a <= b - i) ? V(j - 1) : V(j); break;
        default: { /* MDC_PAD_LINEAR */
            double u = (double) (i - a) / (double) (b - a);
            out[e] = (float) ((1.0 - u) * V(j - 1) + u * V(j));
        }
        }
    }
#undef V
}

int mdc_task_padded(const mdc_task_t *task, float *out) {
    if (!task || !task->known || !task->mask || !out) return MDC_EINVAL;
    if (task->pad < MDC_PAD_ZERO || task->pad > MDC_PAD_LINEAR) return MDC_EINVAL;
    int *idx = malloc((size_t) task->n_frames * sizeof(int));
    if (!idx) return MDC_ENOMEM;
    for (int f = 0; f < task->n_feat; f++) pad_column(task, f, out, idx);
    free(idx);
    return MDC_OK;
}

/* ------------------------------------------------------------------ jobs */

mdc_sample_params_t mdc_sample_default_params(void) {
    mdc_sample_params_t p;
    memset(&p, 0, sizeof p);
    p.sampler = MDC_SAMPLER_DDIM;
    p.steps = 50;
    p.eta = 0.0;
    p.seed = 0;
    p.relax_steps = 0;
    p.complete = 1;
    p.noise = NULL;
    p.noise_user = NULL;
    p.temperature = 1.0;
    return p;
}

struct mdc_job {
    const mdc_schedule_t *s; /* borrowed: must outlive the job */
    const mdc_dct_t *dct;    /* borrowed: must outlive the job */
    int W, F, K;
    int sampler, total, done, relax_steps, complete, failed;
    double eta;
    mdc_rng_t rng;
    mdc_noise_fn noise;
    void *noise_user;
    int *tau;          /* (total) network timestep of sampler index i */
    int *tau_prev;     /* (total) level reached by index i; -1 = clean */
    /* one float block: */
    float *x;          /* (K, F) current sample */
    float *known_dct;  /* (K, F) D pad(known), or NULL when neither completion nor cond */
    float *cond;       /* (K, F) = known_dct when the task uses the condition, else NULL */
    float *mask;       /* (W, F) effective mask, or NULL without completion */
    float *mask_relax; /* (W, F) mask (.) (1 - relax), or NULL when nothing is relaxed */
    float *k;          /* (K, F) scratch: noised known / eps' */
    float *z;          /* (K, F) scratch: sampler noise */
    float *k_time;     /* (W, F) scratch */
    float *x_time;     /* (W, F) scratch */
    float *x0;         /* (K, F) the network's clean estimate at the last step (mdc_job_x0) */
    void *block;
};

static int draw(mdc_job_t *job, float *out, size_t n) {
    if (job->noise) return job->noise(job->noise_user, out, n);
    mdc_rng_normal_fill(&job->rng, out, n);
    return MDC_OK;
}

static int check_unit_interval(const float *a, size_t n, const char *what, int F,
                               mdc_error_t *err) {
    for (size_t e = 0; e < n; e++)
        if (!(a[e] >= 0.0f && a[e] <= 1.0f))
            return mdc_error_set(err, MDC_EINVAL,
                                 "task: %s[frame %d, feature %d] = %g, expected a value in [0, 1]",
                                 what, (int) (e / F), (int) (e % F), (double) a[e]);
    return MDC_OK;
}

int mdc_job_new(const mdc_schedule_t *s, const mdc_dct_t *dct, const mdc_task_t *task,
                const mdc_sample_params_t *params, mdc_job_t **out, mdc_error_t *err) {
    if (out) *out = NULL;
    if (!s || !dct || !task || !params || !out)
        return mdc_error_set(err, MDC_EINVAL, "job: NULL schedule, dct, task, params or output");
    if (!s->alpha_bar || !s->beta || s->n_steps < 1)
        return mdc_error_set(err, MDC_EINVAL, "job: schedule is not initialised");
    if (!dct->fwd || !dct->inv)
        return mdc_error_set(err, MDC_EINVAL, "job: dct is not initialised");
    if (!task->known || !task->mask)
        return mdc_error_set(err, MDC_EINVAL, "job: task is not initialised (mdc_task_init)");
    if (task->n_frames != dct->n_frames || task->n_coef != dct->n_coef)
        return mdc_error_set(err, MDC_ESHAPE,
                             "job: task window is W=%d, K=%d but the DCT is W=%d, K=%d",
                             task->n_frames, task->n_coef, dct->n_frames, dct->n_coef);
    if (task->n_feat < 1)
        return mdc_error_set(err, MDC_ESHAPE, "job: task has %d features", task->n_feat);
    if (task->pad < MDC_PAD_ZERO || task->pad > MDC_PAD_LINEAR)
        return mdc_error_set(err, MDC_EINVAL,
                             "job: unknown padding %d (zero, repeat, last, both or linear)",
                             task->pad);
    const int T = s->n_steps;
    int total;
    if (params->sampler == MDC_SAMPLER_DDIM) {
        if (params->steps < 1 || params->steps > T)
            return mdc_error_set(err, MDC_ERANGE,
                                 "job: DDIM steps = %d, expected 1 .. %d (the schedule's T)",
                                 params->steps, T);
        if (!(params->eta >= 0.0 && params->eta <= 1.0))
            return mdc_error_set(err, MDC_ERANGE, "job: eta = %g, expected a value in [0, 1]",
                                 params->eta);
        total = params->steps;
    } else if (params->sampler == MDC_SAMPLER_DDPM) {
        total = T;
    } else {
        return mdc_error_set(err, MDC_EINVAL, "job: unknown sampler %d (0 = DDIM, 1 = DDPM)",
                             params->sampler);
    }
    if (!(params->temperature >= 0.0 && params->temperature <= 2.0))
        return mdc_error_set(err, MDC_ERANGE, "job: temperature = %g, expected a value in [0, 2]",
                             params->temperature);
    /* relax_steps >= total releases the relaxed entries at every step; not an error, so a
     * configured 20 still works with a 10-step sampler. */
    if (params->relax_steps < 0)
        return mdc_error_set(err, MDC_ERANGE, "job: relax_steps = %d, expected >= 0",
                             params->relax_steps);

    const int W = task->n_frames, F = task->n_feat, K = task->n_coef;
    const size_t nw = (size_t) W * F, nk = (size_t) K * F;
    int rc;
    if (params->complete) {
        if ((rc = check_unit_interval(task->mask, nw, "mask", F, err)) < 0) return rc;
        if (task->relax && (rc = check_unit_interval(task->relax, nw, "relax", F, err)) < 0)
            return rc;
    }
    for (size_t e = 0; e < nw; e++)
        if (task->mask[e] != 0.0f && !isfinite(task->known[e]))
            return mdc_error_set(err, MDC_ENUMERIC,
                                 "task: known[frame %d, feature %d] is not finite", (int) (e / F),
                                 (int) (e % F));

    mdc_job_t *job = calloc(1, sizeof *job);
    if (!job) return mdc_error_set(err, MDC_ENOMEM, "job: out of memory");
    int need_known = params->complete || task->use_cond;
    int need_relax = params->complete && task->relax && params->relax_steps > 0;
    size_t nf = 4 * nk + 2 * nw + (need_known ? nk : 0) + (params->complete ? nw : 0) +
                (need_relax ? nw : 0);
    size_t bytes = nf * sizeof(float) + 2 * (size_t) total * sizeof(int);
    job->block = malloc(bytes);
    if (!job->block) {
        free(job);
        return mdc_error_set(err, MDC_ENOMEM, "job: out of memory (%zu bytes)", bytes);
    }
    float *p = job->block;
    job->x = p, p += nk;
    job->k = p, p += nk;
    job->z = p, p += nk;
    job->k_time = p, p += nw;
    job->x_time = p, p += nw;
    job->x0 = p, p += nk;
    if (need_known) job->known_dct = p, p += nk;
    if (params->complete) job->mask = p, p += nw;
    if (need_relax) job->mask_relax = p, p += nw;
    job->tau = (int *) p;
    job->tau_prev = job->tau + total;

    job->s = s;
    job->dct = dct;
    job->W = W, job->F = F, job->K = K;
    job->sampler = params->sampler;
    job->total = total;
    job->eta = params->eta;
    job->relax_steps = params->relax_steps;
    job->complete = params->complete != 0;
    job->noise = params->noise;
    job->noise_user = params->noise_user;
    mdc_rng_seed(&job->rng, params->seed);

    if (params->sampler == MDC_SAMPLER_DDIM) {
        if (params->front_steps > 0)
            mdc_ddim_timesteps_front(T, total, params->front_steps, params->front_level, job->tau,
                                     job->tau_prev);
        else
            mdc_ddim_timesteps(T, total, job->tau, job->tau_prev);
    } else {
        for (int i = 0; i < total; i++) job->tau[i] = i, job->tau_prev[i] = i - 1;
    }

    if (need_known) {
        /* The padded window goes through x_time (scratch, free until the first step). */
        if ((rc = mdc_task_padded(task, job->x_time)) < 0) {
            mdc_job_free(job);
            return mdc_error_set(err, rc, "job: padding the known signal failed");
        }
        mdc_dct_forward(dct, job->known_dct, job->x_time, (size_t) F);
        if (task->use_cond) job->cond = job->known_dct;
    }
    if (job->mask) memcpy(job->mask, task->mask, nw * sizeof(float));
    if (job->mask_relax)
        for (size_t e = 0; e < nw; e++) job->mask_relax[e] = task->mask[e] * (1.0f - task->relax[e]);

    if ((rc = draw(job, job->x, nk)) < 0) {
        mdc_job_free(job);
        return mdc_error_set(err, rc, "job: the noise source failed drawing the initial x");
    }
    if (params->temperature != 1.0)
        for (size_t i = 0; i < nk; i++) job->x[i] = (float) (params->temperature * job->x[i]);
    *out = job;
    return MDC_OK;
}

void mdc_job_free(mdc_job_t *job) {
    if (!job) return;
    free(job->block);
    free(job);
}

int mdc_job_done(const mdc_job_t *job) {
    return job->done >= job->total || job->failed;
}

const float *mdc_job_x(const mdc_job_t *job) {
    return job->x;
}

int mdc_job_timestep(const mdc_job_t *job) {
    if (mdc_job_done(job)) return -1;
    return job->tau[job->total - 1 - job->done];
}

const float *mdc_job_cond(const mdc_job_t *job) {
    return job->cond;
}

int mdc_job_steps_done(const mdc_job_t *job) {
    return job->done;
}

int mdc_job_steps_total(const mdc_job_t *job) {
    return job->total;
}

/* The time-domain mix of reference §4.1 step 4: on return x_time holds
 * mask (.) D^T k + (1 - mask) (.) D^T x (W, F), and x holds D x_time (K, F). k_time is
 * scratch (W, F). */
void mdc__completion_mix(const mdc_dct_t *dct, size_t n_feat, const float *mask, const float *k,
                         float *x, float *k_time, float *x_time) {
    const size_t nw = (size_t) dct->n_frames * n_feat;
    mdc_dct_inverse(dct, k_time, k, n_feat);
    mdc_dct_inverse(dct, x_time, x, n_feat);
    for (size_t e = 0; e < nw; e++) x_time[e] = mask[e] * k_time[e] + (1.0f - mask[e]) * x_time[e];
    mdc_dct_forward(dct, x, x_time, n_feat);
}

int mdc_job_step(mdc_job_t *job, const float *eps) {
    if (!job || !eps) return MDC_EINVAL;
    if (job->failed) return job->failed;
    if (job->done >= job->total) return MDC_EINVAL;
    const size_t nk = (size_t) job->K * job->F;
    for (size_t e = 0; e < nk; e++)
        if (!isfinite(eps[e])) return MDC_ENUMERIC; /* state untouched: the step may be retried */

    const int i = job->total - 1 - job->done;
    const int t = job->tau[i], tp = job->tau_prev[i];
    const double a_t = job->s->alpha_bar[t];
    const double a_p = tp >= 0 ? job->s->alpha_bar[tp] : 1.0;
    float *x = job->x;
    int rc;

    if (job->sampler == MDC_SAMPLER_DDIM) {
        double sigma = 0.0;
        if (job->eta > 0.0 && tp >= 0)
            sigma = job->eta * sqrt((1.0 - a_p) / (1.0 - a_t)) * sqrt(1.0 - a_t / a_p);
        if (job->eta > 0.0 && tp >= 0 && (rc = draw(job, job->z, nk)) < 0) goto fail;
        double c_x0 = sqrt(a_p), c_eps = 1.0 - a_p - sigma * sigma;
        c_eps = c_eps > 0.0 ? sqrt(c_eps) : 0.0;
        double r_eps = sqrt(1.0 - a_t), r_x = 1.0 / sqrt(a_t);
        for (size_t e = 0; e < nk; e++) {
            double x0 = ((double) x[e] - r_eps * eps[e]) * r_x;
            job->x0[e] = (float) x0;
            double v = c_x0 * x0 + c_eps * eps[e];
            if (sigma > 0.0) v += sigma * job->z[e];
            x[e] = (float) v;
        }
    } else {
        const double beta = job->s->beta[t];
        const double c_eps = beta / sqrt(1.0 - a_t), r_a = 1.0 / sqrt(1.0 - beta);
        const double r_eps = sqrt(1.0 - a_t), r_x = 1.0 / sqrt(a_t);
        for (size_t e = 0; e < nk; e++)
            job->x0[e] = (float) (((double) x[e] - r_eps * eps[e]) * r_x);
        double sd = 0.0;
        if (tp >= 0) {
            sd = sqrt(beta * (1.0 - a_p) / (1.0 - a_t));
            if ((rc = draw(job, job->z, nk)) < 0) goto fail;
        }
        for (size_t e = 0; e < nk; e++) {
            double v = ((double) x[e] - c_eps * eps[e]) * r_a;
            if (tp >= 0) v += sd * job->z[e];
            x[e] = (float) v;
        }
    }

    if (job->complete) {
        if (tp >= 0) {
            if ((rc = draw(job, job->k, nk)) < 0) goto fail;
            const double ca = sqrt(a_p), cn = sqrt(1.0 - a_p);
            for (size_t e = 0; e < nk; e++)
                job->k[e] = (float) (ca * job->known_dct[e] + cn * job->k[e]);
        } else {
            memcpy(job->k, job->known_dct, nk * sizeof(float));
        }
        const float *mask = (job->mask_relax && i < job->relax_steps) ? job->mask_relax : job->mask;
        mdc__completion_mix(job->dct, (size_t) job->F, mask, job->k, x, job->k_time, job->x_time);
    }
    job->done++;
    return MDC_OK;

fail:
    /* x is half-updated: the job cannot continue. */
    job->failed = rc;
    return rc;
}

int mdc_job_result(const mdc_job_t *job, float *out) {
    if (!job || !out) return MDC_EINVAL;
    mdc_dct_inverse(job->dct, out, job->x, (size_t) job->F);
    return MDC_OK;
}

int mdc_job_x0(const mdc_job_t *job, float *out) {
    if (!job || !out || job->done < 1 || job->failed) return MDC_EINVAL;
    mdc_dct_inverse(job->dct, out, job->x0, (size_t) job->F);
    return MDC_OK;
}

/* The task's known frames, padding and mask replace the job's from the next step on: the
 * known signal's DCT (which is also the condition), the completion mask and the relaxed mask
 * are rebuilt exactly as mdc_job_new builds them; x, the step count and the noise stream go
 * on unchanged. */
int mdc_job_retask(mdc_job_t *job, const mdc_task_t *task, mdc_error_t *err) {
    if (!job || !task || !task->known || !task->mask)
        return mdc_error_set(err, MDC_EINVAL, "job: NULL job or task");
    if (job->failed || job->done >= job->total)
        return mdc_error_set(err, MDC_EINVAL, "job: a finished job cannot take new known frames");
    if (task->n_frames != job->W || task->n_feat != job->F || task->n_coef != job->K)
        return mdc_error_set(err, MDC_ESHAPE,
                             "job: the new task is %dx%d (K=%d), the job %dx%d (K=%d)",
                             task->n_frames, task->n_feat, task->n_coef, job->W, job->F, job->K);
    if (!job->known_dct)
        return mdc_error_set(err, MDC_EINVAL,
                             "job: samples without completion or condition take no known frames");
    if (task->pad < MDC_PAD_ZERO || task->pad > MDC_PAD_LINEAR)
        return mdc_error_set(err, MDC_EINVAL, "job: unknown padding %d", task->pad);
    const size_t nw = (size_t) job->W * job->F;
    int rc;
    if (job->mask) {
        if ((rc = check_unit_interval(task->mask, nw, "mask", job->F, err)) < 0) return rc;
        if (job->mask_relax &&
            (!task->relax || (rc = check_unit_interval(task->relax, nw, "relax", job->F, err)) < 0))
            return task->relax
                       ? rc
                       : mdc_error_set(err, MDC_EINVAL,
                                       "job: the job relaxes entries, the new task has no relax");
    }
    for (size_t e = 0; e < nw; e++)
        if (task->mask[e] != 0.0f && !isfinite(task->known[e]))
            return mdc_error_set(err, MDC_ENUMERIC,
                                 "task: known[frame %d, feature %d] is not finite",
                                 (int) (e / job->F), (int) (e % job->F));
    if ((rc = mdc_task_padded(task, job->x_time)) < 0)
        return mdc_error_set(err, rc, "job: padding the known signal failed");
    mdc_dct_forward(job->dct, job->known_dct, job->x_time, (size_t) job->F);
    if (job->mask) memcpy(job->mask, task->mask, nw * sizeof(float));
    if (job->mask_relax)
        for (size_t e = 0; e < nw; e++)
            job->mask_relax[e] = task->mask[e] * (1.0f - task->relax[e]);
    return MDC_OK;
}

/* ------------------------------------------------------------------ batched driver */

/* Round-robin batching: each network evaluation takes the next max_batch unfinished jobs
 * after the last one served, so jobs with different step counts all progress and a job's
 * result never depends on which others share its batch (each row of the network is
 * independent). The progress pair is that of the job with the smallest done/total, which
 * never decreases. */
int mdc_sample_jobs(const mdc_model_t *m, mdc_ctx_t *ctx, mdc_job_t **jobs, int n_jobs,
                    mdc_progress_fn progress, mdc_cancel_fn cancel, void *user_data,
                    mdc_error_t *err) {
    return mdc_sample_jobs_until(m, ctx, jobs, n_jobs, INT_MAX, progress, cancel, user_data, err);
}

int mdc_sample_jobs_until(const mdc_model_t *m, mdc_ctx_t *ctx, mdc_job_t **jobs, int n_jobs,
                          int until, mdc_progress_fn progress, mdc_cancel_fn cancel,
                          void *user_data, mdc_error_t *err) {
    if (!m || !ctx || n_jobs < 0 || (n_jobs > 0 && !jobs))
        return mdc_error_set(err, MDC_EINVAL, "sample_jobs: NULL model, context or job list");
    const mdc_model_config_t *cfg = mdc_model_get_config(m);
    for (int j = 0; j < n_jobs; j++) {
        const mdc_job_t *job = jobs[j];
        if (!job) return mdc_error_set(err, MDC_EINVAL, "sample_jobs: job %d is NULL", j);
        if (job->K != cfg->n_coef || job->F != cfg->n_feat)
            return mdc_error_set(err, MDC_ESHAPE,
                                 "sample_jobs: job %d is K=%d x F=%d but the model takes "
                                 "K=%d x F=%d",
                                 j, job->K, job->F, cfg->n_coef, cfg->n_feat);
        if (job->s->n_steps != cfg->n_steps)
            return mdc_error_set(err, MDC_ECONFIG,
                                 "sample_jobs: job %d uses a schedule with T=%d but the model "
                                 "was trained with %d steps",
                                 j, job->s->n_steps, cfg->n_steps);
        if (job->failed)
            return mdc_error_set(err, job->failed, "sample_jobs: job %d failed earlier (%s)", j,
                                 mdc_strerror(job->failed));
    }
    const int B = mdc_ctx_max_batch(ctx);
    const size_t nk = (size_t) cfg->n_coef * cfg->n_feat;
    float *xb = malloc(3 * (size_t) B * nk * sizeof(float));
    int *tb = malloc(2 * (size_t) B * sizeof(int));
    unsigned char *hc = malloc((size_t) B);
    if (!xb || !tb || !hc) {
        free(xb), free(tb), free(hc);
        return mdc_error_set(err, MDC_ENOMEM, "sample_jobs: out of memory (batch %d)", B);
    }
    float *cb = xb + (size_t) B * nk, *eb = cb + (size_t) B * nk;
    int *pick = tb + B;
    int rc = MDC_OK, cursor = 0, rounds = 0;
    for (;;) {
        int nb = 0, any_cond = 0;
        for (int s = 0; s < n_jobs && nb < B; s++) {
            int j = (cursor + s) % n_jobs;
            if (!mdc_job_done(jobs[j]) && jobs[j]->done < until) pick[nb++] = j;
        }
        if (nb == 0) break;
        if (cancel && cancel(user_data)) {
            rc = mdc_error_set(err, MDC_ECANCELED, "sample_jobs: cancelled after %d batched steps",
                               rounds);
            break;
        }
        cursor = (pick[nb - 1] + 1) % n_jobs;
        for (int r = 0; r < nb; r++) {
            const mdc_job_t *job = jobs[pick[r]];
            memcpy(xb + r * nk, job->x, nk * sizeof(float));
            tb[r] = mdc_job_timestep(job);
            hc[r] = job->cond != NULL;
            if (job->cond) {
                memcpy(cb + r * nk, job->cond, nk * sizeof(float));
                any_cond = 1;
            } else {
                memset(cb + r * nk, 0, nk * sizeof(float));
            }
        }
        rc = mdc_model_forward(m, ctx, nb, xb, tb, any_cond ? cb : NULL, hc, eb);
        if (rc < 0) {
            mdc_error_set(err, rc, "sample_jobs: network forward failed on a batch of %d (%s)", nb,
                          mdc_strerror(rc));
            break;
        }
        for (int r = 0; r < nb && rc >= 0; r++) {
            mdc_job_t *job = jobs[pick[r]];
            int d = job->done;
            if ((rc = mdc_job_step(job, eb + r * nk)) < 0)
                mdc_error_set(err, rc, "sample_jobs: job %d, step %d of %d: %s", pick[r], d + 1,
                              job->total,
                              rc == MDC_ENUMERIC ? "the network returned a non-finite eps"
                                                 : mdc_strerror(rc));
        }
        if (rc < 0) break;
        rounds++;
        if (progress) {
            int sd = 0, st = 1;
            for (int j = 0; j < n_jobs; j++) {
                int d = jobs[j]->done, t = jobs[j]->total;
                if ((long long) d * st < (long long) sd * t || j == 0) sd = d, st = t;
            }
            progress(user_data, sd, st);
        }
    }
    free(xb), free(tb), free(hc);
    return rc;
}
