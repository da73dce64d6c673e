/*
 * nn.c - forward kernels of the denoising transformer, and their slow references.
 *
 * Design: the GEMMs (Linear layers, and the two small products inside attention) go through
 * cblas_sgemm, which is where nearly all of the time goes; everything else is a single pass
 * over rows that are short enough (512 floats) to stay in L1, so each kernel reads its input
 * once and writes its output once. Reductions use eight independent float accumulators so
 * that the compiler can vectorise them without -ffast-math (the sum order is fixed, hence the
 * result does not depend on the batch a row travels in). The `_ref` versions are naive loops
 * accumulating in double; they exist only to test the fast ones.
 *
 * Numerics follow PyTorch's float32 CPU kernels: LayerNorm with biased variance and eps
 * inside the sqrt, GELU in its exact erf form, x / (1 + exp(-x)) for SiLU, max-subtracted
 * softmax, and a timestep embedding whose arguments are rounded to float as torch computes
 * them (t up to 999 times a float frequency: computing that product in double would move
 * cos/sin by up to 3e-5, more than the golden tests allow). exp and erf are our own
 * branch-free approximations (~2 ulp and ~2e-7 absolute) rather than libm calls, because
 * libm's are scalar: with them the activations took as long as a third of the GEMMs. The
 * tests bound every kernel against a double-precision reference. */
/* The elementwise loops below clamp with `x < c ? c : x`; under GCC's default
 * -ftrapping-math a comparison may raise an FP exception, so GCC refuses to if-convert and
 * vectorise them. Nothing in mdcd inspects FP exception flags, and the results are
 * bit-identical either way (this is not -ffast-math: no reassociation, no contraction).
 * clang already assumes no FP traps by default. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-trapping-math")
#endif

#include "fastmath.h"
#include "nn.h"

#include <cblas.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ------------------------------------------------------------------ helpers */

/* The elementwise kernels are compiled twice, for AVX2 and for the baseline (SSE2), and
 * the loader picks one at start-up (GCC/clang function multi-versioning): 8-wide vectors
 * make GELU, SiLU and the fused Stylization front 2.2-2.4x faster than SSE2 here, without
 * making the whole build depend on -march=native. No FMA contraction happens in either
 * version (ISO C mode: -ffp-contract=off), so both give the same bits. */
/* ThreadSanitizer (and MemorySanitizer) instrument the ifunc resolver, which runs during
 * relocation before their runtime is up, and crash there: those builds use one version. */
#if defined(__SANITIZE_THREAD__)
#define MDC_NN_SANITIZER_NO_IFUNC 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define MDC_NN_SANITIZER_NO_IFUNC 1
#endif
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(MDC_NO_CLONES) && \
    !defined(MDC_NN_SANITIZER_NO_IFUNC)
#define VEC_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define VEC_CLONES
#endif

/* Sum of n floats with eight fixed lanes: vectorisable and independent of the caller. */
static inline float sum_lanes(const float *x, size_t n) {
    float a[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (int j = 0; j < 8; j++) a[j] += x[i + j];
    float s = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    for (; i < n; i++) s += x[i];
    return s;
}

/* Sum of (x - m)^2 over n floats, same lane scheme. */
static inline float sqdev_lanes(const float *x, float m, size_t n) {
    float a[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (int j = 0; j < 8; j++) {
            float d = x[i + j] - m;
            a[j] += d * d;
        }
    float s = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    for (; i < n; i++) s += (x[i] - m) * (x[i] - m);
    return s;
}

static inline float silu1(float x) {
    return x / (1.0f + mdc__fast_exp(-x));
}

/* ------------------------------------------------------------------ linear */

/* One row (the per-sample linears at batch 1: time MLP, cond_embed, the all-blocks
 * Stylization linear) goes to sgemv: sgemm packs the whole weight matrix before using it
 * once, and for a cold 8192 x 512 weight that made it 2.7x slower than sgemv here. */
void mdc_nn_linear_forward(float *y, const float *x, const float *w, const float *b, size_t M,
                           size_t K, size_t N) {
    float beta = 0.0f;
    if (b) {
        for (size_t i = 0; i < M; i++) memcpy(y + i * N, b, N * sizeof(float));
        beta = 1.0f;
    }
    if (M == 1)
        cblas_sgemv(CblasRowMajor, CblasNoTrans, (int) N, (int) K, 1.0f, w, (int) K, x, 1, beta,
                    y, 1);
    else
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int) M, (int) N, (int) K, 1.0f, x,
                    (int) K, w, (int) K, beta, y, (int) N);
}

void mdc_nn_linear_forward_ref(float *y, const float *x, const float *w, const float *b,
                               size_t M, size_t K, size_t N) {
    for (size_t i = 0; i < M; i++)
        for (size_t o = 0; o < N; o++) {
            double s = b ? b[o] : 0.0;
            for (size_t k = 0; k < K; k++) s += (double) x[i * K + k] * w[o * K + k];
            y[i * N + o] = (float) s;
        }
}

/* ------------------------------------------------------------------ layernorm */

VEC_CLONES
void mdc_nn_layernorm_forward(float *y, float *mean, float *rstd, const float *x,
                              const float *gamma, const float *beta, size_t M, size_t C) {
    for (size_t i = 0; i < M; i++) {
        const float *xi = x + i * C;
        float *yi = y + i * C;
        float m = sum_lanes(xi, C) / (float) C;
        float r = 1.0f / sqrtf(sqdev_lanes(xi, m, C) / (float) C + MDC_NN_LN_EPS);
        for (size_t c = 0; c < C; c++) yi[c] = (xi[c] - m) * r * gamma[c] + beta[c];
        if (mean) mean[i] = m;
        if (rstd) rstd[i] = r;
    }
}

void mdc_nn_layernorm_forward_ref(float *y, float *mean, float *rstd, const float *x,
                                  const float *gamma, const float *beta, size_t M, size_t C) {
    for (size_t i = 0; i < M; i++) {
        double m = 0, v = 0;
        for (size_t c = 0; c < C; c++) m += x[i * C + c];
        m /= (double) C;
        for (size_t c = 0; c < C; c++) v += (x[i * C + c] - m) * (x[i * C + c] - m);
        v /= (double) C;
        double r = 1.0 / sqrt(v + 1e-5);
        for (size_t c = 0; c < C; c++)
            y[i * C + c] = (float) ((x[i * C + c] - m) * r * gamma[c] + beta[c]);
        if (mean) mean[i] = (float) m;
        if (rstd) rstd[i] = (float) r;
    }
}

/* ------------------------------------------------------------------ activations */

VEC_CLONES
void mdc_nn_gelu_forward(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) {
        float v = x[i];
        y[i] = 0.5f * v * (1.0f + mdc__fast_erf(v * (float) M_SQRT1_2));
    }
}

void mdc_nn_gelu_forward_ref(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = (float) (0.5 * x[i] * (1.0 + erf(x[i] / sqrt(2.0))));
}

VEC_CLONES
void mdc_nn_silu_forward(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = silu1(x[i]);
}

void mdc_nn_silu_forward_ref(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = (float) (x[i] / (1.0 + exp(-(double) x[i])));
}

VEC_CLONES
void mdc_nn_sigmoid_forward(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = 1.0f / (1.0f + mdc__fast_exp(-x[i]));
}

void mdc_nn_sigmoid_forward_ref(float *y, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = (float) (1.0 / (1.0 + exp(-(double) x[i])));
}

VEC_CLONES
void mdc_nn_softmax_forward(float *y, const float *x, size_t rows, size_t n) {
    for (size_t r = 0; r < rows; r++) {
        const float *xr = x + r * n;
        float *yr = y + r * n;
        float mx = xr[0];
        for (size_t i = 1; i < n; i++) mx = xr[i] > mx ? xr[i] : mx;
        for (size_t i = 0; i < n; i++) yr[i] = mdc__fast_exp(xr[i] - mx);
        float s = 0.0f;
        for (size_t i = 0; i < n; i++) s += yr[i];
        float inv = 1.0f / s;
        for (size_t i = 0; i < n; i++) yr[i] *= inv;
    }
}

void mdc_nn_softmax_forward_ref(float *y, const float *x, size_t rows, size_t n) {
    for (size_t r = 0; r < rows; r++) {
        double mx = x[r * n], s = 0;
        for (size_t i = 1; i < n; i++) mx = x[r * n + i] > mx ? x[r * n + i] : mx;
        for (size_t i = 0; i < n; i++) s += exp(x[r * n + i] - mx);
        for (size_t i = 0; i < n; i++) y[r * n + i] = (float) (exp(x[r * n + i] - mx) / s);
    }
}

/* ------------------------------------------------------------------ attention */

/* Per sample and head two small products, S = q k^T (T x T over dh) and y = P v: with the
 * paper's T = 20, dh = 64 they are 25.6k multiply-adds each. Measured here (1 thread,
 * batch 32), 512 cblas_sgemm calls of that size take 0.8 ms, hand-written loops (axpy over
 * a transposed key block) 2.7 ms, so they go to cblas_sgemm like everything else; q, k, v
 * are read in place through the leading dimension 3D, and y is written in place with
 * leading dimension D, so nothing is copied. */
void mdc_nn_attention_forward(float *y, float *probs, const float *qkv, size_t B, size_t T,
                              size_t H, size_t dh) {
    const size_t D = H * dh, ld = 3 * D;
    const float scale = 1.0f / sqrtf((float) dh);
    for (size_t b = 0; b < B; b++) {
        const float *base = qkv + b * T * ld;
        for (size_t h = 0; h < H; h++) {
            float *P = probs + (b * H + h) * T * T;
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int) T, (int) T, (int) dh,
                        scale, base + h * dh, (int) ld, base + D + h * dh, (int) ld, 0.0f, P,
                        (int) T);
            mdc_nn_softmax_forward(P, P, T, T);
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int) T, (int) dh, (int) T,
                        1.0f, P, (int) T, base + 2 * D + h * dh, (int) ld, 0.0f,
                        y + b * T * D + h * dh, (int) D);
        }
    }
}

void mdc_nn_attention_forward_ref(float *y, float *probs, const float *qkv, size_t B, size_t T,
                                  size_t H, size_t dh) {
    const size_t D = H * dh, ld = 3 * D;
    for (size_t b = 0; b < B; b++)
        for (size_t h = 0; h < H; h++) {
            float *P = probs + (b * H + h) * T * T;
            for (size_t n = 0; n < T; n++) {
                double s[T > 0 ? T : 1], mx = -INFINITY, tot = 0;
                for (size_t m = 0; m < T; m++) {
                    double d = 0;
                    for (size_t j = 0; j < dh; j++)
                        d += (double) qkv[(b * T + n) * ld + h * dh + j] *
                             qkv[(b * T + m) * ld + D + h * dh + j];
                    s[m] = d / sqrt((double) dh);
                    if (s[m] > mx) mx = s[m];
                }
                for (size_t m = 0; m < T; m++) tot += exp(s[m] - mx);
                for (size_t m = 0; m < T; m++) P[n * T + m] = (float) (exp(s[m] - mx) / tot);
                for (size_t j = 0; j < dh; j++) {
                    double acc = 0;
                    for (size_t m = 0; m < T; m++)
                        acc += exp(s[m] - mx) / tot * qkv[(b * T + m) * ld + 2 * D + h * dh + j];
                    y[(b * T + n) * D + h * dh + j] = (float) acc;
                }
            }
        }
}

/* ------------------------------------------------------------------ FiLM */

VEC_CLONES
void mdc_nn_film_forward(float *u, const float *x, const float *ss, size_t B, size_t T, size_t C,
                         size_t ld_ss) {
    for (size_t b = 0; b < B; b++) {
        const float *scale = ss + b * ld_ss, *shift = scale + C;
        for (size_t n = 0; n < T; n++) {
            const float *xr = x + (b * T + n) * C;
            float *ur = u + (b * T + n) * C;
            for (size_t c = 0; c < C; c++) ur[c] = xr[c] * (1.0f + scale[c]) + shift[c];
        }
    }
}

void mdc_nn_film_forward_ref(float *u, const float *x, const float *ss, size_t B, size_t T,
                             size_t C, size_t ld_ss) {
    for (size_t b = 0; b < B; b++)
        for (size_t n = 0; n < T; n++)
            for (size_t c = 0; c < C; c++)
                u[(b * T + n) * C + c] =
                    (float) ((double) x[(b * T + n) * C + c] * (1.0 + ss[b * ld_ss + c]) +
                             ss[b * ld_ss + C + c]);
}

VEC_CLONES
void mdc_nn_ln_film_silu_forward(float *s, float *u, float *mean, float *rstd, const float *x,
                                 const float *gamma, const float *beta, const float *ss,
                                 size_t B, size_t T, size_t C, size_t ld_ss) {
    for (size_t b = 0; b < B; b++) {
        const float *scale = ss + b * ld_ss, *shift = scale + C;
        for (size_t n = 0; n < T; n++) {
            const size_t row = b * T + n;
            const float *xr = x + row * C;
            float *sr = s + row * C;
            float m = sum_lanes(xr, C) / (float) C;
            float r = 1.0f / sqrtf(sqdev_lanes(xr, m, C) / (float) C + MDC_NN_LN_EPS);
            if (u) {
                float *ur = u + row * C;
                for (size_t c = 0; c < C; c++) {
                    float v = ((xr[c] - m) * r * gamma[c] + beta[c]) * (1.0f + scale[c]) +
                              shift[c];
                    ur[c] = v;
                    sr[c] = silu1(v);
                }
            } else {
                for (size_t c = 0; c < C; c++)
                    sr[c] = silu1(((xr[c] - m) * r * gamma[c] + beta[c]) * (1.0f + scale[c]) +
                                  shift[c]);
            }
            if (mean) mean[row] = m;
            if (rstd) rstd[row] = r;
        }
    }
}

void mdc_nn_ln_film_silu_forward_ref(float *s, float *u, float *mean, float *rstd,
                                     const float *x, const float *gamma, const float *beta,
                                     const float *ss, size_t B, size_t T, size_t C,
                                     size_t ld_ss) {
    /* Composition of the reference kernels, through a float buffer row by row (as the
     * unfused PyTorch graph does). */
    for (size_t b = 0; b < B; b++)
        for (size_t n = 0; n < T; n++) {
            const size_t row = b * T + n;
            float ln[C > 0 ? C : 1], uu[C > 0 ? C : 1];
            mdc_nn_layernorm_forward_ref(ln, mean ? mean + row : NULL, rstd ? rstd + row : NULL,
                                         x + row * C, gamma, beta, 1, C);
            mdc_nn_film_forward_ref(uu, ln, ss + b * ld_ss, 1, 1, C, ld_ss);
            if (u) memcpy(u + row * C, uu, C * sizeof(float));
            mdc_nn_silu_forward_ref(s + row * C, uu, C);
        }
}

/* ------------------------------------------------------------------ gate */

VEC_CLONES
void mdc_nn_gate_forward(float *out, const float *z, const float *a, const float *f, size_t n) {
    for (size_t i = 0; i < n; i++) {
        float g = 1.0f / (1.0f + mdc__fast_exp(-z[i]));
        out[i] = g * a[i] + (1.0f - g) * f[i];
    }
}

void mdc_nn_gate_forward_ref(float *out, const float *z, const float *a, const float *f,
                             size_t n) {
    for (size_t i = 0; i < n; i++) {
        double g = 1.0 / (1.0 + exp(-(double) z[i]));
        out[i] = (float) (g * a[i] + (1.0 - g) * f[i]);
    }
}

/* ------------------------------------------------------------------ timestep embedding */

void mdc_nn_timestep_forward(float *y, const int *t, size_t B, size_t D, int kind) {
    const size_t half = D / 2;
    const float c = (float) -9.210340371976184; /* -ln(10000), rounded to float as torch does */
    for (size_t b = 0; b < B; b++) {
        float *yb = y + b * D;
        const float tf = (float) t[b];
        for (size_t i = 0; i < half; i++) {
            float freq = expf((c * (float) i) / (float) half);
            float arg = tf * freq;
            if (kind == 0) {
                yb[i] = cosf(arg);
                yb[half + i] = sinf(arg);
            } else {
                yb[2 * i] = sinf(arg);
                yb[2 * i + 1] = cosf(arg);
            }
        }
    }
}

void mdc_nn_timestep_forward_ref(float *y, const int *t, size_t B, size_t D, int kind) {
    const size_t half = D / 2;
    for (size_t b = 0; b < B; b++)
        for (size_t i = 0; i < half; i++) {
            double arg = t[b] * exp(-log(10000.0) * (double) i / (double) half);
            if (kind == 0) {
                y[b * D + i] = (float) cos(arg);
                y[b * D + half + i] = (float) sin(arg);
            } else {
                y[b * D + 2 * i] = (float) sin(arg);
                y[b * D + 2 * i + 1] = (float) cos(arg);
            }
        }
}

/* ------------------------------------------------------------------ conditioning stage */

void mdc_nn_embed_forward(const mdc_nn_embed_weights_t *w, const mdc_nn_embed_bufs_t *io,
                          const int *t, const float *cond, const unsigned char *has_cond,
                          size_t B, size_t D, size_t KF, size_t L, int kind) {
    mdc_nn_timestep_forward(io->tsin, t, B, D, kind);
    mdc_nn_linear_forward(io->th_pre, io->tsin, w->te0_w, w->te0_b, B, D, D);
    mdc_nn_silu_forward(io->th, io->th_pre, B * D);
    mdc_nn_linear_forward(io->emb, io->th, w->te2_w, w->te2_b, B, D, D);
    int any = 0;
    if (cond && w->ce_w)
        for (size_t b = 0; b < B && !any; b++) any = !has_cond || has_cond[b];
    if (any) {
        mdc_nn_linear_forward(io->cemb, cond, w->ce_w, w->ce_b, B, KF, D);
        for (size_t b = 0; b < B; b++)
            if (!has_cond || has_cond[b])
                for (size_t k = 0; k < D; k++) io->emb[b * D + k] += io->cemb[b * D + k];
    }
    mdc_nn_silu_forward(io->semb, io->emb, B * D);
    mdc_nn_linear_forward(io->E, io->semb, w->sty_w, w->sty_b, B, D, 4 * L * D);
}
