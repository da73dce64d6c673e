/*
 * core/fastmath.h - the fast exp and erf of the network kernels (core/nn.c forward,
 * core/nn_backward.c backward), in one place so both passes compute the same values.
 *
 *   #include "fastmath.h"
 *   y = mdc__fast_exp(x);          // about 2 ulp, x clamped to [-87, 88], NaN passed through
 *   y = mdc__fast_erf(x);          // 3.8e-7 absolute in float, exactly +-1 beyond 3.92
 *   y = mdc__fast_sigmoid(x);      // 1 / (1 + e^-x) through mdc__fast_exp
 *
 * Branch-free static inline functions, so loops calling them vectorise (libm's expf and erff
 * are scalar calls); no -ffast-math anywhere (docs/STYLE.md, section 7). Internal to core:
 * the double underscore says no other layer includes this header. The error bounds are
 * checked through the kernels that use them: tests/unit/core/nn.c and nn_backward.c against
 * libm references, and the golden tests against tests/ref/.
 */
#ifndef MDC_FASTMATH_H
#define MDC_FASTMATH_H

#include <stdint.h>

/* exp(x) without libm, branch-free so that loops calling it vectorise (the libm call is
 * scalar and was a third of the non-GEMM time). Range reduction x = k ln2 + r with a
 * two-part ln2 (Cody-Waite), |r| <= ln2/2, then the degree-7 Taylor polynomial of e^r
 * (truncation error < 5e-9 relative) and 2^k built in the exponent bits. Accuracy is about
 * 2 ulp; inputs are clamped to [-87, 88] so 2^k stays a normal float (e^-87 ~ 1.6e-38 is
 * "zero" for every use here: sigmoid, SiLU, softmax). k is rounded with the 1.5*2^23 trick,
 * which is exact without -ffast-math and needs no SSE4.1 round instruction. */
static inline float mdc__fast_exp(float x) {
    /* The clamps map NaN to -87 (a comparison with NaN is false), so the integer conversion
     * below never sees NaN, which would be undefined behaviour; the NaN itself is returned
     * at the end, so a non-finite network still reads as non-finite. */
    const float x_in = x;
    x = x > -87.0f ? x : -87.0f;
    x = x < 88.0f ? x : 88.0f;
    float kf = x * 1.44269504f + 12582912.0f;
    kf -= 12582912.0f;
    float r = x - kf * 0.693145751953125f; /* ln2 high part: exact product for |k| < 2^11 */
    r = r - kf * 1.428606765330187e-06f;   /* ln2 low part */
    float p = 1.0f / 5040.0f;
    p = p * r + 1.0f / 720.0f;
    p = p * r + 1.0f / 120.0f;
    p = p * r + 1.0f / 24.0f;
    p = p * r + 1.0f / 6.0f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    union {
        int32_t i;
        float f;
    } two_k = {((int32_t) kf + 127) << 23};
    return x_in == x_in ? p * two_k.f : x_in;
}

/* erf(x), branch-free for vectorisation: erf(x) = x P(x^2) / Q(x^2) on [-3.92, 3.92] with
 * P of degree 6 and Q of degree 5 (Q(0) = 1), and +-1 beyond, where the true value is
 * within 4e-8 of 1. The coefficients are a least-squares rational fit made for this file
 * (iteratively reweighted linearised fit of x P - erf(x) Q over 20,001 points of [0, 3.92]
 * with numpy): max error 3.4e-9 in double, 3.8e-7 absolute when evaluated in float. The
 * first coefficient is 2/sqrt(pi), as the Taylor series demands. It replaced a degree-18
 * Chebyshev series of the same accuracy at 2.5x fewer operations. */
static inline float mdc__fast_erf(float x) {
    const float lim = 3.92f;
    float xc = x < -lim ? -lim : x;
    xc = xc > lim ? lim : xc;
    const float u = xc * xc;
    float p = -1.325870572e-08f;
    p = p * u + 4.704257654e-06f;
    p = p * u + 3.798430436e-04f;
    p = p * u + 3.828943404e-03f;
    p = p * u + 5.426052822e-02f;
    p = p * u + 1.846509110e-01f;
    p = p * u + 1.128379181e+00f;
    float q = 6.329327640e-05f;
    q = q * u + 1.303634944e-03f;
    q = q * u + 1.542214213e-02f;
    q = q * u + 1.137449467e-01f;
    q = q * u + 4.969761383e-01f;
    q = q * u + 1.0f;
    float r = xc * p / q;
    r = x >= lim ? 1.0f : r; /* saturate exactly, so GELU(-100) is 0, not -1e-6 */
    r = x <= -lim ? -1.0f : r;
    return r;
}

/* The logistic function through mdc__fast_exp (sigmoid gates, SiLU and their gradients). */
static inline float mdc__fast_sigmoid(float x) {
    return 1.0f / (1.0f + mdc__fast_exp(-x));
}

#endif
