/*
 * train.c - training forward with saved activations, full backward, Adam, EMA, checkpoints.
 *
 * Design. The trainer never looks inside model.c: it finds every parameter by its PyTorch
 * name (mdc_model_find_tensor) and addresses its gradient at the same offset in a gradient
 * block laid out like the parameter block, so Adam, EMA, zero-grad and checkpoint I/O are
 * single loops over n_params floats. Two layout facts of model.c's table are relied on and
 * checked at construction: each block's query/key/value weights are adjacent (one (3D, D)
 * GEMM forward, one for dW backward) and the emb_layers.1 weights and biases of all 2L
 * Stylization blocks are adjacent (one (B, D) x (D, 4LD) GEMM for every scale|shift, one for
 * its dW).
 *
 * The training forward mirrors mdc_model_forward op for op (same kernels, same order) but
 * keeps what the backward needs in ONE activation block (reference §1.11): per block its
 * input (which is also the U-Net skip source), LayerNorm statistics, q|k|v, the attention
 * probabilities, the FiLM pre-activations u, the dropped SiLU outputs, the FFN pre-GELU and
 * the gate pre-activation; and the dropout masks as multipliers. The backward walks the
 * blocks in reverse: the gradient at a second-half block's output is also the gradient of
 * the skip source it adds, collected in dskip and added when the walk reaches the first-half
 * block whose input that was; the per-sample gradient of every scale|shift lands in one
 * (B, 4LD) array, so the gradient of emb from all 2L Stylization blocks is one GEMM, then
 * SiLU', then the time MLP and (for conditioned rows) cond_embed. Backward scratch lives in
 * the same block, so a step allocates nothing.
 *
 * Threads. GEMMs alternate with row-wise parallel regions on a small fork-join pool (the
 * caller is thread 0). Each region splits by batch rows, columns or index ranges so no two
 * threads write one float; LayerNorm dgamma/dbeta use per-thread partials reduced in thread
 * order; dropout masks are per row from a stream seeded once per site and step. So a run
 * repeats bit for bit at a given thread count. GEMMs go to OpenBLAS's threads, or with
 * split_gemm to the pool as row blocks of single-threaded sgemm calls.
 *
 * Optimizer: PyTorch's Adam (torch.optim.Adam, foreach=False arithmetic): per tensor a step
 * count s, m = b1 m + (1 - b1) g, v = b2 v + (1 - b2) g^2, step_size = lr / (1 - b1^s),
 * denom = sqrt(v) / sqrt(1 - b2^s) + eps, p -= step_size m / denom. cond_embed is skipped on
 * a condition-dropped batch (PyTorch >= 2: its grad is None), see train.h.
 */
/* Nothing here reads FP exception flags or errno (Adam's sqrtf only sees v >= 0), so the
 * clamp/select comparisons may be if-converted and vectorised; results are unchanged (this
 * is not -ffast-math). GCC 12 still keeps sqrtf's errno path in Adam's loop. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#endif
#include "train.h"

#include <cblas.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diffusion.h"
#include "nn.h"
#include "nn_backward.h"
#include "safetensors.h"

#define CKPT_VERSION 1

/* ------------------------------------------------------------------ views */

typedef struct blk_view {
    float *sa_norm_w, *sa_norm_b;        /* (D) */
    float *wqkv;                         /* (3D, D) query|key|value */
    float *sa_sn_w, *sa_sn_b;            /* (D) */
    float *sa_out_w, *sa_out_b;          /* (D, D), (D) */
    float *ff_w1, *ff_b1;                /* (FF, D), (FF) */
    float *ff_w2, *ff_b2;                /* (D, FF), (D) */
    float *ff_sn_w, *ff_sn_b;            /* (D) */
    float *ff_out_w, *ff_out_b;          /* (D, D), (D) */
    float *gate_w, *gate_b;              /* (D, 2D), (D) or NULL */
} blk_view_t;

typedef struct pool pool_t;

typedef struct blk_act {
    float *hin;              /* (M, D) block input = skip source */
    float *ln_mean, *ln_rstd; /* (M) pre-attention LayerNorm */
    float *n;                /* (M, D) LN(hin) */
    float *qkv;              /* (M, 3D) */
    float *probs;            /* (B, H, K, K) softmax before dropout */
    float *amask;            /* (B, H, K, K) dropout multipliers or NULL */
    float *y;                /* (M, D) attention output */
    float *sa_mean, *sa_rstd; /* (M) Stylization LayerNorm */
    float *sa_u;             /* (M, D) FiLM output before SiLU */
    float *sa_s;             /* (M, D) SiLU(u) * mask */
    float *sa_mask;          /* (M, D) or NULL */
    float *a;                /* (M, D) SA sub-block output (with residual) */
    float *z1;               /* (M, FF) linear1 output, pre-GELU */
    float *g1;               /* (M, FF) GELU(z1) * mask */
    float *ff_mask;          /* (M, FF) or NULL */
    float *z2;               /* (M, D) linear2 output */
    float *ff_mean, *ff_rstd; /* (M) */
    float *ff_u, *ff_s;      /* (M, D) */
    float *ff_smask;         /* (M, D) or NULL */
    float *f;                /* (M, D) FFN sub-block output (with residual) */
    float *zg;               /* (M, D) gate pre-activation or NULL */
} blk_act_t;

struct mdc_trainer {
    mdc_model_t *m, *ema;
    mdc_model_config_t cfg;
    mdc_train_params_t p;
    float dropout;
    int max_batch;
    mdc_schedule_t sched;
    mdc_rng_t rng, data_rng;

    float *params;  /* the model's block */
    size_t n_params;
    float *grads;   /* (n_params) */
    float *adam_m;  /* (n_params) */
    float *adam_v;  /* (n_params) */
    int n_tensors;
    size_t *t_off, *t_numel; /* (n_tensors) */
    int64_t *t_step;         /* (n_tensors) Adam step count per tensor */
    unsigned char *t_is_cond; /* (n_tensors) 1 for cond_embed.* */
    int64_t steps;
    int cond_grad;            /* last grad call reached cond_embed */

    /* parameter views */
    float *seq_emb, *je_w, *je_b, *ce_w, *ce_b, *te0_w, *te0_b, *te2_w, *te2_b;
    float *emb_w_all, *emb_b_all, *out_w, *out_b;
    blk_view_t *bv;

    /* the activation block */
    float *act;
    size_t act_floats;
    float *xt, *cond, *target;     /* (M, F), (B, K*F), (M, F) copies of the inputs */
    unsigned char *hc;             /* (B) rows that use the condition */
    int *tt;                       /* (B) */
    float *tsin, *th_pre, *th;     /* (B, D) */
    float *emb, *cemb, *semb;      /* (B, D) */
    float *E;                      /* (B, 4LD) scale|shift of every Stylization */
    float *hout;                   /* (M, D) last block output */
    float *eps;                    /* (M, F) prediction */
    blk_act_t *ba;                 /* (L) */
    /* backward scratch */
    float *deps, *dh, *da, *df, *dt1, *dt2, *dqkv, *dz1, *dE, *dsemb, *demb, *dth, *dskip;
    float *att_scratch;            /* (threads, K, K) */
    float *ln_part;                /* (threads, 2D) LayerNorm dgamma|dbeta partials */
    pool_t *pool;
    int nth;
};

mdc_train_params_t mdc_train_default_params(void) {
    mdc_train_params_t p;
    memset(&p, 0, sizeof p);
    p.lr = 3e-4;
    p.beta1 = 0.9;
    p.beta2 = 0.999;
    p.adam_eps = 1e-8;
    p.ema_decay = 0.995;
    p.ema_start = 2000;
    p.cond_keep = 0.8;
    p.dropout = -1.0;
    p.steps_per_epoch = 781;
    const int ms[] = {75, 150, 225, 275, 350, 450};
    p.n_milestones = 6;
    for (int i = 0; i < 6; i++) p.milestones[i] = ms[i];
    p.gamma = 0.9;
    p.seed = 0;
    p.threads = 1;
    return p;
}

static float *find(mdc_model_t *m, const char *name, int *ok) {
    mdc_tensor_t t;
    if (mdc_model_find_tensor(m, name, &t) < 0) {
        *ok = 0;
        return NULL;
    }
    return t.data;
}

static float *findf(mdc_model_t *m, int *ok, const char *fmt, int i, const char *what) {
    char name[160];
    snprintf(name, sizeof name, fmt, i, what);
    return find(m, name, ok);
}

#define G(tr, ptr) ((tr)->grads + ((ptr) - (tr)->params))

static int bind_views(mdc_trainer_t *tr, mdc_error_t *err) {
    mdc_model_t *m = tr->m;
    const mdc_model_config_t *c = &tr->cfg;
    const size_t D = c->latent, L = c->n_blocks;
    int ok = 1;
    tr->seq_emb = find(m, "sequence_embedding", &ok);
    tr->je_w = find(m, "joint_embed.weight", &ok);
    tr->je_b = find(m, "joint_embed.bias", &ok);
    if (c->cond) {
        tr->ce_w = find(m, "cond_embed.weight", &ok);
        tr->ce_b = find(m, "cond_embed.bias", &ok);
    }
    const char *tp = c->temb == MDC_TEMB_MDM ? "embed_timestep.time_embed" : "time_embed";
    char nm[128];
    snprintf(nm, sizeof nm, "%s.0.weight", tp), tr->te0_w = find(m, nm, &ok);
    snprintf(nm, sizeof nm, "%s.0.bias", tp), tr->te0_b = find(m, nm, &ok);
    snprintf(nm, sizeof nm, "%s.2.weight", tp), tr->te2_w = find(m, nm, &ok);
    snprintf(nm, sizeof nm, "%s.2.bias", tp), tr->te2_b = find(m, nm, &ok);
    tr->out_w = find(m, "out.weight", &ok);
    tr->out_b = find(m, "out.bias", &ok);
    const char *B = "temporal_decoder_blocks.%d.%s";
    int layout_ok = 1;
    for (size_t i = 0; i < L; i++) {
        blk_view_t *v = &tr->bv[i];
        int ii = (int) i;
        v->sa_norm_w = findf(m, &ok, B, ii, "sa_block.norm.weight");
        v->sa_norm_b = findf(m, &ok, B, ii, "sa_block.norm.bias");
        float *wq = findf(m, &ok, B, ii, "sa_block.query.weight");
        float *wk = findf(m, &ok, B, ii, "sa_block.key.weight");
        float *wv = findf(m, &ok, B, ii, "sa_block.value.weight");
        if (ok && (wk != wq + D * D || wv != wk + D * D)) layout_ok = 0;
        v->wqkv = wq;
        v->sa_sn_w = findf(m, &ok, B, ii, "sa_block.proj_out.norm.weight");
        v->sa_sn_b = findf(m, &ok, B, ii, "sa_block.proj_out.norm.bias");
        v->sa_out_w = findf(m, &ok, B, ii, "sa_block.proj_out.out_layers.2.weight");
        v->sa_out_b = findf(m, &ok, B, ii, "sa_block.proj_out.out_layers.2.bias");
        v->ff_w1 = findf(m, &ok, B, ii, "ffn.linear1.weight");
        v->ff_b1 = findf(m, &ok, B, ii, "ffn.linear1.bias");
        v->ff_w2 = findf(m, &ok, B, ii, "ffn.linear2.weight");
        v->ff_b2 = findf(m, &ok, B, ii, "ffn.linear2.bias");
        v->ff_sn_w = findf(m, &ok, B, ii, "ffn.proj_out.norm.weight");
        v->ff_sn_b = findf(m, &ok, B, ii, "ffn.proj_out.norm.bias");
        v->ff_out_w = findf(m, &ok, B, ii, "ffn.proj_out.out_layers.2.weight");
        v->ff_out_b = findf(m, &ok, B, ii, "ffn.proj_out.out_layers.2.bias");
        if (c->gate) {
            v->gate_w = findf(m, &ok, B, ii, "feature_fusion_gate.0.weight");
            v->gate_b = findf(m, &ok, B, ii, "feature_fusion_gate.0.bias");
        }
        float *ew_sa = findf(m, &ok, B, ii, "sa_block.proj_out.emb_layers.1.weight");
        float *ew_ff = findf(m, &ok, B, ii, "ffn.proj_out.emb_layers.1.weight");
        float *eb_sa = findf(m, &ok, B, ii, "sa_block.proj_out.emb_layers.1.bias");
        float *eb_ff = findf(m, &ok, B, ii, "ffn.proj_out.emb_layers.1.bias");
        if (!ok) break;
        if (i == 0) tr->emb_w_all = ew_sa, tr->emb_b_all = eb_sa;
        if (ew_sa != tr->emb_w_all + (2 * i) * 2 * D * D ||
            ew_ff != tr->emb_w_all + (2 * i + 1) * 2 * D * D ||
            eb_sa != tr->emb_b_all + (2 * i) * 2 * D || eb_ff != tr->emb_b_all + (2 * i + 1) * 2 * D)
            layout_ok = 0;
    }
    if (!ok) return mdc_error_set(err, MDC_ENOTFOUND, "trainer: the model lacks a tensor it needs");
    if (!layout_ok)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "trainer: model tensor layout changed (q|k|v or Stylization emb "
                             "weights not adjacent)");
    return MDC_OK;
}

/* Lays out the activation block: with base == NULL only counts floats. */
static size_t layout_act(mdc_trainer_t *tr, float *base) {
    const mdc_model_config_t *c = &tr->cfg;
    const size_t B = tr->max_batch, D = c->latent, FF = c->ffn, K = c->n_coef, F = c->n_feat;
    const size_t L = c->n_blocks, H = c->heads, M = B * K;
    const int drop = tr->dropout > 0.0f;
    size_t off = 0;
#define TAKE(ptr, n)                                                                           \
    do {                                                                                       \
        size_t n_ = ((size_t) (n) + 15) / 16 * 16;                                             \
        if (base) (ptr) = base + off;                                                          \
        off += n_;                                                                             \
    } while (0)
    TAKE(tr->xt, M * F);
    TAKE(tr->cond, B * K * F);
    TAKE(tr->target, M * F);
    TAKE(tr->tsin, B * D);
    TAKE(tr->th_pre, B * D);
    TAKE(tr->th, B * D);
    TAKE(tr->emb, B * D);
    TAKE(tr->cemb, B * D);
    TAKE(tr->semb, B * D);
    TAKE(tr->E, B * 4 * L * D);
    TAKE(tr->hout, M * D);
    TAKE(tr->eps, M * F);
    for (size_t i = 0; i < L; i++) {
        blk_act_t *a = &tr->ba[i];
        TAKE(a->hin, M * D);
        TAKE(a->ln_mean, M);
        TAKE(a->ln_rstd, M);
        TAKE(a->n, M * D);
        TAKE(a->qkv, M * 3 * D);
        TAKE(a->probs, B * H * K * K);
        if (drop) TAKE(a->amask, B * H * K * K);
        TAKE(a->y, M * D);
        TAKE(a->sa_mean, M);
        TAKE(a->sa_rstd, M);
        TAKE(a->sa_u, M * D);
        TAKE(a->sa_s, M * D);
        if (drop) TAKE(a->sa_mask, M * D);
        TAKE(a->a, M * D);
        TAKE(a->z1, M * FF);
        TAKE(a->g1, M * FF);
        if (drop) TAKE(a->ff_mask, M * FF);
        TAKE(a->z2, M * D);
        TAKE(a->ff_mean, M);
        TAKE(a->ff_rstd, M);
        TAKE(a->ff_u, M * D);
        TAKE(a->ff_s, M * D);
        if (drop) TAKE(a->ff_smask, M * D);
        TAKE(a->f, M * D);
        if (c->gate) TAKE(a->zg, M * D);
    }
    TAKE(tr->deps, M * F);
    TAKE(tr->dh, M * D);
    TAKE(tr->da, M * D);
    TAKE(tr->df, M * D);
    TAKE(tr->dt1, M * D);
    TAKE(tr->dt2, M * D);
    TAKE(tr->dqkv, M * 3 * D);
    TAKE(tr->dz1, M * FF);
    TAKE(tr->dE, B * 4 * L * D);
    TAKE(tr->dsemb, B * D);
    TAKE(tr->demb, B * D);
    TAKE(tr->dth, B * D);
    TAKE(tr->dskip, (L / 2 > 0 ? L / 2 : 1) * M * D);
    TAKE(tr->att_scratch, (size_t) tr->nth * K * K);
    TAKE(tr->ln_part, (size_t) tr->nth * 2 * D);
#undef TAKE
    return off;
}

static int pool_start(mdc_trainer_t *tr, int n);
static void pool_stop(pool_t *p);

int mdc_trainer_new(mdc_model_t *m, int max_batch, const mdc_train_params_t *p,
                    mdc_trainer_t **out, mdc_error_t *err) {
    *out = NULL;
    if (!m || max_batch < 1 || !p)
        return mdc_error_set(err, MDC_EINVAL, "trainer: model, max_batch >= 1 and params needed");
    if (!(p->lr >= 0) || !(p->beta1 >= 0 && p->beta1 < 1) || !(p->beta2 >= 0 && p->beta2 < 1) ||
        !(p->adam_eps > 0) || !(p->ema_decay >= 0 && p->ema_decay <= 1) || p->ema_start < 0 ||
        !(p->cond_keep >= 0 && p->cond_keep <= 1) || !(p->dropout < 1) ||
        p->steps_per_epoch < 1 || p->n_milestones < 0 ||
        p->n_milestones > MDC_TRAIN_MAX_MILESTONES || !(p->gamma > 0) || p->threads < 1 ||
        p->threads > 64)
        return mdc_error_set(err, MDC_EINVAL,
                             "trainer: a parameter is out of range (lr >= 0, betas in [0,1), "
                             "eps > 0, decay in [0,1], cond_keep in [0,1], dropout < 1, "
                             "steps_per_epoch >= 1, gamma > 0, threads 1..64)");
    mdc_trainer_t *tr = calloc(1, sizeof *tr);
    if (!tr) return mdc_error_set(err, MDC_ENOMEM, "out of memory for the trainer");
    tr->m = m;
    tr->cfg = *mdc_model_get_config(m);
    tr->p = *p;
    tr->dropout = p->dropout < 0 ? tr->cfg.dropout : (float) p->dropout;
    tr->max_batch = max_batch;
    tr->nth = p->threads;
    tr->params = mdc_model_params(m);
    tr->n_params = mdc_model_n_params(m);
    int rc = mdc_schedule_init(&tr->sched, tr->cfg.schedule, tr->cfg.n_steps, err);
    if (rc < 0) {
        free(tr);
        return rc;
    }
    tr->bv = calloc((size_t) tr->cfg.n_blocks, sizeof *tr->bv);
    tr->ba = calloc((size_t) tr->cfg.n_blocks, sizeof *tr->ba);
    tr->n_tensors = mdc_model_n_tensors(m);
    tr->t_off = calloc((size_t) tr->n_tensors, sizeof *tr->t_off);
    tr->t_numel = calloc((size_t) tr->n_tensors, sizeof *tr->t_numel);
    tr->t_step = calloc((size_t) tr->n_tensors, sizeof *tr->t_step);
    tr->t_is_cond = calloc((size_t) tr->n_tensors, 1);
    const size_t pbytes = (tr->n_params * sizeof(float) + 63) / 64 * 64;
    tr->grads = aligned_alloc(64, 3 * pbytes);
    if (!tr->bv || !tr->ba || !tr->t_off || !tr->t_numel || !tr->t_step || !tr->t_is_cond ||
        !tr->grads) {
        mdc_trainer_free(tr);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for gradients and Adam moments");
    }
    memset(tr->grads, 0, 3 * pbytes);
    tr->adam_m = tr->grads + pbytes / sizeof(float);
    tr->adam_v = tr->adam_m + pbytes / sizeof(float);
    for (int i = 0; i < tr->n_tensors; i++) {
        mdc_tensor_t t;
        mdc_model_tensor(m, i, &t);
        tr->t_off[i] = (size_t) (t.data - tr->params);
        tr->t_numel[i] = t.numel;
        tr->t_is_cond[i] = strncmp(t.name, "cond_embed.", 11) == 0;
    }
    if ((rc = bind_views(tr, err)) < 0) {
        mdc_trainer_free(tr);
        return rc;
    }
    tr->act_floats = layout_act(tr, NULL);
    tr->act = aligned_alloc(64, tr->act_floats * sizeof(float));
    tr->hc = calloc((size_t) max_batch, 1);
    tr->tt = calloc((size_t) max_batch, sizeof *tr->tt);
    if (!tr->act || !tr->hc || !tr->tt) {
        size_t mb = tr->act_floats * sizeof(float) >> 20;
        mdc_trainer_free(tr);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for %zu MB of activations", mb);
    }
    memset(tr->act, 0, tr->act_floats * sizeof(float));
    layout_act(tr, tr->act);
    if ((rc = mdc_model_new(&tr->cfg, &tr->ema, err)) < 0) {
        mdc_trainer_free(tr);
        return rc;
    }
    memcpy(mdc_model_params(tr->ema), tr->params, tr->n_params * sizeof(float));
    if (pool_start(tr, tr->nth) < 0) {
        mdc_trainer_free(tr);
        return mdc_error_set(err, MDC_ENOMEM, "trainer: cannot start %d threads", tr->nth);
    }
    mdc_rng_seed_stream(&tr->rng, p->seed, 1);
    mdc_rng_seed_stream(&tr->data_rng, p->seed, 2);
    *out = tr;
    return MDC_OK;
}

void mdc_trainer_free(mdc_trainer_t *tr) {
    if (!tr) return;
    pool_stop(tr->pool);
    mdc_schedule_close(&tr->sched);
    mdc_model_free(tr->ema);
    free(tr->act);
    free(tr->hc);
    free(tr->tt);
    free(tr->grads);
    free(tr->t_off);
    free(tr->t_numel);
    free(tr->t_step);
    free(tr->t_is_cond);
    free(tr->bv);
    free(tr->ba);
    free(tr);
}

/* ------------------------------------------------------------------ thread pool */

/* Fork-join over the trainer's threads: the caller runs part 0 and waits for the others.
 * GEMMs run between parallel regions on OpenBLAS's own threads, so the two never compete
 * for the cores. Every region splits its work by a fixed rule (batch rows, or columns, or
 * index ranges) and never lets two threads write one float, so results do not depend on
 * scheduling; they do depend on the thread count only where per-thread partial sums of a
 * LayerNorm's dgamma/dbeta are reduced (in thread order, after the join). */
typedef void (*par_fn)(mdc_trainer_t *tr, const void *arg, int tid, int nth);

struct pool {
    int n;
    pthread_t *th;
    struct wk { struct mdc_trainer *tr; int tid; } *wk;
    pthread_mutex_t mu;
    pthread_cond_t go, done;
    unsigned gen;
    int pending, quit, started;
    par_fn fn;
    const void *arg;
};

static void *worker(void *p_) {
    struct wk *w = p_;
    pool_t *p = w->tr->pool;
    unsigned seen = 0;
    for (;;) {
        pthread_mutex_lock(&p->mu);
        while (!p->quit && p->gen == seen) pthread_cond_wait(&p->go, &p->mu);
        if (p->quit) {
            pthread_mutex_unlock(&p->mu);
            return NULL;
        }
        seen = p->gen;
        par_fn fn = p->fn;
        const void *arg = p->arg;
        pthread_mutex_unlock(&p->mu);
        fn(w->tr, arg, w->tid, p->n);
        pthread_mutex_lock(&p->mu);
        if (--p->pending == 0) pthread_cond_signal(&p->done);
        pthread_mutex_unlock(&p->mu);
    }
}

static void par(mdc_trainer_t *tr, par_fn fn, const void *arg) {
    pool_t *p = tr->pool;
    if (!p || p->n == 1) {
        fn(tr, arg, 0, 1);
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->fn = fn, p->arg = arg, p->pending = p->n - 1, p->gen++;
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    fn(tr, arg, 0, p->n);
    pthread_mutex_lock(&p->mu);
    while (p->pending > 0) pthread_cond_wait(&p->done, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

static int pool_start(mdc_trainer_t *tr, int n) {
    pool_t *p = calloc(1, sizeof *p);
    if (!p) return MDC_ENOMEM;
    tr->pool = p;
    p->n = n;
    if (n == 1) return MDC_OK;
    p->th = calloc((size_t) n, sizeof *p->th);
    p->wk = calloc((size_t) n, sizeof *p->wk);
    if (!p->th || !p->wk) return MDC_ENOMEM;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->go, NULL);
    pthread_cond_init(&p->done, NULL);
    p->started = 1;
    for (int i = 1; i < n; i++) {
        p->wk[i].tr = tr, p->wk[i].tid = i;
        if (pthread_create(&p->th[i], NULL, worker, &p->wk[i]) != 0) {
            p->n = i; /* run with the threads we got */
            break;
        }
    }
    return MDC_OK;
}

static void pool_stop(pool_t *p) {
    if (!p) return;
    if (p->started) {
        pthread_mutex_lock(&p->mu);
        p->quit = 1;
        pthread_cond_broadcast(&p->go);
        pthread_mutex_unlock(&p->mu);
        for (int i = 1; i < p->n; i++) pthread_join(p->th[i], NULL);
        pthread_mutex_destroy(&p->mu);
        pthread_cond_destroy(&p->go);
        pthread_cond_destroy(&p->done);
    }
    free(p->th);
    free(p->wk);
    free(p);
}

static void range(size_t n, int tid, int nth, size_t *lo, size_t *hi) {
    *lo = n * (size_t) tid / (size_t) nth;
    *hi = n * (size_t) (tid + 1) / (size_t) nth;
}

/* ------------------------------------------------------------------ GEMM helpers */

/* The three GEMM shapes of a Linear's forward and backward. With params.split_gemm the
 * trainer splits each over its own threads (rows of C for NT/NN, rows of dW for TN), each
 * part one single-threaded sgemm (the caller sets OpenBLAS to one thread): then no OpenBLAS
 * worker spins on a core while the row-wise regions need it. The split is fixed for a thread
 * count, so runs repeat bit for bit; it may differ from an unsplit GEMM by float round-off
 * (OpenBLAS blocks a smaller M differently). */
enum { G_NT, G_NN, G_TN };
typedef struct gemm_job {
    int kind;
    float *C;
    size_t ldc;
    const float *A;
    size_t lda;
    const float *W;
    size_t ldw;
    size_t M, N, K;
    float beta;
} gemm_job_t;

static void gemm_run(const gemm_job_t *g, size_t lo, size_t hi) {
    if (hi <= lo) return;
    const int n = (int) (hi - lo);
    switch (g->kind) {
    case G_NT: /* C (M, N) = A (M, K) W^T, rows [lo, hi) of C */
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, (int) g->N, (int) g->K, 1.0f,
                    g->A + lo * g->lda, (int) g->lda, g->W, (int) g->ldw, g->beta,
                    g->C + lo * g->ldc, (int) g->ldc);
        break;
    case G_NN: /* C (M, N) = A (M, K) W (K, N), rows [lo, hi) of C */
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, (int) g->N, (int) g->K, 1.0f,
                    g->A + lo * g->lda, (int) g->lda, g->W, (int) g->ldw, g->beta,
                    g->C + lo * g->ldc, (int) g->ldc);
        break;
    default: /* C (M, N) += A^T W, A (K, M), W (K, N): rows [lo, hi) of C = columns of A */
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, n, (int) g->N, (int) g->K, 1.0f,
                    g->A + lo, (int) g->lda, g->W, (int) g->ldw, g->beta, g->C + lo * g->ldc,
                    (int) g->ldc);
    }
}

static void gemm_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    (void) tr;
    const gemm_job_t *g = arg;
    size_t lo, hi;
    range(g->M, tid, nth, &lo, &hi);
    gemm_run(g, lo, hi);
}

static void gemm_go(mdc_trainer_t *tr, const gemm_job_t *g) {
    if (tr->p.split_gemm && tr->pool && tr->pool->n > 1 && g->M >= 8)
        par(tr, gemm_region, g);
    else
        gemm_run(g, 0, g->M);
}

/* C (M, N) (+)= A (M, K; lda) . W^T, W (N, K; ldw). */
static void gemm_nt(mdc_trainer_t *tr, float *C, size_t ldc, const float *A, size_t lda,
                    const float *W, size_t ldw, size_t M, size_t N, size_t K, float beta) {
    gemm_job_t g = {G_NT, C, ldc, A, lda, W, ldw, M, N, K, beta};
    gemm_go(tr, &g);
}
/* C (M, K) (+)= A (M, N; lda) . W (N, K; ldw): the input gradient of a Linear. */
static void gemm_nn(mdc_trainer_t *tr, float *C, size_t ldc, const float *A, size_t lda,
                    const float *W, size_t ldw, size_t M, size_t K, size_t N, float beta) {
    gemm_job_t g = {G_NN, C, ldc, A, lda, W, ldw, M, K, N, beta};
    gemm_go(tr, &g);
}
/* dW (N, K; ldw) += dY^T (N, M; ldy) . X (M, K; ldx): the weight gradient of a Linear. */
static void gemm_tn_acc(mdc_trainer_t *tr, float *dW, size_t ldw, const float *dY, size_t ldy,
                        const float *X, size_t ldx, size_t N, size_t K, size_t M) {
    gemm_job_t g = {G_TN, dW, ldw, dY, ldy, X, ldx, N, K, M, 1.0f};
    gemm_go(tr, &g);
}
static void fill_rows(float *dst, const float *bias, size_t M, size_t N) {
    for (size_t r = 0; r < M; r++) memcpy(dst + r * N, bias, N * sizeof(float));
}

/* db (N) += column sums of dY (M, N; ld), for the columns [c0, c1). */
static void colsum_cols(float *db, const float *dY, size_t M, size_t ld, size_t c0, size_t c1) {
    for (size_t i = 0; i < M; i++) {
        const float *r = dY + i * ld;
        for (size_t o = c0; o < c1; o++) db[o] += r[o];
    }
}

/* Up to four bias gradients in one region, split by columns. */
typedef struct colsum_item {
    float *db;
    const float *dY;
    size_t M, N;
} colsum_item_t;
typedef struct colsum_job {
    int n;
    colsum_item_t c[4];
} colsum_job_t;

static void colsum_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    (void) tr;
    const colsum_job_t *j = arg;
    for (int k = 0; k < j->n; k++) {
        size_t c0, c1;
        range(j->c[k].N, tid, nth, &c0, &c1);
        colsum_cols(j->c[k].db, j->c[k].dY, j->c[k].M, j->c[k].N, c0, c1);
    }
}

/* ------------------------------------------------------------------ forward */

typedef struct fwd_job {
    int i, stage;
    size_t B;
    float *hout;
    uint64_t seed[3]; /* dropout streams of this stage; row b uses stream b */
} fwd_job_t;

/* Dropout mask of batch rows [b0, b1), each row `per` entries, row b from stream (seed, b):
 * the same mask whatever the thread count. */
static void rows_mask(float *mask, size_t b0, size_t b1, size_t per, float p, uint64_t seed) {
    for (size_t b = b0; b < b1; b++) {
        mdc_rng_t r;
        mdc_rng_seed_stream(&r, seed, b);
        mdc_nn_dropout_mask(mask + b * per, per, p, &r);
    }
}

static void fwd_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    const fwd_job_t *j = arg;
    const mdc_model_config_t *c = &tr->cfg;
    const blk_view_t *v = &tr->bv[j->i];
    blk_act_t *a = &tr->ba[j->i];
    const size_t D = c->latent, FF = c->ffn, T = c->n_coef, H = c->heads;
    const size_t ldE = (size_t) 4 * c->n_blocks * D;
    const float *E_sa = tr->E + (size_t) (2 * j->i) * 2 * D, *E_ff = E_sa + 2 * D;
    const float p = tr->dropout;
    size_t b0, b1;
    range(j->B, tid, nth, &b0, &b1);
    const size_t nb = b1 - b0, r0 = b0 * T, nr = nb * T;
    if (nb == 0) return;
    switch (j->stage) {
    case 0: /* pre-attention LayerNorm */
        mdc_nn_layernorm_forward(a->n + r0 * D, a->ln_mean + r0, a->ln_rstd + r0,
                                 a->hin + r0 * D, v->sa_norm_w, v->sa_norm_b, nr, D);
        break;
    case 1: /* attention, Stylization front, residual + bias, linear1's bias */
        if (a->amask) rows_mask(a->amask, b0, b1, H * T * T, p, j->seed[0]);
        mdc_nn_attention_forward_train(a->y + r0 * D, a->probs + b0 * H * T * T,
                                       a->qkv + r0 * 3 * D,
                                       a->amask ? a->amask + b0 * H * T * T : NULL, nb, T, H,
                                       D / H);
        mdc_nn_ln_film_silu_forward(a->sa_s + r0 * D, a->sa_u + r0 * D, a->sa_mean + r0,
                                    a->sa_rstd + r0, a->y + r0 * D, v->sa_sn_w, v->sa_sn_b,
                                    E_sa + b0 * ldE, nb, T, D, ldE);
        if (a->sa_mask) {
            rows_mask(a->sa_mask, b0, b1, T * D, p, j->seed[1]);
            mdc_nn_dropout_forward(a->sa_s + r0 * D, a->sa_s + r0 * D, a->sa_mask + r0 * D,
                                   nr * D);
        }
        for (size_t r = r0; r < r0 + nr; r++)
            for (size_t k = 0; k < D; k++) a->a[r * D + k] = a->hin[r * D + k] + v->sa_out_b[k];
        fill_rows(a->z1 + r0 * FF, v->ff_b1, nr, FF);
        break;
    case 2: /* GELU, FFN dropout, linear2's bias */
        mdc_nn_gelu_forward(a->g1 + r0 * FF, a->z1 + r0 * FF, nr * FF);
        if (a->ff_mask) {
            rows_mask(a->ff_mask, b0, b1, T * FF, p, j->seed[0]);
            mdc_nn_dropout_forward(a->g1 + r0 * FF, a->g1 + r0 * FF, a->ff_mask + r0 * FF,
                                   nr * FF);
        }
        fill_rows(a->z2 + r0 * D, v->ff_b2, nr, D);
        break;
    case 3: /* FFN Stylization front, residual + bias, gate bias */
        mdc_nn_ln_film_silu_forward(a->ff_s + r0 * D, a->ff_u + r0 * D, a->ff_mean + r0,
                                    a->ff_rstd + r0, a->z2 + r0 * D, v->ff_sn_w, v->ff_sn_b,
                                    E_ff + b0 * ldE, nb, T, D, ldE);
        if (a->ff_smask) {
            rows_mask(a->ff_smask, b0, b1, T * D, p, j->seed[1]);
            mdc_nn_dropout_forward(a->ff_s + r0 * D, a->ff_s + r0 * D, a->ff_smask + r0 * D,
                                   nr * D);
        }
        for (size_t r = r0; r < r0 + nr; r++)
            for (size_t k = 0; k < D; k++) a->f[r * D + k] = a->a[r * D + k] + v->ff_out_b[k];
        if (c->gate) fill_rows(a->zg + r0 * D, v->gate_b, nr, D);
        break;
    case 4: /* gate (or copy) into the block output */
        if (c->gate)
            mdc_nn_gate_forward(j->hout + r0 * D, a->zg + r0 * D, a->a + r0 * D, a->f + r0 * D,
                                nr * D);
        else
            memcpy(j->hout + r0 * D, a->f + r0 * D, nr * D * sizeof(float));
        break;
    }
}

static void block_forward(mdc_trainer_t *tr, int i, size_t B, float *hout) {
    const mdc_model_config_t *c = &tr->cfg;
    const blk_view_t *v = &tr->bv[i];
    blk_act_t *a = &tr->ba[i];
    const size_t D = c->latent, FF = c->ffn, T = c->n_coef, M = B * T;
    fwd_job_t j = {.i = i, .B = B, .hout = hout};
    const int drop = tr->dropout > 0.0f;
#define STAGE(s, n_seeds)                                                                      \
    do {                                                                                       \
        j.stage = (s);                                                                         \
        for (int q = 0; q < (n_seeds); q++) j.seed[q] = drop ? mdc_rng_u64(&tr->rng) : 0;      \
        par(tr, fwd_region, &j);                                                               \
    } while (0)

    /* SA: a = hin + W_o Drop(SiLU(FiLM(LN(Attn(LN(hin)))))) + b_o */
    STAGE(0, 0);
    gemm_nt(tr, a->qkv, 3 * D, a->n, D, v->wqkv, D, M, 3 * D, D, 0.0f);
    STAGE(1, 2);
    gemm_nt(tr, a->a, D, a->sa_s, D, v->sa_out_w, D, M, D, D, 1.0f);
    /* FFN: f = a + W_o Drop(SiLU(FiLM(LN(W2 Drop(GELU(W1 a + b1)) + b2)))) + b_o */
    gemm_nt(tr, a->z1, FF, a->a, D, v->ff_w1, D, M, FF, D, 1.0f);
    STAGE(2, 1);
    gemm_nt(tr, a->z2, D, a->g1, FF, v->ff_w2, FF, M, D, FF, 1.0f);
    STAGE(3, 2);
    gemm_nt(tr, a->f, D, a->ff_s, D, v->ff_out_w, D, M, D, D, 1.0f);
    if (c->gate) {
        /* W's first D columns read a, the last D read f: no concatenation */
        gemm_nt(tr, a->zg, D, a->a, D, v->gate_w, 2 * D, M, D, D, 1.0f);
        gemm_nt(tr, a->zg, D, a->f, D, v->gate_w + D, 2 * D, M, D, D, 1.0f);
    }
    STAGE(4, 0);
#undef STAGE
}

/* eps (M, F) of the network on the inputs already copied into the activation block. */
static void train_forward(mdc_trainer_t *tr, size_t B, int use_cond) {
    const mdc_model_config_t *c = &tr->cfg;
    const size_t D = c->latent, T = c->n_coef, F = c->n_feat, L = c->n_blocks, M = B * T;
    const size_t n_skip = c->skips ? L / 2 : 0;

    /* The conditioning stage is the inference forward's (nn.h); th_pre, emb and semb stay
     * for the backward. */
    const mdc_nn_embed_weights_t ew = {tr->te0_w, tr->te0_b, tr->te2_w,     tr->te2_b,
                                       tr->ce_w,  tr->ce_b,  tr->emb_w_all, tr->emb_b_all};
    const mdc_nn_embed_bufs_t eb = {tr->tsin, tr->th_pre, tr->th, tr->emb,
                                    tr->cemb, tr->semb,   tr->E};
    mdc_nn_embed_forward(&ew, &eb, tr->tt, use_cond ? tr->cond : NULL, tr->hc, B, D, T * F, L,
                         c->temb);

    float *h0 = tr->ba[0].hin;
    for (size_t b = 0; b < B; b++)
        for (size_t n = 0; n < T; n++)
            for (size_t k = 0; k < D; k++)
                h0[(b * T + n) * D + k] = tr->seq_emb[n * D + k] + tr->je_b[k];
    gemm_nt(tr, h0, D, tr->xt, F, tr->je_w, F, M, D, F, 1.0f);

    for (size_t i = 0; i < L; i++) {
        float *hout = i + 1 < L ? tr->ba[i + 1].hin : tr->hout;
        block_forward(tr, (int) i, B, hout);
        if (i >= L - n_skip) {
            const float *s = tr->ba[L - 1 - i].hin;
            for (size_t k = 0; k < M * D; k++) hout[k] += s[k];
        }
    }
    fill_rows(tr->eps, tr->out_b, M, F);
    gemm_nt(tr, tr->eps, F, tr->hout, D, tr->out_w, D, M, F, D, 1.0f);
}

/* ------------------------------------------------------------------ backward */

typedef struct bwd_job {
    int i, stage;
    size_t B;
    const float *dout;
    float *din;
} bwd_job_t;

/* LayerNorm parameter gradients of a region: straight into the gradient block with one
 * thread, else into per-thread partials reduced after the join (see ln_reduce). */
static void ln_targets(mdc_trainer_t *tr, int tid, int nth, float *dg, float *db, float **g,
                       float **b) {
    const size_t D = tr->cfg.latent;
    if (nth == 1) {
        *g = dg, *b = db;
        return;
    }
    *g = tr->ln_part + (size_t) tid * 2 * D;
    *b = *g + D;
    memset(*g, 0, 2 * D * sizeof(float));
}

static void ln_reduce(mdc_trainer_t *tr, float *dg, float *db) {
    const int nth = tr->pool ? tr->pool->n : 1;
    if (nth == 1) return;
    const size_t D = tr->cfg.latent;
    for (int t = 0; t < nth; t++) {
        const float *g = tr->ln_part + (size_t) t * 2 * D, *b = g + D;
        for (size_t k = 0; k < D; k++) dg[k] += g[k], db[k] += b[k];
    }
}

static void bwd_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    const bwd_job_t *j = arg;
    const mdc_model_config_t *c = &tr->cfg;
    const blk_view_t *v = &tr->bv[j->i];
    const blk_act_t *a = &tr->ba[j->i];
    const size_t D = c->latent, FF = c->ffn, T = c->n_coef, H = c->heads;
    const size_t ldE = (size_t) 4 * c->n_blocks * D;
    const float *E_sa = tr->E + (size_t) (2 * j->i) * 2 * D, *E_ff = E_sa + 2 * D;
    float *dE_sa = tr->dE + (size_t) (2 * j->i) * 2 * D, *dE_ff = dE_sa + 2 * D;
    float *da = tr->da, *df = tr->df, *dt1 = tr->dt1, *dt2 = tr->dt2, *dg1 = tr->dz1;
    size_t b0, b1;
    range(j->B, tid, nth, &b0, &b1);
    const size_t nb = b1 - b0, r0 = b0 * T, nr = nb * T, e0 = r0 * D, ne = nr * D;
    float *lg, *lb;
    if (nb == 0) {
        if (j->stage == 2 || j->stage == 4 || j->stage == 5) /* partials must be zero */
            ln_targets(tr, tid, nth, NULL, NULL, &lg, &lb);
        return;
    }
    switch (j->stage) {
    case 0: /* gate: da, df, dzg (= dt1) set, not accumulated */
        if (c->gate) {
            mdc_nn_gate_backward_set(dt1 + e0, da + e0, df + e0, j->dout + e0, a->zg + e0,
                                     a->a + e0, a->f + e0, ne);
        } else {
            memcpy(da + e0, j->dout + e0, ne * sizeof(float));
            memcpy(df + e0, j->dout + e0, ne * sizeof(float));
        }
        break;
    case 1: /* FFN residual: da += df (the gate-free da already holds dout == df) */
        if (c->gate)
            for (size_t k = e0; k < e0 + ne; k++) da[k] += df[k];
        break;
    case 2: /* d(ff_s) -> mask -> Stylization front backward -> dz2 (dt2) */
        if (a->ff_smask)
            for (size_t k = e0; k < e0 + ne; k++) dt1[k] *= a->ff_smask[k];
        memset(dt2 + e0, 0, ne * sizeof(float));
        ln_targets(tr, tid, nth, G(tr, v->ff_sn_w), G(tr, v->ff_sn_b), &lg, &lb);
        mdc_nn_ln_film_silu_backward(dt2 + e0, lg, lb, dE_ff + b0 * ldE, dt1 + e0, a->z2 + e0,
                                     a->ff_u + e0, a->ff_mean + r0, a->ff_rstd + r0, v->ff_sn_w,
                                     v->ff_sn_b, E_ff + b0 * ldE, nb, T, D, ldE);
        break;
    case 3: /* d g1 -> mask -> GELU' */
        mdc_nn_gelu_backward_mask(dg1 + r0 * FF, dg1 + r0 * FF,
                                  a->ff_mask ? a->ff_mask + r0 * FF : NULL, a->z1 + r0 * FF,
                                  nr * FF);
        break;
    case 4: /* SA: din = da; d(sa_s) -> mask -> Stylization front -> dy -> attention */
        memcpy(j->din + e0, da + e0, ne * sizeof(float));
        if (a->sa_mask)
            for (size_t k = e0; k < e0 + ne; k++) dt1[k] *= a->sa_mask[k];
        memset(dt2 + e0, 0, ne * sizeof(float));
        ln_targets(tr, tid, nth, G(tr, v->sa_sn_w), G(tr, v->sa_sn_b), &lg, &lb);
        mdc_nn_ln_film_silu_backward(dt2 + e0, lg, lb, dE_sa + b0 * ldE, dt1 + e0, a->y + e0,
                                     a->sa_u + e0, a->sa_mean + r0, a->sa_rstd + r0, v->sa_sn_w,
                                     v->sa_sn_b, E_sa + b0 * ldE, nb, T, D, ldE);
        memset(tr->dqkv + 3 * e0, 0, 3 * ne * sizeof(float));
        mdc_nn_attention_backward(tr->dqkv + 3 * e0, tr->att_scratch + (size_t) tid * T * T,
                                  dt2 + e0, a->qkv + 3 * e0, a->probs + b0 * H * T * T,
                                  a->amask ? a->amask + b0 * H * T * T : NULL, nb, T, H, D / H);
        break;
    case 5: /* pre-attention LayerNorm backward into din */
        ln_targets(tr, tid, nth, G(tr, v->sa_norm_w), G(tr, v->sa_norm_b), &lg, &lb);
        mdc_nn_layernorm_backward(j->din + e0, lg, lb, dt1 + e0, a->hin + e0, a->ln_mean + r0,
                                  a->ln_rstd + r0, v->sa_norm_w, nr, D);
        break;
    }
}

/* Gradient dout (M, D) at block i's output (before any skip add) -> din (M, D) (overwritten:
 * the gradient at the block input through the block). Parameter gradients accumulate.
 * dout is read only in the first region, so din may be dout. */
static void block_backward(mdc_trainer_t *tr, int i, size_t B, const float *dout, float *din) {
    const mdc_model_config_t *c = &tr->cfg;
    const blk_view_t *v = &tr->bv[i];
    const blk_act_t *a = &tr->ba[i];
    const size_t D = c->latent, FF = c->ffn, T = c->n_coef, M = B * T;
    float *da = tr->da, *df = tr->df, *dt1 = tr->dt1, *dt2 = tr->dt2, *dg1 = tr->dz1;
    bwd_job_t j = {.i = i, .B = B, .dout = dout, .din = din};
    colsum_job_t cs = {0};

    /* gate */
    j.stage = 0;
    par(tr, bwd_region, &j);
    if (c->gate) {
        float *dzg = dt1;
        gemm_tn_acc(tr, G(tr, v->gate_w), 2 * D, dzg, D, a->a, D, D, D, M);
        gemm_tn_acc(tr, G(tr, v->gate_w) + D, 2 * D, dzg, D, a->f, D, D, D, M);
        gemm_nn(tr, da, D, dzg, D, v->gate_w, 2 * D, M, D, D, 1.0f);
        gemm_nn(tr, df, D, dzg, D, v->gate_w + D, 2 * D, M, D, D, 1.0f);
        cs.c[cs.n++] = (colsum_item_t){G(tr, v->gate_b), dzg, M, D};
        par(tr, colsum_region, &cs); /* before dt1 is reused */
        cs.n = 0;
    }
    /* FFN: f = a + out(ff_s) */
    j.stage = 1;
    par(tr, bwd_region, &j);
    gemm_tn_acc(tr, G(tr, v->ff_out_w), D, df, D, a->ff_s, D, D, D, M);
    cs.c[cs.n++] = (colsum_item_t){G(tr, v->ff_out_b), df, M, D};
    gemm_nn(tr, dt1, D, df, D, v->ff_out_w, D, M, D, D, 0.0f); /* d(ff_s) */
    j.stage = 2;
    par(tr, bwd_region, &j);
    ln_reduce(tr, G(tr, v->ff_sn_w), G(tr, v->ff_sn_b));
    gemm_tn_acc(tr, G(tr, v->ff_w2), FF, dt2, D, a->g1, FF, D, FF, M);
    cs.c[cs.n++] = (colsum_item_t){G(tr, v->ff_b2), dt2, M, D};
    gemm_nn(tr, dg1, FF, dt2, D, v->ff_w2, FF, M, FF, D, 0.0f);
    j.stage = 3;
    par(tr, bwd_region, &j);
    gemm_tn_acc(tr, G(tr, v->ff_w1), D, dg1, FF, a->a, D, FF, D, M);
    cs.c[cs.n++] = (colsum_item_t){G(tr, v->ff_b1), dg1, M, FF};
    gemm_nn(tr, da, D, dg1, FF, v->ff_w1, D, M, D, FF, 1.0f);
    /* SA: a = hin + out(sa_s) */
    gemm_tn_acc(tr, G(tr, v->sa_out_w), D, da, D, a->sa_s, D, D, D, M);
    cs.c[cs.n++] = (colsum_item_t){G(tr, v->sa_out_b), da, M, D};
    par(tr, colsum_region, &cs); /* df, dt2, dg1, da are all final here */
    gemm_nn(tr, dt1, D, da, D, v->sa_out_w, D, M, D, D, 0.0f); /* d(sa_s) */
    j.stage = 4;
    par(tr, bwd_region, &j);
    ln_reduce(tr, G(tr, v->sa_sn_w), G(tr, v->sa_sn_b));
    gemm_tn_acc(tr, G(tr, v->wqkv), D, tr->dqkv, 3 * D, a->n, D, 3 * D, D, M);
    gemm_nn(tr, dt1, D, tr->dqkv, 3 * D, v->wqkv, D, M, D, 3 * D, 0.0f); /* d n */
    j.stage = 5;
    par(tr, bwd_region, &j);
    ln_reduce(tr, G(tr, v->sa_norm_w), G(tr, v->sa_norm_b));
}

static void train_backward(mdc_trainer_t *tr, size_t B, int use_cond) {
    const mdc_model_config_t *c = &tr->cfg;
    const size_t D = c->latent, T = c->n_coef, F = c->n_feat, L = c->n_blocks, M = B * T;
    const size_t n_skip = c->skips ? L / 2 : 0, MD = M * D;

    /* output Linear */
    gemm_tn_acc(tr, G(tr, tr->out_w), D, tr->deps, F, tr->hout, D, F, D, M);
    colsum_cols(G(tr, tr->out_b), tr->deps, M, F, 0, F);
    float *dh = tr->dh;
    gemm_nn(tr, dh, D, tr->deps, F, tr->out_w, D, M, D, F, 0.0f);

    memset(tr->dE, 0, B * 4 * L * D * sizeof(float));
    /* Walk the blocks backwards; dh is the gradient at the current block's output. A
     * second-half block's output gradient is also its skip source's. */
    for (size_t ii = L; ii-- > 0;) {
        if (ii >= L - n_skip) memcpy(tr->dskip + (L - 1 - ii) * MD, dh, MD * sizeof(float));
        block_backward(tr, (int) ii, B, dh, dh);
        if (ii < n_skip) {
            const float *s = tr->dskip + ii * MD;
            for (size_t k = 0; k < MD; k++) dh[k] += s[k];
        }
    }

    /* input: h0 = joint_embed(x) + sequence_embedding */
    gemm_tn_acc(tr, G(tr, tr->je_w), F, dh, D, tr->xt, F, D, F, M);
    colsum_job_t cs = {0};
    cs.c[cs.n++] = (colsum_item_t){G(tr, tr->je_b), dh, M, D};
    par(tr, colsum_region, &cs);
    float *dseq = G(tr, tr->seq_emb);
    for (size_t b = 0; b < B; b++)
        for (size_t n = 0; n < T; n++)
            for (size_t k = 0; k < D; k++) dseq[n * D + k] += dh[(b * T + n) * D + k];

    /* emb: E = semb W_all^T + b_all; semb = SiLU(emb) */
    gemm_tn_acc(tr, G(tr, tr->emb_w_all), D, tr->dE, 4 * L * D, tr->semb, D, 4 * L * D, D, B);
    colsum_cols(G(tr, tr->emb_b_all), tr->dE, B, 4 * L * D, 0, 4 * L * D);
    gemm_nn(tr, tr->dsemb, D, tr->dE, 4 * L * D, tr->emb_w_all, D, B, D, 4 * L * D, 0.0f);
    memset(tr->demb, 0, B * D * sizeof(float));
    mdc_nn_silu_backward(tr->demb, tr->dsemb, tr->emb, B * D);

    /* time MLP: emb = te2(SiLU(te0(tsin))) (+ cemb) */
    memset(tr->dth, 0, B * D * sizeof(float));
    mdc_nn_linear_backward(tr->dth, G(tr, tr->te2_w), G(tr, tr->te2_b), tr->demb, tr->th,
                           tr->te2_w, B, D, D);
    memset(tr->dsemb, 0, B * D * sizeof(float)); /* reused: d th_pre */
    mdc_nn_silu_backward(tr->dsemb, tr->dth, tr->th_pre, B * D);
    mdc_nn_linear_backward(NULL, G(tr, tr->te0_w), G(tr, tr->te0_b), tr->dsemb, tr->tsin,
                           tr->te0_w, B, D, D);
    /* cond_embed, over the conditioned rows only */
    if (use_cond) {
        for (size_t b = 0; b < B; b++)
            if (!tr->hc[b]) memset(tr->demb + b * D, 0, D * sizeof(float));
        mdc_nn_linear_backward(NULL, G(tr, tr->ce_w), G(tr, tr->ce_b), tr->demb, tr->cond,
                               tr->ce_w, B, T * F, D);
    }
}

/* ------------------------------------------------------------------ steps */

/* Loss and gradients for the inputs already in the activation block. */
static void zero_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    (void) arg;
    size_t lo, hi;
    range(tr->n_params, tid, nth, &lo, &hi);
    memset(tr->grads + lo, 0, (hi - lo) * sizeof(float));
}

static double grad_internal(mdc_trainer_t *tr, size_t B, int use_cond) {
    const size_t n = B * tr->cfg.n_coef * tr->cfg.n_feat;
    par(tr, zero_region, NULL);
    train_forward(tr, B, use_cond);
    double loss = mdc_nn_mse_forward_backward(tr->deps, tr->eps, tr->target, n);
    train_backward(tr, B, use_cond);
    tr->cond_grad = use_cond;
    return loss;
}

static int check_batch(const mdc_trainer_t *tr, int B, mdc_error_t *err) {
    if (B < 1 || B > tr->max_batch)
        return mdc_error_set(err, MDC_EINVAL, "trainer: batch %d outside 1..%d", B,
                             tr->max_batch);
    return MDC_OK;
}

int mdc_trainer_grad(mdc_trainer_t *tr, int B, const float *x_t, const int *t,
                     const float *cond, const unsigned char *has_cond, const float *target,
                     double *loss, mdc_error_t *err) {
    int rc = check_batch(tr, B, err);
    if (rc < 0) return rc;
    if (!x_t || !t || !target) return mdc_error_set(err, MDC_EINVAL, "trainer: x_t, t, target needed");
    const size_t KF = (size_t) tr->cfg.n_coef * tr->cfg.n_feat, Bs = (size_t) B;
    for (int b = 0; b < B; b++) {
        if (t[b] < 0 || t[b] >= tr->cfg.n_steps)
            return mdc_error_set(err, MDC_ERANGE, "trainer: t[%d] = %d outside 0..%d", b, t[b],
                                 tr->cfg.n_steps - 1);
        tr->tt[b] = t[b];
    }
    memcpy(tr->xt, x_t, Bs * KF * sizeof(float));
    memcpy(tr->target, target, Bs * KF * sizeof(float));
    int use_cond = 0;
    if (tr->cfg.cond && cond) {
        for (int b = 0; b < B; b++) use_cond |= (tr->hc[b] = !has_cond || has_cond[b]) != 0;
        memcpy(tr->cond, cond, Bs * KF * sizeof(float));
    }
    double l = grad_internal(tr, Bs, use_cond);
    if (loss) *loss = l;
    if (!isfinite(l)) return mdc_error_set(err, MDC_ENUMERIC, "trainer: loss is not finite");
    return MDC_OK;
}

double mdc_trainer_lr(const mdc_trainer_t *tr) {
    int64_t epoch = tr->steps / tr->p.steps_per_epoch;
    double lr = tr->p.lr;
    for (int i = 0; i < tr->p.n_milestones; i++)
        if (epoch >= tr->p.milestones[i]) lr *= tr->p.gamma;
    return lr;
}

typedef struct apply_job {
    double lr;
} apply_job_t;

/* Adam then EMA over each thread's slice of every tensor: a thread's EMA reads only the
 * weights its own Adam pass just wrote (elementwise: no two threads touch one float, and the
 * arithmetic per element is the same for any thread count). */
static void apply_region(mdc_trainer_t *tr, const void *arg, int tid, int nth) {
    const apply_job_t *j = arg;
    const double b1 = tr->p.beta1, b2 = tr->p.beta2;
    const float eps = (float) tr->p.adam_eps, omb1 = (float) (1.0 - b1),
                omb2 = (float) (1.0 - b2), fb2 = (float) b2;
    const int ema_copy = tr->steps < tr->p.ema_start;
    const float d = (float) tr->p.ema_decay, od = (float) (1.0 - tr->p.ema_decay);
    float *ema = mdc_model_params(tr->ema);
    for (int i = 0; i < tr->n_tensors; i++) {
        float *p = tr->params + tr->t_off[i], *g = tr->grads + tr->t_off[i];
        float *m = tr->adam_m + tr->t_off[i], *v = tr->adam_v + tr->t_off[i];
        float *e = ema + tr->t_off[i];
        size_t lo, hi;
        range(tr->t_numel[i], tid, nth, &lo, &hi);
        if (!(tr->t_is_cond[i] && !tr->cond_grad)) { /* grad None: Adam skips cond_embed */
            const int64_t s = tr->t_step[i] + 1;
            const double bc1 = 1.0 - pow(b1, (double) s), bc2 = 1.0 - pow(b2, (double) s);
            const float step_size = (float) (j->lr / bc1), bc2_sqrt = (float) sqrt(bc2);
            for (size_t k = lo; k < hi; k++) {
                m[k] += omb1 * (g[k] - m[k]); /* torch: exp_avg.lerp_(grad, 1 - beta1) */
                v[k] = v[k] * fb2 + omb2 * g[k] * g[k];
                float denom = sqrtf(v[k]) / bc2_sqrt + eps;
                p[k] += -step_size * (m[k] / denom);
            }
        }
        if (ema_copy)
            memcpy(e + lo, p + lo, (hi - lo) * sizeof(float));
        else
            for (size_t k = lo; k < hi; k++) e[k] = e[k] * d + od * p[k];
    }
}

int mdc_trainer_apply(mdc_trainer_t *tr) {
    apply_job_t j = {mdc_trainer_lr(tr)};
    par(tr, apply_region, &j);
    for (int i = 0; i < tr->n_tensors; i++)
        if (!(tr->t_is_cond[i] && !tr->cond_grad)) tr->t_step[i]++;
    tr->steps++;
    return MDC_OK;
}

int mdc_trainer_step(mdc_trainer_t *tr, int B, const float *x0, const float *cond,
                     double *loss, mdc_error_t *err) {
    int rc = check_batch(tr, B, err);
    if (rc < 0) return rc;
    if (!x0) return mdc_error_set(err, MDC_EINVAL, "trainer: x0 is NULL");
    const size_t KF = (size_t) tr->cfg.n_coef * tr->cfg.n_feat, Bs = (size_t) B;
    /* the draw order is part of the reproducibility contract: cond coin, t, eps */
    const double u = mdc_rng_uniform(&tr->rng);
    const int use_cond = tr->cfg.cond && cond && u < tr->p.cond_keep;
    for (size_t b = 0; b < Bs; b++)
        tr->tt[b] = 1 + (int) mdc_rng_below(&tr->rng, (uint64_t) (tr->cfg.n_steps - 1));
    mdc_rng_normal_fill(&tr->rng, tr->target, Bs * KF);
    for (size_t b = 0; b < Bs; b++) {
        const double ab = tr->sched.alpha_bar[tr->tt[b]];
        const float sa = (float) sqrt(ab), sn = (float) sqrt(1.0 - ab);
        for (size_t k = 0; k < KF; k++)
            tr->xt[b * KF + k] = sa * x0[b * KF + k] + sn * tr->target[b * KF + k];
    }
    if (use_cond) {
        memcpy(tr->cond, cond, Bs * KF * sizeof(float));
        memset(tr->hc, 1, Bs);
    }
    double l = grad_internal(tr, Bs, use_cond);
    if (loss) *loss = l;
    if (!isfinite(l))
        return mdc_error_set(err, MDC_ENUMERIC, "trainer: loss is not finite at step %lld",
                             (long long) tr->steps);
    return mdc_trainer_apply(tr);
}

const float *mdc_trainer_grads(const mdc_trainer_t *tr) {
    return tr->grads;
}
int mdc_trainer_cond_has_grad(const mdc_trainer_t *tr) {
    return tr->cond_grad;
}
mdc_model_t *mdc_trainer_model(mdc_trainer_t *tr) {
    return tr->m;
}
mdc_model_t *mdc_trainer_ema(mdc_trainer_t *tr) {
    return tr->ema;
}
int64_t mdc_trainer_steps(const mdc_trainer_t *tr) {
    return tr->steps;
}
mdc_rng_t *mdc_trainer_data_rng(mdc_trainer_t *tr) {
    return &tr->data_rng;
}
size_t mdc_trainer_bytes(const mdc_trainer_t *tr) {
    return 4 * tr->n_params * sizeof(float) + tr->act_floats * sizeof(float);
}

double mdc_train_step_flops(const mdc_model_config_t *cfg, int B) {
    /* backward = two GEMMs (dX, dW) per forward GEMM, plus the attention's four products */
    return 3.0 * mdc_model_forward_flops(cfg, B);
}

/* ------------------------------------------------------------------ checkpoints */

static void rng_pack(const mdc_rng_t *r, uint64_t *o) {
    for (int i = 0; i < 4; i++) o[i] = r->s[i];
    memcpy(&o[4], &r->spare, sizeof(double));
    o[5] = (uint64_t) r->has_spare;
}
static void rng_unpack(mdc_rng_t *r, const uint64_t *o) {
    for (int i = 0; i < 4; i++) r->s[i] = o[i];
    memcpy(&r->spare, &o[4], sizeof(double));
    r->has_spare = (int) o[5];
}

static const char *const PREFIX[4] = {"model.", "ema.", "adam_m.", "adam_v."};

int mdc_trainer_save(const mdc_trainer_t *tr, const char *path, mdc_error_t *err) {
    const int nt = tr->n_tensors, n_ent = 4 * nt + 3;
    mdc_st_entry_t *ent = calloc((size_t) n_ent, sizeof *ent);
    char *names = calloc((size_t) 4 * nt, 200);
    uint64_t *shapes = calloc((size_t) nt, 2 * sizeof(uint64_t));
    const char **meta = calloc(2 * 64, sizeof *meta);
    char *mbuf = calloc(64, 64);
    if (!ent || !names || !shapes || !meta || !mbuf) {
        free(ent), free(names), free(shapes), free(meta), free(mbuf);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory writing a checkpoint");
    }
    const float *blocks[4] = {tr->params, mdc_model_params(tr->ema), tr->adam_m, tr->adam_v};
    for (int i = 0; i < nt; i++) {
        mdc_tensor_t t;
        mdc_model_tensor(tr->m, i, &t);
        shapes[2 * i] = (uint64_t) t.shape[0];
        shapes[2 * i + 1] = (uint64_t) t.shape[1];
        for (int k = 0; k < 4; k++) {
            char *nm = names + ((size_t) k * nt + i) * 200;
            snprintf(nm, 200, "%s%s", PREFIX[k], t.name);
            ent[k * nt + i] = (mdc_st_entry_t){nm, MDC_ST_F32, t.ndim, &shapes[2 * i],
                                               blocks[k] + tr->t_off[i]};
        }
    }
    int64_t state[2] = {CKPT_VERSION, tr->steps};
    uint64_t rng[12];
    rng_pack(&tr->rng, rng);
    rng_pack(&tr->data_rng, rng + 6);
    const uint64_t sh_nt = (uint64_t) nt, sh_state = 2, sh_rng = 12;
    ent[4 * nt] = (mdc_st_entry_t){"adam_step", MDC_ST_I64, 1, &sh_nt, tr->t_step};
    ent[4 * nt + 1] = (mdc_st_entry_t){"state", MDC_ST_I64, 1, &sh_state, state};
    ent[4 * nt + 2] = (mdc_st_entry_t){"rng", MDC_ST_U64, 1, &sh_rng, rng};
    int n_meta = 0;
    for (int i = 0; i < 63; i++) {
        const char *k = mdc_model_config_key(&tr->cfg, i, mbuf + 64 * i, 64);
        if (!k) break;
        meta[2 * n_meta] = k;
        meta[2 * n_meta + 1] = mbuf + 64 * i;
        n_meta++;
    }
    meta[2 * n_meta] = "mdc.checkpoint";
    meta[2 * n_meta + 1] = "trainer";
    n_meta++;
    int rc = mdc_safetensors_write(path, ent, n_ent, meta, n_meta, err);
    free(ent), free(names), free(shapes), free(meta), free(mbuf);
    return rc;
}

static int read_int_tensor(const mdc_safetensors_t *st, const char *name, int dtype,
                           uint64_t n, void *dst, const char *path, mdc_error_t *err) {
    const mdc_st_tensor_t *t = mdc_safetensors_find(st, name);
    if (!t || t->dtype != dtype || t->numel != n)
        return mdc_error_set(err, MDC_EFORMAT, "%s: tensor '%s' missing or not %s[%llu]", path,
                             name, mdc_st_dtype_name(dtype), (unsigned long long) n);
    memcpy(dst, mdc_safetensors_data(st, t), (size_t) n * 8);
    return MDC_OK;
}

int mdc_trainer_load(mdc_trainer_t *tr, const char *path, mdc_error_t *err) {
    mdc_safetensors_t *st = NULL;
    int rc = mdc_safetensors_open(path, &st, err);
    if (rc < 0) return rc;
    char buf[64];
    for (int i = 0;; i++) {
        const char *k = mdc_model_config_key(&tr->cfg, i, buf, sizeof buf);
        if (!k) break;
        const char *v = mdc_safetensors_meta(st, k);
        if (!v || strcmp(v, buf) != 0) {
            rc = mdc_error_set(err, MDC_ECONFIG, "%s: checkpoint has %s = %s, this model has %s",
                               path, k, v ? v : "(absent)", buf);
            goto done;
        }
    }
    int64_t state[2];
    uint64_t rng[12];
    if ((rc = read_int_tensor(st, "state", MDC_ST_I64, 2, state, path, err)) < 0) goto done;
    if (state[0] != CKPT_VERSION) {
        rc = mdc_error_set(err, MDC_EFORMAT, "%s: checkpoint version %lld, expected %d", path,
                           (long long) state[0], CKPT_VERSION);
        goto done;
    }
    if ((rc = read_int_tensor(st, "rng", MDC_ST_U64, 12, rng, path, err)) < 0) goto done;
    /* read everything into the live buffers only after every check passed: stage the
     * step counts, then the floats tensor by tensor (a failure there leaves a partly
     * loaded trainer, which the caller must discard; the message says so) */
    int64_t *steps = calloc((size_t) tr->n_tensors, sizeof *steps);
    if (!steps) {
        rc = mdc_error_set(err, MDC_ENOMEM, "out of memory reading %s", path);
        goto done;
    }
    rc = read_int_tensor(st, "adam_step", MDC_ST_I64, (uint64_t) tr->n_tensors, steps, path, err);
    if (rc < 0) {
        free(steps);
        goto done;
    }
    float *blocks[4] = {tr->params, mdc_model_params(tr->ema), tr->adam_m, tr->adam_v};
    for (int i = 0; i < tr->n_tensors && rc == 0; i++) {
        mdc_tensor_t t;
        mdc_model_tensor(tr->m, i, &t);
        for (int k = 0; k < 4; k++) {
            char nm[200];
            snprintf(nm, sizeof nm, "%s%s", PREFIX[k], t.name);
            const mdc_st_tensor_t *s = mdc_safetensors_find(st, nm);
            if (!s || s->numel != t.numel) {
                rc = mdc_error_set(err, MDC_EFORMAT,
                                   "%s: tensor '%s' missing or not %zu values (trainer state "
                                   "is now partial: discard it)",
                                   path, nm, t.numel);
                break;
            }
            if ((rc = mdc_safetensors_read_f32(st, s, blocks[k] + tr->t_off[i])) < 0) {
                mdc_error_set(err, rc, "%s: tensor '%s' is not F32", path, nm);
                break;
            }
        }
    }
    if (rc == 0) {
        memcpy(tr->t_step, steps, (size_t) tr->n_tensors * sizeof *steps);
        tr->steps = state[1];
        rng_unpack(&tr->rng, rng);
        rng_unpack(&tr->data_rng, rng + 6);
    }
    free(steps);
done:
    mdc_safetensors_free(st);
    return rc;
}
