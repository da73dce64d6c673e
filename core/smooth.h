/*
 * smooth.h - zero-phase (lag-free) temporal smoothing of joint positions, for the jitter of
 * video pose estimators.
 *
 * The filter is a 2nd-order Butterworth low-pass run forward and then backward over each
 * joint coordinate (filtfilt): the two passes cancel each other's phase, so nothing is
 * delayed, and the magnitude response is the square of one pass, |H(f)|^2 = 1 / (1 +
 * (f / f0)^4) (in the bilinear-warped frequency). The design frequency f0 is chosen so the
 * cut-off the caller names is the -3 dB point of the whole forward-backward filter at any
 * frame rate (f0 = cutoff / 0.8022 in warped frequency; one pass alone would be -3 dB at f0).
 * Combined gain at 120 Hz: 0.98 at 0.5 x cutoff, 0.5 at 1.25 x cutoff, 0.12 at 2 x cutoff.
 *
 * Ends: the clip is extended before filtering by point reflection (odd symmetry) about an
 * anchor at each end, so the filter sees a continuation with the same level and slope, and
 * the ends are not pulled towards zero or towards a flat line. The anchor is the end value of
 * a least-squares line through the first (last) L = max(3, round(rate / (2 cutoff))) frames,
 * not the raw end frame, so the end frames lose their jitter too.
 *
 *   mdc_smooth_params_t p = mdc_smooth_default_params();   // cutoff 6 Hz
 *   p.cutoff_hz = 4;
 *   mdc_motion_smooth(m, &p, &err);                         // in place, any joint count
 *
 * Choosing the cut-off: everyday human motion has almost all its joint-position energy below
 * 5-6 Hz; jitter from frame-by-frame 3D pose estimation is close to white. 6 Hz keeps walking,
 * gestures and dance; 4 Hz smooths harder (slow motion); 8-10 Hz for fast sport and impacts.
 * It must be below half the frame rate. Functions are reentrant; no global state.
 */
#ifndef MDC_SMOOTH_H
#define MDC_SMOOTH_H

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_smooth_params {
    double cutoff_hz; /* -3 dB point of the zero-phase filter; (0, rate / 2) */
} mdc_smooth_params_t;

mdc_smooth_params_t mdc_smooth_default_params(void);

/* Smooths every coordinate of every joint of m in place. MDC_EINVAL when the cut-off is not
 * in (0, rate / 2); clips of 1 or 2 frames are left unchanged. */
int mdc_motion_smooth(mdc_motion_t *m, const mdc_smooth_params_t *p, mdc_error_t *err);

/* The same filter on n samples of n_chan interleaved channels (x[i * n_chan + c]), doubles. */
int mdc_smooth_zero_phase(double *x, int n, int n_chan, double rate, double cutoff_hz,
                          mdc_error_t *err);

/* ---------------------------------------------------------------- finite-support estimator
 *
 * The derivative estimator of the virtual IMU (imu.h): a zero-phase FIR low-pass, the ideal
 * low-pass sin(2 pi fc t) / (pi t) cut to |t| <= H frames by a Blackman window and scaled to
 * unit DC gain, H = ceil(3 rate / fc). Its gain is 1 within 5e-4 up to 0.5 fc and within
 * 2e-3 up to 0.6 fc, 0.5 at fc, and under 2e-3 from 1.4 fc on (tests/unit/core/imu_est.c
 * measures it at 30, 50 and 120 Hz), so applied twice it is nearly the same as once. A
 * frame's output depends only on the input H frames either side of it: appending frames to a
 * clip changes nothing more than H frames before the old end (the daemon streams the IMU of
 * growing compositions on that property).
 *
 * Ends: the clip is extended by H frames at each end by point reflection about the end
 * sample, x(-i) = 2 x(0) - x(i) (likewise at the last frame). The extension continues the
 * clip with its own level and slope, so nothing is pulled towards zero or a flat line, and
 * constant and uniform motion come out unchanged; its curvature is odd about the end, so the
 * acceleration fades towards zero over the last ~rate / (2 fc) frames instead of spiking. (A
 * parabola fitted to the last H frames and continued instead kept walking accelerations at
 * the ends better but overshot on swinging limbs: measured in docs/IMU.md.)
 */

/* H for this rate and cut-off; 0 when the cut-off is not in (0, rate / 2). */
int mdc_smooth_fir_half_width(double rate, double cutoff_hz);

/* Filters n samples of n_chan interleaved channels in place. MDC_EINVAL (with a message
 * saying what is allowed) when the cut-off is not in (0, rate / 2) or n < H + 1. */
int mdc_smooth_fir_zero_phase(double *x, int n, int n_chan, double rate, double cutoff_hz,
                              mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
