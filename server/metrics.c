/*
 * metrics.c - lock-free Prometheus metrics.
 *
 * Design: fixed enums index static arrays of atomics; histograms have fixed bucket bounds
 * chosen for this workload (a step is milliseconds, a request is tens of milliseconds to
 * seconds). Sums are kept in integer microseconds (or units for the batch-size histogram) so
 * they can be atomic adds. Rendering walks the arrays into a caller buffer with snprintf and
 * reports the size it needed.
 *
 * Quality series (metrics.h) are slots, one per kept model generation, under one mutex. Their
 * bucket bounds come from real motion (`mdc quality` on ../shared/data, docs/SERVER.md
 * "Quality": p50, p90, p95 and p99 of each figure fall inside the bounds, with room above for
 * transitions worse than anything real).
 */
#include "metrics.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>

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

/* ------------------------------------------------------------------ quality */

/* Real motion (his 20 + gap 90 + fut 15 at 50 Hz, 2283 windows): p50 / p95 / p99 are
 * seam_pos 0.044 / 0.095 / 0.118 m, seam_vel 0.45 / 1.47 / 2.04 m/s, seam_acc 19.7 / 70.7 /
 * 95.4 m/s^2, floor_depth 0.00001 / 0.0021 / 0.0055 m, floor_below 0 / 0 / 0, skating
 * 0.088 / 0.46 / 0.57. */
static const hist_def_t qhist_defs[SRV_Q_COUNT] = {
    {"mdcd_transition_seam_position_meters",
     "Worse seam position jump of a generated transition (max over joints).",
     1,
     12,
     {0.005, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2, 0.3, 0.5}},
    {"mdcd_transition_seam_velocity_meters_per_second",
     "Worse seam velocity jump of a generated transition (max over joints).",
     1,
     11,
     {0.1, 0.25, 0.5, 0.75, 1, 1.25, 1.5, 2, 3, 5, 10}},
    {"mdcd_transition_seam_acceleration_meters_per_second_squared",
     "Worse seam acceleration jump of a generated transition (max over joints).",
     1,
     12,
     {5, 10, 20, 30, 45, 60, 70, 80, 100, 150, 250, 500}},
    {"mdcd_transition_floor_depth_meters",
     "Deepest ankle of a generated transition under the known frames' floor.",
     1,
     10,
     {0.0005, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25}},
    {"mdcd_transition_floor_below_ratio",
     "Share of a transition's generated frames with an ankle more than 1 cm under the floor.",
     1,
     7,
     {0, 0.01, 0.05, 0.1, 0.25, 0.5, 1}},
    {"mdcd_transition_skating_ratio",
     "Share of a transition's frame steps with a skating ankle.",
     1,
     10,
     {0.05, 0.1, 0.2, 0.3, 0.4, 0.45, 0.5, 0.6, 0.75, 1}},
};
static const char *const qfig_names[SRV_Q_COUNT] = {"seam_pos",    "seam_vel",    "seam_acc",
                                                    "floor_depth", "floor_below", "skating"};

typedef struct qslot {
    int generation; /* 0: free */
    uint64_t scored;
    uint64_t above[SRV_Q_COUNT];
    uint64_t buckets[SRV_Q_COUNT][MAX_BUCKETS + 1];
    double sum[SRV_Q_COUNT];
} qslot_t;

static pthread_mutex_t g_qlock = PTHREAD_MUTEX_INITIALIZER;
static qslot_t g_qslots[SRV_Q_MAX_GENERATIONS];
static int g_qkeep = 3, g_qcurrent;
static double g_qp95[SRV_Q_COUNT];
static uint64_t g_qdropped;

void srv_metrics_quality_setup(const double p95[SRV_Q_COUNT], int generations) {
    pthread_mutex_lock(&g_qlock);
    memcpy(g_qp95, p95, sizeof g_qp95);
    g_qkeep = generations < 1                       ? 1
              : generations > SRV_Q_MAX_GENERATIONS ? SRV_Q_MAX_GENERATIONS
                                                    : generations;
    pthread_mutex_unlock(&g_qlock);
}

static qslot_t *qfind(int generation) {
    for (int i = 0; i < SRV_Q_MAX_GENERATIONS; i++)
        if (g_qslots[i].generation == generation) return &g_qslots[i];
    return NULL;
}

void srv_metrics_quality_generation(int generation) {
    if (generation < 1) return;
    pthread_mutex_lock(&g_qlock);
    if (generation > g_qcurrent) g_qcurrent = generation;
    if (!qfind(generation)) {
        /* drop generations until fewer than g_qkeep remain, oldest first */
        for (;;) {
            int n = 0, oldest = -1;
            for (int i = 0; i < SRV_Q_MAX_GENERATIONS; i++)
                if (g_qslots[i].generation) {
                    n++;
                    if (oldest < 0 || g_qslots[i].generation < g_qslots[oldest].generation)
                        oldest = i;
                }
            if (n < g_qkeep) break;
            memset(&g_qslots[oldest], 0, sizeof g_qslots[oldest]);
        }
        qslot_t *q = qfind(0);
        memset(q, 0, sizeof *q);
        q->generation = generation;
    }
    pthread_mutex_unlock(&g_qlock);
}

void srv_metrics_quality_observe(int generation, const double fig[SRV_Q_COUNT]) {
    pthread_mutex_lock(&g_qlock);
    qslot_t *q = generation > 0 ? qfind(generation) : NULL;
    if (!q) {
        g_qdropped++;
        pthread_mutex_unlock(&g_qlock);
        return;
    }
    q->scored++;
    for (int f = 0; f < SRV_Q_COUNT; f++) {
        const hist_def_t *d = &qhist_defs[f];
        int b = 0;
        while (b < d->n && fig[f] > d->le[b]) b++;
        q->buckets[f][b]++;
        q->sum[f] += fig[f];
        q->above[f] += fig[f] > g_qp95[f];
    }
    pthread_mutex_unlock(&g_qlock);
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
    {"mdcd_queue_capacity", "Requests the queue holds before new ones get busy (queue_size)."},
    {"mdcd_workers", "Compute worker threads."},
};

/* The quality series of the kept generations, oldest first. */
static void render_quality(out_t *o) {
    pthread_mutex_lock(&g_qlock);
    int order[SRV_Q_MAX_GENERATIONS], n = 0;
    for (int i = 0; i < SRV_Q_MAX_GENERATIONS; i++)
        if (g_qslots[i].generation) {
            int k = n++;
            while (k > 0 && g_qslots[order[k - 1]].generation > g_qslots[i].generation) {
                order[k] = order[k - 1];
                k--;
            }
            order[k] = i;
        }
    put(o,
        "# HELP mdcd_model_generation Generation of the serving model (1 for the first load, "
        "+1 per successful reload; 0 before the first).\n"
        "# TYPE mdcd_model_generation gauge\nmdcd_model_generation %d\n",
        g_qcurrent);
    put(o, "# HELP mdcd_quality_generation The generations whose quality series are kept, by "
           "role: current, previous, older.\n# TYPE mdcd_quality_generation gauge\n");
    for (int k = n - 1; k >= 0; k--) {
        int g = g_qslots[order[k]].generation;
        put(o, "mdcd_quality_generation{generation=\"%d\",role=\"%s\"} 1\n", g,
            g == g_qcurrent                ? "current"
            : k == n - 2 && g < g_qcurrent ? "previous"
                                           : "older");
    }
    put(o, "# HELP mdcd_transition_quality_p95 Real motion's 95th percentile of each quality "
           "figure (config quality_p95_*).\n# TYPE mdcd_transition_quality_p95 gauge\n");
    for (int f = 0; f < SRV_Q_COUNT; f++)
        put(o, "mdcd_transition_quality_p95{figure=\"%s\"} %g\n", qfig_names[f], g_qp95[f]);
    put(o, "# HELP mdcd_transitions_scored_total Generated transitions whose quality was "
           "scored.\n# TYPE mdcd_transitions_scored_total counter\n");
    for (int k = 0; k < n; k++) {
        const qslot_t *q = &g_qslots[order[k]];
        put(o, "mdcd_transitions_scored_total{generation=\"%d\"} %llu\n", q->generation,
            (unsigned long long) q->scored);
    }
    put(o, "# HELP mdcd_transition_above_p95_total Generated transitions with a quality figure "
           "above real motion's 95th percentile.\n"
           "# TYPE mdcd_transition_above_p95_total counter\n");
    for (int k = 0; k < n; k++)
        for (int f = 0; f < SRV_Q_COUNT; f++) {
            const qslot_t *q = &g_qslots[order[k]];
            put(o, "mdcd_transition_above_p95_total{figure=\"%s\",generation=\"%d\"} %llu\n",
                qfig_names[f], q->generation, (unsigned long long) q->above[f]);
        }
    put(o,
        "# HELP mdcd_transition_quality_dropped_total Transitions of a generation no longer "
        "kept (quality_generations), not scored.\n"
        "# TYPE mdcd_transition_quality_dropped_total counter\n"
        "mdcd_transition_quality_dropped_total %llu\n",
        (unsigned long long) g_qdropped);
    for (int f = 0; f < SRV_Q_COUNT; f++) {
        const hist_def_t *d = &qhist_defs[f];
        put(o, "# HELP %s %s\n# TYPE %s histogram\n", d->name, d->help, d->name);
        for (int k = 0; k < n; k++) {
            const qslot_t *q = &g_qslots[order[k]];
            uint64_t cum = 0;
            for (int b = 0; b <= d->n; b++) {
                cum += q->buckets[f][b];
                if (b < d->n)
                    put(o, "%s_bucket{generation=\"%d\",le=\"%g\"} %llu\n", d->name, q->generation,
                        d->le[b], (unsigned long long) cum);
                else
                    put(o, "%s_bucket{generation=\"%d\",le=\"+Inf\"} %llu\n", d->name,
                        q->generation, (unsigned long long) cum);
            }
            put(o, "%s_sum{generation=\"%d\"} %.9g\n%s_count{generation=\"%d\"} %llu\n", d->name,
                q->generation, q->sum[f], d->name, q->generation, (unsigned long long) cum);
        }
    }
    pthread_mutex_unlock(&g_qlock);
}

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
    render_quality(&o);
    if (cap) buf[o.len < cap ? o.len : cap - 1] = 0;
    return o.len;
}
