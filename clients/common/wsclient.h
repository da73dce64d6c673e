/*
 * clients/common/wsclient.h - the WebSocket client core of mdc-load and mdc-stream:
 * libwebsockets client connections on a libuv loop the program owns, as mdcd runs its server.
 *
 *   mdcc_ws_t ws;                                    // in the program's state
 *   mdcc_ws_log_level("MDC_STREAM_LWS_DEBUG");
 *   uv_loop_init(&loop); ... the program's timers and signals
 *   if (mdcc_ws_init(&ws, &loop, protocols, 0, "mdc-stream") < 0) return EX_FAILED;
 *   mdcc_ws_connect(&ws, host, port, user, &wsi);    // one per connection
 *   uv_run(&loop, UV_RUN_DEFAULT);
 *     ... inside the loop, outside any lws callback, when done:
 *     mdcc_ws_stop(&ws); then uv_close the program's own handles
 *   mdcc_ws_finish(&ws, extra_handles, n);           // after uv_run returned
 *
 * The protocol callback stays in the program (what a message means is its business); its
 * LWS_CALLBACK_CLIENT_RECEIVE case hands each fragment to mdcc_rx_take, which reassembles
 * a message and says when one is whole. mdcc_hello encodes the client's hello.
 *
 * Teardown is lws's two steps on a foreign loop (docs/ARCHITECTURE.md, "Shutdown of
 * libwebsockets on a libuv loop"): lws_context_destroy once inside the loop (mdcc_ws_stop),
 * once more after uv_run returns, then the loop runs again so the last close callbacks fire
 * and uv_loop_close returns 0 (mdcc_ws_finish). Loop thread only; client code: it prints
 * (the context failure) and never exits.
 */
#ifndef MDC_CLIENTS_COMMON_WSCLIENT_H
#define MDC_CLIENTS_COMMON_WSCLIENT_H

#include <stddef.h>

#include <libwebsockets.h>
#include <uv.h>

#include "proto.h"

typedef struct mdcc_ws {
    struct lws_context *ctx;
    uv_loop_t *loop;
    char hosthdr[300]; /* "HOST:PORT": Host and Origin of every connection */
} mdcc_ws_t;

/* A message being reassembled from fragments; buf is NUL-terminated once whole. */
typedef struct mdcc_rx {
    char *buf;
    size_t len, cap;
} mdcc_rx_t;

/* lws's log: errors only, more when the environment variable `debug_env` is set. */
void mdcc_ws_log_level(const char *debug_env);

/* The client context on `loop` (no listening port, one service thread, 10 s timeouts;
 * fd_limit 0: lws's default). 0, or -1 with "PROG: cannot create the libwebsockets context
 * (is libwebsockets-evlib-uv installed?)" printed. */
int mdcc_ws_init(mdcc_ws_t *ws, uv_loop_t *loop, const struct lws_protocols *protocols,
                 unsigned fd_limit, const char *prog);

/* Starts one connection to HOST:PORT, path "/", subprotocol mdc.v1, with `user` as its
 * callback user pointer and *pwsi set by lws. 0, or -1 when lws refused at once (it may
 * also have called the connection-error callback). */
int mdcc_ws_connect(mdcc_ws_t *ws, const char *host, int port, void *user, struct lws **pwsi);

/* First half of the teardown: inside the loop, outside any lws callback. */
void mdcc_ws_stop(mdcc_ws_t *ws);

/* Second half, after uv_run returned: destroys the context again, closes the `n` handles
 * still open, runs the loop out and closes it. Returns uv_loop_close's status. */
int mdcc_ws_finish(mdcc_ws_t *ws, uv_handle_t **handles, int n);

/* Appends a received fragment: 1 when the message is whole (rx->buf, rx->len; the caller
 * reads it, then sets rx->len = 0), 0 when more fragments follow, -1 out of memory. */
int mdcc_rx_take(mdcc_rx_t *rx, struct lws *wsi, const void *in, size_t len);
void mdcc_rx_free(mdcc_rx_t *rx);

/* The client's hello (protocol version and minor of this build) into b: 0 or -1. */
int mdcc_hello(mdc_proto_buf_t *b, const char *client_name);

/* CLOCK_MONOTONIC in seconds. */
double mdcc_now(void);

#endif
