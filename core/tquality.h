/*
 * tquality.h - the quality figures of one finished transition, the same for the daemon's
 * `done` and Prometheus histograms and for the real-motion reference they are judged against.
 *
 *   mdc_tquality_t q;
 *   int rc = mdc_tquality(m, his, gap, &q);       // m: his known + gap generated + rest known
 *   if (q.seam_acc > p95.seam_acc) ...            // p95: the same call on real windows
 *
 * One definition for both sides, so a figure from a generated transition and the 95th
 * percentile of the same figure over real windows (`mdc quality-ref`, docs/SERVER.md
 * "Quality") measure the same thing:
 *   - seams: mdc_transition_seams (core/transition.h), the worse of the entry and exit seam
 *     for each of position, velocity and acceleration;
 *   - floor: the lowest ankle of the known frames (the generated frames do not lower it;
 *     every frame when nothing is known), and against it mdc_metric_penetration and
 *     mdc_metric_skating (core/metrics.h) over the generated frames.
 *
 * (core/metrics.h is not included by this header: the daemon's own metrics.h shadows that name
 * in server/, so the daemon reaches these figures through this header only.)
 *
 * Reentrant; allocates two slices of the known frames and frees them before it returns.
 */
#ifndef MDC_TQUALITY_H
#define MDC_TQUALITY_H

#include "motion.h"

#ifdef __cplusplus
extern "C" {
#endif

/* An ankle more than this under the floor counts as below it (m): issue 16's "never more
 * than 1 cm below the floor", as `mdc eval` counts it. */
#define MDC_TQUALITY_FLOOR_TOL 0.01

typedef struct mdc_tquality {
    double seam_pos;    /* m: the larger of the two seams' position jumps */
    double seam_vel;    /* m/s */
    double seam_acc;    /* m/s^2 */
    double floor_depth; /* m: deepest ankle under the known frames' floor (0 when none) */
    double floor_below; /* share of generated frames with an ankle > FLOOR_TOL under it */
    double skating;     /* share of frame steps with a skating ankle (mdc_metric_skating) */
} mdc_tquality_t;

/* Figures of frames [his, his + gap) of m, a 17-joint motion whose other frames are known.
 * MDC_EINVAL on a layout outside the motion, MDC_ENOMEM. */
int mdc_tquality(const mdc_motion_t *m, int his, int gap, mdc_tquality_t *out);

#ifdef __cplusplus
}
#endif
#endif
