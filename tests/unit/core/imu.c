/*
 * Tests core/imu.c against analytic motions with known readings: a body at rest, a forearm
 * turning on a horizontal circle (centripetal force w^2 r and rate w, with and without a lever
 * arm), rigid rotation about each world axis, free fall, an elbow straightening through
 * hyperextension (no frame flip), mounting rotations, the band-limit report, the CSV writer,
 * spec parsing and the synthesis time. Motions are 50 Hz; sensors sample at 100 and 200 Hz.
 * Tolerances: 1e-3 m/s^2 and 1e-4 rad/s in ideal mode (the issue's), on motions near the
 * origin so float32 positions (the container's type) do not dominate the error.
 */
#include "imu.h"

#include "skeleton.h"
#include "testutil.h"

#define G  MDC_IMU_GRAVITY
#define NJ MDC_H36M_JOINTS

typedef void (*pose_fn)(double t, double P[NJ][3], const void *ud);

static mdc_motion_t make_motion(double seconds, double rate, pose_fn fn, const void *ud) {
    mdc_motion_t m = {.n_frames = (int) lround(seconds * rate) + 1, .n_joints = NJ, .rate = rate};
    m.pos = malloc(sizeof(float) * m.n_frames * NJ * 3);
    for (int f = 0; f < m.n_frames; f++) {
        double P[NJ][3];
        fn(f / rate, P, ud);
        for (int j = 0; j < NJ; j++)
            for (int i = 0; i < 3; i++) m.pos[(f * NJ + j) * 3 + i] = (float) P[j][i];
    }
    return m;
}

/* A stick figure facing +Z, pelvis at the origin, every bone axis-aligned: every segment
 * frame is exactly the world frame. */
static const double stick[NJ][3] = {
    {0, 0, 0},        {-0.12, 0, 0},    {-0.12, -0.42, 0}, {-0.12, -0.84, 0}, {0.12, 0, 0},
    {0.12, -0.42, 0}, {0.12, -0.84, 0}, {0, 0.22, 0},      {0, 0.46, 0},      {0, 0.56, 0},
    {0, 0.72, 0},     {0.17, 0.46, 0},  {0.17, 0.18, 0},   {0.17, -0.06, 0},  {-0.17, 0.46, 0},
    {-0.17, 0.18, 0}, {-0.17, -0.06, 0}};

/* The stick figure with elbows flexed 60 degrees forward and knees 30 degrees back. */
static void bent_pose(double P[NJ][3]) {
    memcpy(P, stick, sizeof stick);
    double ce = cos(M_PI / 3), se = sin(M_PI / 3), ck = cos(M_PI / 6), sk = sin(M_PI / 6);
    for (int s = 0; s < 2; s++) {
        int e = s ? MDC_J_R_ELBOW : MDC_J_L_ELBOW, w = s ? MDC_J_R_WRIST : MDC_J_L_WRIST;
        P[w][0] = P[e][0], P[w][1] = P[e][1] - 0.24 * ce, P[w][2] = P[e][2] + 0.24 * se;
        int k = s ? MDC_J_R_KNEE : MDC_J_L_KNEE, a = s ? MDC_J_R_ANKLE : MDC_J_L_ANKLE;
        P[a][0] = P[k][0], P[a][1] = P[k][1] - 0.42 * ck, P[a][2] = P[k][2] - 0.42 * sk;
    }
}

static void pose_rest(double t, double P[NJ][3], const void *ud) {
    (void) t;
    (void) ud;
    memcpy(P, stick, sizeof stick);
}

/* All 17 sensors at their default segments, ideal. */
static int all_sensors(mdc_imu_sensor_t *s) {
    for (int j = 0; j < NJ; j++)
        T_CHECK(mdc_imu_sensor_init(&s[j], j, NULL) == MDC_OK, "init %d", j);
    return NJ;
}

static void quat_to_R(const float *q, double R[3][3]) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - w * z), R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y), R[2][1] = 2 * (y * z + w * x), R[2][2] = 1 - 2 * (x * x + y * y);
}

static double worst_acc_all = 0, worst_gyr_all = 0; /* over every ideal-mode case */
static double worst_acc_end = 0, worst_gyr_end = 0; /* same, first/last motion interval */

static void note(double ea, double eg) {
    if (ea > worst_acc_all) worst_acc_all = ea;
    if (eg > worst_gyr_all) worst_gyr_all = eg;
}

/* Errors in the first and last motion-frame interval (20 ms at 50 Hz) are kept apart: there
 * the not-a-knot spline extrapolates its end quintic, which amplifies the float32 rounding
 * of the positions about 9 times more than inside (docs/IMU.md). They get their own bound. */
static int at_end(int k, int ns, double rate) {
    double t = k / rate, T = (ns - 1) / rate;
    return t < 1.0 / 50 - 1e-9 || t > T - 1.0 / 50 + 1e-9;
}
static void track(double *interior, double e, int end) {
    if (end) {
        if (e > worst_acc_end) worst_acc_end = e;
    } else if (e > *interior) {
        *interior = e;
    }
}
static void track_g(double *interior, double e, int end) {
    if (end) {
        if (e > worst_gyr_end) worst_gyr_end = e;
    } else if (e > *interior) {
        *interior = e;
    }
}

/* The analytic cases are exact motions: they run with the derivative estimator off
 * (params.raw), so what they measure is the spline and the frames, not a low-pass. The
 * estimator has its own tests (imu_est.c). */
static mdc_imu_params_t raw_params(void) {
    mdc_imu_params_t p = mdc_imu_default_params();
    p.raw = 1;
    return p;
}
static const mdc_imu_params_t *raw_ptr(void) {
    static mdc_imu_params_t p;
    p = raw_params();
    return &p;
}

/* ---------------------------------------------------------------- rest */

static void test_rest(void) {
    mdc_motion_t m = make_motion(2.0, 50.0, pose_rest, NULL);
    mdc_imu_sensor_t s[NJ];
    int n = all_sensors(s);
    mdc_imu_params_t p = raw_params();
    p.magnetometer = 1;
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, s, n, 100.0, &p, &o, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(o.n_samples == 201, "samples %d", o.n_samples);
    double ea = 0, eg = 0, em = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, i, k);
            double want[9] = {0, G, 0, 0, 0, 0, p.mag_field[0], p.mag_field[1], p.mag_field[2]};
            for (int c = 0; c < 3; c++) {
                track(&ea, fabs(v[c] - want[c]), at_end(k, o.n_samples, o.rate));
                track_g(&eg, fabs(v[3 + c]), at_end(k, o.n_samples, o.rate));
                em = fmax(em, fabs(v[6 + c] - want[6 + c]));
            }
        }
    printf("  rest, 17 sensors: worst |a - (0,g,0)| %.2e m/s^2, |w| %.2e rad/s, mag %.2e uT\n", ea,
           eg, em);
    T_CHECK(ea < 1e-3, "accel %g", ea);
    T_CHECK(eg < 1e-4, "gyro %g", eg);
    T_CHECK(em < 1e-3, "mag %g", em);
    note(ea, eg);
    mdc_imu_output_close(&o);

    /* a mounting rotation of 90 degrees about z puts the sensor's x axis up */
    mdc_imu_sensor_t r;
    T_CHECK(mdc_imu_sensor_parse("l_wrist@rot=0,0,90", &r, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_synth(&m, &r, 1, 100.0, raw_ptr(), &o, &err) == MDC_OK, "%s", err.msg);
    const float *v = mdc_imu_at(&o, 0, 50);
    printf("  rest, rot=0,0,90: a = (%.5f, %.5f, %.5f)\n", v[0], v[1], v[2]);
    T_CLOSE(v[0], G, 1e-3);
    T_CLOSE(v[1], 0.0, 1e-3);
    T_CLOSE(v[2], 0.0, 1e-3);
    mdc_imu_output_close(&o);
    free(m.pos);
}

static void pose_bent_static(double t, double P[NJ][3], const void *ud) {
    (void) t;
    (void) ud;
    bent_pose(P);
    /* tilt the whole body 0.4 rad about a skew axis so no axis is special */
    double a = 0.4, k[3] = {0.48, 0.6, 0.64}, c = cos(a), s = sin(a);
    for (int j = 0; j < NJ; j++) {
        double *v = P[j], kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        double cr[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2],
                        k[0] * v[1] - k[1] * v[0]};
        double r[3];
        for (int i = 0; i < 3; i++) r[i] = v[i] * c + cr[i] * s + k[i] * kv * (1 - c);
        memcpy(v, r, sizeof r);
    }
}

static void test_rest_tilted(void) {
    mdc_motion_t m = make_motion(2.0, 50.0, pose_bent_static, NULL);
    mdc_imu_sensor_t s[NJ];
    int n = all_sensors(s);
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, s, n, 100.0, raw_ptr(), &o, &err) == MDC_OK, "%s", err.msg);
    double ea = 0, eg = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, i, k);
            double R[3][3];
            quat_to_R(o.quat + ((size_t) i * o.n_samples + k) * 4, R);
            for (int c = 0; c < 3; c++) { /* R f must be +g up in the world */
                double fw = R[c][0] * v[0] + R[c][1] * v[1] + R[c][2] * v[2];
                track(&ea, fabs(fw - (c == 1 ? G : 0.0)), at_end(k, o.n_samples, o.rate));
                track_g(&eg, fabs(v[3 + c]), at_end(k, o.n_samples, o.rate));
            }
        }
    printf("  tilted bent pose at rest: worst |R f - (0,g,0)| %.2e, |w| %.2e\n", ea, eg);
    T_CHECK(ea < 1e-3, "accel %g", ea);
    T_CHECK(eg < 1e-4, "gyro %g", eg);
    note(ea, eg);
    mdc_imu_output_close(&o);
    free(m.pos);
}

/* ---------------------------------------------------------------- circle */

typedef struct circle {
    double r, w;
} circle_t;

/* Upper arm hanging from the shoulder; the forearm horizontal, turning about the vertical
 * through the elbow: the wrist runs on a circle of radius r at rate w. */
static void pose_circle(double t, double P[NJ][3], const void *ud) {
    const circle_t *c = ud;
    memcpy(P, stick, sizeof stick);
    double *e = P[MDC_J_L_ELBOW], *w = P[MDC_J_L_WRIST];
    w[0] = e[0] + c->r * cos(c->w * t);
    w[1] = e[1];
    w[2] = e[2] + c->r * sin(c->w * t);
}

static void check_circle(double rate) {
    circle_t c = {0.25, M_PI};
    mdc_motion_t m = make_motion(4.0, 50.0, pose_circle, &c);
    mdc_imu_sensor_t s[2];
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_sensor_parse("l_wrist", &s[0], &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_sensor_parse("l_wrist@offset=0,0.1,0@name=mid", &s[1], &err) == MDC_OK, "%s",
            err.msg);
    mdc_imu_output_t o;
    T_CHECK(mdc_imu_synth(&m, s, 2, rate, raw_ptr(), &o, &err) == MDC_OK, "%s", err.msg);
    /* forearm frame: y = elbow - wrist (radial, inwards), x = hinge (horizontal), z = up;
     * the frame turns about -Y, so w_body = (0, 0, -w); f = (0, w^2 r', g) */
    double ea = 0, eg = 0;
    for (int i = 0; i < 2; i++) {
        double rr = i == 0 ? c.r : c.r - 0.1;
        double want[6] = {0, c.w * c.w * rr, G, 0, 0, -c.w};
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, i, k);
            for (int q = 0; q < 3; q++) {
                track(&ea, fabs(v[q] - want[q]), at_end(k, o.n_samples, o.rate));
                track_g(&eg, fabs(v[3 + q] - want[3 + q]), at_end(k, o.n_samples, o.rate));
            }
        }
    }
    printf("  circle r=%.2f w=%.3f at %g Hz from 50 Hz: centripetal %.4f m/s^2; worst accel "
           "error %.2e m/s^2, gyro %.2e rad/s (incl. lever arm 0.1 m)\n",
           c.r, c.w, rate, c.w * c.w * c.r, ea, eg);
    T_CHECK(ea < 1e-3, "accel %g", ea);
    T_CHECK(eg < 1e-4, "gyro %g", eg);
    note(ea, eg);
    mdc_imu_output_close(&o);
    free(m.pos);
}

static void test_circle(void) {
    check_circle(100.0);
    check_circle(200.0);
}

/* ---------------------------------------------------------------- rigid rotation */

typedef struct spin {
    double axis[3], w;
} spin_t;

static void rot_axis(double R[3][3], const double *k, double a) {
    double c = cos(a), s = sin(a), C = 1 - c;
    R[0][0] = c + k[0] * k[0] * C, R[0][1] = k[0] * k[1] * C - k[2] * s,
    R[0][2] = k[0] * k[2] * C + k[1] * s;
    R[1][0] = k[1] * k[0] * C + k[2] * s, R[1][1] = c + k[1] * k[1] * C,
    R[1][2] = k[1] * k[2] * C - k[0] * s;
    R[2][0] = k[2] * k[0] * C - k[1] * s, R[2][1] = k[2] * k[1] * C + k[0] * s,
    R[2][2] = c + k[2] * k[2] * C;
}

static void pose_spin(double t, double P[NJ][3], const void *ud) {
    const spin_t *sp = ud;
    double B[NJ][3], R[3][3];
    bent_pose(B);
    rot_axis(R, sp->axis, sp->w * t);
    for (int j = 0; j < NJ; j++)
        for (int i = 0; i < 3; i++)
            P[j][i] = R[i][0] * B[j][0] + R[i][1] * B[j][1] + R[i][2] * B[j][2];
}

static void test_rotation_axes(void) {
    for (int ax = 0; ax < 3; ax++) {
        spin_t sp = {{ax == 0, ax == 1, ax == 2}, 1.5};
        mdc_motion_t m = make_motion(4.0, 50.0, pose_spin, &sp);
        mdc_imu_sensor_t s[NJ];
        int n = all_sensors(s);
        mdc_imu_output_t o;
        mdc_error_t err = {0};
        T_CHECK(mdc_imu_synth(&m, s, n, 100.0, raw_ptr(), &o, &err) == MDC_OK, "%s", err.msg);
        double B[NJ][3];
        bent_pose(B);
        double ea = 0, eg = 0, ep = 0;
        for (int i = 0; i < n; i++)
            for (int k = 0; k < o.n_samples; k++) {
                double t = k / 100.0, R[3][3], Rt[3][3];
                const float *v = mdc_imu_at(&o, i, k);
                quat_to_R(o.quat + ((size_t) i * o.n_samples + k) * 4, R);
                rot_axis(Rt, sp.axis, sp.w * t);
                /* sensor at joint position p = Rt b: a = -w^2 (p - (p.k) k) */
                const double *b = B[s[i].joint];
                double pw[3], pk;
                for (int q = 0; q < 3; q++)
                    pw[q] = Rt[q][0] * b[0] + Rt[q][1] * b[1] + Rt[q][2] * b[2];
                pk = pw[0] * sp.axis[0] + pw[1] * sp.axis[1] + pw[2] * sp.axis[2];
                double fw[3];
                for (int q = 0; q < 3; q++)
                    fw[q] = -sp.w * sp.w * (pw[q] - pk * sp.axis[q]) + (q == 1 ? G : 0.0);
                for (int q = 0; q < 3; q++) {
                    /* expected body readings: R^T f_world and R^T (w k) */
                    double fb = R[0][q] * fw[0] + R[1][q] * fw[1] + R[2][q] * fw[2];
                    double wb =
                        sp.w * (R[0][q] * sp.axis[0] + R[1][q] * sp.axis[1] + R[2][q] * sp.axis[2]);
                    track(&ea, fabs(v[q] - fb), at_end(k, o.n_samples, o.rate));
                    track_g(&eg, fabs(v[3 + q] - wb), at_end(k, o.n_samples, o.rate));
                }
                /* and the orientation itself turns rigidly: R(t) = Rt R(0) */
                double R0[3][3];
                quat_to_R(o.quat + (size_t) i * o.n_samples * 4, R0);
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++) {
                        double want =
                            Rt[a][0] * R0[0][c] + Rt[a][1] * R0[1][c] + Rt[a][2] * R0[2][c];
                        ep = fmax(ep, fabs(R[a][c] - want));
                    }
            }
        /* the pelvis frame of the bent pose is the world frame: w_body = w k exactly */
        const float *pv = mdc_imu_at(&o, MDC_J_PELVIS, 150);
        printf("  rotation about %c at %.1f rad/s, 17 sensors: worst accel %.2e, gyro %.2e, "
               "orientation %.2e; pelvis w = (%.6f, %.6f, %.6f)\n",
               "xyz"[ax], sp.w, ea, eg, ep, pv[3], pv[4], pv[5]);
        T_CHECK(ea < 1e-3, "accel %g", ea);
        T_CHECK(eg < 1e-4, "gyro %g", eg);
        T_CHECK(ep < 1e-5, "orientation %g", ep);
        for (int q = 0; q < 3; q++) T_CLOSE(pv[3 + q], sp.w * sp.axis[q], 1e-4);
        note(ea, eg);
        mdc_imu_output_close(&o);
        free(m.pos);
    }
}

/* ---------------------------------------------------------------- free fall */

static void pose_fall(double t, double P[NJ][3], const void *ud) {
    (void) ud;
    bent_pose(P);
    /* thrown up at g/2 * T so it rises and falls back within the clip, drifting in x; the
     * throw is centred on y = 0.03 so every joint stays within |y| < 1 m (float32 rounding) */
    double T = 0.6, y = G * T / 2 * t - 0.5 * G * t * t - G * T * T / 16 + 0.03;
    double x = 0.3 * t - 0.09;
    for (int j = 0; j < NJ; j++) P[j][0] += x, P[j][1] += y;
}

static void test_free_fall(void) {
    mdc_motion_t m = make_motion(0.6, 50.0, pose_fall, NULL);
    mdc_imu_sensor_t s[NJ];
    int n = all_sensors(s);
    mdc_imu_params_t p = raw_params();
    mdc_imu_output_t o, of;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, s, n, 100.0, &p, &o, &err) == MDC_OK, "%s", err.msg);
    p.free_accel = 1;
    T_CHECK(mdc_imu_synth(&m, s, n, 100.0, &p, &of, &err) == MDC_OK, "%s", err.msg);
    double ea = 0, eg = 0, ef = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, i, k), *vf = mdc_imu_at(&of, i, k);
            for (int q = 0; q < 3; q++) {
                track(&ea, fabs(v[q]), at_end(k, o.n_samples, o.rate));
                track_g(&eg, fabs(v[3 + q]), at_end(k, o.n_samples, o.rate));
                track(&ef, fabs(vf[q] - (q == 1 ? -G : 0.0)), at_end(k, o.n_samples, o.rate));
            }
        }
    printf("  free fall, 17 sensors: worst |f| %.2e m/s^2, |w| %.2e rad/s; free-accel mode "
           "worst |a - (0,-g,0)| %.2e\n",
           ea, eg, ef);
    T_CHECK(ea < 1e-3, "accel %g", ea);
    T_CHECK(eg < 1e-4, "gyro %g", eg);
    T_CHECK(ef < 1e-3, "free accel %g", ef);
    note(ea, eg);
    mdc_imu_output_close(&o);
    mdc_imu_output_close(&of);
    free(m.pos);
}

/* ---------------------------------------------------------------- straightening elbow */

static double elbow_angle(double t, int d) {
    /* from 0.85 rad flexed through straight to 0.15 rad hyperextended and back */
    double a = 0.5, w = 2 * M_PI * 0.25;
    if (d == 0) return 0.35 + a * cos(w * t);
    if (d == 1) return -a * w * sin(w * t);
    return -a * w * w * cos(w * t);
}

static void pose_elbow(double t, double P[NJ][3], const void *ud) {
    (void) ud;
    memcpy(P, stick, sizeof stick);
    double th = elbow_angle(t, 0), *e = P[MDC_J_L_ELBOW], *w = P[MDC_J_L_WRIST];
    w[0] = e[0], w[1] = e[1] - 0.24 * cos(th), w[2] = e[2] + 0.24 * sin(th);
}

static void test_straight_elbow(void) {
    mdc_motion_t m = make_motion(8.0, 50.0, pose_elbow, NULL);
    mdc_imu_sensor_t s;
    mdc_imu_sensor_init(&s, MDC_J_L_WRIST, NULL);
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, &s, 1, 100.0, raw_ptr(), &o, &err) == MDC_OK, "%s", err.msg);
    /* R = Rx(-th): y = (0, cos th, -sin th), z = (0, sin th, cos th); w_body = (-th', 0, 0) */
    double ea = 0, eg = 0, L = 0.24;
    for (int k = 0; k < o.n_samples; k++) {
        double t = k / 100.0, th = elbow_angle(t, 0), d1 = elbow_angle(t, 1),
               d2 = elbow_angle(t, 2);
        double c = cos(th), sn = sin(th);
        double a[3] = {0, L * (sn * d2 + c * d1 * d1), L * (c * d2 - sn * d1 * d1)};
        double fw[3] = {a[0], a[1] + G, a[2]};
        double y[3] = {0, c, -sn}, z[3] = {0, sn, c};
        double want[6] = {fw[0], y[1] * fw[1] + y[2] * fw[2], z[1] * fw[1] + z[2] * fw[2], -d1, 0,
                          0};
        const float *v = mdc_imu_at(&o, 0, k);
        for (int q = 0; q < 3; q++) {
            track(&ea, fabs(v[q] - want[q]), at_end(k, o.n_samples, o.rate));
            track_g(&eg, fabs(v[3 + q] - want[3 + q]), at_end(k, o.n_samples, o.rate));
        }
    }
    printf("  elbow 0.85 -> -0.15 rad (through straight, hyperextended): worst accel %.2e, "
           "gyro %.2e (a flip would be an error of ~pi rad/s)\n",
           ea, eg);
    T_CHECK(ea < 1e-3, "accel %g", ea);
    T_CHECK(eg < 1e-4, "gyro %g", eg);
    note(ea, eg);
    mdc_imu_output_close(&o);
    free(m.pos);
}

/* ---------------------------------------------------------------- rate independence */

/* The sensor rate only samples the same curves: 100 Hz sample k equals 200 Hz sample 2k and
 * 50 Hz sample k/2, for every channel of a moving, rotating body, hardware model off. */
/* A partly bent elbow at rest (8 degrees, bent diagonally so its hinge is 45 degrees from the
 * chest's axis): its hinge weight is below 1, so the forearm's reference relaxes from the
 * first guess towards the hinge over several frames. imu.c warm_start runs the first second
 * backwards first; without it the gyroscope read a twist burst at the start of the clip. */
static void pose_partly_bent(double t, double P[NJ][3], const void *ud) {
    (void) t;
    (void) ud;
    memcpy(P, stick, sizeof stick);
    double th = 8.0 * M_PI / 180, *e = P[MDC_J_L_ELBOW], *w = P[MDC_J_L_WRIST];
    w[0] = e[0] + 0.24 * sin(th) * M_SQRT1_2, w[1] = e[1] - 0.24 * cos(th);
    w[2] = e[2] + 0.24 * sin(th) * M_SQRT1_2;
}

static void test_partly_bent_rest(void) {
    mdc_motion_t m = make_motion(2.0, 50.0, pose_partly_bent, NULL);
    mdc_imu_sensor_t s;
    mdc_imu_sensor_init(&s, MDC_J_L_WRIST, NULL);
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    double worst[2] = {0, 0};
    for (int est = 0; est < 2; est++) { /* raw, then with the estimator */
        mdc_imu_params_t p = est ? mdc_imu_default_params() : raw_params();
        T_CHECK(mdc_imu_synth(&m, &s, 1, 100.0, &p, &o, &err) == MDC_OK, "%s", err.msg);
        for (int k = 0; k < o.n_samples; k++) {
            const float *v = mdc_imu_at(&o, 0, k);
            worst[est] = fmax(worst[est], sqrt((double) v[3] * v[3] + (double) v[4] * v[4] +
                                               (double) v[5] * v[5]));
        }
        mdc_imu_output_close(&o);
    }
    printf("  elbow bent 8 degrees at rest: worst |w| %.2e rad/s raw, %.2e with the estimator "
           "(bound 1e-4)\n",
           worst[0], worst[1]);
    T_CHECK(worst[0] < 1e-4 && worst[1] < 1e-4, "|w| %g %g", worst[0], worst[1]);
    free(m.pos);
}

static void test_rate_independence(void) {
    spin_t sp = {{0.6, 0.0, 0.8}, 2.0};
    mdc_motion_t m = make_motion(3.0, 50.0, pose_spin, &sp);
    mdc_imu_sensor_t s[NJ];
    int n = all_sensors(s);
    mdc_imu_params_t p = raw_params();
    p.magnetometer = 1;
    mdc_imu_output_t o50, o100, o200;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, s, n, 50.0, &p, &o50, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_synth(&m, s, n, 100.0, &p, &o100, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_synth(&m, s, n, 200.0, &p, &o200, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(o50.n_samples == 151 && o100.n_samples == 301 && o200.n_samples == 601,
            "samples %d %d %d", o50.n_samples, o100.n_samples, o200.n_samples);
    double worst = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < o100.n_samples; k++)
            for (int c = 0; c < MDC_IMU_CHANNELS; c++) {
                double v = mdc_imu_at(&o100, i, k)[c];
                worst = fmax(worst, fabs(v - mdc_imu_at(&o200, i, 2 * k)[c]));
                if (k % 2 == 0) worst = fmax(worst, fabs(v - mdc_imu_at(&o50, i, k / 2)[c]));
            }
    printf("  same instants at 50, 100 and 200 Hz, 17 sensors x 9 channels: worst difference "
           "%.1e\n",
           worst);
    T_CHECK(worst < 1e-5, "worst %g", worst);
    mdc_imu_output_close(&o50);
    mdc_imu_output_close(&o100);
    mdc_imu_output_close(&o200);
    free(m.pos);
}

/* ---------------------------------------------------------------- band limit */

/* The highest DCT basis the paper model keeps (k = K-1 = 19 of W = 125 at 50 Hz) moves the
 * wrist as cos(pi (i + 1/2) k / W): a sinusoid of k/(2W) cycles per frame, i.e. the reported
 * band limit. Its acceleration amplitude over its position amplitude must be (2 pi f)^2. */
static void pose_basis(double t, double P[NJ][3], const void *ud) {
    (void) ud;
    memcpy(P, stick, sizeof stick);
    double i = t * 50.0, A = 0.05;
    P[MDC_J_L_WRIST][2] += A * cos(M_PI * (i + 0.5) * 19 / 125.0);
}

static void test_band_basis(void) {
    mdc_motion_t m = make_motion(124 / 50.0, 50.0, pose_basis, NULL);
    mdc_imu_sensor_t s;
    mdc_imu_sensor_init(&s, MDC_J_L_WRIST, NULL);
    s.segment = MDC_SEG_CHEST; /* a frame that does not turn: the wrist's pure translation */
    mdc_imu_params_t p = raw_params();
    p.free_accel = 1;
    p.band = (mdc_imu_band_t){.n_coef = 20, .n_window = 125};
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, &s, 1, 200.0, &p, &o, &err) == MDC_OK, "%s", err.msg);
    double w = 2 * M_PI * o.band_limit_hz, worst = 0;
    for (int k = 0; k < o.n_samples; k++) {
        double t = k / 200.0;
        if (t < 10 / 50.0 || t > 114 / 50.0) continue; /* 10 frames from the ends */
        double want = -w * w * 0.05 * cos(M_PI * (t * 50 + 0.5) * 19 / 125.0);
        worst = fmax(worst, fabs(mdc_imu_at(&o, 0, k)[2] - want));
    }
    printf("  DCT basis k=19, W=125 at 50 Hz: band limit %.3f Hz, acceleration amplitude %.2f "
           "m/s^2, worst error %.2e (%.1e relative)\n",
           o.band_limit_hz, w * w * 0.05, worst, worst / (w * w * 0.05));
    T_CLOSE(o.band_limit_hz, 3.8, 1e-12);
    T_CHECK(worst < 2e-4 * w * w * 0.05, "worst %g", worst);
    mdc_imu_output_close(&o);
    free(m.pos);
}

/* ---------------------------------------------------------------- reporting, parsing, CSV */

static void test_band_and_csv(void) {
    circle_t c = {0.25, M_PI};
    mdc_motion_t m = make_motion(2.48, 50.0, pose_circle, &c); /* 125 frames */
    mdc_imu_sensor_t s[2];
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_sensor_parse("l_wrist:bmi160", &s[0], &err) == MDC_OK, "%s", err.msg);
    T_CHECK(mdc_imu_sensor_parse("l_wrist:icm20948", &s[1], &err) == MDC_OK, "%s", err.msg);
    mdc_imu_params_t p = raw_params();
    p.magnetometer = 1;
    p.orientation = 1;
    p.seed = 5;
    p.band = (mdc_imu_band_t){.n_coef = 20, .n_window = 125, .gen_first = 20, .gen_count = 90};
    mdc_imu_output_t o;
    T_CHECK(mdc_imu_synth(&m, s, 2, 100.0, &p, &o, &err) == MDC_OK, "%s", err.msg);
    printf("  band limit K=20 W=125 at 50 Hz: %.4f Hz (want 19/250*50 = 3.8), generated "
           "%.2f..%.2f s\n",
           o.band_limit_hz, o.gen_t0, o.gen_t1);
    T_CLOSE(o.band_limit_hz, 3.8, 1e-12);
    T_CLOSE(o.gen_t0, 0.4, 1e-12);
    T_CLOSE(o.gen_t1, 2.18, 1e-12);
    T_CHECK(strcmp(o.names[1], "l_wrist_2") == 0, "duplicate name -> %s", o.names[1]);
    const char *path = t_path(t_build_dir(), "imu_test.csv");
    T_CHECK(mdc_imu_write_csv(&o, path, &err) == MDC_OK, "%s", err.msg);
    FILE *f = fopen(path, "r");
    T_CHECK(f != NULL, "open %s", path);
    if (f) {
        char line[4096];
        int comments = 0, rows = 0, cols = 0, band = 0;
        while (fgets(line, sizeof line, f)) {
            if (line[0] == '#') {
                comments++;
                if (strstr(line, "band_limit_hz=3.8 ")) band = 1;
                continue;
            }
            if (rows++ == 0) {
                cols = 1;
                for (char *q = line; *q; q++) cols += *q == ',';
                T_CHECK(strncmp(line, "time,l_wrist_ax,", 16) == 0, "header %s", line);
            }
        }
        fclose(f);
        printf("  csv: %d comment lines, %d header+rows, %d columns\n", comments, rows, cols);
        T_CHECK(band, "no band_limit_hz=3.8 line");
        T_CHECK(rows == o.n_samples + 1, "rows %d", rows);
        T_CHECK(cols == 1 + 2 * (9 + 4), "columns %d", cols);
        remove(path);
    }
    mdc_imu_output_close(&o);
    free(m.pos);
}

static void test_parse(void) {
    mdc_imu_sensor_t s;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_sensor_parse("r_ankle:mpu6050@offset=0,0.05,0.03@rot=0,90,0@seg=r_shank"
                                 "@temp=35@acc_range=16@gyro_range=500@name=rfoot",
                                 &s, &err) == MDC_OK,
            "%s", err.msg);
    T_CHECK(s.joint == MDC_J_R_ANKLE && s.segment == MDC_SEG_R_SHANK, "joint/segment");
    T_CLOSE(s.offset[1], 0.05, 0);
    T_CLOSE(s.offset[2], 0.03, 0);
    T_CLOSE(s.mount[0][2], 1.0, 1e-12); /* Ry(90): segment x <- sensor z */
    T_CLOSE(s.hw.temperature, 35, 0);
    T_CLOSE(s.hw.accel.measurement_range, 16 * G, 1e-9);
    T_CLOSE(s.hw.accel.resolution, G / 2048.0, 1e-12);
    T_CLOSE(s.hw.gyro.resolution, M_PI / 180 / 65.5, 1e-6);
    T_CHECK(strcmp(s.name, "rfoot") == 0 && strcmp(s.hw.preset, "mpu6050") == 0, "names");
    T_CHECK(mdc_imu_sensor_parse("l_knee@seg=l_shank", &s, &err) == MDC_OK, "%s", err.msg);
    T_CHECK(s.segment == MDC_SEG_L_SHANK, "DIP-style knee sensor on the shank");
    static const char *bad[][2] = {
        {"l_wirst", "unknown joint 'l_wirst'"},
        {"l_wrist:bmi999", "unknown IMU preset 'bmi999'"},
        {"l_wrist@offset=0,1", "offset wants x,y,z"},
        {"l_wrist@rot=a,b,c", "rot wants"},
        {"l_wrist@seg=tail", "unknown segment 'tail'"},
        {"l_wrist@colour=red", "unknown key 'colour'"},
        {"l_wrist@temp", "expected key=value"},
        {"l_wrist@name=a b", "name wants"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err.msg[0] = 0;
        int rc = mdc_imu_sensor_parse(bad[i][0], &s, &err);
        T_CHECK(rc < 0 && strstr(err.msg, bad[i][1]), "'%s' -> %d '%s'", bad[i][0], rc, err.msg);
    }
    printf("  8 bad specs rejected, e.g. '%s'\n", err.msg);
}

static void test_bad_inputs(void) {
    mdc_motion_t m = make_motion(0.08, 50.0, pose_rest, NULL); /* 5 frames */
    mdc_imu_sensor_t s;
    mdc_imu_sensor_init(&s, MDC_J_HEAD, NULL);
    mdc_imu_output_t o;
    mdc_error_t err = {0};
    T_CHECK(mdc_imu_synth(&m, &s, 1, 100, raw_ptr(), &o, &err) == MDC_EINVAL, "5 frames accepted");
    T_CHECK(strstr(err.msg, "at least 6") != NULL, "%s", err.msg);
    free(m.pos);
    m = make_motion(1.0, 50.0, pose_rest, NULL);
    m.pos[7 * 3 + 1] = NAN;
    T_CHECK(mdc_imu_synth(&m, &s, 1, 100, raw_ptr(), &o, &err) == MDC_ENUMERIC, "NaN accepted");
    printf("  NaN: %s\n", err.msg);
    m.pos[7 * 3 + 1] = 0;
    mdc_imu_params_t p = raw_params();
    p.band = (mdc_imu_band_t){.n_coef = 20, .n_window = 125, .gen_first = 40, .gen_count = 90};
    T_CHECK(mdc_imu_synth(&m, &s, 1, 100, &p, &o, &err) == MDC_EINVAL, "band past the end");
    printf("  band: %s\n", err.msg);
    free(m.pos);
}

static void test_speed(void) {
    mdc_error_t err = {0};
    double t = mdc_imu_bench(6, 10.0, 50.0, 100.0, "bmi160", 3, &err);
    double t2 = mdc_imu_bench(6, 10.0, 50.0, 200.0, "ideal", 3, &err);
    printf("  6 sensors, 10 s clip, 50 Hz motion: %.2f ms at 100 Hz (bmi160 + mag), %.2f ms at "
           "200 Hz (ideal)\n",
           t * 1e3, t2 * 1e3);
    /* the bound: 5 % of one 90-frame DDIM-100 transition at batch 1, about 2.4 s on
     * the 2-core development machine (mdc bench), i.e. 120 ms; Release builds take ~3 ms */
#if defined(__SANITIZE_THREAD__)
    /* ThreadSanitizer runs this code 5-15x slower (and the transition the bound stands for
     * just as much): the same budget, scaled. */
    const double bound = 1.2;
#else
    const double bound = 0.12;
#endif
    T_CHECK(t > 0 && t < bound, "bench %g s (%s)", t, err.msg);
}

static void summary(void) {
    printf("  worst ideal-mode errors over all analytic cases at 100/200 Hz from 50 Hz motion: "
           "accel %.2e m/s^2 (< 1e-3), gyro %.2e rad/s (< 1e-4); in the first/last 20 ms: "
           "accel %.2e (< 5e-3), gyro %.2e (< 5e-4)\n",
           worst_acc_all, worst_gyr_all, worst_acc_end, worst_gyr_end);
    T_CHECK(worst_acc_all < 1e-3 && worst_gyr_all < 1e-4, "summary");
    T_CHECK(worst_acc_end < 5e-3 && worst_gyr_end < 5e-4, "ends");
}

int main(void) {
    T_RUN(test_rest);
    T_RUN(test_rest_tilted);
    T_RUN(test_circle);
    T_RUN(test_rotation_axes);
    T_RUN(test_free_fall);
    T_RUN(test_straight_elbow);
    T_RUN(test_partly_bent_rest);
    T_RUN(summary);
    T_RUN(test_rate_independence);
    T_RUN(test_band_basis);
    T_RUN(test_band_and_csv);
    T_RUN(test_parse);
    T_RUN(test_bad_inputs);
    T_RUN(test_speed);
    return T_DONE();
}
