/*
 * encode.c - structs -> JSON text messages, for both directions.
 *
 * Design: every encoder validates what it is about to write (ids, finite numbers, counts)
 * before it writes anything, so it either produces one complete valid message or an error
 * and an empty buffer; the peer never receives half a message or "NaN". The JSON is written
 * directly (see proto.c) in a fixed field order, the same order PROTOCOL.md shows. Frames and
 * IMU reserve their size up front so a 90-frame chunk costs one allocation at most.
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define W_KEY mdc__w_key
#define W_LIT mdc__w_lit

static int finish(mdc_proto_buf_t *b) {
    if (b->failed) {
        mdc_proto_buf_reset(b);
        b->failed = 1;
        return MDC_PROTO_EINTERNAL;
    }
    return 0;
}

static int bad_id(const char *id, int required) {
    if (!id || !id[0]) return required;
    return !mdc__proto_valid_id(id);
}

static int finite_all(const float *v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static void w_kint(mdc_proto_buf_t *b, const char *k, long long v) {
    W_KEY(b, k);
    mdc__w_int(b, v);
}
static void w_kdbl(mdc_proto_buf_t *b, const char *k, double v) {
    W_KEY(b, k);
    mdc__w_double(b, v);
}
static void w_kstr(mdc_proto_buf_t *b, const char *k, const char *v) {
    W_KEY(b, k);
    mdc__w_str(b, v);
}
static void w_seed(mdc_proto_buf_t *b, const char *k, uint64_t s) {
    W_KEY(b, k);
    /* Above 2^53 a JSON number would be rounded by most readers: send a string instead. */
    if ((double) s <= MDC_PROTO_MAX_SAFE_INT && s <= (uint64_t) MDC_PROTO_MAX_SAFE_INT)
        mdc__w_u64(b, s);
    else {
        char t[32];
        snprintf(t, sizeof t, "\"%llu\"", (unsigned long long) s);
        mdc__w_lit(b, t);
    }
}
static void w_head(mdc_proto_buf_t *b, const char *type) {
    mdc_proto_buf_reset(b);
    W_LIT(b, "{\"type\":");
    mdc__w_str(b, type);
}
static void w_names(mdc_proto_buf_t *b, const char *k, const char *const *names, int n) {
    W_KEY(b, k);
    W_LIT(b, "[");
    for (int i = 0; i < n; i++) {
        if (i) W_LIT(b, ",");
        mdc__w_str(b, names[i]);
    }
    W_LIT(b, "]");
}

static void w_vec(mdc_proto_buf_t *b, const char *k, const float *v, int n) {
    W_KEY(b, k);
    W_LIT(b, "[");
    for (int i = 0; i < n; i++) {
        if (i) W_LIT(b, ",");
        mdc__w_float(b, v[i]);
    }
    W_LIT(b, "]");
}

/* Rows of floats: [[v, v, ...], ...] with d2 == 0, or [[[x, y, z], ...], ...]. */
static void w_block(mdc_proto_buf_t *b, const float *v, int n, int d1, int d2) {
    size_t vals = (size_t) n * (size_t) d1 * (size_t) (d2 ? d2 : 1);
    if (mdc__buf_reserve(b, vals * 16 + (size_t) n * (size_t) d1 * 3 + 16) < 0) return;
    W_LIT(b, "[");
    for (int i = 0; i < n; i++) {
        W_LIT(b, i ? ",[" : "[");
        for (int j = 0; j < d1; j++) {
            if (j) W_LIT(b, ",");
            if (!d2) {
                mdc__w_float(b, v[(size_t) i * d1 + j]);
                continue;
            }
            W_LIT(b, "[");
            for (int k = 0; k < d2; k++) {
                if (k) W_LIT(b, ",");
                mdc__w_float(b, v[((size_t) i * d1 + j) * d2 + k]);
            }
            W_LIT(b, "]");
        }
        W_LIT(b, "]");
    }
    W_LIT(b, "]");
}

/* ------------------------------------------------------------------ server -> client */

int mdc_proto_encode_hello(mdc_proto_buf_t *b, const mdc_proto_hello_reply_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    const mdc_proto_model_info_t *md = &m->model;
    const mdc_proto_limits_t *L = &m->limits;
    if (!isfinite(m->rate) || !isfinite(L->min_rate) || !isfinite(L->max_rate) ||
        !isfinite(L->max_coord) || !isfinite(L->max_deadline_ms) || m->n_presets < 0 ||
        m->n_presets > MDC_PROTO_MAX_PRESETS)
        return MDC_PROTO_ERANGE;
    w_head(b, "hello");
    w_kstr(b, "server", m->server);
    w_kstr(b, "protocol", MDC_PROTO_SUBPROTOCOL);
    w_kint(b, "version", m->version ? m->version : MDC_PROTO_VERSION);
    w_kint(b, "minor", m->version ? m->minor : MDC_PROTO_MINOR);
    w_kdbl(b, "rate", m->rate);
    W_KEY(b, "model");
    W_LIT(b, "{");
    w_kstr(b, "name", md->name);
    w_kint(b, "window", md->window);
    w_kint(b, "coefs", md->coefs);
    w_kint(b, "features", md->features);
    w_kint(b, "blocks", md->blocks);
    w_kint(b, "latent", md->latent);
    w_kint(b, "heads", md->heads);
    w_kint(b, "params", md->params);
    w_kint(b, "his", md->his);
    w_kint(b, "fut", md->fut);
    w_kint(b, "diffusion_steps", md->diffusion_steps);
    w_kstr(b, "schedule", md->schedule);
    W_LIT(b, "}");
    W_KEY(b, "skeleton");
    W_LIT(b, "{");
    w_names(b, "joints", mdc_proto_joint_names, MDC_PROTO_JOINTS);
    W_KEY(b, "parents");
    W_LIT(b, "[");
    for (int j = 0; j < MDC_PROTO_JOINTS; j++) {
        if (j) W_LIT(b, ",");
        mdc__w_int(b, mdc_proto_joint_parents[j]);
    }
    W_LIT(b, "]}");
    W_KEY(b, "limits");
    W_LIT(b, "{");
    w_kint(b, "max_message_bytes", (long long) L->max_message_bytes);
    w_kint(b, "max_frames", L->max_frames);
    w_kint(b, "max_gap", L->max_gap);
    w_kint(b, "max_samples", L->max_samples);
    w_kint(b, "max_steps", L->max_steps);
    w_kint(b, "max_sensors", L->max_sensors);
    w_kint(b, "max_clips", L->max_clips);
    w_kdbl(b, "min_rate", L->min_rate);
    w_kdbl(b, "max_rate", L->max_rate);
    w_kdbl(b, "max_coord", L->max_coord);
    w_kdbl(b, "max_deadline_ms", L->max_deadline_ms);
    w_kint(b, "max_chunk", L->max_chunk);
    w_kint(b, "default_steps", L->default_steps);
    w_kint(b, "queue_size", L->queue_size);
    w_kint(b, "max_in_flight", L->max_in_flight);
    W_LIT(b, "}");
    static const char *const samplers[] = {"ddim", "ddpm"};
    static const char *const pads[] = {"zero", "repeat", "last", "both", "linear"};
    static const char *const encs[] = {"json", "binary"};
    w_names(b, "samplers", samplers, 2);
    w_names(b, "paddings", pads, 5);
    w_names(b, "encodings", encs, 2);
    W_KEY(b, "imu_presets");
    W_LIT(b, "[");
    for (int i = 0; i < m->n_presets; i++) {
        if (i) W_LIT(b, ",");
        mdc__w_str(b, m->presets[i]);
    }
    W_LIT(b, "]}");
    return finish(b);
}

int mdc_proto_encode_accepted(mdc_proto_buf_t *b, const mdc_proto_accepted_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(m->id, 1) || m->position < 0 || m->frames < 0 || !isfinite(m->rate))
        return MDC_PROTO_ERANGE;
    w_head(b, "accepted");
    w_kstr(b, "id", m->id);
    w_kint(b, "handle", m->handle);
    w_kint(b, "position", m->position);
    w_seed(b, "seed", m->seed);
    w_kint(b, "frames", m->frames);
    w_kdbl(b, "rate", m->rate);
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_progress(mdc_proto_buf_t *b, const mdc_proto_progress_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(m->id, 1) || m->step < 0 || m->total < 0) return MDC_PROTO_ERANGE;
    w_head(b, "progress");
    w_kstr(b, "id", m->id);
    w_kint(b, "step", m->step);
    w_kint(b, "total", m->total);
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_frames(mdc_proto_buf_t *b, const mdc_proto_frames_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    int rot = m->n_rig_joints > 0;
    if (bad_id(m->id, 1) || m->sample < 0 || m->first < 0 || m->count < 0 || !isfinite(m->rate) ||
        (m->count > 0 && !m->data && !rot) || (!rot && !m->data && m->count > 0) ||
        m->n_rig_joints < 0 || m->n_rig_joints > MDC_PROTO_RIG_MAX_JOINTS ||
        (rot && m->count > 0 && (!m->rotations || !m->root)))
        return MDC_PROTO_ERANGE;
    if (m->count && m->data && !finite_all(m->data, (size_t) m->count * MDC_PROTO_JOINTS * 3))
        return MDC_PROTO_ENOT_FINITE;
    if (rot && m->count &&
        (!finite_all(m->rotations, (size_t) m->count * (size_t) m->n_rig_joints * 4) ||
         !finite_all(m->root, (size_t) m->count * 3)))
        return MDC_PROTO_ENOT_FINITE;
    for (int i = 0; m->contacts && i < m->count; i++)
        if (m->contacts[i] > 3) return MDC_PROTO_ERANGE;
    w_head(b, "frames");
    w_kstr(b, "id", m->id);
    w_kint(b, "handle", m->handle);
    w_kint(b, "sample", m->sample);
    w_kint(b, "first", m->first);
    w_kint(b, "count", m->count);
    w_kdbl(b, "rate", m->rate);
    if (rot) {
        W_KEY(b, "rotations");
        w_block(b, m->rotations, m->count, m->n_rig_joints, 4);
        W_KEY(b, "root");
        w_block(b, m->root, m->count, 3, 0);
    }
    if (m->data || !rot) {
        W_KEY(b, "frames");
        w_block(b, m->data, m->count, MDC_PROTO_JOINTS, 3);
    }
    if (m->contacts) {
        W_KEY(b, "contacts");
        W_LIT(b, "[");
        for (int i = 0; i < m->count; i++) {
            static const char *const cv[4] = {"[0,0]", "[1,0]", "[0,1]", "[1,1]"};
            if (i) W_LIT(b, ",");
            W_LIT(b, cv[m->contacts[i] & 3]);
        }
        W_LIT(b, "]");
    }
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_imu(mdc_proto_buf_t *b, const mdc_proto_imu_chunk_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(m->id, 1) || m->sample < 0 || m->sensor < 0 || m->first < 0 || m->count < 0 ||
        (m->channels != 6 && m->channels != 9) || !isfinite(m->rate) ||
        (m->count > 0 && !m->data) || (m->name[0] && !mdc__proto_valid_label(m->name)))
        return MDC_PROTO_ERANGE;
    if (m->count && !finite_all(m->data, (size_t) m->count * (size_t) m->channels))
        return MDC_PROTO_ENOT_FINITE;
    w_head(b, "imu");
    w_kstr(b, "id", m->id);
    w_kint(b, "handle", m->handle);
    w_kint(b, "sample", m->sample);
    w_kint(b, "sensor", m->sensor);
    w_kstr(b, "name", m->name);
    w_kint(b, "first", m->first);
    w_kint(b, "count", m->count);
    w_kint(b, "channels", m->channels);
    w_kdbl(b, "rate", m->rate);
    W_KEY(b, "data");
    w_block(b, m->data, m->count, m->channels, 0);
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_done(mdc_proto_buf_t *b, const mdc_proto_done_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(m->id, 1) || m->samples < 0 || m->frames < 0 || m->n_layout < 0 || m->n_seams < 0 ||
        (m->n_layout && !m->layout) || (m->n_seams && m->samples && !m->seams))
        return MDC_PROTO_ERANGE;
    double t[] = {m->rate,       m->queue_ms, m->first_frame_ms,
                  m->compute_ms, m->total_ms, m->batch_mean};
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (!isfinite(t[i])) return MDC_PROTO_ENOT_FINITE;
    size_t ns = (size_t) m->samples * (size_t) m->n_seams;
    for (size_t i = 0; i < ns; i++)
        if (!isfinite(m->seams[i].pos) || !isfinite(m->seams[i].vel) || !isfinite(m->seams[i].acc))
            return MDC_PROTO_ENOT_FINITE;
    if (m->rig_seams && (!m->rig_p95 || (ns && !m->seams))) return MDC_PROTO_ERANGE;
    for (size_t i = 0; m->rig_seams && i < ns; i++)
        if (!isfinite(m->rig_seams[i].vel) || !isfinite(m->rig_seams[i].acc) ||
            !isfinite(m->rig_seams[i].ratio))
            return MDC_PROTO_ENOT_FINITE;
    for (int i = 0; m->rig_seams && i < m->samples; i++)
        if (!isfinite(m->rig_p95[i].vel) || !isfinite(m->rig_p95[i].acc))
            return MDC_PROTO_ENOT_FINITE;
    for (int i = 0; m->feet && i < m->samples; i++)
        if (!isfinite(m->feet[i].floor_depth) || !isfinite(m->feet[i].floor_below) ||
            !isfinite(m->feet[i].skating))
            return MDC_PROTO_ENOT_FINITE;
    w_head(b, "done");
    w_kstr(b, "id", m->id);
    w_kint(b, "handle", m->handle);
    w_kint(b, "samples", m->samples);
    w_kint(b, "frames", m->frames);
    w_kdbl(b, "rate", m->rate);
    W_KEY(b, "layout");
    W_LIT(b, "[");
    for (int i = 0; i < m->n_layout; i++) {
        if (i) W_LIT(b, ",");
        mdc__w_int(b, m->layout[i]);
    }
    W_LIT(b, "]");
    W_KEY(b, "timings");
    W_LIT(b, "{");
    w_kdbl(b, "queue_ms", m->queue_ms);
    w_kdbl(b, "first_frame_ms", m->first_frame_ms);
    w_kdbl(b, "compute_ms", m->compute_ms);
    w_kdbl(b, "total_ms", m->total_ms);
    if (m->rig_seams) w_kdbl(b, "rig_ms", isfinite(m->rig_ms) ? m->rig_ms : 0);
    W_LIT(b, "}");
    W_KEY(b, "quality");
    W_LIT(b, "{");
    W_KEY(b, "seams");
    W_LIT(b, "[");
    for (int s = 0; s < (m->n_seams ? m->samples : 0); s++) {
        W_LIT(b, s ? ",[" : "[");
        for (int k = 0; k < m->n_seams; k++) {
            const mdc_proto_seam_t *q = &m->seams[(size_t) s * m->n_seams + k];
            W_LIT(b, k ? ",{" : "{");
            w_kdbl(b, "pos", q->pos);
            w_kdbl(b, "vel", q->vel);
            w_kdbl(b, "acc", q->acc);
            W_LIT(b, "}");
        }
        W_LIT(b, "]");
    }
    W_LIT(b, "]");
    if (m->rig_seams) {
        W_KEY(b, "rig_seams");
        W_LIT(b, "[");
        for (int s = 0; s < m->samples; s++) {
            W_LIT(b, s ? ",[" : "[");
            for (int k = 0; k < m->n_seams; k++) {
                const mdc_proto_rig_seam_t *q = &m->rig_seams[(size_t) s * m->n_seams + k];
                W_LIT(b, k ? ",{" : "{");
                w_kdbl(b, "vel", q->vel);
                w_kdbl(b, "acc", q->acc);
                w_kstr(b, "joint", q->joint);
                w_kdbl(b, "ratio", q->ratio);
                W_LIT(b, "}");
            }
            W_LIT(b, "]");
        }
        W_LIT(b, "]");
        W_KEY(b, "rig_p95");
        W_LIT(b, "[");
        for (int s = 0; s < m->samples; s++) {
            W_LIT(b, s ? ",{" : "{");
            w_kdbl(b, "vel", m->rig_p95[s].vel);
            w_kdbl(b, "acc", m->rig_p95[s].acc);
            W_LIT(b, "}");
        }
        W_LIT(b, "]");
    }
    if (m->feet) {
        W_KEY(b, "feet");
        W_LIT(b, "[");
        for (int s = 0; s < m->samples; s++) {
            W_LIT(b, s ? ",{" : "{");
            w_kdbl(b, "floor_depth", m->feet[s].floor_depth);
            w_kdbl(b, "floor_below", m->feet[s].floor_below);
            w_kdbl(b, "skating", m->feet[s].skating);
            W_LIT(b, "}");
        }
        W_LIT(b, "]");
    }
    W_LIT(b, "}");
    W_KEY(b, "counts");
    W_LIT(b, "{");
    w_kint(b, "steps", m->steps);
    w_kint(b, "frames", m->frames_sent);
    w_kint(b, "imu", m->imu_sent);
    w_kdbl(b, "batch_mean", m->batch_mean);
    W_LIT(b, "}}");
    return finish(b);
}

int mdc_proto_encode_status(mdc_proto_buf_t *b, const mdc_proto_status_reply_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (m->n_requests < 0 || (m->n_requests && !m->requests)) return MDC_PROTO_ERANGE;
    for (int i = 0; i < m->n_requests; i++)
        if (bad_id(m->requests[i].id, 1) || !isfinite(m->requests[i].age_ms) ||
            m->requests[i].state < 0 || m->requests[i].state > 2)
            return MDC_PROTO_ERANGE;
    w_head(b, "status");
    w_kint(b, "queue_depth", m->queue_depth);
    w_kint(b, "queue_size", m->queue_size);
    w_kint(b, "active", m->active);
    w_kint(b, "workers", m->workers);
    w_kint(b, "connections", m->connections);
    W_KEY(b, "draining");
    W_LIT(b, m->draining ? "true" : "false");
    W_KEY(b, "requests");
    W_LIT(b, "[");
    for (int i = 0; i < m->n_requests; i++) {
        const mdc_proto_req_state_t *r = &m->requests[i];
        W_LIT(b, i ? ",{" : "{");
        w_kstr(b, "id", r->id);
        w_kint(b, "handle", r->handle);
        w_kstr(b, "state", mdc_proto_state_name(r->state));
        w_kint(b, "position", r->position);
        w_kint(b, "step", r->step);
        w_kint(b, "total", r->total);
        w_kdbl(b, "age_ms", r->age_ms);
        W_LIT(b, "}");
    }
    W_LIT(b, "]}");
    return finish(b);
}

int mdc_proto_encode_error(mdc_proto_buf_t *b, const mdc_proto_err_t *e) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    w_head(b, "error");
    W_KEY(b, "id");
    if (e->has_id && mdc__proto_valid_id(e->id))
        mdc__w_str(b, e->id);
    else
        W_LIT(b, "null");
    w_kstr(b, "code", mdc_proto_code_name(e->code));
    w_kstr(b, "message", e->msg[0] ? e->msg : mdc_proto_code_text(e->code));
    if (e->path[0]) w_kstr(b, "path", e->path);
    W_LIT(b, "}");
    return finish(b);
}

/* ------------------------------------------------------------------ client -> server */

int mdc_proto_encode_hello_c(mdc_proto_buf_t *b, const mdc_proto_hello_t *m) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (!mdc__proto_valid_text(m->client)) return MDC_PROTO_ERANGE;
    w_head(b, "hello");
    if (m->client[0]) w_kstr(b, "client", m->client);
    w_kint(b, "version", m->version ? m->version : MDC_PROTO_VERSION);
    w_kint(b, "minor", m->version ? m->minor : MDC_PROTO_MINOR);
    W_LIT(b, "}");
    return finish(b);
}

static void w_clip(mdc_proto_buf_t *b, const mdc_proto_clip_t *c) {
    W_LIT(b, "{");
    if (c->n_rig_joints > 0) {
        W_KEY(b, "rotations");
        w_block(b, c->rotations, c->n_frames, c->n_rig_joints, 4);
        W_KEY(b, "root");
        w_block(b, c->root, c->n_frames, 3, 0);
    } else {
        W_KEY(b, "frames");
        w_block(b, c->frames, c->n_frames, MDC_PROTO_JOINTS, 3);
    }
    if (c->rate > 0) w_kdbl(b, "rate", c->rate);
    if (c->trim_count > 0 && !(c->trim_first == 0 && c->trim_count == c->n_frames)) {
        w_kint(b, "first", c->trim_first);
        w_kint(b, "count", c->trim_count);
    }
    W_LIT(b, "}");
}

int mdc_proto_encode_request(mdc_proto_buf_t *b, int type, const char *id,
                             const mdc_proto_request_t *r) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    int complete = type == MDC_PROTO_T_COMPLETE;
    if (bad_id(id, 1) || r->n_clips < 2 || !r->clips || r->n_gaps != r->n_clips - 1 || !r->gaps ||
        (complete && r->n_clips != 2) || r->n_imu < 0 || (r->n_imu && !r->imu) || r->sampler < 0 ||
        r->sampler > 1 || r->padding < 0 || r->padding > 4 || r->encoding < 0 || r->encoding > 1 ||
        !isfinite(r->eta) || !isfinite(r->deadline_ms) || r->output < 0 || r->output > 2 ||
        !(r->temperature == -1 || (r->temperature >= 0 && r->temperature <= 2)) ||
        r->early_steps < 0 || r->early_frames < 0 || (r->early_steps > 0) != (r->early_frames > 0))
        return MDC_PROTO_ERANGE;
    for (int i = 0; i < r->n_clips; i++) {
        const mdc_proto_clip_t *c = &r->clips[i];
        if (c->n_rig_joints > 0) {
            if (c->n_rig_joints > MDC_PROTO_RIG_MAX_JOINTS || c->n_frames < 1 || !c->rotations ||
                !c->root || !isfinite(c->rate))
                return MDC_PROTO_ERANGE;
            if (!finite_all(c->rotations, (size_t) c->n_frames * (size_t) c->n_rig_joints * 4) ||
                !finite_all(c->root, (size_t) c->n_frames * 3))
                return MDC_PROTO_ENOT_FINITE;
            continue;
        }
        if (c->n_frames < 0 || (c->n_frames && !c->frames) || !isfinite(c->rate))
            return MDC_PROTO_ERANGE;
        if (!finite_all(c->frames, (size_t) c->n_frames * MDC_PROTO_JOINTS * 3))
            return MDC_PROTO_ENOT_FINITE;
    }
    for (int i = 0; i < r->n_imu; i++) {
        const mdc_proto_imu_spec_t *s = &r->imu[i];
        if (s->joint < 0 || s->joint >= MDC_PROTO_JOINTS || !isfinite(s->rate) || s->segment < -1 ||
            s->segment >= MDC_PROTO_SEGMENTS || !isfinite(s->temperature) ||
            !isfinite(s->acc_range_g) || !isfinite(s->gyro_range_dps) ||
            (s->name[0] && !mdc__proto_valid_label(s->name)) ||
            (s->preset[0] && !mdc__proto_valid_label(s->preset)))
            return MDC_PROTO_ERANGE;
        if (!finite_all(s->offset, 3) || !finite_all(s->rotation, 4)) return MDC_PROTO_ENOT_FINITE;
    }
    w_head(b, complete ? "complete" : "compose");
    w_kstr(b, "id", id);
    if (complete) {
        W_KEY(b, "clip_a");
        w_clip(b, &r->clips[0]);
        W_KEY(b, "clip_b");
        w_clip(b, &r->clips[1]);
        w_kint(b, "gap", r->gaps[0]);
    } else {
        W_KEY(b, "clips");
        W_LIT(b, "[");
        for (int i = 0; i < r->n_clips; i++) {
            if (i) W_LIT(b, ",");
            w_clip(b, &r->clips[i]);
        }
        W_LIT(b, "]");
        W_KEY(b, "gaps");
        W_LIT(b, "[");
        for (int i = 0; i < r->n_gaps; i++) {
            if (i) W_LIT(b, ",");
            mdc__w_int(b, r->gaps[i]);
        }
        W_LIT(b, "]");
    }
    w_kint(b, "samples", r->samples);
    w_kint(b, "steps", r->steps);
    w_kdbl(b, "eta", r->eta);
    if (r->temperature >= 0) w_kdbl(b, "temperature", r->temperature);
    if (r->has_seed) w_seed(b, "seed", r->seed);
    w_kstr(b, "sampler", mdc_proto_sampler_name(r->sampler));
    w_kstr(b, "padding", mdc_proto_pad_name(r->padding));
    if (r->context_a) w_kint(b, "context_a", r->context_a);
    if (r->context_b) w_kint(b, "context_b", r->context_b);
    if (r->deadline_ms > 0) w_kdbl(b, "deadline_ms", r->deadline_ms);
    w_kstr(b, "encoding", mdc_proto_encoding_name(r->encoding));
    if (r->chunk) w_kint(b, "chunk", r->chunk);
    if (r->output !=
        (r->clips[0].n_rig_joints > 0 ? MDC_PROTO_OUT_ROTATIONS : MDC_PROTO_OUT_POSITIONS))
        w_kstr(b, "output", mdc_proto_output_name(r->output));
    if (r->contacts) W_KEY(b, "contacts"), W_LIT(b, "true");
    if (r->early_steps > 0) {
        W_KEY(b, "early");
        W_LIT(b, "{");
        w_kint(b, "steps", r->early_steps);
        w_kint(b, "frames", r->early_frames);
        W_LIT(b, "}");
    }
    if (r->n_imu) {
        W_KEY(b, "imu");
        W_LIT(b, "[");
        for (int i = 0; i < r->n_imu; i++) {
            const mdc_proto_imu_spec_t *s = &r->imu[i];
            W_LIT(b, i ? ",{" : "{");
            w_kstr(b, "joint", mdc_proto_joint_names[s->joint]);
            if (s->name[0]) w_kstr(b, "name", s->name);
            if (s->preset[0]) w_kstr(b, "preset", s->preset);
            if (s->rate > 0) w_kdbl(b, "rate", s->rate);
            if (s->mag) W_KEY(b, "mag"), W_LIT(b, "true");
            if (s->has_seed) w_seed(b, "seed", s->seed);
            if (s->offset[0] || s->offset[1] || s->offset[2]) w_vec(b, "offset", s->offset, 3);
            /* identity (or an all-zero, never-set rotation) is the default: not written */
            if ((s->rotation[0] != 1.0f && s->rotation[0] != 0.0f) || s->rotation[1] ||
                s->rotation[2] || s->rotation[3])
                w_vec(b, "rotation", s->rotation, 4);
            if (s->segment >= 0) w_kstr(b, "segment", mdc_proto_segment_names[s->segment]);
            if (s->free_accel) W_KEY(b, "free_accel"), W_LIT(b, "true");
            if (s->temperature != 25.0 && s->temperature != 0.0)
                w_kdbl(b, "temperature", s->temperature);
            if (s->acc_range_g > 0) w_kdbl(b, "acc_range_g", s->acc_range_g);
            if (s->gyro_range_dps > 0) w_kdbl(b, "gyro_range_dps", s->gyro_range_dps);
            W_LIT(b, "}");
        }
        W_LIT(b, "]");
    }
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_cancel(mdc_proto_buf_t *b, const char *id) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(id, 1)) return MDC_PROTO_ERANGE;
    w_head(b, "cancel");
    w_kstr(b, "id", id);
    W_LIT(b, "}");
    return finish(b);
}

int mdc_proto_encode_status_c(mdc_proto_buf_t *b, const char *id) {
    mdc_proto_buf_reset(b); /* a refused message leaves the buffer empty */
    if (bad_id(id, 0)) return MDC_PROTO_ERANGE;
    w_head(b, "status");
    if (id && id[0]) w_kstr(b, "id", id);
    W_LIT(b, "}");
    return finish(b);
}
