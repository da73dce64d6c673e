/*
 * model.h - the MDC-Net / HumanMAC denoising transformer over DCT coefficients.
 *
 * One config struct describes both networks of reference §1: MDC-Net (4 blocks with the
 * gate, 16,838,704 parameters) and HumanMAC (8 blocks, no gate, 28,401,712). The network maps
 * a noisy DCT window x (K x F), an integer diffusion timestep t and an optional condition
 * (the DCT of the padded known frames, K x F) to the predicted noise eps (K x F).
 *
 *   mdc_model_config_t cfg = mdc_model_config_paper();     // or _humanmac(), or edit fields
 *   mdc_model_t *m = NULL;
 *   mdc_model_new(&cfg, &m, &err);                           // parameters zeroed
 *   mdc_model_init(m, seed);                                 // or mdc_model_load(path, &m, &err)
 *   mdc_ctx_t *ctx = mdc_ctx_new(m, max_batch);              // per-thread scratch
 *   mdc_model_forward(m, ctx, B, x, t, cond, has_cond, eps);
 *   mdc_ctx_free(ctx); mdc_model_free(m);
 *
 * Memory: all parameters live in one float block (m->params) with named views into it, in
 * the order of mdc_model_tensor(); a context owns one block of activations sized for
 * max_batch. Threads: a model is immutable after load/init and shared by any number of
 * threads; a context belongs to one thread at a time. Matrix products go through cblas_sgemm
 * with whatever thread count the caller gave OpenBLAS.
 *
 * Tensor names follow the authors' PyTorch state_dict (HumanMAC's MotionTransformer, and
 * MDC-Net's MyModel for the gate and the MDM-style time embedder), so converted official
 * checkpoints load unchanged. PyTorch Linear weights are (out, in), row-major.
 */
#ifndef MDC_MODEL_H
#define MDC_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* How the timestep reaches the 512-d embedding before the time MLP. */
typedef enum mdc_temb_kind {
    MDC_TEMB_HUMANMAC = 0, /* [cos(t f_i) | sin(t f_i)], names time_embed.{0,2} */
    MDC_TEMB_MDM = 1,      /* interleaved sin/cos table, names embed_timestep.time_embed.{0,2} */
} mdc_temb_kind_t;

/* Diffusion noise schedule the model was trained with (see diffusion.h). */
typedef enum mdc_schedule_kind {
    MDC_SCHED_COSINE = 0,
    MDC_SCHED_LINEAR = 1,
    MDC_SCHED_SIGMOID = 2,
    MDC_SCHED_SQRT = 3,
} mdc_schedule_kind_t;

/* Feature layout of one frame. */
typedef enum mdc_layout {
    MDC_LAYOUT_ROOTREL48 = 0, /* joints 1..16 minus pelvis: the paper's 48 features */
    MDC_LAYOUT_TRAJ51 = 1,    /* the 48, then the pelvis in the canonical frame (51) */
} mdc_layout_t;

typedef struct mdc_model_config {
    /* network */
    int n_blocks;  /* transformer blocks (4 MDC-Net, 8 HumanMAC) */
    int latent;    /* D, model width (512) */
    int ffn;       /* FFN hidden width (1024) */
    int heads;     /* attention heads (8); latent % heads == 0 */
    int n_coef;    /* K, DCT coefficients = tokens (20) */
    int n_feat;    /* F, features per frame (48 or 51) */
    int gate;      /* 1: MDC-Net gate g*attn + (1-g)*ffn per block */
    int skips;     /* 1: U-Net skips between mirrored blocks */
    int cond;      /* 1: cond_embed (K*F -> D) present */
    int temb;      /* mdc_temb_kind_t */
    float dropout; /* training only (0.2) */
    /* data and diffusion facts that travel with the weights */
    int layout;       /* mdc_layout_t; must agree with n_feat */
    int window;       /* W, frames per window (125) */
    int t_his;        /* known frames of clip A at training (20) */
    int t_fut;        /* known frames of clip B at training (15) */
    int rate_hz;      /* frame rate of the windows (50) */
    int schedule;     /* mdc_schedule_kind_t */
    int n_steps;      /* diffusion training steps (1000) */
} mdc_model_config_t;

/* MDC-Net as its code runs (reference §1.10): 4 blocks, gate, K=20, F=48: 16,838,704. */
mdc_model_config_t mdc_model_config_paper(void);
/* HumanMAC H36M: 8 blocks, no gate: 28,401,712. */
mdc_model_config_t mdc_model_config_humanmac(void);
/* Config by name: "paper", "humanmac", "default" (the bundled model's), "tiny" (tests). */
int mdc_model_config_named(const char *name, mdc_model_config_t *out, mdc_error_t *err);
/* MDC_OK or MDC_ECONFIG with a message naming the bad field. */
int mdc_model_config_validate(const mdc_model_config_t *cfg, mdc_error_t *err);
/* Parameter count from the config alone (must equal mdc_model_n_params of a built model). */
size_t mdc_model_config_n_params(const mdc_model_config_t *cfg);

/* Config as flat key/value strings (the safetensors __metadata__): keys "mdc.n_blocks", ...
 * Iterate i = 0.. until it returns NULL; value written into buf. */
const char *mdc_model_config_key(const mdc_model_config_t *cfg, int i, char *buf, size_t n);
/* Sets one field from its key/value; MDC_ENOTFOUND for unknown keys, MDC_EPARSE for bad
 * values. */
int mdc_model_config_set(mdc_model_config_t *cfg, const char *key, const char *value,
                         mdc_error_t *err);

typedef struct mdc_model mdc_model_t;

/* One named parameter tensor (a view into the model's single block). */
typedef struct mdc_tensor {
    const char *name; /* "temporal_decoder_blocks.0.sa_block.query.weight" */
    int ndim;         /* 1 or 2 */
    int shape[2];     /* PyTorch shape: (out, in) for Linear weights */
    size_t numel;
    float *data;
} mdc_tensor_t;

/* Allocates a zeroed model. MDC_ECONFIG on a bad config, MDC_ENOMEM. */
int mdc_model_new(const mdc_model_config_t *cfg, mdc_model_t **out, mdc_error_t *err);
void mdc_model_free(mdc_model_t *m);
const mdc_model_config_t *mdc_model_get_config(const mdc_model_t *m);
/* Parameters summed over the allocated tensors. */
size_t mdc_model_n_params(const mdc_model_t *m);
int mdc_model_n_tensors(const mdc_model_t *m);
/* i-th tensor, 0 <= i < n_tensors; MDC_ERANGE otherwise. */
int mdc_model_tensor(const mdc_model_t *m, int i, mdc_tensor_t *out);
/* Tensor by name; MDC_ENOTFOUND. */
int mdc_model_find_tensor(const mdc_model_t *m, const char *name, mdc_tensor_t *out);
/* The whole parameter block (n_params floats), for optimizers and EMA. */
float *mdc_model_params(mdc_model_t *m);

/* PyTorch-default initialisation (reference §1.7) from a seeded generator: Linear weights and
 * biases U(+-1/sqrt(fan_in)), LayerNorm 1/0, sequence_embedding N(0,1), and zeros for the
 * output Linear, every FFN linear2 and every Stylization out-linear. */
void mdc_model_init(mdc_model_t *m, uint64_t seed);

/* Weights as safetensors (safetensors.h): config in __metadata__, every tensor F32.
 * Load refuses truncation, wrong dtype/shape, missing or extra tensors and config mismatch
 * with a message naming the tensor and what was expected, and a NaN or Inf anywhere in the
 * weights (MDC_ENUMERIC, naming the tensor and element). Save is atomic. */
int mdc_model_load(const char *path, mdc_model_t **out, mdc_error_t *err);
int mdc_model_save(const mdc_model_t *m, const char *path, mdc_error_t *err);

/* Per-thread activation scratch for batches of up to max_batch windows. */
typedef struct mdc_ctx mdc_ctx_t;
mdc_ctx_t *mdc_ctx_new(const mdc_model_t *m, int max_batch);
void mdc_ctx_free(mdc_ctx_t *ctx);
int mdc_ctx_max_batch(const mdc_ctx_t *ctx);

/* eps (B, K, F) <- network(x (B, K, F), t (B), cond (B, K, F)), inference mode (no dropout).
 * cond may be NULL (no condition for any row); has_cond (B) may be NULL (all rows have it),
 * else row b uses its condition only when has_cond[b] != 0. Each row has its own t.
 * MDC_EINVAL when B > max_batch or t is outside [0, n_steps). */
int mdc_model_forward(const mdc_model_t *m, mdc_ctx_t *ctx, int B, const float *x,
                      const int *t, const float *cond, const unsigned char *has_cond,
                      float *eps);

/* FLOPs of one forward pass at batch B (2 per multiply-add, GEMMs and attention), for
 * benchmarks. */
double mdc_model_forward_flops(const mdc_model_config_t *cfg, int B);

#ifdef __cplusplus
}
#endif
#endif
