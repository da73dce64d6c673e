/*
 * layout.h - the frame layout of a written sequence, kept beside it.
 *
 * `mdc complete` and `mdc compose` write a sequence of parts, clip, gap, clip, ..., and the
 * frame count of each part at the written file's own rate is what `mdc render` needs to draw
 * the generated parts apart. BVH has no place for it, so it goes into a small JSON file beside
 * the output, NAME_layout.json for NAME.EXT (as the IMU goes into NAME_imu.csv):
 *
 *   {"format": "mdc-layout", "rate": 30, "frames": 58, "counts": [13, 36, 9],
 *    "parts": ["clip", "gap", "clip"], "clips": ["walk.bvh", "bow.bvh"]}
 *
 *   mdc_cli_layout_write("t.bvh", 30.0, counts, 3, names, &err);   // writes t_layout.json
 *   int n = mdc_cli_layout_read("t.bvh", counts, 64, &rate, &err); // 0: none beside it
 *
 * Nothing here prints; errors come back in err.
 */
#ifndef MDC_CLI_LAYOUT_H
#define MDC_CLI_LAYOUT_H

#include <stddef.h>

#include "status.h"

/* NAME_layout.json for NAME.EXT (the extension, if any, replaced). */
void mdc_cli_layout_path(const char *out, char *buf, size_t n);
/* Writes the layout of out: n counts (odd, clip first), rate in Hz, clip names (n + 1) / 2
 * (may be NULL). */
int mdc_cli_layout_write(const char *out, double rate, const int *counts, int n,
                         const char *const *clips, mdc_error_t *err);
/* Reads the layout beside motion_path: returns the number of counts (<= max), 0 when there
 * is no layout file, < 0 (with err) when it exists but is malformed. rate may be NULL. */
int mdc_cli_layout_read(const char *motion_path, int *counts, int max, double *rate,
                        mdc_error_t *err);

#endif
