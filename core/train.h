/*
 * train.h - training of the denoiser: forward with saved activations, full backward, Adam,
 * EMA, learning-rate schedule, condition dropout, dropout, checkpoints (reference §1.11, §3).
 *
 * A trainer wraps a model it does not own and adds, each in one allocation (docs/STYLE.md §3): the
 * gradient block (n_params floats, the model's table order), Adam's first and second
 * moments (same layout), the EMA copy (a second mdc_model_t), and ONE activation block sized
 * for max_batch that the training forward fills and the backward reads.
 *
 *   mdc_train_params_t tp = mdc_train_default_params();     // lr 3e-4, EMA 0.995 after 2000
 *   tp.seed = 1;
 *   mdc_trainer_t *tr = NULL;
 *   mdc_trainer_new(model, 64, &tp, &tr, &err);
 *   for (...) {
 *       // x0 (B, K, F): DCT of full windows; cond (B, K, F): DCT of the padded known frames
 *       mdc_trainer_step(tr, B, x0, cond, &loss);            // t, noise, dropouts, Adam, EMA
 *   }
 *   mdc_trainer_save(tr, "run/ckpt.safetensors", &err);      // atomic; _load resumes exactly
 *   mdc_model_save(mdc_trainer_ema(tr), "run/model.safetensors", &err);
 *   mdc_trainer_free(tr);
 *
 * One step (reference §3): one uniform per batch decides condition dropout (kept when
 * u < cond_keep, the authors' mod_train); t ~ U{1..n_steps-1} and eps ~ N(0, I) per sample;
 * x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps; loss = mean((net(x_t, t, cond) - eps)^2)
 * over B*K*F values in the DCT domain; Adam (PyTorch semantics: m, v, bias corrections with
 * a per-tensor step count, eps added outside the sqrt, no weight decay); then EMA: a plain
 * copy for the first ema_start steps, then ema = decay ema + (1 - decay) model.
 *
 * Condition-dropped batches (reference §7 item 13): the policy is PyTorch >= 2.0's. Its
 * zero_grad() sets gradients to None, and cond_embed takes no part in a batch without the
 * condition, so Adam skips cond_embed entirely on such a step: its weights, moments and step
 * count do not move (the authors' torch 1.7 would instead decay its moments with a zero
 * gradient and keep moving it). Every other tensor is updated every step, even where its
 * gradient is exactly zero (the zero-initialised layers of the first steps).
 *
 * Learning rate: MultiStepLR by epoch, lr = lr0 * gamma^(number of milestones <= epoch),
 * epoch = step / steps_per_epoch (HumanMAC: milestones 75,150,225,275,350,450, gamma 0.9).
 *
 * Randomness: two generators, both in the checkpoint: the trainer's (t, eps, condition
 * dropout, and one 64-bit seed per dropout site and step, from which batch row b's mask is
 * stream b, so masks do not depend on the thread count) and a data generator the caller
 * draws batches from (mdc_trainer_data_rng); a resumed run replays the same bits as an
 * uninterrupted one.
 *
 * Threads: matrix products use OpenBLAS's thread count; the row-wise ops between them
 * (LayerNorm, attention, FiLM, GELU, dropout, gate, Adam, EMA) run on params.threads
 * pthreads (fork-join, split by batch rows or index ranges). Results are bit-reproducible for
 * a given thread count; another count changes only the order in which per-thread partial
 * LayerNorm dgamma/dbeta sums are added (float round-off). A trainer belongs to one thread at
 * a time. Nothing here prints or exits.
 */
#ifndef MDC_TRAIN_H
#define MDC_TRAIN_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"
#include "rng.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_TRAIN_MAX_MILESTONES 16

typedef struct mdc_train_params {
    double lr;                 /* base learning rate (3e-4) */
    double beta1, beta2;       /* Adam (0.9, 0.999) */
    double adam_eps;           /* 1e-8, outside the sqrt */
    double ema_decay;          /* 0.995 */
    int ema_start;             /* optimizer steps during which the EMA is a copy (2000) */
    double cond_keep;          /* P(condition kept) per batch (mod_train 0.8); 1 = always */
    double dropout;            /* < 0: the model config's dropout; else this p */
    int steps_per_epoch;       /* for the LR schedule (HumanMAC: 781) */
    int n_milestones;          /* epochs where lr *= gamma */
    int milestones[MDC_TRAIN_MAX_MILESTONES];
    double gamma;              /* 0.9 */
    uint64_t seed;             /* seeds the trainer's and the data generator */
    int threads;               /* pthreads for the row-wise ops (1..64) */
    int split_gemm;            /* 1: also split every GEMM over those threads, each part a
                                * single-threaded sgemm (set OpenBLAS to 1 thread); 0: GEMMs
                                * run on OpenBLAS's own threads (default) */
} mdc_train_params_t;

mdc_train_params_t mdc_train_default_params(void);

typedef struct mdc_trainer mdc_trainer_t;

/* Builds a trainer over m (kept, not owned; must outlive the trainer) for batches of up to
 * max_batch. The EMA model starts as a copy of m. MDC_EINVAL on bad params, MDC_ENOMEM. */
int mdc_trainer_new(mdc_model_t *m, int max_batch, const mdc_train_params_t *p,
                    mdc_trainer_t **out, mdc_error_t *err);
void mdc_trainer_free(mdc_trainer_t *tr);

/* One full optimizer step on clean windows x0 (B, K, F) and their conditions cond (B, K, F;
 * NULL = never conditioned). Writes the batch loss. */
int mdc_trainer_step(mdc_trainer_t *tr, int B, const float *x0, const float *cond,
                     double *loss, mdc_error_t *err);

/* The two halves of a step, for tests and custom loops.
 * grad: loss of net(x_t, t, cond) against target eps (all (B, K, F); t (B) in [0, n_steps);
 * cond NULL for no condition, has_cond (B) NULL for all rows) and the gradients of every
 * parameter into the gradient block (overwritten). Dropout masks come from the trainer's
 * generator when the dropout p > 0.
 * apply: one Adam step at the scheduled lr with the gradients of the last grad call, then
 * the EMA update; advances the step count. */
int mdc_trainer_grad(mdc_trainer_t *tr, int B, const float *x_t, const int *t,
                     const float *cond, const unsigned char *has_cond, const float *target,
                     double *loss, mdc_error_t *err);
int mdc_trainer_apply(mdc_trainer_t *tr);

/* Gradient block (n_params floats in the model's table order: the gradient of tensor i is
 * at the same offset as its data in mdc_model_params). */
const float *mdc_trainer_grads(const mdc_trainer_t *tr);
/* Whether the last grad call reached cond_embed (0 on a condition-dropped batch). */
int mdc_trainer_cond_has_grad(const mdc_trainer_t *tr);
mdc_model_t *mdc_trainer_model(mdc_trainer_t *tr);
mdc_model_t *mdc_trainer_ema(mdc_trainer_t *tr);
int64_t mdc_trainer_steps(const mdc_trainer_t *tr); /* optimizer steps done */
double mdc_trainer_lr(const mdc_trainer_t *tr);     /* lr of the next step */
mdc_rng_t *mdc_trainer_data_rng(mdc_trainer_t *tr);
/* Bytes held by the trainer (gradients, moments, EMA, activations), for reports. */
size_t mdc_trainer_bytes(const mdc_trainer_t *tr);

/* Checkpoint: one safetensors file with tensors "model.<name>", "ema.<name>", "adam_m.<name>",
 * "adam_v.<name>" for every parameter tensor, "adam_step" (I64, per tensor), "state" (I64:
 * format version, optimizer steps) and "rng" (U64: both generators), and the model config in
 * __metadata__. Written atomically (temp, fsync, rename). Load checks the config and every
 * shape and restores everything, so training continues bit for bit. */
int mdc_trainer_save(const mdc_trainer_t *tr, const char *path, mdc_error_t *err);
int mdc_trainer_load(mdc_trainer_t *tr, const char *path, mdc_error_t *err);

/* FLOPs of one training step at batch B (forward + backward, ~3x forward), for reports. */
double mdc_train_step_flops(const mdc_model_config_t *cfg, int B);

#ifdef __cplusplus
}
#endif
#endif
