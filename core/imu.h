/*
 * imu.h - virtual IMUs: accelerometer, gyroscope and magnetometer readings from a motion.
 *
 * A virtual sensor sits on a body segment of the 17-joint skeleton (skeleton.h), at a joint,
 * with an optional position offset and mounting rotation. From the joint trajectories this
 * module smooths the joints with the derivative estimator (a zero-phase finite-support
 * low-pass, smooth.h; on by default, params.raw turns it off), builds each segment's
 * orientation (a frame from its bone and a neighbouring bone, kept continuous through
 * straight limbs), fits smooth quintic splines to the sensor's position and orientation
 * over the WHOLE motion (so derivatives run across transition seams), samples them at any
 * rate, and outputs in the sensor frame:
 *   accelerometer  specific force R^T (a - g), m/s^2, g = (0, -9.80665, 0) in our +Y-up world,
 *                  so a sensor at rest reads +9.80665 on its up axis; or, with free_accel,
 *                  the world-frame free acceleration a (DIP / TransPose style), no gravity;
 *   gyroscope      body-frame angular velocity, rad/s;
 *   magnetometer   R^T B for a fixed Earth field B (µT), when asked for.
 * A hardware model with MATLAB imuSensor's vocabulary (range, resolution, biases, axes
 * misalignment, noise density, bias instability, random walk, temperature terms, the gyro's
 * acceleration bias) turns ideal readings into a given part's, seeded by core/rng.h.
 * docs/IMU.md defines every segment frame, the model, and the presets with their sources.
 *
 *   mdc_imu_sensor_t s[2];
 *   mdc_imu_sensor_parse("l_wrist:bmi160", &s[0], &err);
 *   mdc_imu_sensor_parse("pelvis@offset=0,0,-0.1@rot=0,180,0", &s[1], &err);
 *   mdc_imu_params_t p = mdc_imu_default_params();
 *   p.seed = 7;
 *   p.band = (mdc_imu_band_t){.n_coef = 20, .n_window = 125, .gen_first = 20, .gen_count = 90};
 *   mdc_imu_output_t out;
 *   mdc_imu_synth(motion, s, 2, 100.0, &p, &out, &err);    // 100 Hz from 50 Hz motion
 *   float *acc = mdc_imu_at(&out, 0, k);                   // sensor 0, sample k: 9 floats
 *   mdc_imu_write_csv(&out, "imu.csv", &err);
 *   mdc_imu_output_close(&out);
 *
 * Spec strings (command line, wire): JOINT[:PRESET][@key=value]..., keys offset=x,y,z
 * (metres, segment frame), rot=ax,ay,az (degrees; mount = Rx Ry Rz), seg=SEGMENT,
 * name=NAME (column prefix), temp=C, acc_range=G, gyro_range=DPS. Example:
 * "l_wrist:mpu6050@offset=0,0.02,0@temp=30".
 *
 * Ownership and threads: outputs are owned by the caller (mdc_imu_output_close). Every
 * function is reentrant; synth keeps no global state and draws noise only from the seed.
 */
#ifndef MDC_IMU_H
#define MDC_IMU_H

#include <stdint.h>

#include "motion.h"
#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_IMU_GRAVITY  9.80665 /* m/s^2, standard gravity */
#define MDC_IMU_CHANNELS 9       /* per sensor and sample: acc xyz, gyro xyz, mag xyz */
#define MDC_IMU_NAME_MAX 32

/* ---------------------------------------------------------------- segments */

/* Body segments whose frames a sensor can follow (definitions in docs/IMU.md). In a neutral
 * standing pose facing +Z with arms hanging, every segment frame is close to the world
 * frame: x left, y up, z forward. */
typedef enum mdc_imu_segment {
    MDC_SEG_PELVIS = 0,
    MDC_SEG_LOWER_BACK,  /* pelvis -> spine */
    MDC_SEG_CHEST,       /* spine -> thorax */
    MDC_SEG_NECK,        /* thorax -> neck */
    MDC_SEG_HEAD,        /* neck -> head */
    MDC_SEG_L_CLAVICLE,  /* thorax -> l_shoulder */
    MDC_SEG_L_UPPER_ARM, /* l_shoulder -> l_elbow */
    MDC_SEG_L_FOREARM,   /* l_elbow -> l_wrist */
    MDC_SEG_R_CLAVICLE,
    MDC_SEG_R_UPPER_ARM,
    MDC_SEG_R_FOREARM,
    MDC_SEG_L_THIGH, /* l_hip -> l_knee */
    MDC_SEG_L_SHANK, /* l_knee -> l_ankle */
    MDC_SEG_R_THIGH,
    MDC_SEG_R_SHANK,
    MDC_SEG_COUNT
} mdc_imu_segment_t;

/* "pelvis", "lower_back", "chest", ..., "r_shank"; NULL when out of range. */
const char *mdc_imu_segment_name(int seg);
/* Index for a name, or -1. */
int mdc_imu_segment_index(const char *name);
/* The segment a sensor at this joint follows by default: the bone that ends at the joint
 * (l_wrist -> l_forearm, l_knee -> l_thigh, l_ankle -> l_shank), the pelvis for the pelvis
 * and hips, the clavicle for a shoulder. -1 for a bad joint. */
int mdc_imu_default_segment(int joint);

/* ---------------------------------------------------------------- hardware model */

/* One sensor's axis group (accelerometer, gyroscope or magnetometer), MATLAB accelparams /
 * gyroparams / magparams names, in the group's unit u: m/s^2, rad/s or µT. All zero = ideal.
 * Order applied per sample: misalignment, temperature scale factor, biases, noise,
 * quantisation (round to the nearest multiple of resolution), then saturation. */
typedef struct mdc_imu_axis_params {
    double measurement_range;           /* u, output clamped to +-range; 0 = unlimited */
    double resolution;                  /* u per LSB; 0 = not quantised */
    double constant_bias[3];            /* u */
    double turn_on_bias;                /* u, 1 sigma, drawn once per sensor from the seed */
    double axes_misalignment[3][3];     /* %, row i col j: share of axis j seen by axis i */
    double noise_density;               /* u/sqrt(Hz): white noise std = ND sqrt(rate/2) */
    double bias_instability;            /* u: std of a Gauss-Markov bias (stationary) */
    double bias_correlation_time;       /* s, of that bias; 0 means 100 s */
    double random_walk;                 /* u sqrt(Hz): bias walk, step std = RW / sqrt(rate) */
    double temperature_bias[3];         /* u per degC, times (temperature - 25) */
    double temperature_scale_factor[3]; /* % per degC, times (temperature - 25) */
    double acceleration_bias[3];        /* gyroscope only: (rad/s) per (m/s^2), per axis */
} mdc_imu_axis_params_t;

typedef struct mdc_imu_hw {
    char preset[MDC_IMU_NAME_MAX]; /* "ideal", "bmi160", ... (informational) */
    mdc_imu_axis_params_t accel, gyro, mag;
    double temperature; /* degC of the part; 25 is the reference */
} mdc_imu_hw_t;

/* Fills *out with a named preset ("ideal", "bmi160", "mpu6050", "icm20948", "lsm6dsox").
 * MDC_ENOTFOUND lists the known names in err. */
int mdc_imu_hw_preset(const char *name, mdc_imu_hw_t *out, mdc_error_t *err);
int mdc_imu_hw_preset_count(void);
/* Name and one-line description of preset i (NULL when out of range). */
const char *mdc_imu_hw_preset_name(int i);
const char *mdc_imu_hw_preset_summary(int i);
/* Changes a preset's full scale, keeping its ADC word: resolution scales with the range.
 * acc_range_g / gyro_range_dps <= 0 leave that group alone. */
void mdc_imu_hw_set_range(mdc_imu_hw_t *hw, double acc_range_g, double gyro_range_dps);

/* Runs one axis group's model over n samples: out (n, 3) <- in (n, 3). spec_force (n, 3)
 * feeds the acceleration bias (gyroscope) and may be NULL. Noise comes from streams of
 * (seed, stream) (one per noise kind), so equal inputs give equal bits. Used by synth; public
 * for tests and for callers with their own ideal signals. */
int mdc_imu_axis_run(const mdc_imu_axis_params_t *p, double rate, double temperature, uint64_t seed,
                     uint64_t stream, const double *in, const double *spec_force, int n,
                     double *out, mdc_error_t *err);

/* ---------------------------------------------------------------- sensors */

typedef struct mdc_imu_sensor {
    char name[MDC_IMU_NAME_MAX]; /* CSV column prefix; the joint name by default */
    int joint;                   /* where it sits (enum mdc_h36m_joint) */
    int segment;                 /* whose frame it follows (mdc_imu_segment_t) */
    double offset[3];            /* metres, in the segment frame, from the joint */
    double mount[3][3];          /* sensor axes in the segment frame (columns); identity */
    mdc_imu_hw_t hw;             /* "ideal" unless a preset is named */
} mdc_imu_sensor_t;

/* An ideal sensor at `joint` on its default segment, no offset, no mounting rotation. */
int mdc_imu_sensor_init(mdc_imu_sensor_t *s, int joint, mdc_error_t *err);
/* Parses a spec string (grammar in the overview). Errors quote the part that is wrong. */
int mdc_imu_sensor_parse(const char *spec, mdc_imu_sensor_t *s, mdc_error_t *err);

/* ---------------------------------------------------------------- synthesis */

/* Where the motion came from, for the band limit of its generated part: K DCT coefficients
 * over W frames keep frequencies up to (K-1)/(2W) cycles per frame (DCT-II basis k has
 * frequency k/(2W) cycles per frame), i.e. (K-1)/(2W) * motion_rate Hz. All zero: unknown. */
typedef struct mdc_imu_band {
    int n_coef;         /* K, 0 = unknown */
    int n_window;       /* W */
    double motion_rate; /* Hz of the window's frames; 0 = the motion's rate */
    int gen_first;      /* first generated frame of the motion given to synth */
    int gen_count;      /* generated frames (0 = the whole motion) */
} mdc_imu_band_t;

typedef struct mdc_imu_params {
    uint64_t seed;       /* noise seed; sensor i uses streams derived from (seed, i) */
    int magnetometer;    /* compute the magnetometer channels (else they are 0) */
    int free_accel;      /* world-frame free acceleration instead of specific force */
    double mag_field[3]; /* µT, world frame; default (0, -36, 30): north = +Z, 50 deg dip */
    /* Derivative estimator (docs/IMU.md "Derivatives of measured motion"): a zero-phase
     * finite-support low-pass of the joint positions (smooth.h mdc_smooth_fir_zero_phase)
     * before the segment frames and the spline, so acceleration and angular rate come from
     * one smoothed skeleton. On by default; raw = 1 differentiates the motion as given
     * (analytic motions, already smooth inputs). */
    int raw;
    double cutoff_hz;    /* estimator cut-off (half gain); 0 = mdc_imu_auto_cutoff(rate) */
    int orientation;     /* also write the orientation quaternion to CSV (out.quat is
                          * always filled) */
    mdc_imu_band_t band; /* optional, reported in the output */
} mdc_imu_params_t;

mdc_imu_params_t mdc_imu_default_params(void);

/* The human-motion band, Hz: the estimator's automatic cut-off where the frame rate allows. */
#define MDC_IMU_HUMAN_BAND_HZ 6.0
/* The automatic cut-off for a motion at `motion_rate` Hz: min(6 Hz, motion_rate / 3), so that
 * the estimator's stop band (from 1.5 x cut-off) ends below half the frame rate. */
double mdc_imu_auto_cutoff(double motion_rate);
/* Frames a motion at motion_rate needs for synth with these parameters (the estimator's
 * support, at least the spline's 6); 0 when the cut-off is invalid for that rate. */
int mdc_imu_min_frames(const mdc_imu_params_t *p, double motion_rate);

typedef struct mdc_imu_output {
    int n_sensors;
    int n_samples;
    double rate; /* Hz; sample k is at time k / rate, from the motion's frame 0 */
    int magnetometer, free_accel, orientation;
    float *data;                     /* (n_sensors, n_samples, 9): acc xyz, gyro xyz, mag xyz */
    float *quat;                     /* (n_sensors, n_samples, 4): w x y z, sensor -> world */
    char (*names)[MDC_IMU_NAME_MAX]; /* (n_sensors) column prefixes */
    char (*presets)[MDC_IMU_NAME_MAX];
    double cutoff_hz;      /* estimator cut-off used; 0 when raw */
    double band_limit_hz;  /* 0 when unknown */
    double gen_t0, gen_t1; /* seconds: first and last generated frame (0, 0 when unknown) */
    uint64_t seed;
} mdc_imu_output_t;

/* Synthesises n sensors at `rate` Hz over the whole motion (17 joints, finite, at least
 * mdc_imu_min_frames frames). params may be NULL (defaults). The output spans
 * floor((frames-1) * rate / motion rate) + 1 samples. On failure *out is left closed. */
int mdc_imu_synth(const mdc_motion_t *m, const mdc_imu_sensor_t *sensors, int n, double rate,
                  const mdc_imu_params_t *params, mdc_imu_output_t *out, mdc_error_t *err);
void mdc_imu_output_close(mdc_imu_output_t *out);

/* The 9 channels of sensor s at sample k. */
static inline float *mdc_imu_at(const mdc_imu_output_t *o, int s, int k) {
    return o->data + ((size_t) s * o->n_samples + k) * MDC_IMU_CHANNELS;
}

/* CSV: '#' comment lines (units, rate, mode, seed, presets, band limit), then a header
 * "time,NAME_ax,NAME_ay,NAME_az,NAME_gx,NAME_gy,NAME_gz[,NAME_mx,NAME_my,NAME_mz]
 * [,NAME_qw,NAME_qx,NAME_qy,NAME_qz],..." and one row per sample (the quaternion when
 * params.orientation was set). Written atomically (temp file, rename). */
int mdc_imu_write_csv(const mdc_imu_output_t *o, const char *path, mdc_error_t *err);

/* Times mdc_imu_synth on a synthetic walking-like motion: n_sensors sensors (the first of a
 * fixed list: wrists, ankles, head, pelvis, ...) with `preset`, a clip of `seconds` at
 * motion_rate, sampled at sensor_rate; best of reps runs. Returns seconds per call, or a
 * negative status. For `mdc bench`: mdc_imu_bench(6, 10.0, 50.0, 100.0, "bmi160", 5, &err). */
double mdc_imu_bench(int n_sensors, double seconds, double motion_rate, double sensor_rate,
                     const char *preset, int reps, mdc_error_t *err);

/* Fills m (17 joints, n_frames and rate set, pos allocated) with the built-in walking-like
 * motion the bench uses: forward travel with bounce, legs and arms swinging. */
void mdc_imu_bench_motion(mdc_motion_t *m);

#ifdef __cplusplus
}
#endif
#endif
