/* Tests core/diffusion.c: padding, the completion mix, DDIM/DDPM jobs against an independent
 * double-precision re-implementation, oracle denoisers, noise order, seeds, validation, and
 * the batched driver on a tiny real model. The fake denoisers go through the job API, so only
 * the last test needs core/model.c. */
#include "diffusion.h"
#include "transition.h"
#include "testutil.h"

#include <math.h>
#include <stdint.h>

/* Internal of core/diffusion.c (not in the public header): the time-domain mix. */
void mdc__completion_mix(const mdc_dct_t *dct, size_t n_feat, const float *mask, const float *k,
                         float *x, float *k_time, float *x_time);

/* ------------------------------------------------------------------ helpers */

typedef void (*denoise_fn)(void *u, const float *x, int t, const float *cond, float *eps, size_t n);

/* Drives one job to the end with a fake denoiser. */
static int run_job(mdc_job_t *job, denoise_fn f, void *u, size_t n) {
    float *eps = malloc(n * sizeof(float));
    int rc = 0;
    while (!mdc_job_done(job)) {
        f(u, mdc_job_x(job), mdc_job_timestep(job), mdc_job_cond(job), eps, n);
        if ((rc = mdc_job_step(job, eps)) < 0) break;
    }
    free(eps);
    return rc;
}

/* A smooth, mildly non-linear denoiser that depends on x, t and the condition. With a
 * schedule in u it behaves like a trained network (the exact noise estimate for data
 * N(0, 0.25), see gauss_denoiser, plus non-linear terms), so magnitudes stay realistic. */
static void fake_denoiser(void *u, const float *x, int t, const float *cond, float *eps, size_t n) {
    const mdc_schedule_t *s = u;
    double a = s ? s->alpha_bar[t] : 0.0, c = s ? sqrt(1 - a) / (0.25 * a + 1 - a) : 0.0;
    for (size_t e = 0; e < n; e++)
        eps[e] = (float) (c * x[e] + (s ? 0.1 : 0.8) * tanh(x[e]) +
                          0.05 * sin(0.013 * t + 0.7 * e) + (cond ? 0.01 * cond[e] : 0.0));
}

/* Records every noise request (size, values) and serves values from its own generator. */
typedef struct {
    mdc_rng_t rng;
    int n_calls;
    size_t sizes[4096];
    float *vals;
    size_t n_vals, cap;
    int fail_at; /* call index that fails with MDC_EIO, or -1 */
} rec_t;

static void rec_init(rec_t *r, uint64_t seed) {
    memset(r, 0, sizeof *r);
    mdc_rng_seed(&r->rng, seed);
    r->fail_at = -1;
}

static int rec_noise(void *u, float *out, size_t n) {
    rec_t *r = u;
    if (r->n_calls == r->fail_at) return MDC_EIO;
    if (r->n_calls < 4096) r->sizes[r->n_calls] = n;
    r->n_calls++;
    mdc_rng_normal_fill(&r->rng, out, n);
    if (r->n_vals + n > r->cap) {
        r->cap = (r->n_vals + n) * 2;
        r->vals = realloc(r->vals, r->cap * sizeof(float));
    }
    memcpy(r->vals + r->n_vals, out, n * sizeof(float));
    r->n_vals += n;
    return 0;
}

static double max_abs_diff_f(const float *a, const float *b, size_t n) {
    double w = 0;
    for (size_t i = 0; i < n; i++) w = fmax(w, fabs((double) a[i] - b[i]));
    return w;
}

/* ------------------------------------------------------------------ the reference */

/* An independent, naive double-precision sampler written from reference §4 and the noise
 * order documented in diffusion.c; DDPM uses the x0-form of the posterior mean, a different
 * formula from the library's eps-form. padded (W, F) is the padded known signal. Returns the
 * number of noise values consumed. */
typedef struct {
    const mdc_schedule_t *s;
    int W, K, F;
    int sampler, steps;
    double eta;
    int complete, use_cond;
    const float *mask, *relax; /* (W, F); relax may be NULL */
    int relax_steps;
    const float *padded; /* (W, F) */
} ref_cfg_t;

static size_t ref_sample(const ref_cfg_t *c, const float *noise, denoise_fn f, void *u,
                         double *x_out) {
    const int W = c->W, K = c->K, F = c->F, T = c->s->n_steps;
    const size_t nk = (size_t) K * F, nw = (size_t) W * F;
    double *D = malloc((size_t) K * W * sizeof(double));
    for (int k = 0; k < K; k++)
        for (int i = 0; i < W; i++) D[k * W + i] = mdc_dct_coef(W, k, i);
    double *kd = calloc(nk, sizeof(double)), *x = calloc(nk, sizeof(double));
    double *kk = calloc(nk, sizeof(double)), *m = calloc(nw, sizeof(double));
    float *xf = malloc(nk * sizeof(float)), *eps = malloc(nk * sizeof(float));
    float *condf = malloc(nk * sizeof(float));
    for (int k = 0; k < K; k++)
        for (int ff = 0; ff < F; ff++) {
            double a = 0;
            for (int i = 0; i < W; i++) a += D[k * W + i] * c->padded[i * F + ff];
            kd[k * F + ff] = a;
            condf[k * F + ff] = (float) a;
        }
    size_t used = 0;
    for (size_t e = 0; e < nk; e++) x[e] = noise[used++];
    int total = c->sampler == MDC_SAMPLER_DDPM ? T : c->steps;
    for (int i = total - 1; i >= 0; i--) {
        int t, tp;
        if (c->sampler == MDC_SAMPLER_DDPM || total == T) {
            t = i, tp = i - 1;
        } else {
            t = 1 + (int) ((long long) i * T / total);
            tp = i == 0 ? 0 : 1 + (int) ((long long) (i - 1) * T / total);
        }
        double at = c->s->alpha_bar[t], ap = tp >= 0 ? c->s->alpha_bar[tp] : 1.0;
        for (size_t e = 0; e < nk; e++) xf[e] = (float) x[e];
        f(u, xf, t, c->use_cond ? condf : NULL, eps, nk);
        if (c->sampler == MDC_SAMPLER_DDIM) {
            double sig = tp >= 0 ? c->eta * sqrt((1 - ap) / (1 - at)) * sqrt(1 - at / ap) : 0;
            int draw_z = c->eta > 0 && tp >= 0;
            const float *z = noise + used;
            if (draw_z) used += nk;
            for (size_t e = 0; e < nk; e++) {
                double x0 = (xf[e] - sqrt(1 - at) * eps[e]) / sqrt(at);
                x[e] = sqrt(ap) * x0 + sqrt(fmax(0, 1 - ap - sig * sig)) * eps[e] +
                       (draw_z ? sig * z[e] : 0);
            }
        } else {
            double beta = c->s->beta[t];
            const float *z = noise + used;
            if (tp >= 0) used += nk;
            for (size_t e = 0; e < nk; e++) {
                double x0 = (xf[e] - sqrt(1 - at) * eps[e]) / sqrt(at);
                double mean =
                    sqrt(ap) * beta / (1 - at) * x0 + sqrt(1 - beta) * (1 - ap) / (1 - at) * xf[e];
                x[e] = mean + (tp >= 0 ? sqrt(beta * (1 - ap) / (1 - at)) * z[e] : 0);
            }
        }
        if (c->complete) {
            for (size_t e = 0; e < nk; e++)
                kk[e] = tp >= 0 ? sqrt(ap) * kd[e] + sqrt(1 - ap) * noise[used + e] : kd[e];
            if (tp >= 0) used += nk;
            int relaxed = c->relax && i < c->relax_steps;
            for (int w = 0; w < W; w++)
                for (int ff = 0; ff < F; ff++) {
                    double kt = 0, xt = 0;
                    for (int k = 0; k < K; k++) {
                        kt += D[k * W + w] * kk[k * F + ff];
                        xt += D[k * W + w] * x[k * F + ff];
                    }
                    double mk = c->mask[w * F + ff];
                    if (relaxed) mk *= 1.0 - c->relax[w * F + ff];
                    m[w * F + ff] = mk * kt + (1 - mk) * xt;
                }
            for (int k = 0; k < K; k++)
                for (int ff = 0; ff < F; ff++) {
                    double a = 0;
                    for (int w = 0; w < W; w++) a += D[k * W + w] * m[w * F + ff];
                    x[k * F + ff] = a;
                }
        }
    }
    memcpy(x_out, x, nk * sizeof(double));
    free(D), free(kd), free(x), free(kk), free(m), free(xf), free(eps), free(condf);
    return used;
}

/* A test task: clip A's tail, a gap, clip B's head, smooth signals plus a little detail. */
static void make_task(mdc_task_t *task, int W, int F, int K, int n_head, int n_tail) {
    T_CHECK(mdc_task_init(task, W, F, K) == 0, "task init");
    float *vals = malloc((size_t) W * F * sizeof(float));
    for (int i = 0; i < W; i++)
        for (int f = 0; f < F; f++)
            vals[i * F + f] = (float) (0.5 * sin(0.11 * i + f) + 0.1 * f + 0.02 * cos(1.9 * i));
    mdc_task_set_frames(task, 0, n_head, vals);
    mdc_task_set_frames(task, W - n_tail, n_tail, vals + (size_t) (W - n_tail) * F);
    free(vals);
}

/* ------------------------------------------------------------------ padding */

static void test_padding_hand_made(void) {
    /* W = 10, F = 3. Column 0: known frames {2, 3, 7} = 10, 20, 30. Column 1: nothing known
     * (garbage in known must not leak). Column 2: known frames {0, 9} = 1, 5. */
    mdc_task_t task;
    T_CHECK(mdc_task_init(&task, 10, 3, 4) == 0, "init");
    for (int i = 0; i < 30; i++) task.known[i] = 99.0f;
    task.known[2 * 3] = 10, task.known[3 * 3] = 20, task.known[7 * 3] = 30;
    task.mask[2 * 3] = task.mask[3 * 3] = task.mask[7 * 3] = 1;
    task.known[0 * 3 + 2] = 1, task.known[9 * 3 + 2] = 5;
    task.mask[0 * 3 + 2] = task.mask[9 * 3 + 2] = 1;
    static const float want0[5][10] = {
        {0, 0, 10, 20, 0, 0, 0, 30, 0, 0},              /* zero */
        {20, 30, 10, 20, 30, 10, 20, 30, 10, 20},       /* repeat, period 3 from frame 2 */
        {10, 10, 10, 20, 20, 20, 20, 30, 30, 30},       /* last */
        {10, 10, 10, 20, 20, 20, 30, 30, 30, 30},       /* both: frame 5 ties -> earlier */
        {10, 10, 10, 20, 22.5f, 25, 27.5f, 30, 30, 30}, /* linear, held outside */
    };
    static const float want2[5][10] = {
        {1, 0, 0, 0, 0, 0, 0, 0, 0, 5},
        {1, 5, 1, 5, 1, 5, 1, 5, 1, 5},
        {1, 1, 1, 1, 1, 1, 1, 1, 1, 5},
        {1, 1, 1, 1, 1, 5, 5, 5, 5, 5},
        {1, 1 + 4.f / 9, 1 + 8.f / 9, 1 + 12.f / 9, 1 + 16.f / 9, 1 + 20.f / 9, 1 + 24.f / 9,
         1 + 28.f / 9, 1 + 32.f / 9, 5},
    };
    float out[30];
    for (int p = 0; p < 5; p++) {
        task.pad = p;
        T_CHECK(mdc_task_padded(&task, out) == 0, "padded %s", mdc_pad_name(p));
        double worst = 0;
        for (int i = 0; i < 10; i++) {
            worst = fmax(worst, fabs(out[i * 3] - want0[p][i]));
            worst = fmax(worst, fabs(out[i * 3 + 1]));
            worst = fmax(worst, fabs(out[i * 3 + 2] - want2[p][i]));
        }
        printf("  %-6s col0 = [", mdc_pad_name(p));
        for (int i = 0; i < 10; i++) printf("%s%g", i ? " " : "", out[i * 3]);
        printf("]  worst diff %.2g\n", worst);
        T_CHECK(worst < 1e-6, "%s: worst %g", mdc_pad_name(p), worst);
    }
    mdc_task_close(&task);
}

static void test_padding_reference_layouts(void) {
    /* HumanMAC (25 known, 100 padded): LastFrame index list [0..24, 24, ...] and Repeat
     * i mod 25. MDC-Net (20 | 90 gap | 15): frames 20..64 take frame 19, 65..109 frame 110. */
    mdc_task_t task;
    const int W = 125;
    float vals[125], out[125];
    for (int i = 0; i < W; i++) vals[i] = (float) (i * i % 97) + 0.5f;
    T_CHECK(mdc_task_init(&task, W, 1, 20) == 0, "init");
    mdc_task_set_frames(&task, 0, 25, vals);
    int bad = 0;
    task.pad = MDC_PAD_LAST_FRAME;
    mdc_task_padded(&task, out);
    for (int i = 0; i < W; i++) bad += out[i] != vals[i < 25 ? i : 24];
    task.pad = MDC_PAD_REPEAT;
    mdc_task_padded(&task, out);
    for (int i = 0; i < W; i++) bad += out[i] != vals[i % 25];
    T_CHECK(bad == 0, "HumanMAC layouts: %d frames differ", bad);
    mdc_task_close(&task);

    T_CHECK(mdc_task_init(&task, W, 1, 20) == 0, "init");
    mdc_task_set_frames(&task, 0, 20, vals);
    mdc_task_set_frames(&task, 110, 15, vals + 110);
    T_CHECK(task.pad == MDC_PAD_BOTH_ENDS, "default pad is both ends");
    mdc_task_padded(&task, out);
    bad = 0;
    for (int i = 0; i < W; i++) {
        float want = i < 20 ? vals[i] : i < 65 ? vals[19] : i < 110 ? vals[110] : vals[i];
        bad += out[i] != want;
    }
    T_CHECK(bad == 0, "MDC-Net generate_pad layout: %d frames differ", bad);
    printf("  HumanMAC LastFrame/Repeat and MDC-Net both-ends layouts reproduced exactly\n");
    mdc_task_close(&task);
}

static void test_task_columns(void) {
    /* set_columns copies columns [col, col+n) of a whole (W, F) window and marks them known
     * for every frame; set_frames marks whole frames. */
    mdc_task_t task;
    float win[6 * 4];
    for (int i = 0; i < 24; i++) win[i] = (float) i;
    T_CHECK(mdc_task_init(&task, 6, 4, 3) == 0, "init");
    T_CHECK(mdc_task_set_columns(&task, 1, 2, win) == 0, "set columns");
    int bad = 0;
    for (int i = 0; i < 6; i++)
        for (int f = 0; f < 4; f++) {
            int in = f == 1 || f == 2;
            bad += task.mask[i * 4 + f] != (in ? 1.0f : 0.0f);
            bad += task.known[i * 4 + f] != (in ? win[i * 4 + f] : 0.0f);
        }
    T_CHECK(bad == 0, "%d entries wrong", bad);
    T_CHECK(mdc_task_set_columns(&task, 3, 2, win) == MDC_ERANGE, "columns past F");
    T_CHECK(mdc_task_set_frames(&task, 5, 2, win) == MDC_ERANGE, "frames past W");
    T_CHECK(mdc_task_set_frames(&task, -1, 1, win) == MDC_ERANGE, "negative first");
    T_CHECK(mdc_task_set_frames(&task, 4, 2, win) == 0, "last two frames");
    T_CHECK(task.mask[5 * 4 + 0] == 1.0f && task.known[5 * 4 + 3] == win[7], "frame values");
    mdc_task_close(&task);
    T_CHECK(mdc_task_init(&task, 5, 2, 6) == MDC_EINVAL, "K > W accepted");
    T_CHECK(mdc_pad_parse("both") == MDC_PAD_BOTH_ENDS && mdc_pad_parse("linear") == 4 &&
                mdc_pad_parse("zero") == 0 && mdc_pad_parse("repeat") == 1 &&
                mdc_pad_parse("last") == 2 && mdc_pad_parse("nope") == -1,
            "pad names");
}

/* ------------------------------------------------------------------ the mix */

static void test_completion_mix(void) {
    const int W = 40, K = 12, F = 5;
    const size_t nk = (size_t) K * F, nw = (size_t) W * F;
    mdc_dct_t dct;
    T_CHECK(mdc_dct_init(&dct, W, K) == 0, "dct");
    mdc_rng_t r;
    mdc_rng_seed(&r, 3);
    float k[12 * 5], x[12 * 5], x_in[12 * 5], mask[40 * 5], kt[40 * 5], xt[40 * 5];
    mdc_rng_normal_fill(&r, k, nk);
    mdc_rng_normal_fill(&r, x, nk);
    memcpy(x_in, x, sizeof x);
    /* frames 0..9 and 35..39 known everywhere, column 3 known throughout, one soft entry */
    for (int i = 0; i < W; i++)
        for (int f = 0; f < F; f++) mask[i * F + f] = (i < 10 || i >= 35 || f == 3) ? 1.0f : 0.0f;
    mask[20 * F + 1] = 0.25f;
    mdc__completion_mix(&dct, F, mask, k, x, kt, xt);
    /* Before projection: known entries are exactly D^T k, unknown entries exactly D^T x. */
    double worst_t = 0, worst_x = 0;
    double *m = malloc(nw * sizeof(double));
    for (int i = 0; i < W; i++)
        for (int f = 0; f < F; f++) {
            double a = 0, b = 0;
            for (int q = 0; q < K; q++) {
                a += mdc_dct_coef(W, q, i) * k[q * F + f];
                b += mdc_dct_coef(W, q, i) * x_in[q * F + f];
            }
            double mk = mask[i * F + f];
            m[i * F + f] = mk * a + (1 - mk) * b;
            worst_t = fmax(worst_t, fabs(xt[i * F + f] - m[i * F + f]));
        }
    for (int q = 0; q < K; q++)
        for (int f = 0; f < F; f++) {
            double a = 0;
            for (int i = 0; i < W; i++) a += mdc_dct_coef(W, q, i) * m[i * F + f];
            worst_x = fmax(worst_x, fabs(x[q * F + f] - a));
        }
    printf("  mix: time domain worst %.3g, projected worst %.3g (tol 1e-5)\n", worst_t, worst_x);
    T_CHECK(worst_t < 1e-5 && worst_x < 1e-5, "mix %g %g", worst_t, worst_x);
    /* Mask 0 leaves x as it was (D D^T = I_K); k == x gives k whatever the mask. */
    float zero[40 * 5] = {0};
    memcpy(x, x_in, sizeof x);
    mdc__completion_mix(&dct, F, zero, k, x, kt, xt);
    double w0 = max_abs_diff_f(x, x_in, nk);
    memcpy(x, k, sizeof x);
    mdc__completion_mix(&dct, F, mask, k, x, kt, xt);
    double w1 = max_abs_diff_f(x, k, nk);
    printf("  mask 0 keeps x: %.3g; k == x keeps k: %.3g\n", w0, w1);
    T_CHECK(w0 < 1e-5 && w1 < 1e-5, "identities %g %g", w0, w1);
    free(m);
    mdc_dct_close(&dct);
}

/* ------------------------------------------------------------------ replay vs reference */

static void replay_case(const char *name, int T, int sampler, int steps, double eta, int complete,
                        int use_cond, int relax_steps, int pad) {
    const int W = 24, K = 8, F = 3;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_dct_t dct;
    T_CHECK(mdc_schedule_init(&s, MDC_SCHED_COSINE, T, NULL) == 0, "schedule");
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 6, 4);
    task.pad = pad;
    task.use_cond = use_cond;
    task.mask[12 * F + 1] = 1.0f; /* an isolated known entry in the gap */
    task.known[12 * F + 1] = 0.3f;
    if (relax_steps) {
        task.relax = calloc((size_t) W * F, sizeof(float));
        for (int i = W - 4; i < W; i++)
            for (int f = 0; f < F; f++) task.relax[i * F + f] = 1.0f;
    }
    rec_t rec;
    rec_init(&rec, 11);
    mdc_sample_params_t sp = mdc_sample_default_params();
    sp.sampler = sampler, sp.steps = steps, sp.eta = eta, sp.complete = complete;
    sp.relax_steps = relax_steps, sp.noise = rec_noise, sp.noise_user = &rec;
    mdc_job_t *job = NULL;
    mdc_error_t err = {0};
    int rc = mdc_job_new(&s, &dct, &task, &sp, &job, &err);
    T_CHECK(rc == 0, "%s: job_new: %s", name, err.msg);
    if (rc == 0) {
        T_CHECK(run_job(job, fake_denoiser, &s, nk) == 0, "%s: run", name);
        float padded[24 * 3];
        mdc_task_padded(&task, padded);
        ref_cfg_t c = {&s,       W,        K,         F,          sampler,     steps, eta,
                       complete, use_cond, task.mask, task.relax, relax_steps, padded};
        double xr[8 * 3];
        size_t used = ref_sample(&c, rec.vals, fake_denoiser, &s, xr);
        double worst = 0, scale = 0;
        const float *x = mdc_job_x(job);
        for (size_t e = 0; e < nk; e++) {
            worst = fmax(worst, fabs(x[e] - xr[e]));
            scale = fmax(scale, fabs(xr[e]));
        }
        printf("  %-28s %4d noise calls, %6zu values (reference used %6zu): worst %.3g "
               "(|x| <= %.2f)\n",
               name, rec.n_calls, rec.n_vals, used, worst, scale);
        T_CHECK(used == rec.n_vals, "%s: draws %zu vs reference %zu", name, rec.n_vals, used);
        T_CHECK(worst <= 2e-5 * fmax(1.0, scale), "%s: worst %g", name, worst);
    }
    mdc_job_free(job);
    free(rec.vals);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

static void test_replay_against_reference(void) {
    replay_case("ddim 10 eta0 complete", 1000, MDC_SAMPLER_DDIM, 10, 0.0, 1, 1, 0,
                MDC_PAD_BOTH_ENDS);
    replay_case("ddim 100 eta0 complete", 1000, MDC_SAMPLER_DDIM, 100, 0.0, 1, 1, 0,
                MDC_PAD_LINEAR);
    replay_case("ddim 37 eta0.5 relax 5", 1000, MDC_SAMPLER_DDIM, 37, 0.5, 1, 0, 5,
                MDC_PAD_LAST_FRAME);
    replay_case("ddim 13 eta1 no complete", 1000, MDC_SAMPLER_DDIM, 13, 1.0, 0, 1, 0, MDC_PAD_ZERO);
    replay_case("ddim T=50 all steps eta0.3", 50, MDC_SAMPLER_DDIM, 50, 0.3, 1, 1, 0,
                MDC_PAD_REPEAT);
    replay_case("ddpm T=60 complete relax", 60, MDC_SAMPLER_DDPM, 0, 0.0, 1, 1, 7,
                MDC_PAD_BOTH_ENDS);
    replay_case("ddpm T=40 plain", 40, MDC_SAMPLER_DDPM, 0, 0.0, 0, 0, 0, MDC_PAD_BOTH_ENDS);
}

/* ------------------------------------------------------------------ oracle */

typedef struct {
    const mdc_schedule_t *s;
    const float *x0;
} oracle_t;

/* The exact eps that maps x_t to x0: eps = (x - sqrt(a_t) x0) / sqrt(1 - a_t). */
static void oracle_denoiser(void *u, const float *x, int t, const float *cond, float *eps,
                            size_t n) {
    const oracle_t *o = u;
    double a = o->s->alpha_bar[t];
    for (size_t e = 0; e < n; e++) eps[e] = (float) ((x[e] - sqrt(a) * o->x0[e]) / sqrt(1 - a));
}

static void test_oracle_ddim(void) {
    /* With the oracle, every x0-hat is x0 and eps-hat stays eps0 = (x_T - sqrt(a_T) x0) /
     * sqrt(1 - a_T), so DDIM eta = 0 ends at sqrt(a_last) x0 + sqrt(1 - a_last) eps0 with
     * a_last = alpha_bar[0] = 0.99996 (HumanMAC's grid), or exactly x0 when steps = T (the
     * grid ends at the clean level). */
    const int W = 20, K = 10, F = 4;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    mdc_task_init(&task, W, F, K);
    float x0[10 * 4], xT[10 * 4];
    for (size_t e = 0; e < nk; e++) x0[e] = (float) (1.5 * sin(0.37 * e) + 0.2);
    oracle_t o = {&s, x0};
    int counts[] = {1, 7, 10, 100, 333, 1000};
    double etas[] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int c = 0; c < 7; c++) {
        int steps = c < 6 ? counts[c] : 1000;
        double eta = c < 6 ? etas[c] : 0.8; /* last case: eta > 0 with steps = T */
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.steps = steps, sp.eta = eta, sp.complete = 0, sp.seed = 100 + c;
        mdc_job_t *job;
        T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
        memcpy(xT, mdc_job_x(job), sizeof xT);
        int t_first = mdc_job_timestep(job);
        T_CHECK(run_job(job, oracle_denoiser, &o, nk) == 0, "run");
        int tau[1000], prev[1000];
        mdc_ddim_timesteps(1000, steps, tau, prev);
        double a_T = s.alpha_bar[t_first], a_l = prev[0] >= 0 ? s.alpha_bar[prev[0]] : 1.0;
        T_CHECK(t_first == tau[steps - 1], "first t %d", t_first);
        double worst = 0, dev = 0;
        const float *x = mdc_job_x(job);
        for (size_t e = 0; e < nk; e++) {
            double eps0 = (xT[e] - sqrt(a_T) * x0[e]) / sqrt(1 - a_T);
            double want = sqrt(a_l) * x0[e] + (eta == 0.0 ? sqrt(1 - a_l) * eps0 : 0.0);
            worst = fmax(worst, fabs(x[e] - want));
            dev = fmax(dev, fabs(x[e] - x0[e]));
        }
        printf("  steps %4d eta %.1f: |x - expected| = %.3g, |x - x0| = %.3g\n", steps, eta, worst,
               dev);
        T_CHECK(worst < 1e-4, "steps %d: worst %g", steps, worst);
        if (steps == 1000) T_CHECK(dev < 1e-4, "steps = T must land on x0: %g", dev);
        mdc_job_free(job);
    }
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ full mask */

static void random_denoiser(void *u, const float *x, int t, const float *cond, float *eps,
                            size_t n) {
    mdc_rng_normal_fill((mdc_rng_t *) u, eps, n);
}

static void test_full_mask_lowpass(void) {
    /* Every entry known: after the last step x = D D^T k = k = sqrt(a0) D known +
     * sqrt(1 - a0) eps'_last, whatever the network said. In the time domain the deviation
     * from the low-pass projection P known (P = D^T D) is
     *   (sqrt(a0) - 1) P known + sqrt(1 - a0) D^T eps',
     * each entry's noise term ~ N(0, (1 - a0) P_ii). We check the exact formula, a 6-sigma
     * bound, and the RMS against sqrt((1 - a0) K / W). With steps = T the last level is clean
     * and the result is P known itself. */
    const int W = 30, K = 10, F = 4;
    const size_t nk = (size_t) K * F, nw = (size_t) W * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    mdc_task_init(&task, W, F, K);
    float *vals = malloc(nw * sizeof(float));
    for (int i = 0; i < W; i++)
        for (int f = 0; f < F; f++)
            vals[i * F + f] = (float) (sin(0.2 * i + f) + 0.3 * ((i + f) % 2)); /* + Nyquist */
    mdc_task_set_frames(&task, 0, W, vals);
    double a0 = s.alpha_bar[0];
    double P[30 * 4], Pii_max = 0;
    for (int i = 0; i < W; i++) {
        double pii = 0;
        for (int q = 0; q < K; q++) pii += mdc_dct_coef(W, q, i) * mdc_dct_coef(W, q, i);
        Pii_max = fmax(Pii_max, pii);
        for (int f = 0; f < F; f++) {
            double a = 0;
            for (int j = 0; j < W; j++) {
                double pij = 0;
                for (int q = 0; q < K; q++) pij += mdc_dct_coef(W, q, i) * mdc_dct_coef(W, q, j);
                a += pij * vals[j * F + f];
            }
            P[i * F + f] = a;
        }
    }
    double Pmax = 0, lost = 0;
    for (size_t e = 0; e < nw; e++) {
        Pmax = fmax(Pmax, fabs(P[e]));
        lost = fmax(lost, fabs(P[e] - vals[e]));
    }
    mdc_rng_t den;
    mdc_rng_seed(&den, 77);
    for (int pass = 0; pass < 2; pass++) {
        int steps = pass == 0 ? 100 : 1000;
        rec_t rec;
        rec_init(&rec, 5);
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.steps = steps, sp.noise = rec_noise, sp.noise_user = &rec;
        mdc_job_t *job;
        T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
        T_CHECK(run_job(job, random_denoiser, &den, nk) == 0, "run");
        float out[30 * 4], Xk[10 * 4];
        mdc_job_result(job, out);
        mdc_dct_forward(&dct, Xk, vals, F);
        const float *x = mdc_job_x(job);
        double worst_exact = 0, dev = 0, ss = 0;
        const float *last = rec.vals + rec.n_vals - nk; /* eps' of the last step */
        for (size_t e = 0; e < nk; e++) {
            double want = pass == 0 ? sqrt(a0) * Xk[e] + sqrt(1 - a0) * last[e] : Xk[e];
            worst_exact = fmax(worst_exact, fabs(x[e] - want));
        }
        for (size_t e = 0; e < nw; e++) {
            dev = fmax(dev, fabs(out[e] - P[e]));
            ss += (out[e] - P[e]) * (out[e] - P[e]);
        }
        double rms = sqrt(ss / nw);
        if (pass == 0) {
            double bound = (1 - sqrt(a0)) * Pmax + 6 * sqrt(1 - a0) * sqrt(Pii_max);
            double rms_want = sqrt((1 - a0) * K / (double) W);
            printf("  steps 100: x vs sqrt(a0) D known + sqrt(1-a0) eps': %.3g; |out - P known| "
                   "max %.3g (bound %.3g), rms %.3g (expected %.3g); |P known - known| = %.3g\n",
                   worst_exact, dev, bound, rms, rms_want, lost);
            T_CHECK(worst_exact < 1e-5, "exact %g", worst_exact);
            T_CHECK(dev <= bound, "deviation %g > bound %g", dev, bound);
            T_CHECK(rms > 0.5 * rms_want && rms < 1.5 * rms_want, "rms %g vs %g", rms, rms_want);
        } else {
            printf("  steps = T (clean last level): |out - P known| = %.3g\n", dev);
            T_CHECK(worst_exact < 1e-5 && dev < 1e-5, "steps = T: %g %g", worst_exact, dev);
        }
        T_CHECK(lost > 0.1, "test signal should not be band-limited (%g)", lost);
        mdc_job_free(job);
        free(rec.vals);
    }
    free(vals);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ noise order */

static void order_case(const char *name, int T, int sampler, int steps, double eta, int complete,
                       int want_calls) {
    const int W = 16, K = 6, F = 2;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, T, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 4, 3);
    rec_t rec;
    rec_init(&rec, 1);
    mdc_sample_params_t sp = mdc_sample_default_params();
    sp.sampler = sampler, sp.steps = steps, sp.eta = eta, sp.complete = complete;
    sp.noise = rec_noise, sp.noise_user = &rec;
    mdc_job_t *job;
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
    T_CHECK(rec.n_calls == 1 && rec.sizes[0] == (size_t) K * F, "%s: initial x draw", name);
    run_job(job, fake_denoiser, NULL, (size_t) K * F);
    int bad = 0;
    for (int c = 0; c < rec.n_calls && c < 4096; c++) bad += rec.sizes[c] != (size_t) K * F;
    printf("  %-32s %4d calls of K*F = %d values (want %d)\n", name, rec.n_calls, K * F,
           want_calls);
    T_CHECK(rec.n_calls == want_calls && bad == 0, "%s: %d calls, %d bad sizes", name, rec.n_calls,
            bad);
    mdc_job_free(job);
    free(rec.vals);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

static void test_noise_order(void) {
    order_case("ddim 5 eta0 complete", 1000, MDC_SAMPLER_DDIM, 5, 0.0, 1, 1 + 5);
    order_case("ddim 5 eta0.5 complete", 1000, MDC_SAMPLER_DDIM, 5, 0.5, 1, 1 + 2 * 5);
    order_case("ddim 5 eta0 plain", 1000, MDC_SAMPLER_DDIM, 5, 0.0, 0, 1);
    order_case("ddim 5 eta0.5 plain", 1000, MDC_SAMPLER_DDIM, 5, 0.5, 0, 1 + 5);
    order_case("ddim T=20 steps=T eta0.5 complete", 20, MDC_SAMPLER_DDIM, 20, 0.5, 1, 1 + 2 * 19);
    order_case("ddpm T=20 complete", 20, MDC_SAMPLER_DDPM, 0, 0.0, 1, 1 + 2 * 19);
    order_case("ddpm T=20 plain", 20, MDC_SAMPLER_DDPM, 0, 0.0, 0, 1 + 19);

    /* z before eps' within a step: swap them and the replay no longer agrees (the replay
     * test above already matches with z first); here check a failing source instead. */
    const int W = 16, K = 6, F = 2;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 4, 3);
    rec_t rec;
    rec_init(&rec, 1);
    rec.fail_at = 0;
    mdc_sample_params_t sp = mdc_sample_default_params();
    sp.steps = 5, sp.noise = rec_noise, sp.noise_user = &rec;
    mdc_job_t *job = (mdc_job_t *) &rec;
    mdc_error_t err = {0};
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, &err) == MDC_EIO && job == NULL,
            "failing source at job_new");
    printf("  failing noise source: %s\n", err.msg);
    rec_init(&rec, 1);
    rec.fail_at = 3; /* initial, step 1 eps', step 2 eps', then fails at step 3 */
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, &err) == 0, "job");
    int rc = run_job(job, fake_denoiser, NULL, (size_t) K * F);
    T_CHECK(rc == MDC_EIO, "failing source mid-run gave %d", rc);
    T_CHECK(mdc_job_steps_done(job) == 2 && mdc_job_done(job), "done %d", mdc_job_steps_done(job));
    float eps[12] = {0};
    T_CHECK(mdc_job_step(job, eps) == MDC_EIO, "a failed job keeps failing");
    mdc_job_free(job);
    free(rec.vals);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ seeds */

static void test_seeds(void) {
    const int W = 24, K = 8, F = 3;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 6, 4);
    float out[3][24 * 3];
    uint64_t seeds[3] = {42, 42, 43};
    for (int r = 0; r < 3; r++) {
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.steps = 20, sp.eta = 0.4, sp.seed = seeds[r];
        mdc_job_t *job;
        T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
        run_job(job, fake_denoiser, NULL, nk);
        mdc_job_result(job, out[r]);
        mdc_job_free(job);
    }
    double d = max_abs_diff_f(out[0], out[2], (size_t) W * F);
    printf("  seed 42 twice: %s; seed 42 vs 43: max diff %.3g\n",
           memcmp(out[0], out[1], sizeof out[0]) == 0 ? "identical bits" : "DIFFERENT", d);
    T_CHECK(memcmp(out[0], out[1], sizeof out[0]) == 0, "same seed, different bits");
    T_CHECK(d > 1e-3, "different seeds gave the same sample");
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ DDPM */

static void test_ddpm_equals_ddim_eta1_full_grid(void) {
    /* DDIM with eta = 1 over every timestep has sigma^2 = beta~_t and the same mean as DDPM's
     * posterior, and both draw in the same order: identical noise gives the same sample. */
    const int W = 12, K = 6, F = 2, T = 50;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, T, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 3, 2);
    float res[2][6 * 2];
    for (int r = 0; r < 2; r++) {
        rec_t rec;
        rec_init(&rec, 9);
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.sampler = r == 0 ? MDC_SAMPLER_DDPM : MDC_SAMPLER_DDIM;
        sp.steps = T, sp.eta = 1.0, sp.noise = rec_noise, sp.noise_user = &rec;
        mdc_job_t *job;
        T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
        T_CHECK(mdc_job_steps_total(job) == T, "total %d", mdc_job_steps_total(job));
        run_job(job, fake_denoiser, NULL, nk);
        memcpy(res[r], mdc_job_x(job), sizeof res[r]);
        mdc_job_free(job);
        free(rec.vals);
    }
    double d = max_abs_diff_f(res[0], res[1], nk);
    printf("  DDPM vs DDIM(eta 1, steps = T = %d): max diff %.3g (tol 1e-4)\n", T, d);
    T_CHECK(d < 1e-4, "diff %g", d);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

typedef struct {
    const mdc_schedule_t *s;
    double mu, s2;
} gauss_t;

/* Data x0 ~ N(mu, s2) per entry: x_t = sqrt(a) x0 + sqrt(1 - a) eps is Gaussian with mean
 * sqrt(a) mu and variance v = a s2 + 1 - a, and the MMSE noise estimate (what a perfect
 * network learns) is E[eps | x_t] = Cov(eps, x_t)/v (x_t - sqrt(a) mu) =
 * sqrt(1 - a) (x_t - sqrt(a) mu) / v. */
static void gauss_denoiser(void *u, const float *x, int t, const float *cond, float *eps,
                           size_t n) {
    const gauss_t *g = u;
    double a = g->s->alpha_bar[t], v = a * g->s2 + 1 - a;
    for (size_t e = 0; e < n; e++) eps[e] = (float) (sqrt(1 - a) * (x[e] - sqrt(a) * g->mu) / v);
}

/* Every step with gauss_denoiser is affine in x plus independent noise, x' = A x + b + sd z,
 * so the sample's mean and variance propagate exactly from x ~ N(0, 1): m' = A m + b,
 * v' = A^2 v + sd^2. The step maps below are written from the reference update rules. */
static void gauss_predict(const mdc_schedule_t *s, const gauss_t *g, int sampler, int steps,
                          double eta, double *mean, double *var) {
    const int T = s->n_steps, total = sampler == MDC_SAMPLER_DDPM ? T : steps;
    int *tau = malloc(T * sizeof(int)), *prev = malloc(T * sizeof(int));
    if (sampler == MDC_SAMPLER_DDPM)
        for (int i = 0; i < T; i++) tau[i] = i, prev[i] = i - 1;
    else
        mdc_ddim_timesteps(T, steps, tau, prev);
    double m = 0, v = 1;
    for (int i = total - 1; i >= 0; i--) {
        double at = s->alpha_bar[tau[i]], ap = prev[i] >= 0 ? s->alpha_bar[prev[i]] : 1.0;
        double c = sqrt(1 - at) / (at * g->s2 + 1 - at); /* eps = c x - c sqrt(at) mu */
        double e1 = c, e0 = -c * sqrt(at) * g->mu, A, b, n2;
        if (sampler == MDC_SAMPLER_DDPM) {
            double beta = s->beta[tau[i]];
            A = (1 - beta / sqrt(1 - at) * e1) / sqrt(1 - beta);
            b = -beta / sqrt(1 - at) * e0 / sqrt(1 - beta);
            n2 = prev[i] >= 0 ? beta * (1 - ap) / (1 - at) : 0;
        } else {
            n2 = prev[i] >= 0 ? eta * eta * (1 - ap) / (1 - at) * (1 - at / ap) : 0;
            double dir = sqrt(fmax(0, 1 - ap - n2));
            A = sqrt(ap) * (1 - sqrt(1 - at) * e1) / sqrt(at) + dir * e1;
            b = -sqrt(ap) * sqrt(1 - at) * e0 / sqrt(at) + dir * e0;
        }
        m = A * m + b;
        v = A * A * v + n2;
    }
    free(tau), free(prev);
    *mean = m, *var = v;
}

static void test_gaussian_data(void) {
    /* Samplers driven by the exact denoiser of a Gaussian data distribution N(mu, s2), per
     * entry. Two checks: (1) the empirical mean and variance over N = 6400 samples match the
     * exact moments of the sampler's affine-Gaussian chain (gauss_predict) within 5 standard
     * errors; (2) those exact moments are close to (mu, s2): the samplers' own bias at their
     * step counts: mean within 1%; variance within 1% (DDPM), 5% (DDIM 100 eta 0: it starts
     * at t = 991 from N(0, 1) instead of the true marginal, whose mean is sqrt(a) mu = 0.019,
     * and the deterministic flow carries that offset down) or 10% (DDIM 100 eta 1, which
     * under-disperses with coarse steps and a posterior-mean estimate). */
    const int W = 8, K = 8, F = 8, JOBS = 100;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    mdc_task_init(&task, W, F, K);
    gauss_t g = {&s, 1.5, 0.25};
    struct {
        const char *name;
        int sampler, steps;
        double eta, var_rel_tol;
    } cases[] = {{"DDPM T=1000", MDC_SAMPLER_DDPM, 0, 0, 0.01},
                 {"DDIM 100 eta 0", MDC_SAMPLER_DDIM, 100, 0.0, 0.05},
                 {"DDIM 100 eta 1", MDC_SAMPLER_DDIM, 100, 1.0, 0.10}};
    for (int c = 0; c < 3; c++) {
        double sum = 0, sum2 = 0;
        int n = 0;
        for (int j = 0; j < JOBS; j++) {
            mdc_sample_params_t sp = mdc_sample_default_params();
            sp.sampler = cases[c].sampler, sp.steps = cases[c].steps, sp.eta = cases[c].eta;
            sp.complete = 0, sp.seed = 1000 * c + j;
            mdc_job_t *job;
            T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
            run_job(job, gauss_denoiser, &g, nk);
            const float *x = mdc_job_x(job);
            for (size_t e = 0; e < nk; e++) sum += x[e], sum2 += (double) x[e] * x[e], n++;
            mdc_job_free(job);
        }
        double mean = sum / n, var = sum2 / n - mean * mean, pm, pv;
        gauss_predict(&s, &g, cases[c].sampler, cases[c].steps, cases[c].eta, &pm, &pv);
        double se_m = sqrt(pv / n), se_v = pv * sqrt(2.0 / n);
        printf("  %-15s N=%d: mean %.4f (exact chain %.4f +- %.4f, data %.2f), variance %.4f "
               "(exact chain %.4f +- %.4f, data %.2f)\n",
               cases[c].name, n, mean, pm, se_m, g.mu, var, pv, se_v, g.s2);
        T_CHECK(fabs(mean - pm) < 5 * se_m, "%s mean %g vs %g", cases[c].name, mean, pm);
        T_CHECK(fabs(var - pv) < 5 * se_v, "%s variance %g vs %g", cases[c].name, var, pv);
        T_CHECK(fabs(pm - g.mu) < 0.01 * g.mu, "%s chain mean %g", cases[c].name, pm);
        T_CHECK(fabs(pv - g.s2) < cases[c].var_rel_tol * g.s2, "%s chain variance %g",
                cases[c].name, pv);
    }
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ job API */

static void test_job_api(void) {
    const int W = 24, K = 8, F = 3;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 6, 4);
    mdc_sample_params_t sp = mdc_sample_default_params();
    T_CHECK(sp.sampler == MDC_SAMPLER_DDIM && sp.steps == 50 && sp.eta == 0.0 && sp.complete == 1,
            "defaults");
    sp.steps = 10;
    mdc_job_t *job;
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
    /* The condition is D pad(known). */
    float padded[24 * 3], want[8 * 3];
    mdc_task_padded(&task, padded);
    mdc_dct_forward(&dct, want, padded, F);
    T_CHECK(mdc_job_cond(job) != NULL, "cond");
    if (mdc_job_cond(job)) T_CHECK(max_abs_diff_f(mdc_job_cond(job), want, nk) < 1e-6, "cond");
    /* Before any step the result is the IDCT of the initial x. */
    float r0[24 * 3], r1[24 * 3];
    mdc_job_result(job, r0);
    mdc_dct_inverse(&dct, r1, mdc_job_x(job), F);
    T_CHECK(memcmp(r0, r1, sizeof r0) == 0, "result before steps");
    int ts[10], bad = 0;
    float eps[8 * 3];
    for (int i = 0; i < 10; i++) {
        T_CHECK(mdc_job_steps_done(job) == i && !mdc_job_done(job), "progress %d", i);
        ts[i] = mdc_job_timestep(job);
        fake_denoiser(NULL, mdc_job_x(job), ts[i], NULL, eps, nk);
        if (i == 4) {
            float keep[8 * 3];
            memcpy(keep, mdc_job_x(job), sizeof keep);
            eps[5] = NAN;
            T_CHECK(mdc_job_step(job, eps) == MDC_ENUMERIC, "NaN eps accepted");
            T_CHECK(memcmp(keep, mdc_job_x(job), sizeof keep) == 0 && mdc_job_steps_done(job) == 4,
                    "a rejected eps must leave the job untouched");
            fake_denoiser(NULL, mdc_job_x(job), ts[i], NULL, eps, nk);
        }
        T_CHECK(mdc_job_step(job, eps) == 0, "step");
    }
    for (int i = 0; i < 10; i++) bad += ts[i] != 1 + 100 * (9 - i);
    T_CHECK(bad == 0, "timesteps %d %d ... %d", ts[0], ts[1], ts[9]);
    T_CHECK(mdc_job_done(job) && mdc_job_timestep(job) == -1, "done");
    T_CHECK(mdc_job_step(job, eps) == MDC_EINVAL, "step after done");
    mdc_job_free(job);
    mdc_job_free(NULL);
    task.use_cond = 0;
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
    T_CHECK(mdc_job_cond(job) == NULL, "use_cond = 0 must give no condition");
    mdc_job_free(job);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* Temperature scales the initial x and nothing else: same seed, x0 = t * x0 at t = 1 bit for
 * bit in float, the same draws afterwards (so a job at t = 1 is the reference sampler), and a
 * value outside [0, 2] is refused by name. */
static void test_temperature(void) {
    const int W = 24, K = 8, F = 3;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 6, 4);
    mdc_sample_params_t sp = mdc_sample_default_params();
    T_CHECK(sp.temperature == 1.0, "the sampler's default temperature is 1 (%g)", sp.temperature);
    sp.steps = 10, sp.seed = 5;
    mdc_job_t *ref = NULL, *cold = NULL;
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &ref, NULL) == 0, "job at 1");
    sp.temperature = 0.5;
    T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &cold, NULL) == 0, "job at 0.5");
    if (ref && cold) {
        int same = 1, moved = 0;
        for (size_t i = 0; i < nk; i++) {
            same &= mdc_job_x(cold)[i] == (float) (0.5 * mdc_job_x(ref)[i]);
            moved |= mdc_job_x(ref)[i] != 0.0f;
        }
        T_CHECK(same && moved, "x at 0.5 is half of x at 1");
        /* one step of each with the same eps: they differ (the start differs) but stay finite */
        float eps[8 * 3];
        for (size_t i = 0; i < nk; i++) eps[i] = 0.1f;
        T_CHECK(mdc_job_step(ref, eps) == 0 && mdc_job_step(cold, eps) == 0, "steps");
        T_CHECK(max_abs_diff_f(mdc_job_x(ref), mdc_job_x(cold), nk) > 0, "different starts");
    }
    mdc_job_free(ref);
    mdc_job_free(cold);
    const double bad[] = {-0.1, 2.5, NAN};
    for (int i = 0; i < 3; i++) {
        sp.temperature = bad[i];
        mdc_job_t *j = NULL;
        mdc_error_t err;
        int rc = mdc_job_new(&s, &dct, &task, &sp, &j, &err);
        T_CHECK(rc == MDC_ERANGE && !j && strstr(err.msg, "temperature"), "temperature %g: rc %d",
                bad[i], rc);
        if (rc == MDC_ERANGE && i == 1) printf("  %s\n", err.msg);
        mdc_job_free(j);
    }
    mdc_transition_params_t tp = mdc_transition_default_params();
    T_CHECK(tp.sample.temperature == MDC_TRANSITION_TEMPERATURE, "transitions default to %g",
            MDC_TRANSITION_TEMPERATURE);
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

static void test_relax_switch(void) {
    /* relax_steps = 0 ignores task.relax (identical bits to no relax); relax_steps > 0 changes
     * the sample, and only the final steps: the first (steps - relax_steps) steps agree bit
     * for bit. The replay test checks the relaxed values against the reference. */
    const int W = 24, K = 8, F = 3, STEPS = 12, RELAX = 4;
    const size_t nk = (size_t) K * F, nw = (size_t) W * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task;
    make_task(&task, W, F, K, 6, 4);
    float xs[3][STEPS][8 * 3];
    for (int r = 0; r < 3; r++) {
        if (r == 1) {
            task.relax = calloc(nw, sizeof(float));
            for (int i = W - 4; i < W; i++)
                for (int f = 0; f < F; f++) task.relax[i * F + f] = 1.0f;
        }
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.steps = STEPS, sp.seed = 5, sp.relax_steps = r == 2 ? RELAX : 0;
        mdc_job_t *job;
        T_CHECK(mdc_job_new(&s, &dct, &task, &sp, &job, NULL) == 0, "job");
        float eps[8 * 3];
        for (int i = 0; i < STEPS; i++) {
            fake_denoiser(NULL, mdc_job_x(job), mdc_job_timestep(job), mdc_job_cond(job), eps, nk);
            mdc_job_step(job, eps);
            memcpy(xs[r][i], mdc_job_x(job), sizeof xs[r][i]);
        }
        mdc_job_free(job);
    }
    T_CHECK(memcmp(xs[0], xs[1], sizeof xs[0]) == 0, "relax with relax_steps = 0 changed x");
    int first_diff = -1;
    for (int i = 0; i < STEPS && first_diff < 0; i++)
        if (memcmp(xs[0][i], xs[2][i], sizeof xs[0][i])) first_diff = i;
    double d = max_abs_diff_f(xs[0][STEPS - 1], xs[2][STEPS - 1], nk);
    printf("  relax %d of %d steps: first differing step %d (want %d), final max diff %.3g\n",
           RELAX, STEPS, first_diff, STEPS - RELAX, d);
    T_CHECK(first_diff == STEPS - RELAX, "first differing step %d", first_diff);
    T_CHECK(d > 1e-3, "relaxing changed nothing");
    mdc_task_close(&task);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ validation */

static void expect_fail(const mdc_schedule_t *s, const mdc_dct_t *dct, const mdc_task_t *task,
                        const mdc_sample_params_t *sp, int want, const char *what) {
    mdc_job_t *job = (mdc_job_t *) 1;
    mdc_error_t err = {0};
    int rc = mdc_job_new(s, dct, task, sp, &job, &err);
    printf("  %-22s -> %-8s %s\n", what, mdc_status_name(rc), err.msg);
    T_CHECK(rc == want, "%s: got %s, want %s", what, mdc_status_name(rc), mdc_status_name(want));
    T_CHECK(job == NULL && err.msg[0], "%s: output or message", what);
}

static void test_validation(void) {
    mdc_schedule_t s;
    mdc_schedule_init(&s, MDC_SCHED_COSINE, 1000, NULL);
    mdc_dct_t dct, dct2;
    mdc_dct_init(&dct, 24, 8);
    mdc_dct_init(&dct2, 24, 6);
    mdc_task_t task, other;
    make_task(&task, 24, 3, 8, 6, 4);
    make_task(&other, 25, 3, 8, 6, 4);
    mdc_sample_params_t sp = mdc_sample_default_params(), bad;
    expect_fail(&s, &dct, &other, &sp, MDC_ESHAPE, "W 25 vs DCT 24");
    expect_fail(&s, &dct2, &task, &sp, MDC_ESHAPE, "K 8 vs DCT 6");
    bad = sp, bad.steps = 0;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "steps 0");
    bad = sp, bad.steps = 1001;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "steps T+1");
    bad = sp, bad.eta = -0.1;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "eta -0.1");
    bad = sp, bad.eta = 1.5;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "eta 1.5");
    bad = sp, bad.eta = NAN;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "eta NaN");
    bad = sp, bad.sampler = 7;
    expect_fail(&s, &dct, &task, &bad, MDC_EINVAL, "sampler 7");
    bad = sp, bad.relax_steps = -1;
    expect_fail(&s, &dct, &task, &bad, MDC_ERANGE, "relax_steps -1");
    task.pad = 9;
    expect_fail(&s, &dct, &task, &sp, MDC_EINVAL, "pad 9");
    task.pad = MDC_PAD_BOTH_ENDS;
    task.mask[7] = 2.0f;
    expect_fail(&s, &dct, &task, &sp, MDC_EINVAL, "mask 2");
    task.mask[7] = 1.0f;
    task.known[7] = NAN;
    expect_fail(&s, &dct, &task, &sp, MDC_ENUMERIC, "known NaN");
    task.known[7] = 0.0f;
    expect_fail(NULL, &dct, &task, &sp, MDC_EINVAL, "NULL schedule");
    /* DDPM ignores steps */
    bad = sp, bad.sampler = MDC_SAMPLER_DDPM, bad.steps = 0;
    mdc_job_t *job;
    T_CHECK(mdc_job_new(&s, &dct, &task, &bad, &job, NULL) == 0, "DDPM with steps 0");
    mdc_job_free(job);
    mdc_task_close(&task);
    mdc_task_close(&other);
    mdc_dct_close(&dct);
    mdc_dct_close(&dct2);
    mdc_schedule_close(&s);
}

/* ------------------------------------------------------------------ batched driver */

typedef struct {
    int n_progress, last_done, last_total, cancel_after, n_cancel_calls;
    double last_ratio;
    int ratio_went_down;
} cb_state_t;

static void on_progress(void *u, int done, int total) {
    cb_state_t *c = u;
    double r = (double) done / total;
    if (c->n_progress && r < c->last_ratio - 1e-12) c->ratio_went_down = 1;
    c->last_ratio = r;
    c->n_progress++;
    c->last_done = done, c->last_total = total;
}

static int on_cancel(void *u) {
    cb_state_t *c = u;
    c->n_cancel_calls++;
    return c->cancel_after >= 0 && c->n_progress >= c->cancel_after;
}

/* The tiny real model with every parameter perturbed, so eps depends on x, t and cond (a
 * freshly initialised model outputs exactly 0: its output layer is zero). */
static mdc_model_t *tiny_model(void) {
    mdc_model_config_t cfg;
    mdc_error_t err = {0};
    mdc_model_t *m = NULL;
    if (mdc_model_config_named("tiny", &cfg, &err) < 0 || mdc_model_new(&cfg, &m, &err) < 0) {
        T_CHECK(0, "tiny model: %s", err.msg);
        return NULL;
    }
    mdc_model_init(m, 1);
    float *p = mdc_model_params(m);
    mdc_rng_t r;
    mdc_rng_seed(&r, 2);
    for (size_t i = 0; i < mdc_model_n_params(m); i++) p[i] += (float) (0.05 * mdc_rng_normal(&r));
    return m;
}

static void test_sample_jobs_batching(void) {
    /* 5 jobs (DDIM with different step counts and eta, one DDPM over all T, with and
     * without condition) through mdc_sample_jobs with max_batch 2, against each job run alone
     * with max_batch 1. */
    mdc_model_t *m = tiny_model();
    if (!m) return;
    const mdc_model_config_t *cfg = mdc_model_get_config(m);
    const int W = cfg->window, K = cfg->n_coef, F = cfg->n_feat, NJ = 5;
    const size_t nk = (size_t) K * F;
    mdc_schedule_t s;
    mdc_schedule_init(&s, cfg->schedule, cfg->n_steps, NULL);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_task_t task, task_nc;
    make_task(&task, W, F, K, cfg->t_his, cfg->t_fut);
    make_task(&task_nc, W, F, K, cfg->t_his, cfg->t_fut);
    task_nc.use_cond = 0;
    const int steps[5] = {10, 7, 10, 3, 0};
    const double etas[5] = {0.0, 0.3, 0.0, 1.0, 0.0};
    mdc_job_t *batched[5], *alone[5];
    mdc_error_t err = {0};
    for (int j = 0; j < NJ; j++) {
        mdc_sample_params_t sp = mdc_sample_default_params();
        sp.sampler = j == 4 ? MDC_SAMPLER_DDPM : MDC_SAMPLER_DDIM;
        sp.steps = j == 4 ? 0 : steps[j], sp.eta = etas[j], sp.seed = 50 + j;
        const mdc_task_t *tk = (j % 2) ? &task_nc : &task;
        T_CHECK(mdc_job_new(&s, &dct, tk, &sp, &batched[j], &err) == 0, "job: %s", err.msg);
        T_CHECK(mdc_job_new(&s, &dct, tk, &sp, &alone[j], &err) == 0, "job: %s", err.msg);
    }
    mdc_ctx_t *ctx1 = mdc_ctx_new(m, 1), *ctx2 = mdc_ctx_new(m, 2);
    cb_state_t cb = {0};
    cb.cancel_after = -1;
    int rc = mdc_sample_jobs(m, ctx2, batched, NJ, on_progress, on_cancel, &cb, &err);
    T_CHECK(rc == 0, "batched: %s", err.msg);
    int total_steps = 0;
    for (int j = 0; j < NJ; j++) total_steps += mdc_job_steps_total(batched[j]);
    printf("  batched: %d progress calls for %d job-steps at max_batch 2 (>= %d), last %d/%d\n",
           cb.n_progress, total_steps, (total_steps + 1) / 2, cb.last_done, cb.last_total);
    T_CHECK(cb.n_progress >= (total_steps + 1) / 2 && cb.n_progress <= total_steps,
            "progress calls %d", cb.n_progress);
    T_CHECK(cb.last_done == cb.last_total && !cb.ratio_went_down, "progress not monotone/final");
    T_CHECK(cb.n_cancel_calls == cb.n_progress, "cancel polled %d times", cb.n_cancel_calls);
    double worst = 0;
    for (int j = 0; j < NJ; j++) {
        T_CHECK(mdc_job_done(batched[j]), "job %d not done", j);
        T_CHECK(mdc_sample_jobs(m, ctx1, &alone[j], 1, NULL, NULL, NULL, &err) == 0, "alone: %s",
                err.msg);
        /* Relative to the sample's size: BLAS rounds a row differently at other batch
         * shapes, and a random network does not undo the sampler's 1/sqrt(alpha_bar) growth
         * (x reaches ~1e4 over DDPM's 1000 steps), so bits differ but not beyond rounding. */
        double d = max_abs_diff_f(mdc_job_x(batched[j]), mdc_job_x(alone[j]), nk), sc = 1;
        for (size_t e = 0; e < nk; e++) sc = fmax(sc, fabs(mdc_job_x(alone[j])[e]));
        printf("    job %d (%4d steps): batched vs alone %.3g, |x| <= %.3g\n", j,
               mdc_job_steps_total(alone[j]), d, sc);
        worst = fmax(worst, d / sc);
    }
    /* and a hand-driven loop over mdc_model_forward for job 0 must give the same */
    mdc_sample_params_t sp = mdc_sample_default_params();
    sp.steps = steps[0], sp.seed = 50;
    mdc_job_t *manual;
    mdc_job_new(&s, &dct, &task, &sp, &manual, NULL);
    float *eps = malloc(nk * sizeof(float));
    unsigned char one = 1;
    while (!mdc_job_done(manual)) {
        int t = mdc_job_timestep(manual);
        mdc_model_forward(m, ctx1, 1, mdc_job_x(manual), &t, mdc_job_cond(manual), &one, eps);
        mdc_job_step(manual, eps);
    }
    double dm = max_abs_diff_f(mdc_job_x(manual), mdc_job_x(alone[0]), nk);
    double dj = max_abs_diff_f(mdc_job_x(alone[0]), mdc_job_x(alone[2]), nk);
    printf("  batched vs one at a time: worst relative %.3g; manual loop vs alone: %.3g; two seeds "
           "differ "
           "by %.3g\n",
           worst, dm, dj);
    T_CHECK(worst < 1e-5 && dm < 1e-5, "batched %g manual %g", worst, dm);
    T_CHECK(dj > 1e-3, "different jobs gave the same sample");

    /* Cancel after 3 batched steps: MDC_ECANCELED, 3 progress calls, jobs consistent. */
    mdc_job_t *more[5];
    for (int j = 0; j < NJ; j++) {
        sp = mdc_sample_default_params();
        sp.steps = 10, sp.seed = j;
        mdc_job_new(&s, &dct, &task, &sp, &more[j], NULL);
    }
    cb_state_t cc = {0};
    cc.cancel_after = 3;
    rc = mdc_sample_jobs(m, ctx2, more, NJ, on_progress, on_cancel, &cc, &err);
    int done = 0;
    for (int j = 0; j < NJ; j++) done += mdc_job_steps_done(more[j]);
    printf("  cancel after 3: %s (%s), %d progress calls, %d job-steps done\n", mdc_status_name(rc),
           err.msg, cc.n_progress, done);
    T_CHECK(rc == MDC_ECANCELED && cc.n_progress == 3 && done == 6, "cancel: rc %d, %d calls", rc,
            cc.n_progress);
    /* the cancelled jobs can be resumed to completion */
    T_CHECK(mdc_sample_jobs(m, ctx2, more, NJ, NULL, NULL, NULL, &err) == 0, "resume");

    /* Failing before the start calls no callback. */
    mdc_task_t small;
    make_task(&small, W, 3, K, 2, 2);
    mdc_job_t *wrong;
    sp = mdc_sample_default_params();
    mdc_job_new(&s, &dct, &small, &sp, &wrong, NULL);
    mdc_job_t *mix[2] = {more[0], wrong};
    cb_state_t cw = {0};
    rc = mdc_sample_jobs(m, ctx2, mix, 2, on_progress, on_cancel, &cw, &err);
    printf("  wrong F: %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ESHAPE && cw.n_progress == 0 && cw.n_cancel_calls == 0, "wrong F");
    mdc_schedule_t s2;
    mdc_schedule_init(&s2, MDC_SCHED_COSINE, 500, NULL);
    mdc_job_t *wrong_t;
    mdc_job_new(&s2, &dct, &task, &sp, &wrong_t, NULL);
    rc = mdc_sample_jobs(m, ctx2, &wrong_t, 1, on_progress, on_cancel, &cw, &err);
    printf("  wrong T: %s: %s\n", mdc_status_name(rc), err.msg);
    T_CHECK(rc == MDC_ECONFIG && cw.n_progress == 0 && cw.n_cancel_calls == 0, "wrong T");
    T_CHECK(mdc_sample_jobs(m, ctx2, NULL, 0, on_progress, on_cancel, &cw, &err) == 0 &&
                cw.n_progress == 0,
            "no jobs");

    for (int j = 0; j < NJ; j++) {
        mdc_job_free(batched[j]);
        mdc_job_free(alone[j]);
        mdc_job_free(more[j]);
    }
    mdc_job_free(manual);
    mdc_job_free(wrong);
    mdc_job_free(wrong_t);
    free(eps);
    mdc_task_close(&small);
    mdc_task_close(&task);
    mdc_task_close(&task_nc);
    mdc_ctx_free(ctx1);
    mdc_ctx_free(ctx2);
    mdc_model_free(m);
    mdc_dct_close(&dct);
    mdc_schedule_close(&s);
    mdc_schedule_close(&s2);
}

int main(void) {
    T_RUN(test_padding_hand_made);
    T_RUN(test_padding_reference_layouts);
    T_RUN(test_task_columns);
    T_RUN(test_completion_mix);
    T_RUN(test_replay_against_reference);
    T_RUN(test_oracle_ddim);
    T_RUN(test_full_mask_lowpass);
    T_RUN(test_noise_order);
    T_RUN(test_seeds);
    T_RUN(test_ddpm_equals_ddim_eta1_full_grid);
    T_RUN(test_gaussian_data);
    T_RUN(test_job_api);
    T_RUN(test_temperature);
    T_RUN(test_relax_switch);
    T_RUN(test_validation);
    T_RUN(test_sample_jobs_batching);
    return T_DONE();
}
