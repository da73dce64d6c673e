/*
 * mdc-load - load generator for mdcd: many WebSocket connections, closed or open loop,
 * every response checked, latency percentiles from log-linear histograms.
 *
 *   mdc-load --server 127.0.0.1:8700 --connections 32 --requests 1000 --gap 90 --steps 20
 *   mdc-load --open --rate 50 --duration 30 --mix mix.json --json report.json
 *
 * Design: one thread, one libuv loop (owned here) carrying libwebsockets client connections,
 * like the daemon itself. Requests are encoded once per mix entry with proto's encoder; each
 * send copies the template and patches the fixed-width id in place, so the client spends its
 * time on reading replies, not on formatting 2,500 floats per request. Replies go through
 * proto's strict parser and binary decoder and a per-request checker: accepted before data,
 * frames of every sample in index order without gaps, exactly the promised frame count,
 * IMU rows per sensor consistent across samples, done's counters equal to what arrived,
 * exactly one terminal message, and nothing for an id after it ended (ids are never reused,
 * so any such message is a violation).
 *
 * Closed loop: each connection keeps --depth requests in flight and sends the next when one
 * ends. Open loop: arrivals follow a Poisson process at --rate (exponential gaps from a
 * seeded generator); latency is measured from the SCHEDULED arrival time, so a client or
 * server that falls behind shows up in the latency instead of silently lowering the rate
 * (coordinated omission). An arrival that finds every connection at --depth waits in a
 * client-side backlog and is counted.
 *
 * Self-diagnosis: the loop measures its own lag (a 50 ms timer's lateness), its CPU time
 * (getrusage) and, in open loop, how late arrivals were sent. When any of them says the
 * client rather than the server limited the run, the report says so (text and JSON).
 *
 * Latencies: queue wait is the server's own `done.timings.queue_ms` (only the server knows
 * when compute started); first frame and total are measured here from the send (closed) or
 * scheduled (open) time to the first frames message and to `done`.
 */
#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include <cJSON.h>
#include <libwebsockets.h>
#include <uv.h>

#include "hist.h"
#include "motion.h"
#include "proto.h"
#include "skelmap.h"

#define CLIENT_NAME "mdc-load/0.1"
#define MAX_MIX     16
#define MAX_SAMPLES 16
#define MAX_SENSORS 8
#define ID_LEN      16                 /* every request id is exactly this long: "%06d-%09d" */
#define MOTION_ID   "model-motion-000" /* the --motion model request (16 chars, no clash) */

enum { EX_OK = 0, EX_FAIL = 1, EX_USAGE = 2, EX_LOCAL = 3, EX_DOWN = 4 };

/* ------------------------------------------------------------------ options */

typedef struct mix_entry {
    double weight;
    int gap, steps, samples, binary, chunk;
    int n_sensors;
    char sensors[MAX_SENSORS][MDC_PROTO_SENSOR_MAX + 1]; /* joint names */
    char preset[MDC_PROTO_SENSOR_MAX + 1];
    double imu_rate;
    /* built after hello */
    char *tmpl; /* encoded request with a placeholder id */
    size_t tmpl_len, id_off;
} mix_entry_t;

typedef struct opts {
    char host[256];
    int port;
    int connections, depth, open_loop, requests, warmup, quiet, progress, motion_model;
    double rate, duration, timeout_s, max_error_rate;
    const char *from, *to, *mix_file, *json_out;
    uint64_t seed;
    int n_mix;
    mix_entry_t mix[MAX_MIX];
} opts_t;

/* ------------------------------------------------------------------ state */

typedef struct req {
    char id[ID_LEN + 1];
    int mix;
    int used;
    int accepted, timed_out, measured;
    uint32_t handle;
    int frames_promised;
    double t_sched, t_sent, t_first;
    int next_frame[MAX_SAMPLES];
    int imu_rows[MAX_SAMPLES][MAX_SENSORS];
    long long frames_rx, imu_rx;
} req_t;

typedef struct txbuf {
    struct txbuf *next;
    size_t len;
    char data[]; /* LWS_PRE headroom, then the message */
} txbuf_t;

typedef struct conn {
    int idx;
    struct lws *wsi;
    int up, failed, got_hello, closed;
    txbuf_t *tx_head, *tx_tail;
    char *rx;
    size_t rx_len, rx_cap;
    req_t *reqs; /* (depth) slots */
    int n_inflight;
    int seq;
} conn_t;

typedef struct stats {
    long long sent, ok, errors, violations, timeouts, lost, stray;
    long long unaccepted; /* sent, no accepted and no error before it ended: never the server's */
    long long unsent;     /* open-loop arrivals still waiting for a connection at the end */
    long long frames, imu_rows, bytes_rx, msgs_rx;
    long long err_by_code[MDC_PROTO_CODE_COUNT + 1]; /* index -code; last = client timeout */
    long long backlog_max, backlog_events;
    mdc_hist_t queue, first, total, send_lag, loop_lag;
    double batch_mean_sum;
    long long batch_mean_n;
} stats_t;

typedef struct app {
    opts_t o;
    uv_loop_t loop;
    uv_timer_t tick, arrival, stop, lagt;
    uv_signal_t sigint;
    struct lws_context *ctx;
    conn_t *conns;
    int n_up, n_failed, n_hello;
    int started, stopping_send, finished, exit_code;
    mdc_proto_hello_reply_t hello;
    float *clip_a, *clip_b;
    int na, nb;
    /* --motion model: one request for a motion the model generates before the run */
    int motion_state; /* 0 none, 1 asked, 2 have it */
    float *motion;    /* (motion_n, 17, 3) at the model rate */
    int motion_n, motion_first, motion_gap;
    double t0, t_end_send, t_last_done, t_stop_deadline;
    double next_arrival;
    long long backlog; /* open loop: arrivals waiting for a free slot (their times queued) */
    double *backlog_t;
    long long backlog_cap, backlog_head;
    long long issued; /* requests created (sent or backlogged) */
    int rr;           /* round-robin connection cursor */
    uint64_t rng;
    double mix_total;
    stats_t st;
    struct rusage ru0;
    double lag_expect;
    char violation_sample[512];
    char error_sample[MDC_PROTO_CODE_COUNT + 1][256];
} app_t;

static app_t g;

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

static uint64_t rng_next(void) {
    uint64_t z = (g.rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double rng_unit(void) { /* (0, 1] */
    return ((double) (rng_next() >> 11) + 1.0) / 9007199254740992.0;
}

static void violation(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void violation(const char *fmt, ...) {
    g.st.violations++;
    if (!g.violation_sample[0]) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(g.violation_sample, sizeof g.violation_sample, fmt, ap);
        va_end(ap);
    }
}

/* ------------------------------------------------------------------ usage */

static void usage(FILE *f) {
    fprintf(
        f, "usage: mdc-load [options]\n"
           "\n"
           "Load generator for mdcd. Opens N WebSocket connections (subprotocol mdc.v1), sends\n"
           "`complete` requests, checks every reply, and reports throughput, latency percentiles\n"
           "and errors. It stops by itself after --requests or --duration.\n"
           "\n"
           "target:\n"
           "  --server HOST:PORT   mdcd address (default $MDC_SERVER or 127.0.0.1:8700)\n"
           "  --connections N      WebSocket connections (default 1)\n"
           "load shape:\n"
           "  (default)            closed loop: each connection keeps --depth requests in flight\n"
           "                       and sends the next one when one ends\n"
           "  --open               open loop: Poisson arrivals at --rate, spread round-robin over\n"
           "                       the connections; latency counts from the scheduled arrival\n"
           "  --rate R             arrivals per second for --open (required there)\n"
           "  --depth D            requests in flight per connection (default 1; open loop: the\n"
           "                       server's max_in_flight); arrivals beyond it wait client-side\n"
           "  --requests N         stop after N requests (default 100 unless --duration)\n"
           "  --duration S         stop sending after S seconds\n"
           "  --warmup N           first N completed requests are not in the latency histograms\n"
           "  --timeout S          a request silent for S seconds is cancelled and counted as a\n"
           "                       client timeout (default 60)\n"
           "  --seed S             seed of the arrival process and the mix choice (default 1)\n"
           "request mix (flags set one entry; --mix FILE gives several with weights):\n"
           "  --gap N              generated frames (default 30, clamped to what the model fits)\n"
           "  --steps S            sampler steps (default 10)\n"
           "  --samples K          samples per request (default 1)\n"
           "  --sensor JOINT       a virtual IMU on JOINT (repeatable, up to 8)\n"
           "  --preset NAME        IMU hardware preset (default ideal)\n"
           "  --imu-rate HZ        IMU rate (default: the frame rate)\n"
           "  --binary             binary frames/IMU replies instead of JSON\n"
           "  --chunk N            frames per reply message (default: the server's)\n"
           "  --mix FILE           JSON: {\"requests\":[{\"weight\":3,\"gap\":60,\"steps\":20,\n"
           "                       \"samples\":1,\"sensors\":[\"l_wrist\"],\"preset\":\"bmi160\",\n"
           "                       \"imu_rate\":100,\"encoding\":\"binary\",\"chunk\":0}, ...]}\n"
           "                       (every field optional; weights are relative)\n"
           "motions:\n"
           "  --from A --to B      clips (.bvh/.json/.csv), read at the model rate; A's tail and\n"
           "                       B's head are the context of every request\n"
           "  --skeleton MAP       BVH mapping table: built-in name, table file or 'auto'\n"
           "                       (default: the built-in that fits, else automatic)\n"
           "  --motion synthetic   (default) a synthetic walk generated here (17 joints, 1.2 m/s,\n"
           "                       0.9 Hz gait), so no files are needed\n"
           "  --motion model       first asks the server for a motion of the model's own (a\n"
           "                       transition between two standing poses over the whole window)\n"
           "                       and takes both contexts from its generated frames\n"
           "output:\n"
           "  --json FILE          also write the report as JSON (\"-\" for stdout)\n"
           "  --progress           a progress line every second on stderr\n"
           "  --quiet              only the report\n"
           "  --max-error-rate F   exit 1 when more than this fraction of requests end in an\n"
           "                       error (default 0: any error fails the run; use 1 when\n"
           "                       overload errors such as busy are expected)\n"
           "  --self-test          check the latency histogram against exact percentiles and the\n"
           "                       response checker against broken reply streams, then exit\n"
           "\n"
           "What is checked per request: `accepted` before data; frames of each sample in index\n"
           "order with no gaps or overlaps; the frame count promised by accepted and done; finite\n"
           "values (proto's decoders refuse others); IMU rows per sensor equal across samples;\n"
           "done's counters equal to what arrived; exactly one terminal message (done or error);\n"
           "no message for an id after it ended. Any failure is a violation (exit 1).\n"
           "\n"
           "Report: requests ok/errors/violations, throughput (requests/s, frames/s), latency\n"
           "percentiles p50/p90/p99/p99.9/max in ms for queue wait (server-reported), first frame\n"
           "and total (measured here), errors by code, and the client's own CPU and loop lag. A\n"
           "warning says when the client, not the server, was the bottleneck (CPU > 80%% of a\n"
           "core, loop lag p99 > 20 ms, sends late by > 10 ms, or an open-loop backlog).\n"
           "\n"
           "exit codes: 0 all requests checked and within --max-error-rate; 1 violations, too\n"
           "many errors or lost requests; 2 usage; 3 unreadable motion or mix file; 4 no\n"
           "connection could be opened (server down)\n");
}

/* ------------------------------------------------------------------ synthetic motion */

/* A standing skeleton (metres, +Y up, facing +Z, +X its left) walking forward: legs and
 * arms swing in antiphase, the pelvis bobs twice per gait cycle. Good enough to exercise
 * the model and the IMU path; documented as synthetic in docs/CLIENTS.md. */
static void synth_pose(float *out, double t, double speed) {
    static const float rest[17][3] = {{0, 0.92f, 0},      {-0.12f, 0.92f, 0},    {-0.12f, 0.50f, 0},
                                      {-0.12f, 0.08f, 0}, {0.12f, 0.92f, 0},     {0.12f, 0.50f, 0},
                                      {0.12f, 0.08f, 0},  {0, 1.15f, 0},         {0, 1.40f, 0},
                                      {0, 1.52f, 0.04f},  {0, 1.66f, 0.02f},     {0.17f, 1.38f, 0},
                                      {0.19f, 1.12f, 0},  {0.21f, 0.88f, 0.02f}, {-0.17f, 1.38f, 0},
                                      {-0.19f, 1.12f, 0}, {-0.21f, 0.88f, 0.02f}};
    double ph = 2 * M_PI * 0.9 * t;
    double sw = 0.22 * sin(ph), bob = 0.02 * cos(2 * ph);
    for (int j = 0; j < 17; j++) {
        out[j * 3 + 0] = rest[j][0];
        out[j * 3 + 1] = rest[j][1] + (float) bob;
        out[j * 3 + 2] = rest[j][2] + (float) (speed * t);
    }
    /* right leg forward when sw > 0, left leg back; knees lift on the forward swing */
    out[2 * 3 + 2] += (float) (0.5 * sw), out[3 * 3 + 2] += (float) sw;
    out[5 * 3 + 2] -= (float) (0.5 * sw), out[6 * 3 + 2] -= (float) sw;
    out[3 * 3 + 1] += (float) (sw > 0 ? 0.08 * sw : 0),
        out[6 * 3 + 1] += (float) (sw < 0 ? -0.08 * sw : 0);
    /* arms in antiphase with the legs */
    out[12 * 3 + 2] += (float) (0.3 * sw), out[13 * 3 + 2] += (float) (0.6 * sw);
    out[15 * 3 + 2] -= (float) (0.3 * sw), out[16 * 3 + 2] -= (float) (0.6 * sw);
}

static float *synth_clip(int n, double t0, double rate, double speed) {
    float *f = malloc(sizeof(float) * 51 * (size_t) (n > 0 ? n : 1));
    if (!f) return NULL;
    for (int i = 0; i < n; i++) synth_pose(f + (size_t) i * 51, t0 + i / rate, speed);
    return f;
}

/* ------------------------------------------------------------------ request templates */

static int read_clip(const char *path, double rate, mdc_motion_t **out) {
    mdc_error_t err = {{0}};
    if (mdc_motion_read_rate(path, rate, out, &err) < 0) {
        fprintf(stderr, "mdc-load: %s: %s\n", path, err.msg);
        return -1;
    }
    if ((*out)->n_joints != MDC_PROTO_JOINTS) {
        fprintf(stderr, "mdc-load: %s: %d joints, expected the 17-joint layout\n", path,
                (*out)->n_joints);
        mdc_motion_free(*out);
        return -1;
    }
    return 0;
}

/* Builds the two context clips at the model rate and one encoded template per mix entry. */
static int build_templates(void) {
    const mdc_proto_hello_reply_t *h = &g.hello;
    double rate = h->rate > 0 ? h->rate : 50;
    int his = h->model.his > 0 ? h->model.his : 1, fut = h->model.fut > 0 ? h->model.fut : 1;
    int fit = h->model.window - h->model.his - h->model.fut;
    if (fit < 1) fit = 1;
    if (g.o.from) {
        mdc_motion_t *a = NULL, *b = NULL;
        if (read_clip(g.o.from, rate, &a) < 0) return -1;
        if (read_clip(g.o.to, rate, &b) < 0) {
            mdc_motion_free(a);
            return -1;
        }
        g.na = a->n_frames < his ? a->n_frames : his;
        g.nb = b->n_frames < fut ? b->n_frames : fut;
        g.clip_a = malloc(sizeof(float) * 51 * (size_t) g.na);
        g.clip_b = malloc(sizeof(float) * 51 * (size_t) g.nb);
        if (g.clip_a && g.clip_b) {
            memcpy(g.clip_a, a->pos + (size_t) (a->n_frames - g.na) * 51,
                   sizeof(float) * 51 * (size_t) g.na);
            memcpy(g.clip_b, b->pos, sizeof(float) * 51 * (size_t) g.nb);
        }
        mdc_motion_free(a);
        mdc_motion_free(b);
    } else {
        g.na = his;
        g.nb = fut;
    }
    /* The model's own motion: A's context from the start of its generated frames, B's from
     * their end (both inside what the model made). */
    if (g.motion_state == 2) {
        int gf = g.motion_first, gn = g.motion_gap;
        g.na = his < gn ? his : gn;
        g.nb = fut < gn ? fut : gn;
        g.clip_a = malloc(sizeof(float) * 51 * (size_t) g.na);
        g.clip_b = malloc(sizeof(float) * 51 * (size_t) g.nb);
        if (!g.clip_a || !g.clip_b) return -1;
        memcpy(g.clip_a, g.motion + (size_t) gf * 51, sizeof(float) * 51 * (size_t) g.na);
        memcpy(g.clip_b, g.motion + (size_t) (gf + gn - g.nb) * 51,
               sizeof(float) * 51 * (size_t) g.nb);
    }
    for (int k = 0; k < g.o.n_mix; k++) {
        mix_entry_t *e = &g.o.mix[k];
        if (e->gap <= 0) e->gap = fit < 30 ? fit : 30;
        if (!g.o.from && g.motion_state != 2) { /* B continues the walk after the gap */
            free(g.clip_a), free(g.clip_b);
            g.clip_a = synth_clip(g.na, 0.0, rate, 1.2);
            g.clip_b = synth_clip(g.nb, (g.na + e->gap) / rate, rate, 1.2);
        }
        if (!g.clip_a || !g.clip_b) return -1;
        mdc_proto_request_t r = mdc_proto_request_defaults(&h->limits);
        mdc_proto_clip_t clips[2];
        memset(clips, 0, sizeof clips);
        clips[0].n_frames = clips[0].trim_count = g.na;
        clips[0].frames = g.clip_a;
        clips[0].rate = rate;
        clips[1].n_frames = clips[1].trim_count = g.nb;
        clips[1].frames = g.clip_b;
        clips[1].rate = rate;
        int gap = e->gap;
        r.n_clips = 2;
        r.clips = clips;
        r.n_gaps = 1;
        r.gaps = &gap;
        r.samples = e->samples;
        r.steps = e->steps;
        r.encoding = e->binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
        r.chunk = e->chunk;
        mdc_proto_imu_spec_t specs[MAX_SENSORS];
        for (int i = 0; i < e->n_sensors; i++) {
            specs[i] = mdc_proto_imu_spec_defaults(mdc_proto_joint_index(e->sensors[i]));
            if (e->preset[0]) snprintf(specs[i].preset, sizeof specs[i].preset, "%s", e->preset);
            specs[i].rate = e->imu_rate;
        }
        r.n_imu = e->n_sensors;
        r.imu = e->n_sensors ? specs : NULL;
        char placeholder[ID_LEN + 1];
        memset(placeholder, 'x', ID_LEN);
        placeholder[ID_LEN] = 0;
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        int rc = mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, placeholder, &r);
        if (rc < 0) {
            fprintf(stderr, "mdc-load: cannot encode mix entry %d: %s\n", k,
                    mdc_proto_code_name(rc));
            mdc_proto_buf_free(&b);
            return -1;
        }
        char needle[ID_LEN + 8];
        snprintf(needle, sizeof needle, "\"%s\"", placeholder);
        char *at = strstr(b.data, needle);
        if (!at) {
            fprintf(stderr, "mdc-load: internal: id placeholder not found in the template\n");
            mdc_proto_buf_free(&b);
            return -1;
        }
        e->id_off = (size_t) (at + 1 - b.data);
        e->tmpl_len = b.len;
        e->tmpl = malloc(b.len + 1);
        if (!e->tmpl) return -1;
        memcpy(e->tmpl, b.data, b.len + 1);
        mdc_proto_buf_free(&b);
    }
    return 0;
}

/* ------------------------------------------------------------------ sending */

static void conn_queue(conn_t *c, const char *data, size_t len) {
    txbuf_t *t = malloc(sizeof *t + LWS_PRE + len + 1);
    if (!t) return;
    t->next = NULL;
    t->len = len;
    memcpy(t->data + LWS_PRE, data, len);
    if (c->tx_tail)
        c->tx_tail->next = t;
    else
        c->tx_head = t;
    c->tx_tail = t;
    if (c->wsi) lws_callback_on_writable(c->wsi);
}

static int pick_mix(void) {
    if (g.o.n_mix == 1) return 0;
    double u = rng_unit() * g.mix_total, acc = 0;
    for (int k = 0; k < g.o.n_mix; k++) {
        acc += g.o.mix[k].weight;
        if (u <= acc) return k;
    }
    return g.o.n_mix - 1;
}

static void send_on(conn_t *c, double t_sched) {
    req_t *r = NULL;
    for (int i = 0; i < g.o.depth; i++)
        if (!c->reqs[i].used) {
            r = &c->reqs[i];
            break;
        }
    if (!r) return;
    memset(r, 0, sizeof *r);
    r->used = 1;
    r->mix = pick_mix();
    snprintf(r->id, sizeof r->id, "%06u-%09u", (unsigned) c->idx % 1000000u,
             (unsigned) c->seq++ % 1000000000u);
    r->t_sched = t_sched;
    r->t_sent = now_s();
    mix_entry_t *e = &g.o.mix[r->mix];
    txbuf_t *t = malloc(sizeof *t + LWS_PRE + e->tmpl_len + 1);
    if (!t) return;
    t->next = NULL;
    t->len = e->tmpl_len;
    memcpy(t->data + LWS_PRE, e->tmpl, e->tmpl_len);
    memcpy(t->data + LWS_PRE + e->id_off, r->id, ID_LEN);
    if (c->tx_tail)
        c->tx_tail->next = t;
    else
        c->tx_head = t;
    c->tx_tail = t;
    if (c->wsi) lws_callback_on_writable(c->wsi);
    c->n_inflight++;
    g.st.sent++;
    if (g.o.open_loop) {
        double lag = r->t_sent - t_sched;
        mdc_hist_add(&g.st.send_lag, (uint64_t) (lag > 0 ? lag * 1e6 : 0));
    }
}

static int may_issue(void) {
    if (g.stopping_send || !g.started) return 0;
    if (g.o.requests > 0 && g.issued >= g.o.requests) return 0;
    if (g.o.duration > 0 && now_s() - g.t0 >= g.o.duration) return 0;
    return 1;
}

static conn_t *free_conn(void) {
    for (int k = 0; k < g.o.connections; k++) {
        conn_t *c = &g.conns[(g.rr + k) % g.o.connections];
        if (c->got_hello && !c->closed && c->n_inflight < g.o.depth) {
            g.rr = (g.rr + k + 1) % g.o.connections;
            return c;
        }
    }
    return NULL;
}

static void backlog_push(double t) {
    if (g.backlog_head + g.backlog >= g.backlog_cap) {
        if (g.backlog_head > 0) {
            memmove(g.backlog_t, g.backlog_t + g.backlog_head, sizeof(double) * (size_t) g.backlog);
            g.backlog_head = 0;
        }
        if (g.backlog >= g.backlog_cap) {
            long long cap = g.backlog_cap ? g.backlog_cap * 2 : 1024;
            double *p = realloc(g.backlog_t, sizeof(double) * (size_t) cap);
            if (!p) return;
            g.backlog_t = p;
            g.backlog_cap = cap;
        }
    }
    g.backlog_t[g.backlog_head + g.backlog++] = t;
    g.st.backlog_events++;
    if (g.backlog > g.st.backlog_max) g.st.backlog_max = g.backlog;
}

static void issue(double t_sched) {
    g.issued++;
    conn_t *c = free_conn();
    if (c)
        send_on(c, t_sched);
    else
        backlog_push(t_sched);
}

static void maybe_finish(void);

/* A slot on c became free: the backlog goes first (open loop), else a new request. */
static void refill(conn_t *c) {
    if (c->closed) return;
    while (c->n_inflight < g.o.depth) {
        if (g.backlog > 0) {
            double t = g.backlog_t[g.backlog_head++];
            g.backlog--;
            send_on(c, t);
        } else if (!g.o.open_loop && may_issue()) {
            g.issued++;
            send_on(c, now_s());
        } else {
            break;
        }
    }
}

/* ------------------------------------------------------------------ receiving */

static req_t *find_id(conn_t *c, const char *id) {
    for (int i = 0; i < g.o.depth; i++)
        if (c->reqs[i].used && strcmp(c->reqs[i].id, id) == 0) return &c->reqs[i];
    return NULL;
}

static req_t *find_handle(conn_t *c, uint32_t h) {
    for (int i = 0; i < g.o.depth; i++)
        if (c->reqs[i].used && c->reqs[i].accepted && c->reqs[i].handle == h) return &c->reqs[i];
    return NULL;
}

static void end_req(conn_t *c, req_t *r) {
    r->used = 0;
    c->n_inflight--;
    g.t_last_done = now_s();
    refill(c);
    maybe_finish();
}

static void take_frames(req_t *r, const mdc_proto_frames_t *f) {
    mix_entry_t *e = &g.o.mix[r->mix];
    if (!r->accepted) {
        violation("%s: frames before accepted", r->id);
        return;
    }
    if (f->sample < 0 || f->sample >= e->samples) {
        violation("%s: frames of sample %d, the request has %d", r->id, f->sample, e->samples);
        return;
    }
    if (f->first != r->next_frame[f->sample] || f->count <= 0 ||
        (r->frames_promised > 0 && f->first + f->count > r->frames_promised)) {
        violation("%s: sample %d frames [%d, %d) out of order (expected first %d of %d)", r->id,
                  f->sample, f->first, f->first + f->count, r->next_frame[f->sample],
                  r->frames_promised);
        return;
    }
    if (!r->t_first) r->t_first = now_s();
    r->next_frame[f->sample] += f->count;
    r->frames_rx += f->count;
}

static void take_imu(req_t *r, const mdc_proto_imu_chunk_t *m) {
    mix_entry_t *e = &g.o.mix[r->mix];
    if (!r->accepted) {
        violation("%s: imu before accepted", r->id);
        return;
    }
    if (m->sample < 0 || m->sample >= e->samples || m->sensor < 0 || m->sensor >= e->n_sensors) {
        violation("%s: imu for sample %d sensor %d (request: %d samples, %d sensors)", r->id,
                  m->sample, m->sensor, e->samples, e->n_sensors);
        return;
    }
    if (m->first != r->imu_rows[m->sample][m->sensor] || m->count <= 0) {
        violation("%s: imu sample %d sensor %d rows [%d, %d) out of order (expected %d)", r->id,
                  m->sample, m->sensor, m->first, m->first + m->count,
                  r->imu_rows[m->sample][m->sensor]);
        return;
    }
    r->imu_rows[m->sample][m->sensor] += m->count;
    r->imu_rx += m->count;
}

static int measured_slot(void) {
    return g.st.ok + g.st.errors >= g.o.warmup;
}

static void on_done(conn_t *c, req_t *r, const mdc_proto_done_t *d) {
    mix_entry_t *e = &g.o.mix[r->mix];
    int bad = 0;
    char why[256] = "";
    if (!r->accepted)
        bad = 1, snprintf(why, sizeof why, "done without accepted");
    else if (d->samples != e->samples)
        bad = 1, snprintf(why, sizeof why, "done.samples %d, asked %d", d->samples, e->samples);
    else if (r->frames_promised > 0 && d->frames != r->frames_promised)
        bad = 1, snprintf(why, sizeof why, "done.frames %d, accepted promised %d", d->frames,
                          r->frames_promised);
    for (int s = 0; !bad && s < e->samples; s++) {
        if (r->next_frame[s] != d->frames)
            bad = 1, snprintf(why, sizeof why, "sample %d: %d frames arrived, done says %d", s,
                              r->next_frame[s], d->frames);
        for (int k = 0; !bad && k < e->n_sensors; k++)
            if (r->imu_rows[s][k] <= 0 || r->imu_rows[s][k] != r->imu_rows[0][k])
                bad = 1, snprintf(why, sizeof why,
                                  "sample %d sensor %d: %d IMU rows (sample 0: "
                                  "%d)",
                                  s, k, r->imu_rows[s][k], r->imu_rows[0][k]);
    }
    if (!bad && (d->frames_sent != r->frames_rx || d->imu_sent != r->imu_rx))
        bad = 1, snprintf(why, sizeof why,
                          "done counts %lld frames / %lld imu rows, %lld / %lld "
                          "arrived",
                          d->frames_sent, d->imu_sent, r->frames_rx, r->imu_rx);
    if (!bad && d->n_layout > 0) {
        int sum = 0;
        for (int i = 0; i < d->n_layout; i++) sum += d->layout[i];
        if (sum != d->frames)
            bad = 1, snprintf(why, sizeof why, "layout sums to %d, frames %d", sum, d->frames);
    }
    if (bad) {
        violation("%s: %s", r->id, why);
    } else if (r->timed_out) {
        g.st.ok++; /* finished after all: late, but correct */
    } else {
        if (measured_slot()) {
            double base = g.o.open_loop ? r->t_sched : r->t_sent, t = now_s();
            mdc_hist_add(&g.st.queue, (uint64_t) (d->queue_ms * 1e3 > 0 ? d->queue_ms * 1e3 : 0));
            mdc_hist_add(&g.st.first, (uint64_t) ((r->t_first - base) * 1e6));
            mdc_hist_add(&g.st.total, (uint64_t) ((t - base) * 1e6));
            g.st.batch_mean_sum += d->batch_mean;
            g.st.batch_mean_n++;
        }
        g.st.ok++;
    }
    g.st.frames += r->frames_rx;
    g.st.imu_rows += r->imu_rx;
    end_req(c, r);
}

static void on_error_msg(conn_t *c, const mdc_proto_err_t *e) {
    req_t *r = e->has_id ? find_id(c, e->id) : NULL;
    if (!r) {
        violation("connection %d: error %s for %s: %s", c->idx, mdc_proto_code_name(e->code),
                  e->has_id ? e->id : "(no id)", e->msg);
        return;
    }
    int slot = r->timed_out && e->code == MDC_PROTO_ECANCELLED ? MDC_PROTO_CODE_COUNT : -e->code;
    if (slot < 0 || slot > MDC_PROTO_CODE_COUNT) slot = -MDC_PROTO_EINTERNAL;
    g.st.err_by_code[slot]++;
    if (!g.error_sample[slot][0])
        snprintf(g.error_sample[slot], sizeof g.error_sample[slot], "%.200s", e->msg);
    g.st.errors++;
    end_req(c, r);
}

static void start_run(void);
static void on_stop(uv_timer_t *t);

/* Messages of the --motion model request; returns 1 when m was one of them. */
static int on_motion_msg(const mdc_proto_smsg_t *m) {
    const char *id = m->type == MDC_PROTO_T_ACCEPTED   ? m->accepted.id
                     : m->type == MDC_PROTO_T_PROGRESS ? m->progress.id
                     : m->type == MDC_PROTO_T_FRAMES   ? m->frames.id
                     : m->type == MDC_PROTO_T_IMU      ? m->imu.id
                     : m->type == MDC_PROTO_T_DONE     ? m->done.id
                     : m->type == MDC_PROTO_T_ERROR    ? m->error.id
                                                       : NULL;
    if (!id || strcmp(id, MOTION_ID) != 0) return 0;
    if (m->type == MDC_PROTO_T_ACCEPTED && m->accepted.frames > 0) {
        g.motion_n = m->accepted.frames;
        g.motion = calloc((size_t) g.motion_n * 51, sizeof(float));
    } else if (m->type == MDC_PROTO_T_FRAMES && m->frames.sample == 0 && g.motion &&
               m->frames.first + m->frames.count <= g.motion_n) {
        memcpy(g.motion + (size_t) m->frames.first * 51, m->frames.data,
               sizeof(float) * 51 * (size_t) m->frames.count);
    } else if (m->type == MDC_PROTO_T_DONE) {
        if (m->done.n_layout == 3 && g.motion && m->done.frames == g.motion_n) {
            g.motion_first = m->done.layout[0];
            g.motion_gap = m->done.layout[1];
            g.motion_state = 2;
            if (!g.o.quiet)
                fprintf(stderr,
                        "mdc-load: the model generated a %d-frame motion for the contexts "
                        "(%.0f ms)\n",
                        g.motion_gap, m->done.total_ms);
            start_run();
        } else {
            fprintf(stderr, "mdc-load: --motion model: the sample's reply was incomplete\n");
            g.exit_code = EX_FAIL;
            g.finished = 1;
            uv_timer_start(&g.stop, on_stop, 0, 0);
        }
    } else if (m->type == MDC_PROTO_T_ERROR) {
        fprintf(stderr, "mdc-load: --motion model: the server refused the sample: %s: %s\n",
                mdc_proto_code_name(m->error.code), m->error.msg);
        g.exit_code = EX_FAIL;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
    }
    return 1;
}

static void on_text(conn_t *c, const char *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_parse_server(data, len, NULL, &m, &e) < 0) {
        violation("connection %d: unparseable server message (%s): %.80s", c->idx, e.msg, data);
        return;
    }
    req_t *r = NULL;
    if (g.motion_state == 1 && on_motion_msg(&m)) {
        mdc_proto_smsg_free(&m);
        return;
    }
    switch (m.type) {
    case MDC_PROTO_T_HELLO:
        if (!c->got_hello) {
            c->got_hello = 1;
            if (g.n_hello++ == 0) g.hello = m.hello;
        }
        break;
    case MDC_PROTO_T_ACCEPTED:
        if (!(r = find_id(c, m.accepted.id))) {
            g.st.stray++;
            violation("stray accepted %s", m.accepted.id);
            break;
        }
        if (r->accepted) violation("%s: accepted twice", r->id);
        r->accepted = 1;
        r->handle = m.accepted.handle;
        r->frames_promised = m.accepted.frames;
        break;
    case MDC_PROTO_T_PROGRESS:
        if (!find_id(c, m.progress.id)) {
            g.st.stray++;
            violation("stray progress %s", m.progress.id);
        }
        break;
    case MDC_PROTO_T_FRAMES:
        if (!(r = find_id(c, m.frames.id))) {
            g.st.stray++;
            violation("stray frames %s", m.frames.id);
            break;
        }
        take_frames(r, &m.frames);
        break;
    case MDC_PROTO_T_IMU:
        if (!(r = find_id(c, m.imu.id))) {
            g.st.stray++;
            violation("stray imu %s", m.imu.id);
            break;
        }
        take_imu(r, &m.imu);
        break;
    case MDC_PROTO_T_DONE:
        if (!(r = find_id(c, m.done.id))) {
            g.st.stray++;
            violation("stray done %s (a second terminal message?)", m.done.id);
            break;
        }
        on_done(c, r, &m.done);
        break;
    case MDC_PROTO_T_ERROR:
        on_error_msg(c, &m.error);
        break;
    default:
        break;
    }
    mdc_proto_smsg_free(&m);
}

static void on_binary(conn_t *c, const void *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_decode_bin(data, len, NULL, &m, &e) < 0) {
        violation("connection %d: bad binary message: %s", c->idx, e.msg);
        return;
    }
    uint32_t h = m.type == MDC_PROTO_T_FRAMES ? m.frames.handle : m.imu.handle;
    req_t *r = find_handle(c, h);
    if (!r) {
        g.st.stray++;
        violation("connection %d: binary message for unknown handle %u", c->idx, h);
    } else if (m.type == MDC_PROTO_T_FRAMES) {
        take_frames(r, &m.frames);
    } else {
        take_imu(r, &m.imu);
    }
    mdc_proto_smsg_free(&m);
}

/* ------------------------------------------------------------------ connections */

/* A request that can no longer end: lost when the server had accepted it (an accepted request
 * must get a terminal message), else never accepted (the connection closed, or the run
 * stopped, before the server took it: a drain's last moments, not a loss). */
static void drop_request(conn_t *c, req_t *r) {
    if (r->accepted) g.st.lost++;
    else g.st.unaccepted++;
    r->used = 0;
    c->n_inflight--;
}

static void conn_lost(conn_t *c, const char *why) {
    if (c->closed) return;
    c->closed = 1;
    c->wsi = NULL;
    if (!c->up) {
        c->failed = 1;
        g.n_failed++;
        if (g.n_failed == 1 && !g.o.quiet)
            fprintf(stderr, "mdc-load: connection %d failed: %s\n", c->idx, why);
    } else if (!g.finished) {
        for (int i = 0; i < g.o.depth; i++)
            if (c->reqs[i].used) drop_request(c, &c->reqs[i]);
        if (!g.o.quiet && !g.stopping_send)
            fprintf(stderr, "mdc-load: connection %d closed by the server (%s)\n", c->idx, why);
    }
    for (txbuf_t *t = c->tx_head, *n; t; t = n) {
        n = t->next;
        free(t);
    }
    c->tx_head = c->tx_tail = NULL;
    if (!g.started) start_run();
    maybe_finish();
}

static int callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                    size_t len) {
    conn_t *c = user;
    switch (reason) {
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        if (c) conn_lost(c, in && len ? (const char *) in : "connect failed");
        return 0;
    case LWS_CALLBACK_CLIENT_ESTABLISHED: {
        c->up = 1;
        g.n_up++;
        mdc_proto_hello_t h = {CLIENT_NAME, MDC_PROTO_VERSION, MDC_PROTO_MINOR};
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        if (mdc_proto_encode_hello_c(&b, &h) == 0) conn_queue(c, b.data, b.len);
        mdc_proto_buf_free(&b);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_RECEIVE: {
        g.st.bytes_rx += (long long) len;
        if (c->rx_len + len + 1 > c->rx_cap) {
            size_t cap = (c->rx_len + len + 1) * 2;
            char *p = realloc(c->rx, cap);
            if (!p) return -1;
            c->rx = p;
            c->rx_cap = cap;
        }
        memcpy(c->rx + c->rx_len, in, len);
        c->rx_len += len;
        c->rx[c->rx_len] = 0;
        if (lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0) {
            g.st.msgs_rx++;
            int was_hello = c->got_hello;
            if (lws_frame_is_binary(wsi))
                on_binary(c, c->rx, c->rx_len);
            else
                on_text(c, c->rx, c->rx_len);
            c->rx_len = 0;
            if (!was_hello && c->got_hello && !g.started) start_run();
        }
        return 0;
    }
    case LWS_CALLBACK_CLIENT_WRITEABLE: {
        txbuf_t *t = c->tx_head;
        if (!t) return g.finished ? -1 : 0;
        c->tx_head = t->next;
        if (!c->tx_head) c->tx_tail = NULL;
        int n = lws_write(wsi, (unsigned char *) t->data + LWS_PRE, t->len, LWS_WRITE_TEXT);
        free(t);
        if (n < 0) return -1;
        if (c->tx_head) lws_callback_on_writable(wsi);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_CLOSED:
        if (c) conn_lost(c, "closed");
        return 0;
    default:
        return 0;
    }
}

static const struct lws_protocols protocols[] = {
    {MDC_PROTO_SUBPROTOCOL, callback, 0, 65536, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0},
};

/* ------------------------------------------------------------------ the run */

static void on_arrival(uv_timer_t *t);
static void on_stop(uv_timer_t *t);

/* Called when every connection has either greeted or failed. */
static void start_run(void) {
    if (g.started || g.finished) return;
    if (g.n_hello + g.n_failed < g.o.connections) return;
    if (g.n_hello == 0) {
        fprintf(stderr,
                "mdc-load: no connection to %s:%d could be opened (%d failed): is mdcd "
                "running there?\n",
                g.o.host, g.o.port, g.n_failed);
        g.exit_code = EX_DOWN;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
        return;
    }
    if (g.o.motion_model && g.motion_state == 0) {
        /* A standing pose on both sides and the longest gap the window allows: what the
         * model puts in between is its own motion. */
        const mdc_proto_hello_reply_t *h = &g.hello;
        double rate = h->rate > 0 ? h->rate : 50;
        int his = h->model.his > 0 ? h->model.his : 1, fut = h->model.fut > 0 ? h->model.fut : 1;
        int gap = h->model.window - h->model.his - h->model.fut;
        if (gap < 1) gap = 1;
        float *a = synth_clip(his, 0, rate, 0.0), *b = synth_clip(fut, 0, rate, 0.0);
        mdc_proto_request_t r = mdc_proto_request_defaults(&h->limits);
        mdc_proto_clip_t clips[2];
        memset(clips, 0, sizeof clips);
        clips[0].n_frames = clips[0].trim_count = his;
        clips[0].frames = a;
        clips[0].rate = rate;
        clips[1].n_frames = clips[1].trim_count = fut;
        clips[1].frames = b;
        clips[1].rate = rate;
        r.n_clips = 2;
        r.clips = clips;
        r.n_gaps = 1;
        r.gaps = &gap;
        r.steps = g.o.mix[0].steps;
        mdc_proto_buf_t buf;
        mdc_proto_buf_init(&buf, 0);
        conn_t *c = NULL;
        for (int i = 0; i < g.o.connections && !c; i++)
            if (g.conns[i].got_hello && !g.conns[i].closed) c = &g.conns[i];
        if (a && b && c &&
            mdc_proto_encode_request(&buf, MDC_PROTO_T_COMPLETE, MOTION_ID, &r) == 0) {
            conn_queue(c, buf.data, buf.len);
            g.motion_state = 1;
        }
        mdc_proto_buf_free(&buf);
        free(a), free(b);
        if (g.motion_state == 1) return; /* start_run runs again when the motion is in */
        fprintf(stderr, "mdc-load: --motion model: cannot send the sample request\n");
    }
    if (build_templates() < 0) {
        g.exit_code = EX_LOCAL;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
        return;
    }
    if (g.o.open_loop && g.o.depth <= 0)
        g.o.depth = g.hello.limits.max_in_flight > 0 ? g.hello.limits.max_in_flight : 16;
    if (!g.o.quiet) {
        const mix_entry_t *e = &g.o.mix[0];
        fprintf(stderr,
                "mdc-load: %s, model %s (window %d, context %d+%d) at %g Hz; %d of %d "
                "connections up; %s; gap %d, steps %d, samples %d, %d sensors, %s%s\n",
                g.hello.server, g.hello.model.name, g.hello.model.window, g.hello.model.his,
                g.hello.model.fut, g.hello.rate, g.n_hello, g.o.connections,
                g.o.open_loop ? "open loop" : "closed loop", e->gap, e->steps, e->samples,
                e->n_sensors, e->binary ? "binary" : "json",
                g.o.n_mix > 1 ? " (first of the mix)" : "");
    }
    getrusage(RUSAGE_SELF, &g.ru0);
    g.started = 1;
    g.t0 = now_s();
    if (g.o.open_loop) {
        g.next_arrival = g.t0;
        on_arrival(&g.arrival);
    } else {
        for (int i = 0; i < g.o.connections; i++)
            if (g.conns[i].got_hello && !g.conns[i].closed) refill(&g.conns[i]);
    }
    maybe_finish();
}

static void on_arrival(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    while (may_issue() && g.next_arrival <= now) {
        issue(g.next_arrival);
        g.next_arrival += -log(rng_unit()) / g.o.rate;
    }
    if (may_issue()) {
        double wait = (g.next_arrival - now_s()) * 1e3;
        uv_timer_start(&g.arrival, on_arrival, wait > 0 ? (uint64_t) wait : 0, 0);
    } else {
        maybe_finish();
    }
}

static void maybe_finish(void) {
    if (g.finished || !g.started) return;
    int inflight = 0, open = 0;
    for (int i = 0; i < g.o.connections; i++) {
        inflight += g.conns[i].n_inflight;
        open += !g.conns[i].closed;
    }
    /* Every connection closed (a server's drain ends with that): nothing more can be sent. */
    int sending_over = !may_issue() || open == 0;
    if (sending_over && !g.t_end_send) g.t_end_send = now_s();
    if (sending_over && inflight == 0 && g.backlog == 0) {
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
    }
}

static void on_tick(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    if (!g.started) {
        if (now - g.t0 > 10 + g.o.timeout_s / 4) { /* connections that never resolve */
            fprintf(stderr, "mdc-load: only %d of %d connections greeted within 10 s\n", g.n_hello,
                    g.o.connections);
            for (int i = 0; i < g.o.connections; i++)
                if (!g.conns[i].got_hello && !g.conns[i].closed) {
                    g.conns[i].closed = 1;
                    g.n_failed++;
                }
            start_run();
        }
        return;
    }
    for (int i = 0; i < g.o.connections; i++) {
        conn_t *c = &g.conns[i];
        for (int k = 0; k < g.o.depth && !c->closed; k++) {
            req_t *r = &c->reqs[k];
            if (!r->used || r->timed_out || now - r->t_sent < g.o.timeout_s) continue;
            r->timed_out = 1;
            g.st.timeouts++;
            mdc_proto_buf_t b;
            mdc_proto_buf_init(&b, 0);
            if (mdc_proto_encode_cancel(&b, r->id) == 0) conn_queue(c, b.data, b.len);
            mdc_proto_buf_free(&b);
        }
    }
    /* A request whose cancel is never answered must not hold the run forever. */
    if (g.t_end_send && now - g.t_end_send > g.o.timeout_s + 10) {
        for (int i = 0; i < g.o.connections; i++)
            for (int k = 0; k < g.o.depth; k++)
                if (g.conns[i].reqs[k].used) drop_request(&g.conns[i], &g.conns[i].reqs[k]);
        g.st.unsent += g.backlog;
        g.backlog = 0;
        maybe_finish();
    }
    maybe_finish();
    if (g.o.progress && !g.finished) {
        double el = now - g.t0;
        fprintf(stderr,
                "mdc-load: %.0f s: %lld sent, %lld ok, %lld errors, %lld violations, "
                "%.1f req/s%s\n",
                el, g.st.sent, g.st.ok, g.st.errors, g.st.violations, el > 0 ? g.st.ok / el : 0.0,
                g.backlog ? " (backlog)" : "");
    }
}

static void on_lag(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    double lag = now - g.lag_expect;
    mdc_hist_add(&g.st.loop_lag, (uint64_t) (lag > 0 ? lag * 1e6 : 0));
    g.lag_expect = now + 0.05;
}

static void on_sigint(uv_signal_t *h, int sig) {
    (void) h, (void) sig;
    if (g.stopping_send) {
        fprintf(stderr, "\nmdc-load: interrupted again, stopping now\n");
        g.st.unsent += g.backlog;
        g.backlog = 0;
        for (int i = 0; i < g.o.connections; i++)
            for (int k = 0; k < g.o.depth; k++)
                if (g.conns[i].reqs[k].used) drop_request(&g.conns[i], &g.conns[i].reqs[k]);
        if (!g.started) g.started = 1;
        maybe_finish();
        return;
    }
    fprintf(stderr, "\nmdc-load: interrupted: no new requests, waiting for those in flight "
                    "(Ctrl-C again to stop now)\n");
    g.stopping_send = 1;
    g.st.unsent += g.backlog;
    g.backlog = 0;
    maybe_finish();
}

static void close_cb(uv_handle_t *h) {
    (void) h;
}

static void report(void);

static void on_stop(uv_timer_t *t) {
    (void) t;
    if (g.started) report();
    if (g.ctx) lws_context_destroy(g.ctx);
    uv_close((uv_handle_t *) &g.tick, close_cb);
    uv_close((uv_handle_t *) &g.arrival, close_cb);
    uv_close((uv_handle_t *) &g.lagt, close_cb);
    uv_close((uv_handle_t *) &g.sigint, close_cb);
}

/* ------------------------------------------------------------------ the report */

static const double QS[] = {0.5, 0.9, 0.99, 0.999};
static const char *const QN[] = {"p50", "p90", "p99", "p99_9"};

static void print_row(FILE *f, const char *name, const mdc_hist_t *h) {
    fprintf(f, "  %-12s", name);
    if (!h->count) {
        fprintf(f, "  (no samples)\n");
        return;
    }
    for (int i = 0; i < 4; i++) fprintf(f, " %9.2f", mdc_hist_quantile(h, QS[i]) / 1e3);
    fprintf(f, " %9.2f %9.2f %7llu\n", h->max / 1e3, mdc_hist_mean(h) / 1e3,
            (unsigned long long) h->count);
}

static cJSON *hist_json(const mdc_hist_t *h) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "count", (double) h->count);
    for (int i = 0; i < 4; i++)
        cJSON_AddNumberToObject(o, QN[i], h->count ? mdc_hist_quantile(h, QS[i]) / 1e3 : 0);
    cJSON_AddNumberToObject(o, "max", h->count ? h->max / 1e3 : 0);
    cJSON_AddNumberToObject(o, "min", h->count ? h->min / 1e3 : 0);
    cJSON_AddNumberToObject(o, "mean", mdc_hist_mean(h) / 1e3);
    return o;
}

static const char *slot_name(int slot) {
    return slot == MDC_PROTO_CODE_COUNT ? "client_timeout" : mdc_proto_code_name(-slot);
}

static void report(void) {
    double t_end = g.t_last_done > g.t0 ? g.t_last_done : now_s();
    double wall = now_s() - g.t0, span = t_end - g.t0;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double cpu = (double) (ru.ru_utime.tv_sec - g.ru0.ru_utime.tv_sec) +
                 (double) (ru.ru_utime.tv_usec - g.ru0.ru_utime.tv_usec) * 1e-6 +
                 (double) (ru.ru_stime.tv_sec - g.ru0.ru_stime.tv_sec) +
                 (double) (ru.ru_stime.tv_usec - g.ru0.ru_stime.tv_usec) * 1e-6;
    double cpu_frac = wall > 0 ? cpu / wall : 0;
    stats_t *s = &g.st;
    double rps = span > 0 ? s->ok / span : 0, fps = span > 0 ? s->frames / span : 0;
    double lag99 = mdc_hist_quantile(&s->loop_lag, 0.99) / 1e3;
    double send99 = mdc_hist_quantile(&s->send_lag, 0.99) / 1e3;
    long long ended = s->ok + s->errors + s->violations + s->lost + s->unaccepted;
    double err_rate = ended ? (double) (s->errors + s->lost) / (double) ended : 0;

    /* Was the client the bottleneck? */
    char warn[4][160];
    int nw = 0;
    if (cpu_frac > 0.8)
        snprintf(warn[nw++], sizeof warn[0],
                 "the client used %.0f%% of a core: it may be the "
                 "bottleneck (fewer connections, binary encoding, or several mdc-load processes)",
                 cpu_frac * 100);
    if (lag99 > 20)
        snprintf(warn[nw++], sizeof warn[0],
                 "the client's event loop lagged %.1f ms (p99): its "
                 "latencies include its own delays",
                 lag99);
    if (g.o.open_loop && send99 > 10)
        snprintf(warn[nw++], sizeof warn[0],
                 "arrivals were sent %.1f ms late (p99): the client "
                 "could not keep the target rate",
                 send99);
    if (s->backlog_events)
        snprintf(warn[nw++], sizeof warn[0],
                 "%lld arrivals found every connection at --depth "
                 "(max backlog %lld): add connections or depth, or lower --rate",
                 s->backlog_events, s->backlog_max);
    if (!g.o.quiet || !g.o.json_out) {
        FILE *f = stdout;
        fprintf(f, "mdc-load: %d connections to %s:%d, %s", g.n_hello, g.o.host, g.o.port,
                g.o.open_loop ? "open loop" : "closed loop");
        if (g.o.open_loop)
            fprintf(f, " at %.1f req/s (Poisson)", g.o.rate);
        else
            fprintf(f, ", depth %d", g.o.depth);
        fprintf(f,
                "\n  requests    %lld sent, %lld ok, %lld errors, %lld violations, %lld lost "
                "(%lld timed out)\n",
                s->sent, s->ok, s->errors, s->violations, s->lost, s->timeouts);
        if (s->unaccepted || s->unsent)
            fprintf(f,
                    "              %lld never accepted (the connection closed or the run stopped "
                    "before the server took them; not lost), %lld never sent\n",
                    s->unaccepted, s->unsent);
        fprintf(f,
                "  throughput  %.2f req/s, %.0f frames/s, %.0f IMU rows/s over %.2f s; %.1f "
                "MB received\n",
                rps, fps, span > 0 ? s->imu_rows / span : 0, span, s->bytes_rx / 1e6);
        if (s->batch_mean_n)
            fprintf(f, "  batching    mean batch size %.2f (server-reported)\n",
                    s->batch_mean_sum / (double) s->batch_mean_n);
        fprintf(f, "  latency ms        p50       p90       p99     p99.9       max      mean   "
                   "count\n");
        print_row(f, "queue wait", &s->queue);
        print_row(f, "first frame", &s->first);
        print_row(f, "total", &s->total);
        if (s->errors) {
            fprintf(f, "  errors by code:");
            for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
                if (s->err_by_code[i]) fprintf(f, " %s %lld", slot_name(i), s->err_by_code[i]);
            fputc('\n', f);
            for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
                if (s->err_by_code[i] && g.error_sample[i][0])
                    fprintf(f, "    %s: %s\n", slot_name(i), g.error_sample[i]);
        }
        if (s->violations) fprintf(f, "  first violation: %s\n", g.violation_sample);
        fprintf(f, "  client      cpu %.0f%% of a core, loop lag p99 %.2f ms", cpu_frac * 100,
                lag99);
        if (g.o.open_loop) fprintf(f, ", send lag p99 %.2f ms", send99);
        fputc('\n', f);
        for (int i = 0; i < nw; i++) fprintf(f, "  WARNING: %s\n", warn[i]);
    }
    if (g.o.json_out) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "tool", CLIENT_NAME);
        char srv[300];
        snprintf(srv, sizeof srv, "%s:%d", g.o.host, g.o.port);
        cJSON_AddStringToObject(o, "server", srv);
        cJSON_AddStringToObject(o, "server_version", g.hello.server);
        cJSON *mo = cJSON_AddObjectToObject(o, "model");
        cJSON_AddStringToObject(mo, "name", g.hello.model.name);
        cJSON_AddNumberToObject(mo, "window", g.hello.model.window);
        cJSON_AddNumberToObject(mo, "features", g.hello.model.features);
        cJSON_AddNumberToObject(mo, "params", (double) g.hello.model.params);
        cJSON_AddNumberToObject(mo, "rate", g.hello.rate);
        cJSON *lo = cJSON_AddObjectToObject(o, "load");
        cJSON_AddStringToObject(lo, "mode", g.o.open_loop ? "open" : "closed");
        cJSON_AddNumberToObject(lo, "connections", g.o.connections);
        cJSON_AddNumberToObject(lo, "connections_up", g.n_hello);
        cJSON_AddNumberToObject(lo, "depth", g.o.depth);
        if (g.o.open_loop) cJSON_AddNumberToObject(lo, "rate", g.o.rate);
        cJSON_AddNumberToObject(lo, "requests", g.o.requests);
        cJSON_AddNumberToObject(lo, "duration_s", g.o.duration);
        cJSON_AddNumberToObject(lo, "warmup", g.o.warmup);
        cJSON *mix = cJSON_AddArrayToObject(lo, "mix");
        for (int k = 0; k < g.o.n_mix; k++) {
            const mix_entry_t *e = &g.o.mix[k];
            cJSON *x = cJSON_CreateObject();
            cJSON_AddNumberToObject(x, "weight", e->weight);
            cJSON_AddNumberToObject(x, "gap", e->gap);
            cJSON_AddNumberToObject(x, "steps", e->steps);
            cJSON_AddNumberToObject(x, "samples", e->samples);
            cJSON_AddNumberToObject(x, "sensors", e->n_sensors);
            cJSON_AddStringToObject(x, "encoding", e->binary ? "binary" : "json");
            cJSON_AddItemToArray(mix, x);
        }
        cJSON *rq = cJSON_AddObjectToObject(o, "requests");
        cJSON_AddNumberToObject(rq, "sent", (double) s->sent);
        cJSON_AddNumberToObject(rq, "ok", (double) s->ok);
        cJSON_AddNumberToObject(rq, "errors", (double) s->errors);
        cJSON_AddNumberToObject(rq, "violations", (double) s->violations);
        cJSON_AddNumberToObject(rq, "lost", (double) s->lost);
        cJSON_AddNumberToObject(rq, "never_accepted", (double) s->unaccepted);
        cJSON_AddNumberToObject(rq, "never_sent", (double) s->unsent);
        cJSON_AddNumberToObject(rq, "timeouts", (double) s->timeouts);
        cJSON_AddNumberToObject(rq, "stray_messages", (double) s->stray);
        cJSON *ec = cJSON_AddObjectToObject(o, "errors_by_code");
        for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
            if (s->err_by_code[i])
                cJSON_AddNumberToObject(ec, slot_name(i), (double) s->err_by_code[i]);
        if (s->violations) cJSON_AddStringToObject(o, "first_violation", g.violation_sample);
        cJSON *tp = cJSON_AddObjectToObject(o, "throughput");
        cJSON_AddNumberToObject(tp, "requests_per_s", rps);
        cJSON_AddNumberToObject(tp, "frames_per_s", fps);
        cJSON_AddNumberToObject(tp, "imu_rows_per_s", span > 0 ? s->imu_rows / span : 0);
        cJSON_AddNumberToObject(tp, "seconds", span);
        cJSON_AddNumberToObject(tp, "bytes_received", (double) s->bytes_rx);
        cJSON_AddNumberToObject(tp, "batch_mean",
                                s->batch_mean_n ? s->batch_mean_sum / (double) s->batch_mean_n : 0);
        cJSON *la = cJSON_AddObjectToObject(o, "latency_ms");
        cJSON_AddItemToObject(la, "queue_wait", hist_json(&s->queue));
        cJSON_AddItemToObject(la, "first_frame", hist_json(&s->first));
        cJSON_AddItemToObject(la, "total", hist_json(&s->total));
        cJSON *cl = cJSON_AddObjectToObject(o, "client");
        cJSON_AddNumberToObject(cl, "cpu_fraction", cpu_frac);
        cJSON_AddItemToObject(cl, "loop_lag_ms", hist_json(&s->loop_lag));
        if (g.o.open_loop) cJSON_AddItemToObject(cl, "send_lag_ms", hist_json(&s->send_lag));
        cJSON_AddNumberToObject(cl, "backlog_events", (double) s->backlog_events);
        cJSON_AddNumberToObject(cl, "backlog_max", (double) s->backlog_max);
        cJSON_AddBoolToObject(cl, "bottleneck", nw > 0);
        cJSON *wa = cJSON_AddArrayToObject(cl, "warnings");
        for (int i = 0; i < nw; i++) cJSON_AddItemToArray(wa, cJSON_CreateString(warn[i]));
        char *txt = cJSON_Print(o);
        cJSON_Delete(o);
        if (txt) {
            FILE *f = strcmp(g.o.json_out, "-") == 0 ? stdout : fopen(g.o.json_out, "w");
            if (!f) {
                fprintf(stderr, "mdc-load: cannot write %s: %s\n", g.o.json_out, strerror(errno));
                g.exit_code = EX_LOCAL;
            } else {
                fprintf(f, "%s\n", txt);
                if (f != stdout) fclose(f);
            }
            free(txt);
        }
    }
    if (g.exit_code == EX_OK &&
        (s->violations || s->lost || err_rate > g.o.max_error_rate || s->ok == 0))
        g.exit_code = EX_FAIL;
}

/* ------------------------------------------------------------------ checker self-test */

/* Feeds hand-made server replies (encoded with proto's server encoders, so they are valid
 * protocol) through the same on_text/on_binary path a real run uses, and checks that the
 * checker accepts a correct stream and flags each kind of broken one. Returns failures. */
static int checker_self_test(void) {
    static mix_entry_t mix;
    memset(&mix, 0, sizeof mix);
    mix.weight = 1, mix.samples = 1, mix.n_sensors = 1, mix.steps = 1;
    g.o.mix[0] = mix;
    g.o.n_mix = 1;
    g.o.depth = 2;
    g.o.connections = 1;
    conn_t c;
    memset(&c, 0, sizeof c);
    req_t slots[2];
    c.reqs = slots;
    c.got_hello = 1;
    float frames[4 * 51], imu[4 * 6];
    for (int i = 0; i < 4 * 51; i++) frames[i] = (float) i * 0.01f;
    for (int i = 0; i < 4 * 6; i++) imu[i] = 9.8f;
    int layout[3] = {1, 2, 1};
    /* op codes of a scenario: A accepted, F first count (frames), B first count (binary
     * frames), I first count (imu), D frames frames_sent imu_sent (done), E (error busy) */
    static const struct {
        const char *name, *ops;
        int ok, errors, violations;
    } cases[] = {
        {"a correct stream", "A F0,2 B2,2 I0,4 D4,4,4", 1, 0, 0},
        {"a correct stream, refused", "A E", 0, 1, 0},
        {"frames with a hole", "A F0,2 F3,1 I0,4 D4,4,4", 0, 0, 2},
        {"frames before accepted", "F0,2 A F0,4 I0,4 D4,4,4", 1, 0, 1},
        {"done before every frame arrived", "A F0,2 I0,4 D4,2,4", 0, 0, 1},
        {"done's counters disagree with what arrived", "A F0,4 I0,4 D4,5,4", 0, 0, 1},
        {"no IMU rows for a wanted sensor", "A F0,4 D4,4,0", 0, 0, 1},
        {"a second terminal message", "A F0,4 I0,4 D4,4,4 D4,4,4", 1, 0, 1},
        {"more frames than promised", "A F0,4 F4,1 I0,4 D4,4,4", 1, 0, 1},
    };
    int failures = 0;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        memset(&g.st, 0, sizeof g.st);
        mdc_hist_init(&g.st.queue), mdc_hist_init(&g.st.first), mdc_hist_init(&g.st.total);
        memset(slots, 0, sizeof slots);
        c.n_inflight = 1;
        slots[0].used = 1;
        snprintf(slots[0].id, sizeof slots[0].id, "000000-000000001");
        slots[0].t_sent = now_s();
        g.violation_sample[0] = 0;
        char ops[128];
        snprintf(ops, sizeof ops, "%s", cases[k].ops);
        for (char *t = strtok(ops, " "); t; t = strtok(NULL, " ")) {
            mdc_proto_buf_t b;
            mdc_proto_buf_init(&b, 0);
            int a1 = 0, a2 = 0, a3 = 0, binary = 0;
            sscanf(t + 1, "%d,%d,%d", &a1, &a2, &a3);
            if (t[0] == 'A') {
                mdc_proto_accepted_t m = {"000000-000000001", 7, 0, 1, 4, 50};
                mdc_proto_encode_accepted(&b, &m);
            } else if (t[0] == 'F' || t[0] == 'B') {
                mdc_proto_frames_t m = {"000000-000000001", 7, 0, a1, a2, 50, frames};
                if (t[0] == 'B')
                    mdc_proto_encode_frames_bin(&b, &m), binary = 1;
                else
                    mdc_proto_encode_frames(&b, &m);
            } else if (t[0] == 'I') {
                mdc_proto_imu_chunk_t m = {
                    "000000-000000001", 7, 0, 0, "l_wrist", a1, a2, 6, 50, imu};
                mdc_proto_encode_imu(&b, &m);
            } else if (t[0] == 'D') {
                mdc_proto_done_t m;
                memset(&m, 0, sizeof m);
                snprintf(m.id, sizeof m.id, "000000-000000001");
                m.handle = 7, m.samples = 1, m.frames = a1, m.rate = 50, m.n_layout = 3;
                m.layout = layout, m.frames_sent = a2, m.imu_sent = a3, m.steps = 1;
                m.total_ms = 1;
                mdc_proto_encode_done(&b, &m);
            } else if (t[0] == 'E') {
                mdc_proto_err_t e;
                mdc_proto_err_set(&e, MDC_PROTO_EBUSY, "000000-000000001", "queue full");
                mdc_proto_encode_error(&b, &e);
            }
            if (b.len) {
                if (binary)
                    on_binary(&c, b.data, b.len);
                else
                    on_text(&c, b.data, b.len);
            }
            mdc_proto_buf_free(&b);
        }
        int pass = g.st.ok == cases[k].ok && g.st.errors == cases[k].errors &&
                   (g.st.violations > 0) == (cases[k].violations > 0);
        printf("checker self-test: %-44s ok %lld errors %lld violations %lld  %s%s%s\n",
               cases[k].name, g.st.ok, g.st.errors, g.st.violations, pass ? "ok" : "FAILED",
               g.violation_sample[0] ? "  first: " : "", g.violation_sample);
        failures += !pass;
    }
    return failures;
}

/* ------------------------------------------------------------------ command line */

static int parse_int(const char *flag, const char *s, long lo, long hi, int *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi) {
        fprintf(stderr, "mdc-load: %s: expected an integer in [%ld, %ld], got '%s'\n", flag, lo, hi,
                s);
        return -1;
    }
    *out = (int) v;
    return 0;
}

static int parse_double(const char *flag, const char *s, double lo, double hi, double *out) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "mdc-load: %s: expected a number in [%g, %g], got '%s'\n", flag, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_server(const char *s, opts_t *o) {
    if (strncmp(s, "ws://", 5) == 0) s += 5;
    const char *colon = strrchr(s, ':');
    size_t hl = colon ? (size_t) (colon - s) : strlen(s);
    if (hl == 0 || hl >= sizeof o->host) {
        fprintf(stderr, "mdc-load: --server: expected HOST:PORT, got '%s'\n", s);
        return -1;
    }
    memcpy(o->host, s, hl);
    o->host[hl] = 0;
    o->port = 8700;
    if (colon) {
        char port[16];
        const char *slash = strchr(colon, '/');
        size_t pl = slash ? (size_t) (slash - colon - 1) : strlen(colon + 1);
        if (pl == 0 || pl >= sizeof port) {
            fprintf(stderr, "mdc-load: --server: expected HOST:PORT, got '%s'\n", s);
            return -1;
        }
        memcpy(port, colon + 1, pl);
        port[pl] = 0;
        return parse_int("--server", port, 1, 65535, &o->port);
    }
    return 0;
}

static int add_sensor(mix_entry_t *e, const char *joint, const char *where) {
    if (mdc_proto_joint_index(joint) < 0) {
        fprintf(stderr, "mdc-load: %s: unknown joint '%s'\n", where, joint);
        return -1;
    }
    if (e->n_sensors == MAX_SENSORS) {
        fprintf(stderr, "mdc-load: %s: at most %d sensors\n", where, MAX_SENSORS);
        return -1;
    }
    for (int i = 0; i < e->n_sensors; i++)
        if (!strcmp(e->sensors[i], joint)) {
            fprintf(stderr, "mdc-load: %s: sensor '%s' twice\n", where, joint);
            return -1;
        }
    snprintf(e->sensors[e->n_sensors++], MDC_PROTO_SENSOR_MAX + 1, "%s", joint);
    return 0;
}

/* {"requests":[{...}, ...]}: every key checked, so a typo is an error, not a default. */
static int load_mix(const char *path, opts_t *o) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "mdc-load: --mix %s: %s\n", path, strerror(errno));
        return -1;
    }
    char buf[65536];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    cJSON *root = cJSON_Parse(buf);
    cJSON *arr = root ? cJSON_GetObjectItemCaseSensitive(root, "requests") : NULL;
    if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) < 1 || cJSON_GetArraySize(arr) > MAX_MIX) {
        fprintf(stderr, "mdc-load: --mix %s: expected {\"requests\":[ 1..%d objects ]}\n", path,
                MAX_MIX);
        cJSON_Delete(root);
        return -1;
    }
    mix_entry_t base = o->mix[0];
    o->n_mix = 0;
    int k = 0;
    for (cJSON *it = arr->child; it; it = it->next, k++) {
        mix_entry_t e = base;
        e.n_sensors = 0;
        char where[64];
        snprintf(where, sizeof where, "--mix %s: requests[%d]", path, k);
        if (!cJSON_IsObject(it)) goto bad_entry;
        for (cJSON *f2 = it->child; f2; f2 = f2->next) {
            const char *key = f2->string;
            double v = f2->valuedouble;
            int isnum = cJSON_IsNumber(f2);
            if (!strcmp(key, "weight") && isnum && v > 0)
                e.weight = v;
            else if (!strcmp(key, "gap") && isnum && v >= 1 && v == floor(v))
                e.gap = (int) v;
            else if (!strcmp(key, "steps") && isnum && v >= 1 && v == floor(v))
                e.steps = (int) v;
            else if (!strcmp(key, "samples") && isnum && v >= 1 && v <= MAX_SAMPLES &&
                     v == floor(v))
                e.samples = (int) v;
            else if (!strcmp(key, "chunk") && isnum && v >= 0 && v == floor(v))
                e.chunk = (int) v;
            else if (!strcmp(key, "imu_rate") && isnum && v >= 0)
                e.imu_rate = v;
            else if (!strcmp(key, "encoding") && cJSON_IsString(f2) &&
                     (!strcmp(f2->valuestring, "json") || !strcmp(f2->valuestring, "binary")))
                e.binary = !strcmp(f2->valuestring, "binary");
            else if (!strcmp(key, "preset") && cJSON_IsString(f2))
                snprintf(e.preset, sizeof e.preset, "%s", f2->valuestring);
            else if (!strcmp(key, "sensors") && cJSON_IsArray(f2)) {
                for (cJSON *s = f2->child; s; s = s->next)
                    if (!cJSON_IsString(s) || add_sensor(&e, s->valuestring, where) < 0)
                        goto bad_entry;
            } else {
                fprintf(stderr, "%s: field '%s' unknown or its value not allowed\n", where, key);
                cJSON_Delete(root);
                return -1;
            }
        }
        o->mix[o->n_mix++] = e;
        continue;
    bad_entry:
        fprintf(stderr,
                "%s: expected an object of gap, steps, samples, sensors, preset, "
                "imu_rate, encoding, chunk, weight\n",
                where);
        cJSON_Delete(root);
        return -1;
    }
    cJSON_Delete(root);
    return 0;
}

static int parse_args(int argc, char **argv, opts_t *o) {
    memset(o, 0, sizeof *o);
    o->connections = 1;
    o->timeout_s = 60;
    o->seed = 1;
    o->n_mix = 1;
    mix_entry_t *e = &o->mix[0];
    e->weight = 1;
    e->steps = 10;
    e->samples = 1;
    const char *env = getenv("MDC_SERVER");
    if (parse_server(env && *env ? env : "127.0.0.1:8700", o) < 0) return -1;
    int depth_set = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        }
        if (!strcmp(a, "--open")) {
            o->open_loop = 1;
            continue;
        }
        if (!strcmp(a, "--binary")) {
            e->binary = 1;
            continue;
        }
        if (!strcmp(a, "--quiet")) {
            o->quiet = 1;
            continue;
        }
        if (!strcmp(a, "--progress")) {
            o->progress = 1;
            continue;
        }
        if (!strcmp(a, "--self-test")) {
            char why[256] = "";
            double w = mdc_hist_self_test(200000, 7, why, sizeof why);
            if (w < 0) {
                printf("histogram self-test FAILED: %s\n", why);
                exit(1);
            }
            printf("histogram self-test: %d buckets contiguous and invertible; 200000 log-uniform "
                   "values (1 us .. 100 s): worst relative error of p0..p100 %.5f (bound 1/%u = "
                   "%.5f)\n",
                   MDC_HIST_BUCKETS, w, MDC_HIST_SUB, 1.0 / MDC_HIST_SUB);
            int bad = checker_self_test();
            exit(w <= 1.0 / MDC_HIST_SUB && !bad ? 0 : 1);
        }
        if (strncmp(a, "--", 2) != 0 || i + 1 >= argc) {
            fprintf(stderr, "mdc-load: %s: %s (see --help)\n", a,
                    strncmp(a, "--", 2) ? "unexpected argument" : "needs a value or is unknown");
            return -1;
        }
        const char *v = argv[++i];
        int rc = 0;
        if (!strcmp(a, "--skeleton")) { /* every BVH this process reads (core/skelmap.h) */
            mdc_error_t serr = {{0}};
            if (mdc_skelmap_set_preferred(v, &serr) < 0) {
                fprintf(stderr, "mdc-load: --skeleton: %s\n", serr.msg);
                return -1;
            }
            continue;
        }
        if (!strcmp(a, "--server"))
            rc = parse_server(v, o);
        else if (!strcmp(a, "--connections"))
            rc = parse_int(a, v, 1, 100000, &o->connections);
        else if (!strcmp(a, "--depth"))
            rc = parse_int(a, v, 1, 4096, &o->depth), depth_set = 1;
        else if (!strcmp(a, "--requests"))
            rc = parse_int(a, v, 1, 1000000000, &o->requests);
        else if (!strcmp(a, "--warmup"))
            rc = parse_int(a, v, 0, 1000000000, &o->warmup);
        else if (!strcmp(a, "--rate"))
            rc = parse_double(a, v, 0.001, 1e6, &o->rate);
        else if (!strcmp(a, "--duration"))
            rc = parse_double(a, v, 0.01, 1e7, &o->duration);
        else if (!strcmp(a, "--timeout"))
            rc = parse_double(a, v, 0.1, 1e6, &o->timeout_s);
        else if (!strcmp(a, "--max-error-rate"))
            rc = parse_double(a, v, 0, 1, &o->max_error_rate);
        else if (!strcmp(a, "--gap"))
            rc = parse_int(a, v, 1, 1000000, &e->gap);
        else if (!strcmp(a, "--steps"))
            rc = parse_int(a, v, 1, 100000, &e->steps);
        else if (!strcmp(a, "--samples"))
            rc = parse_int(a, v, 1, MAX_SAMPLES, &e->samples);
        else if (!strcmp(a, "--chunk"))
            rc = parse_int(a, v, 1, 1000000, &e->chunk);
        else if (!strcmp(a, "--imu-rate"))
            rc = parse_double(a, v, 1, 100000, &e->imu_rate);
        else if (!strcmp(a, "--sensor"))
            rc = add_sensor(e, v, "--sensor");
        else if (!strcmp(a, "--preset"))
            snprintf(e->preset, sizeof e->preset, "%s", v);
        else if (!strcmp(a, "--from"))
            o->from = v;
        else if (!strcmp(a, "--motion")) {
            if (!strcmp(v, "model"))
                o->motion_model = 1;
            else if (strcmp(v, "synthetic")) {
                fprintf(stderr, "mdc-load: --motion: expected synthetic or model, got '%s'\n", v);
                return -1;
            }
        } else if (!strcmp(a, "--to"))
            o->to = v;
        else if (!strcmp(a, "--mix"))
            o->mix_file = v;
        else if (!strcmp(a, "--json"))
            o->json_out = v;
        else if (!strcmp(a, "--seed")) {
            char *end;
            o->seed = strtoull(v, &end, 10);
            if (end == v || *end) {
                fprintf(stderr, "mdc-load: --seed: expected an unsigned integer, got '%s'\n", v);
                return -1;
            }
        } else {
            fprintf(stderr, "mdc-load: unknown option %s (see --help)\n", a);
            return -1;
        }
        if (rc < 0) return -1;
    }
    if (o->open_loop && o->rate <= 0) {
        fprintf(stderr, "mdc-load: --open needs --rate R (arrivals per second)\n");
        return -1;
    }
    if (!o->open_loop && o->rate > 0) {
        fprintf(stderr, "mdc-load: --rate applies to --open only\n");
        return -1;
    }
    if (o->motion_model && o->from) {
        fprintf(stderr, "mdc-load: --motion model and --from/--to exclude each other\n");
        return -1;
    }
    if (!!o->from != !!o->to) {
        fprintf(stderr, "mdc-load: --from and --to go together\n");
        return -1;
    }
    if (!o->requests && !o->duration) o->requests = 100;
    if (!depth_set) o->depth = o->open_loop ? 0 : 1; /* open loop: the server's max_in_flight */
    if (o->mix_file && load_mix(o->mix_file, o) < 0) return -2;
    for (int k = 0; k < o->n_mix; k++) g.mix_total += o->mix[k].weight;
    return 0;
}

/* ------------------------------------------------------------------ main */

int main(int argc, char **argv) {
    int rc = parse_args(argc, argv, &g.o);
    if (rc < 0) return rc == -2 ? EX_LOCAL : EX_USAGE;
    for (int k = 0; k < 2 && g.o.from; k++) {
        const char *p = k ? g.o.to : g.o.from;
        if (access(p, R_OK) != 0) {
            fprintf(stderr, "mdc-load: %s: %s\n", p, strerror(errno));
            return EX_LOCAL;
        }
    }
    g.rng = g.o.seed;
    g.conns = calloc((size_t) g.o.connections, sizeof *g.conns);
    if (!g.conns) return EX_FAIL;
    mdc_hist_init(&g.st.queue);
    mdc_hist_init(&g.st.first);
    mdc_hist_init(&g.st.total);
    mdc_hist_init(&g.st.send_lag);
    mdc_hist_init(&g.st.loop_lag);
    /* Each connection is one fd; raise the soft limit for big runs. */
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < (rlim_t) g.o.connections + 64) {
        rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > (rlim_t) g.o.connections + 64
                          ? (rlim_t) g.o.connections + 64
                          : rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
    lws_set_log_level(getenv("MDC_LOAD_LWS_DEBUG") ? LLL_ERR | LLL_WARN | LLL_NOTICE : LLL_ERR,
                      NULL);
    signal(SIGPIPE, SIG_IGN);
    uv_loop_init(&g.loop);
    uv_timer_init(&g.loop, &g.tick);
    uv_timer_init(&g.loop, &g.arrival);
    uv_timer_init(&g.loop, &g.stop);
    uv_timer_init(&g.loop, &g.lagt);
    uv_signal_init(&g.loop, &g.sigint);
    uv_signal_start(&g.sigint, on_sigint, SIGINT);

    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    void *foreign[1] = {&g.loop};
    info.port = CONTEXT_PORT_NO_LISTEN;
    info.protocols = protocols;
    info.options = LWS_SERVER_OPTION_LIBUV;
    info.foreign_loops = foreign;
    info.count_threads = 1;
    info.timeout_secs = 10;
    info.fd_limit_per_thread = (unsigned int) g.o.connections + 64;
    g.ctx = lws_create_context(&info);
    if (!g.ctx) {
        fprintf(stderr, "mdc-load: cannot create the libwebsockets context (is "
                        "libwebsockets-evlib-uv installed?)\n");
        return EX_FAIL;
    }
    char hosthdr[300];
    snprintf(hosthdr, sizeof hosthdr, "%s:%d", g.o.host, g.o.port);
    g.t0 = now_s();
    for (int i = 0; i < g.o.connections; i++) {
        conn_t *c = &g.conns[i];
        c->idx = i;
        c->reqs = calloc((size_t) (g.o.depth > 0 ? g.o.depth : 4096), sizeof *c->reqs);
        if (!c->reqs) return EX_FAIL;
        struct lws_client_connect_info ci;
        memset(&ci, 0, sizeof ci);
        ci.context = g.ctx;
        ci.address = g.o.host;
        ci.port = g.o.port;
        ci.path = "/";
        ci.host = hosthdr;
        ci.origin = hosthdr;
        ci.protocol = MDC_PROTO_SUBPROTOCOL;
        ci.userdata = c;
        ci.pwsi = &c->wsi;
        if (!lws_client_connect_via_info(&ci) && !c->closed) conn_lost(c, "connect failed");
    }
    g.lag_expect = now_s() + 0.05;
    uv_timer_start(&g.lagt, on_lag, 50, 50);
    uv_timer_start(&g.tick, on_tick, 1000, 1000);
    if (g.n_failed == g.o.connections) start_run();
    uv_run(&g.loop, UV_RUN_DEFAULT);
    lws_context_destroy(g.ctx); /* second half of the teardown (docs/ARCHITECTURE.md) */
    uv_run(&g.loop, UV_RUN_DEFAULT);
    uv_loop_close(&g.loop);
    for (int i = 0; i < g.o.connections; i++) {
        free(g.conns[i].reqs);
        free(g.conns[i].rx);
        for (txbuf_t *t = g.conns[i].tx_head, *n; t; t = n) {
            n = t->next;
            free(t);
        }
    }
    free(g.conns);
    for (int k = 0; k < g.o.n_mix; k++) free(g.o.mix[k].tmpl);
    free(g.clip_a), free(g.clip_b), free(g.backlog_t), free(g.motion);
    return g.exit_code;
}
