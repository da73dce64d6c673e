/*
 * metrics.h - scores of generated motion: the paper's accuracy and diversity metrics and
 * transition-quality figures, as pure functions over arrays and motions.
 *
 * Accuracy (reference humanmac-mdcnet.md §6, MDC-Net §1.10). Frames are compared as pose
 * vectors: the 16 joints 1..16 minus the pelvis, world axes, stacked into one 48-d vector
 * per frame (mdc_metric_rootrel), and a distance is the L2 norm of the whole vector (not a
 * per-joint mean). For one window with K samples of T frames:
 *
 *   float pred[K][T][48], gt[T][48];
 *   double ade, fde;
 *   mdc_metric_de(pred, K, gt, T, 48, &ade, &fde);        // best of K
 *   double apd = mdc_metric_apd(pred, K, T, 48);           // diversity, 0 for K = 1
 *   int n = mdc_metric_mm_set(keys, N, 48, i, 0.5, idx);   // windows whose last observed
 *   mdc_metric_mm_de(pred, K, gts, n, T, 48, &mmade, &mmfde);  // pose is near window i's
 *
 * and the final figure of each is the plain average over windows.
 *
 * Transition quality over frames [first, first + count) of a motion (the generated frames
 * of a transition, with the known frames around them for the stencils):
 *   - bone-length error against reference lengths (the clip's own: mdc_metric_bone_lengths
 *     of the ground truth);
 *   - foot-skating ratio (CondMDI/GMD's definition on the ankles, thresholds in
 *     mdc_skate_params_t) and floor penetration (depth and frames below the clip's floor);
 *   - the jerk curve (FlowMDM: third difference, L1 over xyz, max over joints) and from
 *     curves the peak jerk and the area between a curve and the ground truth's;
 *   - frame-to-frame acceleration change of real motion (the statistic of
 *     mdc_transition_seams) and its percentiles, to judge seam jumps against.
 *
 * Every function is reentrant, allocates nothing unless it says so, and never fails on
 * valid sizes; ranges are clipped to the motion where a stencil would leave it.
 */
#ifndef MDC_METRICS_H
#define MDC_METRICS_H

#include <stddef.h>

#include "motion.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------ pose vectors */

/* Features per frame of the pose vector: 16 joints x 3. */
#define MDC_METRIC_POSE_DIM 48

/* out (count, 48) <- joints 1..16 minus the pelvis, world axes, joint-major, for frames
 * [first, first + count) of a 17-joint motion. */
void mdc_metric_rootrel(const mdc_motion_t *m, int first, int count, float *out);
/* out (count, 3) <- the pelvis (joint 0) of frames [first, first + count), world frame. */
void mdc_metric_pelvis(const mdc_motion_t *m, int first, int count, float *out);

/* ------------------------------------------------------------------ accuracy, diversity */

/* Best of K: ade = min_k mean_t |pred_k[t] - gt[t]|, fde = min_k |pred_k[T-1] - gt[T-1]|,
 * |.| the L2 norm over the D features of a frame. preds (K, T, D), gt (T, D). Either output
 * may be NULL. */
void mdc_metric_de(const float *preds, int K, const float *gt, int T, int D, double *ade,
                   double *fde);
/* Mean per-joint position error (MPJPE, as the motion-prediction literature reports it):
 * best of K of the mean over T frames and J joints of the Euclidean distance of a joint,
 * preds (K, T, 3J) and gt (T, 3J) (for pose vectors J = 16: root-relative, the pelvis
 * excluded; for the pelvis track J = 1). */
double mdc_metric_mpjpe(const float *preds, int K, const float *gt, int T, int J);
/* Average pairwise distance: mean over the K(K-1)/2 unordered pairs of the L2 distance
 * between the flattened T*D futures (torch.pdist); 0 when K < 2. */
double mdc_metric_apd(const float *preds, int K, int T, int D);
/* Multimodal ground truth of window i: the indices j of the n windows whose key (D values
 * each, keys (n, D): the last observed pose) lies within distance < thr of key i,
 * including i itself. Writes them to idx (room for n) in increasing order; returns the
 * count (>= 1). */
int mdc_metric_mm_set(const float *keys, int n, int D, int i, double thr, int *idx);
/* mmade = mean over the n_gt futures g of [min_k mean_t |pred_k[t] - g[t]|], mmfde the same
 * on the last frame. gts: n_gt pointers to (T, D) futures. */
void mdc_metric_mm_de(const float *preds, int K, const float *const *gts, int n_gt, int T, int D,
                      double *mmade, double *mmfde);

/* ------------------------------------------------------------------ bones */

/* len (17) <- mean over frames [first, first + count) of |p_j - p_parent(j)| for each joint
 * j of the Human3.6M tree (len[0] = 0: the pelvis has no bone). */
void mdc_metric_bone_lengths(const mdc_motion_t *m, int first, int count, double *len);
/* Mean over frames [first, first + count) and the 16 bones of | |p_j - p_parent| - ref[j] |
 * (metres); ref as mdc_metric_bone_lengths writes it. */
double mdc_metric_bone_error(const mdc_motion_t *m, int first, int count, const double *ref);

/* ------------------------------------------------------------------ foot skating */

/* Foot-skating thresholds (GMD/CondMDI calculate_skating_ratio, reference anchors.md A.3),
 * applied to the ankles (the 17-joint skeleton has no toes). */
typedef struct mdc_skate_params {
    double height;  /* contact: ankle height above the floor below this (m), 0.05 */
    double speed;   /* skating: horizontal ankle speed above this (m/s), 0.5 */
    int avg_window; /* ... both instantaneously and in a centred moving average of this many
                     * frame steps (clipped at the ends of the motion), 5 */
} mdc_skate_params_t;

mdc_skate_params_t mdc_skate_default_params(void);

/* Floor height for contact: the lowest ankle height (y) over all frames of m. */
double mdc_metric_floor(const mdc_motion_t *m);
/* Share of the frame steps t -> t+1 touching frames [first, first + count) (t from
 * first - 1 to first + count - 1, clipped to the motion) in which either ankle skates: it
 * is in contact at both t and t+1 (height - floor_y < p->height) and its horizontal speed
 * |xz(t+1) - xz(t)| * rate exceeds p->speed at that step and on average over the
 * avg_window steps centred on it. In [0, 1]; 0 when no step is in range. */
double mdc_metric_skating(const mdc_motion_t *m, int first, int count, double floor_y,
                          const mdc_skate_params_t *p);

/* Floor penetration over frames [first, first + count) (clipped to the motion): returns the
 * deepest ankle depth below floor_y (m, 0 when no ankle is below it) and writes to below (may
 * be NULL) the share of those frames in which either ankle is more than tol under floor_y. */
double mdc_metric_penetration(const mdc_motion_t *m, int first, int count, double floor_y,
                              double tol, double *below);

/* Foot float over frames [first, first + count) (clipped): the share of frames in which
 * neither ankle is within height (m) of floor_y (both feet off the ground: a float in a clip
 * that should walk, or a jump); lift (may be NULL) <- the mean height of the lower ankle
 * above floor_y. */
double mdc_metric_float(const mdc_motion_t *m, int first, int count, double floor_y,
                        double height, double *lift);

/* ------------------------------------------------------------------ joint angles */

/* Interior angles (degrees) at 10 joints, each between the bones to its neighbours: knees
 * (hip-knee-ankle) and elbows (shoulder-elbow-wrist), hips (spine-hip-knee), shoulders
 * (thorax-shoulder-elbow), the spine (pelvis-spine-thorax) and the neck (thorax-neck-head).
 * The knees are signed by the hips' left-right axis: below 180 a normal bend, above 180 a
 * knee bending backwards (190 = 10 degrees past straight); the others lie in [0, 180]. */
#define MDC_METRIC_N_ANGLES 10
extern const char *const mdc_metric_angle_names[MDC_METRIC_N_ANGLES];
void mdc_metric_angles(const mdc_motion_t *m, int frame, double *out);

/* The range of each angle in real motion: its q_lo and q_hi quantiles over every
 * frame_step-th frame of n clips (mdc eval uses the training split, 0.005 and 0.995).
 * Allocates its scratch; MDC_ENOMEM, MDC_EINVAL when no frame is given. */
typedef struct mdc_angle_range {
    double lo[MDC_METRIC_N_ANGLES], hi[MDC_METRIC_N_ANGLES];
    long n_frames; /* frames the quantiles came from */
} mdc_angle_range_t;
int mdc_metric_angle_range(const mdc_motion_t *const *clips, int n, int frame_step, double q_lo,
                           double q_hi, mdc_angle_range_t *out);
/* Angle violations over frames [first, first + count) (clipped): returns the share of frames
 * with any angle outside its range; max_excess (may be NULL) <- the largest excursion beyond
 * a bound (degrees, 0 when none), excess (may be NULL, MDC_METRIC_N_ANGLES values) <- each
 * angle's largest excursion. */
double mdc_metric_angle_violation(const mdc_motion_t *m, int first, int count,
                                  const mdc_angle_range_t *r, double *max_excess, double *excess);

/* ------------------------------------------------------------------ joint speed */

/* out (17) <- each joint's largest speed |p_t+1 - p_t| * rate (m/s) over the frame steps
 * inside [first, first + count) (clipped): a clip's own top speed per joint. */
void mdc_metric_joint_speed_max(const mdc_motion_t *m, int first, int count, double *out);
/* The largest ratio, over the frame steps touching [first, first + count) (as
 * mdc_metric_skating counts them) and the 17 joints, of a joint's speed to ref[j] (its top
 * speed in the clip; joints with ref below 1 mm/s are skipped). 1.25 is issue 16's bound. */
double mdc_metric_speed_ratio(const mdc_motion_t *m, int first, int count, const double *ref);

/* ------------------------------------------------------------------ jerk */

/* Jerk curve of the frames whose third-difference stencil touches [first, first + count):
 * out[i] for frame f = first + i, i in [0, count + 3) (count + 3 values), is
 * max over joints of sum over xyz |p_f - 3 p_{f-1} + 3 p_{f-2} - p_{f-3}| * rate^3 (m/s^3;
 * FlowMDM's calculate_jerk, scaled to physical units). Values whose stencil leaves the
 * motion (f < 3 or f >= n_frames) are 0. Returns the number of values written, count + 3. */
int mdc_metric_jerk_curve(const mdc_motion_t *m, int first, int count, double *out);
/* Peak jerk: the largest value of a curve of n values (FlowMDM takes it over the mean curve
 * of many transitions). */
double mdc_metric_peak(const double *curve, int n);
/* Area between a jerk curve and the ground truth's: sum_i |curve[i] - gt[i]| / rate (m/s^2;
 * FlowMDM's AUJ takes the sum over frames against a dataset-mean constant). */
double mdc_metric_auj(const double *curve, const double *gt, int n, double rate);

/* ------------------------------------------------------------------ real-motion statistics */

/* Frame-to-frame acceleration change |a_f - a_{f-1}| (m/s^2, a by backward differences at
 * m->rate), max over joints, for every frame f in [3, n_frames): the figure
 * mdc_transition_seams reports at a seam. Writes n_frames - 3 values (none when shorter);
 * returns their count. */
int mdc_metric_acc_change(const mdc_motion_t *m, double *out);
/* The q-quantile (q in [0, 1]) of n values with linear interpolation between order
 * statistics (numpy's default). Sorts v in place. 0 when n == 0. */
double mdc_metric_quantile(double *v, size_t n, double q);

#ifdef __cplusplus
}
#endif
#endif
