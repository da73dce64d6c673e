/*
 * server.c - connections, HTTP endpoints, signals, model loading and the drain (server.h).
 *
 * Design. libwebsockets runs on the libuv loop main() owns (LWS_SERVER_OPTION_LIBUV with
 * foreign_loops), so the loop also carries our own handles: the outq's uv_async_t, the
 * signals, the drain and watchdog timers, and model loads on libuv's thread pool. One lws
 * protocol ("mdc.v1") serves both the WebSocket sessions and the HTTP endpoints; static files
 * are an lws file mount on web_root.
 *
 * The loop thread never computes: a message callback reassembles fragments (capped at
 * max_message_bytes), parses with proto/ (bounded by the limits), and either answers at once
 * (errors, hello, status, cancel) or hands a request to the scheduler. Results come back as
 * encoded srv_msg_t through the outq; the async callback drains the whole queue, finds each
 * connection by id (it may have closed meanwhile) and appends to that connection's output
 * list. Each LWS_CALLBACK_SERVER_WRITEABLE writes exactly one message and re-arms. A
 * connection whose list grows past max_output_bytes is a client that stopped reading: it is
 * closed and its requests stopped, never buffered without bound.
 *
 * Connection ids count up from 1 and are never reused, so a stale id from a worker never
 * reaches a newer connection; a small hash table maps them to sessions.
 *
 * Drain (SIGTERM/SIGINT): new requests get `shutting_down`, accepted ones run on; a 50 ms
 * timer watches for "nothing queued, nothing running, nothing left to write". At
 * drain_timeout the scheduler ends what is left with `shutting_down` (at the next step), the
 * final messages are flushed, then the workers are joined, our handles closed and the lws
 * context destroyed from inside the loop; srv_free completes the destroy after uv_run.
 *
 * Security (docs/SERVER.md, "Security"). Every WebSocket upgrade passes one gate,
 * LWS_CALLBACK_HTTP_CONFIRM_UPGRADE, where the headers are still readable and an HTTP status
 * can still be sent: the bearer token (compared in time that depends only on the secret's
 * length), then the Origin allow-list, then the per-address cap; a refusal is an ordinary
 * HTTP response (401, 403, 429) and the socket closes, so clients see why. The token is read
 * once at start (a file, so systemd's LoadCredential= can supply it and it never shows in
 * argv or --print-config). TLS is lws's own (OpenSSL): the certificate files are opened by us
 * first, so a wrong path stops the start with a message naming it rather than lws's generic
 * vhost failure. Sizes a client controls are all bounded by config (proto limits, message
 * reassembly, HTTP headers, requests in flight, queued output).
 */
#include "server.h"

#include <errno.h>
#include <libwebsockets.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>

#ifdef MDC_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

#include "imu.h"
#include "log.h"
#include "metrics.h"
#include "outq.h"
#include "auth.h"
#include "fdbudget.h"
#include "bvhmap.h"
#include "proto.h"
#include "rigconn.h"
#include "rxcheck.h"
#include "sched.h"
#include "wire.h"

/* ------------------------------------------------------------------ state */

/* A request the loop has accepted and whose final message it has not yet seen. */
typedef struct inflight {
    char id[MDC_PROTO_ID_MAX + 1];
    uint32_t handle;
    int state; /* mdc_proto_req_state_kind_t */
    int position;
    int step, total;
    double t_accepted;
    int is_compose; /* its frames stream while it still computes (not "streaming" then) */
} inflight_t;

/* Per-connection data (lws allocates it zeroed, per_session_data_size). HTTP requests use
 * the http_* fields only. */
typedef struct sess {
    struct lws *wsi;
    uint64_t id;
    int is_ws;
    int dead;       /* closing: drop output, ignore input */
    int going_away; /* the drain is over: close 1001 sent, counted in srv_t.goodbyes */
    void *bvh;      /* a POST /v1/bvh upload of this connection (bvhmap.h) */
    /* reassembly of one client message */
    char *rx;
    size_t rx_len, rx_cap;
    int rx_skip; /* discarding the rest of an oversize message */
    int rx_binary;
    /* output */
    srv_msg_t *out_head, *out_tail;
    size_t out_bytes;
    /* requests */
    inflight_t *inf;
    int n_inf, cap_inf;
    uint32_t next_handle;
    srv_rig_t *rig; /* the declared rig (rigconn.h), NULL until one is */
    /* http */
    char *http_body;
    size_t http_len;
    /* peer address (numeric), for max_connections_per_address */
    char peer[64];
} sess_t;

struct srv {
    const srv_config_t *cfg;
    uv_loop_t *loop;
    struct lws_context *ctx;
    struct lws_vhost *vh;
    int port;
    int exit_code;
    mdc_proto_limits_t lim;
    lws_retry_bo_t retry;
    struct lws_protocols protocols[2];
    struct lws_http_mount mounts[4];

    uv_async_t wake;
    srv_outq_t outq;
    srv_sched_t *sched;
    uv_signal_t sig_term, sig_int, sig_hup;
    uv_timer_t drain_timer, watchdog_timer, sweep_timer;
    int handles_open;

    /* connection table (id -> session) */
    sess_t **slots;
    uint32_t n_slots, n_used;
    uint64_t next_conn_id;
    int n_ws;
    int max_conns; /* max_connections, clamped to what the descriptor limit allows */
    int fd_budget; /* descriptors lws may hold (fd_limit_per_thread) */
    srv_log_limit_t refuse_limit, lws_limit;
    long inflight_total;

    /* model loading */
    uv_work_t load_req;
    int loading, reload_pending, model_gen, have_model;
    char load_path[1024];
    mdc_engine_t *load_eng;
    mdc_error_t load_err;
    int load_rc;

    /* drain */
    int draining, drain_cancelled, stopping, quiet_ticks;
    double goodbye_start; /* when close 1001 went to every connection, 0 before */
    int goodbyes;         /* of those, the ones lws has not destroyed yet */
    double drain_start;
    uint64_t seed_ctr;
    unsigned sweeps;
    char last_status[200];

    /* security */
    char *token; /* NULL: no token required */
    size_t token_len;
    int tls;
};

static srv_t *g_srv; /* the one server; lws callbacks reach it through the protocol's user */

static void notify(const char *state) {
#ifdef MDC_HAVE_SYSTEMD
    sd_notify(0, state);
#else
    (void) state;
#endif
}

static void update_ready(srv_t *s) {
    int ready = s->have_model && !s->draining;
    srv_metrics_gauge_set(SRV_G_READY, ready);
}

/* ------------------------------------------------------------------ connection table */

/* Open addressing with linear probing, keyed by the connection id (1, 2, 3, ... never
 * reused), with backward-shift deletion so no tombstones pile up. Load stays <= 1/2. */
static uint32_t slot_of(const srv_t *s, uint64_t id) {
    return (uint32_t) ((id * 0x9E3779B97F4A7C15ull) >> 32) & (s->n_slots - 1);
}

static int table_grow(srv_t *s) {
    uint32_t old_n = s->n_slots, n = old_n ? old_n * 2 : 256;
    sess_t **old = s->slots;
    sess_t **sl = calloc(n, sizeof *sl);
    if (!sl) return -1;
    s->slots = sl;
    s->n_slots = n;
    for (uint32_t i = 0; i < old_n; i++) {
        if (!old[i]) continue;
        uint32_t k = slot_of(s, old[i]->id);
        while (sl[k]) k = (k + 1) & (n - 1);
        sl[k] = old[i];
    }
    free(old);
    return 0;
}

static int table_add(srv_t *s, sess_t *ss) {
    if ((s->n_used + 1) * 2 > s->n_slots && table_grow(s) < 0) return -1;
    ss->id = ++s->next_conn_id;
    uint32_t k = slot_of(s, ss->id);
    while (s->slots[k]) k = (k + 1) & (s->n_slots - 1);
    s->slots[k] = ss;
    s->n_used++;
    return 0;
}

static sess_t *table_get(srv_t *s, uint64_t id) {
    if (!s->n_slots) return NULL;
    for (uint32_t k = slot_of(s, id); s->slots[k]; k = (k + 1) & (s->n_slots - 1))
        if (s->slots[k]->id == id) return s->slots[k];
    return NULL;
}

static void table_del(srv_t *s, sess_t *ss) {
    if (!s->n_slots) return;
    uint32_t mask = s->n_slots - 1, k = slot_of(s, ss->id);
    while (s->slots[k] && s->slots[k] != ss) k = (k + 1) & mask;
    if (!s->slots[k]) return;
    s->slots[k] = NULL;
    s->n_used--;
    /* shift back the entries of the probe run that follows */
    for (uint32_t j = (k + 1) & mask; s->slots[j]; j = (j + 1) & mask) {
        uint32_t home = slot_of(s, s->slots[j]->id);
        /* move j to the hole k when its home is not cyclically within (k, j] */
        int between = k <= j ? (home > k && home <= j) : (home > k || home <= j);
        if (!between) {
            s->slots[k] = s->slots[j];
            s->slots[j] = NULL;
            k = j;
        }
    }
}

/* ------------------------------------------------------------------ output */

static void sess_drop_output(srv_t *s, sess_t *ss) {
    srv_metrics_gauge_add(SRV_G_OUT_BYTES, -(int64_t) ss->out_bytes);
    srv_msg_free_list(ss->out_head);
    ss->out_head = ss->out_tail = NULL;
    ss->out_bytes = 0;
}

static void sess_forget_requests(srv_t *s, sess_t *ss) {
    if (ss->n_inf) srv_sched_cancel(s->sched, ss->id, NULL, SRV_OUT_DISCONNECTED);
    s->inflight_total -= ss->n_inf;
    ss->n_inf = 0;
}

/* Marks a connection for closing: its requests stop, its output is dropped, lws closes it on
 * the next service pass. */
static void sess_kill(srv_t *s, sess_t *ss, const char *why) {
    if (ss->dead) return;
    ss->dead = 1;
    srv_log(SRV_LOG_WARN, "closing connection", "conn=%llu reason=\"%s\" queued_bytes=%zu",
            (unsigned long long) ss->id, why, ss->out_bytes);
    sess_forget_requests(s, ss);
    sess_drop_output(s, ss);
    lws_set_timeout(ss->wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
}

/* Appends m to the connection's output (takes ownership). */
static void sess_send(srv_t *s, sess_t *ss, srv_msg_t *m) {
    if (!m) return;
    if (ss->dead) {
        srv_msg_free(m);
        return;
    }
    if (ss->out_bytes + m->len > (size_t) s->cfg->max_output_bytes) {
        srv_msg_free(m);
        srv_metrics_count(SRV_C_SLOW_CLOSED, 1);
        sess_kill(s, ss, "output limit reached: the client is not reading");
        return;
    }
    m->next = NULL;
    if (ss->out_tail)
        ss->out_tail->next = m;
    else
        ss->out_head = m;
    ss->out_tail = m;
    ss->out_bytes += m->len;
    srv_metrics_gauge_add(SRV_G_OUT_BYTES, (int64_t) m->len);
    lws_callback_on_writable(ss->wsi);
}

static void send_error(srv_t *s, sess_t *ss, int code, const char *id, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static void send_error(srv_t *s, sess_t *ss, int code, const char *id, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    srv_metrics_count(SRV_C_PROTO_ERRORS, 1);
    sess_send(s, ss, srv_wire_error(ss->id, id, code, msg));
}

static const char k_unmasked[] = "client frames must be masked (RFC 6455 section 5.1)";

/* Closes a WebSocket with a close frame carrying code and why, from outside lws's callbacks
 * (a timer). lws sends the frame at the next writeable and waits for the client's close
 * (5 s at most); LWS_CALLBACK_CLOSED runs before this returns. Returning -1 from a
 * WRITEABLE callback instead drops the socket without the frame (clients see 1006). */
static void close_with(struct lws *wsi, int code, const char *why) {
    lws_close_reason(wsi, (enum lws_close_status) code, (unsigned char *) why, strlen(why));
    lws_set_timeout(wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_SYNC);
}

static int write_one(srv_t *s, sess_t *ss) {
    srv_msg_t *m = ss->out_head;
    if (!m || ss->dead) return 0;
    ss->out_head = m->next;
    if (!ss->out_head) ss->out_tail = NULL;
    ss->out_bytes -= m->len;
    srv_metrics_gauge_add(SRV_G_OUT_BYTES, -(int64_t) m->len);
    int n = lws_write(ss->wsi, m->data, m->len,
                      (m->flags & SRV_MSG_BINARY) ? LWS_WRITE_BINARY : LWS_WRITE_TEXT);
    size_t len = m->len;
    srv_msg_free(m);
    if (n < (int) len) return -1; /* lws buffers partial sends itself; < len is an error */
    srv_metrics_count(SRV_C_BYTES_SENT, len);
    if (ss->out_head) lws_callback_on_writable(ss->wsi);
    return 0;
}

/* ------------------------------------------------------------------ worker results */

static inflight_t *inf_find_handle(sess_t *ss, uint32_t h) {
    for (int i = 0; i < ss->n_inf; i++)
        if (ss->inf[i].handle == h) return &ss->inf[i];
    return NULL;
}

static inflight_t *inf_find_id(sess_t *ss, const char *id) {
    for (int i = 0; i < ss->n_inf; i++)
        if (strcmp(ss->inf[i].id, id) == 0) return &ss->inf[i];
    return NULL;
}

static void on_wake(uv_async_t *h) {
    srv_t *s = h->data;
    srv_msg_t *m = srv_outq_take(&s->outq);
    while (m) {
        srv_msg_t *next = m->next;
        sess_t *ss = table_get(s, m->conn_id);
        if (!ss || ss->dead) {
            srv_msg_free(m);
            m = next;
            continue;
        }
        inflight_t *f = m->handle ? inf_find_handle(ss, m->handle) : NULL;
        if (f) {
            if (m->kind == SRV_KIND_PROGRESS) {
                f->state = MDC_PROTO_STATE_RUNNING;
                f->step = m->step;
                f->total = m->total;
            } else if ((m->kind == SRV_KIND_FRAMES || m->kind == SRV_KIND_IMU) &&
                       (!f->is_compose || (f->total > 0 && f->step >= f->total))) {
                f->state = MDC_PROTO_STATE_STREAMING;
                f->step = f->total;
            } else if (m->kind == SRV_KIND_FRAMES || m->kind == SRV_KIND_IMU) {
                f->state = MDC_PROTO_STATE_RUNNING; /* a compose's early parts */
            }
            if (m->flags & SRV_MSG_FINAL) {
                *f = ss->inf[--ss->n_inf];
                s->inflight_total--;
            }
        }
        sess_send(s, ss, m);
        m = next;
    }
}

/* ------------------------------------------------------------------ client messages */

static uint64_t pick_seed(srv_t *s) {
    /* splitmix64 over a counter and the clock: distinct per request, reported in accepted */
    uint64_t z =
        (uint64_t) time(NULL) * 0x9E3779B97F4A7C15ull + ++s->seed_ctr * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (z ^ (z >> 31)) & 0x1FFFFFFFFFFFFFull; /* 53 bits: exact in a JSON double */
}

static void fill_model_info(srv_model_t *m, mdc_proto_hello_reply_t *h) {
    const mdc_model_config_t *c = mdc_model_get_config(m->eng->model);
    const char *base = strrchr(m->path, '/');
    snprintf(h->model.name, sizeof h->model.name, "%.64s", base ? base + 1 : m->path);
    h->model.window = c->window;
    h->model.coefs = c->n_coef;
    h->model.features = c->n_feat;
    h->model.blocks = c->n_blocks;
    h->model.latent = c->latent;
    h->model.heads = c->heads;
    h->model.params = (long long) mdc_model_n_params(m->eng->model);
    h->model.his = c->t_his;
    h->model.fut = c->t_fut;
    h->model.diffusion_steps = c->n_steps;
    snprintf(h->model.schedule, sizeof h->model.schedule, "%s",
             mdc_schedule_kind_name(c->schedule));
    h->rate = c->rate_hz;
}

static void on_hello(srv_t *s, sess_t *ss, const mdc_proto_msg_t *msg) {
    if (msg->hello.version != MDC_PROTO_VERSION) {
        send_error(s, ss, MDC_PROTO_EVERSION, NULL,
                   "hello.version: this server speaks %s version %d, the client %d",
                   MDC_PROTO_SUBPROTOCOL, MDC_PROTO_VERSION, msg->hello.version);
        return;
    }
    mdc_proto_hello_reply_t h;
    memset(&h, 0, sizeof h);
    snprintf(h.server, sizeof h.server, "mdcd/%s", MDC_VERSION);
    h.version = MDC_PROTO_VERSION;
    h.minor = MDC_PROTO_MINOR;
    h.limits = s->lim;
    srv_model_t *m = srv_sched_get_model(s->sched);
    if (m) fill_model_info(m, &h);
    srv_model_release(m);
    int np = mdc_imu_hw_preset_count();
    for (int i = 0; i < np && h.n_presets < MDC_PROTO_MAX_PRESETS; i++)
        snprintf(h.presets[h.n_presets++], sizeof h.presets[0], "%s", mdc_imu_hw_preset_name(i));
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    if (mdc_proto_encode_hello(&b, &h) < 0 || b.failed) {
        mdc_proto_buf_free(&b);
        send_error(s, ss, MDC_PROTO_EINTERNAL, NULL, "could not encode the hello reply");
        return;
    }
    size_t len = b.len;
    sess_send(s, ss, srv_msg_adopt(mdc_proto_buf_take(&b), len, ss->id, 0));
}

static void refuse(srv_t *s, sess_t *ss, int outcome, int code, const char *id, const char *why) {
    srv_metrics_request_outcome(outcome);
    send_error(s, ss, code, id, "%s", why);
}

static void on_complete(srv_t *s, sess_t *ss, mdc_proto_msg_t *msg, double t_recv) {
    const char *id = msg->id;
    const int compose = msg->type == MDC_PROTO_T_COMPOSE;
    if (s->draining) {
        refuse(s, ss, SRV_OUT_SHUTDOWN, MDC_PROTO_ESHUTDOWN, id,
               "the server is shutting down and accepts no new requests");
        return;
    }
    if (!s->have_model) {
        refuse(s, ss, SRV_OUT_BUSY, MDC_PROTO_EBUSY, id,
               "the model is still loading; retry shortly");
        return;
    }
    for (int i = 0; i < msg->req.n_imu; i++) {
        const char *preset = msg->req.imu[i].preset[0] ? msg->req.imu[i].preset : "ideal";
        mdc_imu_hw_t hw;
        mdc_error_t err = {{0}};
        if (mdc_imu_hw_preset(preset, &hw, &err) < 0) {
            char why[600];
            snprintf(why, sizeof why, "%s.imu[%d].preset: %s", compose ? "compose" : "complete", i,
                     err.msg);
            refuse(s, ss, SRV_OUT_INVALID, MDC_PROTO_EUNSUPPORTED, id, why);
            return;
        }
    }
    mdc_proto_err_t rerr;
    if (srv_rigconn_check(ss->rig, &msg->req, compose ? "compose" : "complete", &s->lim, id,
                          &rerr) < 0) {
        srv_metrics_request_outcome(SRV_OUT_INVALID);
        sess_send(s, ss, srv_wire_perr(ss->id, &rerr));
        return;
    }
    if (inf_find_id(ss, id)) {
        refuse(s, ss, SRV_OUT_INVALID, MDC_PROTO_EDUP_ID, id,
               "a request with this id is still running on this connection");
        return;
    }
    if (ss->n_inf >= s->cfg->max_inflight) {
        char why[128];
        snprintf(why, sizeof why,
                 "this connection already has %d requests in flight (max_inflight)", ss->n_inf);
        refuse(s, ss, SRV_OUT_BUSY, MDC_PROTO_ELIMIT, id, why);
        return;
    }
    if (ss->n_inf == ss->cap_inf) {
        int n = ss->cap_inf ? ss->cap_inf * 2 : 4;
        inflight_t *inf = realloc(ss->inf, (size_t) n * sizeof *inf);
        if (!inf) {
            refuse(s, ss, SRV_OUT_FAILED, MDC_PROTO_EINTERNAL, id, "out of memory");
            return;
        }
        ss->inf = inf;
        ss->cap_inf = n;
    }
    srv_request_t *r = srv_request_new();
    if (!r) {
        refuse(s, ss, SRV_OUT_FAILED, MDC_PROTO_EINTERNAL, id, "out of memory");
        return;
    }
    r->conn_id = ss->id;
    r->is_compose = compose;
    r->handle = ++ss->next_handle;
    if (r->handle == 0) r->handle = ++ss->next_handle;
    snprintf(r->id, sizeof r->id, "%s", id);
    r->preq = msg->req; /* moves the arrays */
    memset(&msg->req, 0, sizeof msg->req);
    if (r->preq.clips[0].n_rig_joints) r->rig = srv_rig_retain(ss->rig);
    r->seed = r->preq.has_seed ? r->preq.seed : pick_seed(s);
    r->chunk = r->preq.chunk > 0 ? r->preq.chunk : s->cfg->frames_per_chunk;
    r->t_recv = t_recv;
    r->deadline = r->preq.deadline_ms > 0 ? t_recv + r->preq.deadline_ms * 1e-3 : 0;

    /* What accepted can promise about the output (the transition fixes the rest). */
    int frames = 0;
    double rate = 0;
    srv_model_t *m = srv_sched_get_model(s->sched);
    if (m) {
        const mdc_model_config_t *c = mdc_model_get_config(m->eng->model);
        if (compose) {
            /* Every trimmed clip at the model rate (mdc_motion_resample's count) + the gaps. */
            for (int k = 0; k < r->preq.n_clips; k++) {
                const mdc_proto_clip_t *cl = &r->preq.clips[k];
                double cr = cl->rate > 0 ? cl->rate : (double) c->rate_hz;
                frames += fabs(cr - c->rate_hz) <= 1e-9 * c->rate_hz
                              ? cl->trim_count
                              : (int) floor((cl->trim_count - 1) * c->rate_hz / cr + 1e-9) + 1;
            }
            for (int k = 0; k < r->preq.n_gaps; k++) frames += r->preq.gaps[k];
        } else {
            frames = (r->preq.context_a ? r->preq.context_a : c->t_his) + r->preq.gaps[0] +
                     (r->preq.context_b ? r->preq.context_b : c->t_fut);
        }
        rate = c->rate_hz;
    }
    srv_model_release(m);

    int pos = 0;
    uint32_t handle = r->handle;
    uint64_t seed = r->seed;
    if (srv_sched_submit(s->sched, r, &pos) < 0) {
        srv_request_free(r);
        char why[128];
        snprintf(why, sizeof why, "the request queue is full (%d waiting); retry later",
                 s->cfg->queue_size);
        refuse(s, ss, SRV_OUT_BUSY, MDC_PROTO_EBUSY, id, why);
        return;
    }
    /* r belongs to the scheduler now (a worker may already be running it): not touched
     * below. Its messages reach this connection through on_wake, after this `accepted`. */
    inflight_t *f = &ss->inf[ss->n_inf++];
    memset(f, 0, sizeof *f);
    snprintf(f->id, sizeof f->id, "%s", id);
    f->handle = handle;
    f->state = MDC_PROTO_STATE_QUEUED;
    f->position = pos;
    f->t_accepted = t_recv;
    f->is_compose = compose;
    s->inflight_total++;
    sess_send(s, ss, srv_wire_accepted(ss->id, id, handle, seed, pos, frames, rate));
}

static void on_cancel(srv_t *s, sess_t *ss, const mdc_proto_msg_t *msg) {
    if (!inf_find_id(ss, msg->id)) {
        send_error(s, ss, MDC_PROTO_EUNKNOWN_ID, msg->id,
                   "cancel: no request with this id is in flight on this connection");
        return;
    }
    /* The request's own final message (`cancelled` error, or `done` if it finished first)
     * tells the client it is over. */
    srv_sched_cancel(s->sched, ss->id, msg->id, SRV_OUT_CANCELLED);
}

static void on_status(srv_t *s, sess_t *ss, const mdc_proto_msg_t *msg) {
    mdc_proto_req_state_t *st = calloc((size_t) (ss->n_inf ? ss->n_inf : 1), sizeof *st);
    if (!st) return;
    int n = 0;
    double now = srv_now();
    for (int i = 0; i < ss->n_inf; i++) {
        const inflight_t *f = &ss->inf[i];
        if (msg->id[0] && strcmp(msg->id, f->id) != 0) continue;
        snprintf(st[n].id, sizeof st[n].id, "%s", f->id);
        st[n].handle = f->handle;
        st[n].state = f->state;
        st[n].position = -1;
        if (f->state == MDC_PROTO_STATE_QUEUED) {
            st[n].position = srv_sched_position(s->sched, ss->id, f->handle);
            if (st[n].position < 0) st[n].state = MDC_PROTO_STATE_RUNNING; /* admitted meanwhile */
        }
        st[n].step = f->step;
        st[n].total = f->total;
        st[n].age_ms = (now - f->t_accepted) * 1e3;
        n++;
    }
    if (msg->id[0] && n == 0) {
        free(st);
        send_error(s, ss, MDC_PROTO_EUNKNOWN_ID, msg->id,
                   "status: no request with this id is in flight on this connection");
        return;
    }
    mdc_proto_status_reply_t r;
    memset(&r, 0, sizeof r);
    r.queue_depth = (int) srv_metrics_gauge_get(SRV_G_QUEUE);
    r.queue_size = s->cfg->queue_size;
    r.active = (int) srv_metrics_gauge_get(SRV_G_ACTIVE);
    r.workers = s->cfg->workers;
    r.connections = s->n_ws;
    r.draining = s->draining;
    r.n_requests = n;
    r.requests = st;
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, LWS_PRE);
    int rc = mdc_proto_encode_status(&b, &r);
    free(st);
    if (rc < 0 || b.failed) {
        mdc_proto_buf_free(&b);
        return;
    }
    size_t len = b.len;
    sess_send(s, ss, srv_msg_adopt(mdc_proto_buf_take(&b), len, ss->id, 0));
}

static void on_message(srv_t *s, sess_t *ss, const char *data, size_t len, int binary) {
    double t_recv = srv_now();
    srv_metrics_count(SRV_C_MESSAGES, 1);
    if (binary) {
        send_error(s, ss, MDC_PROTO_EBAD_BINARY, NULL,
                   "clients send text (JSON) messages; binary is for server results only");
        return;
    }
    mdc_proto_msg_t msg;
    mdc_proto_err_t perr;
    if (mdc_proto_parse_client(data, len, &s->lim, &msg, &perr) < 0) {
        char sample[160];
        srv_log(SRV_LOG_INFO, "protocol error", "conn=%llu code=%s path=\"%s\" sample=%s",
                (unsigned long long) ss->id, mdc_proto_code_name(perr.code), perr.path,
                srv_log_quote(sample, sizeof sample, data, len, 80));
        srv_metrics_count(SRV_C_PROTO_ERRORS, 1);
        sess_send(s, ss, srv_wire_perr(ss->id, &perr));
        return;
    }
    switch (msg.type) {
    case MDC_PROTO_T_HELLO:
        on_hello(s, ss, &msg);
        break;
    case MDC_PROTO_T_COMPLETE:
    case MDC_PROTO_T_COMPOSE:
        on_complete(s, ss, &msg, t_recv);
        break;
    case MDC_PROTO_T_CANCEL:
        on_cancel(s, ss, &msg);
        break;
    case MDC_PROTO_T_STATUS:
        on_status(s, ss, &msg);
        break;
    case MDC_PROTO_T_RIG:
        sess_send(s, ss, srv_rigconn_declare(ss->id, &ss->rig, &msg.rig));
        break;
    default:
        send_error(s, ss, MDC_PROTO_EUNKNOWN_TYPE, NULL, "message type not handled by the server");
    }
    mdc_proto_msg_free(&msg);
}

/* Reassembles fragments into one message, refusing (and skipping) oversize ones. */
static void on_receive(srv_t *s, sess_t *ss, const void *in, size_t len) {
    struct lws *wsi = ss->wsi;
    int first = lws_is_first_fragment(wsi);
    int final = lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0;
    if (first && ss->rx_len == 0 && !ss->rx_skip) ss->rx_binary = lws_frame_is_binary(wsi);
    if (ss->dead) return;
    if (!ss->rx_skip) {
        size_t cap = (size_t) s->cfg->max_message_bytes;
        if (ss->rx_len + len > cap) {
            ss->rx_skip = 1;
            free(ss->rx);
            ss->rx = NULL;
            ss->rx_len = ss->rx_cap = 0;
            srv_metrics_count(SRV_C_MESSAGES, 1);
            send_error(s, ss, MDC_PROTO_ETOO_LARGE, NULL,
                       "message larger than max_message_bytes (%zu bytes); it was discarded", cap);
        } else if (final && ss->rx_len == 0) {
            on_message(s, ss, in, len, ss->rx_binary); /* common case: no copy */
        } else {
            if (ss->rx_len + len > ss->rx_cap) {
                size_t n = ss->rx_cap ? ss->rx_cap : 4096;
                while (n < ss->rx_len + len) n *= 2;
                if (n > cap) n = cap;
                char *p = realloc(ss->rx, n);
                if (!p) {
                    sess_kill(s, ss, "out of memory reassembling a message");
                    return;
                }
                ss->rx = p;
                ss->rx_cap = n;
            }
            memcpy(ss->rx + ss->rx_len, in, len);
            ss->rx_len += len;
            if (final) {
                on_message(s, ss, ss->rx, ss->rx_len, ss->rx_binary);
                ss->rx_len = 0;
                if (ss->rx_cap > 65536) { /* keep idle connections small */
                    free(ss->rx);
                    ss->rx = NULL;
                    ss->rx_cap = 0;
                }
            }
        }
    }
    if (final) ss->rx_skip = 0;
}

/* ------------------------------------------------------------------ security checks */

/* 1 when no token is configured or the request carries `Authorization: Bearer <token>`. */
static int authorized(const srv_t *s, struct lws *wsi) {
    if (!s->token) return 1;
    char h[1024];
    int n = lws_hdr_copy(wsi, h, sizeof h, WSI_TOKEN_HTTP_AUTHORIZATION);
    if (n <= 7 || strncasecmp(h, "Bearer ", 7) != 0) return 0;
    const char *t = h + 7;
    while (*t == ' ') t++;
    size_t tl = strlen(t);
    while (tl && (t[tl - 1] == ' ' || t[tl - 1] == '\t')) tl--;
    return srv_token_equal(s->token, s->token_len, t, tl);
}

/* 1 when allowed_origins is empty, the request has no Origin (not a browser: browsers always
 * send one on a WebSocket upgrade), or its Origin is one of the listed values exactly. */
static int origin_allowed(const srv_t *s, struct lws *wsi, char *origin, size_t n) {
    origin[0] = 0;
    const char *list = s->cfg->allowed_origins;
    if (!list || !*list) return 1;
    if (lws_hdr_total_length(wsi, WSI_TOKEN_ORIGIN) <= 0) return 1;
    if (lws_hdr_copy(wsi, origin, (int) n, WSI_TOKEN_ORIGIN) < 0) return 0;
    return srv_in_list(list, origin, 1);
}

/* The address a connection is counted under: the TCP peer, or, when the peer is one of
 * trusted_proxies, the X-Real-IP it sets (from anyone else the header could be forged). */
static void client_addr(const srv_t *s, struct lws *wsi, char *out, size_t n) {
    out[0] = 0;
    lws_get_peer_simple(wsi, out, (int) n);
    if (!s->cfg->trusted_proxies || !*s->cfg->trusted_proxies ||
        !srv_in_list(s->cfg->trusted_proxies, out, 0))
        return;
    char real[64];
    int k = lws_hdr_copy(wsi, real, sizeof real, WSI_TOKEN_HTTP_X_REAL_IP);
    if (k <= 0) return;
    for (int i = 0; i < k; i++) /* an address, nothing else: digits, hex, '.', ':' */
        if (!strchr("0123456789abcdefABCDEF.:", real[i])) return;
    snprintf(out, n, "%s", real);
}

static int peer_count(const srv_t *s, const char *peer) {
    int c = 0;
    for (uint32_t i = 0; i < s->n_slots; i++)
        if (s->slots[i] && !s->slots[i]->dead && strcmp(s->slots[i]->peer, peer) == 0) c++;
    return c;
}

/* Sends a short HTTP refusal; returns 1 (lws then completes the transaction and closes). */
static int refuse_http(srv_t *s, struct lws *wsi, unsigned int status, const char *reason,
                       const char *detail) {
    char peer[64] = "", q[160];
    lws_get_peer_simple(wsi, peer, sizeof peer);
    srv_metrics_count(SRV_C_CONN_REFUSED, 1);
    unsigned long more = 0;
    if (srv_log_allow(&s->refuse_limit, 10.0, 20, &more))
        srv_log(SRV_LOG_WARN, "connection refused",
                "reason=%s status=%u peer=%s detail=%s suppressed=%lu", reason, status, peer,
                srv_log_quote(q, sizeof q, detail, strlen(detail), 120), more);
    lws_return_http_status(wsi, status, reason);
    return 1;
}

static int confirm_upgrade(srv_t *s, struct lws *wsi) {
    /* Without this check libwebsockets drops a handshake whose subprotocol list lacks ours
     * with no HTTP status at all; a client deserves a 400 that says what to offer. The list
     * may carry the token (browsers), so it is redacted before it reaches a message. */
    char pl[2048] = "";
    int pn = lws_hdr_copy(wsi, pl, sizeof pl, WSI_TOKEN_PROTOCOL);
    if (pn <= 0 || !srv_offers_subprotocol(pl)) {
        char d[320], red[256];
        srv_redact_protocols(pn > 0 ? pl : "", red, sizeof red);
        if (pn <= 0)
            snprintf(d, sizeof d,
                     "no Sec-WebSocket-Protocol header (or longer than %zu bytes); "
                     "offer %s",
                     sizeof pl - 1, MDC_PROTO_SUBPROTOCOL);
        else
            snprintf(d, sizeof d, "Sec-WebSocket-Protocol offers '%.200s'; this server speaks %s",
                     red, MDC_PROTO_SUBPROTOCOL);
        memset(pl, 0, sizeof pl);
        return refuse_http(s, wsi, HTTP_STATUS_BAD_REQUEST, "subprotocol", d);
    }
    /* the header, or (browsers) the token as a subprotocol value; /metrics takes the header
     * only (on_http) */
    int ok =
        authorized(s, wsi) || (s->token && srv_subprotocol_token_ok(s->token, s->token_len, pl));
    memset(pl, 0, sizeof pl);
    if (!ok)
        return refuse_http(s, wsi, HTTP_STATUS_UNAUTHORIZED, "token",
                           "missing or wrong token (Authorization: Bearer, or the "
                           "base64url.bearer.mdcd. subprotocol value)");
    char origin[256];
    if (!origin_allowed(s, wsi, origin, sizeof origin))
        return refuse_http(s, wsi, HTTP_STATUS_FORBIDDEN, "origin", origin);
    int cap = s->cfg->max_connections_per_address;
    if (cap > 0) {
        char peer[64];
        client_addr(s, wsi, peer, sizeof peer);
        int open = peer_count(s, peer);
        if (open >= cap) {
            char d[128];
            snprintf(d, sizeof d, "%s has %d connections open (max_connections_per_address)", peer,
                     open);
            return refuse_http(s, wsi, 429, "max_connections_per_address", d);
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ HTTP endpoints */

static int http_reply(struct lws *wsi, sess_t *ss, unsigned int status, const char *ctype,
                      char *body, size_t len, int head) {
    unsigned char hdr[LWS_PRE + 512], *start = hdr + LWS_PRE, *p = start,
                                      *end = hdr + sizeof hdr - 1;
    ss->http_body = body;
    ss->http_len = len;
    if (lws_add_http_common_headers(wsi, status, ctype, (lws_filepos_t) len, &p, end)) return 1;
    if (lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL,
                                     (const unsigned char *) "no-store", 8, &p, end))
        return 1;
    if (lws_finalize_write_http_header(wsi, start, &p, end)) return 1;
    if (head) { /* HEAD: the headers (with the body's length) and no body */
        free(ss->http_body);
        ss->http_body = NULL;
        return lws_http_transaction_completed(wsi) ? 1 : 0;
    }
    lws_callback_on_writable(wsi);
    return 0;
}

static char *dup_body(const char *text, size_t *len) {
    *len = strlen(text);
    char *b = malloc(LWS_PRE + *len + 1);
    if (b) memcpy(b + LWS_PRE, text, *len + 1);
    return b;
}

static int on_http(srv_t *s, struct lws *wsi, sess_t *ss) {
    char uri[256] = "";
    int head = lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) <= 0 &&
               lws_hdr_total_length(wsi, WSI_TOKEN_HEAD_URI) > 0;
    lws_hdr_copy(wsi, uri, sizeof uri, head ? WSI_TOKEN_HEAD_URI : WSI_TOKEN_GET_URI);
    srv_metrics_count(SRV_C_HTTP, 1);
    size_t len = 0;
    char *body = NULL;
    unsigned int status = 200;
    const char *ctype = "text/plain; charset=utf-8";
    if (strcmp(uri, "/healthz") == 0) {
        body = dup_body("ok\n", &len);
    } else if (strcmp(uri, "/readyz") == 0) {
        int ready = s->have_model && !s->draining;
        status = ready ? 200 : 503;
        body = dup_body(ready ? "ready\n" : s->draining ? "draining\n" : "loading model\n", &len);
    } else if (strcmp(uri, "/metrics") == 0 && !authorized(s, wsi)) {
        status = HTTP_STATUS_UNAUTHORIZED; /* load and error counts are not for anyone */
        body = dup_body("unauthorized: /metrics needs Authorization: Bearer TOKEN\n", &len);
    } else if (strcmp(uri, "/metrics") == 0) {
        srv_metrics_gauge_set(SRV_G_OPEN_CONNS, s->n_ws);
        size_t cap = 16384;
        for (;;) {
            body = malloc(LWS_PRE + cap);
            if (!body) break;
            size_t need = srv_metrics_render(body + LWS_PRE, cap);
            if (need < cap) {
                len = need;
                break;
            }
            free(body);
            cap = need + 1;
        }
        ctype = "text/plain; version=0.0.4; charset=utf-8";
    } else {
        status = 404;
        body = dup_body("not found\n", &len);
    }
    if (!body) return -1;
    return http_reply(wsi, ss, status, ctype, body, len, head) ? -1 : 0;
}

static int on_http_writeable(struct lws *wsi, sess_t *ss) {
    if (!ss->http_body) return 0;
    int n = lws_write(wsi, (unsigned char *) ss->http_body + LWS_PRE, ss->http_len,
                      LWS_WRITE_HTTP_FINAL);
    free(ss->http_body);
    ss->http_body = NULL;
    if (n < 0) return -1;
    if (lws_http_transaction_completed(wsi)) return -1;
    return 0;
}

/* ------------------------------------------------------------------ the lws callback */

static int callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                    size_t len) {
    srv_t *s = g_srv;
    sess_t *ss = user;
    /* POST /v1/bvh (the viewer's upload, mapped by core) claims its own events; it does the
     * work of a request, so it needs the token like a WebSocket does. */
    if (ss && reason != LWS_CALLBACK_EVENT_WAIT_CANCELLED &&
        reason != LWS_CALLBACK_FILTER_NETWORK_CONNECTION) {
        if (reason == LWS_CALLBACK_HTTP && !authorized(s, wsi) &&
            lws_hdr_total_length(wsi, WSI_TOKEN_POST_URI) > 0)
            return refuse_http(s, wsi, HTTP_STATUS_UNAUTHORIZED, "token",
                               "POST without the Authorization: Bearer token");
        int handled = 0;
        int r = srv_bvhmap_callback(wsi, reason, in, len, &ss->bvh, s->loop, &handled);
        if (handled) return r;
    }
    switch (reason) {
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
        return 0; /* user is NULL here (upstream issue #2168): never touch it */
    case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE:
        return confirm_upgrade(s, wsi);
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        if (s->n_ws >= s->max_conns) {
            srv_metrics_count(SRV_C_CONN_REFUSED, 1);
            unsigned long more = 0;
            if (srv_log_allow(&s->refuse_limit, 10.0, 20, &more))
                srv_log(SRV_LOG_WARN, "connection refused",
                        "reason=max_connections open=%d max_connections=%d suppressed=%lu", s->n_ws,
                        s->max_conns, more);
            return 1;
        }
        return 0;
    case LWS_CALLBACK_ESTABLISHED:
        memset(ss, 0, sizeof *ss);
        ss->wsi = wsi;
        ss->is_ws = 1;
        client_addr(s, wsi, ss->peer, sizeof ss->peer);
        if (table_add(s, ss) < 0) return -1;
        s->n_ws++;
        srv_metrics_count(SRV_C_CONNECTIONS, 1);
        srv_metrics_gauge_set(SRV_G_OPEN_CONNS, s->n_ws);
        if (srv_log_get_level() <= SRV_LOG_DEBUG) {
            char peer[64] = "";
            lws_get_peer_simple(wsi, peer, sizeof peer);
            srv_log(SRV_LOG_DEBUG, "connection open", "conn=%llu peer=%s",
                    (unsigned long long) ss->id, peer);
        }
        return 0;
    case LWS_CALLBACK_WSI_DESTROY:
        if (ss && ss->going_away) {
            ss->going_away = 0;
            s->goodbyes--;
        }
        return 0;
    case LWS_CALLBACK_FILTER_NETWORK_CONNECTION:
        /* user is lws's accept filter here, not a session; in is the accepted socket */
        srv_rxcheck_track((int) (intptr_t) in, s->tls);
        return 0;
    case LWS_CALLBACK_RECEIVE:
        if (!ss || !ss->is_ws) return -1;
        if (srv_rxcheck_unmasked(lws_get_socket_fd(wsi))) {
            srv_log(SRV_LOG_INFO, "protocol error", "conn=%llu code=1002 reason=unmasked_frame",
                    (unsigned long long) ss->id);
            lws_close_reason(wsi, LWS_CLOSE_STATUS_PROTOCOL_ERR, (unsigned char *) k_unmasked,
                             sizeof k_unmasked - 1);
            return -1; /* from RECEIVE, lws sends the close frame */
        }
        on_receive(s, ss, in, len);
        return 0;
    case LWS_CALLBACK_SERVER_WRITEABLE:
        if (!ss || !ss->is_ws) return 0;
        return write_one(s, ss);
    case LWS_CALLBACK_CLOSED:
        if (!ss || !ss->is_ws) return 0;
        sess_forget_requests(s, ss);
        sess_drop_output(s, ss);
        free(ss->rx);
        free(ss->inf);
        srv_rig_release(ss->rig);
        ss->rig = NULL;
        table_del(s, ss);
        s->n_ws--;
        srv_metrics_gauge_set(SRV_G_OPEN_CONNS, s->n_ws);
        srv_log(SRV_LOG_DEBUG, "connection closed", "conn=%llu", (unsigned long long) ss->id);
        ss->is_ws = 0;
        return 0;
    case LWS_CALLBACK_HTTP:
        return on_http(s, wsi, ss);
    case LWS_CALLBACK_HTTP_WRITEABLE:
        return on_http_writeable(wsi, ss);
    case LWS_CALLBACK_CLOSED_HTTP:
    case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        if (ss && !ss->is_ws) {
            free(ss->http_body);
            ss->http_body = NULL;
        }
        return 0;
    default:
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
}

/* ------------------------------------------------------------------ model loading */

static void load_work(uv_work_t *req) {
    srv_t *s = req->data;
    memset(&s->load_err, 0, sizeof s->load_err);
    s->load_eng = NULL;
    s->load_rc = mdc_engine_load(s->load_path, &s->load_eng, &s->load_err);
}

static void start_load(srv_t *s);

static void load_done(uv_work_t *req, int status) {
    srv_t *s = req->data;
    s->loading = 0;
    if (s->stopping) { /* the drain finished while this load ran: nothing will serve it */
        if (status == 0 && s->load_rc == 0) mdc_engine_free(s->load_eng);
        return;
    }
    if (status == 0 && s->load_rc == 0) {
        srv_model_t *m = srv_model_new(s->load_eng, s->load_path, ++s->model_gen);
        if (!m) {
            mdc_engine_free(s->load_eng);
            s->load_rc = MDC_ENOMEM;
            snprintf(s->load_err.msg, sizeof s->load_err.msg, "out of memory");
        } else {
            int first = !s->have_model;
            const mdc_model_config_t *c = mdc_model_get_config(m->eng->model);
            srv_log(SRV_LOG_INFO, first ? "model loaded" : "model reloaded",
                    "path=\"%s\" generation=%d params=%zu blocks=%d features=%d rate=%d",
                    s->load_path, m->generation, mdc_model_n_params(m->eng->model), c->n_blocks,
                    c->n_feat, c->rate_hz);
            srv_sched_set_model(s->sched, m);
            s->have_model = 1;
            srv_metrics_count(SRV_C_RELOAD_OK, 1);
            update_ready(s);
            char st[256];
            /* READY=1 also ends a RELOADING=1 (systemd expects it after every reload). */
            snprintf(st, sizeof st, "READY=1\nSTATUS=serving %.150s (generation %d) on port %d",
                     s->load_path, m->generation, s->port);
            notify(st);
        }
    }
    if (status != 0 || s->load_rc != 0) {
        srv_metrics_count(SRV_C_RELOAD_FAILED, 1);
        srv_log(SRV_LOG_ERROR,
                s->have_model ? "model reload failed; keeping the old model" : "model load failed",
                "path=\"%s\" status=%s reason=%s", s->load_path, mdc_status_name(s->load_rc),
                srv_log_quote((char[600]){0}, 600, s->load_err.msg, strlen(s->load_err.msg), 500));
        if (!s->have_model && !s->draining) {
            /* Nothing to serve: exit non-zero so a supervisor sees the failure. */
            s->exit_code = 1;
            notify("STATUS=model load failed");
            raise(SIGTERM);
        } else {
            notify("READY=1\nSTATUS=reload failed, serving the previous model");
        }
    }
    if (s->reload_pending && !s->draining) {
        s->reload_pending = 0;
        start_load(s);
    }
}

static void start_load(srv_t *s) {
    if (s->loading) {
        s->reload_pending = 1;
        return;
    }
    s->loading = 1;
    snprintf(s->load_path, sizeof s->load_path, "%s", s->cfg->model);
    s->load_req.data = s;
    if (uv_queue_work(s->loop, &s->load_req, load_work, load_done) != 0) {
        s->loading = 0;
        srv_log(SRV_LOG_ERROR, "could not queue the model load", NULL);
    }
}

/* ------------------------------------------------------------------ drain and stop */

static void close_cb(uv_handle_t *h) {
    srv_t *s = h->data;
    s->handles_open--;
}

static void stop_everything(srv_t *s) {
    if (s->stopping) return;
    s->stopping = 1;
    srv_log(SRV_LOG_INFO, "stopping", "requests_left=%d", srv_sched_pending(s->sched));
    /* Join every thread that may touch the async handle before closing it. */
    srv_sched_free(s->sched);
    s->sched = NULL;
    s->outq.wake = NULL;
    srv_msg_free_list(srv_outq_take(&s->outq));
    uv_close((uv_handle_t *) &s->wake, close_cb);
    uv_close((uv_handle_t *) &s->sig_term, close_cb);
    uv_close((uv_handle_t *) &s->sig_int, close_cb);
    uv_close((uv_handle_t *) &s->sig_hup, close_cb);
    uv_close((uv_handle_t *) &s->drain_timer, close_cb);
    uv_close((uv_handle_t *) &s->watchdog_timer, close_cb);
    uv_close((uv_handle_t *) &s->sweep_timer, close_cb);
    lws_context_destroy(s->ctx); /* first half: closes connections, inside the loop */
}

static int output_pending(srv_t *s) {
    for (uint32_t i = 0; i < s->n_slots; i++)
        if (s->slots[i] && !s->slots[i]->dead &&
            (s->slots[i]->out_head || lws_partial_buffered(s->slots[i]->wsi)))
            return 1;
    return 0;
}

/* The WebSockets open now (closing one edits the table, so callers collect first). */
static struct lws **open_wsis(srv_t *s, int *n) {
    *n = 0;
    struct lws **w = malloc(sizeof *w * (s->n_slots ? s->n_slots : 1));
    if (!w) return NULL;
    for (uint32_t i = 0; i < s->n_slots; i++)
        if (s->slots[i] && s->slots[i]->is_ws) w[(*n)++] = s->slots[i]->wsi;
    return w;
}

/* The drain is over: every WebSocket gets a close frame with 1001 "going away" (RFC 6455
 * 7.4.1), so clients see a clean close rather than a dropped TCP connection (1006). The
 * drain timer then waits until lws has finished them (the clients answered the close, or
 * lws gave up on them), at most 2 s. */
static void say_goodbye(srv_t *s) {
    s->goodbye_start = srv_now();
    int n = 0;
    struct lws **w = open_wsis(s, &n);
    for (int i = 0; i < n; i++) {
        sess_t *ss = lws_wsi_user(w[i]);
        ss->going_away = 1;
        s->goodbyes++;
        close_with(w[i], LWS_CLOSE_STATUS_GOINGAWAY, "going away: the server is shutting down");
    }
    free(w);
}

static void drain_tick(uv_timer_t *t) {
    srv_t *s = t->data;
    if (s->goodbye_start > 0) {
        if (s->goodbyes <= 0 || srv_now() - s->goodbye_start >= 2.0) stop_everything(s);
        return;
    }
    double elapsed = srv_now() - s->drain_start;
    int busy = srv_sched_pending(s->sched) > 0 || s->inflight_total > 0 || output_pending(s);
    if (!busy) {
        /* two quiet ticks in a row: lets lws flush its last partial write */
        if (++s->quiet_ticks >= 2) say_goodbye(s);
        return;
    }
    s->quiet_ticks = 0;
    if (!s->drain_cancelled && elapsed >= s->cfg->drain_timeout) {
        s->drain_cancelled = 1;
        int n = srv_sched_cancel(s->sched, 0, NULL, SRV_OUT_SHUTDOWN);
        srv_log(SRV_LOG_WARN, "drain deadline reached; ending the remaining requests",
                "requests=%d", n);
    }
    /* Final messages get a short grace to reach clients that are reading. */
    if (elapsed >= s->cfg->drain_timeout + 5.0) {
        srv_log(SRV_LOG_WARN, "drain grace over; closing with output still queued", NULL);
        say_goodbye(s);
    }
}

static void begin_drain(srv_t *s, const char *why) {
    if (s->draining) return;
    s->draining = 1;
    s->drain_start = srv_now();
    update_ready(s);
    notify("STOPPING=1\nSTATUS=draining");
    srv_log(SRV_LOG_INFO, "draining", "signal=%s requests=%d timeout_s=%g", why,
            srv_sched_pending(s->sched), s->cfg->drain_timeout);
    uv_timer_start(&s->drain_timer, drain_tick, 0, 50);
}

static void on_signal(uv_signal_t *h, int signum) {
    srv_t *s = h->data;
    if (signum == SIGHUP) {
        if (s->draining) return;
        srv_log(SRV_LOG_INFO, "reloading the model", "signal=SIGHUP path=\"%s\"", s->cfg->model);
        notify("RELOADING=1");
        start_load(s);
        return;
    }
    if (s->draining && signum == SIGINT) {
        srv_log(SRV_LOG_WARN, "second interrupt: ending requests now", NULL);
        s->drain_start -= s->cfg->drain_timeout;
        return;
    }
    begin_drain(s, signum == SIGINT ? "SIGINT" : "SIGTERM");
}

static void watchdog_tick(uv_timer_t *t) {
    notify("WATCHDOG=1");
}

/* Queued requests whose deadline passes end without waiting for a worker; every 5 s the
 * systemd STATUS line shows the load when it changed (`systemctl status mdcd`). */
static void sweep_tick(uv_timer_t *t) {
    srv_t *s = t->data;
    if (!s->sched) return;
    srv_sched_expire(s->sched, srv_now());
    /* An unmasked control frame (ping, pong) reaches no RECEIVE callback: close from here. */
    int n = 0;
    struct lws **w = open_wsis(s, &n);
    for (int i = 0; i < n; i++)
        if (srv_rxcheck_unmasked(lws_get_socket_fd(w[i]))) {
            sess_t *ss = lws_wsi_user(w[i]);
            srv_log(SRV_LOG_INFO, "protocol error", "conn=%llu code=1002 reason=unmasked_frame",
                    (unsigned long long) ss->id);
            close_with(w[i], LWS_CLOSE_STATUS_PROTOCOL_ERR, k_unmasked);
        }
    free(w);
    if (++s->sweeps % 50 != 0 || !s->have_model || s->draining || !getenv("NOTIFY_SOCKET")) return;
    char st[200];
    snprintf(st, sizeof st, "STATUS=serving: %lld running, %lld queued, %d connections, %llu done",
             (long long) srv_metrics_gauge_get(SRV_G_ACTIVE),
             (long long) srv_metrics_gauge_get(SRV_G_QUEUE), s->n_ws,
             (unsigned long long) srv_metrics_outcome_get(SRV_OUT_DONE));
    if (strcmp(st, s->last_status) != 0) {
        snprintf(s->last_status, sizeof s->last_status, "%s", st);
        notify(st);
    }
}

/* lws's own log lines, as logfmt, at most 5 every 10 s: a condition that lws reports on
 * every poll (accept failing with EMFILE, when something outside lws holds the last
 * descriptors) would otherwise write megabytes a second. The next line written says how
 * many were held back. */
static void lws_emit(int level, const char *line) {
    size_t n = strlen(line);
    while (n && (line[n - 1] == '\n' || line[n - 1] == '\r')) n--;
    unsigned long more = 0;
    if (g_srv && !srv_log_allow(&g_srv->lws_limit, 10.0, 5, &more)) return;
    char q[512];
    srv_log(level == LLL_ERR ? SRV_LOG_ERROR : SRV_LOG_WARN, "lws", "detail=%s suppressed=%lu",
            srv_log_quote(q, sizeof q, line, n, 400), more);
}

/* ------------------------------------------------------------------ start and free */

int srv_start(const srv_config_t *cfg, uv_loop_t *loop, srv_t **out) {
    *out = NULL;
    srv_t *s = calloc(1, sizeof *s);
    if (!s) return -1;
    g_srv = s;
    s->cfg = cfg;
    s->loop = loop;

    mdc_proto_limits_t lim = mdc_proto_default_limits();
    lim.max_message_bytes = (size_t) cfg->max_message_bytes;
    lim.max_frames = cfg->max_frames;
    lim.max_gap = cfg->max_gap;
    lim.max_samples = cfg->max_samples;
    lim.max_steps = cfg->max_steps;
    lim.default_steps = cfg->default_steps;
    lim.queue_size = cfg->queue_size;
    lim.max_in_flight = cfg->max_inflight;
    lim.max_sensors = cfg->max_sensors;
    lim.max_clips = cfg->max_clips;
    lim.max_rate = cfg->max_rate;
    lim.max_chunk = cfg->max_chunk;
    lim.max_deadline_ms = cfg->max_deadline_ms;
    s->lim = lim;

    char why[600];
    s->tls = cfg->tls_cert && *cfg->tls_cert;
    if ((cfg->token_file && *cfg->token_file &&
         srv_load_token(cfg->token_file, &s->token, &s->token_len, why, sizeof why) < 0) ||
        (s->tls && (srv_check_readable("tls_cert", cfg->tls_cert, why, sizeof why) < 0 ||
                    srv_check_readable("tls_key", cfg->tls_key, why, sizeof why) < 0 ||
                    (cfg->tls_ca && *cfg->tls_ca &&
                     srv_check_readable("tls_ca", cfg->tls_ca, why, sizeof why) < 0)))) {
        char q[700];
        srv_log(SRV_LOG_ERROR, "cannot start", "reason=%s",
                srv_log_quote(q, sizeof q, why, strlen(why), 600));
        free(s->token);
        free(s);
        g_srv = NULL;
        return -1;
    }

    uv_async_init(loop, &s->wake, on_wake);
    s->wake.data = s;
    srv_outq_init(&s->outq, &s->wake);
    uv_signal_init(loop, &s->sig_term);
    uv_signal_init(loop, &s->sig_int);
    uv_signal_init(loop, &s->sig_hup);
    uv_timer_init(loop, &s->drain_timer);
    uv_timer_init(loop, &s->watchdog_timer);
    uv_timer_init(loop, &s->sweep_timer);
    s->sig_term.data = s->sig_int.data = s->sig_hup.data = s;
    s->drain_timer.data = s->watchdog_timer.data = s->sweep_timer.data = s;
    s->handles_open = 7;
    uv_timer_start(&s->sweep_timer, sweep_tick, 100, 100);
    uv_signal_start(&s->sig_term, on_signal, SIGTERM);
    uv_signal_start(&s->sig_int, on_signal, SIGINT);
    uv_signal_start(&s->sig_hup, on_signal, SIGHUP);
    signal(SIGPIPE, SIG_IGN);

    srv_sched_params_t sp = {cfg->workers,        cfg->max_batch,        cfg->queue_size,
                             cfg->progress_every, cfg->frames_per_chunk, cfg->latency_rows};
    const double qp95[SRV_Q_COUNT] = {cfg->quality_p95_seam_pos,    cfg->quality_p95_seam_vel,
                                      cfg->quality_p95_seam_acc,    cfg->quality_p95_floor_depth,
                                      cfg->quality_p95_floor_below, cfg->quality_p95_skating};
    srv_metrics_quality_setup(qp95, cfg->quality_generations);
    s->sched = srv_sched_new(&sp, &s->outq);
    if (!s->sched) {
        srv_log(SRV_LOG_ERROR, "could not start the compute workers", NULL);
        goto fail;
    }

    lws_set_log_level(LLL_ERR | LLL_WARN, lws_emit);
    srv_rxcheck_init();
    s->retry.secs_since_valid_ping = (uint16_t) cfg->ping_interval;
    s->retry.secs_since_valid_hangup = (uint16_t) (cfg->ping_interval + cfg->ping_timeout);
    s->protocols[0].name = MDC_PROTO_SUBPROTOCOL;
    s->protocols[0].callback = callback;
    s->protocols[0].per_session_data_size = sizeof(sess_t);
    s->protocols[0].rx_buffer_size = 8192; /* per connection; messages are reassembled */
    s->protocols[0].tx_packet_size = 0;

    /* /healthz, /readyz, /metrics reach the callback; everything else is a file mount. */
    static const char *const dyn[3] = {"/healthz", "/readyz", "/metrics"};
    for (int i = 0; i < 3; i++) {
        struct lws_http_mount *mt = &s->mounts[i];
        mt->mountpoint = dyn[i];
        mt->mountpoint_len = (unsigned char) strlen(dyn[i]);
        mt->origin = MDC_PROTO_SUBPROTOCOL;
        mt->protocol = MDC_PROTO_SUBPROTOCOL;
        mt->origin_protocol = LWSMPRO_CALLBACK;
        mt->mount_next = &s->mounts[i + 1];
    }
    struct lws_http_mount *files = &s->mounts[3];
    files->mountpoint = "/";
    files->mountpoint_len = 1;
    files->origin = cfg->web_root;
    files->def = "index.html";
    files->origin_protocol = LWSMPRO_FILE;
    files->mount_next = NULL;

    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    void *foreign[1] = {loop};
    /* VALIDATE_UTF8: a text frame that is not UTF-8 closes the connection with 1007, as
     * RFC 6455 section 8.1 asks (the JSON parser would answer bad_json and keep it open). */
    info.options = LWS_SERVER_OPTION_LIBUV | LWS_SERVER_OPTION_EXPLICIT_VHOSTS |
                   LWS_SERVER_OPTION_VALIDATE_UTF8;
    if (!strchr(cfg->listen, ':')) info.options |= LWS_SERVER_OPTION_DISABLE_IPV6;
    info.foreign_loops = foreign;
    info.count_threads = 1;
    srv_fd_budget(s->cfg->max_connections, &s->fd_budget, &s->max_conns);
    info.fd_limit_per_thread = (unsigned int) s->fd_budget;
    info.protocols = s->protocols;
    info.retry_and_idle_policy = &s->retry;
    info.timeout_secs = 10;
    info.max_http_header_data = (unsigned short) cfg->max_header_bytes;
    if (s->tls) info.options |= LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT;
    s->ctx = lws_create_context(&info);
    if (!s->ctx) {
        srv_log(SRV_LOG_ERROR,
                "could not create the lws context (is libwebsockets-evlib-uv "
                "installed?)",
                NULL);
        goto fail;
    }
    info.vhost_name = "default";
    info.port = cfg->port;
    info.iface = cfg->listen;
    info.mounts = s->mounts;
    if (s->tls) {
        info.ssl_cert_filepath = cfg->tls_cert;
        info.ssl_private_key_filepath = cfg->tls_key;
        if (cfg->tls_ca && *cfg->tls_ca) {
            info.ssl_ca_filepath = cfg->tls_ca;
            info.options |= LWS_SERVER_OPTION_REQUIRE_VALID_OPENSSL_CLIENT_CERT;
        }
    }
    s->vh = lws_create_vhost(s->ctx, &info);
    if (!s->vh || lws_get_vhost_by_name(s->ctx, "default") == NULL ||
        (s->port = lws_get_vhost_listen_port(s->vh)) <= 0) {
        if (s->tls && !s->vh)
            srv_log(SRV_LOG_ERROR, "could not set up TLS",
                    "tls_cert=\"%s\" tls_key=\"%s\" reason=\"not PEM, or the key does not match "
                    "the certificate\"",
                    cfg->tls_cert, cfg->tls_key);
        else
            srv_log(SRV_LOG_ERROR, "could not listen",
                    "address=%s port=%d reason=\"bind failed: "
                    "in use, bad address or not permitted\"",
                    cfg->listen, cfg->port);
        goto fail;
    }
    srv_log(SRV_LOG_INFO, "listening",
            "address=%s port=%d subprotocol=%s workers=%d max_batch=%d "
            "tls=%s token=%s origins=%s per_address=%d",
            cfg->listen, s->port, MDC_PROTO_SUBPROTOCOL, cfg->workers, cfg->max_batch,
            s->tls ? (cfg->tls_ca && *cfg->tls_ca ? "mutual" : "on") : "off",
            s->token ? "required" : "off",
            cfg->allowed_origins && *cfg->allowed_origins ? "listed" : "any",
            cfg->max_connections_per_address);

#ifdef MDC_HAVE_SYSTEMD
    uint64_t wd_usec = 0;
    if (sd_watchdog_enabled(0, &wd_usec) > 0 && wd_usec > 0) {
        uint64_t every_ms = wd_usec / 2000;
        uv_timer_start(&s->watchdog_timer, watchdog_tick, every_ms, every_ms ? every_ms : 1);
        srv_log(SRV_LOG_INFO, "systemd watchdog", "interval_ms=%llu",
                (unsigned long long) every_ms);
    }
#endif
    notify("STATUS=loading the model");
    start_load(s);
    update_ready(s);
    *out = s;
    return 0;

fail:
    s->exit_code = 1;
    if (s->ctx) lws_context_destroy(s->ctx); /* first half; completed after uv_run below */
    srv_sched_free(s->sched);
    s->sched = NULL;
    s->outq.wake = NULL;
    uv_close((uv_handle_t *) &s->wake, NULL);
    uv_close((uv_handle_t *) &s->sig_term, NULL);
    uv_close((uv_handle_t *) &s->sig_int, NULL);
    uv_close((uv_handle_t *) &s->sig_hup, NULL);
    uv_close((uv_handle_t *) &s->drain_timer, NULL);
    uv_close((uv_handle_t *) &s->watchdog_timer, NULL);
    uv_close((uv_handle_t *) &s->sweep_timer, NULL);
    uv_run(loop, UV_RUN_DEFAULT);
    if (s->ctx) { /* second half (docs/ARCHITECTURE.md): frees what the first left */
        lws_context_destroy(s->ctx);
        uv_run(loop, UV_RUN_DEFAULT);
    }
    srv_outq_close(&s->outq);
    free(s->token);
    free(s);
    g_srv = NULL;
    srv_rxcheck_free();
    return -1;
}

void srv_free(srv_t *s) {
    if (!s) return;
    if (s->ctx) {
        lws_context_destroy(s->ctx); /* second half, after uv_run returned */
        uv_run(s->loop, UV_RUN_DEFAULT);
    }
    srv_outq_close(&s->outq);
    free(s->slots);
    free(s->token);
    free(s);
    g_srv = NULL;
}

int srv_exit_code(const srv_t *s) {
    return s ? s->exit_code : 1;
}
int srv_port(const srv_t *s) {
    return s ? s->port : 0;
}
