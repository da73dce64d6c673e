/*
 * nn.h - forward kernels of the denoising transformer (reference §1), over flat float arrays.
 *
 * Each op is one function `mdc_nn_<op>_forward(outputs..., inputs..., sizes...)` with a shape
 * comment on every pointer, written so that its backward twin `mdc_nn_<op>_backward` can be
 * added beside it later (llm.c style). Every op also has `mdc_nn_<op>_forward_ref`, a slow
 * scalar version accumulating in double, kept for the tests: the fast kernel is checked
 * against it on random inputs (tests/unit/core/nn.c).
 *
 *   mdc_nn_linear_forward(y, x, w, b, M, K, N);          // y (M,N) = x (M,K) w^T + b
 *   mdc_nn_layernorm_forward(y, mean, rstd, x, g, b, M, C);
 *   mdc_nn_gelu_forward(y, x, n);                         // in place allowed: y == x
 *   mdc_nn_attention_forward(y, probs, qkv, B, T, H, dh);
 *
 * Conventions: row-major; a Linear weight is PyTorch's (out, in); "M" counts tokens (B*T).
 * Elementwise ops accept y == x. Saved statistics (mean, rstd, probs) may be NULL where the
 * caller does not need them for a backward pass, unless the comment says otherwise.
 * Matrix products go through cblas_sgemm and use OpenBLAS's thread count; everything else
 * runs on the calling thread. No function here allocates, prints or fails.
 */
#ifndef MDC_NN_H
#define MDC_NN_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_NN_LN_EPS 1e-5f /* PyTorch LayerNorm default, inside the sqrt */

/* ------------------------------------------------------------------ linear */

/* y (M, N) = x (M, K) . w^T (w: (N, K)) + b (N; NULL for no bias). */
void mdc_nn_linear_forward(float *y, const float *x, const float *w, const float *b, size_t M,
                           size_t K, size_t N);
void mdc_nn_linear_forward_ref(float *y, const float *x, const float *w, const float *b,
                               size_t M, size_t K, size_t N);

/* ------------------------------------------------------------------ normalisation */

/* y (M, C) = (x - mean) * rstd * gamma + beta per row, biased variance, rstd =
 * 1/sqrt(var + 1e-5). mean (M), rstd (M) are written when not NULL. */
void mdc_nn_layernorm_forward(float *y, float *mean, float *rstd, const float *x,
                              const float *gamma, const float *beta, size_t M, size_t C);
void mdc_nn_layernorm_forward_ref(float *y, float *mean, float *rstd, const float *x,
                                  const float *gamma, const float *beta, size_t M, size_t C);

/* ------------------------------------------------------------------ activations */

/* y (n) = x * Phi(x) = 0.5 x (1 + erf(x / sqrt 2)), PyTorch nn.GELU() default (the erf
 * form, not the tanh one), to within 2.5e-7 (1 + |x|) absolute. */
void mdc_nn_gelu_forward(float *y, const float *x, size_t n);
void mdc_nn_gelu_forward_ref(float *y, const float *x, size_t n);
/* y (n) = x * sigmoid(x). */
void mdc_nn_silu_forward(float *y, const float *x, size_t n);
void mdc_nn_silu_forward_ref(float *y, const float *x, size_t n);
/* y (n) = 1 / (1 + exp(-x)). */
void mdc_nn_sigmoid_forward(float *y, const float *x, size_t n);
void mdc_nn_sigmoid_forward_ref(float *y, const float *x, size_t n);
/* y (rows, n) = softmax of each row of x (rows, n), max-subtracted. */
void mdc_nn_softmax_forward(float *y, const float *x, size_t rows, size_t n);
void mdc_nn_softmax_forward_ref(float *y, const float *x, size_t rows, size_t n);

/* ------------------------------------------------------------------ attention */

/* Multi-head softmax self-attention without mask, bias or output projection (HumanMAC
 * TemporalSelfAttention): for each sample b and head h,
 *   P = softmax_m(q_n . k_m / sqrt(dh)),  y_n = sum_m P[n, m] v_m,
 * with q, k, v the channels [h*dh, (h+1)*dh) of the three D = H*dh blocks of a token row.
 * y (B, T, D); probs (B, H, T, T) written (required: it is also the scratch);
 * qkv (B, T, 3D): per token [q (D) | k (D) | v (D)]. */
void mdc_nn_attention_forward(float *y, float *probs, const float *qkv, size_t B, size_t T,
                              size_t H, size_t dh);
void mdc_nn_attention_forward_ref(float *y, float *probs, const float *qkv, size_t B, size_t T,
                                  size_t H, size_t dh);

/* ------------------------------------------------------------------ FiLM (StylizationBlock) */

/* u (B, T, C) = x (B, T, C) * (1 + scale_b) + shift_b, with scale_b = ss[b*ld_ss + 0..C) and
 * shift_b = ss[b*ld_ss + C..2C) (ss (B, ld_ss), ld_ss >= 2C): MotionDiffuse's chunk order,
 * scale first. */
void mdc_nn_film_forward(float *u, const float *x, const float *ss, size_t B, size_t T, size_t C,
                         size_t ld_ss);
void mdc_nn_film_forward_ref(float *u, const float *x, const float *ss, size_t B, size_t T,
                             size_t C, size_t ld_ss);

/* The fused front of a StylizationBlock in one pass per token:
 *   s (B, T, C) = SiLU(FiLM(LayerNorm(x; gamma, beta); ss))
 * u (B, T, C) (the pre-SiLU FiLM output), mean (B*T), rstd (B*T) are written when not NULL.
 * Equals layernorm -> film -> silu of the reference kernels. */
void mdc_nn_ln_film_silu_forward(float *s, float *u, float *mean, float *rstd, const float *x,
                                 const float *gamma, const float *beta, const float *ss,
                                 size_t B, size_t T, size_t C, size_t ld_ss);
void mdc_nn_ln_film_silu_forward_ref(float *s, float *u, float *mean, float *rstd,
                                     const float *x, const float *gamma, const float *beta,
                                     const float *ss, size_t B, size_t T, size_t C,
                                     size_t ld_ss);

/* ------------------------------------------------------------------ gate (MDC-Net) */

/* out (n) = g * a + (1 - g) * f with g = sigmoid(z): z (n) the gate Linear's pre-activation,
 * a (n) the attention sub-block output, f (n) the FFN sub-block output. out may alias z. */
void mdc_nn_gate_forward(float *out, const float *z, const float *a, const float *f, size_t n);
void mdc_nn_gate_forward_ref(float *out, const float *z, const float *a, const float *f,
                             size_t n);

/* ------------------------------------------------------------------ timestep embedding */

/* Sinusoidal embedding of integer timesteps, computed in float32 as PyTorch does (freq_i =
 * exp(-ln(10000) i / (D/2)), arg = t * freq_i):
 *   kind 0 (HumanMAC timestep_embedding): y[b] = [cos(arg_0..D/2) | sin(arg_0..D/2)];
 *   kind 1 (MDM PositionalEncoding row t): y[b][2i] = sin(arg_i), y[b][2i+1] = cos(arg_i).
 * y (B, D), t (B); D even. */
void mdc_nn_timestep_forward(float *y, const int *t, size_t B, size_t D, int kind);
void mdc_nn_timestep_forward_ref(float *y, const int *t, size_t B, size_t D, int kind);

/* ------------------------------------------------------------------ conditioning stage */

/* The network's conditioning stage, composed of the ops above (so it has no _ref twin), run
 * by both forwards (model.c for inference, train.c for training, which keeps th_pre, emb and
 * semb for its backward):
 *   emb (B, D) = te2(SiLU(te0(sinusoid(t))))  [+ cond_embed(cond) on rows with has_cond]
 *   E (B, 4 L D) = sty(SiLU(emb))             (every Stylization block's scale|shift at once)
 * Weights are PyTorch's (out, in). Buffers (B, D) each: tsin, th_pre (te0's output), th (its
 * SiLU; th == th_pre runs in place), emb, cemb (scratch for cond), semb; E (B, 4 L D). */
typedef struct mdc_nn_embed_weights {
    const float *te0_w, *te0_b, *te2_w, *te2_b; /* time MLP: (D, D), (D) each */
    const float *ce_w, *ce_b;                   /* cond_embed: (D, K F), (D); NULL: no cond */
    const float *sty_w, *sty_b;                 /* Stylization emb layers stacked: (4 L D, D) */
} mdc_nn_embed_weights_t;

typedef struct mdc_nn_embed_bufs {
    float *tsin, *th_pre, *th, *emb, *cemb, *semb, *E;
} mdc_nn_embed_bufs_t;

/* cond (B, KF) or NULL (nothing added); has_cond (B) or NULL (every row has it); kind as
 * mdc_nn_timestep_forward; L blocks. */
void mdc_nn_embed_forward(const mdc_nn_embed_weights_t *w, const mdc_nn_embed_bufs_t *io,
                          const int *t, const float *cond, const unsigned char *has_cond,
                          size_t B, size_t D, size_t KF, size_t L, int kind);

#ifdef __cplusplus
}
#endif
#endif
