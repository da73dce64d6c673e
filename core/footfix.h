/*
 * footfix.h - contact-aware foot solve for generated transition frames.
 *
 * The network's gait lets a planted foot slide with the pelvis and sink below the floor. This
 * module post-processes the generated frames of a transition (after seam blending and the
 * bone-length fix, core/transition.h): it finds foot contacts, pins each foot's horizontal
 * position and its height during a contact, keeps the ankles at or above the floor (within
 * 2 mm with the floor guarantee, docs/ALGORITHMS.md), and
 * re-solves each moved leg with two-bone IK (hip fixed, thigh and shin lengths kept, the knee
 * in its own bend plane), so the body stays connected:
 *
 *   mdc_footfix_params_t p = mdc_footfix_default_params();
 *   mdc_footfix_stats_t st;
 *   // gen: the n generated frames (n, 17, 3), between the last frame of a and the first of b
 *   mdc_footfix_apply(gen, n, a, b, &p, &st, &err);
 *
 * Inputs: a and b are 17-joint motions at the rate of gen (the model rate): a's last frame
 * comes right before gen[0], b's first right after gen[n-1]. Their frames are read, never
 * written: only gen changes, and only the ankles and knees of legs that are moved.
 *
 * Floor: the lowest ankle height of a, of b, interpolated linearly across the gap (two clips
 * may have been recorded on different floors). Contacts: an ankle enters contact when it is
 * less than on_height above the floor and its horizontal speed is below on_speed, and leaves
 * it when above off_height or faster than off_speed (hysteresis), run over the last and
 * first frames of a and b as well, so a contact at a seam is inherited from the clip: it is
 * pinned where the clip's foot is. docs/ALGORITHMS.md ("Foot contact") has the whole method.
 *
 * Before all that the upper body's joint speeds are limited to what the clips allow
 * (speedlimit.h); swing feet get clearance while the other foot supports; every moved knee
 * bends forwards; and last, no ankle stays more than 2 mm under the floor (the floor
 * guarantee). Each has its switch below (off: bit for bit the solve without it).
 *
 * Cost: O(n) per foot plus a few small allocations; the speed limit at most 64 passes of
 * O(n); nothing is done for n < 1. Reentrant, except mdc_footfix_set_default_params.
 */
#ifndef MDC_FOOTFIX_H
#define MDC_FOOTFIX_H

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mdc_footfix_params {
    double on_height;     /* enter contact: ankle less than this above the floor (m), 0.03 */
    double off_height;    /* leave contact: ankle more than this above the floor (m), 0.06 */
    double on_speed;      /* enter contact: horizontal ankle speed below this (m/s), 0.3 */
    double off_speed;     /* leave contact: horizontal ankle speed above this (m/s), 0.6 */
    int min_frames;       /* shortest contact inside the gap that is pinned, 3 */
    double max_offset;    /* a pin holds while the network's foot is within this of it
                           * horizontally (m); the contact is cut where it strays further, 0.10 */
    int ramp_frames;      /* half-width of the floor lift's bump (frames), 6 */
    int max_blend_frames; /* longest blend from a contact's offset back to the network's foot
                           * (frames): swings up to twice this long are blended whole, 15 */
    int seam_frames;      /* a pin next to a seam fades in over this many frames from the
                           * network's foot (which seam blending made continue the clip's), 12 */
    double knee_max_deg;  /* straightest knee the IK makes (interior hip-knee-ankle angle), 180:
                           * the data's range reaches a straight leg (ALGORITHMS.md); the knee
                           * never bends backwards past its old side */
    int floor_guard;      /* 1 (default): after the leg solve, no ankle more than 2 mm under
                           * the floor anywhere in the gap (exact solve of the legs there,
                           * on smooth bumps); 0: the smoothed knee's few mm and the seam
                           * tolerance (up to about 4 cm under it next to a seam) */
    int knee_forward;     /* 1 (default): every leg the solve moves bends its knee forwards
                           * (hinge axis along the hips' left axis), so a network knee that
                           * crosses the hip-ankle line is not flipped from frame to frame;
                           * 0: the knee keeps the network's side */
    double speed_factor;  /* 1.2 (default): first, no upper-body joint faster than this
                           * times its top speed over a and b (at least 1 m/s), by smoothing
                           * its chain's bones in time where it is over (core/speedlimit.h);
                           * 0: off */
    int speed_passes;     /* most smoothing passes of the speed limit, 64 */
    int leg_speed;        /* 1 (default, with speed_factor > 0): after the leg solve, the
                           * knees and ankles off the pinned frames get the same limit
                           * (mdc_speed_limit_legs); 0: off */
    double swing_clear;   /* 0.055 (default): a foot out of contact moving faster than
                           * off_speed while the other one is within on_height of the floor and
                           * slower (it supports) is lifted to at least this over the floor
                           * (m), bumps as the floor lift's; 0: off */
} mdc_footfix_params_t;

/* The defaults every caller takes (the transition engine among them): the built-in values
 * below, or what mdc_footfix_set_default_params last set. */
mdc_footfix_params_t mdc_footfix_default_params(void);
/* The built-in values, whatever was set. */
mdc_footfix_params_t mdc_footfix_builtin_params(void);
/* Sets the process's defaults (a command-line tool's flags: `mdc --foot-off STAGE`); NULL
 * restores the built-in ones. Not thread-safe: call before any transition starts. */
void mdc_footfix_set_default_params(const mdc_footfix_params_t *p);

/* What one call did, summed over both feet. */
typedef struct mdc_footfix_stats {
    int contacts;     /* contact intervals that touch the gap (inherited ones included) */
    int pinned;       /* foot-frames of the gap pulled towards a contact pin (weight > 0) */
    int lifted;       /* foot-frames raised to keep the ankle at the floor */
    double max_lift;  /* largest lift (m) */
    int clamped;      /* foot-frames whose target was out of the leg's reach */
    int speed_passes; /* smoothing passes the speed limit ran (0: no joint was over) */
    int swing_lifted; /* foot-frames given swing clearance */
} mdc_footfix_stats_t;

/* Applies the foot solve to gen (n, 17, 3) in place, given the clips before and after it.
 * stats may be NULL. Errors: shapes (17 joints, n >= 0, a and b with frames) and out of
 * memory; gen is unchanged on a shape error (out of memory may leave the speed limit's
 * change). */
int mdc_footfix_apply(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b,
                      const mdc_footfix_params_t *p, mdc_footfix_stats_t *stats, mdc_error_t *err);

/* Two-bone IK of one leg: moves knee and ankle (each float[3]) so the ankle reaches target
 * (clamped to the reach that knee angles in [.., knee_max_deg] and a folded knee allow),
 * keeping |knee - hip| and |ankle - knee| and the knee on its side of the hip-target line in
 * the plane of hip, knee and target. Returns 1 when the target was clamped, 0 otherwise. */
int mdc_footfix_leg_ik(const float *hip, float *knee, float *ankle, const double *target,
                       double knee_max_deg);

#ifdef __cplusplus
}
#endif
#endif
