/*
 * svg_plot.c - stacked time-series panels as SVG.
 *
 * Design. Everything is computed in one pass per panel: the y range over all its series
 * (padded by 5 % and widened when flat, so a constant signal still gets a readable axis),
 * nice ticks, then one <polyline> per series in plot coordinates. Series longer than about
 * two points per pixel are reduced to the min and max of each pixel column, in time order,
 * which keeps spikes (seam artefacts are exactly what users look for) while bounding the
 * file size. Text uses the generic sans-serif family so the file needs nothing external.
 */
#include "svg_plot.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

double mdc_svg_nice_step(double span, int target) {
    if (!(span > 0) || target < 1) return 1.0;
    double raw = span / target, mag = pow(10.0, floor(log10(raw))), f = raw / mag;
    double nice = f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10;
    return nice * mag;
}

/* Prints a tick value without trailing noise ("0.2", not "0.20000000000000001"). */
static void tick_label(char *buf, size_t n, double v, double step) {
    int dec = step >= 1 ? 0 : (int) ceil(-log10(step) - 1e-9);
    if (dec > 6) dec = 6;
    if (fabs(v) < step * 1e-6) v = 0.0;
    snprintf(buf, n, "%.*f", dec, v);
}

static void xml_text(FILE *f, const char *s) {
    for (; s && *s; s++) {
        if (*s == '<')
            fputs("&lt;", f);
        else if (*s == '>')
            fputs("&gt;", f);
        else if (*s == '&')
            fputs("&amp;", f);
        else
            fputc(*s, f);
    }
}

int mdc_svg_plot_write(const mdc_svg_plot_t *p, const char *path, mdc_error_t *err) {
    if (!p || p->n < 2 || p->n_panels < 1 || !p->panels || !(p->dt > 0))
        return mdc_error_set(err, MDC_EINVAL, "plot: need at least 2 samples and 1 panel");
    int W = p->width > 0 ? p->width : 1000, PH = p->panel_height > 0 ? p->panel_height : 280;
    int ml = 84, mr = 28, top0 = p->title[0] ? 44 : 14, ptop = 30, pbot = 44;
    int H = top0 + p->n_panels * PH + 10;
    FILE *f = fopen(path, "w");
    if (!f) return mdc_error_set(err, MDC_EIO, "plot: cannot write %s: %s", path, strerror(errno));
    fprintf(f,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
            "viewBox=\"0 0 %d %d\" font-family=\"Helvetica, Arial, sans-serif\">\n"
            "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
            W, H, W, H);
    if (p->title[0]) {
        fprintf(f,
                "<text x=\"%d\" y=\"26\" font-size=\"17\" font-weight=\"bold\" "
                "text-anchor=\"middle\">",
                W / 2);
        xml_text(f, p->title);
        fputs("</text>\n", f);
    }
    double t0 = p->t0, t1 = p->t0 + (p->n - 1) * p->dt;
    double xstep = mdc_svg_nice_step(t1 - t0, 10);
    int pw = W - ml - mr;
    for (int pi = 0; pi < p->n_panels; pi++) {
        const mdc_svg_panel_t *pan = &p->panels[pi];
        int y0 = top0 + pi * PH + ptop, ph = PH - ptop - pbot; /* plot area */
        double lo = DBL_MAX, hi = -DBL_MAX;
        for (int s = 0; s < pan->n_series; s++)
            for (int k = 0; k < p->n; k++) {
                double v = pan->series[s].y[(size_t) k * pan->series[s].stride];
                if (isfinite(v)) lo = fmin(lo, v), hi = fmax(hi, v);
            }
        if (lo > hi) lo = -1, hi = 1;
        if (hi - lo < 1e-9 * fmax(1.0, fabs(hi))) lo -= 0.5, hi += 0.5;
        double pad = 0.05 * (hi - lo);
        lo -= pad, hi += pad;
        double ystep = mdc_svg_nice_step(hi - lo, 6);
        lo = floor(lo / ystep) * ystep, hi = ceil(hi / ystep) * ystep;
#define XPIX(t) (ml + ((t) -t0) / (t1 - t0) * pw)
#define YPIX(v) (y0 + ph - ((v) -lo) / (hi - lo) * ph)
        /* title */
        fprintf(f, "<text x=\"%d\" y=\"%d\" font-size=\"14\" font-weight=\"bold\">", ml, y0 - 10);
        xml_text(f, pan->title);
        fputs("</text>\n", f);
        /* shaded ranges: the first one, then the list */
        for (int sh = -1; sh < p->n_shades; sh++) {
            double s0 = sh < 0 ? p->shade_t0 : p->shades[2 * sh];
            double s1 = sh < 0 ? p->shade_t1 : p->shades[2 * sh + 1];
            if (!(s1 > s0)) continue;
            double a = fmax(s0, t0), b = fmin(s1, t1);
            if (b > a) {
                fprintf(f,
                        "<rect x=\"%.1f\" y=\"%d\" width=\"%.1f\" height=\"%d\" "
                        "fill=\"#f2e6c9\"/>\n",
                        XPIX(a), y0, XPIX(b) - XPIX(a), ph);
                if (p->shade_label) {
                    fprintf(f,
                            "<text x=\"%.1f\" y=\"%d\" font-size=\"11\" fill=\"#8a6d2b\" "
                            "text-anchor=\"middle\">",
                            0.5 * (XPIX(a) + XPIX(b)), y0 + 13);
                    xml_text(f, p->shade_label);
                    fputs("</text>\n", f);
                }
            }
        }
        /* grid and ticks */
        char lab[32];
        for (double v = lo; v <= hi + ystep * 1e-6; v += ystep) {
            double y = YPIX(v);
            fprintf(f,
                    "<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"%s\" "
                    "stroke-width=\"1\"/>\n",
                    ml, y, ml + pw, y, fabs(v) < ystep * 1e-6 ? "#999" : "#e4e4e4");
            tick_label(lab, sizeof lab, v, ystep);
            fprintf(f, "<text x=\"%d\" y=\"%.1f\" font-size=\"12\" text-anchor=\"end\">%s</text>\n",
                    ml - 6, y + 4, lab);
        }
        for (double t = ceil(t0 / xstep) * xstep; t <= t1 + xstep * 1e-6; t += xstep) {
            double x = XPIX(t);
            fprintf(f, "<line x1=\"%.1f\" y1=\"%d\" x2=\"%.1f\" y2=\"%d\" stroke=\"#e4e4e4\"/>\n",
                    x, y0, x, y0 + ph);
            fprintf(f, "<line x1=\"%.1f\" y1=\"%d\" x2=\"%.1f\" y2=\"%d\" stroke=\"#333\"/>\n", x,
                    y0 + ph, x, y0 + ph + 5);
            tick_label(lab, sizeof lab, t, xstep);
            fprintf(f,
                    "<text x=\"%.1f\" y=\"%d\" font-size=\"12\" text-anchor=\"middle\">%s</text>\n",
                    x, y0 + ph + 18, lab);
        }
        fprintf(f,
                "<rect x=\"%d\" y=\"%d\" width=\"%d\" height=\"%d\" fill=\"none\" "
                "stroke=\"#333\"/>\n",
                ml, y0, pw, ph);
        /* axis labels */
        fprintf(f, "<text x=\"%d\" y=\"%d\" font-size=\"13\" text-anchor=\"middle\">", ml + pw / 2,
                y0 + ph + 36);
        xml_text(f, p->x_label ? p->x_label : "time (s)");
        fputs("</text>\n", f);
        fprintf(f,
                "<text x=\"%d\" y=\"%d\" font-size=\"13\" text-anchor=\"middle\" "
                "transform=\"rotate(-90 %d %d)\">",
                18, y0 + ph / 2, 18, y0 + ph / 2);
        xml_text(f, pan->y_label);
        fputs("</text>\n", f);
        /* series */
        int buckets = 2 * pw;
        for (int s = 0; s < pan->n_series; s++) {
            const mdc_svg_series_t *se = &pan->series[s];
            fprintf(f,
                    "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1.4\" "
                    "stroke-linejoin=\"round\" points=\"",
                    se->color);
            if (p->n <= buckets) {
                for (int k = 0; k < p->n; k++)
                    fprintf(f, "%.1f,%.1f ", XPIX(t0 + k * p->dt),
                            YPIX(se->y[(size_t) k * se->stride]));
            } else {
                for (int b = 0; b < pw; b++) {
                    int k0 = (int) ((long long) b * p->n / pw),
                        k1 = (int) ((long long) (b + 1) * p->n / pw);
                    int kmin = k0, kmax = k0;
                    for (int k = k0; k < k1; k++) {
                        float v = se->y[(size_t) k * se->stride];
                        if (v < se->y[(size_t) kmin * se->stride]) kmin = k;
                        if (v > se->y[(size_t) kmax * se->stride]) kmax = k;
                    }
                    int a = kmin < kmax ? kmin : kmax, c = kmin < kmax ? kmax : kmin;
                    fprintf(f, "%.1f,%.1f %.1f,%.1f ", XPIX(t0 + a * p->dt),
                            YPIX(se->y[(size_t) a * se->stride]), XPIX(t0 + c * p->dt),
                            YPIX(se->y[(size_t) c * se->stride]));
                }
            }
            fputs("\"/>\n", f);
        }
        /* legend, right-aligned on the title line, so it never hides data */
        int lx = ml + pw - 58 * pan->n_series, ly = y0 - 26;
        for (int s = 0; s < pan->n_series; s++) {
            int x = lx + 58 * s;
            fprintf(f,
                    "<line x1=\"%d\" y1=\"%d\" x2=\"%d\" y2=\"%d\" stroke=\"%s\" "
                    "stroke-width=\"2.5\"/>\n",
                    x, ly + 11, x + 20, ly + 11, pan->series[s].color);
            fprintf(f, "<text x=\"%d\" y=\"%d\" font-size=\"12\">", x + 25, ly + 15);
            xml_text(f, pan->series[s].label);
            fputs("</text>\n", f);
        }
#undef XPIX
#undef YPIX
    }
    fputs("</svg>\n", f);
    int bad = ferror(f);
    if (fclose(f) != 0 || bad) return mdc_error_set(err, MDC_EIO, "plot: write to %s failed", path);
    return MDC_OK;
}
