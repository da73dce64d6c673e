/*
 * wire.c - server messages through proto/ (see wire.h).
 *
 * Design: every function fills the proto struct from the request, encodes it into a
 * mdc_proto_buf_t reserving LWS_PRE bytes, and adopts the allocation into a srv_msg_t, so
 * the bytes proto wrote are the bytes lws sends, with no copy. An encoder failure (only out
 * of memory or a value the protocol cannot carry, which would be our bug) returns NULL and
 * the caller logs it.
 */
#include "wire.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static srv_msg_t *take(mdc_proto_buf_t *b, int rc, const srv_request_t *r, uint64_t conn,
                       int kind, uint32_t flags) {
    if (rc < 0 || b->failed) {
        mdc_proto_buf_free(b);
        return NULL;
    }
    size_t len = b->len;
    char *alloc = mdc_proto_buf_take(b);
    srv_msg_t *m = srv_msg_adopt(alloc, len, r ? r->conn_id : conn, flags);
    if (m) {
        m->kind = kind;
        m->handle = r ? r->handle : 0;
    }
    return m;
}

int srv_wire_outcome_code(int outcome) {
    switch (outcome) {
    case SRV_OUT_BUSY: return MDC_PROTO_EBUSY;
    case SRV_OUT_INVALID: return MDC_PROTO_ERANGE;
    case SRV_OUT_CANCELLED: return MDC_PROTO_ECANCELLED;
    case SRV_OUT_DEADLINE: return MDC_PROTO_EDEADLINE;
    case SRV_OUT_SHUTDOWN: return MDC_PROTO_ESHUTDOWN;
    case SRV_OUT_MODEL_FAULT: return MDC_PROTO_EMODEL_FAULT;
    default: return MDC_PROTO_EINTERNAL;
    }
}

srv_msg_t *srv_wire_perr(uint64_t conn_id, const mdc_proto_err_t *e) {
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int rc = mdc_proto_encode_error(&b, e);
    return take(&b, rc, NULL, conn_id, SRV_KIND_ERROR, 0);
}

srv_msg_t *srv_wire_error(uint64_t conn_id, const char *req_id, int code, const char *message) {
    mdc_proto_err_t e;
    mdc_proto_err_set(&e, code, req_id && *req_id ? req_id : NULL, "%s", message);
    return srv_wire_perr(conn_id, &e);
}

srv_msg_t *srv_wire_accepted(uint64_t conn_id, const char *id, uint32_t handle, uint64_t seed,
                             int position, int frames, double rate) {
    mdc_proto_accepted_t a;
    memset(&a, 0, sizeof a);
    snprintf(a.id, sizeof a.id, "%s", id);
    a.handle = handle;
    a.position = position;
    a.seed = seed;
    a.frames = frames;
    a.rate = rate;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int rc = mdc_proto_encode_accepted(&b, &a);
    srv_msg_t *m = take(&b, rc, NULL, conn_id, SRV_KIND_OTHER, 0);
    if (m) m->handle = handle;
    return m;
}

srv_msg_t *srv_wire_progress(const srv_request_t *r, int done, int total) {
    mdc_proto_progress_t p;
    memset(&p, 0, sizeof p);
    snprintf(p.id, sizeof p.id, "%s", r->id);
    p.step = done;
    p.total = total;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int rc = mdc_proto_encode_progress(&b, &p);
    srv_msg_t *m = take(&b, rc, r, 0, SRV_KIND_PROGRESS, 0);
    if (m) {
        m->step = done;
        m->total = total;
    }
    return m;
}

srv_msg_t *srv_wire_frames(const srv_request_t *r, const mdc_motion_t *mo, int sample, int first,
                           int count) {
    mdc_proto_frames_t f;
    memset(&f, 0, sizeof f);
    snprintf(f.id, sizeof f.id, "%s", r->id);
    f.handle = r->handle;
    f.sample = sample;
    f.first = first;
    f.count = count;
    f.rate = mo->rate;
    f.data = mo->pos + (size_t) first * (size_t) mo->n_joints * 3;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int bin = r->preq.encoding == MDC_PROTO_ENC_BINARY;
    int rc = bin ? mdc_proto_encode_frames_bin(&b, &f) : mdc_proto_encode_frames(&b, &f);
    srv_msg_t *m = take(&b, rc, r, 0, SRV_KIND_FRAMES, bin ? SRV_MSG_BINARY : 0);
    if (m) m->rows = count;
    return m;
}

srv_msg_t *srv_wire_frames_rows(const srv_request_t *r, const srv_wire_rows_t *rows, int sample,
                                int first, int count, double rate) {
    mdc_proto_frames_t f;
    memset(&f, 0, sizeof f);
    snprintf(f.id, sizeof f.id, "%s", r->id);
    f.handle = r->handle;
    f.sample = sample;
    f.first = first;
    f.count = count;
    f.rate = rate;
    f.data = rows->pos;
    f.n_rig_joints = rows->n_rig;
    f.rotations = rows->n_rig ? rows->rot : NULL;
    f.root = rows->n_rig ? rows->root : NULL;
    f.contacts = rows->contacts;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int bin = r->preq.encoding == MDC_PROTO_ENC_BINARY;
    int rc = !bin             ? mdc_proto_encode_frames(&b, &f)
             : rows->n_rig > 0 ? mdc_proto_encode_rigframes_bin(&b, &f)
                               : mdc_proto_encode_frames_bin(&b, &f);
    srv_msg_t *m = take(&b, rc, r, 0, SRV_KIND_FRAMES, bin ? SRV_MSG_BINARY : 0);
    if (m) m->rows = count;
    return m;
}

srv_msg_t *srv_wire_imu(const srv_request_t *r, int sample, int sensor, int first, int count,
                        int channels, double rate, const float *data) {
    mdc_proto_imu_chunk_t c;
    memset(&c, 0, sizeof c);
    snprintf(c.id, sizeof c.id, "%s", r->id);
    c.handle = r->handle;
    c.sample = sample;
    c.sensor = sensor;
    snprintf(c.name, sizeof c.name, "%s", r->preq.imu[sensor].name);
    c.first = first;
    c.count = count;
    c.channels = channels;
    c.rate = rate;
    c.data = data;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int bin = r->preq.encoding == MDC_PROTO_ENC_BINARY;
    int rc = bin ? mdc_proto_encode_imu_bin(&b, &c) : mdc_proto_encode_imu(&b, &c);
    srv_msg_t *m = take(&b, rc, r, 0, SRV_KIND_IMU, bin ? SRV_MSG_BINARY : 0);
    if (m) m->rows = count;
    return m;
}

srv_msg_t *srv_wire_done(const srv_request_t *r, const srv_done_info_t *d) {
    mdc_proto_done_t o;
    memset(&o, 0, sizeof o);
    snprintf(o.id, sizeof o.id, "%s", r->id);
    o.handle = r->handle;
    o.samples = d->n_samples;
    o.frames = d->n_frames;
    o.rate = d->rate;
    int layout3[3] = {d->his, d->gap, d->fut};
    int nj = d->n_junctions > 0 ? d->n_junctions : 1;
    o.n_layout = d->layout ? d->n_layout : 3;
    o.layout = d->layout ? (int *) d->layout : layout3;
    o.queue_ms = d->queue_ms;
    o.first_frame_ms = d->first_frame_ms;
    o.compute_ms = d->compute_ms;
    o.total_ms = d->total_ms;
    o.n_seams = 2 * nj;
    mdc_proto_seam_t *seams = calloc((size_t) d->n_samples * (size_t) o.n_seams, sizeof *seams);
    if (!seams) return NULL;
    for (int s = 0; s < d->n_samples; s++)
        for (int j = 0; j < nj; j++)
            for (int k = 0; k < 2; k++) {
                const mdc_seam_stats_t *st = &d->seams[(size_t) s * nj + j];
                mdc_proto_seam_t *o2 = &seams[(size_t) s * o.n_seams + 2 * j + k];
                o2->pos = st->pos_jump[k];
                o2->vel = st->vel_jump[k];
                o2->acc = st->acc_jump[k];
            }
    o.seams = seams;
    o.rig_seams = d->rig_seams;
    o.rig_p95 = d->rig_p95;
    o.rig_ms = d->rig_ms;
    o.feet = d->feet;
    o.steps = d->steps;
    o.frames_sent = d->frames_sent;
    o.imu_sent = d->imu_sent;
    o.batch_mean = d->mean_batch;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int rc = mdc_proto_encode_done(&b, &o);
    free(seams);
    return take(&b, rc, r, 0, SRV_KIND_DONE, 0);
}
