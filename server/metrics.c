/*
 * metrics.c - lock-free Prometheus metrics.
 *
 * Design: fixed enums index static arrays of atomics; histograms have fixed bucket bounds
 * chosen for this workload (a step is milliseconds, a request is tens of milliseconds to
 * seconds). Sums are kept in integer microseconds (or units for the batch-size histogram) so
 * they can be atomic adds. Rendering walks the arrays into a caller buffer with snprintf and
 * reports the size it needed.
 */
#include "metrics.h"

#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>

static atomic_uint_fast64_t g_outcomes[SRV_OUT_COUNT];
static atomic_uint_fast64_t g_counters[SRV_C_COUNT];
static atomic_int_fast64_t g_gauges[SRV_G_COUNT];

#define MAX_BUCKETS 16
typedef struct hist_def {
    const char *name, *help;
    double scale; /* sum stored as value * scale */
    int n;
    double le[MAX_BUCKETS];
} hist_def_t;

static const hist_def_t hist_defs[SRV_H_COUNT] = {
    {"mdcd_queue_wait_seconds", "Time from accepted to the first sampler step.", 1e6, 12,
     {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 5}},
    {"mdcd_time_to_first_frame_seconds", "Time from request received to its first frame queued.",
     1e6, 13, {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60}},
    {"mdcd_request_duration_seconds", "Time from request received to done.", 1e6, 13,
     {0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60}},
    {"mdcd_step_seconds", "Time of one batched sampler step (network evaluation and update).",
     1e6, 12, {0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1}},
    {"mdcd_batch_size", "Rows per batched network evaluation.", 1, 11,
     {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024}},
};

static atomic_uint_fast64_t g_hist_buckets[SRV_H_COUNT][MAX_BUCKETS + 1];
static atomic_uint_fast64_t g_hist_sum[SRV_H_COUNT];

static const char *const outcome_names[SRV_OUT_COUNT] = {
    "done", "busy", "invalid", "cancelled", "disconnected", "deadline", "shutting_down", "failed",
    "model_fault"};

const char *srv_outcome_name(int o) { return o >= 0 && o < SRV_OUT_COUNT ? outcome_names[o] : "?"; }

void srv_metrics_request_outcome(int o) {
    if (o >= 0 && o < SRV_OUT_COUNT) atomic_fetch_add_explicit(&g_outcomes[o], 1, memory_order_relaxed);
}
void srv_metrics_count(int c, uint64_t n) {
    atomic_fetch_add_explicit(&g_counters[c], n, memory_order_relaxed);
}
void srv_metrics_gauge_add(int g, int64_t d) {
    atomic_fetch_add_explicit(&g_gauges[g], d, memory_order_relaxed);
}
void srv_metrics_gauge_set(int g, int64_t v) {
    atomic_store_explicit(&g_gauges[g], v, memory_order_relaxed);
}
int64_t srv_metrics_gauge_get(int g) { return atomic_load_explicit(&g_gauges[g], memory_order_relaxed); }
uint64_t srv_metrics_counter_get(int c) { return atomic_load_explicit(&g_counters[c], memory_order_relaxed); }
uint64_t srv_metrics_outcome_get(int o) { return atomic_load_explicit(&g_outcomes[o], memory_order_relaxed); }

void srv_metrics_observe(int h, double v) {
    const hist_def_t *d = &hist_defs[h];
    int b = 0;
    while (b < d->n && v > d->le[b]) b++;
    atomic_fetch_add_explicit(&g_hist_buckets[h][b], 1, memory_order_relaxed);
    double s = v * d->scale;
    atomic_fetch_add_explicit(&g_hist_sum[h], s > 0 ? (uint64_t) (s + 0.5) : 0, memory_order_relaxed);
}

typedef struct out {
    char *buf;
    size_t cap, len;
} out_t;

static void put(out_t *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(out_t *o, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    size_t room = o->len < o->cap ? o->cap - o->len : 0;
    int k = vsnprintf(room ? o->buf + o->len : NULL, room, fmt, ap);
    va_end(ap);
    if (k > 0) o->len += (size_t) k;
}

typedef struct simple_def {
    const char *name, *help;
} simple_def_t;

static const simple_def_t counter_defs[SRV_C_COUNT] = {
    {"mdcd_connections_total", "WebSocket connections accepted."},
    {"mdcd_connections_refused_total", "WebSocket connections refused (max_connections)."},
    {"mdcd_slow_client_closed_total", "Connections closed for exceeding max_output_bytes."},
    {"mdcd_messages_received_total", "Client messages received."},
    {"mdcd_protocol_errors_total", "Client messages answered with an error."},
    {"mdcd_frames_total", "Skeleton frames streamed."},
    {"mdcd_imu_samples_total", "IMU samples streamed (one per sensor and instant)."},
    {"mdcd_sent_bytes_total", "WebSocket payload bytes written."},
    {"mdcd_steps_total", "Batched network evaluations."},
    {"mdcd_rows_total", "Rows evaluated (sum of batch sizes)."},
    {"mdcd_model_reloads_ok_total", "Successful model loads."},
    {"mdcd_model_reloads_failed_total", "Failed model loads (the old model kept serving)."},
    {"mdcd_http_requests_total", "HTTP requests served."},
};

static const simple_def_t gauge_defs[SRV_G_COUNT] = {
    {"mdcd_queue_depth", "Accepted requests waiting for a worker."},
    {"mdcd_active_requests", "Requests being computed by workers."},
    {"mdcd_connections", "Open WebSocket connections."},
    {"mdcd_output_queued_bytes", "Bytes queued for writing over all connections."},
    {"mdcd_model_parameters", "Parameters of the serving model (0 when none is loaded)."},
    {"mdcd_ready", "1 when the model is loaded and the server is not draining."},
};

size_t srv_metrics_render(char *buf, size_t cap) {
    out_t o = {buf, cap, 0};
    put(&o, "# HELP mdcd_build_info Build information.\n# TYPE mdcd_build_info gauge\n"
            "mdcd_build_info{version=\"%s\"} 1\n",
        MDC_VERSION);
    put(&o, "# HELP mdcd_requests_total Completion requests by final outcome.\n"
            "# TYPE mdcd_requests_total counter\n");
    for (int i = 0; i < SRV_OUT_COUNT; i++)
        put(&o, "mdcd_requests_total{outcome=\"%s\"} %llu\n", outcome_names[i],
            (unsigned long long) srv_metrics_outcome_get(i));
    for (int i = 0; i < SRV_C_COUNT; i++)
        put(&o, "# HELP %s %s\n# TYPE %s counter\n%s %llu\n", counter_defs[i].name,
            counter_defs[i].help, counter_defs[i].name, counter_defs[i].name,
            (unsigned long long) srv_metrics_counter_get(i));
    for (int i = 0; i < SRV_G_COUNT; i++)
        put(&o, "# HELP %s %s\n# TYPE %s gauge\n%s %lld\n", gauge_defs[i].name,
            gauge_defs[i].help, gauge_defs[i].name, gauge_defs[i].name,
            (long long) srv_metrics_gauge_get(i));
    for (int h = 0; h < SRV_H_COUNT; h++) {
        const hist_def_t *d = &hist_defs[h];
        put(&o, "# HELP %s %s\n# TYPE %s histogram\n", d->name, d->help, d->name);
        uint64_t cum = 0;
        for (int b = 0; b <= d->n; b++) {
            cum += atomic_load_explicit(&g_hist_buckets[h][b], memory_order_relaxed);
            if (b < d->n)
                put(&o, "%s_bucket{le=\"%g\"} %llu\n", d->name, d->le[b], (unsigned long long) cum);
            else
                put(&o, "%s_bucket{le=\"+Inf\"} %llu\n", d->name, (unsigned long long) cum);
        }
        double sum = (double) atomic_load_explicit(&g_hist_sum[h], memory_order_relaxed) / d->scale;
        put(&o, "%s_sum %.6f\n%s_count %llu\n", d->name, sum, d->name, (unsigned long long) cum);
    }
    if (cap) buf[o.len < cap ? o.len : cap - 1] = 0;
    return o.len;
}
