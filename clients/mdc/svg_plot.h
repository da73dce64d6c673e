/*
 * svg_plot.h - small self-contained SVG line plots for the CLI (time series in panels).
 *
 * A plot is a stack of panels sharing one time axis; each panel has a title, a y-axis label
 * with units, "nice" ticks on both axes, a grid, a legend, and any number of series drawn as
 * polylines. An optional shaded time range marks, e.g., the generated part of a transition.
 * Long series are decimated to a min/max pair per pixel column, so peaks survive.
 *
 *   mdc_svg_panel_t pan[2] = {0};
 *   snprintf(pan[0].title, ..., "l_wrist accelerometer");
 *   snprintf(pan[0].y_label, ..., "specific force (m/s²)");
 *   pan[0].series[0] = (mdc_svg_series_t){"x", "#d62728", data + 0, 9};
 *   pan[0].n_series = 3; ...
 *   mdc_svg_plot_t p = {.t0 = 0, .dt = 0.01, .n = n, .x_label = "time (s)",
 *                       .n_panels = 2, .panels = pan};
 *   mdc_svg_plot_write(&p, "imu.svg", &err);
 *
 * The file is plain SVG 1.1 (no scripts, no external fonts) and opens in any browser.
 */
#ifndef MDC_CLI_SVG_PLOT_H
#define MDC_CLI_SVG_PLOT_H

#include "status.h"

#define MDC_SVG_MAX_SERIES 12

typedef struct mdc_svg_series {
    const char *label; /* legend text */
    const char *color; /* CSS colour, e.g. "#d62728" */
    const float *y;    /* first sample */
    int stride;        /* floats between consecutive samples */
} mdc_svg_series_t;

typedef struct mdc_svg_panel {
    char title[128];
    char y_label[64]; /* with units */
    int n_series;
    mdc_svg_series_t series[MDC_SVG_MAX_SERIES];
} mdc_svg_panel_t;

typedef struct mdc_svg_plot {
    char title[192];           /* drawn above the first panel; may be empty */
    double t0, dt;             /* time of sample 0 and spacing */
    int n;                     /* samples per series */
    const char *x_label;       /* e.g. "time (s)" */
    double shade_t0, shade_t1; /* shaded time range when shade_t1 > shade_t0 */
    const char *shade_label;
    int n_shades;              /* further shaded ranges (t0, t1 pairs), drawn like the first */
    const double *shades;
    int width;        /* pixels; 0 = 1000 */
    int panel_height; /* pixels; 0 = 280 */
    int n_panels;
    const mdc_svg_panel_t *panels;
} mdc_svg_plot_t;

/* Writes the plot to path. MDC_EINVAL for an empty plot, MDC_EIO when the file cannot be
 * written. */
int mdc_svg_plot_write(const mdc_svg_plot_t *p, const char *path, mdc_error_t *err);

/* A "nice" tick step (1, 2 or 5 times a power of ten) giving about `target` ticks over span. */
double mdc_svg_nice_step(double span, int target);

#endif
