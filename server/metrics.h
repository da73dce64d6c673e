/*
 * metrics.h - process-wide counters, gauges and histograms, rendered as Prometheus text.
 *
 *   srv_metrics_request_outcome(SRV_OUT_DONE);
 *   srv_metrics_observe(SRV_H_TOTAL, seconds);
 *   srv_metrics_gauge_add(SRV_G_QUEUE, +1);
 *   size_t n = srv_metrics_render(buf, cap);       // text/plain; version=0.0.4
 *
 * Every update is a relaxed atomic add, so workers and the loop thread record without locks;
 * a scrape reads the atomics one by one (a scrape may see a histogram count one ahead of its
 * sum, which Prometheus tolerates). Names follow Prometheus conventions: `mdcd_` prefix, base
 * units in the name, `_total` for counters, no per-request labels.
 *
 * Quality (docs/SERVER.md, "Quality"): each generated transition's figures (core/tquality.h)
 * go into histograms labelled by model generation, and are counted when above real motion's
 * 95th percentile (config quality_p95_*):
 *
 *   srv_metrics_quality_setup(p95, cfg->quality_generations);   // start, before workers
 *   srv_metrics_quality_generation(m->generation);               // each model installed
 *   srv_metrics_quality_observe(r->model->generation, fig);      // a worker, per sample
 *
 * Only the last `generations` generations are kept (the current one and the ones before it);
 * installing a newer one drops the oldest one's series, and a transition of a generation no
 * longer kept is counted in mdcd_transition_quality_dropped_total. These series sit behind one
 * mutex (one lock per finished transition, and per scrape), not atomics: a slot is reused for
 * a new generation, and an observation must not land in a slot being reset.
 */
#ifndef MDC_SERVER_METRICS_H
#define MDC_SERVER_METRICS_H

#include <stddef.h>
#include <stdint.h>

/* Final outcome of a `complete` request (label outcome=...). */
typedef enum srv_outcome {
    SRV_OUT_DONE = 0,      /* streamed to the end */
    SRV_OUT_BUSY,          /* refused: queue full or too many in flight */
    SRV_OUT_INVALID,       /* refused: request or inputs invalid */
    SRV_OUT_CANCELLED,     /* client sent cancel */
    SRV_OUT_DISCONNECTED,  /* connection closed before the end */
    SRV_OUT_DEADLINE,      /* the request's deadline passed */
    SRV_OUT_SHUTDOWN,      /* refused or ended by a drain */
    SRV_OUT_FAILED,        /* internal error */
    SRV_OUT_MODEL_FAULT,   /* the network produced NaN/Inf at a sampler step */
    SRV_OUT_COUNT
} srv_outcome_t;

typedef enum srv_counter {
    SRV_C_CONNECTIONS = 0,  /* WebSocket connections accepted */
    SRV_C_CONN_REFUSED,     /* over max_connections */
    SRV_C_SLOW_CLOSED,      /* closed for exceeding max_output_bytes */
    SRV_C_MESSAGES,         /* client messages received */
    SRV_C_PROTO_ERRORS,     /* client messages answered with an error */
    SRV_C_FRAMES,           /* frames streamed */
    SRV_C_IMU_SAMPLES,      /* IMU samples streamed (per sensor) */
    SRV_C_BYTES_SENT,       /* WebSocket payload bytes written */
    SRV_C_STEPS,            /* batched network evaluations */
    SRV_C_ROWS,             /* rows evaluated (sum of batch sizes) */
    SRV_C_RELOAD_OK,
    SRV_C_RELOAD_FAILED,
    SRV_C_HTTP,             /* HTTP requests served */
    SRV_C_COUNT
} srv_counter_t;

typedef enum srv_gauge {
    SRV_G_QUEUE = 0,   /* requests waiting for a worker */
    SRV_G_ACTIVE,      /* requests being computed */
    SRV_G_OPEN_CONNS,  /* open WebSocket connections */
    SRV_G_OUT_BYTES,   /* bytes queued for writing, all connections */
    SRV_G_MODEL_PARAMS,/* parameters of the current model (0 = none loaded) */
    SRV_G_READY,       /* 1 when /readyz would say 200 */
    SRV_G_QUEUE_CAP,   /* queue_size: requests the queue holds before `busy` */
    SRV_G_WORKERS,     /* compute worker threads */
    SRV_G_COUNT
} srv_gauge_t;

typedef enum srv_hist {
    SRV_H_QUEUE_WAIT = 0, /* seconds from accepted to first step */
    SRV_H_TTFF,           /* seconds from received to first frame queued */
    SRV_H_TOTAL,          /* seconds from received to done */
    SRV_H_STEP,           /* seconds per batched step (forward + update) */
    SRV_H_BATCH,          /* rows per batched step */
    SRV_H_COUNT
} srv_hist_t;

/* Per-transition quality figures, in the order of mdc_tquality_t (core/tquality.h). */
typedef enum srv_qfig {
    SRV_Q_SEAM_POS = 0, /* m */
    SRV_Q_SEAM_VEL,     /* m/s */
    SRV_Q_SEAM_ACC,     /* m/s^2 */
    SRV_Q_FLOOR_DEPTH,  /* m */
    SRV_Q_FLOOR_BELOW,  /* share of generated frames */
    SRV_Q_SKATING,      /* share of frame steps */
    SRV_Q_COUNT
} srv_qfig_t;

/* The most generations a config may keep (quality_generations). */
#define SRV_Q_MAX_GENERATIONS 16

/* Sets the p95 reference of each figure and how many generations to keep (1..16, clamped).
 * Call before any model is installed. */
void srv_metrics_quality_setup(const double p95[SRV_Q_COUNT], int generations);
/* A model of this generation (1, 2, ...) now serves new requests: it becomes the current
 * generation, and the oldest kept one is dropped when more than `generations` would be kept. */
void srv_metrics_quality_generation(int generation);
/* One finished transition of a model of this generation. */
void srv_metrics_quality_observe(int generation, const double fig[SRV_Q_COUNT]);

void srv_metrics_request_outcome(int outcome);
void srv_metrics_count(int counter, uint64_t n);
void srv_metrics_gauge_add(int gauge, int64_t delta);
void srv_metrics_gauge_set(int gauge, int64_t value);
int64_t srv_metrics_gauge_get(int gauge);
uint64_t srv_metrics_counter_get(int counter);
uint64_t srv_metrics_outcome_get(int outcome);
void srv_metrics_observe(int hist, double value);
const char *srv_outcome_name(int outcome);

/* Writes the exposition into buf (NUL-terminated, clipped at cap); returns the length it
 * needed, so a caller can retry with a larger buffer. */
size_t srv_metrics_render(char *buf, size_t cap);

#endif
