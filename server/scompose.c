/*
 * scompose.c - `compose` in mdcd: a composition driven junction by junction (see scompose.h).
 *
 * Design. The composition itself (trim, resample, place, one transition per junction) is
 * core/compose.c's, built exactly as `mdc compose` builds it, so the clip bodies and, up to
 * batch-shape rounding, the junctions equal the offline result. This module only drives the
 * junctions through the worker's batches instead of mdc_compose_run: it hands out whole
 * junctions' jobs in index order within the rows it is given, advances each junction when
 * its stage is complete (mdc_compose_next would advance them all together), and streams the
 * composed sequence in order as its prefix becomes final. Each sample keeps one buffer of the
 * whole sequence, filled part by part; it is what frames are sent from, what the IMU runs
 * over (a view of its known prefix, no copy) and what the seams are measured on at the end.
 */
#include "scompose.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"
#include "metrics.h"
#include "footfix.h"
#include "rigconn.h"
#include "skeleton.h"
#include "spline.h"

struct srv_compose {
    mdc_compose_t *c;
    mdc_motion_t **inputs; /* (n) the request's clips at their own rate, untrimmed */
    int n;                 /* clips */
    int samples;
    int n_imu;
    int *parts;           /* (2n - 1) frame counts: clip, gap, clip, ... */
    int total;            /* frames per sample */
    unsigned char *jdone; /* (n - 1) junction finished */
    int next_part;        /* first part not streamed yet */
    int known;            /* frames of the sequence known (and streamed) so far */
    mdc_motion_t **seq;   /* (samples) the whole sequence, filled up to `known` */
    int *imu_sent;        /* (samples, n_imu) IMU samples streamed */
    long long frames_sent, imu_rows;
    /* on a rig (output rotations or both, rigconn.h): the sequence's rig frames per sample,
     * solved junction by junction as the parts become final */
    int on_rig, J;
    float **rot, **root;          /* (samples) (total, J, 4) and (total, 3) */
    mdc_proto_rig_seam_t *rseams; /* (samples, 2 (n - 1)) */
    mdc_proto_rig_p95_t *p95;     /* (samples) */
    double *yaw, *dx, *dz;        /* (n) how core/compose.c placed each clip */
    /* foot contacts (request "contacts"): per sample, filled with the known prefix */
    unsigned char **ct; /* (samples) (total) bit 0 left, bit 1 right */
    int *ct_in;         /* (samples, 2) hysteresis state after the known prefix */
    double *floor_;     /* (n) lowest ankle of each placed clip */
};

/* ------------------------------------------------------------------ IMU set-up */

/* Mounting rotation quaternion (w, x, y, z) -> the sensor axes in the segment frame, as the
 * columns of the rotation matrix. */
static void quat_to_mount(const float q[4], double m[3][3]) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double n = sqrt(w * w + x * x + y * y + z * z);
    if (n <= 0) n = 1, w = 1, x = y = z = 0;
    w /= n, x /= n, y /= n, z /= n;
    m[0][0] = 1 - 2 * (y * y + z * z), m[0][1] = 2 * (x * y - w * z), m[0][2] = 2 * (x * z + w * y);
    m[1][0] = 2 * (x * y + w * z), m[1][1] = 1 - 2 * (x * x + z * z), m[1][2] = 2 * (y * z - w * x);
    m[2][0] = 2 * (x * z - w * y), m[2][1] = 2 * (y * z + w * x), m[2][2] = 1 - 2 * (x * x + y * y);
}

int srv_imu_setup(const srv_request_t *r, int i, int smp, double motion_rate,
                  mdc_imu_sensor_t *sensor, mdc_imu_params_t *p, double *rate, mdc_error_t *err) {
    const mdc_proto_imu_spec_t *sp = &r->preq.imu[i];
    int rc = mdc_imu_sensor_init(sensor, sp->joint, err);
    if (rc < 0) return rc;
    snprintf(sensor->name, sizeof sensor->name, "%.31s", sp->name);
    rc = mdc_imu_hw_preset(sp->preset[0] ? sp->preset : "ideal", &sensor->hw, err);
    if (rc < 0) return rc;
    if (sp->segment >= 0) sensor->segment = sp->segment; /* same order as core (proto test) */
    sensor->hw.temperature = sp->temperature;
    mdc_imu_hw_set_range(&sensor->hw, sp->acc_range_g, sp->gyro_range_dps);
    for (int k = 0; k < 3; k++) sensor->offset[k] = sp->offset[k];
    quat_to_mount(sp->rotation, sensor->mount);
    *p = mdc_imu_default_params();
    /* Per sensor and sample: the client's seed, or one derived from the request's. */
    uint64_t base =
        sp->has_seed ? sp->seed : r->seed ^ (0x9E3779B97F4A7C15ull * (uint64_t) (i + 1));
    p->seed = base + 0xD1B54A32D192ED03ull * (uint64_t) smp;
    p->magnetometer = sp->mag;
    p->free_accel = sp->free_accel;
    *rate = sp->rate > 0 ? sp->rate : motion_rate;
    return MDC_OK;
}

/* ------------------------------------------------------------------ life cycle */

void srv_compose_free(srv_compose_t *cs) {
    if (!cs) return;
    mdc_compose_free(cs->c);
    for (int k = 0; cs->inputs && k < cs->n; k++) mdc_motion_free(cs->inputs[k]);
    for (int s = 0; cs->seq && s < cs->samples; s++) mdc_motion_free(cs->seq[s]);
    free(cs->inputs);
    free(cs->seq);
    free(cs->parts);
    free(cs->jdone);
    free(cs->imu_sent);
    for (int s = 0; cs->rot && s < cs->samples; s++) free(cs->rot[s]);
    for (int s = 0; cs->root && s < cs->samples; s++) free(cs->root[s]);
    free(cs->rot), free(cs->root), free(cs->rseams), free(cs->p95);
    free(cs->yaw), free(cs->dx), free(cs->dz);
    for (int s = 0; cs->ct && s < cs->samples; s++) free(cs->ct[s]);
    free(cs->ct), free(cs->ct_in), free(cs->floor_);
    free(cs);
}

/* Foot contacts of frames [first, at) of sample s, as rig_wire.h's mdc_rig_wire_contacts
 * finds them for a complete (footfix.h thresholds, backward speed), with each clip's own floor
 * and the floor interpolated across each gap; the hysteresis state carries over from the
 * frames streamed before, so the result does not depend on how the parts arrive. */
static void contacts(srv_compose_t *cs, int s, int first, int at) {
    static const int ank[2] = {MDC_J_L_ANKLE, MDC_J_R_ANKLE};
    mdc_footfix_params_t p = mdc_footfix_default_params();
    const mdc_motion_t *m = cs->seq[s];
    for (int f = first; f < at; f++) {
        /* the part of frame f and its floor */
        int part = 0, start = 0;
        while (part < 2 * cs->n - 2 && f >= start + cs->parts[part]) start += cs->parts[part++];
        double fl = cs->floor_[part / 2];
        if (part % 2 == 1) {
            double u = (f - start + 1.0) / (cs->parts[part] + 1.0);
            fl = cs->floor_[part / 2] + u * (cs->floor_[part / 2 + 1] - cs->floor_[part / 2]);
        }
        unsigned char c = 0;
        for (int k = 0; k < 2; k++) {
            const float *a = mdc_motion_at(m, f, ank[k]);
            const float *b = mdc_motion_at(m, f > 0 ? f - 1 : (at > 1 ? 1 : 0), ank[k]);
            double dx = (double) a[0] - b[0], dz = (double) a[2] - b[2];
            double v = cs->total > 1 ? sqrt(dx * dx + dz * dz) * m->rate : 0, h = a[1] - fl;
            int *in = &cs->ct_in[2 * s + k];
            *in = !*in ? h < p.on_height && v < p.on_speed : !(h > p.off_height || v > p.off_speed);
            c |= (unsigned char) (*in << k);
        }
        cs->ct[s][f] = c;
    }
}

static int contacts_start(srv_compose_t *cs, mdc_error_t *err) {
    cs->ct = calloc((size_t) cs->samples, sizeof *cs->ct);
    cs->ct_in = calloc((size_t) cs->samples * 2, sizeof *cs->ct_in);
    cs->floor_ = calloc((size_t) cs->n, sizeof *cs->floor_);
    if (!cs->ct || !cs->ct_in || !cs->floor_)
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int s = 0; s < cs->samples; s++)
        if (!(cs->ct[s] = calloc((size_t) cs->total, 1)))
            return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int k = 0; k < cs->n; k++) {
        const mdc_motion_t *c = mdc_compose_clip(cs->c, k);
        double fl = INFINITY;
        for (int f = 0; f < c->n_frames; f++)
            fl = fmin(fl, fmin(mdc_motion_at(c, f, MDC_J_L_ANKLE)[1],
                               mdc_motion_at(c, f, MDC_J_R_ANKLE)[1]));
        cs->floor_[k] = isfinite(fl) ? fl : 0;
    }
    return MDC_OK;
}

/* The rig part of clip k (placed, at the model rate; its rows from the rig clip). */
static mdc_rig_part_t clip_part(const srv_request_t *r, int k) {
    const srv_compose_t *cs = r->cs;
    mdc_rig_part_t p = {.pos = mdc_compose_clip(cs->c, k),
                        .bvh = r->rig_clips[k],
                        .map = r->rig->w->map,
                        .t0 = 0,
                        .yaw = cs->yaw[k],
                        .dx = cs->dx[k],
                        .dz = cs->dz[k]};
    return p;
}

/* Solves the rig frames of part `part` (clip 0, or gap k with clip k + 1) of sample s, which
 * start at frame `at` of the sequence. */
static int rig_part(srv_request_t *r, int s, int part, int at, mdc_error_t *err) {
    srv_compose_t *cs = r->cs;
    const int J = cs->J, k = part / 2;
    double t0 = srv_now(), rate = mdc_compose_rate(cs->c);
    int rc;
    if (part == 0) {
        mdc_rig_part_t p = clip_part(r, 0);
        rc = srv_rigconn_solve_parts(r, &p, 1, rate, cs->rot[s], cs->root[s], NULL, err);
    } else {
        /* clip k, gap k, clip k + 1: the gap and clip k + 1 are new; clip k's frames (the
         * same rows again) are dropped */
        int nk = cs->parts[part - 1], ng = cs->parts[part], nk1 = cs->parts[part + 1];
        mdc_motion_t gap = {ng, MDC_H36M_JOINTS, rate, cs->seq[s]->pos + (size_t) at * 51};
        mdc_rig_part_t p[3] = {clip_part(r, k), {.pos = &gap}, clip_part(r, k + 1)};
        int n = nk + ng + nk1;
        float *q = malloc(sizeof(float) * 4 * (size_t) J * (size_t) n);
        float *t = malloc(sizeof(float) * 3 * (size_t) n);
        rc = q && t
                 ? srv_rigconn_solve_parts(r, p, 3, rate, q, t,
                                           cs->rseams + (size_t) s * 2 * (cs->n - 1) + 2 * k, err)
                 : mdc_error_set(err, MDC_ENOMEM, "out of memory");
        if (rc == MDC_OK) {
            memcpy(cs->rot[s] + (size_t) at * J * 4, q + (size_t) nk * J * 4,
                   sizeof(float) * 4 * (size_t) J * (size_t) (ng + nk1));
            memcpy(cs->root[s] + (size_t) at * 3, t + (size_t) nk * 3,
                   sizeof(float) * 3 * (size_t) (ng + nk1));
        }
        free(q), free(t);
    }
    r->rig_s += srv_now() - t0;
    return rc < 0 ? mdc_error_prefix(err, rc, "junction %d on the rig", k) : MDC_OK;
}

/* The rig buffers of a compose with rotation output, the clips' placement. */
static int rig_start(srv_request_t *r, srv_compose_t *cs, mdc_error_t *err) {
    cs->on_rig = 1;
    cs->J = r->rig->w->n_joints;
    cs->rot = calloc((size_t) cs->samples, sizeof *cs->rot);
    cs->root = calloc((size_t) cs->samples, sizeof *cs->root);
    cs->rseams = calloc((size_t) cs->samples * 2 * (size_t) cs->n, sizeof *cs->rseams);
    cs->p95 = calloc((size_t) cs->samples, sizeof *cs->p95);
    cs->yaw = calloc((size_t) cs->n, sizeof(double));
    cs->dx = calloc((size_t) cs->n, sizeof(double));
    cs->dz = calloc((size_t) cs->n, sizeof(double));
    if (!cs->rot || !cs->root || !cs->rseams || !cs->p95 || !cs->yaw || !cs->dx || !cs->dz)
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int s = 0; s < cs->samples; s++) {
        cs->rot[s] = malloc(sizeof(float) * 4 * (size_t) cs->J * (size_t) cs->total);
        cs->root[s] = malloc(sizeof(float) * 3 * (size_t) cs->total);
        if (!cs->rot[s] || !cs->root[s]) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    /* the placement each clip got (core/compose.h), as rig.h's parts take it */
    for (int k = 0; k < cs->n; k++) {
        mdc_placement_t how = {0};
        mdc_compose_placement(cs->c, k, &how); /* k is in range: no error */
        cs->yaw[k] = how.yaw, cs->dx[k] = how.dx, cs->dz[k] = how.dz;
    }
    mdc_proto_rig_p95_t p = srv_rigconn_p95(r);
    for (int s = 0; s < cs->samples; s++) cs->p95[s] = p;
    return MDC_OK;
}

/* Frames a clip of `count` frames at `rate` has at the model rate (mdc_motion_resample's
 * count), for the context check below. */
static int frames_at(int count, double rate, double model_rate) {
    if (fabs(rate - model_rate) <= 1e-9 * model_rate) return count;
    return (int) floor((count - 1) * model_rate / rate + 1e-9) + 1;
}

/* The clip that is too short for a junction's context, named, before the engine's own check
 * (which names the junction): a client fixes a clip, not a junction. */
static int check_context(const srv_request_t *r, const mdc_model_config_t *cfg, mdc_error_t *err) {
    const mdc_proto_request_t *q = &r->preq;
    int his = q->context_a > 0 ? q->context_a : cfg->t_his;
    int fut = q->context_b > 0 ? q->context_b : cfg->t_fut;
    for (int k = 0; k < q->n_clips; k++) {
        const mdc_proto_clip_t *cl = &q->clips[k];
        double rate = cl->rate > 0 ? cl->rate : (double) cfg->rate_hz;
        int have = frames_at(cl->trim_count, rate, cfg->rate_hz);
        int need = 0;
        const char *what = "";
        if (k < q->n_clips - 1 && his > need)
            need = his, what = "context_a, before the gap after it";
        if (k > 0 && fut > need) need = fut, what = "context_b, after the gap before it";
        if (have < need)
            return mdc_error_set(err, MDC_ESHAPE,
                                 "clip %d: %d frames at %d Hz after trimming and resampling, "
                                 "fewer than the %d frames of context it must give (%s)",
                                 k, have, cfg->rate_hz, need, what);
    }
    return MDC_OK;
}

static int stream(srv_request_t *r, srv_outq_t *out, int chunk, mdc_error_t *err);

int srv_compose_start(srv_request_t *r, srv_outq_t *out, int chunk, int *proto_code,
                      mdc_error_t *err) {
    const mdc_proto_request_t *q = &r->preq;
    const mdc_engine_t *eng = r->model->eng;
    const mdc_model_config_t *cfg = mdc_model_get_config(eng->model);
    *proto_code = MDC_PROTO_EINTERNAL;
    srv_compose_t *cs = calloc(1, sizeof *cs);
    if (!cs) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    const int n = q->n_clips;
    cs->n = n;
    cs->samples = q->samples;
    cs->n_imu = q->n_imu;
    cs->inputs = calloc((size_t) n, sizeof *cs->inputs);
    cs->parts = calloc((size_t) 2 * n, sizeof *cs->parts);
    cs->jdone = calloc((size_t) n, 1);
    cs->seq = calloc((size_t) q->samples, sizeof *cs->seq);
    cs->imu_sent = calloc((size_t) q->samples * (size_t) (q->n_imu + 1), sizeof *cs->imu_sent);
    mdc_compose_clip_t *clips = calloc((size_t) n, sizeof *clips);
    int rc = MDC_OK;
    if (!cs->inputs || !cs->parts || !cs->jdone || !cs->seq || !cs->imu_sent || !clips) {
        rc = mdc_error_set(err, MDC_ENOMEM, "out of memory for %d clips", n);
        goto fail;
    }
    if ((rc = check_context(r, cfg, err)) < 0) {
        *proto_code = MDC_PROTO_EUNSUPPORTED;
        goto fail;
    }
    for (int k = 0; k < n; k++) {
        const mdc_proto_clip_t *cl = &q->clips[k];
        double rate = cl->rate > 0 ? cl->rate : (double) cfg->rate_hz;
        mdc_motion_t *m = mdc_motion_new(cl->n_frames, MDC_H36M_JOINTS, rate);
        if (!m) {
            rc = mdc_error_set(err, MDC_ENOMEM, "out of memory for clip %d", k);
            goto fail;
        }
        memcpy(m->pos, cl->frames, sizeof(float) * (size_t) cl->n_frames * MDC_H36M_JOINTS * 3);
        cs->inputs[k] = m;
        /* Trims go to the core as offsets, as `mdc compose --trim` passes them. */
        clips[k] = (mdc_compose_clip_t){m, cl->trim_first, cl->trim_count};
    }
    mdc_compose_params_t cp = mdc_compose_default_params();
    cp.tp.n_samples = q->samples;
    cp.tp.his = q->context_a;
    cp.tp.fut = q->context_b;
    cp.tp.pad = q->padding;
    cp.tp.sample.sampler = q->sampler;
    cp.tp.sample.steps = q->steps;
    cp.tp.sample.eta = q->eta;
    if (q->temperature >= 0) cp.tp.sample.temperature = q->temperature;
    cp.tp.sample.seed = r->seed;
    cp.place = q->place == MDC_PROTO_PLACE_NONE        ? MDC_PLACE_NONE
               : q->place == MDC_PROTO_PLACE_TRANSLATE ? MDC_PLACE_TRANSLATE
                                                       : MDC_PLACE_ALIGN;
    rc = mdc_compose_new(eng, clips, n, q->gaps, &cp, &cs->c, err);
    if (rc < 0) {
        /* The request parsed, so what the engine refuses is a request this model cannot
         * serve (as for complete: `unsupported`), or numeric trouble. */
        *proto_code = rc == MDC_ENUMERIC ? MDC_PROTO_ENOT_FINITE
                      : rc == MDC_ENOMEM ? MDC_PROTO_EINTERNAL
                                         : MDC_PROTO_EUNSUPPORTED;
        goto fail;
    }
    cs->total = mdc_compose_layout(cs->c, cs->parts);
    for (int s = 0; s < q->samples; s++) {
        cs->seq[s] = mdc_motion_new(cs->total, MDC_H36M_JOINTS, mdc_compose_rate(cs->c));
        if (!cs->seq[s]) {
            rc = mdc_error_set(err, MDC_ENOMEM, "out of memory for %d frames", cs->total);
            goto fail;
        }
    }
    free(clips);
    r->cs = cs;
    if ((r->rig && q->output != MDC_PROTO_OUT_POSITIONS && (rc = rig_start(r, cs, err)) < 0) ||
        (q->contacts && (rc = contacts_start(cs, err)) < 0)) {
        r->cs = NULL;
        srv_compose_free(cs);
        return rc;
    }
    rc = stream(r, out, chunk, err);
    if (rc < 0) {
        r->cs = NULL;
        srv_compose_free(cs);
        *proto_code = MDC_PROTO_EINTERNAL;
        return rc;
    }
    return MDC_OK;
fail:
    free(clips);
    srv_compose_free(cs);
    return rc;
}

/* ------------------------------------------------------------------ jobs */

int srv_compose_min_rows(const srv_request_t *r) {
    return r->preq.samples > 0 ? r->preq.samples : 1;
}

int srv_compose_gather(srv_request_t *r, mdc_job_t **jobs, int n, int limit) {
    srv_compose_t *cs = r->cs;
    for (int k = 0; k < cs->n - 1; k++) {
        if (cs->jdone[k]) continue;
        mdc_job_t **j = NULL;
        int m = mdc_transition_jobs(mdc_compose_junction(cs->c, k), &j), live = 0;
        for (int i = 0; i < m; i++) live += !mdc_job_done(j[i]);
        if (live == 0) continue;
        if (n + live > limit) break; /* whole junctions only, in order: earlier parts first */
        for (int i = 0; i < m; i++)
            if (!mdc_job_done(j[i])) jobs[n++] = j[i];
    }
    return n;
}

/* ------------------------------------------------------------------ streaming */

static int emit(srv_outq_t *out, srv_msg_t *m, mdc_error_t *err) {
    if (!m) return mdc_error_set(err, MDC_ENOMEM, "out of memory encoding a message");
    srv_outq_push(out, m);
    return MDC_OK;
}

/* Frames [first, first + count) of sample smp, in chunks. */
static int send_frames(srv_request_t *r, srv_outq_t *out, int chunk, int smp, int first, int count,
                       mdc_error_t *err) {
    const mdc_motion_t *m = r->cs->seq[smp];
    const srv_compose_t *cs = r->cs;
    for (int f = first; f < first + count && !atomic_load(&r->stop); f += chunk) {
        int nf = first + count - f < chunk ? first + count - f : chunk;
        int rc;
        if (!cs->on_rig && !cs->ct) {
            rc = emit(out, srv_wire_frames(r, m, smp, f, nf), err);
        } else {
            srv_wire_rows_t rows = {
                .pos = r->preq.output != MDC_PROTO_OUT_ROTATIONS ? m->pos + (size_t) f * 51 : NULL,
                .n_rig = cs->on_rig ? cs->J : 0,
                .rot = cs->on_rig ? cs->rot[smp] + (size_t) f * cs->J * 4 : NULL,
                .root = cs->on_rig ? cs->root[smp] + (size_t) f * 3 : NULL,
                .contacts = cs->ct ? cs->ct[smp] + f : NULL,
            };
            rc = emit(out, srv_wire_frames_rows(r, &rows, smp, f, nf, m->rate), err);
            /* binary with both: the kind-1 positions message follows the kind-3 one */
            if (rc == MDC_OK && cs->on_rig && rows.pos &&
                r->preq.encoding == MDC_PROTO_ENC_BINARY) {
                rows.n_rig = 0;
                rc = emit(out, srv_wire_frames_rows(r, &rows, smp, f, nf, m->rate), err);
            }
        }
        if (rc < 0) return rc;
        if (r->t_first_frame == 0) {
            r->t_first_frame = srv_now();
            srv_metrics_observe(SRV_H_TTFF, r->t_first_frame - r->t_recv);
        }
        srv_metrics_count(SRV_C_FRAMES, (uint64_t) nf);
        r->cs->frames_sent += nf;
    }
    return MDC_OK;
}

/* Sends, for sample smp, the IMU samples of every sensor that the known prefix makes final. */
static int send_imu(srv_request_t *r, srv_outq_t *out, int chunk, int smp, mdc_error_t *err) {
    srv_compose_t *cs = r->cs;
    const mdc_motion_t *seq = cs->seq[smp];
    const int all = cs->known == cs->total;
    if (cs->known < MDC_SPLINE_MIN_SAMPLES) return MDC_OK;
    mdc_motion_t view = {cs->known, MDC_H36M_JOINTS, seq->rate, seq->pos};
    for (int i = 0; i < cs->n_imu && !atomic_load(&r->stop); i++) {
        mdc_imu_sensor_t sensor;
        mdc_imu_params_t p;
        double rate;
        int rc = srv_imu_setup(r, i, smp, seq->rate, &sensor, &p, &rate, err);
        if (rc < 0) return rc;
        /* a prefix shorter than the estimator's support sends nothing (holdback) anyway */
        if (view.n_frames < mdc_imu_min_frames(&p, seq->rate)) p.raw = 1;
        /* Samples at times up to (known - 1 - holdback) frames are final (scompose.h). */
        int *sent = &cs->imu_sent[(size_t) smp * cs->n_imu + i];
        int last = cs->known - 1 - (all ? 0 : SRV_COMPOSE_IMU_HOLDBACK);
        if (last < 0) continue;
        int upto = (int) floor(last * rate / seq->rate + 1e-9) + 1;
        if (upto <= *sent) continue;
        mdc_imu_output_t o;
        rc = mdc_imu_synth(&view, &sensor, 1, rate, &p, &o, err);
        if (rc < 0) return mdc_error_prefix(err, rc, "imu sensor %d (%s)", i, r->preq.imu[i].name);
        if (upto > o.n_samples) upto = o.n_samples;
        const int ch = r->preq.imu[i].mag ? 9 : 6;
        float *buf = malloc(sizeof(float) * (size_t) chunk * (size_t) ch);
        if (!buf) {
            mdc_imu_output_close(&o);
            return mdc_error_set(err, MDC_ENOMEM, "out of memory for IMU chunks");
        }
        for (int f = *sent; f < upto && !atomic_load(&r->stop); f += chunk) {
            int k = upto - f < chunk ? upto - f : chunk;
            for (int j = 0; j < k; j++)
                memcpy(buf + (size_t) j * ch, mdc_imu_at(&o, 0, f + j),
                       sizeof(float) * (size_t) ch);
            rc = emit(out, srv_wire_imu(r, smp, i, f, k, ch, o.rate, buf), err);
            if (rc < 0) break;
            *sent = f + k;
            cs->imu_rows += k;
            srv_metrics_count(SRV_C_IMU_SAMPLES, (uint64_t) k);
        }
        free(buf);
        mdc_imu_output_close(&o);
        if (rc < 0) return rc;
    }
    return MDC_OK;
}

/* Streams every part that is final and not sent yet: for each sample, its new frames, then
 * its IMU. Parts become final in order: clip 0 at once, gap k and clip k+1 with junction k. */
static int stream(srv_request_t *r, srv_outq_t *out, int chunk, mdc_error_t *err) {
    srv_compose_t *cs = r->cs;
    const int n_parts = 2 * cs->n - 1;
    const size_t fsz = sizeof(float) * 3 * MDC_H36M_JOINTS;
    int first = cs->known, part = cs->next_part, at = cs->known;
    while (part < n_parts) {
        if (part % 2 == 1 && !cs->jdone[part / 2]) break; /* gap k needs junction k */
        const int k = part / 2;
        for (int s = 0; s < cs->samples; s++) {
            float *dst = mdc_motion_at(cs->seq[s], at, 0);
            if (part % 2 == 0) {
                const mdc_motion_t *clip = mdc_compose_clip(cs->c, k);
                memcpy(dst, clip->pos, fsz * (size_t) clip->n_frames);
            } else {
                mdc_motion_t *g = NULL;
                int rc = mdc_compose_gap(cs->c, k, s, &g, err);
                if (rc < 0) return rc;
                memcpy(dst, g->pos, fsz * (size_t) g->n_frames);
                mdc_motion_free(g);
            }
        }
        if (cs->on_rig && (part == 0 || part % 2 == 1))
            for (int s = 0; s < cs->samples; s++) {
                int rc = rig_part(r, s, part, at, err);
                if (rc < 0) return rc;
            }
        at += cs->parts[part];
        part++;
    }
    if (at == first) return MDC_OK;
    cs->known = at;
    cs->next_part = part;
    for (int s = 0; cs->ct && s < cs->samples; s++) contacts(cs, s, first, at);
    for (int s = 0; s < cs->samples && !atomic_load(&r->stop); s++) {
        int rc = send_frames(r, out, chunk, s, first, at - first, err);
        if (rc == MDC_OK && cs->n_imu > 0) rc = send_imu(r, out, chunk, s, err);
        if (rc < 0) return rc;
    }
    return MDC_OK;
}

int srv_compose_advance(srv_request_t *r, srv_outq_t *out, int chunk, mdc_error_t *err) {
    srv_compose_t *cs = r->cs;
    int changed = 0;
    for (int k = 0; k < cs->n - 1; k++) {
        if (cs->jdone[k]) continue;
        mdc_transition_t *tr = mdc_compose_junction(cs->c, k);
        mdc_job_t **j = NULL;
        int m = mdc_transition_jobs(tr, &j), ready = m > 0;
        for (int i = 0; i < m && ready; i++) ready = mdc_job_done(j[i]);
        if (!ready) continue;
        int rc = mdc_transition_next(tr, err);
        if (rc < 0)
            return mdc_error_prefix(err, rc, "junction %d (clip %d -> clip %d)", k, k, k + 1);
        if (rc == 0) cs->jdone[k] = 1, changed = 1;
    }
    return changed ? stream(r, out, chunk, err) : MDC_OK;
}

int srv_compose_finished(const srv_request_t *r) {
    return r->cs && r->cs->next_part == 2 * r->cs->n - 1;
}

void srv_compose_progress(const srv_request_t *r, int *done, int *total) {
    *done = mdc_compose_steps_done(r->cs->c);
    *total = mdc_compose_steps_total(r->cs->c);
}

int srv_compose_done_info(const srv_request_t *r, srv_done_info_t *d, mdc_seam_stats_t **seams,
                          mdc_error_t *err) {
    const srv_compose_t *cs = r->cs;
    const int nj = cs->n - 1;
    *seams = calloc((size_t) cs->samples * (size_t) nj, sizeof **seams);
    if (!*seams) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int s = 0; s < cs->samples; s++) {
        int rc = mdc_compose_seams(cs->c, cs->seq[s], *seams + (size_t) s * nj, err);
        if (rc < 0) {
            free(*seams);
            *seams = NULL;
            return rc;
        }
    }
    d->n_samples = cs->samples;
    d->n_frames = cs->total;
    d->rate = mdc_compose_rate(cs->c);
    d->n_junctions = nj;
    d->n_layout = 2 * cs->n - 1;
    d->layout = cs->parts;
    d->seams = *seams;
    d->steps = (long long) mdc_compose_steps_total(cs->c) * cs->samples;
    d->frames_sent = cs->frames_sent;
    d->imu_sent = cs->imu_rows;
    if (cs->on_rig) {
        d->rig_seams = cs->rseams;
        d->rig_p95 = cs->p95;
        d->rig_ms = r->rig_s * 1e3;
    }
    return MDC_OK;
}
