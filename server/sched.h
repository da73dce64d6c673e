/*
 * sched.h - the request queue, the compute workers and continuous batching.
 *
 *   srv_sched_t *s = srv_sched_new(&params, &outq);     // starts params.workers threads
 *   srv_sched_set_model(s, model);                       // a srv_model_t (refcounted engine)
 *   int pos; srv_sched_submit(s, req, &pos);            // loop thread: O(1), never blocks
 *   srv_sched_cancel(s, conn_id, "r1", SRV_OUT_CANCELLED);
 *   srv_sched_cancel(s, conn_id, NULL, SRV_OUT_DISCONNECTED);   // all of a connection's
 *   srv_sched_free(s);                                   // stops and joins the workers
 *
 * Batching: every worker keeps a set of active requests and, at each step boundary, admits
 * queued requests while their rows (one per sample) fit in max_batch, then runs ONE
 * mdc_model_forward over the rows of all its active requests (grouped by model, normally one
 * group) and hands every job its row of eps.
 *
 * Latency scheduling (latency_rows > 0): a request is urgent while it waits for its early
 * frames (PROTOCOL.md "Early frames") or while its deadline is nearer than twice the time its
 * remaining steps take at the last step's pace. When urgent requests run and the rows of all
 * exceed latency_rows, a step takes every request that waited SRV_MAX_SKIP steps in a row,
 * then the urgent requests oldest first, then the others oldest first, up to latency_rows
 * rows in all (more when the ones that waited need more, and at least one request); the rest
 * wait for the next step. A smaller step is faster, so the urgent requests reach their first
 * frames sooner, also when many arrive together; a request waits at most SRV_MAX_SKIP steps
 * in a row, so none starves. Without urgent requests every running
 * request steps every time, as with latency_rows 0. Requests therefore join and leave the batch at
 * step boundaries; a request's samples always run on one worker. Cancel, disconnect, a passed
 * deadline or a drain is honoured at the next step boundary.
 *
 * Output: workers encode every message (proto/ through wire.h) and push it to the outq with
 * the connection id; the loop looks the connection up by id, so a connection that closed in
 * the meantime simply drops the message. A request ends with exactly one message flagged
 * SRV_MSG_FINAL (`done` or `error`), except after a disconnect, where nothing is sent.
 *
 * Models: srv_model_t wraps an engine with an atomic reference count. A request takes a
 * reference when a worker admits it and keeps that model to the end, so SIGHUP can swap in
 * a new model while old requests finish on the old one; the last release frees the engine.
 *
 * Threads: submit/cancel/set_model/stats may be called from any thread (one mutex); the
 * request is owned by the scheduler once submit returns 0.
 */
#ifndef MDC_SERVER_SCHED_H
#define MDC_SERVER_SCHED_H

#include <stdatomic.h>
#include <stdint.h>

#include "bvh.h"
#include "outq.h"
#include "proto.h"
#include "transition.h"

struct srv_rig; /* rigconn.h */

/* ------------------------------------------------------------------ models */

typedef struct srv_model {
    atomic_int refs;
    mdc_engine_t *eng;
    int generation;  /* 1 for the first model, +1 per successful reload */
    char path[1024];
} srv_model_t;

/* Takes ownership of eng; refs = 1. */
srv_model_t *srv_model_new(mdc_engine_t *eng, const char *path, int generation);
srv_model_t *srv_model_retain(srv_model_t *m);
void srv_model_release(srv_model_t *m);

/* ------------------------------------------------------------------ requests */

typedef struct srv_request {
    /* filled by the submitter */
    uint64_t conn_id;
    uint32_t handle;                  /* per-connection handle (binary messages, status) */
    char id[MDC_PROTO_ID_MAX + 1];    /* the client's request id */
    mdc_proto_request_t preq;         /* the parsed request, owned (clips, gaps, imu) */
    uint64_t seed;                    /* the seed used (client's or server-picked) */
    int chunk;                        /* frames per streamed chunk */
    double t_recv;                    /* srv_now() when the message arrived */
    double deadline;                  /* srv_now()-based deadline, 0 = none */
    int is_compose;                   /* a `compose` (scompose.h), else a `complete` */
    struct srv_rig *rig;              /* rotation clips: the connection's rig (a reference,
                                       * rigconn.h), else NULL */

    /* scheduler-private */
    struct srv_request *next, *prev; /* pending queue or active registry */
    atomic_int stop;              /* 0, or the srv_outcome_t that ends it */
    int state;                    /* 0 queued, 1 active */
    double t_start, t_first_frame;
    srv_model_t *model;
    mdc_motion_t *a, *b;              /* clips converted at admission */
    mdc_transition_params_t tp;
    mdc_transition_t *tr;             /* complete */
    struct srv_compose *cs;           /* compose: built at admission (scompose.c) */
    mdc_bvh_t **rig_clips;            /* (n_rig_clips) rotation clips on the rig (rigconn.c) */
    int n_rig_clips;
    double rig_s;                     /* seconds spent on the rig (done.timings.rig_ms) */
    int steps_since_progress;
    long long early_sent;          /* frame rows sent early (sched.c send_early) */
    int skipped;                   /* steps in a row it waited (latency scheduling) */
    int in_batch;                  /* its rows are in the current evaluation */
    int urgent_now;                /* urgent at this step (latency scheduling) */
    long long rows_sum, n_batches; /* batch sizes this request saw */
} srv_request_t;

srv_request_t *srv_request_new(void);
void srv_request_free(srv_request_t *r);

/* Monotonic seconds. */
double srv_now(void);

/* ------------------------------------------------------------------ scheduler */

typedef struct srv_sched_params {
    int workers;
    int max_batch;
    int queue_size;
    int progress_every;
    int frames_per_chunk;
    int latency_rows; /* latency scheduling (above); 0 = off (the config's default) */
} srv_sched_params_t;

/* Steps a request may wait in a row under latency scheduling. */
#define SRV_MAX_SKIP 4

typedef struct srv_sched srv_sched_t;

srv_sched_t *srv_sched_new(const srv_sched_params_t *p, srv_outq_t *out);
void srv_sched_free(srv_sched_t *s);

/* Replaces the model new requests get (takes the caller's reference; NULL = none). */
void srv_sched_set_model(srv_sched_t *s, srv_model_t *m);
/* A new reference to the current model, or NULL. */
srv_model_t *srv_sched_get_model(srv_sched_t *s);

/* Queues r. 0 and *position (0 = next to run) on success; MDC_EBUSY when the queue is full
 * (r still belongs to the caller). */
int srv_sched_submit(srv_sched_t *s, srv_request_t *r, int *position);
/* Ends the matching requests (req_id NULL = all of conn_id; conn_id 0 with req_id NULL = all
 * requests) with `outcome`: queued ones at once, running ones at their next step. Returns how
 * many matched. */
int srv_sched_cancel(srv_sched_t *s, uint64_t conn_id, const char *req_id, int outcome);
/* Queued + active requests. */
int srv_sched_pending(srv_sched_t *s);
/* Ends queued requests whose deadline passed by `now` (running ones are checked by their
 * worker at each step). Returns how many. */
int srv_sched_expire(srv_sched_t *s, double now);
/* Current queue position (0 = next) of a queued request, or -1 when it is not queued. */
int srv_sched_position(srv_sched_t *s, uint64_t conn_id, uint32_t handle);

#endif
