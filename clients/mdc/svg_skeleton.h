/*
 * svg_skeleton.h - a strip of skeleton poses of a motion as one self-contained SVG picture.
 *
 * The strip shows N poses of a 17-joint motion (skeleton.h) side by side at one common
 * scale, each labelled with its time, over a ground line, with a timeline bar under it. When
 * the motion is a composed performance, `layout` (the frame counts clip, gap, clip, ... that
 * `mdc compose` and the protocol's "layout" field report) colours the generated frames
 * orange and the clips blue-grey, in the poses, the timeline and the legend, so the
 * junctions are visible at a glance. Right limbs are drawn darker than left limbs.
 *
 *   mdc_svg_skel_params_t p = mdc_svg_skel_default_params();
 *   p.n_poses = 12;                       // or p.every = 25
 *   p.view = MDC_SVG_VIEW_SIDE;           // heading to the right (see below)
 *   int parts[3] = {120, 90, 200};        // sum must equal m->n_frames
 *   p.layout = parts, p.n_layout = 3;
 *   if (mdc_svg_skel_write(m, &p, "strip.svg", &err) < 0) fprintf(stderr, "%s\n", err.msg);
 *
 * Views (orthographic). All three are defined from the character's overall heading: the mean
 * of the per-frame facing directions taken from the hips (facing = (l_hip - r_hip) x up, so
 * the canonical frame's +Z), over the drawn frame range; when that mean is too short (the
 * character turns about itself) the pelvis displacement first -> last is used, then +Z.
 * fixed_heading/heading_deg override it (e.g. one heading for several pictures).
 *   side   screen right = heading, screen up = +Y; the viewer stands on the character's
 *          right, so a forward walk goes left to right.
 *   front  screen right = the character's left, up = +Y; the viewer faces the character.
 *   top    screen right = heading, screen up = the character's left (seen from above).
 * Spreads: MDC_SVG_SPREAD_STRIP centres each pose (its pelvis) in its own cell, no overlap;
 * MDC_SVG_SPREAD_WORLD places each pose at its world position along the screen axes, so the
 * distance travelled shows (reads well for a walk in the side or top view).
 *
 * Output: plain SVG 1.1, no scripts, no CSS, no external fonts; every pose is one
 * <g class="pose" data-frame=".." data-time=".." data-part="clip|generated">. A regular file
 * is written to a temporary file and renamed, so a failed write leaves no half file; path "-"
 * is stdout, and an existing non-regular file (pipe, /dev/null) is written in place. About
 * 1.5 kB per pose.
 * Pure functions: no printing, no exit; thread-safe on distinct outputs.
 */
#ifndef MDC_CLI_SVG_SKELETON_H
#define MDC_CLI_SVG_SKELETON_H

#include "motion.h"
#include "status.h"

#define MDC_SVG_SKEL_MAX_POSES 500 /* bounds the file size (~1 MB) */
#define MDC_SVG_SKEL_MAX_PARTS 255 /* 2 * the protocol's 64 clips leaves room */

enum mdc_svg_view { MDC_SVG_VIEW_SIDE = 0, MDC_SVG_VIEW_FRONT, MDC_SVG_VIEW_TOP };
enum mdc_svg_spread { MDC_SVG_SPREAD_STRIP = 0, MDC_SVG_SPREAD_WORLD };

typedef struct mdc_svg_skel_params {
    int n_poses;        /* poses evenly spaced over [first, last], both ends included (12) */
    int every;          /* > 0: every K-th frame from `first` instead of n_poses (0) */
    int first, last;    /* frame range, inclusive; last < 0: the final frame (0, -1) */
    int view;           /* enum mdc_svg_view (side) */
    int spread;         /* enum mdc_svg_spread (strip) */
    int trail;          /* also draw the pelvis path seen from above (0) */
    int fixed_heading;  /* 1: use heading_deg instead of the heading from the hips (0) */
    double heading_deg; /* about +Y: 0 = +Z, 90 = +X (the canonical frame's left) */
    int width, height;  /* whole picture in px; 0 = automatic */
    const int *layout;  /* part frame counts: clip, gap, clip, ...; NULL = one clip */
    int n_layout;
    const char *title; /* NULL or "" = no title line */
} mdc_svg_skel_params_t;

mdc_svg_skel_params_t mdc_svg_skel_default_params(void);

/* Parses a view or spread name ("side", "front", "top"; "strip", "world"); -1 if unknown. */
int mdc_svg_skel_view_parse(const char *s);
int mdc_svg_skel_spread_parse(const char *s);

/* The frames the strip would draw, in order, into frames[0..max): returns their count, or a
 * negative status (MDC_EINVAL/MDC_ERANGE with a message: empty range, more poses than
 * frames, too many poses). */
int mdc_svg_skel_frames(const mdc_motion_t *m, const mdc_svg_skel_params_t *p, int *frames, int max,
                        mdc_error_t *err);

/* Checks the parameters against the motion and writes the picture to path. MDC_ESHAPE when
 * the motion is not 17-joint, MDC_EINVAL/MDC_ERANGE for bad parameters (a layout whose sum
 * differs from m->n_frames names both numbers), MDC_ENUMERIC for non-finite positions,
 * MDC_EIO when the file cannot be written. */
int mdc_svg_skel_write(const mdc_motion_t *m, const mdc_svg_skel_params_t *p, const char *path,
                       mdc_error_t *err);

#endif
