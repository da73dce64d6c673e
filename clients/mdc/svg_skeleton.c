/*
 * svg_skeleton.c - skeleton pose strips as SVG (the picture of a composed performance).
 *
 * Design. The picture is laid out top to bottom: title, legend (with a metre scale bar),
 * the row of poses, their time labels, a timeline bar, and optionally the pelvis path seen
 * from above. Everything is computed before the first byte is written: the view basis
 * (heading h, left l = up x h, from the hips; see the header), each drawn pose projected to
 * screen metres (u right, v up, plus a depth), the common extents and from them one scale in
 * px/m for all poses, so sizes compare across the strip. Bones are drawn far to near
 * (painter's order on the mean depth of their two joints), which is all the occlusion a
 * stick figure needs. Colours come from two families, blue-grey for clips and orange for
 * generated frames, each with a dark shade for the right side, a light one for the left and
 * a middle one for the trunk and head, so "which leg is forward" and "is this generated"
 * read independently. Coordinates are printed with one decimal: a tenth of a pixel is below
 * what any viewer resolves, and it keeps a pose near 1.5 kB.
 */
#include "svg_skeleton.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "skeleton.h"
#include "svg_plot.h"

/* ---------------------------------------------------------------- parameters, frames */

mdc_svg_skel_params_t mdc_svg_skel_default_params(void) {
    mdc_svg_skel_params_t p;
    memset(&p, 0, sizeof p);
    p.n_poses = 12;
    p.last = -1;
    p.view = MDC_SVG_VIEW_SIDE;
    p.spread = MDC_SVG_SPREAD_STRIP;
    return p;
}

int mdc_svg_skel_view_parse(const char *s) {
    if (!s) return -1;
    if (!strcmp(s, "side")) return MDC_SVG_VIEW_SIDE;
    if (!strcmp(s, "front")) return MDC_SVG_VIEW_FRONT;
    if (!strcmp(s, "top")) return MDC_SVG_VIEW_TOP;
    return -1;
}

int mdc_svg_skel_spread_parse(const char *s) {
    if (!s) return -1;
    if (!strcmp(s, "strip")) return MDC_SVG_SPREAD_STRIP;
    if (!strcmp(s, "world")) return MDC_SVG_SPREAD_WORLD;
    return -1;
}

int mdc_svg_skel_frames(const mdc_motion_t *m, const mdc_svg_skel_params_t *p, int *frames, int max,
                        mdc_error_t *err) {
    if (!m || !p || m->n_frames < 1) return mdc_error_set(err, MDC_EINVAL, "empty motion");
    int n = m->n_frames, first = p->first, last = p->last < 0 ? n - 1 : p->last;
    if (first < 0 || first >= n)
        return mdc_error_set(err, MDC_ERANGE, "first frame %d is outside the motion's frames 0..%d",
                             first, n - 1);
    if (last >= n)
        return mdc_error_set(err, MDC_ERANGE, "last frame %d is outside the motion's frames 0..%d",
                             last, n - 1);
    if (last < first)
        return mdc_error_set(err, MDC_EINVAL, "last frame %d is before the first frame %d", last,
                             first);
    int span = last - first + 1, count;
    if (p->every > 0) {
        count = (last - first) / p->every + 1;
        if (count > MDC_SVG_SKEL_MAX_POSES)
            return mdc_error_set(err, MDC_ERANGE,
                                 "every %d frames over frames %d..%d gives %d poses; at most %d "
                                 "fit in one picture",
                                 p->every, first, last, count, MDC_SVG_SKEL_MAX_POSES);
    } else {
        count = p->n_poses;
        if (count < 1) return mdc_error_set(err, MDC_EINVAL, "need at least 1 pose, got %d", count);
        if (count > MDC_SVG_SKEL_MAX_POSES)
            return mdc_error_set(err, MDC_ERANGE, "%d poses: at most %d fit in one picture", count,
                                 MDC_SVG_SKEL_MAX_POSES);
        if (count > span)
            return mdc_error_set(err, MDC_ERANGE, "%d poses asked, but frames %d..%d hold only %d",
                                 count, first, last, span);
    }
    if (!frames || max < count)
        return mdc_error_set(err, MDC_EINVAL, "frame buffer holds %d, need %d", max, count);
    for (int i = 0; i < count; i++) {
        if (p->every > 0)
            frames[i] = first + i * p->every;
        else
            /* evenly spaced with both ends drawn; distinct because count <= span */
            frames[i] = count == 1
                            ? first
                            : first + (int) floor(i * (double) (last - first) / (count - 1) + 0.5);
    }
    return count;
}

/* ---------------------------------------------------------------- drawing helpers */

enum { SIDE_CENTRE = 0, SIDE_RIGHT, SIDE_LEFT };

/* Which side a joint (and the bone to its parent) belongs to. */
static int joint_side(int j) {
    switch (j) {
    case MDC_J_R_HIP:
    case MDC_J_R_KNEE:
    case MDC_J_R_ANKLE:
    case MDC_J_R_SHOULDER:
    case MDC_J_R_ELBOW:
    case MDC_J_R_WRIST:
        return SIDE_RIGHT;
    case MDC_J_L_HIP:
    case MDC_J_L_KNEE:
    case MDC_J_L_ANKLE:
    case MDC_J_L_SHOULDER:
    case MDC_J_L_ELBOW:
    case MDC_J_L_WRIST:
        return SIDE_LEFT;
    default:
        return SIDE_CENTRE;
    }
}

/* [generated][side]: trunk, right (dark), left (light). */
static const char *const bone_color[2][3] = {{"#4a6785", "#1f3550", "#8fa9c4"},
                                             {"#e07b24", "#a84300", "#f5b474"}};
static const char *const part_bg[2] = {"#eef2f6", "#fdeedd"};
static const char *const part_name[2] = {"clip", "generated"};

static void xml_text(FILE *f, const char *s) {
    for (; s && *s; s++) {
        if (*s == '<')
            fputs("&lt;", f);
        else if (*s == '>')
            fputs("&gt;", f);
        else if (*s == '&')
            fputs("&amp;", f);
        else if (*s == '"')
            fputs("&quot;", f);
        else
            fputc(*s, f);
    }
}

/* A tick value without trailing noise ("0.5", not "0.50000000001"). */
static void tick_label(char *buf, size_t n, double v, double step) {
    int dec = step >= 1 ? 0 : (int) ceil(-log10(step) - 1e-9);
    if (dec > 6) dec = 6;
    if (fabs(v) < step * 1e-6) v = 0.0;
    snprintf(buf, n, "%.*f", dec, v);
}

/* Part index of frame f under the layout's cumulative sums (cum[0] = 0, cum[n] = total). */
static int part_of(const long *cum, int n_parts, int f) {
    int k = 0;
    while (k + 1 < n_parts && f >= cum[k + 1]) k++;
    return k;
}

/* Length of a metre scale bar that stays under max_px: 1, 0.5, 0.2 or 0.1 m. */
static double scale_bar_m(double px_per_m, double max_px) {
    static const double opts[] = {1.0, 0.5, 0.2, 0.1};
    for (size_t i = 0; i < sizeof opts / sizeof opts[0]; i++)
        if (opts[i] * px_per_m <= max_px) return opts[i];
    return 0.1;
}

static void scale_bar(FILE *f, double x, double y, double px_per_m, double max_px) {
    double len = scale_bar_m(px_per_m, max_px), w = len * px_per_m;
    fprintf(f,
            "<path d=\"M%.1f %.1fv4h%.1fv-4\" fill=\"none\" stroke=\"#555\" stroke-width=\"1.2\"/>"
            "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" fill=\"#555\">%g m</text>\n",
            x, y - 4, w, x + w + 5, y + 3, len);
}

/* ---------------------------------------------------------------- view basis */

typedef struct view {
    double h[2], l[2]; /* heading and left, unit horizontal vectors as (x, z) */
    int kind;
} view_t;

/* Heading from the hips over frames [first, last], or the fixed one (header: "Views"). */
static void view_basis(const mdc_motion_t *m, int first, int last, const mdc_svg_skel_params_t *p,
                       view_t *v) {
    v->kind = p->view;
    if (p->fixed_heading) {
        double a = p->heading_deg * (M_PI / 180.0);
        v->h[0] = sin(a), v->h[1] = cos(a);
        v->l[0] = v->h[1], v->l[1] = -v->h[0];
        return;
    }
    double sx = 0, sz = 0;
    for (int f = first; f <= last; f++) {
        const float *r = mdc_motion_at(m, f, MDC_J_R_HIP), *l = mdc_motion_at(m, f, MDC_J_L_HIP);
        double lx = l[0] - r[0], lz = l[2] - r[2], n = hypot(lx, lz);
        /* facing = (l_hip - r_hip) x up = (-lz, 0, lx) */
        if (n > 1e-6) sx += -lz / n, sz += lx / n;
    }
    int cnt = last - first + 1;
    double hx = sx / cnt, hz = sz / cnt;
    if (hypot(hx, hz) < 0.3) { /* turning on the spot: no single heading; try the travel */
        const float *a = mdc_motion_at(m, first, MDC_J_PELVIS), *b = mdc_motion_at(m, last, 0);
        hx = b[0] - a[0], hz = b[2] - a[2];
        if (hypot(hx, hz) < 0.2) hx = 0, hz = 1;
    }
    double n = hypot(hx, hz);
    v->h[0] = hx / n, v->h[1] = hz / n;
    v->l[0] = v->h[1], v->l[1] = -v->h[0]; /* up x h = (hz, 0, -hx) */
}

/* Screen metres (u right, v up) and depth (larger = farther from the viewer) of a point. */
static void project(const view_t *v, const float *p, double *u, double *w, double *depth) {
    double dh = p[0] * v->h[0] + p[2] * v->h[1], dl = p[0] * v->l[0] + p[2] * v->l[1];
    switch (v->kind) {
    case MDC_SVG_VIEW_FRONT: /* viewer in front, at +h */
        *u = dl, *w = p[1], *depth = -dh;
        break;
    case MDC_SVG_VIEW_TOP: /* viewer above */
        *u = dh, *w = dl, *depth = -p[1];
        break;
    default: /* side: viewer on the right, at -l */
        *u = dh, *w = p[1], *depth = dl;
        break;
    }
}

/* ---------------------------------------------------------------- the picture */

typedef struct pose {
    int frame, gen;
    double u[MDC_H36M_JOINTS], v[MDC_H36M_JOINTS], d[MDC_H36M_JOINTS];
    double x, y; /* label anchor in px */
} pose_t;

typedef struct bone_order {
    double depth;
    int j; /* bone j -> parent(j); j == 0 stands for the head circle */
} bone_order_t;

static int cmp_far_first(const void *a, const void *b) {
    double da = ((const bone_order_t *) a)->depth, db = ((const bone_order_t *) b)->depth;
    return da > db ? -1 : da < db ? 1 : 0;
}

int mdc_svg_skel_write(const mdc_motion_t *m, const mdc_svg_skel_params_t *p, const char *path,
                       mdc_error_t *err) {
    if (!m || !p || !path) return mdc_error_set(err, MDC_EINVAL, "render: no motion or path");
    if (m->n_joints != MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_ESHAPE,
                             "the motion has %d joints per frame; the strip draws the %d-joint "
                             "Human3.6M layout",
                             m->n_joints, MDC_H36M_JOINTS);
    if (!(m->rate > 0)) return mdc_error_set(err, MDC_EINVAL, "motion rate %g Hz", m->rate);
    if (p->view < MDC_SVG_VIEW_SIDE || p->view > MDC_SVG_VIEW_TOP)
        return mdc_error_set(err, MDC_EINVAL, "unknown view %d", p->view);
    if (p->spread != MDC_SVG_SPREAD_STRIP && p->spread != MDC_SVG_SPREAD_WORLD)
        return mdc_error_set(err, MDC_EINVAL, "unknown spread %d", p->spread);
    if (p->fixed_heading && !isfinite(p->heading_deg))
        return mdc_error_set(err, MDC_EINVAL, "heading is not a finite angle");
    if (p->width && (p->width < 200 || p->width > 20000))
        return mdc_error_set(err, MDC_ERANGE, "width %d px is outside [200, 20000]", p->width);
    if (p->height && (p->height < 100 || p->height > 20000))
        return mdc_error_set(err, MDC_ERANGE, "height %d px is outside [100, 20000]", p->height);
    int rc = mdc_motion_check_finite(m, err);
    if (rc < 0) return rc;

    /* layout -> cumulative frame counts */
    int n_parts = p->layout && p->n_layout > 0 ? p->n_layout : 1;
    if (n_parts > MDC_SVG_SKEL_MAX_PARTS)
        return mdc_error_set(err, MDC_ERANGE, "layout has %d parts; at most %d", n_parts,
                             MDC_SVG_SKEL_MAX_PARTS);
    long cum[MDC_SVG_SKEL_MAX_PARTS + 1];
    cum[0] = 0;
    if (p->layout && p->n_layout > 0) {
        for (int k = 0; k < n_parts; k++) {
            if (p->layout[k] < 0)
                return mdc_error_set(err, MDC_EINVAL, "layout part %d has %d frames", k + 1,
                                     p->layout[k]);
            cum[k + 1] = cum[k] + p->layout[k];
        }
        if (cum[n_parts] != m->n_frames)
            return mdc_error_set(err, MDC_EINVAL,
                                 "layout sums to %ld frames, but the motion has %d frames at "
                                 "%g Hz (compose's layout counts frames at the output rate)",
                                 cum[n_parts], m->n_frames, m->rate);
    } else {
        cum[1] = m->n_frames;
    }
    int has_layout = p->layout && p->n_layout > 1;

    int frames[MDC_SVG_SKEL_MAX_POSES];
    int np = mdc_svg_skel_frames(m, p, frames, MDC_SVG_SKEL_MAX_POSES, err);
    if (np < 0) return np;
    int first = p->first, last = p->last < 0 ? m->n_frames - 1 : p->last;

    pose_t *ps = calloc((size_t) np, sizeof *ps);
    if (!ps) return mdc_error_set(err, MDC_ENOMEM, "render: out of memory");
    view_t vw;
    view_basis(m, first, last, p, &vw);
    int strip = p->spread == MDC_SVG_SPREAD_STRIP, top_view = p->view == MDC_SVG_VIEW_TOP;

    /* project; in the strip each pose is centred on its pelvis (both axes from above) */
    double umin = DBL_MAX, umax = -DBL_MAX, vmin = DBL_MAX, vmax = -DBL_MAX;
    for (int i = 0; i < np; i++) {
        pose_t *q = &ps[i];
        q->frame = frames[i];
        q->gen = has_layout && (part_of(cum, n_parts, frames[i]) & 1);
        for (int j = 0; j < MDC_H36M_JOINTS; j++)
            project(&vw, mdc_motion_at(m, frames[i], j), &q->u[j], &q->v[j], &q->d[j]);
        double u0 = strip ? q->u[0] : 0, v0 = strip && top_view ? q->v[0] : 0;
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            q->u[j] -= u0, q->v[j] -= v0;
            umin = fmin(umin, q->u[j]), umax = fmax(umax, q->u[j]);
            vmin = fmin(vmin, q->v[j]), vmax = fmax(vmax, q->v[j]);
        }
    }
    if (vmax - vmin < 0.3) { /* a flat pose (lying, or top view): keep a sensible zoom */
        double c = 0.5 * (vmax + vmin);
        vmin = c - 0.15, vmax = c + 0.15;
    }

    /* vertical layout (px) */
    const int ml = 24, mr = 24;
    int W = p->width;
    if (!W) {
        W = strip ? ml + mr + 100 * np : 1200;
        if (W < 640) W = 640;
        if (W > 2400) W = 2400;
    }
    /* the legend's second half (view name, scale bar) wraps to a line of its own when the
     * first half leaves it no room; widths are estimates at about 7 px per character */
    double leg1 = (has_layout ? 2 * 33 + 7.0 * (strlen("clip") + strlen("generated"))
                              : 33 + 7.0 * strlen("motion")) +
                  2 * 35 + 7.0 * (strlen("right limbs") + strlen("left limbs"));
    int leg_wrap = ml + leg1 + 7.0 * 50 + 200 > W - mr;
    int title_h = p->title && p->title[0] ? 30 : 0, legend_h = leg_wrap ? 48 : 28;
    int label_h = 30, tl_h = 52, trail_h = p->trail ? 170 : 0, bottom = 8;
    int fixed = title_h + legend_h + label_h + tl_h + trail_h + bottom;
    double row_h = p->height ? p->height - fixed : 240;
    if (row_h < 40) {
        free(ps);
        return mdc_error_set(err, MDC_ERANGE,
                             "height %d px leaves %.0f px for the poses; at least %d px needed",
                             p->height, row_h, fixed + 40);
    }
    double avail_w = W - ml - mr, s, cell = avail_w / np;
    if (strip) {
        double half = fmax(fmax(-umin, umax), 0.25);
        s = fmin(0.94 * row_h / (vmax - vmin), 0.92 * cell / (2 * half));
    } else {
        s = fmin(0.94 * row_h / (vmax - vmin), 0.96 * avail_w / fmax(umax - umin, 0.5));
    }
    if (!p->height) row_h = fmin(row_h, s * (vmax - vmin) / 0.94 + 6); /* no empty band */
    int H = p->height ? p->height : (int) ceil(fixed + row_h);
    double row_top = title_h + legend_h, row_bot = row_top + row_h;
    /* side/front: ground (lowest joint) on the row's bottom; top view: centred */
    double y_of_vmin = top_view ? row_top + 0.5 * (row_h + s * (vmax - vmin)) : row_bot - 3;
    double x_world0 = ml + 0.5 * (avail_w - s * (umax - umin)); /* world spread, centred */
    double stroke = fmin(fmax(s * 0.032, 1.2), 5.0);

    /* A regular file is written beside itself and renamed over, so a failure leaves the old
     * one; "-" is stdout; anything else that exists (a pipe, /dev/null, a terminal) is
     * written in place, because renaming over a device node would replace the device. */
    char tmp[4200];
    struct stat st;
    int to_stdout = !strcmp(path, "-");
    int in_place = to_stdout || (stat(path, &st) == 0 && !S_ISREG(st.st_mode));
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int) sizeof tmp) {
        free(ps);
        return mdc_error_set(err, MDC_EINVAL, "render: output path too long");
    }
    const char *target = in_place ? path : tmp;
    FILE *f = to_stdout ? stdout : fopen(target, "w");
    if (!f) {
        free(ps);
        return mdc_error_set(err, MDC_EIO, "cannot write %s: %s", target, strerror(errno));
    }
    fprintf(f,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
            "viewBox=\"0 0 %d %d\" font-family=\"Helvetica, Arial, sans-serif\">\n"
            "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
            W, H, W, H);
    if (title_h) {
        fprintf(f, "<text x=\"%d\" y=\"21\" font-size=\"15\" font-weight=\"bold\">", ml);
        xml_text(f, p->title);
        fputs("</text>\n", f);
    }

    /* legend: part colours (with a layout), then the side shades, then the scale bar */
    {
        double x = ml, y = title_h + 16;
        fputs("<g class=\"legend\" font-size=\"12\">\n", f);
        for (int g = 0; g < (has_layout ? 2 : 1); g++) {
            fprintf(f,
                    "<rect x=\"%.1f\" y=\"%.1f\" width=\"14\" height=\"10\" fill=\"%s\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\">%s</text>\n",
                    x, y - 9, bone_color[g][SIDE_CENTRE], x + 19, y,
                    has_layout ? part_name[g] : "motion");
            x += 19 + 7.0 * strlen(has_layout ? part_name[g] : "motion") + 14;
        }
        static const char *const side_txt[3] = {"", "right limbs", "left limbs"};
        for (int sd = SIDE_RIGHT; sd <= SIDE_LEFT; sd++) {
            fprintf(f,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" "
                    "stroke-width=\"3\"/><text x=\"%.1f\" y=\"%.1f\">%s</text>\n",
                    x, y - 4, x + 16, y - 4, bone_color[0][sd], x + 21, y, side_txt[sd]);
            x += 21 + 7.0 * strlen(side_txt[sd]) + 14;
        }
        static const char *const view_txt[3] = {"side view (heading to the right)",
                                                "front view (facing the viewer)",
                                                "top view (heading right, left up)"};
        if (leg_wrap) x = ml, y += 20;
        fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" fill=\"#555\">%s%s</text>\n", x, y,
                view_txt[p->view], strip ? "" : ", world positions");
        x += 7.0 * strlen(view_txt[p->view]) + (strip ? 0 : 110) + 18;
        if (x + 60 < W - mr) scale_bar(f, x, y - 4, s, fmin(160, W - mr - x - 40));
        fputs("</g>\n", f);
    }

    /* the pose row: cell backgrounds for generated poses, ground, the poses, their labels */
    if (strip && has_layout)
        for (int i = 0; i < np; i++)
            if (ps[i].gen)
                fprintf(f,
                        "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" "
                        "fill=\"%s\"/>\n",
                        ml + i * cell, row_top, cell, row_h + 16, part_bg[1]);
    if (!top_view)
        fprintf(f,
                "<line x1=\"%d\" y1=\"%.1f\" x2=\"%d\" y2=\"%.1f\" stroke=\"#9a9a9a\" "
                "stroke-width=\"1\"/>\n",
                ml, y_of_vmin, W - mr, y_of_vmin);
    for (int i = 0; i < np; i++) {
        pose_t *q = &ps[i];
        double x0 = strip ? ml + (i + 0.5) * cell : x_world0 - s * umin;
        double px[MDC_H36M_JOINTS], py[MDC_H36M_JOINTS];
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            px[j] = x0 + s * q->u[j];
            py[j] = y_of_vmin - s * (q->v[j] - vmin);
        }
        q->x = strip ? x0 : px[0];
        q->y = row_bot + 14 + (!strip && (i & 1) ? 12 : 0);
        /* head: a circle through the head top, centred between it and the nose joint */
        const float *hn = mdc_motion_at(m, q->frame, MDC_J_NECK);
        const float *ht = mdc_motion_at(m, q->frame, MDC_J_HEAD);
        double hd = sqrt((hn[0] - ht[0]) * (hn[0] - ht[0]) + (hn[1] - ht[1]) * (hn[1] - ht[1]) +
                         (hn[2] - ht[2]) * (hn[2] - ht[2]));
        double head_r = fmax(0.5 * hd * s, 1.5 * stroke);
        bone_order_t ord[MDC_H36M_JOINTS];
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            ord[j - 1] = (bone_order_t){0.5 * (q->d[j] + q->d[mdc_h36m_parents[j]]), j};
        ord[MDC_H36M_JOINTS - 1] = (bone_order_t){0.5 * (q->d[MDC_J_NECK] + q->d[MDC_J_HEAD]), 0};
        qsort(ord, MDC_H36M_JOINTS, sizeof ord[0], cmp_far_first);
        fprintf(f,
                "<g class=\"pose\" data-frame=\"%d\" data-time=\"%.3f\" data-part=\"%s\" "
                "fill=\"none\" stroke-width=\"%.2f\" stroke-linecap=\"round\">\n",
                q->frame, q->frame / m->rate, part_name[q->gen], stroke);
        for (int k = 0; k < MDC_H36M_JOINTS; k++) {
            int j = ord[k].j;
            if (j == 0) {
                fprintf(f,
                        "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"white\" "
                        "stroke=\"%s\"/>\n",
                        0.5 * (px[MDC_J_NECK] + px[MDC_J_HEAD]),
                        0.5 * (py[MDC_J_NECK] + py[MDC_J_HEAD]), head_r,
                        bone_color[q->gen][SIDE_CENTRE]);
            } else if (j != MDC_J_HEAD) { /* the head bone is inside the circle */
                int pj = mdc_h36m_parents[j];
                fprintf(f,
                        "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\"/>\n",
                        px[pj], py[pj], px[j], py[j], bone_color[q->gen][joint_side(j)]);
            }
        }
        fputs("</g>\n", f);
    }
    double label_fs = strip && cell < 44 ? 9 : 11;
    fprintf(f, "<g font-size=\"%.0f\" text-anchor=\"middle\">\n", label_fs);
    /* every pose gets a label while labels fit (about 34 px each); past that every k-th */
    double spacing = strip ? cell : np > 1 ? 2 * fabs(ps[np - 1].x - ps[0].x) / (np - 1) : 1e9;
    int lstride = spacing >= 34 ? 1 : spacing > 0 ? (int) ceil(34 / spacing) : np;
    if (lstride > np) lstride = np;
    for (int i = 0; i < np; i += lstride)
        fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" fill=\"%s\">%.2f s</text>\n", ps[i].x, ps[i].y,
                bone_color[ps[i].gen][SIDE_RIGHT], ps[i].frame / m->rate);
    fputs("</g>\n", f);

    /* timeline: parts over the drawn range, time ticks, a leader from each label to its time */
    {
        double tl_y = row_bot + label_h + 10, bar_h = 10;
        double tx0 = ml + 62, tx1 = W - mr;
        /* frame f owns [f - 0.5, f + 0.5): parts tile the axis without gaps */
        double ta = (first - 0.5) / m->rate, tb = (last + 0.5) / m->rate;
        char lab[32];
#define TX(t) (tx0 + ((t) -ta) / (tb - ta) * (tx1 - tx0))
        fputs("<g class=\"timeline\">\n", f);
        fprintf(f, "<text x=\"%d\" y=\"%.1f\" font-size=\"12\">time (s)</text>\n", ml,
                tl_y + bar_h - 1);
        for (int k = 0; k < n_parts; k++) {
            double a = fmax(cum[k], first) - 0.5, b = fmin(cum[k + 1], last + 1) - 0.5;
            if (b <= a) continue;
            int g = has_layout && (k & 1);
            fprintf(f,
                    "<rect class=\"part\" data-part=\"%s\" data-frames=\"%ld\" x=\"%.1f\" "
                    "y=\"%.1f\" width=\"%.1f\" height=\"%.0f\" fill=\"%s\"/>\n",
                    part_name[g], cum[k + 1] - cum[k], TX(a / m->rate), tl_y,
                    TX(b / m->rate) - TX(a / m->rate), bar_h, bone_color[g][SIDE_CENTRE]);
        }
        double step = mdc_svg_nice_step(tb - ta, (int) fmax(2, (tx1 - tx0) / 90));
        for (long kt = (long) ceil(ta / step - 1e-9); kt * step <= tb + step * 1e-6; kt++) {
            double t = kt * step;
            tick_label(lab, sizeof lab, t, step);
            fprintf(f,
                    "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#333\"/>"
                    "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" text-anchor=\"middle\">%s"
                    "</text>\n",
                    TX(t), tl_y + bar_h, TX(t), tl_y + bar_h + 5, TX(t), tl_y + bar_h + 17, lab);
        }
        /* a leader from each label to its time; a tick for every drawn pose */
        for (int i = 0; i < np; i++) {
            double x = TX(ps[i].frame / m->rate);
            if (i % lstride == 0)
                fprintf(f,
                        "<path d=\"M%.1f %.1fL%.1f %.1fv4\" fill=\"none\" stroke=\"#b8b8b8\" "
                        "stroke-width=\"0.8\"/>\n",
                        ps[i].x, ps[i].y + 4, x, tl_y - 6);
            else
                fprintf(f,
                        "<path d=\"M%.1f %.1fv4\" fill=\"none\" stroke=\"#b8b8b8\" "
                        "stroke-width=\"0.8\"/>\n",
                        x, tl_y - 4);
        }
#undef TX
        fputs("</g>\n", f);
    }

    /* the pelvis path from above, equal scale on both axes, coloured by part */
    if (p->trail) {
        double py0 = row_bot + label_h + tl_h + 20, ph = trail_h - 34, pw = avail_w;
        double a0 = DBL_MAX, a1 = -DBL_MAX, b0 = DBL_MAX, b1 = -DBL_MAX;
        view_t tv = vw;
        tv.kind = MDC_SVG_VIEW_TOP;
        for (int fr = first; fr <= last; fr++) {
            double u, w, d;
            project(&tv, mdc_motion_at(m, fr, MDC_J_PELVIS), &u, &w, &d);
            a0 = fmin(a0, u), a1 = fmax(a1, u), b0 = fmin(b0, w), b1 = fmax(b1, w);
        }
        double ts = fmin((pw - 20) / fmax(a1 - a0, 1.0), (ph - 16) / fmax(b1 - b0, 1.0));
        double cx = ml + pw / 2 - ts * 0.5 * (a0 + a1), cy = py0 + ph / 2 + ts * 0.5 * (b0 + b1);
        fprintf(f,
                "<g class=\"trail\">\n<text x=\"%d\" y=\"%.1f\" font-size=\"12\">pelvis path seen "
                "from above (heading to the right, the character's left up)</text>\n"
                "<rect x=\"%d\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" "
                "stroke=\"#d0d0d0\"/>\n",
                ml, py0 - 6, ml, py0, pw, ph);
        /* one polyline per part, decimated to about one point per pixel of path length */
        int stride = (int) fmax(1, (last - first) / fmax(pw, 1));
        for (int k = 0; k < n_parts; k++) {
            long a = cum[k] > first ? cum[k] : first, b = cum[k + 1] < last ? cum[k + 1] : last;
            if (b <= a) continue;
            int g = has_layout && (k & 1);
            fprintf(f,
                    "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"2\" "
                    "stroke-linejoin=\"round\" points=\"",
                    bone_color[g][SIDE_CENTRE]);
            for (long fr = a;; fr += stride) {
                if (fr > b) fr = b;
                double u, w, d;
                project(&tv, mdc_motion_at(m, (int) fr, MDC_J_PELVIS), &u, &w, &d);
                fprintf(f, "%.1f,%.1f ", cx + ts * u, cy - ts * w);
                if (fr == b) break;
            }
            fputs("\"/>\n", f);
        }
        for (int i = 0; i < np; i++) {
            double u, w, d;
            project(&tv, mdc_motion_at(m, ps[i].frame, MDC_J_PELVIS), &u, &w, &d);
            fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"2.5\" fill=\"%s\"/>\n", cx + ts * u,
                    cy - ts * w, bone_color[ps[i].gen][SIDE_RIGHT]);
            /* the first and last drawn poses are named, so the direction of travel reads */
            if (i == 0 || i == np - 1)
                fprintf(f,
                        "<text x=\"%.1f\" y=\"%.1f\" font-size=\"10\" fill=\"#555\" "
                        "text-anchor=\"middle\">%s %.2f s</text>\n",
                        cx + ts * u, cy - ts * w - 6, i == 0 ? "start" : "end",
                        ps[i].frame / m->rate);
        }
        scale_bar(f, ml + 8, py0 + ph - 8, ts, 160);
        fputs("</g>\n", f);
    }
    fputs("</svg>\n", f);
    free(ps);
    int bad = ferror(f);
    if (to_stdout) {
        if (fflush(f) != 0 || bad)
            return mdc_error_set(err, MDC_EIO, "write to stdout failed: %s", strerror(errno));
        return MDC_OK;
    }
    if (fclose(f) != 0 || bad || (!in_place && rename(tmp, path) != 0)) {
        int e = errno;
        if (!in_place) remove(tmp);
        return mdc_error_set(err, MDC_EIO, "write to %s failed: %s", path, strerror(e));
    }
    return MDC_OK;
}
