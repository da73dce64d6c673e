/*
 * tquality.c - tests core/tquality.c: on a hand-made motion (a standing pose, feet on y = 0,
 * his 5 + gap 10 + fut 5 frames at 50 Hz) the figures are the functions they compose
 * (mdc_transition_seams, mdc_metric_penetration, mdc_metric_skating), the floor is the known
 * frames' (an ankle dipping 3 cm in the gap does not lower it), an ankle sliding in contact
 * counts as skating, and a layout outside the motion is refused.
 */
#include "metrics.h"
#include "skeleton.h"
#include "status.h"
#include "testutil.h"
#include "tquality.h"
#include "transition.h"

enum { HIS = 5, GAP = 10, FUT = 5, N = HIS + GAP + FUT, L_ANKLE = 6, R_ANKLE = 3 };

/* Every joint at a fixed height, the ankles at 0.08 m (their floor), standing still. */
static mdc_motion_t *standing(void) {
    mdc_motion_t *m = mdc_motion_new(N, MDC_H36M_JOINTS, 50);
    for (int f = 0; m && f < N; f++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            float *p = mdc_motion_at(m, f, j);
            p[0] = 0.1f * (float) (j % 3), p[1] = 0.08f + 0.1f * (float) j, p[2] = 0;
        }
    for (int f = 0; m && f < N; f++)
        mdc_motion_at(m, f, L_ANKLE)[1] = mdc_motion_at(m, f, R_ANKLE)[1] = 0.08f;
    return m;
}

static void test_still(void) {
    mdc_motion_t *m = standing();
    mdc_tquality_t q;
    T_CHECK(m && mdc_tquality(m, HIS, GAP, &q) == MDC_OK, "scores");
    T_CHECK(q.seam_pos == 0 && q.seam_vel == 0 && q.seam_acc == 0, "still: seams %g %g %g",
            q.seam_pos, q.seam_vel, q.seam_acc);
    T_CHECK(q.floor_depth == 0 && q.floor_below == 0 && q.skating == 0,
            "still: depth %g below %g skating %g", q.floor_depth, q.floor_below, q.skating);
    mdc_motion_free(m);
}

static void test_dip_and_slide(void) {
    mdc_motion_t *m = standing();
    /* the left ankle 3 cm under the floor for 2 generated frames */
    mdc_motion_at(m, HIS + 3, L_ANKLE)[1] = 0.05f;
    mdc_motion_at(m, HIS + 4, L_ANKLE)[1] = 0.05f;
    /* the right ankle slides 2 cm a frame (1 m/s) on the floor through the gap and after */
    for (int f = HIS; f < N; f++) mdc_motion_at(m, f, R_ANKLE)[0] += 0.02f * (float) (f - HIS + 1);
    mdc_tquality_t q;
    T_CHECK(mdc_tquality(m, HIS, GAP, &q) == MDC_OK, "scores");
    T_CLOSE(q.floor_depth, 0.03, 1e-6);
    T_CLOSE(q.floor_below, 2.0 / GAP, 1e-12);
    mdc_skate_params_t sp = mdc_skate_default_params();
    double sk = mdc_metric_skating(m, HIS, GAP, 0.08f, &sp);
    T_CHECK(q.skating > 0.5 && fabs(q.skating - sk) < 1e-12, "skating %g, metrics.h says %g",
            q.skating, sk);
    mdc_seam_stats_t st;
    mdc_transition_seams(m, HIS, GAP, &st);
    T_CHECK(q.seam_pos == fmax(st.pos_jump[0], st.pos_jump[1]) &&
                q.seam_vel == fmax(st.vel_jump[0], st.vel_jump[1]) &&
                q.seam_acc == fmax(st.acc_jump[0], st.acc_jump[1]),
            "seams are the worse of mdc_transition_seams' two");
    T_CHECK(q.seam_pos > 0.019 && q.seam_pos < 0.021, "entry seam: the 2 cm slide, got %g",
            q.seam_pos);
    /* mdc_metric_floor over the whole motion would take the dip as the floor: depth 0 */
    T_CHECK(mdc_metric_floor(m) < 0.051, "whole-motion floor %g is the dip", mdc_metric_floor(m));
    printf("  depth %.3f m, below %.2f, skating %.2f, seams %.3f m %.2f m/s %.1f m/s^2\n",
           q.floor_depth, q.floor_below, q.skating, q.seam_pos, q.seam_vel, q.seam_acc);
    mdc_motion_free(m);
}

static void test_refusals(void) {
    mdc_motion_t *m = standing();
    mdc_tquality_t q;
    T_CHECK(mdc_tquality(m, HIS, N, &q) == MDC_EINVAL, "gap past the end");
    T_CHECK(mdc_tquality(m, -1, GAP, &q) == MDC_EINVAL, "negative his");
    T_CHECK(mdc_tquality(m, HIS, 0, &q) == MDC_EINVAL, "empty gap");
    T_CHECK(mdc_tquality(m, 0, N, &q) == MDC_OK, "nothing known: the whole motion's floor");
    mdc_motion_free(m);
}

int main(void) {
    T_RUN(test_still);
    T_RUN(test_dip_and_slide);
    T_RUN(test_refusals);
    return T_DONE();
}
