/*
 * poselimits.c - knees and elbows of generated frames inside what people do (poselimits.h).
 */
#include "poselimits.h"

#include <math.h>
#include <stddef.h>

#include "skeleton.h"

#define DEG (180.0 / 3.14159265358979323846)

mdc_limits_params_t mdc_limits_default_params(void) {
    mdc_limits_params_t p = {0};
    p.knees = 1;
    p.elbow_min_deg = 36.0;
    return p;
}

static double dot3(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void cross3(double *o, const double *a, const double *b) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static double norm3(const double *a) {
    return sqrt(dot3(a, a));
}

/* Reflects a backward knee (poselimits.h); returns the backward bend in degrees (0 when none). */
static double fix_knee(float *pose, int hip, int knee, int ankle, const double *L) {
    float *h = pose + 3 * hip, *k = pose + 3 * knee, *an = pose + 3 * ankle;
    double u[3], v[3], x[3];
    for (int c = 0; c < 3; c++) u[c] = (double) h[c] - k[c], v[c] = (double) an[c] - k[c];
    cross3(x, u, v);
    if (dot3(x, L) <= 0) return 0; /* a normal bend (or straight) */
    double nu = norm3(u), nv = norm3(v);
    if (nu < 1e-9 || nv < 1e-9) return 0;
    double interior = atan2(norm3(x), dot3(u, v)) * DEG, back = 180.0 - interior;
    /* The mirror plane holds the hip-ankle line a and the left axis; its normal n = a x L. */
    double a[3], n[3];
    for (int c = 0; c < 3; c++) a[c] = (double) an[c] - h[c];
    cross3(n, a, L);
    double nn = norm3(n);
    if (nn < 1e-9) return back;
    for (int c = 0; c < 3; c++) n[c] /= nn;
    double w[3];
    for (int c = 0; c < 3; c++) w[c] = (double) k[c] - h[c];
    double d = dot3(w, n);
    for (int c = 0; c < 3; c++) k[c] = (float) (h[c] + w[c] - 2 * d * n[c]);
    return back;
}

/* Opens an elbow below min_deg; returns its interior angle before (degrees). */
static double fix_elbow(float *pose, int shoulder, int elbow, int wrist, double min_deg,
                        int *opened) {
    float *s = pose + 3 * shoulder, *e = pose + 3 * elbow, *w = pose + 3 * wrist;
    double u[3], v[3], x[3];
    for (int c = 0; c < 3; c++) u[c] = (double) s[c] - e[c], v[c] = (double) w[c] - e[c];
    double nu = norm3(u), nv = norm3(v);
    if (nu < 1e-9 || nv < 1e-9) return 180.0;
    cross3(x, u, v);
    double ang = atan2(norm3(x), dot3(u, v)) * DEG;
    if (min_deg <= 0 || ang >= min_deg) return ang;
    /* Rotate v about the arm plane's normal, away from u, by (min - ang). A folded arm with no
     * plane (u and v parallel) takes any normal to u. */
    double nx = norm3(x);
    if (nx < 1e-9 * nu * nv) {
        double t[3] = {1, 0, 0};
        if (fabs(u[0]) > 0.9 * nu) t[0] = 0, t[1] = 1;
        cross3(x, u, t);
        nx = norm3(x);
    }
    for (int c = 0; c < 3; c++) x[c] /= nx;
    /* Rodrigues about x: positive angles turn u towards v, so v turns away by +delta. */
    double dl = (min_deg - ang) / DEG, cs = cos(dl), sn = sin(dl), xv[3];
    cross3(xv, x, v);
    double xd = dot3(x, v);
    for (int c = 0; c < 3; c++)
        w[c] = (float) (e[c] + v[c] * cs + xv[c] * sn + x[c] * xd * (1 - cs));
    *opened = 1;
    return ang;
}

void mdc_limits_apply(float *gen, int n, const mdc_limits_params_t *p, mdc_limits_stats_t *st) {
    mdc_limits_stats_t s = {0};
    s.elbow_min_deg = 180.0;
    for (int f = 0; f < n; f++) {
        float *pose = gen + (size_t) f * 3 * MDC_H36M_JOINTS;
        const float *lh = pose + 3 * MDC_J_L_HIP, *rh = pose + 3 * MDC_J_R_HIP;
        double L[3] = {(double) lh[0] - rh[0], (double) lh[1] - rh[1], (double) lh[2] - rh[2]};
        if (p->knees) {
            double b1 = fix_knee(pose, MDC_J_R_HIP, MDC_J_R_KNEE, MDC_J_R_ANKLE, L);
            double b2 = fix_knee(pose, MDC_J_L_HIP, MDC_J_L_KNEE, MDC_J_L_ANKLE, L);
            s.knees_flipped += (b1 > 0) + (b2 > 0);
            s.knee_max_deg = fmax(s.knee_max_deg, fmax(b1, b2));
        }
        int o1 = 0, o2 = 0;
        double e1 =
            fix_elbow(pose, MDC_J_R_SHOULDER, MDC_J_R_ELBOW, MDC_J_R_WRIST, p->elbow_min_deg, &o1);
        double e2 =
            fix_elbow(pose, MDC_J_L_SHOULDER, MDC_J_L_ELBOW, MDC_J_L_WRIST, p->elbow_min_deg, &o2);
        s.elbows_opened += o1 + o2;
        s.elbow_min_deg = fmin(s.elbow_min_deg, fmin(e1, e2));
    }
    if (st) *st = s;
}
