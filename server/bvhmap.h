/*
 * bvhmap.h - POST /v1/bvh: core's BVH mapping (core/skelmap.h: built-in tables, else the
 * automatic mapping of docs/RIGS.md) served over HTTP, so the viewer (clients/web) recognises
 * exactly the rigs every command does instead of carrying a mapper of its own.
 *
 *   POST /v1/bvh            body: the BVH text (at most SRV_BVHMAP_MAX_BYTES)
 *   200 application/json    {"name": "auto", "describe": "...", "rate": 30, "joints": [17 names],
 *                            "frames": [[[x, y, z] x 17] x N], "explain": {"naming", "units",
 *                            "up", "facing", "frames", "joints": ["pelvis <- ...", ...]}}
 *                           metres, +Y up, the file's own rate (snapped, bvh.h)
 *   422 text/plain          the parse or mapping error ("not a humanoid skeleton: ...")
 *   413 text/plain          body too large
 *   503 text/plain          SRV_BVHMAP_MAX_OPEN uploads are open already
 *   401                     the server requires a token and the request has none (server.c)
 *
 * The server's lws callback hands every HTTP reason to srv_bvhmap_callback first; it claims
 * the POST requests to /v1/bvh and the body, completion, writeable and close events of those
 * requests, and sets *handled. Parsing and mapping run on the libuv thread pool
 * (uv_queue_work), never on the loop thread; the reply goes out from the writeable callback.
 * A connection that closes while its mapping runs is marked, and the job's completion frees
 * the state. Loop thread only (except the work function, which touches only its own state).
 */
#ifndef SRV_BVHMAP_H
#define SRV_BVHMAP_H

#include <stddef.h>

#include <libwebsockets.h>
#include <uv.h>

#define SRV_BVHMAP_PATH "/v1/bvh"
#define SRV_BVHMAP_MAX_BYTES (32u << 20)
#define SRV_BVHMAP_MAX_OPEN 4 /* uploads at once, all connections together (503 beyond) */

/* Handles reason for wsi when it belongs to a POST /v1/bvh request; *slot is the
 * connection's state pointer (NULL at first; the function owns what it stores there).
 * Returns the value the lws callback must return when *handled is set. */
int srv_bvhmap_callback(struct lws *wsi, int reason, void *in, size_t len, void **slot,
                        uv_loop_t *loop, int *handled);

/* The mapping itself, for tests: BVH text -> the 200 JSON body (malloc'ed, *json_len bytes,
 * NUL-terminated) or, on failure, the status (422) and message in *json. */
int srv_bvhmap_run(const char *text, size_t len, char **json, size_t *json_len,
                   unsigned *status);

#endif
