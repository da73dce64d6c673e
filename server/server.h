/*
 * server.h - the mdcd process: a libuv loop it owns, libwebsockets on that loop, the
 * scheduler, signals, model (re)loading and systemd notification.
 *
 *   uv_loop_t loop; uv_loop_init(&loop);
 *   srv_t *srv = NULL;
 *   if (srv_start(&cfg, &loop, &srv) < 0) ...           // binds, starts workers and loading
 *   uv_run(&loop, UV_RUN_DEFAULT);                        // until drained
 *   int code = srv_exit_code(srv);
 *   srv_free(srv);                                        // after uv_run returns
 *   uv_loop_close(&loop);
 *
 * Threads: everything here runs on the loop thread except the compute workers (sched.h) and
 * the model loads (libuv's thread pool). Workers reach the loop only through the outq and
 * its uv_async_t; nothing else crosses threads.
 *
 * Lifecycle: srv_start binds the port (a failed bind is an error, detected as lws does not
 * report it), then loads the model on the thread pool; /readyz turns 200 and systemd gets
 * READY=1 when it is in. SIGTERM/SIGINT start a drain, SIGHUP a reload. When the drain is
 * over the loop is left with no active handles and uv_run returns.
 */
#ifndef MDC_SERVER_SERVER_H
#define MDC_SERVER_SERVER_H

#include <uv.h>

#include "config.h"

typedef struct srv srv_t;

/* 0 or -1 (the reason is logged). cfg must outlive the server. */
int srv_start(const srv_config_t *cfg, uv_loop_t *loop, srv_t **out);
/* Frees what is left after uv_run returned (the second lws_context_destroy of the two-step
 * teardown, docs/ARCHITECTURE.md). */
void srv_free(srv_t *srv);
/* 0 after a clean drain, 1 when start-up failed (e.g. the first model did not load). */
int srv_exit_code(const srv_t *srv);
/* The bound TCP port. */
int srv_port(const srv_t *srv);

#endif
