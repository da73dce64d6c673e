/*
 * compose.c - many clips, one sequence: trim, resample, place, one transition per junction.
 *
 * Design. Everything specific to a composition happens before sampling: clips are trimmed
 * and resampled to the model rate once, then placed one after another (clip k+1 relative to
 * the placed clip k), so every junction's transition sees its two neighbours exactly as they
 * will appear in the output and copies their frames bit for bit. The junctions are then
 * independent transitions; this module only gathers their jobs into one array (so one
 * mdc_sample_jobs call batches all of them) and advances them stage by stage. Junctions whose
 * gaps need fewer windows finish earlier and simply drop out of the job array.
 */
#include "compose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "skeleton.h"

struct mdc_compose {
    const mdc_engine_t *eng;
    mdc_compose_params_t p;
    int n;                 /* clips */
    mdc_motion_t **clips;  /* (n) trimmed, at the model rate, placed */
    int *gaps;             /* (n - 1) */
    mdc_transition_t **tr; /* (n - 1) */
    mdc_job_t **jobs;      /* gathered jobs of unfinished junctions */
    int jobs_cap;
    unsigned char *done;  /* (n - 1) junction finished */
    mdc_placement_t *how; /* (n) the placement each clip got (clip 0: none) */
};

static const char *const k_place_names[] = {"none", "translate", "align"};

int mdc_place_parse(const char *name) {
    for (int i = 0; i < 3; i++)
        if (name && strcmp(name, k_place_names[i]) == 0) return i;
    return -1;
}

const char *mdc_place_name(int place) {
    return place >= 0 && place < 3 ? k_place_names[place] : "unknown";
}

mdc_compose_params_t mdc_compose_default_params(void) {
    mdc_compose_params_t p;
    memset(&p, 0, sizeof p);
    p.tp = mdc_transition_default_params();
    p.place = MDC_PLACE_ALIGN;
    return p;
}

static uint64_t junction_seed(uint64_t seed, uint64_t k) {
    uint64_t z = seed ^ (0xD1B54A32D192ED03ull * (k + 1));
    z = (z ^ (z >> 32)) * 0xDABA0B6CB3B6A1F5ull;
    return z ^ (z >> 29);
}

/* Facing direction of a pose on the ground plane, as an angle about +Y: the forward vector
 * is left x up with left = left hip - right hip (docs/MOTION.md: left +X, facing +Z). */
static double heading(const float *pose) {
    const float *lh = pose + 3 * MDC_J_L_HIP, *rh = pose + 3 * MDC_J_R_HIP;
    double lx = lh[0] - rh[0], lz = lh[2] - rh[2];
    /* forward = (lx, 0, lz) x (0, 1, 0) = (-lz, 0, lx) */
    return atan2(-lz, lx); /* angle of forward measured from +Z towards +X */
}

/* Mean ground velocity (m/s, x and z) of the pelvis over frames [f0, f1] of m. */
static void ground_velocity(const mdc_motion_t *m, int f0, int f1, double v[2]) {
    v[0] = v[1] = 0;
    if (f0 < 0) f0 = 0;
    if (f1 > m->n_frames - 1) f1 = m->n_frames - 1;
    if (f1 <= f0) return;
    const float *a = mdc_motion_at(m, f0, MDC_J_PELVIS), *b = mdc_motion_at(m, f1, MDC_J_PELVIS);
    double dt = (f1 - f0) / m->rate;
    v[0] = (b[0] - a[0]) / dt;
    v[1] = (b[2] - a[2]) / dt;
}

/* Rigid ground-plane motion of next so that it continues prev across a gap of `gap` frames:
 * p' = R(yaw) (p - c0) + target, heights untouched. */
static void place_clip(const mdc_motion_t *prev, mdc_motion_t *next, int gap, int place,
                       mdc_placement_t *how) {
    if (how) *how = (mdc_placement_t){0};
    if (place == MDC_PLACE_NONE) return;
    const double rate = next->rate;
    const int span = (int) lround(0.2 * rate) > 0 ? (int) lround(0.2 * rate) : 1;
    const float *last = mdc_motion_at(prev, prev->n_frames - 1, 0);
    const float *first = mdc_motion_at(next, 0, 0);
    double yaw = 0;
    if (place == MDC_PLACE_ALIGN) yaw = heading(last) - heading(first);
    /* Rotation by yaw about +Y taking forward angle h to h + yaw (angle from +Z towards +X):
     * x' = cos x + sin z, z' = -sin x + cos z. */
    const double cy = cos(yaw), sy = sin(yaw);
    double vp[2], vn[2], vr[2];
    ground_velocity(prev, prev->n_frames - 1 - span, prev->n_frames - 1, vp);
    ground_velocity(next, 0, span, vn);
    vr[0] = cy * vn[0] + sy * vn[1];
    vr[1] = -sy * vn[0] + cy * vn[1];
    double t = (gap + 1) / rate;
    if (t > MDC_COMPOSE_CARRY_S) t = MDC_COMPOSE_CARRY_S;
    const double c0[2] = {first[0 + 3 * MDC_J_PELVIS], first[2 + 3 * MDC_J_PELVIS]};
    const double target[2] = {last[3 * MDC_J_PELVIS + 0] + 0.5 * (vp[0] + vr[0]) * t,
                              last[3 * MDC_J_PELVIS + 2] + 0.5 * (vp[1] + vr[1]) * t};
    size_t n = (size_t) next->n_frames * next->n_joints;
    for (size_t i = 0; i < n; i++) {
        float *q = next->pos + 3 * i;
        double x = q[0] - c0[0], z = q[2] - c0[1];
        q[0] = (float) (cy * x + sy * z + target[0]);
        q[2] = (float) (-sy * x + cy * z + target[1]);
    }
    if (how) {
        how->yaw = yaw;
        how->dx = target[0] - (cy * c0[0] + sy * c0[1]);
        how->dz = target[1] - (-sy * c0[0] + cy * c0[1]);
    }
}

int mdc_compose_place(const mdc_motion_t *prev, mdc_motion_t *next, int gap, int place,
                      mdc_placement_t *how, mdc_error_t *err) {
    if (!prev || !next || prev->n_frames < 1 || next->n_frames < 1 ||
        prev->n_joints != MDC_H36M_JOINTS || next->n_joints != MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_EINVAL, "placement needs two 17-joint clips with frames");
    if (place < MDC_PLACE_NONE || place > MDC_PLACE_ALIGN)
        return mdc_error_set(err, MDC_EINVAL, "unknown placement %d", place);
    if (gap < 0) return mdc_error_set(err, MDC_EINVAL, "gap %d < 0", gap);
    place_clip(prev, next, gap, place, how);
    return MDC_OK;
}

void mdc_compose_apart(const mdc_motion_t *a, const mdc_motion_t *b, double *dist,
                       double *turn_deg) {
    const float *last = mdc_motion_at(a, a->n_frames - 1, 0), *first = mdc_motion_at(b, 0, 0);
    double dx = first[3 * MDC_J_PELVIS] - last[3 * MDC_J_PELVIS],
           dz = first[3 * MDC_J_PELVIS + 2] - last[3 * MDC_J_PELVIS + 2];
    *dist = sqrt(dx * dx + dz * dz);
    double t = heading(first) - heading(last);
    const double pi = 3.14159265358979323846;
    t = remainder(t, 2 * pi);
    *turn_deg = fabs(t) * 180 / pi;
}

void mdc_compose_free(mdc_compose_t *c) {
    if (!c) return;
    for (int k = 0; c->clips && k < c->n; k++) mdc_motion_free(c->clips[k]);
    for (int k = 0; c->tr && k < c->n - 1; k++) mdc_transition_free(c->tr[k]);
    free(c->clips);
    free(c->tr);
    free(c->gaps);
    free(c->jobs);
    free(c->done);
    free(c->how);
    free(c);
}

/* Clip k trimmed and at the model rate; errors prefixed "clip k". */
static int prepare_clip(const mdc_compose_clip_t *cl, int k, double rate, mdc_motion_t **out,
                        mdc_error_t *err) {
    *out = NULL;
    const mdc_motion_t *m = cl->m;
    if (!m) return mdc_error_set(err, MDC_EINVAL, "clip %d is missing", k);
    if (m->n_joints != MDC_H36M_JOINTS)
        return mdc_error_set(err, MDC_ESHAPE,
                             "clip %d has %d joints per frame, expected %d (Human3.6M layout)", k,
                             m->n_joints, MDC_H36M_JOINTS);
    if (!(m->rate > 0) || !isfinite(m->rate))
        return mdc_error_set(err, MDC_EINVAL, "clip %d has an invalid frame rate %g", k, m->rate);
    int first = cl->first, count = cl->count ? cl->count : m->n_frames - cl->first;
    if (first < 0 || count < 1 || first > m->n_frames - count)
        return mdc_error_set(err, MDC_ERANGE, "clip %d: trim [%d, %d) outside its %d frames", k,
                             first, first + (count > 0 ? count : 0), m->n_frames);
    mdc_motion_t *s = mdc_motion_slice(m, first, count);
    if (!s) return mdc_error_set(err, MDC_ENOMEM, "clip %d: out of memory", k);
    int rc = mdc_motion_check_finite(s, err);
    if (rc < 0) {
        mdc_motion_free(s);
        return mdc_error_prefix(err, rc, "clip %d", k);
    }
    if (fabs(s->rate - rate) < 1e-9) {
        *out = s;
        return MDC_OK;
    }
    rc = mdc_motion_resample(s, rate, out, err);
    mdc_motion_free(s);
    if (rc < 0) return mdc_error_prefix(err, rc, "clip %d: resampling to %g Hz", k, rate);
    return MDC_OK;
}

int mdc_compose_new(const mdc_engine_t *eng, const mdc_compose_clip_t *clips, int n_clips,
                    const int *gaps, const mdc_compose_params_t *p, mdc_compose_t **out,
                    mdc_error_t *err) {
    *out = NULL;
    if (!eng || !clips || !p || (n_clips > 1 && !gaps))
        return mdc_error_set(err, MDC_EINVAL, "compose: missing engine, clips or gaps");
    if (n_clips < 2 || n_clips > MDC_COMPOSE_MAX_CLIPS)
        return mdc_error_set(err, MDC_ERANGE, "compose needs 2 to %d clips, got %d",
                             MDC_COMPOSE_MAX_CLIPS, n_clips);
    if (p->place < MDC_PLACE_NONE || p->place > MDC_PLACE_ALIGN)
        return mdc_error_set(err, MDC_EINVAL, "unknown placement %d", p->place);
    for (int k = 0; k < n_clips - 1; k++)
        if (gaps[k] < 1 || gaps[k] > MDC_TRANSITION_MAX_GAP)
            return mdc_error_set(err, MDC_ERANGE, "gap %d (after clip %d) out of range [1, %d]",
                                 gaps[k], k, MDC_TRANSITION_MAX_GAP);
    const double rate = mdc_model_get_config(eng->model)->rate_hz;
    mdc_compose_t *c = calloc(1, sizeof *c);
    if (!c) return mdc_error_set(err, MDC_ENOMEM, "compose: out of memory");
    c->eng = eng;
    c->p = *p;
    c->n = n_clips;
    c->clips = calloc((size_t) n_clips, sizeof *c->clips);
    c->tr = calloc((size_t) n_clips, sizeof *c->tr);
    c->gaps = malloc(sizeof(int) * (size_t) n_clips);
    c->done = calloc((size_t) n_clips, 1);
    c->how = calloc((size_t) n_clips, sizeof *c->how);
    int rc = MDC_OK;
    if (!c->clips || !c->tr || !c->gaps || !c->done || !c->how) {
        rc = mdc_error_set(err, MDC_ENOMEM, "compose: out of memory");
        goto fail;
    }
    memcpy(c->gaps, gaps, sizeof(int) * (size_t) (n_clips - 1));
    for (int k = 0; k < n_clips; k++) {
        if ((rc = prepare_clip(&clips[k], k, rate, &c->clips[k], err)) < 0) goto fail;
        if (k > 0) place_clip(c->clips[k - 1], c->clips[k], gaps[k - 1], p->place, &c->how[k]);
    }
    for (int k = 0; k < n_clips - 1; k++) {
        mdc_transition_params_t tp = p->tp;
        tp.gap = gaps[k];
        tp.sample.seed = junction_seed(p->tp.sample.seed, (uint64_t) k);
        rc = mdc_transition_new(eng, c->clips[k], c->clips[k + 1], &tp, &c->tr[k], err);
        if (rc < 0) {
            rc = mdc_error_prefix(err, rc, "junction %d (clip %d -> clip %d)", k, k, k + 1);
            goto fail;
        }
        int jobs = p->tp.n_samples;
        c->jobs_cap += jobs;
    }
    c->jobs = calloc((size_t) c->jobs_cap + 1, sizeof *c->jobs);
    if (!c->jobs) {
        rc = mdc_error_set(err, MDC_ENOMEM, "compose: out of memory");
        goto fail;
    }
    *out = c;
    return MDC_OK;
fail:
    mdc_compose_free(c);
    return rc;
}

int mdc_compose_n_clips(const mdc_compose_t *c) {
    return c->n;
}
int mdc_compose_n_samples(const mdc_compose_t *c) {
    return c->p.tp.n_samples;
}
double mdc_compose_rate(const mdc_compose_t *c) {
    return mdc_model_get_config(c->eng->model)->rate_hz;
}

int mdc_compose_placement(const mdc_compose_t *c, int k, mdc_placement_t *out) {
    if (!c || !out || k < 0 || k >= c->n) return MDC_EINVAL;
    *out = c->how[k];
    return MDC_OK;
}

const mdc_motion_t *mdc_compose_clip(const mdc_compose_t *c, int k) {
    return k >= 0 && k < c->n ? c->clips[k] : NULL;
}

mdc_transition_t *mdc_compose_junction(mdc_compose_t *c, int k) {
    return k >= 0 && k < c->n - 1 ? c->tr[k] : NULL;
}

int mdc_compose_layout(const mdc_compose_t *c, int *parts) {
    int total = 0;
    for (int k = 0; k < c->n; k++) {
        int f = c->clips[k]->n_frames;
        if (parts) parts[2 * k] = f;
        total += f;
        if (k < c->n - 1) {
            if (parts) parts[2 * k + 1] = c->gaps[k];
            total += c->gaps[k];
        }
    }
    return total;
}

int mdc_compose_jobs(mdc_compose_t *c, mdc_job_t ***jobs) {
    int n = 0;
    for (int k = 0; k < c->n - 1; k++) {
        if (c->done[k]) continue;
        mdc_job_t **j;
        int m = mdc_transition_jobs(c->tr[k], &j);
        for (int i = 0; i < m && n < c->jobs_cap; i++) c->jobs[n++] = j[i];
    }
    *jobs = c->jobs;
    return n;
}

int mdc_compose_next(mdc_compose_t *c, mdc_error_t *err) {
    int more = 0;
    for (int k = 0; k < c->n - 1; k++) {
        if (c->done[k]) continue;
        int rc = mdc_transition_next(c->tr[k], err);
        if (rc < 0) return mdc_error_prefix(err, rc, "junction %d", k);
        if (rc == 0)
            c->done[k] = 1;
        else
            more = 1;
    }
    return more;
}

int mdc_compose_steps_total(const mdc_compose_t *c) {
    int t = 0;
    for (int k = 0; k < c->n - 1; k++) t += mdc_transition_steps_total(c->tr[k]);
    return t;
}

int mdc_compose_steps_done(const mdc_compose_t *c) {
    int t = 0;
    for (int k = 0; k < c->n - 1; k++) t += mdc_transition_steps_done(c->tr[k]);
    return t;
}

int mdc_compose_gap(const mdc_compose_t *c, int k, int sample, mdc_motion_t **out,
                    mdc_error_t *err) {
    *out = NULL;
    if (k < 0 || k >= c->n - 1)
        return mdc_error_set(err, MDC_ERANGE, "junction %d out of range [0, %d)", k, c->n - 1);
    mdc_motion_t *m = NULL;
    int rc = mdc_transition_result(c->tr[k], sample, &m, err);
    if (rc < 0) return mdc_error_prefix(err, rc, "junction %d", k);
    int his, gap;
    mdc_transition_layout(c->tr[k], &his, &gap, NULL);
    *out = mdc_motion_slice(m, his, gap);
    mdc_motion_free(m);
    return *out ? MDC_OK : mdc_error_set(err, MDC_ENOMEM, "out of memory");
}

int mdc_compose_result(const mdc_compose_t *c, int sample, mdc_motion_t **out, mdc_error_t *err) {
    *out = NULL;
    int total = mdc_compose_layout(c, NULL);
    mdc_motion_t *m = mdc_motion_new(total, MDC_H36M_JOINTS, mdc_compose_rate(c));
    if (!m) return mdc_error_set(err, MDC_ENOMEM, "out of memory for %d frames", total);
    const size_t fsz = sizeof(float) * 3 * MDC_H36M_JOINTS;
    int at = 0;
    for (int k = 0; k < c->n; k++) {
        memcpy(mdc_motion_at(m, at, 0), c->clips[k]->pos, fsz * (size_t) c->clips[k]->n_frames);
        at += c->clips[k]->n_frames;
        if (k == c->n - 1) break;
        mdc_motion_t *g = NULL;
        int rc = mdc_compose_gap(c, k, sample, &g, err);
        if (rc < 0) {
            mdc_motion_free(m);
            return rc;
        }
        memcpy(mdc_motion_at(m, at, 0), g->pos, fsz * (size_t) g->n_frames);
        at += g->n_frames;
        mdc_motion_free(g);
    }
    *out = m;
    return MDC_OK;
}

int mdc_compose_seams(const mdc_compose_t *c, const mdc_motion_t *result, mdc_seam_stats_t *seams,
                      mdc_error_t *err) {
    int total = mdc_compose_layout(c, NULL);
    if (!result || result->n_frames != total)
        return mdc_error_set(err, MDC_ESHAPE, "result has %d frames, the composition %d",
                             result ? result->n_frames : 0, total);
    int at = 0;
    for (int k = 0; k < c->n - 1; k++) {
        at += c->clips[k]->n_frames;
        mdc_transition_seams(result, at, c->gaps[k], &seams[k]);
        at += c->gaps[k];
    }
    return MDC_OK;
}

int mdc_compose_run(const mdc_engine_t *eng, mdc_ctx_t *ctx, mdc_compose_t *c,
                    mdc_progress_fn progress, mdc_cancel_fn cancel, void *user_data,
                    mdc_error_t *err) {
    for (;;) {
        mdc_job_t **jobs;
        int n = mdc_compose_jobs(c, &jobs);
        if (n == 0) return MDC_OK;
        int rc = mdc_sample_jobs(eng->model, ctx, jobs, n, progress, cancel, user_data, err);
        if (rc < 0) return rc;
        rc = mdc_compose_next(c, err);
        if (rc <= 0) return rc;
    }
}
