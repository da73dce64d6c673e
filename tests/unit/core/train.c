/* Tests core/train.c: whole-network gradients and a 20-step Adam loss curve against PyTorch
 * (tests/ref/make_grad_fixtures.py), zero-init dynamics, the cond_embed policy on
 * condition-dropped batches, EMA, LR schedule, exact resume from a checkpoint, and flat
 * memory over 2000 steps.
 *
 * Tolerances: gradients 1e-4 normwise per tensor (max |c - torch| / max |torch|; the
 * float32-vs-float64 floor printed by the fixture script is ~1e-6); losses 1e-5 relative;
 * the 20-step curve 1e-4 relative per step (Adam divides by sqrt(v), so float round-off in
 * a gradient near zero moves a weight by up to lr; the curve still agrees far below the
 * per-step change of the loss, which is ~5e-2). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dataset.h"
#include "model.h"
#include "motion.h"
#include "rng.h"
#include "safetensors.h"
#include "testutil.h"
#include "train.h"

#define GRAD_TOL 1e-4
#define LOSS_TOL 1e-5
#define CURVE_TOL 1e-4

static char g_path[1024];

static const char *fixture(const char *name) {
    const char *src = getenv("MDC_SOURCE_DIR");
    snprintf(g_path, sizeof g_path, "%s/tests/ref/fixtures/grad_%s.safetensors",
             src && *src ? src : ".", name);
    return g_path;
}

typedef struct fx {
    mdc_safetensors_t *st;
    mdc_model_t *m;
    int B, K, F;
    float *x, *cond, *target, *has_f, *grad_loss, *curve;
    int *t;
    unsigned char *has;
} fx_t;

static float *read_all(mdc_safetensors_t *st, const char *name, size_t *n) {
    const mdc_st_tensor_t *t = mdc_safetensors_find(st, name);
    if (!t) return NULL;
    float *d = malloc(t->numel * sizeof(float));
    mdc_safetensors_read_f32(st, t, d);
    if (n) *n = t->numel;
    return d;
}

/* Builds the fixture's model from its __metadata__ and weights (independent of
 * mdc_model_load, so this test only needs the table and the trainer). */
static int fx_open(fx_t *f, const char *name) {
    memset(f, 0, sizeof *f);
    mdc_error_t err = {0};
    if (mdc_safetensors_open(fixture(name), &f->st, &err) < 0) {
        printf("  cannot open %s: %s\n", g_path, err.msg);
        return -1;
    }
    mdc_model_config_t cfg = mdc_model_config_paper();
    char buf[64];
    for (int i = 0;; i++) {
        const char *k = mdc_model_config_key(&cfg, i, buf, sizeof buf);
        if (!k) break;
        const char *v = mdc_safetensors_meta(f->st, k);
        if (v && mdc_model_config_set(&cfg, k, v, &err) < 0) return -1;
    }
    if (mdc_model_new(&cfg, &f->m, &err) < 0) {
        printf("  model: %s\n", err.msg);
        return -1;
    }
    for (int i = 0; i < mdc_model_n_tensors(f->m); i++) {
        mdc_tensor_t t;
        mdc_model_tensor(f->m, i, &t);
        const mdc_st_tensor_t *s = mdc_safetensors_find(f->st, t.name);
        if (!s || s->numel != t.numel) {
            printf("  fixture lacks %s\n", t.name);
            return -1;
        }
        mdc_safetensors_read_f32(f->st, s, t.data);
    }
    size_t n;
    f->x = read_all(f->st, "input.x_t", &n);
    f->cond = read_all(f->st, "input.cond", NULL);
    f->target = read_all(f->st, "input.target", NULL);
    float *tf = read_all(f->st, "input.t", NULL);
    f->has_f = read_all(f->st, "input.has_cond", NULL);
    f->grad_loss = read_all(f->st, "loss", NULL);
    f->curve = read_all(f->st, "curve.losses", NULL);
    f->K = cfg.n_coef, f->F = cfg.n_feat;
    f->B = (int) (n / ((size_t) f->K * f->F));
    f->t = malloc(f->B * sizeof(int));
    f->has = malloc(f->B);
    for (int b = 0; b < f->B; b++) f->t[b] = (int) tf[b], f->has[b] = f->has_f[b] != 0;
    free(tf);
    return 0;
}

static void fx_close(fx_t *f) {
    mdc_safetensors_free(f->st);
    mdc_model_free(f->m);
    free(f->x), free(f->cond), free(f->target), free(f->has_f), free(f->grad_loss);
    free(f->curve), free(f->t), free(f->has);
}

static mdc_train_params_t fixture_params(void) {
    mdc_train_params_t p = mdc_train_default_params();
    p.dropout = 0.0;
    p.lr = 1e-3;
    p.n_milestones = 0;
    return p;
}

/* Worst per-tensor normwise relative gradient error against the fixture. */
static double grad_worst(fx_t *f, mdc_trainer_t *tr, const char **worst_name) {
    const float *g = mdc_trainer_grads(tr);
    const float *base = mdc_model_params(f->m);
    double worst = 0;
    for (int i = 0; i < mdc_model_n_tensors(f->m); i++) {
        mdc_tensor_t t;
        mdc_model_tensor(f->m, i, &t);
        char nm[200];
        snprintf(nm, sizeof nm, "grad.%s", t.name);
        size_t n = 0;
        float *ref = read_all(f->st, nm, &n);
        if (!ref || n != t.numel) {
            free(ref);
            return INFINITY;
        }
        const float *gc = g + (t.data - base);
        double mx = 0, mr = 0;
        for (size_t k = 0; k < n; k++) {
            mx = fmax(mx, fabs((double) gc[k] - ref[k]));
            mr = fmax(mr, fabs((double) ref[k]));
        }
        double rel = mr > 0 ? mx / mr : mx;
        if (rel > worst) worst = rel, *worst_name = t.name;
        free(ref);
    }
    return worst;
}

static void check_grads_t(const char *name, int threads, int split_gemm) {
    fx_t f;
    if (fx_open(&f, name) < 0) {
        T_CHECK(0, "fixture %s unusable (regenerate with tests/ref/make_grad_fixtures.py)",
                name);
        return;
    }
    mdc_train_params_t p = fixture_params();
    p.threads = threads;
    p.split_gemm = split_gemm;
    printf("  %s with %d thread%s%s:\n", name, threads, threads > 1 ? "s" : "",
           split_gemm ? ", GEMMs split over them" : "");
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_trainer_new(f.m, f.B, &p, &tr, &err) == 0, "%s", err.msg);
    if (!tr) return;
    double loss = 0;
    T_CHECK(mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, f.has, f.target, &loss, &err) == 0, "%s",
            err.msg);
    const char *wn = "?";
    double worst = grad_worst(&f, tr, &wn);
    double lrel = fabs(loss - f.grad_loss[0]) / fabs(f.grad_loss[0]);
    printf("  %s: loss %.7f vs torch %.7f (rel %.2e); %d tensors, worst grad rel %.2e (%s)\n",
           name, loss, f.grad_loss[0], lrel, mdc_model_n_tensors(f.m), worst, wn);
    T_CHECK(lrel <= LOSS_TOL, "%s: loss rel %.3g", name, lrel);
    T_CHECK(worst <= GRAD_TOL, "%s: gradient of %s differs by rel %.3g > %.0e", name, wn, worst,
            GRAD_TOL);
    T_CHECK(mdc_trainer_cond_has_grad(tr), "conditioned batch did not reach cond_embed");

    /* negative control: a wrong routing must show; drop the has_cond=0 row's distinction */
    unsigned char all[16];
    memset(all, 1, sizeof all);
    mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, all, f.target, &loss, &err);
    double w2 = grad_worst(&f, tr, &wn);
    printf("  %s: control (condition on every row) -> worst grad rel %.2e (must exceed %.0e)\n",
           name, w2, GRAD_TOL);
    T_CHECK(w2 > GRAD_TOL, "%s: the gradient test cannot see has_cond", name);

    /* 20-step Adam loss curve from the same weights */
    mdc_trainer_free(tr);
    fx_close(&f);
    fx_open(&f, name);
    mdc_trainer_new(f.m, f.B, &p, &tr, &err);
    double cworst = 0;
    for (int s = 0; s < 20; s++) {
        mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, f.has, f.target, &loss, &err);
        double rel = fabs(loss - f.curve[s]) / fabs(f.curve[s]);
        if (rel > cworst) cworst = rel;
        if (s == 0 || s == 19)
            printf("  %s: curve step %2d loss %.6f torch %.6f\n", name, s + 1, loss, f.curve[s]);
        mdc_trainer_apply(tr);
    }
    printf("  %s: 20-step Adam curve worst rel %.2e (tolerance %.0e)\n", name, cworst,
           CURVE_TOL);
    T_CHECK(cworst <= CURVE_TOL, "%s: loss curve differs by rel %.3g", name, cworst);
    mdc_trainer_free(tr);
    fx_close(&f);
}

/* The training forward (dropout 0) is the inference forward: its loss against the eps of
 * mdc_model_forward on the same inputs is zero to rounding, and a 1e-3 change of one eps
 * entry shows. */
static void test_forward_matches_inference(void) {
    fx_t f;
    if (fx_open(&f, "small") < 0) {
        T_CHECK(0, "fixture small unusable");
        return;
    }
    const mdc_model_config_t *c = mdc_model_get_config(f.m);
    size_t n = (size_t) f.B * c->n_coef * c->n_feat;
    float *eps = malloc(n * sizeof(float));
    mdc_ctx_t *ctx = mdc_ctx_new(f.m, f.B);
    T_CHECK(eps && ctx, "out of memory");
    T_CHECK(mdc_model_forward(f.m, ctx, f.B, f.x, f.t, f.cond, f.has, eps) == 0, "forward failed");
    mdc_train_params_t p = fixture_params();
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_trainer_new(f.m, f.B, &p, &tr, &err) == 0, "%s", err.msg);
    double same = 1, real = 1, moved = 0;
    if (tr && eps && ctx) {
        mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, f.has, eps, &same, &err);
        mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, f.has, f.target, &real, &err);
        eps[n / 2] += 1e-3f;
        mdc_trainer_grad(tr, f.B, f.x, f.t, f.cond, f.has, eps, &moved, &err);
    }
    printf("  training forward vs inference forward: loss %.3g (against the real target %.3g; "
           "one eps entry moved by 1e-3: %.3g)\n",
           same, real, moved);
    T_CHECK(same <= 1e-12 * real, "the training forward differs from the inference forward");
    T_CHECK(moved > 1e3 * same && moved > 0, "the check cannot see a 1e-3 difference");
    mdc_trainer_free(tr);
    mdc_ctx_free(ctx);
    free(eps);
    fx_close(&f);
}

static void test_grad_tiny(void) {
    check_grads_t("tiny", 1, 0);
}
static void test_grad_small(void) {
    check_grads_t("small", 1, 0);
}
/* The row-wise ops split over threads (3 threads on a batch of 4: uneven shares, one thread
 * with a single row) must give the same gradients within the same tolerance. */
static void test_grad_threads(void) {
    check_grads_t("tiny", 2, 0);
    check_grads_t("small", 3, 1);
}

/* ------------------------------------------------------------------ C-only properties */

static mdc_model_t *tiny_model(uint64_t seed) {
    mdc_model_config_t c;
    mdc_error_t err = {0};
    mdc_model_config_named("tiny", &c, &err);
    mdc_model_t *m = NULL;
    mdc_model_new(&c, &m, &err);
    mdc_model_init(m, seed);
    return m;
}

static void random_batch(int B, const mdc_model_config_t *c, uint64_t seed, float *x0,
                         float *cond) {
    mdc_rng_t r;
    mdc_rng_seed(&r, seed);
    size_t n = (size_t) B * c->n_coef * c->n_feat;
    mdc_rng_normal_fill(&r, x0, n);
    if (cond) mdc_rng_normal_fill(&r, cond, n);
}

/* Which tensors moved between two parameter snapshots. */
static int moved(const mdc_model_t *m, const float *before, const float *after, const char *sub) {
    int any = 0;
    for (int i = 0; i < mdc_model_n_tensors(m); i++) {
        mdc_tensor_t t;
        mdc_model_tensor(m, i, &t);
        if (!strstr(t.name, sub)) continue;
        size_t off = (size_t) (t.data - mdc_model_params((mdc_model_t *) m));
        for (size_t k = 0; k < t.numel; k++) any |= before[off + k] != after[off + k];
    }
    return any;
}

/* Reference §1.11 zero-init dynamics: step 1 moves only the output Linear; step 2 reaches
 * the Stylization out-linears, joint_embed and sequence_embedding; step 3 the FFN linear2,
 * q/k/v, the time MLP and cond_embed; step 4 linear1. */
static void test_zero_init_dynamics(void) {
    mdc_model_t *m = tiny_model(3);
    const mdc_model_config_t *c = mdc_model_get_config(m);
    mdc_train_params_t p = fixture_params();
    p.cond_keep = 1.0;
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    mdc_trainer_new(m, 4, &p, &tr, &err);
    size_t n = mdc_model_n_params(m), nb = 4 * (size_t) c->n_coef * c->n_feat;
    float *snap[5], *x0 = malloc(nb * 4), *cond = malloc(nb * 4);
    random_batch(4, c, 11, x0, cond);
    for (int s = 0; s <= 4; s++) {
        snap[s] = malloc(n * 4);
        memcpy(snap[s], mdc_model_params(m), n * 4);
        if (s < 4) mdc_trainer_step(tr, 4, x0, cond, NULL, &err);
    }
    struct {
        const char *sub;
        int first; /* first step (1-based) that moves it */
    } want[] = {{"out.weight", 1},           {"out_layers.2.weight", 2},
                {"joint_embed.weight", 2},   {"sequence_embedding", 2},
                {"ffn.linear2.weight", 3},   {"sa_block.query.weight", 3},
                {"emb_layers.1.weight", 3},  {"time_embed.0.weight", 3},
                {"cond_embed.weight", 3},    {"ffn.linear1.weight", 4}};
    for (size_t w = 0; w < sizeof want / sizeof want[0]; w++) {
        int first = 0;
        for (int s = 1; s <= 4 && !first; s++)
            if (moved(m, snap[s - 1], snap[s], want[w].sub)) first = s;
        printf("  %-24s first moves at step %d (want %d)\n", want[w].sub, first, want[w].first);
        T_CHECK(first == want[w].first, "%s moved first at step %d, want %d", want[w].sub, first,
                want[w].first);
    }
    for (int s = 0; s <= 4; s++) free(snap[s]);
    free(x0), free(cond);
    mdc_trainer_free(tr);
    mdc_model_free(m);
}

static float *find_data(mdc_model_t *m, const char *name) {
    mdc_tensor_t t;
    return mdc_model_find_tensor(m, name, &t) == 0 ? t.data : NULL;
}

/* §7 item 13: on a condition-dropped batch cond_embed gets no update at all. */
static void test_cond_dropped_policy(void) {
    mdc_model_t *m = tiny_model(4);
    const mdc_model_config_t *c = mdc_model_get_config(m);
    mdc_train_params_t p = fixture_params();
    p.cond_keep = 1.0;
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    mdc_trainer_new(m, 4, &p, &tr, &err);
    size_t nb = 4 * (size_t) c->n_coef * c->n_feat, nw = (size_t) c->latent * c->n_coef * c->n_feat;
    float *x0 = malloc(nb * 4), *cond = malloc(nb * 4), *w0 = malloc(nw * 4);
    random_batch(4, c, 12, x0, cond);
    for (int s = 0; s < 4; s++) mdc_trainer_step(tr, 4, x0, cond, NULL, &err);
    float *cw = find_data(m, "cond_embed.weight"), *ow = find_data(m, "out.weight");
    memcpy(w0, cw, nw * 4);
    float o0 = ow[0];
    mdc_trainer_step(tr, 4, x0, NULL, NULL, &err); /* condition dropped */
    T_CHECK(!mdc_trainer_cond_has_grad(tr), "dropped batch reached cond_embed");
    T_CHECK(memcmp(w0, cw, nw * 4) == 0, "cond_embed moved on a condition-dropped batch");
    T_CHECK(ow[0] != o0, "out.weight did not move on the dropped batch");
    mdc_trainer_step(tr, 4, x0, cond, NULL, &err);
    T_CHECK(memcmp(w0, cw, nw * 4) != 0, "cond_embed did not move once conditioned again");
    printf("  condition-dropped step: cond_embed unchanged, others updated (PyTorch >= 2 "
           "policy)\n");
    /* cond_keep = 0.8 drops about a fifth of the batches */
    mdc_trainer_free(tr);
    p.cond_keep = 0.8;
    mdc_trainer_new(m, 4, &p, &tr, &err);
    int dropped = 0;
    for (int s = 0; s < 200; s++) {
        mdc_trainer_step(tr, 4, x0, cond, NULL, &err);
        dropped += !mdc_trainer_cond_has_grad(tr);
    }
    printf("  cond_keep 0.8: %d of 200 batches dropped the condition\n", dropped);
    T_CHECK(dropped > 20 && dropped < 60, "dropped %d of 200", dropped);
    free(x0), free(cond), free(w0);
    mdc_trainer_free(tr);
    mdc_model_free(m);
}

static void test_ema_and_lr(void) {
    mdc_model_t *m = tiny_model(5);
    const mdc_model_config_t *c = mdc_model_get_config(m);
    mdc_train_params_t p = fixture_params();
    p.ema_start = 3;
    p.ema_decay = 0.9;
    p.steps_per_epoch = 2;
    p.n_milestones = 2;
    p.milestones[0] = 1, p.milestones[1] = 3;
    p.gamma = 0.5;
    p.lr = 1e-3;
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    mdc_trainer_new(m, 2, &p, &tr, &err);
    size_t n = mdc_model_n_params(m), nb = 2 * (size_t) c->n_coef * c->n_feat;
    float *x0 = malloc(nb * 4), *cond = malloc(nb * 4), *prev_ema = malloc(n * 4);
    random_batch(2, c, 13, x0, cond);
    const double want_lr[8] = {1e-3, 1e-3, 5e-4, 5e-4, 5e-4, 5e-4, 2.5e-4, 2.5e-4};
    for (int s = 0; s < 8; s++) {
        T_CLOSE(mdc_trainer_lr(tr), want_lr[s], 1e-12);
        memcpy(prev_ema, mdc_model_params(mdc_trainer_ema(tr)), n * 4);
        mdc_trainer_step(tr, 2, x0, cond, NULL, &err);
        const float *e = mdc_model_params(mdc_trainer_ema(tr)), *w = mdc_model_params(m);
        double dev = 0;
        for (size_t k = 0; k < n; k++) {
            double want = s < 3 ? w[k] : 0.9f * prev_ema[k] + 0.1f * w[k];
            dev = fmax(dev, fabs(e[k] - want));
        }
        T_CHECK(dev < 1e-7, "step %d: EMA off by %g", s + 1, dev);
    }
    printf("  EMA: copy for 3 steps then 0.9/0.1; LR milestones by epoch: ok\n");
    free(x0), free(cond), free(prev_ema);
    mdc_trainer_free(tr);
    mdc_model_free(m);
}

/* N steps straight == N/2, checkpoint, fresh trainer + load, N/2: bit-identical losses and
 * weights (dropout on, condition dropout on, so every generator matters). */
static void test_resume_exact(void) {
    const int N = 12, B = 3;
    mdc_train_params_t p = fixture_params();
    p.dropout = 0.2;
    p.ema_start = 4;
    p.seed = 77;
    mdc_error_t err = {0};
    double straight[12], resumed[12];
    mdc_model_t *m = tiny_model(6);
    /* a copy: the model (and its config) is freed and rebuilt below */
    const mdc_model_config_t cfg = *mdc_model_get_config(m), *c = &cfg;
    size_t nb = (size_t) B * c->n_coef * c->n_feat, n = mdc_model_n_params(m);
    float *x0 = malloc(nb * 4), *cond = malloc(nb * 4), *final = malloc(n * 4),
          *final_ema = malloc(n * 4);
    mdc_trainer_t *tr = NULL;
    mdc_trainer_new(m, B, &p, &tr, &err);
    for (int s = 0; s < N; s++) {
        /* the batch comes from the data generator, as mdc train draws it */
        random_batch(B, c, mdc_rng_u64(mdc_trainer_data_rng(tr)), x0, cond);
        mdc_trainer_step(tr, B, x0, cond, &straight[s], &err);
    }
    memcpy(final, mdc_model_params(m), n * 4);
    memcpy(final_ema, mdc_model_params(mdc_trainer_ema(tr)), n * 4);
    mdc_trainer_free(tr);
    mdc_model_free(m);

    char path[256];
    snprintf(path, sizeof path, "/tmp/mdc_train_test_%d.safetensors", (int) getpid());
    m = tiny_model(6);
    mdc_trainer_new(m, B, &p, &tr, &err);
    for (int s = 0; s < N / 2; s++) {
        random_batch(B, c, mdc_rng_u64(mdc_trainer_data_rng(tr)), x0, cond);
        mdc_trainer_step(tr, B, x0, cond, &resumed[s], &err);
    }
    T_CHECK(mdc_trainer_save(tr, path, &err) == 0, "save: %s", err.msg);
    mdc_trainer_free(tr);
    mdc_model_free(m);
    m = tiny_model(999); /* different weights: everything must come from the file */
    p.seed = 1;          /* and a different seed */
    mdc_trainer_new(m, B, &p, &tr, &err);
    T_CHECK(mdc_trainer_load(tr, path, &err) == 0, "load: %s", err.msg);
    T_CHECK(mdc_trainer_steps(tr) == N / 2, "steps %lld after load", (long long) mdc_trainer_steps(tr));
    for (int s = N / 2; s < N; s++) {
        random_batch(B, c, mdc_rng_u64(mdc_trainer_data_rng(tr)), x0, cond);
        mdc_trainer_step(tr, B, x0, cond, &resumed[s], &err);
    }
    int same = memcmp(straight, resumed, sizeof straight) == 0;
    printf("  %d steps straight vs %d + resume + %d: losses %s (last %.9g vs %.9g)\n", N, N / 2,
           N / 2, same ? "bit-identical" : "DIFFER", straight[N - 1], resumed[N - 1]);
    T_CHECK(same, "resumed losses differ");
    T_CHECK(memcmp(final, mdc_model_params(m), n * 4) == 0, "resumed weights differ");
    T_CHECK(memcmp(final_ema, mdc_model_params(mdc_trainer_ema(tr)), n * 4) == 0,
            "resumed EMA differs");
    /* a checkpoint of another config is refused with a message */
    mdc_model_config_t c2 = *c;
    c2.latent = 64;
    mdc_model_t *m2 = NULL;
    mdc_model_new(&c2, &m2, &err);
    mdc_trainer_t *tr2 = NULL;
    mdc_trainer_new(m2, B, &p, &tr2, &err);
    int rc = mdc_trainer_load(tr2, path, &err);
    printf("  loading into latent 64: %s\n", err.msg);
    T_CHECK(rc == MDC_ECONFIG, "config mismatch accepted (rc %d)", rc);
    mdc_trainer_free(tr2);
    mdc_model_free(m2);
    unlink(path);
    free(x0), free(cond), free(final), free(final_ema);
    mdc_trainer_free(tr);
    mdc_model_free(m);
}

/* With dropout on: a repeated run at 2 threads gives bit-identical losses and EMA weights
 * (OpenBLAS threads, and GEMMs
 * split over the trainer's threads); 1 vs 2 threads and split vs not agree to float
 * round-off (the masks come from per-row streams, so they are the same). */
static void test_threads_deterministic(void) {
    const int threads[5] = {1, 2, 2, 2, 2}, split[5] = {0, 0, 0, 1, 1};
    double loss[5][6];
    float *ema[5] = {0};
    size_t n_params = 0;
    for (int run = 0; run < 5; run++) {
        mdc_model_t *m = tiny_model(8);
        const mdc_model_config_t *c = mdc_model_get_config(m);
        mdc_train_params_t p = fixture_params();
        p.dropout = 0.3;
        p.threads = threads[run];
        p.split_gemm = split[run];
        p.ema_start = 2; /* the EMA blend runs on the threads too */
        mdc_trainer_t *tr = NULL;
        mdc_error_t err = {0};
        mdc_trainer_new(m, 5, &p, &tr, &err);
        size_t nb = 5 * (size_t) c->n_coef * c->n_feat;
        float *x0 = malloc(nb * 4), *cond = malloc(nb * 4);
        random_batch(5, c, 15, x0, cond);
        for (int s = 0; s < 6; s++) mdc_trainer_step(tr, 5, x0, cond, &loss[run][s], &err);
        n_params = mdc_model_n_params(m);
        ema[run] = malloc(n_params * 4);
        memcpy(ema[run], mdc_model_params(mdc_trainer_ema(tr)), n_params * 4);
        free(x0), free(cond);
        mdc_trainer_free(tr);
        mdc_model_free(m);
    }
    double rel = 0;
    for (int r = 1; r < 5; r++)
        for (int s = 0; s < 6; s++) rel = fmax(rel, fabs(loss[0][s] - loss[r][s]) / loss[0][s]);
    int rep1 = memcmp(loss[1], loss[2], sizeof loss[1]) == 0 &&
               memcmp(ema[1], ema[2], n_params * 4) == 0;
    int rep2 = memcmp(loss[3], loss[4], sizeof loss[3]) == 0 &&
               memcmp(ema[3], ema[4], n_params * 4) == 0;
    for (int r = 0; r < 5; r++) free(ema[r]);
    printf("  dropout 0.3, 6 steps: repeat at 2 threads %s, with split GEMMs %s; vs 1 thread "
           "rel %.2e\n", rep1 ? "bit-identical" : "DIFFERS", rep2 ? "bit-identical" : "DIFFERS",
           rel);
    T_CHECK(rep1 && rep2, "a repeated 2-thread run differs");
    T_CHECK(rel < 1e-5, "thread counts differ by rel %g", rel);
}

static long rss_pages(void) {
    FILE *f = fopen("/proc/self/statm", "r");
    long size = 0, rss = 0;
    if (f) {
        if (fscanf(f, "%ld %ld", &size, &rss) != 2) rss = 0;
        fclose(f);
    }
    return rss;
}

/* A smooth synthetic 17-joint clip for the data path of the memory test. */
static mdc_motion_t *wave_clip(int n) {
    mdc_motion_t *mo = mdc_motion_new(n, 17, 50.0);
    for (int f = 0; f < n; f++)
        for (int j = 0; j < 17; j++)
            for (int a = 0; a < 3; a++)
                mdc_motion_at(mo, f, j)[a] =
                    (float) (0.1 * j * (a + 1) * 0.05 + 0.2 * sin(0.05 * f * (j + 1) + a));
    return mo;
}

/* 2000 tiny steps of the mdc train loop (batch sampled from a dataset with augmentation,
 * then a trainer step, 2 threads): resident memory after step 100 and after step 2000
 * agree (no per-step allocation that is kept). */
static void test_memory_flat(void) {
    mdc_model_t *m = tiny_model(7);
    const mdc_model_config_t *c = mdc_model_get_config(m);
    mdc_train_params_t p = mdc_train_default_params();
    p.dropout = 0.1;
    p.threads = 2;
    mdc_trainer_t *tr = NULL;
    mdc_error_t err = {0};
    mdc_trainer_new(m, 8, &p, &tr, &err);
    mdc_dataset_params_t dp = mdc_dataset_default_params(c);
    dp.val_fraction = 0;
    mdc_dataset_t *ds = NULL;
    T_CHECK(mdc_dataset_new(&dp, &ds, &err) == 0, "%s", err.msg);
    mdc_motion_t *mo = wave_clip(400);
    mdc_dataset_add_motion(ds, mo, "wave", MDC_SPLIT_TRAIN, &err);
    size_t nb = 8 * (size_t) c->n_coef * c->n_feat;
    float *x0 = malloc(nb * 4), *cond = malloc(nb * 4);
    long at100 = 0, at1000 = 0;
    double loss = 0, first = 0, sum = 0;
    for (int s = 0; s < 2000; s++) {
        mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, 8, mdc_trainer_data_rng(tr), x0, cond, &err);
        mdc_trainer_step(tr, 8, x0, cond, &loss, &err);
        if (s < 50) first += loss / 50;
        if (s >= 1950) sum += loss / 50;
        if (s == 99) at100 = rss_pages();
        if (s == 999) at1000 = rss_pages();
    }
    long at2000 = rss_pages();
    printf("  RSS after 100 / 1000 / 2000 steps: %ld / %ld / %ld pages; mean loss %.4f (first "
           "50) -> %.4f (last 50)\n", at100, at1000, at2000, first, sum);
    /* a few pages of allocator warm-up are allowed in the first half, none after; under
     * AddressSanitizer freed memory sits in its quarantine, so RSS says nothing there (ASan
     * reports leaks itself) */
#if defined(__SANITIZE_ADDRESS__)
    printf("  RSS bound not checked under AddressSanitizer\n");
#else
    T_CHECK(at2000 <= at100 + 32, "RSS grew by %ld pages", at2000 - at100);
    T_CHECK(at2000 <= at1000 + 4, "RSS still growing: %ld pages from step 1000 to 2000",
            at2000 - at1000);
#endif
    T_CHECK(sum < first, "2000 steps did not lower the loss");
    free(x0), free(cond);
    mdc_motion_free(mo);
    mdc_dataset_free(ds);
    mdc_trainer_free(tr);
    mdc_model_free(m);
}

int main(void) {
    T_RUN(test_grad_tiny);
    T_RUN(test_grad_small);
    T_RUN(test_grad_threads);
    T_RUN(test_forward_matches_inference);
    T_RUN(test_threads_deterministic);
    T_RUN(test_zero_init_dynamics);
    T_RUN(test_cond_dropped_policy);
    T_RUN(test_ema_and_lr);
    T_RUN(test_resume_exact);
    T_RUN(test_memory_flat);
    return T_DONE();
}
