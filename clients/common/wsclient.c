/*
 * clients/common/wsclient.c - the WebSocket client core of mdc-load and mdc-stream
 * (wsclient.h).
 *
 * Design. Only what both programs do the same way lives here: the context on the program's
 * loop, the connect info, fragment reassembly and the two-step teardown. Queues of outgoing
 * messages and the meaning of replies differ (mdc-load has many connections and request
 * templates, mdc-stream one connection and a state machine) and stay in each program.
 */
#include "wsclient.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

double mdcc_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + (double) ts.tv_nsec * 1e-9;
}

void mdcc_ws_log_level(const char *debug_env) {
    lws_set_log_level(getenv(debug_env) ? LLL_ERR | LLL_WARN | LLL_NOTICE : LLL_ERR, NULL);
}

int mdcc_ws_init(mdcc_ws_t *ws, uv_loop_t *loop, const struct lws_protocols *protocols,
                 unsigned fd_limit, const char *prog) {
    memset(ws, 0, sizeof *ws);
    ws->loop = loop;
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    void *foreign[1] = {loop};
    info.port = CONTEXT_PORT_NO_LISTEN;
    info.protocols = protocols;
    info.options = LWS_SERVER_OPTION_LIBUV;
    info.foreign_loops = foreign;
    info.count_threads = 1;
    info.timeout_secs = 10;
    if (fd_limit) info.fd_limit_per_thread = fd_limit;
    ws->ctx = lws_create_context(&info);
    if (!ws->ctx) {
        fprintf(stderr,
                "%s: cannot create the libwebsockets context (is "
                "libwebsockets-evlib-uv installed?)\n",
                prog);
        return -1;
    }
    return 0;
}

int mdcc_ws_connect(mdcc_ws_t *ws, const char *host, int port, void *user, struct lws **pwsi) {
    snprintf(ws->hosthdr, sizeof ws->hosthdr, "%s:%d", host, port);
    struct lws_client_connect_info ci;
    memset(&ci, 0, sizeof ci);
    ci.context = ws->ctx;
    ci.address = host;
    ci.port = port;
    ci.path = "/";
    ci.host = ws->hosthdr;
    ci.origin = ws->hosthdr;
    ci.protocol = MDC_PROTO_SUBPROTOCOL;
    ci.userdata = user;
    ci.pwsi = pwsi;
    return lws_client_connect_via_info(&ci) ? 0 : -1;
}

void mdcc_ws_stop(mdcc_ws_t *ws) {
    if (ws->ctx) lws_context_destroy(ws->ctx);
}

static void close_noop(uv_handle_t *h) {
    (void) h;
}

int mdcc_ws_finish(mdcc_ws_t *ws, uv_handle_t **handles, int n) {
    if (ws->ctx) lws_context_destroy(ws->ctx);
    ws->ctx = NULL;
    for (int i = 0; i < n; i++)
        if (handles[i] && !uv_is_closing(handles[i])) uv_close(handles[i], close_noop);
    uv_run(ws->loop, UV_RUN_DEFAULT);
    return uv_loop_close(ws->loop);
}

int mdcc_rx_take(mdcc_rx_t *rx, struct lws *wsi, const void *in, size_t len) {
    if (rx->len + len + 1 > rx->cap) {
        size_t cap = (rx->len + len + 1) * 2;
        char *p = realloc(rx->buf, cap);
        if (!p) return -1;
        rx->buf = p;
        rx->cap = cap;
    }
    memcpy(rx->buf + rx->len, in, len);
    rx->len += len;
    rx->buf[rx->len] = 0;
    return lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0;
}

void mdcc_rx_free(mdcc_rx_t *rx) {
    free(rx->buf);
    memset(rx, 0, sizeof *rx);
}

int mdcc_hello(mdc_proto_buf_t *b, const char *client_name) {
    mdc_proto_hello_t h = {{0}, MDC_PROTO_VERSION, MDC_PROTO_MINOR};
    snprintf(h.client, sizeof h.client, "%s", client_name);
    return mdc_proto_encode_hello_c(b, &h) < 0 ? -1 : 0;
}
