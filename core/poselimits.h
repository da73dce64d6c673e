/*
 * poselimits.h - anatomical limits on generated transition frames: no knee bent backwards, no
 * elbow folded past what people do.
 *
 * Generated frames come out of the network, the seam blending and the bone-length fix
 * (core/transition.h). The blending adds, near each seam, the difference between a clip's
 * real frames and the network's version of them; where the network's pose in the gap differs
 * from its pose at the seam, that difference can fold a joint the wrong way: a knee bent
 * backwards by up to 50 degrees, an elbow closed to 10 degrees (measured with `mdc eval`,
 * whose pose table gives the real data's range: knees 76-180, elbows 36-180 degrees on the
 * training split). This module runs last, after the foot solve (footfix.h), on the generated
 * frames only:
 *
 *   - Knees. A knee's bend side is that of (hip - knee) x (ankle - knee) against the hips'
 *     left axis (as mdc_metric_angles signs it). A backward knee is reflected across the
 *     plane through the hip-ankle line and the left axis: hip and ankle stay where they are,
 *     so do both bone lengths and a pinned foot, and the knee comes forward with the same
 *     interior angle. The reflection is the identity where the knee crosses that plane, so
 *     the motion stays continuous.
 *   - Elbows. An interior elbow angle below elbow_min_deg is opened to it by turning the
 *     forearm about the elbow in the arm's own plane (the wrist moves; the forearm keeps its
 *     length). Continuous as a clamp.
 *
 *   mdc_limits_params_t p = mdc_limits_default_params();
 *   mdc_limits_stats_t st;
 *   mdc_limits_apply(gen, n_frames, &p, &st);   // gen: (n, 17, 3), changed in place
 *
 * Off (the transition's limits flag 0), the frames are those of the steps before, bit for bit.
 * Cost: O(n); no allocation. Reentrant; never prints.
 */
#ifndef MDC_POSELIMITS_H
#define MDC_POSELIMITS_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_limits_params {
    int knees;            /* 1 (default): no knee bent backwards */
    double elbow_min_deg; /* 36 (default; the training split's 0.5 percentile); 0: off */
} mdc_limits_params_t;

typedef struct mdc_limits_stats {
    int knees_flipped;    /* knee frames reflected (both legs counted) */
    int elbows_opened;    /* elbow frames opened */
    double knee_max_deg;  /* the largest backward bend met, degrees past straight */
    double elbow_min_deg; /* the smallest elbow angle met, degrees */
} mdc_limits_stats_t;

mdc_limits_params_t mdc_limits_default_params(void);
/* Applies the limits to n frames of 17 joints (metres, any axes; the hips' left axis is taken
 * from each frame). st may be NULL. */
void mdc_limits_apply(float *gen, int n, const mdc_limits_params_t *p, mdc_limits_stats_t *st);

#ifdef __cplusplus
}
#endif
#endif
