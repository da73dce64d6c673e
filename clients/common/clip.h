/*
 * clients/common/clip.h - reading a motion clip for a request (mdc-load, mdc-stream).
 *
 *   char why[1024];
 *   mdc_motion_t *m = NULL;
 *   if (mdcc_read_clip(path, rate, &m, why, sizeof why) < 0) { print why; exit code 3 }
 *
 * Any format core reads (core/motion.h: .bvh through the skeleton tables, .json, .csv, pose
 * arrays), resampled to `rate` (0: the file's own), and it must be the 17-joint layout the
 * protocol carries.
 */
#ifndef MDC_CLIENTS_COMMON_CLIP_H
#define MDC_CLIENTS_COMMON_CLIP_H

#include <stddef.h>

#include "motion.h"

/* 0 with *out owned by the caller (mdc_motion_free), or -1 with *out NULL and why[] filled:
 * "PATH: core's message" or "PATH: N joints, expected the 17-joint Human3.6M layout". */
int mdcc_read_clip(const char *path, double rate, mdc_motion_t **out, char *why, size_t n);

/* The same, printing "PROG: why" on stderr on failure. */
int mdcc_read_clip_or_say(const char *prog, const char *path, double rate, mdc_motion_t **out);

/* 1 when the path ends in .bvh (any case). */
int mdcc_is_bvh(const char *path);

#endif
