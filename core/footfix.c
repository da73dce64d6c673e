/*
 * footfix.c - contact-aware foot solve for generated frames (see footfix.h).
 *
 * Design. The solve works per foot on one sequence: the last CTX frames of A, the gap, the
 * first CTX frames of B (the known frames give the detector its context and the seams their
 * inherited contacts; they are never changed).
 *
 * 1. Floor and contacts. floor(t) interpolates A's and B's lowest ankle height across the
 *    gap. Height h = y - floor(t), horizontal speed v by central differences. A two-threshold
 *    detector (enter below on_height and on_speed, leave above off_height or off_speed) marks
 *    contact frames over the whole sequence.
 * 2. Pins. Every maximal run of contact frames that reaches into the gap is a contact. One
 *    that contains A's last frame is pinned where A's foot is at that frame, one that
 *    contains B's first frame where B's foot is (both: from one to the other along a
 *    smoothstep, the foot cannot stay put); a contact inside the gap (min_frames or longer)
 *    at the mean of its horizontal positions and at the floor plus the foot's rest height
 *    (median height above the floor of A's and B's contact frames, interpolated). A contact
 *    is cut to the frames around its anchor (the seam frame, else its slowest frame) where
 *    the network's foot stays within max_offset of the pin. On its
 *    frames the ankle's offset from the network's is D = pin - p, faded in over seam_frames
 *    next to a seam with the quintic smoothstep (zero offset, slope and curvature at the
 *    seam frame, which seam blending already made continue the clip).
 * 3. Swings. Between two contacts, D follows the quintic Hermite curve that starts and ends
 *    with the contacts' own offsets, slopes and curvatures (one-sided differences of D over
 *    the contact frames), so the corrected foot leaves and lands at rest and its position,
 *    velocity and acceleration stay continuous; the catch-up is spread over the whole swing.
 *    Towards a seam D goes to zero the same way; a span longer than 2 max_blend_frames
 *    returns to zero within max_blend_frames of each contact and is the network's between.
 * 4. Floor. Where the corrected ankle is below the floor by L(t), the ankle is raised by the
 *    upper envelope of smooth bumps L(s) K(t - s) (K(0) = 1, zero beyond ramp_frames or at a
 *    seam, whichever is nearer): at least L everywhere, so no ankle ends below the floor,
 *    with no step in position. Right next to a seam the ankle may stay up to 1 cm under it
 *    (fading to 0 over ramp_frames), so a dip at the seam does not become a step.
 * 5. Legs. Every moved leg is re-solved by two-bone IK from its hip (mdc_footfix_leg_ik):
 *    lengths kept, the knee turned about its old hinge axis and on its old side (over a
 *    pinned contact, about the contact's mean hinge axis: hold_hinges), the interior
 *    knee angle at most knee_max_deg (a target out of reach is pulled towards the hip along a
 *    soft saturation, so the foot then slips or lifts a little instead of the leg
 *    stretching). A near-straight leg turns a millimetre of ankle into centimetres of knee, so
 *    the knee's change is smoothed in time (binomial 1 4 6 4 1, twice; faded out at the
 *    seams) and the shin re-aimed at the target: the ankle then misses it by < 1 mm.
 *
 * 6. Stages added for issue 16 item 3, each with its own switch in the params (off: the
 *    frames of the steps above, bit for bit): before step 1 the upper-body speed limit
 *    (speedlimit.h, speed_factor); in step 4 swing clearance (swing_clear: a foot out of
 *    contact moving faster than off_speed while the other one supports is lifted to at
 *    least swing_clear, faded in over seam_frames next to a seam); in step 5 knee_forward
 *    (the IK's hinge axis turned along the hips' left axis, so the knee bends forwards and
 *    does not flip sides with the network's); after step 5 the floor guarantee (floor_guard:
 *    an ankle still more than 2 mm under the floor is lifted on bumps and its leg solved
 *    exactly there, which replaces the per-frame exact solve of a smoothed knee that left
 *    the ankle low, a knee jump at each switch).
 *
 * Limits: the pelvis is the network's; a contact the pelvis outruns is held only as far as
 * the leg reaches. The ankle's direction to the toes is unknown (17 joints).
 */
#include "footfix.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skeleton.h"
#include "speedlimit.h"

enum { CTX = 50 }; /* known frames of A and B the detector and rest heights look at */

/* How far under the floor an ankle may stay right next to a seam (m): the limit the issue
 * allows, so a dip at the seam is not turned into a step. */
#define SEAM_TOL 0.01

/* The process's defaults (mdc_footfix_set_default_params); unset: the built-in ones. */
static mdc_footfix_params_t g_defaults;
static int g_have_defaults;

void mdc_footfix_set_default_params(const mdc_footfix_params_t *p) {
    if (p) g_defaults = *p;
    g_have_defaults = p != NULL;
}

mdc_footfix_params_t mdc_footfix_builtin_params(void) {
    mdc_footfix_params_t p;
    memset(&p, 0, sizeof p);
    p.on_height = 0.03;
    p.off_height = 0.06;
    p.on_speed = 0.3;
    p.off_speed = 0.6;
    p.min_frames = 3;
    p.ramp_frames = 6;
    p.max_blend_frames = 15;
    p.seam_frames = 12;
    p.max_offset = 0.10;
    p.knee_max_deg = 180.0;
    p.floor_guard = 1;
    p.knee_forward = 1;
    p.speed_factor = 1.2;
    p.speed_passes = 64;
    p.swing_clear = 0.055;
    p.leg_speed = 1;
    return p;
}

mdc_footfix_params_t mdc_footfix_default_params(void) {
    return g_have_defaults ? g_defaults : mdc_footfix_builtin_params();
}

/* Quintic smoothstep on [0, 1]: 0 and 1 at the ends with zero first and second derivative. */
static double smooth5(double x) {
    if (x <= 0) return 0;
    if (x >= 1) return 1;
    return x * x * x * (x * (6 * x - 15) + 10);
}

/* ------------------------------------------------------------------ leg IK */

/* Farthest the smoothed knee may leave the ankle under the floor (and its target) before a
 * frame takes the exact solve instead (m). */
#define MAX_MISS 0.005

/* Width of the soft end of a leg's reach (m). */
#define SOFT_REACH 0.03

static double dot3(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* mdc_footfix_leg_ik with the old bend plane's normal given (hold != NULL) instead of taken
 * from the old knee: the knee then turns about that axis, on the side the old knee was. */
static int leg_ik(const float *hip, float *knee, float *ankle, const double *target,
                  double knee_max_deg, const double *hold, const double *left);

int mdc_footfix_leg_ik(const float *hip, float *knee, float *ankle, const double *target,
                       double knee_max_deg) {
    return leg_ik(hip, knee, ankle, target, knee_max_deg, NULL, NULL);
}

/* Share of L1^2 of the left axis added to the hinge axis (knee_forward): a leg bent 20
 * degrees has |(knee - hip) x (ankle - hip)| of about 0.3 L1^2. */
#define KNEE_LEAN 0.05

/* The hips' left axis of a pose (right hip to left hip), into L; NULL when off. */
static const double *left_axis(const float *pose, int on, double *L) {
    if (!on) return NULL;
    for (int a = 0; a < 3; a++)
        L[a] = (double) pose[3 * MDC_J_L_HIP + a] - pose[3 * MDC_J_R_HIP + a];
    return L;
}

static int leg_ik(const float *hip, float *knee, float *ankle, const double *target,
                  double knee_max_deg, const double *hold, const double *left) {
    double k0[3], s0[3], t[3];
    for (int a = 0; a < 3; a++) {
        k0[a] = (double) knee[a] - hip[a];
        s0[a] = (double) ankle[a] - knee[a];
        t[a] = target[a] - hip[a];
    }
    const double L1 = sqrt(dot3(k0, k0)), L2 = sqrt(dot3(s0, s0));
    const double a0[3] = {k0[0] + s0[0], k0[1] + s0[1], k0[2] + s0[2]}; /* old hip -> ankle */
    double d = sqrt(dot3(t, t));
    if (L1 < 1e-9 || L2 < 1e-9 || d < 1e-9) return 0;
    /* reach: |L1 - L2| (folded) to the length at the straightest allowed knee */
    double cmax = cos(knee_max_deg * M_PI / 180.0);
    double dmax = sqrt(fmax(0.0, L1 * L1 + L2 * L2 - 2 * L1 * L2 * cmax));
    double dmin = fabs(L1 - L2) + 1e-6;
    int clamped = 0;
    /* Beyond s = max(old reach, dmax - SOFT_REACH) the reach saturates smoothly towards dmax
     * (tanh: the ankle's path keeps a continuous velocity where the leg runs out of length,
     * which a hard clamp would turn into a kink). A leg the network already made straighter
     * than the limit keeps its own length as the limit, so a target at the old ankle gives
     * the old leg back. */
    const double dold = sqrt(dot3(a0, a0));
    if (dold > dmax) dmax = dold;
    double s = fmax(dold, dmax - SOFT_REACH), room = dmax - s;
    if (d > s) {
        d = room > 1e-9 ? s + room * tanh((d - s) / room) : s;
        clamped = 1;
    }
    if (d < dmin) d = dmin, clamped = 1;
    double n0 = sqrt(dot3(t, t)), u[3] = {t[0] / n0, t[1] / n0, t[2] / n0};
    /* bend direction: perpendicular to the new leg axis and to the old bend plane's normal
     * n = (knee - hip) x (ankle - hip), on the side the old knee was (the hinge axis is kept) */
    double nn[3] = {k0[1] * a0[2] - k0[2] * a0[1], k0[2] * a0[0] - k0[0] * a0[2],
                    k0[0] * a0[1] - k0[1] * a0[0]};
    if (left) {
        /* knee_forward: the hinge axis points along the hips' left axis, so the knee bends
         * forwards (as mdc_metric_angles signs a normal bend), whichever side the network's
         * knee is on */
        const double ln = sqrt(dot3(left, left));
        /* a backward axis is reflected across the plane normal to the left axis (not
         * negated): the identity where it crosses that plane, so a knee turned sideways
         * does not jump from one side to the other */
        const double nd = ln > 1e-9 ? dot3(nn, left) / (ln * ln) : 0.0;
        if (nd < 0)
            for (int a = 0; a < 3; a++) nn[a] -= 2 * nd * left[a];
        /* and a near-straight leg's axis, whose direction the network's knee sets by
         * millimetres, leans on the left axis (a fixed share of L1^2 added), so the knee
         * does not swing sideways from frame to frame where the solve bends it */
        if (ln > 1e-9)
            for (int a = 0; a < 3; a++) nn[a] += KNEE_LEAN * L1 * L1 * left[a] / ln;
    }
    if (hold) {
        double sc = sqrt(dot3(nn, nn)), sg = dot3(nn, hold) < 0 ? -1.0 : 1.0;
        if (left) sg = dot3(left, hold) < 0 ? -1.0 : 1.0;
        if (sc < 1e-9) sc = L1 * L1;
        for (int a = 0; a < 3; a++) nn[a] = sg * sc * hold[a];
    }
    double v[3] = {u[1] * nn[2] - u[2] * nn[1], u[2] * nn[0] - u[0] * nn[2],
                   u[0] * nn[1] - u[1] * nn[0]};
    double nv = sqrt(dot3(v, v));
    if (nv < 1e-9 * L1 * L1) {
        /* a straight old leg has no plane: the old knee offset off the new axis */
        double ku = dot3(k0, u);
        for (int a = 0; a < 3; a++) v[a] = k0[a] - ku * u[a];
        nv = sqrt(dot3(v, v));
    }
    double along = (L1 * L1 - L2 * L2 + d * d) / (2 * d);
    double h = sqrt(fmax(0.0, L1 * L1 - along * along));
    for (int a = 0; a < 3; a++) {
        double vn = nv > 1e-9 ? v[a] / nv : 0.0;
        knee[a] = (float) (hip[a] + along * u[a] + h * vn);
        ankle[a] = (float) (hip[a] + d * u[a]);
    }
    return clamped;
}

/* ------------------------------------------------------------------ solve */

typedef struct foot_seq {
    int N, na, n;      /* sequence length, known frames of A first, gap frames */
    const float **row; /* (N) pose pointers: A tail, gen, B head */
    double *h, *v;     /* (N) height above the floor, horizontal speed */
    double *floor_;    /* (N) floor at each frame */
    unsigned char *c;  /* (N) contact */
} foot_seq_t;

static double median_inplace(double *x, int n) {
    /* insertion sort: n <= 2 * CTX */
    for (int i = 1; i < n; i++) {
        double k = x[i];
        int j = i - 1;
        while (j >= 0 && x[j] > k) x[j + 1] = x[j], j--;
        x[j + 1] = k;
    }
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

static double clip_floor(const mdc_motion_t *m) {
    double f = INFINITY;
    for (int t = 0; t < m->n_frames; t++) {
        double l = mdc_motion_at(m, t, MDC_J_L_ANKLE)[1], r = mdc_motion_at(m, t, MDC_J_R_ANKLE)[1];
        f = fmin(f, fmin(l, r));
    }
    return f;
}

/* Heights, speeds and contacts of one ankle over the sequence. */
static void detect(foot_seq_t *s, int joint, double rate, const mdc_footfix_params_t *p) {
    for (int i = 0; i < s->N; i++) {
        s->h[i] = s->row[i][3 * joint + 1] - s->floor_[i];
        int i0 = i > 0 ? i - 1 : i, i1 = i < s->N - 1 ? i + 1 : i;
        const float *a = s->row[i0] + 3 * joint, *b = s->row[i1] + 3 * joint;
        double dx = (double) b[0] - a[0], dz = (double) b[2] - a[2];
        s->v[i] = i1 > i0 ? sqrt(dx * dx + dz * dz) * rate / (i1 - i0) : 0.0;
    }
    int in = 0;
    for (int i = 0; i < s->N; i++) {
        if (!in)
            in = s->h[i] < p->on_height && s->v[i] < p->on_speed;
        else
            in = !(s->h[i] > p->off_height || s->v[i] > p->off_speed);
        s->c[i] = (unsigned char) in;
    }
}

/* Median height above the floor of the known contact frames in [i0, i1); def when none. */
static double rest_height(const foot_seq_t *s, int i0, int i1, double *tmp, double def) {
    int k = 0;
    for (int i = i0; i < i1; i++)
        if (s->c[i]) tmp[k++] = s->h[i];
    return k ? fmax(0.0, median_inplace(tmp, k)) : def;
}

/* A knot of the offset curve: gap frame g (-1 and n: the seams), value, slope and curvature
 * per frame. */
typedef struct knot {
    int g;
    double d[3], m[3], c[3];
} knot_t;

/* D at gap frame g, zero at the seams and beyond (the known frames are not moved). */
static double dget(const double *D, int n, int g, int a) {
    return g < 0 || g >= n ? 0.0 : D[3 * g + a];
}

/* The knot at contact frame g at the edge of a span on side dir (+1: the span is after g,
 * -1: before): the offset there, and its slope and curvature from one-sided differences over
 * the contact's own frames (or the seam, where the offset is zero), so the corrected foot
 * leaves and reaches the contact with the contact's own velocity and acceleration. */
static void knot_at(const unsigned char *known, int n, int g, int dir, const double *D, knot_t *k) {
    int g1 = g - dir, g2 = g - 2 * dir;
    int has1 = g1 < 0 || g1 >= n || known[g1];
    int has2 = has1 && (g2 < 0 || g2 >= n || known[g2]);
    k->g = g;
    for (int a = 0; a < 3; a++) {
        double d0 = dget(D, n, g, a), d1 = dget(D, n, g1, a), d2 = dget(D, n, g2, a);
        k->d[a] = d0;
        k->m[a] = has1 ? (d0 - d1) * dir : 0.0;
        k->c[a] = has2 ? d0 - 2 * d1 + d2 : 0.0;
    }
}

/* D at the gap frames strictly between knots l and r: the quintic Hermite curve with the
 * knots' values, slopes and curvatures, so the corrected foot's position, velocity and
 * acceleration carry on at both ends. */
static void hermite_fill(double *D, const knot_t *l, const knot_t *r) {
    const double L = r->g - l->g;
    for (int g = l->g + 1; g < r->g; g++) {
        double x = (g - l->g) / L, x2 = x * x, x3 = x2 * x, x4 = x3 * x, x5 = x4 * x;
        double h0 = 1 - 10 * x3 + 15 * x4 - 6 * x5, h1 = x - 6 * x3 + 8 * x4 - 3 * x5;
        double h2 = 0.5 * x2 - 1.5 * x3 + 1.5 * x4 - 0.5 * x5, h3 = 0.5 * x3 - x4 + 0.5 * x5;
        double h4 = -4 * x3 + 7 * x4 - 3 * x5, h5 = 10 * x3 - 15 * x4 + 6 * x5;
        for (int a = 0; a < 3; a++)
            D[3 * g + a] = h0 * l->d[a] + h1 * L * l->m[a] + h2 * L * L * l->c[a] +
                           h3 * L * L * r->c[a] + h4 * L * r->m[a] + h5 * r->d[a];
    }
}

/* Where a contact pins the foot at gap frame g (see the design note, step 2). */
typedef struct pin_ctx {
    const foot_seq_t *s;
    int j, n, touch_a, touch_b;
    const float *pa, *pb; /* the foot at A's last and B's first frame */
    const double *mean;   /* mean position over the contact's gap frames */
    double ra, rb;        /* rest heights above the floor at A and B */
} pin_ctx_t;

static void pin_at(const pin_ctx_t *c, int g, double *q) {
    if (c->touch_a && c->touch_b) {
        double u = smooth5((double) (g + 1) / (c->n + 1));
        for (int k = 0; k < 3; k++) q[k] = (1 - u) * c->pa[k] + u * c->pb[k];
    } else if (c->touch_a) {
        for (int k = 0; k < 3; k++) q[k] = c->pa[k];
    } else if (c->touch_b) {
        for (int k = 0; k < 3; k++) q[k] = c->pb[k];
    } else {
        double u = (double) (g + 1) / (c->n + 1);
        q[0] = c->mean[0], q[2] = c->mean[2];
        q[1] = c->s->floor_[c->s->na + g] + (1 - u) * c->ra + u * c->rb;
    }
}

/* Horizontal distance from the network's foot at gap frame g to its pin. */
static double pin_offset(const pin_ctx_t *c, int g) {
    double q[3];
    pin_at(c, g, q);
    const float *p = c->s->row[c->s->na + g] + 3 * c->j;
    return hypot(q[0] - p[0], q[2] - p[2]);
}

/* Frames over which a held bend plane fades in and out at a contact's edges. */
#define HOLD_RAMP 4

/* The bend-plane normal each pinned frame's leg solve keeps (HN, (n, 3); zero where the
 * network's own is kept). A planted foot holds the shank's twist (the tibia cannot turn about
 * its axis against the floor), but the network's knee wanders sideways during a contact, which
 * turns the leg's plane about the hip-ankle line and with it the shank: over the validation
 * windows that was most of the generated ankles' angular rate (docs/RESULTS.md, "Virtual
 * IMU"). So over each contact (a run of known frames) the plane's normal is held at the
 * contact's mean (the network's normals weighted by the bend's sine), faded in and out over
 * HOLD_RAMP frames; the IK turns the knee about the held axis. */
static void hold_hinges(const float *pose, int n, int hj, int kj, int aj,
                        const unsigned char *known, int fwd, double *HN) {
    const int J3 = 3 * MDC_H36M_JOINTS;
    memset(HN, 0, sizeof(double) * 3 * (size_t) n);
    for (int g = 0; g < n;) {
        if (!known[g]) {
            g++;
            continue;
        }
        int r0 = g, r1 = g;
        while (r1 + 1 < n && known[r1 + 1]) r1++;
        g = r1 + 1;
        double m[3] = {0, 0, 0};
        for (int i = r0; i <= r1; i++) {
            const float *P = pose + (size_t) i * J3;
            double u[3], a[3], c[3];
            for (int k = 0; k < 3; k++)
                u[k] = (double) P[3 * kj + k] - P[3 * hj + k],
                a[k] = (double) P[3 * aj + k] - P[3 * hj + k];
            c[0] = u[1] * a[2] - u[2] * a[1], c[1] = u[2] * a[0] - u[0] * a[2],
            c[2] = u[0] * a[1] - u[1] * a[0];
            double lu = sqrt(dot3(u, u)), la = sqrt(dot3(a, a)), L[3];
            if (lu < 1e-9 || la < 1e-9) continue;
            /* knee_forward: a backward network knee counts with its axis turned forwards */
            double sg = left_axis(P, fwd, L) && dot3(c, L) < 0 ? -1.0 : 1.0;
            for (int k = 0; k < 3; k++) m[k] += sg * c[k] / (lu * la); /* the sine */
        }
        double mn = sqrt(dot3(m, m));
        if (mn < 1e-3 * (r1 - r0 + 1)) continue; /* straight throughout: no plane to hold */
        for (int i = r0; i <= r1; i++) {
            const float *P = pose + (size_t) i * J3;
            double u[3], a[3], c[3];
            for (int k = 0; k < 3; k++)
                u[k] = (double) P[3 * kj + k] - P[3 * hj + k],
                a[k] = (double) P[3 * aj + k] - P[3 * hj + k];
            c[0] = u[1] * a[2] - u[2] * a[1], c[1] = u[2] * a[0] - u[0] * a[2],
            c[2] = u[0] * a[1] - u[1] * a[0];
            double cn = sqrt(dot3(c, c));
            double w = smooth5((double) (i - r0 + 1) / (HOLD_RAMP + 1)) *
                       smooth5((double) (r1 - i + 1) / (HOLD_RAMP + 1));
            double sg = dot3(c, m) < 0 ? -1.0 : 1.0, h[3], hn;
            for (int k = 0; k < 3; k++)
                h[k] = w * m[k] / mn + (1 - w) * (cn > 1e-12 ? sg * c[k] / cn : m[k] / mn);
            hn = sqrt(dot3(h, h));
            if (hn < 1e-9) continue;
            for (int k = 0; k < 3; k++) HN[3 * (size_t) i + k] = h[k] / hn;
        }
    }
}

/* The floor guarantee (footfix.h, floor_guard): after the leg solve, an ankle still more
 * than GUARD_TOL under floor(t) is raised by the upper envelope of quintic bumps of its
 * residual (zero ramp frames away or at a seam), and that leg is re-solved exactly there
 * (knee about its own hinge, lengths kept). The bumps make the target, and so the exact
 * solve's knee, move smoothly; no per-frame switch between solves. Returns the frames whose
 * target was out of reach. lift and raise are (n) scratch. */
#define GUARD_TOL 0.002
static int floor_guard(float *out, int n, const double *floor_, int hj, int kj, int aj,
                       double knee_max_deg, int fwd, int R, double *lift, double *raise,
                       mdc_footfix_stats_t *st) {
    const int J3 = 3 * MDC_H36M_JOINTS;
    int any = 0, clamped = 0;
    for (int g = 0; g < n; g++) {
        lift[g] = fmax(0.0, floor_[g] - GUARD_TOL - out[(size_t) g * J3 + 3 * aj + 1]);
        any |= lift[g] > 0;
    }
    if (!any) return 0;
    for (int g = 0; g < n; g++) {
        double up = 0;
        int k0 = g - R < 0 ? 0 : g - R, k1 = g + R > n - 1 ? n - 1 : g + R;
        for (int k = k0; k <= k1; k++) {
            if (!(lift[k] > 0)) continue;
            int w = g < k ? (k + 1 < R + 1 ? k + 1 : R + 1) : (n - k < R + 1 ? n - k : R + 1);
            up = fmax(up, lift[k] * smooth5(1.0 - (double) abs(g - k) / w));
        }
        /* the floor itself is the target where a bump would stop short of it (a frame next
         * to a seam, where the bump's width is 1) */
        raise[g] = fmax(up, lift[g] > 0 ? lift[g] + GUARD_TOL * 0.5 : 0.0);
    }
    for (int g = 0; g < n; g++) {
        if (!(raise[g] > 0)) continue;
        float *pose = out + (size_t) g * J3;
        double t[3] = {pose[3 * aj], pose[3 * aj + 1] + raise[g], pose[3 * aj + 2]};
        double L[3];
        clamped += leg_ik(pose + 3 * hj, pose + 3 * kj, pose + 3 * aj, t, knee_max_deg, NULL,
                          left_axis(pose, fwd, L));
        st->lifted++;
        st->max_lift = fmax(st->max_lift, raise[g]);
    }
    return clamped;
}

int mdc_footfix_apply(float *gen, int n, const mdc_motion_t *a, const mdc_motion_t *b,
                      const mdc_footfix_params_t *p, mdc_footfix_stats_t *stats, mdc_error_t *err) {
    if (stats) memset(stats, 0, sizeof *stats);
    if (!a || !b || !p) return mdc_error_set(err, MDC_EINVAL, "foot solve: missing clip or params");
    if (a->n_joints != MDC_H36M_JOINTS || b->n_joints != MDC_H36M_JOINTS || a->n_frames < 1 ||
        b->n_frames < 1 || n < 0)
        return mdc_error_set(err, MDC_ESHAPE,
                             "foot solve: clips need 17 joints and frames (A %d x %d, B %d x %d), "
                             "gap %d",
                             a->n_frames, a->n_joints, b->n_frames, b->n_joints, n);
    if (n == 0) return MDC_OK;
    if (p->speed_factor > 0) {
        mdc_speedlimit_stats_t ss;
        int rc = mdc_speed_limit(gen, n, a, b, p->speed_factor, p->speed_passes, &ss, err);
        if (rc < 0) return rc;
        if (stats) stats->speed_passes = ss.passes;
    }
    const int J3 = 3 * MDC_H36M_JOINTS, R = p->ramp_frames > 0 ? p->ramp_frames : 1;
    const int na = a->n_frames < CTX ? a->n_frames : CTX,
              nb = b->n_frames < CTX ? b->n_frames : CTX;
    const int N = na + n + nb;
    const int RS = p->seam_frames > 0 ? p->seam_frames : 1;
    const double rate = a->rate > 0 ? a->rate : 50.0;
    /* one block: rows (N ptrs), h, v, floor (N each), 2 feet x (flags, D[3]) (n each), lift (n),
     * raise (n), new ankle (n x 3), tmp (2 CTX), contact flags (N) */
    size_t nd = (size_t) 3 * N + (size_t) 2 * 4 * n + (size_t) 2 * n + (size_t) 6 * n + 2 * CTX;
    char *blk = malloc(sizeof(float *) * (size_t) N + sizeof(double) * nd + (size_t) N);
    if (!blk) return mdc_error_set(err, MDC_ENOMEM, "foot solve: out of memory for %d frames", n);
    foot_seq_t s = {.N = N, .na = na, .n = n};
    s.row = (const float **) blk;
    double *dp = (double *) (blk + sizeof(float *) * (size_t) N);
    s.h = dp, s.v = dp + N, s.floor_ = dp + 2 * N;
    double *Wt = dp + 3 * N;            /* (2, n) contact flags (as bytes) */
    double *Tg = Wt + 2 * (size_t) n;   /* (2, n, 3) offsets */
    double *lift = Tg + 6 * (size_t) n; /* (n) */
    double *raise = lift + n;           /* (n) */
    double *na3 = raise + n;            /* (n, 3) new ankle */
    double *sm = na3 + 3 * (size_t) n;  /* (n, 3) filter scratch */
    double *tmp = sm + 3 * (size_t) n;  /* (2 CTX) */
    s.c = (unsigned char *) (tmp + 2 * CTX);

    const double fa = clip_floor(a), fb = clip_floor(b);
    for (int i = 0; i < na; i++) {
        s.row[i] = mdc_motion_at(a, a->n_frames - na + i, 0);
        s.floor_[i] = fa;
    }
    for (int g = 0; g < n; g++) {
        double u = (double) (g + 1) / (n + 1);
        s.row[na + g] = gen + (size_t) g * J3;
        s.floor_[na + g] = (1 - u) * fa + u * fb;
    }
    for (int i = 0; i < nb; i++) {
        s.row[na + n + i] = mdc_motion_at(b, i, 0);
        s.floor_[na + n + i] = fb;
    }
    /* gen is read through s.row (both feet detect on the network's frames); the new frames go
     * to out and replace gen at the end */
    static const int ankles[2] = {MDC_J_R_ANKLE, MDC_J_L_ANKLE};
    static const int knees[2] = {MDC_J_R_KNEE, MDC_J_L_KNEE};
    static const int hips[2] = {MDC_J_R_HIP, MDC_J_L_HIP};
    float *out = malloc(sizeof(float) * (size_t) n * J3);
    double *HN = malloc(sizeof(double) * 3 * (size_t) n); /* (n, 3) held bend-plane normals */
    if (!out || !HN) {
        free(out);
        free(HN);
        free(blk);
        return mdc_error_set(err, MDC_ENOMEM, "foot solve: out of memory for %d frames", n);
    }
    memcpy(out, gen, sizeof(float) * (size_t) n * J3);
    mdc_footfix_stats_t st = {0};
    for (int f = 0; f < 2; f++) {
        const int j = ankles[f];
        detect(&s, j, rate, p);
        double ra = rest_height(&s, 0, na, tmp, -1.0), rb = rest_height(&s, na + n, N, tmp, -1.0);
        if (ra < 0) ra = rb < 0 ? 0.0 : rb;
        if (rb < 0) rb = ra;
        double *D = Tg + (size_t) f * 3 * n; /* (n, 3) offset from the network's ankle */
        unsigned char *known = (unsigned char *) (Wt + (size_t) f * n); /* (n) in a contact */
        memset(D, 0, sizeof(double) * 3 * n);
        memset(known, 0, (size_t) n);
        for (int i = 0; i < N;) {
            if (!s.c[i]) {
                i++;
                continue;
            }
            int e = i;
            while (e + 1 < N && s.c[e + 1]) e++;
            const int s0 = i;
            i = e + 1;
            if (e < na || s0 >= na + n) continue; /* all in the known frames */
            int touch_a = s0 < na, touch_b = e >= na + n;
            if (!touch_a && !touch_b && e - s0 + 1 < p->min_frames) continue;
            int g0 = s0 - na < 0 ? 0 : s0 - na, g1 = e - na > n - 1 ? n - 1 : e - na;
            double mean[3] = {0, 0, 0};
            for (int g = g0; g <= g1; g++)
                for (int k = 0; k < 3; k++) mean[k] += s.row[na + g][3 * j + k];
            for (int k = 0; k < 3; k++) mean[k] /= (g1 - g0 + 1);
            const float *pa = s.row[na - 1] + 3 * j, *pb = s.row[na + n] + 3 * j;
            pin_ctx_t pc = {&s, j, n, touch_a, touch_b, pa, pb, mean, ra, rb};
            /* A pin holds only while the network's foot is within max_offset of it
             * (horizontally): the contact is cut to the frames around its anchor (the seam
             * frame of an inherited contact, else the slowest frame) that stay that close. */
            int anchor = touch_a ? g0 : touch_b ? g1 : g0;
            if (!touch_a && !touch_b)
                for (int g = g0; g <= g1; g++)
                    if (s.v[na + g] < s.v[na + anchor]) anchor = g;
            int k0 = anchor, k1 = anchor;
            while (k0 - 1 >= g0 && pin_offset(&pc, k0 - 1) <= p->max_offset) k0--;
            while (k1 + 1 <= g1 && pin_offset(&pc, k1 + 1) <= p->max_offset) k1++;
            if (k0 > g0) touch_a = 0;
            if (k1 < g1) touch_b = 0;
            if (!touch_a && !touch_b && k1 - k0 + 1 < p->min_frames) continue;
            st.contacts++;
            for (int g = k0; g <= k1; g++) {
                double q[3];
                pin_at(&pc, g, q);
                /* next to a seam the pin fades in from the network's foot, which the seam
                 * blending already made continue the clip's (C2: zero offset, slope and
                 * curvature at the seam frame) */
                double w =
                    smooth5((double) (g + 1) / (RS + 1)) * smooth5((double) (n - g) / (RS + 1));
                for (int k = 0; k < 3; k++) D[3 * g + k] = w * (q[k] - s.row[na + g][3 * j + k]);
                known[g] = 1;
                st.pinned++;
            }
        }
        /* between contacts: Hermite curves that leave and reach each contact with the foot at
         * rest (slope of D = minus the network's ankle velocity) and meet the seams at zero */
        for (int g = 0; g < n;) {
            if (known[g]) {
                g++;
                continue;
            }
            int u0 = g, u1 = g;
            while (u1 + 1 < n && !known[u1 + 1]) u1++;
            g = u1 + 1;
            if (u0 == 0 && u1 == n - 1) break; /* no contact in the gap */
            knot_t l = {u0 - 1, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
            knot_t r = {u1 + 1, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
            if (u0 > 0) knot_at(known, n, u0 - 1, +1, D, &l);
            if (u1 < n - 1) knot_at(known, n, u1 + 1, -1, D, &r);
            const int M = p->max_blend_frames > 0 ? p->max_blend_frames : 1;
            if (r.g - l.g <= 2 * M) {
                hermite_fill(D, &l, &r);
            } else {
                knot_t lz = {l.g + M, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
                knot_t rz = {r.g - M, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
                hermite_fill(D, &l, &lz);
                hermite_fill(D, &rz, &r);
            }
        }
        for (int g = 0; g < n; g++) {
            const float *pg = s.row[na + g] + 3 * j;
            for (int k = 0; k < 3; k++) na3[3 * g + k] = pg[k] + D[3 * g + k];
            /* next to a seam the ankle may stay up to SEAM_TOL under the floor, fading to 0
             * over R frames: a lift right at the seam would be a step */
            int ds = g + 1 < n - g ? g + 1 : n - g;
            double tol = SEAM_TOL * (1 - smooth5((double) ds / (R + 1)));
            lift[g] = fmax(0.0, s.floor_[na + g] - tol - na3[3 * g + 1]);
        }
        if (p->swing_clear > 0) {
            /* swing clearance: a foot out of contact moving faster than off_speed while the
             * other (the network's) is within on_height of the floor and slower is lifted to
             * swing_clear at least, by the same bumps as the floor (fading in over
             * seam_frames next to a seam) */
            const int oj = j == MDC_J_R_ANKLE ? MDC_J_L_ANKLE : MDC_J_R_ANKLE;
            for (int g = 0; g < n; g++) {
                if (known[g]) continue;
                const float *pp = s.row[na + g - 1] + 3 * j, *qq = s.row[na + g + 1] + 3 * j;
                double x0 = g > 0 ? na3[3 * (g - 1)] : pp[0],
                       z0 = g > 0 ? na3[3 * (g - 1) + 2] : pp[2];
                double x1 = g < n - 1 ? na3[3 * (g + 1)] : qq[0];
                double z1 = g < n - 1 ? na3[3 * (g + 1) + 2] : qq[2];
                double v = hypot(x1 - x0, z1 - z0) * rate / 2;
                const float *o0 = s.row[na + g - 1] + 3 * oj, *o1 = s.row[na + g + 1] + 3 * oj;
                double ov = hypot(o1[0] - o0[0], o1[2] - o0[2]) * rate / 2;
                double oh = s.row[na + g][3 * oj + 1] - s.floor_[na + g];
                if (!(v > p->off_speed && oh < p->on_height && ov < v)) continue;
                int ds = g + 1 < n - g ? g + 1 : n - g;
                double want = p->swing_clear * smooth5((double) ds / (RS + 1));
                lift[g] = fmax(lift[g], s.floor_[na + g] + want - na3[3 * g + 1]);
                st.swing_lifted++;
            }
        }
        for (int g = 0; g < n; g++) {
            double up = 0;
            int k0 = g - R < 0 ? 0 : g - R, k1 = g + R > n - 1 ? n - 1 : g + R;
            for (int k = k0; k <= k1; k++) {
                if (!(lift[k] > 0)) continue;
                /* the bump reaches zero at a seam at the latest (frames -1 and n) */
                int w = g < k ? (k + 1 < R + 1 ? k + 1 : R + 1) : (n - k < R + 1 ? n - k : R + 1);
                up = fmax(up, lift[k] * smooth5(1.0 - (double) abs(g - k) / w));
            }
            raise[g] = up;
            if (up > 1e-6) {
                st.lifted++;
                st.max_lift = fmax(st.max_lift, up);
            }
        }
        for (int g = 0; g < n; g++) na3[3 * g + 1] += raise[g];
        /* legs: IK, then the knee's change smoothed in time (a near-straight leg turns a
         * millimetre of ankle into centimetres of knee), the shin re-aimed at the target */
        const int hj = hips[f], kj = knees[f];
        hold_hinges(out, n, hj, kj, j, known, p->knee_forward, HN);
        int any = 0;
        for (int g = 0; g < n; g++) {
            float *pose = out + (size_t) g * J3;
            const float *old = pose + 3 * j;
            double dd = 0;
            for (int k = 0; k < 3; k++) dd = fmax(dd, fabs(na3[3 * g + k] - old[k]));
            for (int k = 0; k < 3; k++) D[3 * g + k] = 0;
            const double *hg = HN + 3 * (size_t) g;
            if (dd < 1e-7 && !(dot3(hg, hg) > 0)) continue; /* a held plane re-solves anyway */
            float kn[3] = {pose[3 * kj], pose[3 * kj + 1], pose[3 * kj + 2]};
            float an[3] = {pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]};
            double L[3];
            st.clamped += leg_ik(pose + 3 * hj, kn, an, na3 + 3 * g, p->knee_max_deg,
                                 dot3(hg, hg) > 0 ? hg : NULL, left_axis(pose, p->knee_forward, L));
            for (int k = 0; k < 3; k++) D[3 * g + k] = (double) kn[k] - pose[3 * kj + k];
            any = 1;
        }
        if (!any) continue;
        for (int pass = 0; pass < 2; pass++) { /* binomial 1 4 6 4 1, zero beyond the seams */
            static const double w5[5] = {1 / 16.0, 4 / 16.0, 6 / 16.0, 4 / 16.0, 1 / 16.0};
            for (int g = 0; g < n; g++)
                for (int k = 0; k < 3; k++) {
                    double acc = 0;
                    for (int q = -2; q <= 2; q++) acc += w5[q + 2] * dget(D, n, g + q, k);
                    sm[3 * g + k] = acc;
                }
            memcpy(D, sm, sizeof(double) * 3 * n);
        }
        for (int g = 0; g < n; g++) { /* and faded out at the seams, like the ankle's offset */
            double w = smooth5((double) (g + 1) / (RS + 1)) * smooth5((double) (n - g) / (RS + 1));
            for (int k = 0; k < 3; k++) D[3 * g + k] *= w;
        }
        for (int g = 0; g < n; g++) {
            float *pose = out + (size_t) g * J3;
            const float *hip = pose + 3 * hj;
            float *kn = pose + 3 * kj, *an = pose + 3 * j;
            double dd = fabs(D[3 * g]) + fabs(D[3 * g + 1]) + fabs(D[3 * g + 2]);
            for (int k = 0; k < 3; k++) dd += fabs(na3[3 * g + k] - an[k]);
            if (dd < 1e-9) continue;
            double L1 = 0, L2 = 0, kv[3], sv[3], nk = 0, ns = 0;
            for (int k = 0; k < 3; k++) {
                L1 += ((double) kn[k] - hip[k]) * ((double) kn[k] - hip[k]);
                L2 += ((double) an[k] - kn[k]) * ((double) an[k] - kn[k]);
            }
            L1 = sqrt(L1), L2 = sqrt(L2);
            for (int k = 0; k < 3; k++) kv[k] = kn[k] + D[3 * g + k] - hip[k], nk += kv[k] * kv[k];
            nk = sqrt(nk);
            if (nk < 1e-9) continue;
            double knew[3];
            for (int k = 0; k < 3; k++) knew[k] = hip[k] + L1 * kv[k] / nk;
            for (int k = 0; k < 3; k++) sv[k] = na3[3 * g + k] - knew[k], ns += sv[k] * sv[k];
            ns = sqrt(ns);
            if (ns < 1e-9) continue;
            double ay = knew[1] + L2 * sv[1] / ns;
            if (!p->floor_guard && ay < s.floor_[na + g] - MAX_MISS &&
                ay < na3[3 * g + 1] - MAX_MISS && g >= RS && g < n - RS) {
                /* the smoothed knee would leave the ankle under the floor: away from the
                 * seams (where the knee's change fades out) this frame takes the exact solve */
                const double *hg = HN + 3 * (size_t) g;
                double L[3];
                leg_ik(hip, kn, an, na3 + 3 * g, p->knee_max_deg, dot3(hg, hg) > 0 ? hg : NULL,
                       left_axis(pose, p->knee_forward, L));
                continue;
            }
            for (int k = 0; k < 3; k++) {
                kn[k] = (float) knew[k];
                an[k] = (float) (knew[k] + L2 * sv[k] / ns);
            }
        }
    }
    if (p->speed_factor > 0 && p->leg_speed) {
        /* the legs' speed limit, off the pinned frames (after the solve, before the floor
         * guarantee, which has the last word on the ankles' height) */
        unsigned char *frozen = malloc((size_t) 2 * n);
        if (!frozen) {
            free(out), free(HN), free(blk);
            return mdc_error_set(err, MDC_ENOMEM, "foot solve: out of memory for %d frames", n);
        }
        for (int g = 0; g < n; g++)
            for (int f = 0; f < 2; f++)
                frozen[2 * g + f] = ((unsigned char *) (Wt + (size_t) f * n))[g];
        mdc_speedlimit_stats_t ls;
        int rc =
            mdc_speed_limit_legs(out, n, a, b, p->speed_factor, p->speed_passes, frozen, &ls, err);
        free(frozen);
        if (rc < 0) {
            free(out), free(HN), free(blk);
            return rc;
        }
    }
    if (p->floor_guard)
        for (int f = 0; f < 2; f++)
            st.clamped += floor_guard(out, n, s.floor_ + na, hips[f], knees[f], ankles[f],
                                      p->knee_max_deg, p->knee_forward, R, lift, raise, &st);
    memcpy(gen, out, sizeof(float) * (size_t) n * J3);
    free(out);
    free(HN);
    free(blk);
    if (stats) st.speed_passes = stats->speed_passes, *stats = st;
    return MDC_OK;
}
