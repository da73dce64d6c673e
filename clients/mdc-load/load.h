/*
 * clients/mdc-load/load.h - what the files of mdc-load share: its options, the run's state
 * (one app_t, `g`, owned by the loop thread: mdc-load has no other thread) and the functions
 * one file calls in another. The design of the program is in main.c.
 *
 *   main.c      the state, clock, random numbers, main()
 *   options.c   usage, the option table (clients/common/opts.h), --mix
 *   requests.c  synthetic motion, request templates, sending
 *   conn.c      receiving and checking replies, connections, the lws callback
 *   run.c       the run: start, arrivals, timers, signals, stop
 *   report.c    the report (text and JSON) and the checker self-test
 */
#ifndef MDC_LOAD_H
#define MDC_LOAD_H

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
#include "wsclient.h"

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
    int early_steps, early_frames; /* --early K:E: the request's "early" field (0: none) */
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
    mdcc_rx_t rx;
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
    mdcc_ws_t ws;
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

extern app_t g;

/* main.c: the run's state, clock, random numbers, main() */
double now_s(void);
double rng_unit(void);
void violation(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* options.c: usage, the option table, --mix */
int parse_args(int argc, char **argv, opts_t *o);

/* requests.c: synthetic motion, request templates, sending */
int build_templates(void);
void conn_queue(conn_t *c, const char *data, size_t len);
void issue(double t_sched);
int may_issue(void);
void refill(conn_t *c);
float *synth_clip(int n, double t0, double rate, double speed);

/* conn.c: receiving and checking replies, connections, the lws callback */
void conn_lost(conn_t *c, const char *why);
void drop_request(conn_t *c, req_t *r);
void on_binary(conn_t *c, const void *data, size_t len);
void on_text(conn_t *c, const char *data, size_t len);
extern const struct lws_protocols load_protocols[];

/* run.c: the run: start, arrivals, timers, signals, stop */
void maybe_finish(void);
void on_lag(uv_timer_t *t);
void on_sigint(uv_signal_t *h, int sig);
void on_stop(uv_timer_t *t);
void on_tick(uv_timer_t *t);
void start_run(void);

/* report.c: the report and the checker self-test */
int checker_self_test(void);
void report(void);

#endif
