/*
 * schedule.c - diffusion noise schedules and the DDIM timestep grid (see diffusion.h).
 *
 * All four schedules follow HumanMAC's models/diffusion.py (reference §2): cosine, sqrt and
 * sigmoid define a continuous alpha_bar'(t) on t = 0..T (t/T in [0, 1]), normalise it by its
 * value at 0, take beta_i = 1 - alpha_bar'(i+1)/alpha_bar'(i) clipped to [0, 0.999], and the
 * alpha_bar the sampler uses is re-computed as the cumulative product of (1 - beta) over the
 * *clipped* betas, 0-indexed, so alpha_bar[0] = 1 - beta_0 < 1. Linear is torch.linspace of
 * betas from 1e-4 to 0.02, both scaled by 1000/T (improved-DDPM's scaling, kept by HumanMAC),
 * and is not clipped. We compute in double; the authors compute in float32, which agrees to
 * about 1e-6 relative, well below anything a float32 network notices.
 *
 * The DDIM grid is HumanMAC's "leading" spacing generalised to step counts that do not divide
 * T (see mdc_ddim_timesteps below).
 */
#include "diffusion.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "status.h"

/* ------------------------------------------------------------------ continuous alpha_bar' */

/* Cosine schedule of Nichol & Dhariwal (2021), eq. 17, with s = 0.008. */
static double cosine_f(double u) {
    const double s = 0.008;
    double c = cos((u + s) / (1.0 + s) * M_PI * 0.5);
    return c * c;
}

/* HumanMAC's sqrt_beta_schedule: alpha_bar'(u) = 1 - sqrt(u + s), s = 1e-4. It goes
 * negative just before u = 1, which the beta clip absorbs (beta_{T-1} = 0.999). */
static double sqrt_f(double u) {
    return 1.0 - sqrt(u + 1e-4);
}

static double sigmoid(double v) {
    return 1.0 / (1.0 + exp(-v));
}

/* HumanMAC's sigmoid_beta_schedule (Jabri et al. 2022, fig. 8): start -3, end 3, tau 0.7. */
static double sigmoid_f(double u) {
    const double start = -3.0, end = 3.0, tau = 0.7;
    double v_start = sigmoid(start / tau), v_end = sigmoid(end / tau);
    return (v_end - sigmoid((u * (end - start) + start) / tau)) / (v_end - v_start);
}

/* ------------------------------------------------------------------ schedule */

int mdc_schedule_init(mdc_schedule_t *s, int kind, int n_steps, mdc_error_t *err) {
    if (!s) return mdc_error_set(err, MDC_EINVAL, "schedule: NULL output");
    memset(s, 0, sizeof *s);
    if (n_steps < 1 || n_steps > (1 << 20))
        return mdc_error_set(err, MDC_EINVAL,
                             "schedule: n_steps = %d, expected 1 .. 1048576 (1000 is usual)",
                             n_steps);
    if (kind < MDC_SCHED_COSINE || kind > MDC_SCHED_SQRT)
        return mdc_error_set(err, MDC_EINVAL,
                             "schedule: unknown kind %d (cosine, linear, sigmoid or sqrt)", kind);
    if (kind == MDC_SCHED_LINEAR && 0.02 * 1000.0 / n_steps >= 1.0)
        return mdc_error_set(err, MDC_ERANGE,
                             "schedule: linear with T = %d has beta_end = 0.02*1000/T = %.3g >= 1;"
                             " use T >= 21",
                             n_steps, 0.02 * 1000.0 / n_steps);

    double *block = malloc(2 * (size_t) n_steps * sizeof(double));
    if (!block) return mdc_error_set(err, MDC_ENOMEM, "schedule: out of memory (T = %d)", n_steps);
    s->beta = block;
    s->alpha_bar = block + n_steps;
    s->kind = kind;
    s->n_steps = n_steps;

    const double T = n_steps;
    if (kind == MDC_SCHED_LINEAR) {
        double b0 = 1e-4 * 1000.0 / T, b1 = 0.02 * 1000.0 / T;
        for (int i = 0; i < n_steps; i++)
            s->beta[i] = n_steps == 1 ? b0 : b0 + (b1 - b0) * i / (T - 1.0);
    } else {
        double (*f)(double) = kind == MDC_SCHED_COSINE ? cosine_f
                              : kind == MDC_SCHED_SQRT ? sqrt_f
                                                       : sigmoid_f;
        /* The ratio of consecutive alpha_bar' values; the normalisation by f(0) cancels in the
         * ratio but is kept so the quantity is literally the reference's alpha_bar'. */
        double f0 = f(0.0), prev = 1.0;
        for (int i = 0; i < n_steps; i++) {
            double next = f((i + 1) / T) / f0;
            double b = 1.0 - next / prev;
            s->beta[i] = b < 0.0 ? 0.0 : b > 0.999 ? 0.999 : b;
            prev = next;
        }
    }
    double ab = 1.0;
    for (int i = 0; i < n_steps; i++) {
        ab *= 1.0 - s->beta[i];
        s->alpha_bar[i] = ab;
        if (!(ab > 0.0) || !isfinite(s->beta[i])) {
            int bad = i;
            mdc_schedule_close(s);
            return mdc_error_set(err, MDC_ERANGE,
                                 "schedule: alpha_bar[%d] is not positive (T = %d too small?)",
                                 bad, n_steps);
        }
    }
    return MDC_OK;
}

void mdc_schedule_close(mdc_schedule_t *s) {
    if (!s) return;
    free(s->beta); /* alpha_bar lives in the same block */
    s->beta = s->alpha_bar = NULL;
    s->n_steps = 0;
}

static const char *const kind_names[] = {"cosine", "linear", "sigmoid", "sqrt"};

int mdc_schedule_kind_parse(const char *name) {
    if (!name) return -1;
    for (int i = 0; i < 4; i++)
        if (strcmp(name, kind_names[i]) == 0) return i;
    return -1;
}

const char *mdc_schedule_kind_name(int kind) {
    return kind >= 0 && kind < 4 ? kind_names[kind] : "unknown";
}

/* ------------------------------------------------------------------ DDIM grid */

/* HumanMAC: tau = range(0, T, T // steps) + 1 and tau_prev = [0, tau[:-1]]. That is right only
 * when steps divides T: otherwise range() yields more than `steps` values, the loop uses the
 * first `steps` of them and never starts from high noise. We generalise with
 *   steps <  T:  tau[i] = 1 + floor(i * T / steps),  tau_prev[i] = tau[i-1],  tau_prev[0] = 0
 * which equals HumanMAC's grid whenever steps divides T, stays inside [1, T-1] (the stride is
 * > 1) and is strictly increasing. steps == T cannot fit T distinct values into [1, T-1], so
 *   steps == T:  tau[i] = i,  tau_prev[i] = i - 1,  tau_prev[0] = -1
 * where -1 stands for the clean signal (alpha_bar = 1): the DDPM grid, so DDIM with eta = 1 and
 * steps = T is exactly ancestral DDPM. */
int mdc_ddim_timesteps_front(int n_steps, int steps, int k, int level, int *tau, int *tau_prev) {
    int rc = mdc_ddim_timesteps(n_steps, steps, tau, tau_prev);
    if (rc < 0 || k < 1 || k >= steps || steps == n_steps) return rc;
    const int top = tau[steps - 1], m = steps - k;
    /* lower part: m distinct levels 1 .. < level; upper part: k levels level .. top */
    int lo = m + 1, hi = k > 1 ? top - (k - 1) : top;
    if (level < lo) level = lo;
    if (level > hi) level = hi;
    if (lo > hi) return rc; /* cannot: even steps */
    for (int i = 0; i < m; i++) tau[i] = 1 + (int) ((int64_t) i * (level - 1) / m);
    if (k == 1)
        tau[m] = top;
    else
        for (int i = m; i < steps; i++)
            tau[i] = level + (int) ((int64_t) (i - m) * (top - level) / (k - 1));
    for (int i = 0; i < steps; i++) tau_prev[i] = i == 0 ? 0 : tau[i - 1];
    return MDC_OK;
}

int mdc_ddim_timesteps(int n_steps, int steps, int *tau, int *tau_prev) {
    if (n_steps < 1 || steps < 1 || steps > n_steps || !tau || !tau_prev) return MDC_EINVAL;
    for (int i = 0; i < steps; i++) {
        if (steps == n_steps)
            tau[i] = i;
        else
            tau[i] = 1 + (int) ((int64_t) i * n_steps / steps);
        tau_prev[i] = i == 0 ? (steps == n_steps ? -1 : 0) : tau[i - 1];
    }
    return MDC_OK;
}
