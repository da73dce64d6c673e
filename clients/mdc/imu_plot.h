/*
 * imu_plot.h - the SVG panels of a virtual IMU output, shared by `mdc imu --plot` and
 * `mdc compose --plot`.
 *
 *   mdc_svg_panel_t *pan = NULL; int np = 0;
 *   mdc_cli_imu_panels(&out, &pan, &np, &err);    // per sensor: accel, gyro[, mag]
 *   mdc_svg_plot_t plot = {.dt = 1.0 / out.rate, .n = out.n_samples, .n_panels = np,
 *                          .panels = pan, ...};   // title and shading are the caller's
 *   mdc_svg_plot_write(&plot, path, &err);
 *   free(pan);
 */
#ifndef MDC_CLI_IMU_PLOT_H
#define MDC_CLI_IMU_PLOT_H

#include "imu.h"
#include "svg_plot.h"

/* One panel per sensor and channel group (accelerometer, gyroscope, and the magnetometer when
 * o has it), x/y/z in red/green/blue. *pan is malloc'ed (caller frees); MDC_ENOMEM on
 * failure. The panels point into o, which must outlive the plot's writing. */
int mdc_cli_imu_panels(const mdc_imu_output_t *o, mdc_svg_panel_t **pan, int *n_panels,
                       mdc_error_t *err);

/* The IMU estimator flags shared by `mdc imu` and `mdc compose` (core/imu.h params.raw,
 * params.cutoff_hz): --imu-cutoff HZ parses into *hz, refusing zero, negative and non-numbers
 * with a message on stderr (returns -1; the caller exits 2). */
int mdc_cli_imu_cutoff(const char *cmd, const char *flag, const char *val, double *hz);
/* Once the motion is read: the cut-off against its frame rate and its length against the
 * estimator's support, with a message saying what is allowed. 0 or -1 (exit 2). */
int mdc_cli_imu_check(const char *cmd, const mdc_imu_params_t *p, const mdc_motion_t *m);

#endif
