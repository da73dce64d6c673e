/*
 * sched.c - request queue, compute workers, continuous batching (see sched.h).
 *
 * Design. One mutex guards the pending FIFO, the registry of active requests and the current
 * model; a condition variable wakes idle workers. A worker's step:
 *   1. under the lock, admit queued requests in FIFO order while their rows fit in
 *      max_batch (head-of-line: a big request is never overtaken, so it cannot starve);
 *   2. outside the lock, build admitted requests' transitions, then drop requests whose
 *      stop flag (cancel, disconnect, drain) is set or whose deadline passed;
 *   3. per model among its requests, gather every unfinished job's x, t and condition into
 *      one (B, K, F) batch, run mdc_model_forward once, step each job with its eps row;
 *   4. advance transitions whose stage finished; finished ones stream their frames and
 *      `done`, the others report `progress` every progress_every steps.
 * Everything heavy (transition setup, network, encoding) happens here, never on the loop.
 *
 * Ownership: a request is in exactly one place: the caller's hands until submit succeeds,
 * then the pending FIFO, then one worker's active array (and the registry, so cancel can
 * find it). Only the worker that owns an active request frees it; cancel only sets its
 * atomic stop flag. Queued requests are ended by cancel directly, since no worker has them.
 */
#include "sched.h"

#include "imu.h"
#include "skeleton.h"
#include "tquality.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "log.h"
#include "metrics.h"
#include "rigconn.h"
#include "scompose.h"
#include "wire.h"

/* ------------------------------------------------------------------ models */

srv_model_t *srv_model_new(mdc_engine_t *eng, const char *path, int generation) {
    srv_model_t *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    atomic_init(&m->refs, 1);
    m->eng = eng;
    m->generation = generation;
    snprintf(m->path, sizeof m->path, "%s", path ? path : "");
    return m;
}

srv_model_t *srv_model_retain(srv_model_t *m) {
    if (m) atomic_fetch_add(&m->refs, 1);
    return m;
}

void srv_model_release(srv_model_t *m) {
    if (!m) return;
    if (atomic_fetch_sub(&m->refs, 1) == 1) {
        srv_log(SRV_LOG_INFO, "model released", "generation=%d", m->generation);
        mdc_engine_free(m->eng);
        free(m);
    }
}

/* ------------------------------------------------------------------ requests */

double srv_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

srv_request_t *srv_request_new(void) {
    srv_request_t *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    atomic_init(&r->stop, 0);
    r->tp = mdc_transition_default_params();
    return r;
}

void srv_request_free(srv_request_t *r) {
    if (!r) return;
    mdc_transition_free(r->tr);
    srv_compose_free(r->cs);
    srv_model_release(r->model);
    mdc_proto_request_free(&r->preq);
    mdc_motion_free(r->a);
    mdc_motion_free(r->b);
    srv_rigconn_request_free(r);
    free(r);
}

/* ------------------------------------------------------------------ scheduler state */

struct srv_sched {
    srv_sched_params_t p;
    srv_outq_t *out;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    srv_request_t *q_head, *q_tail; /* pending FIFO */
    int q_len;
    srv_request_t *active; /* registry of admitted requests (doubly linked) */
    int n_active;
    srv_model_t *model;
    unsigned model_swaps; /* srv_sched_set_model calls */
    int stopping;
    pthread_t *threads;
    int n_threads;
    struct worker *workers;
};

static void q_unlink(srv_sched_t *s, srv_request_t *r) {
    if (r->prev)
        r->prev->next = r->next;
    else
        s->q_head = r->next;
    if (r->next)
        r->next->prev = r->prev;
    else
        s->q_tail = r->prev;
    r->next = r->prev = NULL;
    s->q_len--;
    srv_metrics_gauge_add(SRV_G_QUEUE, -1);
}

static void active_link(srv_sched_t *s, srv_request_t *r) {
    r->prev = NULL;
    r->next = s->active;
    if (s->active) s->active->prev = r;
    s->active = r;
    s->n_active++;
    srv_metrics_gauge_add(SRV_G_ACTIVE, 1);
}

static void active_unlink(srv_sched_t *s, srv_request_t *r) {
    if (r->prev)
        r->prev->next = r->next;
    else
        s->active = r->next;
    if (r->next) r->next->prev = r->prev;
    r->next = r->prev = NULL;
    s->n_active--;
    srv_metrics_gauge_add(SRV_G_ACTIVE, -1);
}

static void emit(srv_sched_t *s, srv_msg_t *m) {
    if (m)
        srv_outq_push(s->out, m);
    else
        srv_log(SRV_LOG_ERROR, "out of memory encoding a message", NULL);
}

/* Queues one frames chunk (and its second encoding for "both" output): the request's first
 * frame stamps its time to first frame; the frames counter counts n. */
static void emit_frames(srv_sched_t *s, srv_request_t *r, srv_msg_t *msg, srv_msg_t *msg2, int n) {
    if (r->t_first_frame == 0) {
        r->t_first_frame = srv_now();
        srv_metrics_observe(SRV_H_TTFF, r->t_first_frame - r->t_recv);
    }
    emit(s, msg);
    if (msg2) emit(s, msg2);
    srv_metrics_count(SRV_C_FRAMES, (uint64_t) n);
}

/* Ends a request that is no longer linked anywhere: one final error (none after a
 * disconnect, nobody would read it), the outcome metric, and the free. */
static void end_request_code(srv_sched_t *s, srv_request_t *r, int outcome, int code,
                             const char *message) {
    if (outcome != SRV_OUT_DISCONNECTED) {
        srv_msg_t *m = srv_wire_error(r->conn_id, r->id, code, message);
        if (m) {
            m->flags |= SRV_MSG_FINAL;
            m->handle = r->handle;
        }
        emit(s, m);
    }
    srv_metrics_request_outcome(outcome);
    srv_metrics_observe(SRV_H_TOTAL, srv_now() - r->t_recv);
    char q[96];
    srv_log(
        outcome == SRV_OUT_FAILED || outcome == SRV_OUT_MODEL_FAULT ? SRV_LOG_ERROR : SRV_LOG_INFO,
        "request ended", "conn=%llu req=%s outcome=%s reason=%s", (unsigned long long) r->conn_id,
        srv_log_quote(q, sizeof q, r->id, strlen(r->id), 60), srv_outcome_name(outcome),
        srv_log_quote((char[256]){0}, 256, message, strlen(message), 200));
    srv_request_free(r);
}

static void end_request(srv_sched_t *s, srv_request_t *r, int outcome, const char *message) {
    end_request_code(s, r, outcome, srv_wire_outcome_code(outcome), message);
}

static const char *outcome_message(int outcome) {
    switch (outcome) {
    case SRV_OUT_CANCELLED:
        return "cancelled by the client";
    case SRV_OUT_DEADLINE:
        return "the request's deadline passed before it finished";
    case SRV_OUT_SHUTDOWN:
        return "the server is shutting down; retry on another instance";
    case SRV_OUT_DISCONNECTED:
        return "connection closed";
    case SRV_OUT_MODEL_FAULT:
        return "the model produced a non-finite value (NaN or Inf) at a sampler step; the "
               "request was ended, and retrying will not help until the model is replaced";
    default:
        return "internal error";
    }
}

/* ------------------------------------------------------------------ public queue API */

int srv_sched_submit(srv_sched_t *s, srv_request_t *r, int *position) {
    pthread_mutex_lock(&s->lock);
    if (s->q_len >= s->p.queue_size || s->stopping) {
        pthread_mutex_unlock(&s->lock);
        return MDC_EBUSY;
    }
    r->state = 0;
    r->next = NULL;
    r->prev = s->q_tail;
    if (s->q_tail)
        s->q_tail->next = r;
    else
        s->q_head = r;
    s->q_tail = r;
    if (position) *position = s->q_len;
    s->q_len++;
    srv_metrics_gauge_add(SRV_G_QUEUE, 1);
    pthread_cond_signal(&s->wake);
    pthread_mutex_unlock(&s->lock);
    return 0;
}

static int matches(const srv_request_t *r, uint64_t conn_id, const char *req_id) {
    if (conn_id && r->conn_id != conn_id) return 0;
    return !req_id || strcmp(r->id, req_id) == 0;
}

int srv_sched_cancel(srv_sched_t *s, uint64_t conn_id, const char *req_id, int outcome) {
    srv_request_t *ended = NULL;
    int n = 0;
    pthread_mutex_lock(&s->lock);
    for (srv_request_t *r = s->q_head, *nx; r; r = nx) {
        nx = r->next;
        if (!matches(r, conn_id, req_id)) continue;
        q_unlink(s, r);
        r->next = ended;
        ended = r;
        n++;
    }
    for (srv_request_t *r = s->active; r; r = r->next) {
        if (!matches(r, conn_id, req_id)) continue;
        int zero = 0;
        atomic_compare_exchange_strong(&r->stop, &zero, outcome);
        n++;
    }
    pthread_mutex_unlock(&s->lock);
    while (ended) {
        srv_request_t *nx = ended->next;
        ended->next = NULL;
        end_request(s, ended, outcome, outcome_message(outcome));
        ended = nx;
    }
    return n;
}

int srv_sched_expire(srv_sched_t *s, double now) {
    srv_request_t *ended = NULL;
    int n = 0;
    pthread_mutex_lock(&s->lock);
    for (srv_request_t *r = s->q_head, *nx; r; r = nx) {
        nx = r->next;
        if (r->deadline <= 0 || now <= r->deadline) continue;
        q_unlink(s, r);
        r->next = ended;
        ended = r;
        n++;
    }
    pthread_mutex_unlock(&s->lock);
    while (ended) {
        srv_request_t *nx = ended->next;
        ended->next = NULL;
        end_request(s, ended, SRV_OUT_DEADLINE,
                    "the request's deadline passed while it was queued");
        ended = nx;
    }
    return n;
}

int srv_sched_position(srv_sched_t *s, uint64_t conn_id, uint32_t handle) {
    int pos = 0, found = -1;
    pthread_mutex_lock(&s->lock);
    for (srv_request_t *r = s->q_head; r; r = r->next, pos++)
        if (r->conn_id == conn_id && r->handle == handle) {
            found = pos;
            break;
        }
    pthread_mutex_unlock(&s->lock);
    return found;
}

int srv_sched_pending(srv_sched_t *s) {
    pthread_mutex_lock(&s->lock);
    int n = s->q_len + s->n_active;
    pthread_mutex_unlock(&s->lock);
    return n;
}

void srv_sched_set_model(srv_sched_t *s, srv_model_t *m) {
    pthread_mutex_lock(&s->lock);
    srv_model_t *old = s->model;
    s->model = m;
    s->model_swaps++;
    /* Idle workers wake to drop their cached context of the old model (evict_stale), so it
     * is freed when its last request ends, not at the next request. */
    pthread_cond_broadcast(&s->wake);
    pthread_mutex_unlock(&s->lock);
    srv_metrics_gauge_set(SRV_G_MODEL_PARAMS, m ? (int64_t) mdc_model_n_params(m->eng->model) : 0);
    if (m) srv_metrics_quality_generation(m->generation);
    srv_model_release(old);
}

srv_model_t *srv_sched_get_model(srv_sched_t *s) {
    pthread_mutex_lock(&s->lock);
    srv_model_t *m = srv_model_retain(s->model);
    pthread_mutex_unlock(&s->lock);
    return m;
}

/* ------------------------------------------------------------------ worker */

/* Scratch for one model's batch: a context and gather/scatter buffers for max_batch rows. */
typedef struct group {
    srv_model_t *model; /* a reference, so the pointer cannot be reused while cached */
    mdc_ctx_t *ctx;
    int kf;
    float *x, *cond, *eps;
    int *t;
    unsigned char *has_cond;
    mdc_job_t **jobs;
    srv_request_t **owner; /* the request of each row of jobs */
} group_t;

#define MAX_GROUPS 4

typedef struct worker {
    srv_sched_t *s;
    int index;
    srv_request_t **act;
    int n_act;
    group_t groups[MAX_GROUPS];
    srv_request_t **pick;      /* (max_batch) scratch of pick_rows */
    double step_s[MAX_GROUPS]; /* the last step's seconds per group (latency scheduling) */
    double *frames_buf;
    unsigned seen_swaps; /* s->model_swaps when this worker last looked */
} worker_t;

static void group_close(group_t *g) {
    mdc_ctx_free(g->ctx);
    free(g->x);
    free(g->cond);
    free(g->eps);
    free(g->t);
    free(g->has_cond);
    free(g->jobs);
    free(g->owner);
    srv_model_release(g->model);
    memset(g, 0, sizeof *g);
}

static group_t *group_for(worker_t *w, srv_model_t *m) {
    for (int i = 0; i < MAX_GROUPS; i++)
        if (w->groups[i].model == m) return &w->groups[i];
    /* Evict cached models none of this worker's requests use any more. */
    for (int i = 0; i < MAX_GROUPS; i++) {
        group_t *g = &w->groups[i];
        if (!g->model) continue;
        int used = 0;
        for (int k = 0; k < w->n_act; k++) used |= w->act[k]->model == g->model;
        if (!used) group_close(g);
    }
    for (int i = 0; i < MAX_GROUPS; i++) {
        group_t *g = &w->groups[i];
        if (g->model) continue;
        const mdc_model_config_t *c = mdc_model_get_config(m->eng->model);
        int B = w->s->p.max_batch;
        g->kf = c->n_coef * c->n_feat;
        g->ctx = mdc_ctx_new(m->eng->model, B);
        g->x = malloc(sizeof(float) * (size_t) B * (size_t) g->kf);
        g->cond = malloc(sizeof(float) * (size_t) B * (size_t) g->kf);
        g->eps = malloc(sizeof(float) * (size_t) B * (size_t) g->kf);
        g->t = malloc(sizeof(int) * (size_t) B);
        g->has_cond = malloc((size_t) B);
        g->jobs = malloc(sizeof(mdc_job_t *) * (size_t) B);
        g->owner = malloc(sizeof(srv_request_t *) * (size_t) B);
        g->model = srv_model_retain(m);
        if (!g->ctx || !g->x || !g->cond || !g->eps || !g->t || !g->has_cond || !g->jobs ||
            !g->owner) {
            group_close(g);
            return NULL;
        }
        return g;
    }
    return NULL; /* more than MAX_GROUPS models live in one worker: wait for old ones */
}

/* Drops cached contexts of models that are neither current nor used here, so a replaced
 * model is freed as soon as its last request ends (not at this worker's next request). */
static void evict_stale(worker_t *w) {
    pthread_mutex_lock(&w->s->lock);
    srv_model_t *cur = w->s->model;
    pthread_mutex_unlock(&w->s->lock);
    for (int i = 0; i < MAX_GROUPS; i++) {
        group_t *g = &w->groups[i];
        if (!g->model || g->model == cur) continue;
        int used = 0;
        for (int k = 0; k < w->n_act; k++) used |= w->act[k]->model == g->model;
        if (!used) group_close(g);
    }
}

static void remove_active(worker_t *w, int k) {
    srv_sched_t *s = w->s;
    srv_request_t *r = w->act[k];
    w->act[k] = w->act[--w->n_act];
    pthread_mutex_lock(&s->lock);
    active_unlink(s, r);
    pthread_mutex_unlock(&s->lock);
}

/* Turns the parsed request into the engine's inputs: clips as motions (trimmed, at their own
 * rate or the model's), the transition parameters. */
static int build_inputs(srv_request_t *r, mdc_error_t *err) {
    const mdc_model_config_t *c = mdc_model_get_config(r->model->eng->model);
    const mdc_proto_request_t *q = &r->preq;
    mdc_motion_t **dst[2] = {&r->a, &r->b};
    for (int i = 0; i < 2; i++) {
        const mdc_proto_clip_t *clip = &q->clips[i];
        double rate = clip->rate > 0 ? clip->rate : (double) c->rate_hz;
        mdc_motion_t *m = mdc_motion_new(clip->trim_count, MDC_H36M_JOINTS, rate);
        if (!m) return mdc_error_set(err, MDC_ENOMEM, "out of memory for clip %c", 'a' + i);
        memcpy(m->pos, clip->frames + (size_t) clip->trim_first * MDC_H36M_JOINTS * 3,
               sizeof(float) * (size_t) clip->trim_count * MDC_H36M_JOINTS * 3);
        *dst[i] = m;
    }
    mdc_transition_params_t p = mdc_transition_default_params();
    p.gap = q->gaps[0];
    p.n_samples = q->samples;
    p.his = q->context_a;
    p.fut = q->context_b;
    p.pad = q->padding;
    p.sample.sampler = q->sampler;
    p.sample.steps = q->steps;
    p.sample.eta = q->eta;
    if (q->temperature >= 0) p.sample.temperature = q->temperature;
    p.sample.seed = r->seed;
    p.early_steps = q->early_steps;
    p.early_frames = q->early_frames;
    r->tp = p;
    return 0;
}

/* Builds the transition of a just-admitted request; 0, or ends it and returns -1. */
static int start_request(worker_t *w, srv_request_t *r) {
    srv_sched_t *s = w->s;
    r->t_start = srv_now();
    srv_metrics_observe(SRV_H_QUEUE_WAIT, r->t_start - r->t_recv);
    if (!r->model) {
        pthread_mutex_lock(&s->lock);
        active_unlink(s, r);
        pthread_mutex_unlock(&s->lock);
        end_request(s, r, SRV_OUT_FAILED, "no model is loaded");
        return -1;
    }
    mdc_error_t err = {{0}};
    double t_rig = srv_now();
    int prep = r->rig ? srv_rigconn_prepare(r, &err) : 0;
    r->rig_s += srv_now() - t_rig;
    if (prep < 0) {
        pthread_mutex_lock(&s->lock);
        active_unlink(s, r);
        pthread_mutex_unlock(&s->lock);
        end_request_code(s, r, SRV_OUT_INVALID, MDC_PROTO_EUNSUPPORTED, err.msg);
        return -1;
    }
    if (r->is_compose) {
        int code = MDC_PROTO_EINTERNAL;
        int chunk = r->chunk > 0 ? r->chunk : s->p.frames_per_chunk;
        int rc = srv_compose_start(r, s->out, chunk, &code, &err);
        if (rc < 0) {
            pthread_mutex_lock(&s->lock);
            active_unlink(s, r);
            pthread_mutex_unlock(&s->lock);
            char msg[600];
            snprintf(msg, sizeof msg, "%s", err.msg[0] ? err.msg : mdc_strerror(rc));
            end_request_code(s, r, code == MDC_PROTO_EINTERNAL ? SRV_OUT_FAILED : SRV_OUT_INVALID,
                             code, msg);
            return -1;
        }
        return 0;
    }
    int rc = build_inputs(r, &err);
    if (rc == 0) rc = mdc_transition_new(r->model->eng, r->a, r->b, &r->tp, &r->tr, &err);
    if (rc < 0) {
        pthread_mutex_lock(&s->lock);
        active_unlink(s, r);
        pthread_mutex_unlock(&s->lock);
        char msg[600];
        snprintf(msg, sizeof msg, "%s", err.msg[0] ? err.msg : mdc_strerror(rc));
        /* early frames the model's first window cannot hold: name the request's field */
        if (r->tp.early_frames > 0 && !strncmp(err.msg, "early frames: ", 14))
            snprintf(msg, sizeof msg, "complete.early: %s", err.msg + 14);
        /* The request parsed, so what the engine refuses is a request this model cannot
         * serve (PROTOCOL.md: `unsupported`, e.g. a gap longer than the window allows). */
        int code = rc == MDC_ENUMERIC ? MDC_PROTO_ENOT_FINITE
                   : rc == MDC_ENOMEM ? MDC_PROTO_EINTERNAL
                                      : MDC_PROTO_EUNSUPPORTED;
        end_request_code(s, r, rc == MDC_ENOMEM ? SRV_OUT_FAILED : SRV_OUT_INVALID, code, msg);
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ IMU */

/* Synthesises and streams every requested sensor for one finished sample. Returns the IMU
 * rows sent, or a negative status with err filled. */
static long long stream_imu(srv_sched_t *s, srv_request_t *r, const mdc_motion_t *m, int smp,
                            int his, int gap, mdc_error_t *err) {
    const mdc_proto_request_t *q = &r->preq;
    const mdc_model_config_t *c = mdc_model_get_config(r->model->eng->model);
    int chunk = r->chunk > 0 ? r->chunk : s->p.frames_per_chunk;
    long long sent = 0;
    for (int i = 0; i < q->n_imu; i++) {
        if (atomic_load(&r->stop)) break;
        const mdc_proto_imu_spec_t *sp = &q->imu[i];
        mdc_imu_sensor_t sensor;
        mdc_imu_params_t p;
        double rate;
        int rc = srv_imu_setup(r, i, smp, m->rate, &sensor, &p, &rate, err);
        if (rc < 0) return rc;
        /* generated frames alone are band-limited already; too short for the estimator */
        if (m->n_frames < mdc_imu_min_frames(&p, m->rate)) p.raw = 1;
        p.band.n_coef = c->n_coef;
        p.band.n_window = c->window;
        p.band.motion_rate = m->rate;
        p.band.gen_first = his;
        p.band.gen_count = gap;
        mdc_imu_output_t out;
        rc = mdc_imu_synth(m, &sensor, 1, rate, &p, &out, err);
        if (rc < 0) return mdc_error_prefix(err, rc, "imu sensor %d (%s)", i, sp->name);
        int ch = sp->mag ? 9 : 6;
        float *buf = malloc(sizeof(float) * (size_t) chunk * (size_t) ch);
        if (!buf) {
            mdc_imu_output_close(&out);
            return mdc_error_set(err, MDC_ENOMEM, "out of memory for IMU chunks");
        }
        for (int f = 0; f < out.n_samples && !atomic_load(&r->stop); f += chunk) {
            int n = out.n_samples - f < chunk ? out.n_samples - f : chunk;
            for (int k = 0; k < n; k++)
                memcpy(buf + (size_t) k * (size_t) ch, mdc_imu_at(&out, 0, f + k),
                       sizeof(float) * (size_t) ch);
            srv_msg_t *msg = srv_wire_imu(r, smp, i, f, n, ch, out.rate, buf);
            if (!msg) {
                free(buf);
                mdc_imu_output_close(&out);
                return mdc_error_set(err, MDC_ENOMEM, "out of memory encoding IMU");
            }
            emit(s, msg);
            sent += n;
            srv_metrics_count(SRV_C_IMU_SAMPLES, (uint64_t) n);
        }
        free(buf);
        mdc_imu_output_close(&out);
    }
    return sent;
}

/* Early frames (core/transition.h): once the first stage has early_steps steps, commits its
 * first early_frames gap frames and streams the output's frames up to them (A's context and
 * the committed frames) for every sample at once; finish_request sends the rest. On a rig
 * (output "rotations" or "both") those frames' rotations are solved at once
 * (srv_rigconn_solve: the final solve holds them, bit for bit). The parser refuses early
 * frames with contacts. Returns 0, or a negative status with err filled (the caller ends the
 * request). */
static int send_early(worker_t *w, srv_request_t *r, mdc_error_t *err) {
    srv_sched_t *s = w->s;
    int rc = mdc_transition_early_commit(r->tr, err);
    int chunk = r->chunk > 0 ? r->chunk : s->p.frames_per_chunk;
    int on_rig = r->rig && r->preq.output != MDC_PROTO_OUT_POSITIONS;
    int his = 0, gap = 0, fut = 0;
    mdc_transition_layout(r->tr, &his, &gap, &fut);
    for (int smp = 0; rc == 0 && smp < r->tp.n_samples && !atomic_load(&r->stop); smp++) {
        mdc_motion_t *m = NULL;
        if ((rc = mdc_transition_early_result(r->tr, smp, &m, err)) < 0) break;
        srv_rig_sample_t rs;
        memset(&rs, 0, sizeof rs);
        if (on_rig) {
            double t_rig = srv_now();
            rc = srv_rigconn_solve(r, m, his, gap, &rs, err);
            r->rig_s += srv_now() - t_rig;
            if (rc < 0) {
                mdc_motion_free(m);
                break;
            }
        }
        for (int f = 0; f < m->n_frames; f += chunk) {
            int n = m->n_frames - f < chunk ? m->n_frames - f : chunk;
            srv_wire_rows_t rows = {
                .pos = r->preq.output != MDC_PROTO_OUT_ROTATIONS
                           ? m->pos + (size_t) f * MDC_H36M_JOINTS * 3
                           : NULL,
                .n_rig = on_rig ? rs.n_joints : 0,
                .rot = on_rig ? rs.rot + (size_t) f * rs.n_joints * 4 : NULL,
                .root = on_rig ? rs.root + (size_t) f * 3 : NULL,
            };
            srv_msg_t *msg = srv_wire_frames_rows(r, &rows, smp, f, n, m->rate);
            /* binary with positions and rotations: the kind-1 message follows the kind-3 one,
             * as in finish_request */
            int two = on_rig && rows.pos && r->preq.encoding == MDC_PROTO_ENC_BINARY;
            srv_msg_t *msg2 = NULL;
            if (msg && two) {
                rows.n_rig = 0;
                msg2 = srv_wire_frames_rows(r, &rows, smp, f, n, m->rate);
            }
            if (!msg || (two && !msg2)) {
                srv_msg_free(msg);
                rc = mdc_error_set(err, MDC_ENOMEM, "out of memory encoding frames");
                break;
            }
            emit_frames(s, r, msg, msg2, n);
            r->early_sent += n;
        }
        srv_rig_sample_close(&rs);
        mdc_motion_free(m);
    }
    return rc;
}

/* Streams every sample's frames (and IMU), then `done`. */
static void finish_request(worker_t *w, srv_request_t *r) {
    srv_sched_t *s = w->s;
    srv_done_info_t d;
    memset(&d, 0, sizeof d);
    int his = 0, gap = 0, fut = 0;
    mdc_transition_layout(r->tr, &his, &gap, &fut);
    d.his = his;
    d.gap = gap;
    d.fut = fut;
    d.rate = mdc_transition_rate(r->tr);
    d.n_samples = r->tp.n_samples;
    mdc_seam_stats_t *seams = calloc((size_t) d.n_samples, sizeof *seams);
    /* quality of each sample (core/tquality.h): feet in `done`, every figure to /metrics */
    mdc_proto_feet_t *feet = calloc((size_t) d.n_samples, sizeof *feet);
    double(*qfig)[SRV_Q_COUNT] = calloc((size_t) d.n_samples, sizeof *qfig);
    if (!seams || !feet || !qfig) {
        free(seams), free(feet), free(qfig);
        end_request(s, r, SRV_OUT_FAILED, "out of memory");
        return;
    }
    d.seams = seams;
    d.feet = feet;
    int on_rig = r->rig && r->preq.output != MDC_PROTO_OUT_POSITIONS;
    mdc_proto_rig_seam_t *rseams = on_rig ? calloc((size_t) d.n_samples * 2, sizeof *rseams) : NULL;
    mdc_proto_rig_p95_t *rp95 = on_rig ? calloc((size_t) d.n_samples, sizeof *rp95) : NULL;
    if (on_rig && (!rseams || !rp95)) {
        free(seams), free(rseams), free(rp95), free(feet), free(qfig);
        end_request(s, r, SRV_OUT_FAILED, "out of memory");
        return;
    }
    d.rig_seams = rseams;
    d.rig_p95 = rp95;
    int chunk = r->chunk > 0 ? r->chunk : s->p.frames_per_chunk;
    for (int smp = 0; smp < r->tp.n_samples; smp++) {
        if (atomic_load(&r->stop)) break;
        mdc_motion_t *m = NULL;
        mdc_error_t err = {{0}};
        int rc = mdc_transition_result(r->tr, smp, &m, &err);
        if (rc < 0) {
            free(seams), free(rseams), free(rp95), free(feet), free(qfig);
            end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
            return;
        }
        d.n_frames = m->n_frames;
        mdc_transition_seams(m, his, gap, &seams[smp]);
        mdc_tquality_t tq;
        if (mdc_tquality(m, his, gap, &tq) == 0) {
            feet[smp] = (mdc_proto_feet_t){tq.floor_depth, tq.floor_below, tq.skating};
            double v[SRV_Q_COUNT] = {tq.seam_pos,    tq.seam_vel,    tq.seam_acc,
                                     tq.floor_depth, tq.floor_below, tq.skating};
            memcpy(qfig[smp], v, sizeof v);
        } else {
            qfig[smp][0] = NAN; /* out of memory for the floor's slices: not scored */
        }
        srv_rig_sample_t rs;
        memset(&rs, 0, sizeof rs);
        unsigned char *contacts = r->preq.contacts ? malloc((size_t) m->n_frames) : NULL;
        if (rc == 0 && r->preq.contacts)
            rc = contacts ? mdc_rig_wire_contacts(m, his, gap, contacts, &err)
                          : mdc_error_set(&err, MDC_ENOMEM, "out of memory");
        double t_rig = srv_now();
        if (rc == 0 && on_rig) rc = srv_rigconn_solve(r, m, his, gap, &rs, &err);
        if (on_rig) r->rig_s += srv_now() - t_rig;
        if (rc < 0) {
            mdc_motion_free(m);
            free(contacts);
            free(seams), free(rseams), free(rp95), free(feet), free(qfig);
            end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
            return;
        }
        if (on_rig) {
            for (int k = 0; k < 2 && k < rs.n_seams; k++) rseams[2 * smp + k] = rs.seam[k];
            rp95[smp] = rs.p95;
        }
        /* frames sent early (send_early) are these frames bit for bit: the rest follows */
        int f0 =
            mdc_transition_early_frames(r->tr) > 0 ? his + mdc_transition_early_frames(r->tr) : 0;
        for (int f = f0; f < m->n_frames; f += chunk) {
            int n = m->n_frames - f < chunk ? m->n_frames - f : chunk;
            srv_wire_rows_t rows = {
                .pos = r->preq.output != MDC_PROTO_OUT_ROTATIONS
                           ? m->pos + (size_t) f * MDC_H36M_JOINTS * 3
                           : NULL,
                .n_rig = on_rig ? rs.n_joints : 0,
                .rot = on_rig ? rs.rot + (size_t) f * rs.n_joints * 4 : NULL,
                .root = on_rig ? rs.root + (size_t) f * 3 : NULL,
                .contacts = contacts ? contacts + f : NULL,
            };
            srv_msg_t *msg = srv_wire_frames_rows(r, &rows, smp, f, n, m->rate);
            /* binary with positions and rotations: the kind-1 message follows the kind-3 one */
            srv_msg_t *msg2 = NULL;
            if (msg && on_rig && rows.pos && r->preq.encoding == MDC_PROTO_ENC_BINARY) {
                rows.n_rig = 0;
                msg2 = srv_wire_frames_rows(r, &rows, smp, f, n, m->rate);
            }
            if (!msg || (on_rig && rows.pos && r->preq.encoding == MDC_PROTO_ENC_BINARY && !msg2)) {
                srv_msg_free(msg);
                mdc_motion_free(m);
                free(contacts);
                srv_rig_sample_close(&rs);
                free(seams), free(rseams), free(rp95), free(feet), free(qfig);
                end_request(s, r, SRV_OUT_FAILED, "out of memory encoding frames");
                return;
            }
            emit_frames(s, r, msg, msg2, n);
            d.frames_sent += n;
        }
        free(contacts);
        srv_rig_sample_close(&rs);
        if (r->preq.n_imu > 0) {
            long long n = stream_imu(s, r, m, smp, his, gap, &err);
            if (n < 0) {
                mdc_motion_free(m);
                free(seams), free(rseams), free(rp95), free(feet), free(qfig);
                end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror((int) n));
                return;
            }
            d.imu_sent += n;
        }
        mdc_motion_free(m);
    }
    int stop = atomic_load(&r->stop);
    if (stop) {
        free(seams), free(rseams), free(rp95), free(feet), free(qfig);
        end_request(s, r, stop, outcome_message(stop));
        return;
    }
    double now = srv_now();
    d.queue_ms = (r->t_start - r->t_recv) * 1e3;
    d.compute_ms = (now - r->t_start) * 1e3;
    d.total_ms = (now - r->t_recv) * 1e3;
    d.first_frame_ms = r->t_first_frame ? (r->t_first_frame - r->t_recv) * 1e3 : 0;
    d.frames_sent += r->early_sent;
    d.steps = (long long) mdc_transition_steps_total(r->tr) * d.n_samples;
    d.rig_ms = r->rig_s * 1e3;
    d.mean_batch = r->n_batches ? (double) r->rows_sum / (double) r->n_batches : 0;
    srv_msg_t *msg = srv_wire_done(r, &d);
    for (int smp = 0; smp < d.n_samples; smp++)
        if (!isnan(qfig[smp][0]))
            srv_metrics_quality_observe(r->model ? r->model->generation : 0, qfig[smp]);
    free(seams), free(rseams), free(rp95), free(feet), free(qfig);
    if (msg) msg->flags |= SRV_MSG_FINAL;
    emit(s, msg);
    srv_metrics_request_outcome(SRV_OUT_DONE);
    srv_metrics_observe(SRV_H_TOTAL, now - r->t_recv);
    char q[96];
    srv_log(SRV_LOG_INFO, "request done",
            "conn=%llu req=%s samples=%d frames=%d steps=%d queue_ms=%.1f compute_ms=%.1f "
            "mean_batch=%.1f",
            (unsigned long long) r->conn_id, srv_log_quote(q, sizeof q, r->id, strlen(r->id), 60),
            d.n_samples, d.n_frames, (int) d.steps, d.queue_ms, d.compute_ms, d.mean_batch);
    srv_request_free(r);
}

/* A compose whose parts have all been streamed: `done` with its layout and seams. */
static void finish_compose(worker_t *w, srv_request_t *r) {
    srv_sched_t *s = w->s;
    srv_done_info_t d;
    memset(&d, 0, sizeof d);
    mdc_seam_stats_t *seams = NULL;
    mdc_error_t err = {{0}};
    int rc = srv_compose_done_info(r, &d, &seams, &err);
    if (rc < 0) {
        end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
        return;
    }
    double now = srv_now();
    d.queue_ms = (r->t_start - r->t_recv) * 1e3;
    d.compute_ms = (now - r->t_start) * 1e3;
    d.total_ms = (now - r->t_recv) * 1e3;
    d.first_frame_ms = r->t_first_frame ? (r->t_first_frame - r->t_recv) * 1e3 : 0;
    d.mean_batch = r->n_batches ? (double) r->rows_sum / (double) r->n_batches : 0;
    srv_msg_t *msg = srv_wire_done(r, &d);
    free(seams);
    if (msg) msg->flags |= SRV_MSG_FINAL;
    emit(s, msg);
    srv_metrics_request_outcome(SRV_OUT_DONE);
    srv_metrics_observe(SRV_H_TOTAL, now - r->t_recv);
    char q[96];
    srv_log(SRV_LOG_INFO, "request done",
            "conn=%llu req=%s kind=compose clips=%d samples=%d frames=%d steps=%lld "
            "queue_ms=%.1f compute_ms=%.1f mean_batch=%.1f",
            (unsigned long long) r->conn_id, srv_log_quote(q, sizeof q, r->id, strlen(r->id), 60),
            r->preq.n_clips, d.n_samples, d.n_frames, d.steps, d.queue_ms, d.compute_ms,
            d.mean_batch);
    srv_request_free(r);
}

/* Latency scheduling (sched.h): 1 while r waits for its early frames or its deadline is near
 * (the remaining steps at step_s each would take more than half the time left). */
static int urgent(const srv_request_t *r, double now, double step_s) {
    if (r->is_compose || !r->tr) return 0;
    if (r->tp.early_steps > 0 && mdc_transition_early_frames(r->tr) == 0) return 1;
    if (r->deadline > 0) {
        int left = mdc_transition_steps_total(r->tr) - mdc_transition_steps_done(r->tr);
        return 2.0 * left * step_s > r->deadline - now;
    }
    return 0;
}

/* Unfinished rows of a complete request. */
static int rows_left(srv_request_t *r) {
    mdc_job_t **jobs = NULL;
    int n = mdc_transition_jobs(r->tr, &jobs), rows = 0;
    for (int j = 0; j < n; j++) rows += !mdc_job_done(jobs[j]);
    return rows;
}

static int by_priority(const void *pa, const void *pb) {
    const srv_request_t *a = *(srv_request_t *const *) pa, *b = *(srv_request_t *const *) pb;
    if (a->in_batch != b->in_batch) return b->in_batch - a->in_batch; /* waited: taken first */
    if (a->urgent_now != b->urgent_now) return b->urgent_now - a->urgent_now;
    return a->t_recv < b->t_recv ? -1 : a->t_recv > b->t_recv; /* then oldest first */
}

/* Marks (in_batch) the complete requests on model m whose rows go into this step. */
static void pick_rows(worker_t *w, srv_model_t *m, double step_s) {
    const int cap = w->s->p.latency_rows;
    srv_request_t **c = w->pick;
    int n = 0, rows = 0, n_urgent = 0;
    double now = srv_now();
    for (int k = 0; k < w->n_act; k++) {
        srv_request_t *r = w->act[k];
        if (r->model != m || r->is_compose) continue;
        r->in_batch = 1;
        c[n++] = r;
        rows += rows_left(r);
        n_urgent += urgent(r, now, step_s);
    }
    if (cap <= 0 || rows <= cap || n_urgent == 0) return;
    for (int i = 0; i < n; i++) {
        c[i]->urgent_now = urgent(c[i], now, step_s);
        c[i]->in_batch = c[i]->skipped >= SRV_MAX_SKIP;
    }
    qsort(c, (size_t) n, sizeof *c, by_priority);
    int taken = 0;
    for (int i = 0; i < n; i++) {
        int need = rows_left(c[i]);
        if (c[i]->in_batch || taken == 0 || taken + need <= cap) {
            c[i]->in_batch = 1;
            taken += need;
        }
    }
}

/* One batched step over all of this worker's requests on model m. */
static void step_group(worker_t *w, srv_model_t *m) {
    group_t *g = group_for(w, m);
    if (!g) return;
    int B = 0;
    const int maxb = w->s->p.max_batch;
    /* Completes first (their rows were reserved at admission), then composes: each takes
     * whole junctions from what is left, keeping one junction's rows for every compose after
     * it, so none of them stalls (scompose.h). */
    int reserve = 0;
    const int gi = (int) (g - w->groups);
    pick_rows(w, m, w->step_s[gi]);
    for (int k = 0; k < w->n_act; k++) {
        srv_request_t *r = w->act[k];
        if (r->model != m) continue;
        if (r->is_compose) {
            reserve += srv_compose_min_rows(r);
            continue;
        }
        r->skipped = r->in_batch ? 0 : r->skipped + 1;
        if (!r->in_batch) continue;
        mdc_job_t **jobs = NULL;
        int n = mdc_transition_jobs(r->tr, &jobs);
        for (int j = 0; j < n && B < maxb; j++)
            if (!mdc_job_done(jobs[j])) g->owner[B] = r, g->jobs[B++] = jobs[j];
    }
    for (int k = 0; k < w->n_act; k++) {
        srv_request_t *r = w->act[k];
        if (r->model != m || !r->is_compose) continue;
        reserve -= srv_compose_min_rows(r);
        int limit = maxb - reserve;
        if (limit > B) {
            int b0 = B;
            B = srv_compose_gather(r, g->jobs, B, limit);
            for (int b = b0; b < B; b++) g->owner[b] = r;
        }
    }
    for (int b = 0; b < B; b++) {
        mdc_job_t *job = g->jobs[b];
        memcpy(g->x + (size_t) b * (size_t) g->kf, mdc_job_x(job), sizeof(float) * (size_t) g->kf);
        const float *c = mdc_job_cond(job);
        if (c)
            memcpy(g->cond + (size_t) b * (size_t) g->kf, c, sizeof(float) * (size_t) g->kf);
        else
            memset(g->cond + (size_t) b * (size_t) g->kf, 0, sizeof(float) * (size_t) g->kf);
        g->has_cond[b] = c != NULL;
        g->t[b] = mdc_job_timestep(job);
    }
    if (B == 0) return;
    double t0 = srv_now();
    int rc = mdc_model_forward(m->eng->model, g->ctx, B, g->x, g->t, g->cond, g->has_cond, g->eps);
    if (rc < 0) {
        srv_log(SRV_LOG_ERROR, "network evaluation failed", "status=%s rows=%d",
                mdc_status_name(rc), B);
        for (int k = 0; k < w->n_act; k++)
            if (w->act[k]->model == m) {
                int zero = 0;
                atomic_compare_exchange_strong(&w->act[k]->stop, &zero, SRV_OUT_FAILED);
            }
        return;
    }
    /* A non-finite eps leaves the job's state as it was, and the network is deterministic:
     * the same rows would give the same NaN at every later step, so the request ends now
     * with model_fault instead of repeating the step forever. Load refuses non-finite
     * weights, so this takes weights that overflow on some input. */
    for (int b = 0; b < B; b++) {
        int src = mdc_job_step(g->jobs[b], g->eps + (size_t) b * (size_t) g->kf);
        if (src >= 0) continue;
        int zero = 0;
        atomic_compare_exchange_strong(&g->owner[b]->stop, &zero,
                                       src == MDC_ENUMERIC ? SRV_OUT_MODEL_FAULT : SRV_OUT_FAILED);
    }
    double dt = srv_now() - t0;
    w->step_s[gi] = dt;
    srv_metrics_observe(SRV_H_STEP, dt);
    srv_metrics_observe(SRV_H_BATCH, B);
    srv_metrics_count(SRV_C_STEPS, 1);
    srv_metrics_count(SRV_C_ROWS, (uint64_t) B);
    for (int k = 0; k < w->n_act; k++)
        if (w->act[k]->model == m && (w->act[k]->is_compose || w->act[k]->in_batch)) {
            w->act[k]->rows_sum += B;
            w->act[k]->n_batches++;
        }
}

static int stage_done(srv_request_t *r) {
    mdc_job_t **jobs = NULL;
    int n = mdc_transition_jobs(r->tr, &jobs);
    for (int j = 0; j < n; j++)
        if (!mdc_job_done(jobs[j])) return 0;
    return 1;
}

/* Rows a request reserves at admission: its samples; a compose, one junction's samples (it
 * takes more per step when they are free). */
static int rows_of(srv_request_t *r) {
    if (r->is_compose) return srv_compose_min_rows(r);
    return r->preq.samples > 0 ? r->preq.samples : 1;
}

static void *worker_main(void *arg) {
    worker_t *w = arg;
    srv_sched_t *s = w->s;
    const int maxb = s->p.max_batch;
    srv_request_t **adm = calloc((size_t) maxb, sizeof *adm);
    for (;;) {
        int n_adm = 0;
        pthread_mutex_lock(&s->lock);
        while (!s->stopping && w->n_act == 0 && !s->q_head && w->seen_swaps == s->model_swaps)
            pthread_cond_wait(&s->wake, &s->lock);
        if (s->stopping && w->n_act == 0) {
            pthread_mutex_unlock(&s->lock);
            break;
        }
        int model_changed = w->seen_swaps != s->model_swaps;
        w->seen_swaps = s->model_swaps;
        int rows = 0;
        for (int k = 0; k < w->n_act; k++) rows += rows_of(w->act[k]);
        while (s->q_head && w->n_act + n_adm < maxb && rows + rows_of(s->q_head) <= maxb) {
            srv_request_t *r = s->q_head;
            q_unlink(s, r);
            active_link(s, r);
            r->state = 1;
            r->model = srv_model_retain(s->model);
            rows += rows_of(r);
            adm[n_adm++] = r;
        }
        /* Another idle worker may take what this one left in the queue. */
        if (s->q_head) pthread_cond_signal(&s->wake);
        pthread_mutex_unlock(&s->lock);
        if (model_changed) evict_stale(w);

        for (int i = 0; i < n_adm; i++)
            if (start_request(w, adm[i]) == 0) w->act[w->n_act++] = adm[i];

        double now = srv_now();
        int stopped = 0;
        for (int k = 0; k < w->n_act;) {
            srv_request_t *r = w->act[k];
            int stop = atomic_load(&r->stop);
            if (!stop && r->deadline > 0 && now > r->deadline) stop = SRV_OUT_DEADLINE;
            if (stop) {
                remove_active(w, k);
                end_request(s, r, stop, outcome_message(stop));
                stopped++;
                continue;
            }
            k++;
        }
        if (stopped) evict_stale(w);
        if (w->n_act == 0) continue;

        /* One evaluation per distinct model (normally one; two right after a reload). */
        srv_model_t *done_models[MAX_GROUPS * 4];
        int n_dm = 0;
        for (int k = 0; k < w->n_act; k++) {
            srv_model_t *m = w->act[k]->model;
            int seen = 0;
            for (int i = 0; i < n_dm; i++) seen |= done_models[i] == m;
            if (seen || n_dm >= (int) (sizeof done_models / sizeof *done_models)) continue;
            done_models[n_dm++] = m;
            step_group(w, m);
        }

        int n_before = w->n_act;
        for (int k = 0; k < w->n_act;) {
            srv_request_t *r = w->act[k];
            if (atomic_load(&r->stop)) {
                k++;
                continue;
            } /* handled next round */
            if (r->is_compose) {
                mdc_error_t err = {{0}};
                int chunk = r->chunk > 0 ? r->chunk : s->p.frames_per_chunk;
                int rc = srv_compose_advance(r, s->out, chunk, &err);
                if (rc < 0) {
                    remove_active(w, k);
                    end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
                    continue;
                }
                if (!atomic_load(&r->stop) && srv_compose_finished(r)) {
                    remove_active(w, k);
                    finish_compose(w, r);
                    continue;
                }
                if (++r->steps_since_progress >= s->p.progress_every) {
                    r->steps_since_progress = 0;
                    int done = 0, total = 0;
                    srv_compose_progress(r, &done, &total);
                    emit(s, srv_wire_progress(r, done, total));
                }
                k++;
                continue;
            }
            if (mdc_transition_early_due(r->tr)) {
                mdc_error_t err = {{0}};
                int rc = send_early(w, r, &err);
                if (rc < 0) {
                    remove_active(w, k);
                    end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
                    continue;
                }
            }
            if (stage_done(r)) {
                mdc_error_t err = {{0}};
                int rc = mdc_transition_next(r->tr, &err);
                if (rc == 0) {
                    remove_active(w, k);
                    finish_request(w, r);
                    continue;
                }
                if (rc < 0) {
                    remove_active(w, k);
                    end_request(s, r, SRV_OUT_FAILED, err.msg[0] ? err.msg : mdc_strerror(rc));
                    continue;
                }
            }
            if (++r->steps_since_progress >= s->p.progress_every) {
                r->steps_since_progress = 0;
                emit(s, srv_wire_progress(r, mdc_transition_steps_done(r->tr),
                                          mdc_transition_steps_total(r->tr)));
            }
            k++;
        }
        if (w->n_act < n_before) evict_stale(w);
    }
    free(adm);
    for (int i = 0; i < MAX_GROUPS; i++) group_close(&w->groups[i]);
    return NULL;
}

/* ------------------------------------------------------------------ lifecycle */

srv_sched_t *srv_sched_new(const srv_sched_params_t *p, srv_outq_t *out) {
    srv_sched_t *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->p = *p;
    if (s->p.progress_every < 1) s->p.progress_every = 1;
    if (s->p.frames_per_chunk < 1) s->p.frames_per_chunk = 32;
    s->out = out;
    srv_metrics_gauge_set(SRV_G_QUEUE_CAP, p->queue_size);
    srv_metrics_gauge_set(SRV_G_WORKERS, p->workers);
    pthread_mutex_init(&s->lock, NULL);
    pthread_cond_init(&s->wake, NULL);
    s->threads = calloc((size_t) p->workers, sizeof *s->threads);
    worker_t *ws = calloc((size_t) p->workers, sizeof *ws);
    if (!s->threads || !ws) {
        free(s->threads);
        free(ws);
        free(s);
        return NULL;
    }
    s->workers = ws;
    for (int i = 0; i < p->workers; i++) {
        ws[i].s = s;
        ws[i].index = i;
        ws[i].act = calloc((size_t) p->max_batch, sizeof *ws[i].act);
        ws[i].pick = calloc((size_t) p->max_batch, sizeof *ws[i].pick);
        if (pthread_create(&s->threads[i], NULL, worker_main, &ws[i]) != 0) break;
        s->n_threads++;
    }
    return s;
}

void srv_sched_free(srv_sched_t *s) {
    if (!s) return;
    srv_sched_cancel(s, 0, NULL, SRV_OUT_SHUTDOWN);
    pthread_mutex_lock(&s->lock);
    s->stopping = 1;
    pthread_cond_broadcast(&s->wake);
    pthread_mutex_unlock(&s->lock);
    for (int i = 0; i < s->n_threads; i++) pthread_join(s->threads[i], NULL);
    worker_t *ws = s->workers;
    for (int i = 0; i < s->p.workers; i++) free(ws[i].act), free(ws[i].pick);
    free(ws);
    /* Submissions after stopping are refused, so the queue is empty here. */
    srv_model_release(s->model);
    pthread_cond_destroy(&s->wake);
    pthread_mutex_destroy(&s->lock);
    free(s->threads);
    free(s);
}
