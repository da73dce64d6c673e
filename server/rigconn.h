/*
 * rigconn.h - a connection's declared rig and the requests on it (proto/PROTOCOL.md, "Rigs
 * and rotations", minor 3).
 *
 *   // loop thread, on a `rig` message:
 *   srv_msg_t *reply = srv_rigconn_declare(conn_id, &sess->rig, &msg.rig);   // rig or error
 *   // loop thread, on complete/compose, before submit:
 *   if (srv_rigconn_check(sess->rig, &msg.req, "complete", &lim, id, &perr) < 0) ... refuse
 *   r->rig = srv_rig_retain(sess->rig);          // when the clips are rotations
 *   // worker, at admission: rotation clips -> BVH clips on the rig + 17 positions
 *   srv_rigconn_prepare(r, &err);
 *   // worker, per finished sample of a complete: solve onto the rig
 *   srv_rig_sample_t rs;  srv_rigconn_solve(r, m, his, gap, &rs, &err);  ... rs.rot, rs.root
 *   srv_rig_sample_close(&rs);
 *   srv_rig_release(sess->rig);                  // at close
 *
 * Ownership: a srv_rig_t is immutable after declare and reference-counted (any thread may
 * retain and release), so a request keeps its rig when the connection closes. A session holds
 * one reference in its slot; each request on it another.
 *
 * Cost on the loop thread: declare parses the BVH text and runs the mapper. For a hierarchy
 * alone that is about 0.1 ms; a BVH with its MOTION section costs about what parsing the
 * message's JSON does (a 563 kB CMU file: 4.5 to 8 ms; docs/SERVER.md, "Rigs and rotations"),
 * and the message is bounded by max_message_bytes.
 */
#ifndef MDC_SERVER_RIGCONN_H
#define MDC_SERVER_RIGCONN_H

#include <stdatomic.h>

#include "outq.h"
#include "proto.h"
#include "rig_wire.h"
#include "sched.h"

typedef struct srv_rig {
    atomic_int refs;
    mdc_rig_wire_t *w;    /* the mapped rig */
    mdc_proto_rig_t decl; /* the declaration as parsed: "same content" compares this */
    char *reply;          /* the encoded rig reply (text), sent again for the same rig */
    size_t reply_len;
} srv_rig_t;

srv_rig_t *srv_rig_retain(srv_rig_t *g);
void srv_rig_release(srv_rig_t *g);

/* Handles a rig declaration for connection conn_id whose rig slot is *slot (NULL until one
 * is declared): maps it, fills the slot, and returns the reply (`rig`, or an `error` with
 * bad_rig, too_large, bad_field or rig_conflict). decl's arrays are taken over on success.
 * NULL only when out of memory. Loop thread. */
srv_msg_t *srv_rigconn_declare(uint64_t conn_id, srv_rig_t **slot, mdc_proto_rig_t *decl);

/* The checks a request with rotation clips needs against the connection's rig (PROTOCOL.md,
 * "Errors when a request is served"): no_rig, the joint count, the root bound. what is
 * "complete" or "compose". 0, or a negative code with err filled. Loop thread. */
int srv_rigconn_check(const srv_rig_t *g, const mdc_proto_request_t *q, const char *what,
                      const mdc_proto_limits_t *lim, const char *id, mdc_proto_err_t *err);

/* Worker, at admission of a request with r->rig: each rotation clip becomes a BVH clip on the
 * rig (trimmed, r->rig_clips) and its 17 positions (the clip's frames, trim reset), so the
 * engine and the compose code see position clips. */
int srv_rigconn_prepare(srv_request_t *r, mdc_error_t *err);

/* One finished sample on the rig. */
typedef struct srv_rig_sample {
    int n_frames, n_joints;
    float *rot;  /* (n_frames, n_joints, 4) */
    float *root; /* (n_frames, 3) */
    int n_seams; /* 2 per gap */
    mdc_proto_rig_seam_t seam[2];
    mdc_proto_rig_p95_t p95;
} srv_rig_sample_t;

/* Solves sample m of a complete (his context frames of A, gap generated, the rest B's) onto
 * the request's rig with mdc_rig_sequence, and its rotation-space seams. */
int srv_rigconn_solve(const srv_request_t *r, const mdc_motion_t *m, int his, int gap,
                      srv_rig_sample_t *out, mdc_error_t *err);
void srv_rig_sample_close(srv_rig_sample_t *s);

/* Solves parts (clip, gap, clip, ... as mdc_rig_sequence takes them, on the request's rig, at
 * the model rate `rate`) and writes every frame's rotations and root into rot (frames, J, 4)
 * and root (frames, 3), frames being the sum of the parts' pos frames; seams (2 per gap, may be
 * NULL) get the rotation-space seam figures. Used per junction of a compose. */
int srv_rigconn_solve_parts(const srv_request_t *r, const mdc_rig_part_t *parts, int n_parts,
                            double rate, float *rot, float *root, mdc_proto_rig_seam_t *seams,
                            mdc_error_t *err);
/* The clips' own 95th percentiles of angular speed and acceleration (the done yardstick). */
mdc_proto_rig_p95_t srv_rigconn_p95(const srv_request_t *r);

/* Frees what srv_rigconn_prepare added to a request and its rig reference. */
void srv_rigconn_request_free(srv_request_t *r);

#endif
