/*
 * wire.h - the daemon's side of the protocol: server messages ready to send.
 *
 * Thin adapters over proto/ (which owns the message formats, the strict parser and both
 * encodings): each function encodes one server message for one request into a srv_msg_t
 * with LWS_PRE headroom, addressed to the request's connection, or returns NULL when out of
 * memory. Workers call them (encoding is work the loop thread must not do); the loop calls
 * srv_wire_error for its own refusals, which are small.
 */
#ifndef MDC_SERVER_WIRE_H
#define MDC_SERVER_WIRE_H

#include "metrics.h"
#include "outq.h"
#include "sched.h"

/* The protocol error code (MDC_PROTO_E*) for a request outcome (cancelled, shutting_down). */
int srv_wire_outcome_code(int outcome);

/* An `error` message; req_id NULL or "" for errors not tied to a request. */
srv_msg_t *srv_wire_error(uint64_t conn_id, const char *req_id, int code, const char *message);
/* The same from a parse error (keeps its path and id). */
srv_msg_t *srv_wire_perr(uint64_t conn_id, const mdc_proto_err_t *e);
/* `accepted` with the queue position, the seed used and the expected output size. */
srv_msg_t *srv_wire_accepted(uint64_t conn_id, const char *id, uint32_t handle, uint64_t seed,
                             int position, int frames, double rate);
srv_msg_t *srv_wire_progress(const srv_request_t *r, int done, int total);
/* Frames [first, first + count) of sample `sample` of the finished motion m. */
srv_msg_t *srv_wire_frames(const srv_request_t *r, const mdc_motion_t *m, int sample, int first,
                           int count);

/* The rows of one frames chunk (minor 3), each array starting at the chunk's first frame:
 * positions (count, 17, 3) or NULL, rig rotations (count, n_rig, 4) and root (count, 3) when
 * n_rig > 0, contact bytes (count) or NULL. JSON: one message with all of them. Binary:
 * n_rig > 0 gives kind 3 (rotations and contacts), else kind 1 (positions and contacts); a
 * caller with both sends the kind-3 message, then again with n_rig 0 for the kind-1 one. */
typedef struct srv_wire_rows {
    const float *pos;
    int n_rig;
    const float *rot, *root;
    const unsigned char *contacts;
} srv_wire_rows_t;
srv_msg_t *srv_wire_frames_rows(const srv_request_t *r, const srv_wire_rows_t *rows, int sample,
                                int first, int count, double rate);

/* IMU samples [first, first + count) of sensor `sensor` for sample `sample`; data is
 * (count, channels) floats. */
srv_msg_t *srv_wire_imu(const srv_request_t *r, int sample, int sensor, int first, int count,
                        int channels, double rate, const float *data);

typedef struct srv_done_info {
    int n_samples, n_frames, his, gap, fut;
    double rate;
    double queue_ms, compute_ms, total_ms, first_frame_ms;
    long long steps, frames_sent, imu_sent;
    double mean_batch;
    /* complete: n_junctions 0, layout NULL ({his, gap, fut} is sent), seams (n_samples);
     * compose: n_junctions gaps, layout (n_layout = 2 n_junctions + 1 parts),
     * seams (n_samples, n_junctions) */
    int n_junctions, n_layout;
    const int *layout;
    const mdc_seam_stats_t *seams;
    /* rig requests (minor 3), else NULL: (n_samples, 2) rotation seams, (n_samples) p95 */
    const mdc_proto_rig_seam_t *rig_seams;
    const mdc_proto_rig_p95_t *rig_p95;
    double rig_ms;
    const mdc_proto_feet_t *feet; /* minor 4: (n_samples) complete only, else NULL */
} srv_done_info_t;
srv_msg_t *srv_wire_done(const srv_request_t *r, const srv_done_info_t *d);

#endif
