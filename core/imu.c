/*
 * imu.c - virtual IMU synthesis: segment frames, sensor tracks, spline derivatives, output.
 *
 * Design. Unless params.raw, the joint positions first go through the derivative estimator
 * (smooth.h mdc_smooth_fir_zero_phase at params.cutoff_hz or mdc_imu_auto_cutoff): captured
 * motion carries jitter that a second derivative would amplify by (2 pi f)^2, and frames and
 * tracks built from one smoothed skeleton keep the gyroscope consistent with the
 * accelerometer. Then synthesis runs in three passes over the whole motion (never per
 * window, so the derivatives are continuous across transition seams):
 *   1. At every motion frame, each sensor's segment frame R_seg is built from joint
 *      positions (frame definitions below and in docs/IMU.md), its world position
 *      p = joint + R_seg offset, and its orientation R = R_seg mount as a unit quaternion,
 *      sign-continued frame to frame.
 *   2. One quintic spline (spline.h) is fitted through the 3 position and 4 quaternion
 *      channels of every sensor. The spline is evaluated at the sensor's own rate, with
 *      analytic first and second derivatives: a = p'', and the body rate from the
 *      quaternion, w_body = 2 Im(conj(q) q') / |q|^2, which is exact for the normalised
 *      spline q/|q| (the scalar factor drops out), as IMUSim does with quaternion splines.
 *   3. Ideal readings (specific force R^T (a - g), w_body, R^T B) go through the hardware
 *      model (imu_hw.c), each sensor and axis group on its own noise streams.
 * Frames are computed at the motion rate, not the sensor rate, so the sensor rate changes
 * nothing but the sampling of the same smooth curves.
 *
 * Segment frames. Every frame is right-handed with z = x cross y, and in a neutral standing
 * pose (facing +Z, arms hanging) is close to the world frame: x left, y up, z forward.
 * Trunk and head segments take y along the bone (upward) and x from the hip or shoulder
 * line; clavicles take x along the bone (to the left) and y from the spine. Limb segments
 * take y along the bone towards the body and x from the limb's hinge axis (elbow or knee
 * flexion axis: the normal of the plane of its two bones). The hinge is undefined when the
 * limb is straight, so x is blended, by the smoothstep of the bend's sine between 0.05 and
 * 0.25 (3 to 15 degrees), towards the previous frame's x axis (parallel transport: the
 * Gram-Schmidt step re-orthogonalises it against the new bone), and the hinge's sign is kept
 * continuous with that axis, so neither a straightening elbow nor a slight hyperextension
 * flips the frame. The first frame of a straight limb uses its parent's frame (chest for the
 * arms, pelvis for the legs) swung by the shortest arc onto the bone. Known limit: 17-joint
 * positions carry no bone twist, so twist about a straight limb is held, not observed.
 */
#include "imu.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "skeleton.h"
#include "smooth.h"
#include "spline.h"

/* ---------------------------------------------------------------- small vector helpers */

static void v_sub(double *r, const double *a, const double *b) {
    r[0] = a[0] - b[0], r[1] = a[1] - b[1], r[2] = a[2] - b[2];
}
static double v_dot(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void v_cross(double *r, const double *a, const double *b) {
    double t[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    r[0] = t[0], r[1] = t[1], r[2] = t[2];
}
static double v_norm(const double *a) {
    return sqrt(v_dot(a, a));
}
/* Normalises in place; returns the old length (0 leaves a untouched). */
static double v_unit(double *a) {
    double n = v_norm(a);
    if (n > 0) a[0] /= n, a[1] /= n, a[2] /= n;
    return n;
}

/* ---------------------------------------------------------------- segments */

enum seg_kind { SK_AXIAL, SK_CLAVICLE, SK_LIMB_UPPER, SK_LIMB_LOWER };

typedef struct segdef {
    const char *name;
    int kind;
    int a, b, c;       /* axial/clavicle: bone a -> b; limbs: the chain a -> b -> c */
    int ra, rb;        /* reference line ra -> rb (axial: x; clavicle: y) */
    int ra2, rb2;      /* optional second reference line added to the first (-1: none) */
    double hinge_sign; /* limbs: x = sign * (b - a) x (c - b) / |..| */
    int parent;        /* limbs: segment whose frame seeds a straight first frame */
} segdef_t;

#define J(x) MDC_J_##x
static const segdef_t segs[MDC_SEG_COUNT] = {
    [MDC_SEG_PELVIS] = {"pelvis", SK_AXIAL, J(PELVIS), J(SPINE), -1, J(R_HIP), J(L_HIP), -1, -1, 0,
                        -1},
    [MDC_SEG_LOWER_BACK] = {"lower_back", SK_AXIAL, J(PELVIS), J(SPINE), -1, J(R_HIP), J(L_HIP),
                            J(R_SHOULDER), J(L_SHOULDER), 0, -1},
    [MDC_SEG_CHEST] = {"chest", SK_AXIAL, J(SPINE), J(THORAX), -1, J(R_SHOULDER), J(L_SHOULDER), -1,
                       -1, 0, -1},
    [MDC_SEG_NECK] = {"neck", SK_AXIAL, J(THORAX), J(NECK), -1, J(R_SHOULDER), J(L_SHOULDER), -1,
                      -1, 0, -1},
    [MDC_SEG_HEAD] = {"head", SK_AXIAL, J(NECK), J(HEAD), -1, J(R_SHOULDER), J(L_SHOULDER), -1, -1,
                      0, -1},
    [MDC_SEG_L_CLAVICLE] = {"l_clavicle", SK_CLAVICLE, J(THORAX), J(L_SHOULDER), -1, J(SPINE),
                            J(THORAX), -1, -1, 0, -1},
    [MDC_SEG_L_UPPER_ARM] = {"l_upper_arm", SK_LIMB_UPPER, J(L_SHOULDER), J(L_ELBOW), J(L_WRIST),
                             -1, -1, -1, -1, -1.0, MDC_SEG_CHEST},
    [MDC_SEG_L_FOREARM] = {"l_forearm", SK_LIMB_LOWER, J(L_SHOULDER), J(L_ELBOW), J(L_WRIST), -1,
                           -1, -1, -1, -1.0, MDC_SEG_CHEST},
    /* right clavicle: bone thorax -> r_shoulder points right, so it is reversed to keep x left */
    [MDC_SEG_R_CLAVICLE] = {"r_clavicle", SK_CLAVICLE, J(R_SHOULDER), J(THORAX), -1, J(SPINE),
                            J(THORAX), -1, -1, 0, -1},
    [MDC_SEG_R_UPPER_ARM] = {"r_upper_arm", SK_LIMB_UPPER, J(R_SHOULDER), J(R_ELBOW), J(R_WRIST),
                             -1, -1, -1, -1, -1.0, MDC_SEG_CHEST},
    [MDC_SEG_R_FOREARM] = {"r_forearm", SK_LIMB_LOWER, J(R_SHOULDER), J(R_ELBOW), J(R_WRIST), -1,
                           -1, -1, -1, -1.0, MDC_SEG_CHEST},
    [MDC_SEG_L_THIGH] = {"l_thigh", SK_LIMB_UPPER, J(L_HIP), J(L_KNEE), J(L_ANKLE), -1, -1, -1, -1,
                         1.0, MDC_SEG_PELVIS},
    [MDC_SEG_L_SHANK] = {"l_shank", SK_LIMB_LOWER, J(L_HIP), J(L_KNEE), J(L_ANKLE), -1, -1, -1, -1,
                         1.0, MDC_SEG_PELVIS},
    [MDC_SEG_R_THIGH] = {"r_thigh", SK_LIMB_UPPER, J(R_HIP), J(R_KNEE), J(R_ANKLE), -1, -1, -1, -1,
                         1.0, MDC_SEG_PELVIS},
    [MDC_SEG_R_SHANK] = {"r_shank", SK_LIMB_LOWER, J(R_HIP), J(R_KNEE), J(R_ANKLE), -1, -1, -1, -1,
                         1.0, MDC_SEG_PELVIS},
};

static const int default_seg[MDC_H36M_JOINTS] = {
    [J(PELVIS)] = MDC_SEG_PELVIS,
    [J(R_HIP)] = MDC_SEG_PELVIS,
    [J(R_KNEE)] = MDC_SEG_R_THIGH,
    [J(R_ANKLE)] = MDC_SEG_R_SHANK,
    [J(L_HIP)] = MDC_SEG_PELVIS,
    [J(L_KNEE)] = MDC_SEG_L_THIGH,
    [J(L_ANKLE)] = MDC_SEG_L_SHANK,
    [J(SPINE)] = MDC_SEG_LOWER_BACK,
    [J(THORAX)] = MDC_SEG_CHEST,
    [J(NECK)] = MDC_SEG_NECK,
    [J(HEAD)] = MDC_SEG_HEAD,
    [J(L_SHOULDER)] = MDC_SEG_L_CLAVICLE,
    [J(L_ELBOW)] = MDC_SEG_L_UPPER_ARM,
    [J(L_WRIST)] = MDC_SEG_L_FOREARM,
    [J(R_SHOULDER)] = MDC_SEG_R_CLAVICLE,
    [J(R_ELBOW)] = MDC_SEG_R_UPPER_ARM,
    [J(R_WRIST)] = MDC_SEG_R_FOREARM,
};
#undef J

const char *mdc_imu_segment_name(int seg) {
    return seg >= 0 && seg < MDC_SEG_COUNT ? segs[seg].name : NULL;
}

int mdc_imu_segment_index(const char *name) {
    if (!name) return -1;
    for (int i = 0; i < MDC_SEG_COUNT; i++)
        if (strcmp(name, segs[i].name) == 0) return i;
    return -1;
}

int mdc_imu_default_segment(int joint) {
    return joint >= 0 && joint < MDC_H36M_JOINTS ? default_seg[joint] : -1;
}

/* Bend weights: below sin = 0.05 the hinge is ignored, above 0.25 it alone sets x. */
#define HINGE_S0 0.05
#define HINGE_S1 0.25

/* Frame state carried from one motion frame to the next. */
typedef struct frame_state {
    int valid;
    double R[3][3]; /* R[i][k]: component i of axis k (columns x, y, z) */
} frame_state_t;

/* From a primary axis and a reference: primary is y (prim_is_y) or x; the other of x/y is
 * the reference made orthogonal; z = x cross y. Returns 0 when degenerate. */
static int frame_from(double R[3][3], const double *prim, const double *ref, int prim_is_y) {
    double p[3] = {prim[0], prim[1], prim[2]}, r[3] = {ref[0], ref[1], ref[2]};
    if (v_unit(p) < 1e-9) return 0;
    double d = v_dot(r, p);
    for (int i = 0; i < 3; i++) r[i] -= d * p[i];
    if (v_unit(r) < 1e-9) return 0;
    const double *x = prim_is_y ? r : p, *y = prim_is_y ? p : r;
    double z[3];
    v_cross(z, x, y);
    for (int i = 0; i < 3; i++) R[i][0] = x[i], R[i][1] = y[i], R[i][2] = z[i];
    return 1;
}

static const double *jp(const double *P, int j) {
    return P + j * 3;
}

/* Stateless frame of an axial segment (used directly and as a limb's parent). */
static int axial_frame(const segdef_t *sd, const double *P, double R[3][3]) {
    double y[3], x[3];
    v_sub(y, jp(P, sd->b), jp(P, sd->a));
    v_sub(x, jp(P, sd->rb), jp(P, sd->ra));
    if (sd->ra2 >= 0) {
        double x2[3];
        v_sub(x2, jp(P, sd->rb2), jp(P, sd->ra2));
        /* both lines as unit vectors, so a wide pelvis does not outweigh the shoulders */
        v_unit(x);
        v_unit(x2);
        for (int i = 0; i < 3; i++) x[i] += x2[i];
    }
    return frame_from(R, y, x, 1);
}

/* Rotates v by the shortest arc taking unit a to unit b (v itself when a ~ -b). */
static void swing(double *out, const double *v, const double *a, const double *b) {
    double k[3], c = v_dot(a, b);
    v_cross(k, a, b);
    if (c < -0.999) {
        out[0] = v[0], out[1] = v[1], out[2] = v[2];
        return;
    }
    double kv[3], kkv[3];
    v_cross(kv, k, v);
    v_cross(kkv, k, kv);
    for (int i = 0; i < 3; i++) out[i] = v[i] + kv[i] + kkv[i] / (1.0 + c);
}

static double smoothstep(double t) {
    if (t <= 0) return 0;
    if (t >= 1) return 1;
    return t * t * (3 - 2 * t);
}

/* The frame of segment `seg` at one motion frame, continuing st. P is (17, 3). */
static void segment_frame(int seg, const double *P, frame_state_t *st) {
    const segdef_t *sd = &segs[seg];
    double R[3][3];
    int ok = 0;
    if (sd->kind == SK_AXIAL) {
        ok = axial_frame(sd, P, R);
    } else if (sd->kind == SK_CLAVICLE) {
        double x[3], y[3];
        v_sub(x, jp(P, sd->b), jp(P, sd->a));
        v_sub(y, jp(P, sd->rb), jp(P, sd->ra));
        ok = frame_from(R, x, y, 0);
    } else {
        double u[3], v[3], h[3], y[3];
        v_sub(u, jp(P, sd->b), jp(P, sd->a)); /* upper bone, proximal -> distal */
        v_sub(v, jp(P, sd->c), jp(P, sd->b)); /* lower bone */
        if (sd->kind == SK_LIMB_UPPER)
            y[0] = -u[0], y[1] = -u[1], y[2] = -u[2];
        else
            y[0] = -v[0], y[1] = -v[1], y[2] = -v[2];
        double lu = v_norm(u), lv = v_norm(v), yl = v_norm(y);
        v_cross(h, u, v);
        double hn = v_norm(h);
        double sine = lu > 0 && lv > 0 ? hn / (lu * lv) : 0.0;
        double w = smoothstep((sine - HINGE_S0) / (HINGE_S1 - HINGE_S0));
        double fb[3]; /* fallback reference: previous x, or the parent's swung x */
        if (st->valid) {
            for (int i = 0; i < 3; i++) fb[i] = st->R[i][0];
        } else {
            double Rp[3][3], yp[3], xp[3], yu[3] = {y[0], y[1], y[2]};
            v_unit(yu);
            if (axial_frame(&segs[sd->parent], P, Rp)) {
                for (int i = 0; i < 3; i++) yp[i] = Rp[i][1], xp[i] = Rp[i][0];
                swing(fb, xp, yp, yu);
            } else {
                fb[0] = 1, fb[1] = 0, fb[2] = 0;
            }
        }
        double ref[3];
        if (w > 0 && hn > 0) {
            double xh[3] = {sd->hinge_sign * h[0] / hn, sd->hinge_sign * h[1] / hn,
                            sd->hinge_sign * h[2] / hn};
            if (st->valid && v_dot(xh, fb) < 0) xh[0] = -xh[0], xh[1] = -xh[1], xh[2] = -xh[2];
            for (int i = 0; i < 3; i++) ref[i] = w * xh[i] + (1 - w) * fb[i];
        } else {
            for (int i = 0; i < 3; i++) ref[i] = fb[i];
        }
        ok = yl > 0 && frame_from(R, y, ref, 1);
        if (!ok && yl > 0) ok = frame_from(R, y, fb, 1);
    }
    if (ok) {
        memcpy(st->R, R, sizeof R);
        st->valid = 1;
    } else if (!st->valid) { /* a collapsed bone on the first frame: world axes */
        memset(st->R, 0, sizeof st->R);
        st->R[0][0] = st->R[1][1] = st->R[2][2] = 1.0;
        st->valid = 1;
    } /* else keep the previous frame: a collapsed bone has no direction of its own */
}

/* A limb that starts (nearly) straight has no hinge axis at frame 0, and the parent's frame
 * swung onto the bone need not match the axis it takes once it bends: blending from the one
 * to the other would show as a burst of twist rate at the start of the clip that the same
 * motion cut later does not have. So the first frame's state comes from the first clearly
 * bent frame within WARM_S seconds, carried back to frame 0 by the same parallel transport
 * (frames run backwards). Bounded look-ahead keeps synth local: a frame's orientation never
 * depends on motion more than WARM_S ahead (the daemon streams growing compositions). */
#define WARM_S 1.0
static void warm_start(int seg, const double *P, int nf, double rate, frame_state_t *st) {
    const segdef_t *sd = &segs[seg];
    if (sd->kind != SK_LIMB_UPPER && sd->kind != SK_LIMB_LOWER) return;
    int look = (int) (WARM_S * rate), fstar = -1;
    for (int f = 0; f < nf && f <= look; f++) {
        const double *Pf = P + (size_t) f * MDC_H36M_JOINTS * 3;
        double u[3], v[3], h[3];
        v_sub(u, jp(Pf, sd->b), jp(Pf, sd->a));
        v_sub(v, jp(Pf, sd->c), jp(Pf, sd->b));
        v_cross(h, u, v);
        double lu = v_norm(u), lv = v_norm(v);
        if (lu > 0 && lv > 0 && v_norm(h) / (lu * lv) >= HINGE_S1) {
            fstar = f;
            break;
        }
    }
    if (fstar == 0) return; /* bent at once: the hinge decides */
    /* No clearly bent frame within WARM_S: the limb is straight or only partly bent (hinge
     * weight 0 < w < 1). A partly bent limb's reference relaxes from the first guess towards
     * the hinge by (1 - w) per frame, which read as a burst of twist rate over the first
     * frames (up to 9.5 rad/s at an ankle in the first 100 ms); running the whole look-ahead
     * backwards first lets that relaxation happen before frame 0. */
    if (fstar < 0) fstar = nf - 1 < look ? nf - 1 : look;
    for (int f = fstar; f >= 0; f--) segment_frame(seg, P + (size_t) f * MDC_H36M_JOINTS * 3, st);
}

/* ---------------------------------------------------------------- rotations */

static void quat_from_matrix(double q[4], double R[3][3]) {
    double tr = R[0][0] + R[1][1] + R[2][2];
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        q[0] = 0.25 * s;
        q[1] = (R[2][1] - R[1][2]) / s;
        q[2] = (R[0][2] - R[2][0]) / s;
        q[3] = (R[1][0] - R[0][1]) / s;
    } else if (R[0][0] > R[1][1] && R[0][0] > R[2][2]) {
        double s = sqrt(1.0 + R[0][0] - R[1][1] - R[2][2]) * 2;
        q[0] = (R[2][1] - R[1][2]) / s;
        q[1] = 0.25 * s;
        q[2] = (R[0][1] + R[1][0]) / s;
        q[3] = (R[0][2] + R[2][0]) / s;
    } else if (R[1][1] > R[2][2]) {
        double s = sqrt(1.0 + R[1][1] - R[0][0] - R[2][2]) * 2;
        q[0] = (R[0][2] - R[2][0]) / s;
        q[1] = (R[0][1] + R[1][0]) / s;
        q[2] = 0.25 * s;
        q[3] = (R[1][2] + R[2][1]) / s;
    } else {
        double s = sqrt(1.0 + R[2][2] - R[0][0] - R[1][1]) * 2;
        q[0] = (R[1][0] - R[0][1]) / s;
        q[1] = (R[0][2] + R[2][0]) / s;
        q[2] = (R[1][2] + R[2][1]) / s;
        q[3] = 0.25 * s;
    }
}

/* R from a (not necessarily unit) quaternion, normalising it. */
static void matrix_from_quat(double R[3][3], const double *qin) {
    double n = sqrt(qin[0] * qin[0] + qin[1] * qin[1] + qin[2] * qin[2] + qin[3] * qin[3]);
    double w = qin[0] / n, x = qin[1] / n, y = qin[2] / n, z = qin[3] / n;
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - w * z), R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y), R[2][1] = 2 * (y * z + w * x), R[2][2] = 1 - 2 * (x * x + y * y);
}

static void mat_mul(double C[3][3], double A[3][3], const double B[3][3]) {
    double T[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
    memcpy(C, T, sizeof T);
}

static void euler_xyz_deg(double R[3][3], const double *deg) {
    double a = deg[0] * M_PI / 180, b = deg[1] * M_PI / 180, c = deg[2] * M_PI / 180;
    double X[3][3] = {{1, 0, 0}, {0, cos(a), -sin(a)}, {0, sin(a), cos(a)}};
    double Y[3][3] = {{cos(b), 0, sin(b)}, {0, 1, 0}, {-sin(b), 0, cos(b)}};
    double Z[3][3] = {{cos(c), -sin(c), 0}, {sin(c), cos(c), 0}, {0, 0, 1}};
    mat_mul(R, X, (const double(*)[3]) Y);
    mat_mul(R, R, (const double(*)[3]) Z);
}

/* ---------------------------------------------------------------- sensor specs */

int mdc_imu_sensor_init(mdc_imu_sensor_t *s, int joint, mdc_error_t *err) {
    memset(s, 0, sizeof *s);
    if (joint < 0 || joint >= MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_EINVAL, "imu sensor: joint index %d out of range", joint);
    snprintf(s->name, sizeof s->name, "%s", mdc_h36m_names[joint]);
    s->joint = joint;
    s->segment = default_seg[joint];
    s->mount[0][0] = s->mount[1][1] = s->mount[2][2] = 1.0;
    return mdc_imu_hw_preset("ideal", &s->hw, err);
}

static int parse_doubles(const char *v, double *out, int n) {
    const char *p = v;
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        out[i] = strtod(p, &end);
        if (end == p || errno || !isfinite(out[i])) return -1;
        p = end;
        if (i < n - 1) {
            if (*p != ',') return -1;
            p++;
        }
    }
    return *p ? -1 : 0;
}

int mdc_imu_sensor_parse(const char *spec, mdc_imu_sensor_t *s, mdc_error_t *err) {
    char buf[256];
    if (!spec || !*spec) return mdc_error_set(err, MDC_EINVAL, "imu sensor: empty spec");
    if (strlen(spec) >= sizeof buf)
        return mdc_error_set(err, MDC_EINVAL, "imu sensor '%.40s...': spec too long", spec);
    snprintf(buf, sizeof buf, "%s", spec);
    char *rest = strchr(buf, '@');
    if (rest) *rest++ = '\0';
    char *preset = strchr(buf, ':');
    if (preset) *preset++ = '\0';
    int joint = mdc_h36m_joint_index(buf);
    if (joint < 0)
        return mdc_error_set(err, MDC_EINVAL,
                             "imu sensor '%s': unknown joint '%s' (use a 17-joint name such "
                             "as l_wrist, r_ankle, head, pelvis)",
                             spec, buf);
    int rc = mdc_imu_sensor_init(s, joint, err);
    if (rc < 0) return rc;
    if (preset) {
        rc = mdc_imu_hw_preset(preset, &s->hw, err);
        if (rc < 0) return mdc_error_prefix(err, rc, "imu sensor '%s'", spec);
    }
    double acc_range = 0, gyro_range = 0;
    while (rest && *rest) {
        char *next = strchr(rest, '@');
        if (next) *next++ = '\0';
        char *val = strchr(rest, '=');
        if (!val)
            return mdc_error_set(err, MDC_EINVAL, "imu sensor '%s': expected key=value, got '%s'",
                                 spec, rest);
        *val++ = '\0';
        double v[3];
        if (strcmp(rest, "offset") == 0) {
            if (parse_doubles(val, v, 3) < 0 || fabs(v[0]) > 2 || fabs(v[1]) > 2 || fabs(v[2]) > 2)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': offset wants x,y,z in metres (|.| <= 2), "
                                     "got '%s'",
                                     spec, val);
            memcpy(s->offset, v, sizeof v);
        } else if (strcmp(rest, "rot") == 0) {
            if (parse_doubles(val, v, 3) < 0)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': rot wants ax,ay,az in degrees, got '%s'",
                                     spec, val);
            euler_xyz_deg(s->mount, v);
        } else if (strcmp(rest, "seg") == 0) {
            int seg = mdc_imu_segment_index(val);
            if (seg < 0)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': unknown segment '%s' (pelvis, lower_back, "
                                     "chest, neck, head, l_/r_clavicle, l_/r_upper_arm, "
                                     "l_/r_forearm, l_/r_thigh, l_/r_shank)",
                                     spec, val);
            s->segment = seg;
        } else if (strcmp(rest, "name") == 0) {
            size_t len = strlen(val);
            int okname = len > 0 && len < MDC_IMU_NAME_MAX;
            for (size_t i = 0; okname && i < len; i++)
                okname = (val[i] >= 'a' && val[i] <= 'z') || (val[i] >= 'A' && val[i] <= 'Z') ||
                         (val[i] >= '0' && val[i] <= '9') || val[i] == '_' || val[i] == '-';
            if (!okname)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': name wants 1-%d letters, digits, '_' or "
                                     "'-', got '%s'",
                                     spec, MDC_IMU_NAME_MAX - 1, val);
            snprintf(s->name, sizeof s->name, "%s", val);
        } else if (strcmp(rest, "temp") == 0) {
            if (parse_doubles(val, v, 1) < 0 || v[0] < -60 || v[0] > 150)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': temp wants degC in [-60, 150], got '%s'",
                                     spec, val);
            s->hw.temperature = v[0];
        } else if (strcmp(rest, "acc_range") == 0) {
            if (parse_doubles(val, v, 1) < 0 || !(v[0] > 0) || v[0] > 1000)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': acc_range wants g in (0, 1000], got '%s'",
                                     spec, val);
            acc_range = v[0];
        } else if (strcmp(rest, "gyro_range") == 0) {
            if (parse_doubles(val, v, 1) < 0 || !(v[0] > 0) || v[0] > 1e5)
                return mdc_error_set(err, MDC_EINVAL,
                                     "imu sensor '%s': gyro_range wants deg/s in (0, 1e5], got "
                                     "'%s'",
                                     spec, val);
            gyro_range = v[0];
        } else {
            return mdc_error_set(err, MDC_EINVAL,
                                 "imu sensor '%s': unknown key '%s' (offset, rot, seg, name, "
                                 "temp, acc_range, gyro_range)",
                                 spec, rest);
        }
        rest = next;
    }
    mdc_imu_hw_set_range(&s->hw, acc_range, gyro_range);
    return MDC_OK;
}

/* ---------------------------------------------------------------- synthesis */

mdc_imu_params_t mdc_imu_default_params(void) {
    mdc_imu_params_t p;
    memset(&p, 0, sizeof p);
    p.seed = 0;
    /* A mid-latitude field (about Japan or central Europe): 30 uT horizontal towards +Z
     * ("north" by our convention), 36 uT down; 46.9 uT total, 50 degrees dip. */
    p.mag_field[0] = 0.0;
    p.mag_field[1] = -36.0;
    p.mag_field[2] = 30.0;
    return p;
}

void mdc_imu_output_close(mdc_imu_output_t *out) {
    if (!out) return;
    free(out->data);
    free(out->quat);
    free(out->names);
    free(out->presets);
    memset(out, 0, sizeof *out);
}

double mdc_imu_auto_cutoff(double motion_rate) {
    double c = motion_rate / 3.0;
    return c < MDC_IMU_HUMAN_BAND_HZ ? c : MDC_IMU_HUMAN_BAND_HZ;
}

int mdc_imu_min_frames(const mdc_imu_params_t *p, double motion_rate) {
    if (p->raw) return MDC_SPLINE_MIN_SAMPLES;
    double fc = p->cutoff_hz > 0 ? p->cutoff_hz : mdc_imu_auto_cutoff(motion_rate);
    int h = mdc_smooth_fir_half_width(motion_rate, fc);
    if (h == 0) return 0;
    return h + 1 > MDC_SPLINE_MIN_SAMPLES ? h + 1 : MDC_SPLINE_MIN_SAMPLES;
}

#define TRACK 7 /* channels per sensor in the spline: position xyz, quaternion wxyz */

int mdc_imu_synth(const mdc_motion_t *m, const mdc_imu_sensor_t *sensors, int n, double rate,
                  const mdc_imu_params_t *params, mdc_imu_output_t *out, mdc_error_t *err) {
    memset(out, 0, sizeof *out);
    mdc_imu_params_t defaults = mdc_imu_default_params();
    const mdc_imu_params_t *p = params ? params : &defaults;
    if (!m || !m->pos) return mdc_error_set(err, MDC_EINVAL, "imu: no motion");
    if (m->n_joints != MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_EINVAL,
                             "imu: motion has %d joints, the sensor model needs "
                             "the 17-joint layout",
                             m->n_joints);
    if (m->n_frames < MDC_SPLINE_MIN_SAMPLES)
        return mdc_error_set(err, MDC_EINVAL, "imu: motion has %d frames, need at least %d",
                             m->n_frames, MDC_SPLINE_MIN_SAMPLES);
    if (!(m->rate > 0) || !isfinite(m->rate))
        return mdc_error_set(err, MDC_EINVAL, "imu: motion rate %g is not positive", m->rate);
    if (!(rate > 0) || rate > 1e5)
        return mdc_error_set(err, MDC_EINVAL, "imu: sensor rate %g Hz not in (0, 100000]", rate);
    if (n < 1 || !sensors) return mdc_error_set(err, MDC_EINVAL, "imu: no sensors");
    for (int i = 0; i < n; i++)
        if (sensors[i].joint < 0 || sensors[i].joint >= MDC_H36M_JOINTS || sensors[i].segment < 0 ||
            sensors[i].segment >= MDC_SEG_COUNT)
            return mdc_error_set(err, MDC_EINVAL, "imu: sensor %d has joint %d, segment %d", i,
                                 sensors[i].joint, sensors[i].segment);
    double fc = p->raw ? 0.0 : p->cutoff_hz > 0 ? p->cutoff_hz : mdc_imu_auto_cutoff(m->rate);
    if (!p->raw && !(fc > 0 && fc < 0.5 * m->rate))
        return mdc_error_set(err, MDC_EINVAL,
                             "imu: estimator cut-off %g Hz must be above 0 and below half the "
                             "motion's frame rate (%g Hz at %g Hz)",
                             p->cutoff_hz, 0.5 * m->rate, m->rate);
    if (m->n_frames < mdc_imu_min_frames(p, m->rate))
        return mdc_error_set(err, MDC_EINVAL,
                             "imu: motion has %d frames (%.3g s); the derivative estimator at "
                             "%g Hz needs at least %d frames at %g Hz (raise the cut-off or "
                             "use the raw derivatives)",
                             m->n_frames, m->n_frames / m->rate, fc, mdc_imu_min_frames(p, m->rate),
                             m->rate);
    const mdc_imu_band_t *b = &p->band;
    if (b->n_coef < 0 ||
        (b->n_coef > 0 &&
         (b->n_window < b->n_coef || b->gen_first < 0 || b->gen_count < 0 || b->motion_rate < 0 ||
          b->gen_first + b->gen_count > m->n_frames || b->gen_first >= m->n_frames)))
        return mdc_error_set(err, MDC_EINVAL,
                             "imu: band K=%d W=%d with generated frames [%d, +%d) does not fit "
                             "1 <= K <= W and a %d-frame motion",
                             b->n_coef, b->n_window, b->gen_first, b->gen_count, m->n_frames);
    int nf = m->n_frames, nj = MDC_H36M_JOINTS;
    size_t npos = (size_t) nf * nj * 3;
    for (size_t i = 0; i < npos; i++)
        if (!isfinite(m->pos[i]))
            return mdc_error_set(err, MDC_ENUMERIC, "imu: frame %zu joint %s is not finite",
                                 i / (nj * 3), mdc_h36m_names[(i / 3) % nj]);

    int rc = MDC_OK;
    double *P = malloc(sizeof(double) * npos);
    double *Y = malloc(sizeof(double) * (size_t) nf * TRACK * n);
    int ns = (int) floor((nf - 1) * rate / m->rate + 1e-9) + 1;
    double *ideal = malloc(sizeof(double) * (size_t) ns * 9 * n); /* (n, ns, acc/gyro/mag) */
    double *tmp_in = malloc(sizeof(double) * (size_t) ns * 3 * 2);
    mdc_spline_t sp = {0};
    out->data = calloc((size_t) n * ns * MDC_IMU_CHANNELS, sizeof(float));
    out->quat = calloc((size_t) n * ns * 4, sizeof(float));
    out->names = calloc((size_t) n, sizeof *out->names);
    out->presets = calloc((size_t) n, sizeof *out->presets);
    if (!P || !Y || !ideal || !tmp_in || !out->data || !out->quat || !out->names || !out->presets) {
        rc =
            mdc_error_set(err, MDC_ENOMEM, "imu: out of memory for %d sensors x %d samples", n, ns);
        goto done;
    }
    out->n_sensors = n; /* mdc_imu_at needs the shape from here on */
    out->n_samples = ns;
    for (size_t i = 0; i < npos; i++) P[i] = m->pos[i];
    if (fc > 0) {
        rc = mdc_smooth_fir_zero_phase(P, nf, nj * 3, m->rate, fc, err);
        if (rc < 0) goto done;
    }

    /* Pass 1: per-frame sensor position and orientation. */
    for (int s = 0; s < n; s++) {
        const mdc_imu_sensor_t *se = &sensors[s];
        frame_state_t st = {0};
        double qprev[4] = {1, 0, 0, 0};
        warm_start(se->segment, P, nf, m->rate, &st);
        for (int f = 0; f < nf; f++) {
            const double *Pf = P + (size_t) f * nj * 3;
            segment_frame(se->segment, Pf, &st);
            double *y = Y + ((size_t) f * n + s) * TRACK;
            const double *pj = Pf + se->joint * 3;
            for (int i = 0; i < 3; i++)
                y[i] = pj[i] + st.R[i][0] * se->offset[0] + st.R[i][1] * se->offset[1] +
                       st.R[i][2] * se->offset[2];
            double Rs[3][3], q[4];
            mat_mul(Rs, st.R, se->mount);
            quat_from_matrix(q, Rs);
            if (f > 0 && q[0] * qprev[0] + q[1] * qprev[1] + q[2] * qprev[2] + q[3] * qprev[3] < 0)
                for (int i = 0; i < 4; i++) q[i] = -q[i];
            memcpy(qprev, q, sizeof q);
            memcpy(y + 3, q, sizeof q);
        }
    }

    /* Pass 2: one spline through every track, sampled at the sensor rate. */
    rc = mdc_spline_fit(&sp, Y, nf, TRACK * n, 0.0, 1.0 / m->rate, err);
    if (rc < 0) goto done;
    const double gw[3] = {0.0, -MDC_IMU_GRAVITY, 0.0};
    double tmax = (nf - 1) / m->rate;
    size_t nc = (size_t) TRACK * n;
    double *ev = malloc(sizeof(double) * 3 * nc);
    if (!ev) {
        rc = mdc_error_set(err, MDC_ENOMEM, "imu: out of memory");
        goto done;
    }
    for (int k = 0; k < ns; k++) {
        double t = k / rate;
        if (t > tmax) t = tmax;
        mdc_spline_eval(&sp, t, 2, ev);
        for (int s = 0; s < n; s++) {
            const double *q = ev + (size_t) s * TRACK + 3;
            const double *qd = ev + nc + (size_t) s * TRACK + 3;
            const double *acc = ev + 2 * nc + (size_t) s * TRACK;
            double R[3][3];
            matrix_from_quat(R, q);
            double *id = ideal + ((size_t) s * ns + k) * 9;
            double sf[3] = {acc[0] - gw[0], acc[1] - gw[1], acc[2] - gw[2]};
            for (int i = 0; i < 3; i++) /* R^T (a - g) */
                id[i] = R[0][i] * sf[0] + R[1][i] * sf[1] + R[2][i] * sf[2];
            /* w_body = 2 Im(conj(q) q') / |q|^2 = 2 (w v' - w' v - v x v') / |q|^2 */
            double qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
            double vxv[3];
            v_cross(vxv, q + 1, qd + 1);
            for (int i = 0; i < 3; i++)
                id[3 + i] = 2.0 * (q[0] * qd[1 + i] - qd[0] * q[1 + i] - vxv[i]) / qq;
            for (int i = 0; i < 3; i++)
                id[6 + i] = p->magnetometer
                                ? R[0][i] * p->mag_field[0] + R[1][i] * p->mag_field[1] +
                                      R[2][i] * p->mag_field[2]
                                : 0.0;
            float *oq = out->quat + ((size_t) s * ns + k) * 4;
            double qn = sqrt(qq);
            for (int i = 0; i < 4; i++) oq[i] = (float) (q[i] / qn);
        }
    }
    free(ev);

    /* Pass 3: hardware model per sensor and axis group. */
    double *gin = tmp_in, *gout = tmp_in + (size_t) ns * 3;
    for (int s = 0; s < n; s++) {
        const mdc_imu_hw_t *hw = &sensors[s].hw;
        const double *base = ideal + (size_t) s * ns * 9;
        double *acc_ideal = malloc(sizeof(double) * (size_t) ns * 3);
        if (!acc_ideal) {
            rc = mdc_error_set(err, MDC_ENOMEM, "imu: out of memory");
            goto done;
        }
        for (int g = 0; g < 3; g++) {
            if (g == 2 && !p->magnetometer) break;
            const mdc_imu_axis_params_t *ap = g == 0 ? &hw->accel : g == 1 ? &hw->gyro : &hw->mag;
            for (int k = 0; k < ns; k++)
                for (int i = 0; i < 3; i++)
                    gin[(size_t) k * 3 + i] = base[(size_t) k * 9 + g * 3 + i];
            if (g == 0) memcpy(acc_ideal, gin, sizeof(double) * ns * 3);
            rc = mdc_imu_axis_run(ap, rate, hw->temperature, p->seed, (uint64_t) s * 3 + g, gin,
                                  g == 1 ? acc_ideal : NULL, ns, gout, err);
            if (rc < 0) {
                free(acc_ideal);
                mdc_error_prefix(err, rc, "sensor %s", sensors[s].name);
                goto done;
            }
            for (int k = 0; k < ns; k++) {
                float *o = mdc_imu_at(out, s, k) + g * 3;
                const double *v = gout + (size_t) k * 3;
                if (g == 0 && p->free_accel) { /* back to the world: a = R f + g */
                    double R[3][3];
                    const float *qf = out->quat + ((size_t) s * ns + k) * 4;
                    double qd4[4] = {qf[0], qf[1], qf[2], qf[3]};
                    matrix_from_quat(R, qd4);
                    for (int i = 0; i < 3; i++)
                        o[i] = (float) (R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2] + gw[i]);
                } else {
                    for (int i = 0; i < 3; i++) o[i] = (float) v[i];
                }
            }
        }
        free(acc_ideal);
    }

    out->rate = rate;
    out->magnetometer = p->magnetometer != 0;
    out->free_accel = p->free_accel != 0;
    out->orientation = p->orientation != 0;
    out->seed = p->seed;
    out->cutoff_hz = fc;
    for (int s = 0; s < n; s++) {
        /* unique column prefixes: a repeated name gets _2, _3, ... */
        int dup = 1;
        for (int r = 0; r < s; r++)
            if (strcmp(sensors[r].name, sensors[s].name) == 0) dup++;
        if (dup > 1)
            snprintf(out->names[s], MDC_IMU_NAME_MAX, "%.24s_%d", sensors[s].name, dup % 10000);
        else
            snprintf(out->names[s], MDC_IMU_NAME_MAX, "%s", sensors[s].name);
        snprintf(out->presets[s], MDC_IMU_NAME_MAX, "%s",
                 sensors[s].hw.preset[0] ? sensors[s].hw.preset : "custom");
    }
    if (b->n_coef > 0) {
        double mr = b->motion_rate > 0 ? b->motion_rate : m->rate;
        out->band_limit_hz = (b->n_coef - 1) / (2.0 * b->n_window) * mr;
        int first = b->gen_first, count = b->gen_count > 0 ? b->gen_count : nf - first;
        out->gen_t0 = first / m->rate;
        out->gen_t1 = (first + count - 1) / m->rate;
    }

done:
    mdc_spline_close(&sp);
    free(P);
    free(Y);
    free(ideal);
    free(tmp_in);
    if (rc < 0) mdc_imu_output_close(out);
    return rc;
}

/* ---------------------------------------------------------------- CSV */

int mdc_imu_write_csv(const mdc_imu_output_t *o, const char *path, mdc_error_t *err) {
    char tmp[4096];
    /* A device or fifo is written in place: a rename over it would replace it. */
    struct stat st;
    int in_place = stat(path, &st) == 0 && !S_ISREG(st.st_mode);
    if (in_place) snprintf(tmp, sizeof tmp, "%s", path);
    else if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int) sizeof tmp)
        return mdc_error_set(err, MDC_EINVAL, "imu csv: path too long");
    FILE *f = fopen(tmp, "w");
    if (!f)
        return mdc_error_set(err, MDC_EIO, "imu csv: cannot write %s: %s", tmp, strerror(errno));
    fprintf(f, "# mdc imu: virtual IMU readings (definitions in docs/IMU.md)\n");
    fprintf(f, "# rate_hz=%.9g samples=%d sensors=%d seed=%llu accel=%s magnetometer=%d\n", o->rate,
            o->n_samples, o->n_sensors, (unsigned long long) o->seed,
            o->free_accel ? "free_world" : "specific_force_body", o->magnetometer);
    fprintf(f, "# units: time s; *_a m/s^2 (%s); *_g rad/s (body frame)%s%s\n",
            o->free_accel ? "world frame, gravity removed" : "sensor frame, R^T (a - g)",
            o->magnetometer ? "; *_m uT (sensor frame)" : "",
            o->orientation ? "; *_q unit quaternion w,x,y,z, sensor to world (+Y up)" : "");
    for (int s = 0; s < o->n_sensors; s++)
        fprintf(f, "# sensor %s preset=%s\n", o->names[s], o->presets[s]);
    if (o->cutoff_hz > 0)
        fprintf(f,
                "# estimator=fir cutoff_hz=%.4g (zero-phase low-pass of the joints before "
                "differentiation)\n",
                o->cutoff_hz);
    else
        fprintf(f, "# estimator=raw (the motion differentiated as given)\n");
    if (o->band_limit_hz > 0)
        fprintf(f,
                "# band_limit_hz=%.4g generated_s=%.4f..%.4f (content above this frequency "
                "is absent from the generated part)\n",
                o->band_limit_hz, o->gen_t0, o->gen_t1);
    else
        fprintf(f, "# band_limit_hz=unknown\n");
    fprintf(f, "time");
    static const char *ch[9] = {"ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz"};
    int nch = o->magnetometer ? 9 : 6;
    static const char *qn[4] = {"qw", "qx", "qy", "qz"};
    for (int s = 0; s < o->n_sensors; s++) {
        for (int c = 0; c < nch; c++) fprintf(f, ",%s_%s", o->names[s], ch[c]);
        if (o->orientation)
            for (int c = 0; c < 4; c++) fprintf(f, ",%s_%s", o->names[s], qn[c]);
    }
    fputc('\n', f);
    for (int k = 0; k < o->n_samples; k++) {
        fprintf(f, "%.6f", k / o->rate);
        for (int s = 0; s < o->n_sensors; s++) {
            const float *v = mdc_imu_at(o, s, k);
            for (int c = 0; c < nch; c++) fprintf(f, ",%.7g", v[c]);
            if (o->orientation) {
                const float *q = o->quat + ((size_t) s * o->n_samples + k) * 4;
                for (int c = 0; c < 4; c++) fprintf(f, ",%.7g", q[c]);
            }
        }
        fputc('\n', f);
    }
    int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        if (!in_place) remove(tmp);
        return mdc_error_set(err, MDC_EIO, "imu csv: write to %s failed", tmp);
    }
    if (!in_place && rename(tmp, path) != 0) {
        int e = errno;
        remove(tmp);
        return mdc_error_set(err, MDC_EIO, "imu csv: cannot rename to %s: %s", path, strerror(e));
    }
    return MDC_OK;
}

/* ---------------------------------------------------------------- bench */

/* A walking-like 17-joint motion: forward travel with bounce, legs and arms swinging in
 * opposite phase, elbows and knees flexing. Only used to time synth. */
void mdc_imu_bench_motion(mdc_motion_t *m) {
    static const double rest[MDC_H36M_JOINTS][3] = {
        {0, 0.95, 0},       {-0.13, 0.95, 0},   {-0.13, 0.52, 0.02}, {-0.13, 0.09, 0},
        {0.13, 0.95, 0},    {0.13, 0.52, 0.02}, {0.13, 0.09, 0},     {0, 1.18, 0},
        {0, 1.42, 0},       {0, 1.52, 0.04},    {0, 1.70, 0},        {0.18, 1.42, 0},
        {0.20, 1.14, 0},    {0.21, 0.90, 0.05}, {-0.18, 1.42, 0},    {-0.20, 1.14, 0},
        {-0.21, 0.90, 0.05}};
    for (int f = 0; f < m->n_frames; f++) {
        double t = f / m->rate, ph = 2 * M_PI * 0.9 * t;
        double P[MDC_H36M_JOINTS][3];
        memcpy(P, rest, sizeof P);
        /* limb chains rotated about the x axis through their root joint */
        static const int chains[4][3] = {{1, 2, 3}, {4, 5, 6}, {14, 15, 16}, {11, 12, 13}};
        static const double amp[4] = {0.45, -0.45, -0.35, 0.35};
        for (int c = 0; c < 4; c++) {
            const int *ch = chains[c];
            double a = amp[c] * sin(ph), bend = (c < 2 ? 0.3 : 0.5) * (1 + sin(ph + c));
            for (int k = 1; k < 3; k++) {
                double ang = a + (k == 2 ? (c < 2 ? -bend : bend) : 0);
                const double *o = P[ch[k - 1]];
                double d[3] = {rest[ch[k]][0] - rest[ch[k - 1]][0],
                               rest[ch[k]][1] - rest[ch[k - 1]][1],
                               rest[ch[k]][2] - rest[ch[k - 1]][2]};
                double cy = cos(ang), sy = sin(ang);
                P[ch[k]][0] = o[0] + d[0];
                P[ch[k]][1] = o[1] + cy * d[1] - sy * d[2];
                P[ch[k]][2] = o[2] + sy * d[1] + cy * d[2];
            }
        }
        double fwd = 1.2 * t, up = 0.03 * sin(2 * ph);
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            float *q = mdc_motion_at(m, f, j);
            q[0] = (float) P[j][0];
            q[1] = (float) (P[j][1] + up);
            q[2] = (float) (P[j][2] + fwd);
        }
    }
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double mdc_imu_bench(int n_sensors, double seconds, double motion_rate, double sensor_rate,
                     const char *preset, int reps, mdc_error_t *err) {
    static const int order[] = {MDC_J_L_WRIST, MDC_J_R_WRIST, MDC_J_L_ANKLE, MDC_J_R_ANKLE,
                                MDC_J_HEAD,    MDC_J_PELVIS,  MDC_J_L_KNEE,  MDC_J_R_KNEE,
                                MDC_J_L_ELBOW, MDC_J_R_ELBOW, MDC_J_THORAX,  MDC_J_SPINE};
    int nmax = (int) (sizeof order / sizeof order[0]);
    if (n_sensors < 1 || n_sensors > nmax || !(seconds > 0) || !(motion_rate > 0) || reps < 1)
        return mdc_error_set(err, MDC_EINVAL, "imu bench: 1..%d sensors, positive times", nmax);
    mdc_motion_t m = {.n_frames = (int) (seconds * motion_rate) + 1,
                      .n_joints = MDC_H36M_JOINTS,
                      .rate = motion_rate};
    mdc_imu_params_t p = mdc_imu_default_params();
    p.magnetometer = 1;
    int need = mdc_imu_min_frames(&p, motion_rate);
    if (m.n_frames < need) m.n_frames = need;
    m.pos = malloc(sizeof(float) * m.n_frames * MDC_H36M_JOINTS * 3);
    if (!m.pos) return mdc_error_set(err, MDC_ENOMEM, "imu bench: out of memory");
    mdc_imu_bench_motion(&m);
    mdc_imu_sensor_t s[12];
    int rc = MDC_OK;
    for (int i = 0; i < n_sensors && rc == MDC_OK; i++) {
        rc = mdc_imu_sensor_init(&s[i], order[i], err);
        if (rc == MDC_OK && preset) rc = mdc_imu_hw_preset(preset, &s[i].hw, err);
    }
    double best = INFINITY;
    for (int r = 0; r < reps && rc == MDC_OK; r++) {
        mdc_imu_output_t o;
        double t0 = now_s();
        rc = mdc_imu_synth(&m, s, n_sensors, sensor_rate, &p, &o, err);
        double dt = now_s() - t0;
        mdc_imu_output_close(&o);
        if (dt < best) best = dt;
    }
    free(m.pos);
    return rc < 0 ? rc : best;
}
