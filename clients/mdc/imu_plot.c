/*
 * imu_plot.c - SVG panels of a virtual IMU output (see imu_plot.h).
 */
#include "imu_plot.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int mdc_cli_imu_panels(const mdc_imu_output_t *o, mdc_svg_panel_t **pan_out, int *n_panels,
                       mdc_error_t *err) {
    static const char *colors[3] = {"#d62728", "#2ca02c", "#1f77b4"};
    static const char *axes[3] = {"x", "y", "z"};
    int per = o->magnetometer ? 3 : 2, np = o->n_sensors * per;
    mdc_svg_panel_t *pan = calloc((size_t) np, sizeof *pan);
    *pan_out = pan;
    *n_panels = pan ? np : 0;
    if (!pan) return mdc_error_set(err, MDC_ENOMEM, "plot: out of memory");
    for (int s = 0; s < o->n_sensors; s++)
        for (int g = 0; g < per; g++) {
            mdc_svg_panel_t *p = &pan[s * per + g];
            const char *what = g == 0   ? (o->free_accel ? "free acceleration (world frame)"
                                                         : "accelerometer (sensor frame)")
                               : g == 1 ? "gyroscope (body frame)"
                                        : "magnetometer (sensor frame)";
            snprintf(p->title, sizeof p->title, "%s [%s]: %s", o->names[s], o->presets[s], what);
            snprintf(p->y_label, sizeof p->y_label, "%s",
                     g == 0   ? "acceleration (m/s²)"
                     : g == 1 ? "angular velocity (rad/s)"
                              : "magnetic field (µT)");
            p->n_series = 3;
            for (int a = 0; a < 3; a++)
                p->series[a] = (mdc_svg_series_t){
                    axes[a], colors[a], mdc_imu_at(o, s, 0) + 3 * g + a, MDC_IMU_CHANNELS};
        }
    return MDC_OK;
}

int mdc_cli_imu_cutoff(const char *cmd, const char *flag, const char *val, double *hz) {
    char *end;
    double v = strtod(val, &end);
    if (end == val || *end || !isfinite(v) || !(v > 0)) {
        fprintf(stderr,
                "mdc %s: %s: the derivative estimator cut-off must be a number of Hz above 0 and "
                "below half the motion's frame rate (e.g. 8), got '%s'; --imu-raw turns the "
                "estimator off\n",
                cmd, flag, val);
        return -1;
    }
    *hz = v;
    return 0;
}

int mdc_cli_imu_check(const char *cmd, const mdc_imu_params_t *p, const mdc_motion_t *m) {
    if (p->raw) return 0;
    double fc = p->cutoff_hz > 0 ? p->cutoff_hz : mdc_imu_auto_cutoff(m->rate);
    if (!(fc < 0.5 * m->rate)) {
        fprintf(stderr,
                "mdc %s: --imu-cutoff %g Hz is not below half the motion's frame rate: allowed "
                "is above 0 and below %g Hz for %g Hz motion\n",
                cmd, fc, 0.5 * m->rate, m->rate);
        return -1;
    }
    int need = mdc_imu_min_frames(p, m->rate);
    if (m->n_frames < need) {
        fprintf(stderr,
                "mdc %s: the motion has %d frames (%.3g s), too short for the derivative "
                "estimator at %g Hz: it needs at least %d frames (%.3g s) at %g Hz; raise "
                "--imu-cutoff or use --imu-raw\n",
                cmd, m->n_frames, m->n_frames / m->rate, fc, need, need / m->rate, m->rate);
        return -1;
    }
    return 0;
}
