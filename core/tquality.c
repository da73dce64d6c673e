/*
 * tquality.c - per-transition quality figures (tquality.h): a composition of the seam,
 * floor-penetration and skating functions of core/transition.h and core/metrics.h, so the
 * daemon and the real-motion reference call one definition. Nothing is computed here that
 * those functions do not compute; this file only chooses the frames and the floor.
 */
#include "tquality.h"

#include <string.h>

#include "metrics.h"
#include "skeleton.h"
#include "status.h"
#include "transition.h"

/* The floor of the known frames: the lower of mdc_metric_floor over each known part. */
static int known_floor(const mdc_motion_t *m, int his, int gap, double *floor_y) {
    int parts[2][2] = {{0, his}, {his + gap, m->n_frames - his - gap}};
    int any = 0;
    for (int k = 0; k < 2; k++) {
        if (parts[k][1] <= 0) continue;
        mdc_motion_t *s = mdc_motion_slice(m, parts[k][0], parts[k][1]);
        if (!s) return MDC_ENOMEM;
        double y = mdc_metric_floor(s);
        mdc_motion_free(s);
        if (!any || y < *floor_y) *floor_y = y;
        any = 1;
    }
    if (!any) *floor_y = mdc_metric_floor(m);
    return MDC_OK;
}

int mdc_tquality(const mdc_motion_t *m, int his, int gap, mdc_tquality_t *out) {
    memset(out, 0, sizeof *out);
    if (!m || m->n_joints != MDC_H36M_JOINTS || his < 0 || gap < 1 || his + gap > m->n_frames)
        return MDC_EINVAL;
    mdc_seam_stats_t st;
    mdc_transition_seams(m, his, gap, &st);
    for (int s = 0; s < 2; s++) {
        if (st.pos_jump[s] > out->seam_pos) out->seam_pos = st.pos_jump[s];
        if (st.vel_jump[s] > out->seam_vel) out->seam_vel = st.vel_jump[s];
        if (st.acc_jump[s] > out->seam_acc) out->seam_acc = st.acc_jump[s];
    }
    double fl = 0;
    int rc = known_floor(m, his, gap, &fl);
    if (rc < 0) return rc;
    out->floor_depth =
        mdc_metric_penetration(m, his, gap, fl, MDC_TQUALITY_FLOOR_TOL, &out->floor_below);
    mdc_skate_params_t sp = mdc_skate_default_params();
    out->skating = mdc_metric_skating(m, his, gap, fl, &sp);
    return MDC_OK;
}
