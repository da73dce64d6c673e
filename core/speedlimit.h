/*
 * speedlimit.h - no joint of a generated transition faster than the clips around it allow.
 *
 * `mdc eval` found the bundled model's transitions with a joint above 1.25x the clip's own top
 * speed in 38% of the validation windows, against none in the real frames: bursts of the
 * wrists, elbows, head and shoulders (up to 5 m/s where the real wrist moves at 0.05) a few
 * frames after seam A and before seam B, where the network moves the upper body from the
 * clip's pose to its own in a few frames (docs/ALGORITHMS.md, "Speed limit"). This stage runs
 * on the generated frames before the foot solve (core/footfix.c calls it):
 *
 *   cap_j = factor * max(1 m/s, the top speed of joint j over the frames of a and b)
 *
 * and wherever an upper-body joint (spine to wrists) steps faster than its cap (or than the
 * pelvis at that step, which its bones cannot slow), the bone vectors of its chain (from the
 * spine to it) are smoothed in time there (1-2-1, four sweeps a pass, over a span that
 * widens with the passes; the last frame of a and the first of b held fixed, the smoothing
 * faded out over the 6 frames next to each), each kept at its length, and the upper body
 * rebuilt from the pelvis; a pelvis over its own cap (the trajectory surging, 0.6 to 3.2 m/s
 * within a running step where the clip runs at 2.1) is smoothed the same way, the whole body
 * moving with it; repeated until no step is over or max_iter passes. A
 * burst is spread over more frames with the same start and end, so the motion keeps its
 * path and the seams their frames. The legs' own motion is left to the foot solve, which
 * runs after.
 *
 *   mdc_speedlimit_stats_t st;
 *   mdc_speed_limit(gen, n, a, b, 1.2, 64, &st);   // gen: (n, 17, 3), changed in place
 *
 * Cost: O(n) per pass, one allocation; nothing moves when no step is over. Reentrant.
 */
#ifndef MDC_SPEEDLIMIT_H
#define MDC_SPEEDLIMIT_H

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_speedlimit_stats {
    int passes;                       /* smoothing passes run */
    int over_before;                  /* (joint, step) pairs over their cap before */
    int over_after;                   /* and after (0 unless max_iter ran out) */
    double worst_before, worst_after; /* largest speed over cap ratio */
} mdc_speedlimit_stats_t;

/* Limits the pelvis and upper-body joint speeds of gen (n, 17, 3), between a's last frame and b's
 * first (17-joint motions at gen's rate, rate taken from a). factor <= 0 or n < 1: nothing. Errors:
 * shapes, out of memory (gen unchanged). st may be NULL. */
int mdc_speed_limit(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b, double factor,
                    int max_iter, mdc_speedlimit_stats_t *st, mdc_error_t *err);

/* The same for the legs' knees and ankles (the bones hip -> knee -> ankle smoothed, hips and
 * everything else kept), after the foot solve: frames where frozen[g * 2 + side] is set
 * (side 0 right, 1 left; (n, 2), NULL: none) are left alone, so a planted foot stays. */
int mdc_speed_limit_legs(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b,
                         double factor, int max_iter, const unsigned char *frozen,
                         mdc_speedlimit_stats_t *st, mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
