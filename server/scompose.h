/*
 * scompose.h - the `compose` request inside mdcd: many clips, every junction generated,
 * streamed part by part.
 *
 * The scheduler (sched.c) owns the request and calls, on its worker thread:
 *
 *   srv_compose_start(r, out, &code, &err);    // at admission: build the composition
 *                                              // (core/compose.h), stream clip 0 at once
 *   each step:
 *     B = srv_compose_gather(r, budget, jobs, B);   // unfinished junctions' jobs, in
 *                                                   // junction order, whole junctions only
 *     ...one batched network call over every request's rows...
 *     srv_compose_advance(r, out, &err);            // finished stages -> next stage or
 *                                                   // junction done; streams the parts and
 *                                                   // IMU that became known, in order
 *     if (srv_compose_finished(r)) ... done via srv_compose_done_info ...
 *
 * Rows: a compose counts as `samples` rows when admitted (one junction), and each step takes
 * whole junctions in index order from the rows the other requests leave free, up to the
 * batch limit. So a 49-junction compose alone runs 32 junctions per step at max_batch 32, and
 * a `complete` arriving meanwhile is admitted at the next step and the compose yields rows
 * to it. Jobs left out of a step simply wait: sampler jobs keep their own state.
 *
 * Streaming, per sample in order: part 0 (clip 0 as placed) at admission, then for each
 * junction k, once it is finished and all before it are: gap k, then clip k + 1. With several
 * samples, each streaming round sends the new parts of sample 0, then sample 1, ...; frame
 * indices count from the start of the composed sequence, as in `complete`.
 *
 * IMU: the sensors run over the composed sequence known so far (clip 0, gap 0, ... clip k+1)
 * with the same seeds as for `complete`, and only samples at least SRV_COMPOSE_IMU_HOLDBACK
 * motion frames before the end of that known prefix are sent; the rest follows once more is
 * known, all of it with the last part. Why this equals mdc_imu_synth on the finished whole
 * sequence: segment frames, quaternion signs and the hardware noise are causal, and the
 * interpolating spline's coefficients depend on later samples with weights that shrink by
 * about 0.43 per frame (the dominant root of the quintic B-spline's interpolation filter), so
 * 64 frames on, a change is ~1e-24 relative: below double rounding, and the banded solve
 * does the same operations on the rows before it. The integration test checks the streamed
 * IMU against mdc_imu_synth of the whole sequence bit for bit.
 *
 * Threads: a compose state belongs to the worker that owns its request.
 */
#ifndef MDC_SERVER_SCOMPOSE_H
#define MDC_SERVER_SCOMPOSE_H

#include "compose.h"
#include "imu.h"
#include "outq.h"
#include "sched.h"
#include "wire.h"

/* Frames (at the model rate) of known motion kept after an IMU sample before it is sent. */
#define SRV_COMPOSE_IMU_HOLDBACK 64

typedef struct srv_compose srv_compose_t;

/* Builds r->cs from r->preq on r->model; then streams what is known (clip 0, and its IMU
 * where the holdback allows). On failure returns < 0 with err filled and *proto_code the
 * protocol error to answer (unsupported for inputs the engine refuses, internal for memory,
 * not_finite for numeric trouble); r->cs is then NULL. */
int srv_compose_start(srv_request_t *r, srv_outq_t *out, int chunk, int *proto_code,
                      mdc_error_t *err);
void srv_compose_free(srv_compose_t *cs);

/* Rows the compose needs at least (one junction's samples) - its admission size. */
int srv_compose_min_rows(const srv_request_t *r);
/* Appends the not-done jobs of unfinished junctions, whole junctions in order, while the
 * total stays <= limit; returns the new count. At least one junction fits when
 * limit - n >= srv_compose_min_rows(r). */
int srv_compose_gather(srv_request_t *r, mdc_job_t **jobs, int n, int limit);
/* Advances every junction whose stage is complete; streams the newly known parts and IMU.
 * 0 on success (also when nothing changed), < 0 with err on failure. Stops streaming early
 * (returning 0) when r->stop is set. */
int srv_compose_advance(srv_request_t *r, srv_outq_t *out, int chunk, mdc_error_t *err);
/* 1 when every part has been streamed (the request can send `done`). */
int srv_compose_finished(const srv_request_t *r);
/* Steps done / total for one sample over all junctions (progress). */
void srv_compose_progress(const srv_request_t *r, int *done, int *total);
/* Fills d for `done`: layout, seams (allocated into *seams, caller frees), counts. */
int srv_compose_done_info(const srv_request_t *r, srv_done_info_t *d, mdc_seam_stats_t **seams,
                          mdc_error_t *err);

/* The core sensor and synthesis parameters for sensor i of request r, sample smp, as every
 * request kind uses them (seeds: the sensor's, else derived from the request's and i; then
 * per sample). *rate is the sensor rate (the request's, else motion_rate). */
int srv_imu_setup(const srv_request_t *r, int i, int smp, double motion_rate,
                  mdc_imu_sensor_t *sensor, mdc_imu_params_t *p, double *rate, mdc_error_t *err);

#endif
