/*
 * nn_backward.c - backward kernels (and training-only forwards) of the denoising transformer.
 *
 * Design: the same split as nn.c. The three products of a Linear's backward are sgemm calls
 * with beta = 1, so they accumulate into the caller's gradient without a temporary; the
 * per-row ops (LayerNorm, FiLM, the activations) are one pass over a row that stays in L1.
 * Every kernel accumulates (+=): the caller zeroes its gradient block once per step and the
 * routing of residuals, of the shared emb and of weights used by several rows is then free.
 *
 * Numerics: the derivatives are the analytic ones of reference §1.11, in float. Row
 * reductions (LayerNorm's two means over C = 256..512) use eight fixed float lanes, so they
 * vectorise and do not depend on the caller; the softmax row dot over T = 20 keys is in
 * double. A near-constant LayerNorm input (rstd ~ 316 when the zero-initialised linear2
 * feeds it exact zeros) stays well-conditioned: there xhat is exactly 0 and dx reduces to
 * rstd (g - mean(g)).
 * Dropout masks hold the inverted-dropout multiplier itself (0 or 1/(1-p)), so forward and
 * backward are the same multiply and the mask is reproducible from the generator's state.
 */
/* Clamps and sign selects in the loops below are `x < c ? c : x`; under GCC's default
 * -ftrapping-math a comparison may raise an FP exception, so GCC would not if-convert and
 * vectorise them. Nothing in mdcd reads FP exception flags and results are bit-identical
 * (not -ffast-math: no reassociation, no contraction), as in nn.c. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-trapping-math")
#endif
#include "fastmath.h"
#include "nn_backward.h"

#include "nn.h"

#include <cblas.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ------------------------------------------------------------------ helpers */

/* The hot elementwise kernels are compiled for AVX2 and for the baseline, picked at load
 * time (function multi-versioning, as nn.c does); ISO C mode keeps FMA contraction off, so
 * both versions give the same bits. */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(MDC_NO_CLONES)
#define VEC_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define VEC_CLONES
#endif

/* GELU'(x) = Phi(x) + x phi(x) with one exponential: e = exp(-x^2/2) gives phi = e/sqrt(2 pi)
 * and, through Abramowitz & Stegun 7.1.26 (|error| <= 1.5e-7) at y = |x|/sqrt 2,
 * erf(y) = 1 - t (a1 + t (a2 + ...)) e with t = 1 / (1 + p y). */
static inline float gelu_grad(float x) {
    const float e = mdc__fast_exp(-0.5f * x * x);
    const float y = (x < 0 ? -x : x) * 0.70710678118654752f;
    const float t = 1.0f / (1.0f + 0.3275911f * y);
    float poly = 1.061405429f;
    poly = poly * t - 1.453152027f;
    poly = poly * t + 1.421413741f;
    poly = poly * t - 0.284496736f;
    poly = poly * t + 0.254829592f;
    float erf_y = 1.0f - t * poly * e;
    float erf_x = x < 0 ? -erf_y : erf_y;
    return 0.5f * (1.0f + erf_x) + x * 0.3989422804014327f * e;
}

/* Dot product with eight fixed lanes (vectorisable without reassociation flags). */
static inline float dot8(const float *a, const float *b, size_t n) {
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (int j = 0; j < 8; j++) acc[j] += a[i + j] * b[i + j];
    float s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (; i < n; i++) s += a[i] * b[i];
    return s;
}

/* ------------------------------------------------------------------ linear */

void mdc_nn_linear_backward(float *dx, float *dw, float *db, const float *dy, const float *x,
                            const float *w, size_t M, size_t K, size_t N) {
    if (dx)
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int) M, (int) K, (int) N, 1.0f,
                    dy, (int) N, w, (int) K, 1.0f, dx, (int) K);
    if (dw)
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, (int) N, (int) K, (int) M, 1.0f,
                    dy, (int) N, x, (int) K, 1.0f, dw, (int) K);
    if (db)
        for (size_t i = 0; i < M; i++) {
            const float *r = dy + i * N;
            for (size_t o = 0; o < N; o++) db[o] += r[o];
        }
}

/* ------------------------------------------------------------------ layernorm */

/* One row: dxhat = gamma*dy given, xhat recomputed; shared by layernorm and the fused FiLM. */
VEC_CLONES static void ln_row_backward(float *dx, float *dgamma, float *dbeta, const float *dy,
                                       const float *x, float mean, float rstd,
                                       const float *gamma, size_t C) {
    /* the two row means in eight float lanes (vectorisable; C = 256..512 terms) */
    float a1[8] = {0, 0, 0, 0, 0, 0, 0, 0}, a2[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    size_t c = 0;
    for (; c + 8 <= C; c += 8)
        for (int l = 0; l < 8; l++) {
            float xh = (x[c + l] - mean) * rstd, g = gamma[c + l] * dy[c + l];
            a1[l] += g;
            a2[l] += g * xh;
        }
    float s1 = ((a1[0] + a1[4]) + (a1[1] + a1[5])) + ((a1[2] + a1[6]) + (a1[3] + a1[7]));
    float s2 = ((a2[0] + a2[4]) + (a2[1] + a2[5])) + ((a2[2] + a2[6]) + (a2[3] + a2[7]));
    for (; c < C; c++) {
        float xh = (x[c] - mean) * rstd, g = gamma[c] * dy[c];
        s1 += g;
        s2 += g * xh;
    }
    if (dgamma)
        for (c = 0; c < C; c++) dgamma[c] += dy[c] * ((x[c] - mean) * rstd);
    if (dbeta)
        for (c = 0; c < C; c++) dbeta[c] += dy[c];
    if (!dx) return;
    const float m1 = s1 / (float) C, m2 = s2 / (float) C;
    for (c = 0; c < C; c++) {
        float xh = (x[c] - mean) * rstd;
        dx[c] += rstd * (gamma[c] * dy[c] - m1 - xh * m2);
    }
}

void mdc_nn_layernorm_backward(float *dx, float *dgamma, float *dbeta, const float *dy,
                               const float *x, const float *mean, const float *rstd,
                               const float *gamma, size_t M, size_t C) {
    for (size_t i = 0; i < M; i++)
        ln_row_backward(dx ? dx + i * C : NULL, dgamma, dbeta, dy + i * C, x + i * C, mean[i],
                        rstd[i], gamma, C);
}

/* ------------------------------------------------------------------ activations */

VEC_CLONES void mdc_nn_gelu_backward(float *dx, const float *dy, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) dx[i] += dy[i] * gelu_grad(x[i]);
}

VEC_CLONES void mdc_nn_gelu_backward_mask(float *dx, const float *dy, const float *mask,
                                          const float *x, size_t n) {
    if (mask)
        for (size_t i = 0; i < n; i++) dx[i] = dy[i] * mask[i] * gelu_grad(x[i]);
    else
        for (size_t i = 0; i < n; i++) dx[i] = dy[i] * gelu_grad(x[i]);
}

VEC_CLONES void mdc_nn_silu_backward(float *dx, const float *dy, const float *x, size_t n) {
    for (size_t i = 0; i < n; i++) {
        float sg = mdc__fast_sigmoid(x[i]);
        dx[i] += dy[i] * sg * (1.0f + x[i] * (1.0f - sg));
    }
}

void mdc_nn_sigmoid_backward(float *dx, const float *dy, const float *y, size_t n) {
    for (size_t i = 0; i < n; i++) dx[i] += dy[i] * y[i] * (1.0f - y[i]);
}

void mdc_nn_softmax_backward(float *dx, const float *dy, const float *y, size_t rows, size_t n) {
    for (size_t r = 0; r < rows; r++) {
        const float *yr = y + r * n, *dr = dy + r * n;
        double s = 0;
        for (size_t i = 0; i < n; i++) s += (double) yr[i] * dr[i];
        const float sf = (float) s;
        for (size_t i = 0; i < n; i++) dx[r * n + i] += yr[i] * (dr[i] - sf);
    }
}

/* ------------------------------------------------------------------ dropout */

void mdc_nn_dropout_mask(float *mask, size_t n, float p, mdc_rng_t *rng) {
    if (p <= 0.0f) {
        for (size_t i = 0; i < n; i++) mask[i] = 1.0f;
        return;
    }
    /* One 64-bit draw decides two entries (its 32-bit halves against p * 2^32): masks are
     * the largest consumer of random bits in training. */
    const float keep = 1.0f / (1.0f - p);
    const uint64_t thr = (uint64_t) ((double) p * 4294967296.0);
    size_t i = 0;
    for (; i + 2 <= n; i += 2) {
        uint64_t u = mdc_rng_u64(rng);
        mask[i] = (u & 0xffffffffu) < thr ? 0.0f : keep;
        mask[i + 1] = (u >> 32) < thr ? 0.0f : keep;
    }
    if (i < n) mask[i] = (mdc_rng_u64(rng) & 0xffffffffu) < thr ? 0.0f : keep;
}

void mdc_nn_dropout_forward(float *y, const float *x, const float *mask, size_t n) {
    for (size_t i = 0; i < n; i++) y[i] = x[i] * mask[i];
}

void mdc_nn_dropout_backward(float *dx, const float *dy, const float *mask, size_t n) {
    for (size_t i = 0; i < n; i++) dx[i] += dy[i] * mask[i];
}

/* ------------------------------------------------------------------ attention */

/* Scores and softmax as nn.c's forward (same dot order, so with mask == NULL the result is
 * bit-identical to mdc_nn_attention_forward), then the weighted sum over the masked P. */
void mdc_nn_attention_forward_train(float *y, float *probs, const float *qkv,
                                    const float *mask, size_t B, size_t T, size_t H,
                                    size_t dh) {
    const size_t D = H * dh, ld = 3 * D;
    mdc_nn_attention_forward(y, probs, qkv, B, T, H, dh); /* probs, and y without dropout */
    if (!mask) return;
    for (size_t b = 0; b < B; b++) {
        const float *base = qkv + b * T * ld;
        for (size_t h = 0; h < H; h++) {
            const float *P = probs + (b * H + h) * T * T, *Mk = mask + (b * H + h) * T * T;
            for (size_t n = 0; n < T; n++) {
                float *yn = y + (b * T + n) * D + h * dh;
                for (size_t j = 0; j < dh; j++) yn[j] = 0.0f;
                for (size_t m = 0; m < T; m++) {
                    const float p = P[n * T + m] * Mk[n * T + m];
                    if (p == 0.0f) continue;
                    const float *v = base + m * ld + 2 * D + h * dh;
                    for (size_t j = 0; j < dh; j++) yn[j] += p * v[j];
                }
            }
        }
    }
}

VEC_CLONES void mdc_nn_attention_backward(float *dqkv, float *scratch, const float *dy, const float *qkv,
                               const float *probs, const float *mask, size_t B, size_t T,
                               size_t H, size_t dh) {
    const size_t D = H * dh, ld = 3 * D;
    const float scale = 1.0f / sqrtf((float) dh);
    float *dP = scratch; /* (T, T) */
    for (size_t b = 0; b < B; b++) {
        const float *base = qkv + b * T * ld;
        float *dbase = dqkv + b * T * ld;
        for (size_t h = 0; h < H; h++) {
            const float *P = probs + (b * H + h) * T * T;
            const float *Mk = mask ? mask + (b * H + h) * T * T : NULL;
            /* dPd[n,m] = dy_n . v_m ; dv_m += Pd[n,m] dy_n */
            for (size_t n = 0; n < T; n++) {
                const float *dyn = dy + (b * T + n) * D + h * dh;
                for (size_t m = 0; m < T; m++) {
                    const float *v = base + m * ld + 2 * D + h * dh;
                    float *dv = dbase + m * ld + 2 * D + h * dh;
                    const float pd = Mk ? P[n * T + m] * Mk[n * T + m] : P[n * T + m];
                    const float s = dot8(dyn, v, dh);
                    for (size_t j = 0; j < dh; j++) dv[j] += pd * dyn[j];
                    dP[n * T + m] = Mk ? s * Mk[n * T + m] : s;
                }
            }
            /* softmax backward in place: dS = P (dP - sum P dP), then the 1/sqrt(dh) */
            for (size_t n = 0; n < T; n++) {
                double acc = 0;
                for (size_t m = 0; m < T; m++) acc += (double) P[n * T + m] * dP[n * T + m];
                const float a = (float) acc;
                for (size_t m = 0; m < T; m++)
                    dP[n * T + m] = P[n * T + m] * (dP[n * T + m] - a) * scale;
            }
            /* dq_n += sum_m dS[n,m] k_m ; dk_m += sum_n dS[n,m] q_n */
            for (size_t n = 0; n < T; n++) {
                const float *q = base + n * ld + h * dh;
                float *dq = dbase + n * ld + h * dh;
                for (size_t m = 0; m < T; m++) {
                    const float ds = dP[n * T + m];
                    const float *k = base + m * ld + D + h * dh;
                    float *dk = dbase + m * ld + D + h * dh;
                    for (size_t j = 0; j < dh; j++) {
                        dq[j] += ds * k[j];
                        dk[j] += ds * q[j];
                    }
                }
            }
        }
    }
}

/* ------------------------------------------------------------------ FiLM */

void mdc_nn_film_backward(float *dx, float *dss, const float *dy, const float *x,
                          const float *ss, size_t B, size_t T, size_t C, size_t ld_ss) {
    for (size_t b = 0; b < B; b++) {
        const float *scale = ss + b * ld_ss;
        float *dscale = dss ? dss + b * ld_ss : NULL, *dshift = dss ? dscale + C : NULL;
        for (size_t n = 0; n < T; n++) {
            const float *dr = dy + (b * T + n) * C, *xr = x + (b * T + n) * C;
            if (dx) {
                float *dxr = dx + (b * T + n) * C;
                for (size_t c = 0; c < C; c++) dxr[c] += dr[c] * (1.0f + scale[c]);
            }
            if (dss)
                for (size_t c = 0; c < C; c++) {
                    dscale[c] += dr[c] * xr[c];
                    dshift[c] += dr[c];
                }
        }
    }
}

VEC_CLONES void mdc_nn_ln_film_silu_backward(float *dx, float *dgamma, float *dbeta, float *dss,
                                             const float *ds, const float *x, const float *u,
                                             const float *mean, const float *rstd,
                                             const float *gamma, const float *beta,
                                             const float *ss, size_t B, size_t T, size_t C,
                                             size_t ld_ss) {
    /* The LN output that multiplied (1 + scale) is recomputed from x, mean and rstd rather
     * than from (u - shift) / (1 + scale), which would lose everything where scale ~ -1.
     * dscale/dshift sum over the T tokens of a sample straight into dss (elementwise per
     * channel, so the loop vectorises across channels). */
    float dln[C > 0 ? C : 1];
    for (size_t b = 0; b < B; b++) {
        const float *scale = ss + b * ld_ss;
        float *dscale = dss ? dss + b * ld_ss : NULL, *dshift = dss ? dscale + C : NULL;
        for (size_t n = 0; n < T; n++) {
            const size_t row = b * T + n;
            const float *xr = x + row * C, *ur = u + row * C, *dsr = ds + row * C;
            const float m = mean[row], r = rstd[row];
            for (size_t c = 0; c < C; c++) {
                float sg = mdc__fast_sigmoid(ur[c]);
                dln[c] = dsr[c] * sg * (1.0f + ur[c] * (1.0f - sg)); /* du */
            }
            if (dss)
                for (size_t c = 0; c < C; c++) {
                    float ln = (xr[c] - m) * r * gamma[c] + beta[c];
                    dscale[c] += dln[c] * ln;
                    dshift[c] += dln[c];
                }
            for (size_t c = 0; c < C; c++) dln[c] *= 1.0f + scale[c];
            ln_row_backward(dx ? dx + row * C : NULL, dgamma, dbeta, dln, xr, m, r, gamma, C);
        }
    }
}

/* ------------------------------------------------------------------ gate */

VEC_CLONES void mdc_nn_gate_backward(float *dz, float *da, float *df, const float *dout,
                                     const float *z, const float *a, const float *f, size_t n) {
    for (size_t i = 0; i < n; i++) {
        float g = mdc__fast_sigmoid(z[i]);
        if (dz) dz[i] += dout[i] * (a[i] - f[i]) * g * (1.0f - g);
        if (da) da[i] += dout[i] * g;
        if (df) df[i] += dout[i] * (1.0f - g);
    }
}

VEC_CLONES void mdc_nn_gate_backward_set(float *dz, float *da, float *df, const float *dout,
                                         const float *z, const float *a, const float *f,
                                         size_t n) {
    for (size_t i = 0; i < n; i++) {
        float g = mdc__fast_sigmoid(z[i]), d = dout[i];
        dz[i] = d * (a[i] - f[i]) * g * (1.0f - g);
        da[i] = d * g;
        df[i] = d * (1.0f - g);
    }
}

/* ------------------------------------------------------------------ loss */

double mdc_nn_mse_forward_backward(float *dpred, const float *pred, const float *target,
                                   size_t n) {
    double s = 0;
    const float k = 2.0f / (float) n;
    for (size_t i = 0; i < n; i++) {
        float d = pred[i] - target[i];
        s += (double) d * d;
        if (dpred) dpred[i] = k * d;
    }
    return s / (double) n;
}
