/*
 * mdc-load - load generator for mdcd: many WebSocket connections, closed or open loop,
 * every response checked, latency percentiles from log-linear histograms.
 *
 *   mdc-load --server 127.0.0.1:8700 --connections 32 --requests 1000 --gap 90 --steps 20
 *   mdc-load --open --rate 50 --duration 30 --mix mix.json --json report.json
 *
 * Design: one thread, one libuv loop (owned here) carrying libwebsockets client connections,
 * like the daemon itself. Requests are encoded once per mix entry with proto's encoder; each
 * send copies the template and patches the fixed-width id in place, so the client spends its
 * time on reading replies, not on formatting 2,500 floats per request. Replies go through
 * proto's strict parser and binary decoder and a per-request checker: accepted before data,
 * frames of every sample in index order without gaps, exactly the promised frame count,
 * IMU rows per sensor consistent across samples, done's counters equal to what arrived,
 * exactly one terminal message, and nothing for an id after it ended (ids are never reused,
 * so any such message is a violation).
 *
 * Closed loop: each connection keeps --depth requests in flight and sends the next when one
 * ends. Open loop: arrivals follow a Poisson process at --rate (exponential gaps from a
 * seeded generator); latency is measured from the SCHEDULED arrival time, so a client or
 * server that falls behind shows up in the latency instead of silently lowering the rate
 * (coordinated omission). An arrival that finds every connection at --depth waits in a
 * client-side backlog and is counted.
 *
 * Self-diagnosis: the loop measures its own lag (a 50 ms timer's lateness), its CPU time
 * (getrusage) and, in open loop, how late arrivals were sent. When any of them says the
 * client rather than the server limited the run, the report says so (text and JSON).
 *
 * Latencies: queue wait is the server's own `done.timings.queue_ms` (only the server knows
 * when compute started); first frame and total are measured here from the send (closed) or
 * scheduled (open) time to the first frames message and to `done`.
 */
#include "load.h"

app_t g;


double now_s(void) { return mdcc_now(); }

static uint64_t rng_next(void) {
    uint64_t z = (g.rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

double rng_unit(void) { /* (0, 1] */
    return ((double) (rng_next() >> 11) + 1.0) / 9007199254740992.0;
}

void violation(const char *fmt, ...) {
    g.st.violations++;
    if (!g.violation_sample[0]) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(g.violation_sample, sizeof g.violation_sample, fmt, ap);
        va_end(ap);
    }
}

/* ------------------------------------------------------------------ main */

int main(int argc, char **argv) {
    int rc = parse_args(argc, argv, &g.o);
    if (rc < 0) return rc == -2 ? EX_LOCAL : EX_USAGE;
    for (int k = 0; k < 2 && g.o.from; k++) {
        const char *p = k ? g.o.to : g.o.from;
        if (access(p, R_OK) != 0) {
            fprintf(stderr, "mdc-load: %s: %s\n", p, strerror(errno));
            return EX_LOCAL;
        }
    }
    g.rng = g.o.seed;
    g.conns = calloc((size_t) g.o.connections, sizeof *g.conns);
    if (!g.conns) return EX_FAIL;
    mdc_hist_init(&g.st.queue);
    mdc_hist_init(&g.st.first);
    mdc_hist_init(&g.st.total);
    mdc_hist_init(&g.st.send_lag);
    mdc_hist_init(&g.st.loop_lag);
    /* Each connection is one fd; raise the soft limit for big runs. */
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < (rlim_t) g.o.connections + 64) {
        rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > (rlim_t) g.o.connections + 64
                          ? (rlim_t) g.o.connections + 64
                          : rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
    mdcc_ws_log_level("MDC_LOAD_LWS_DEBUG");
    signal(SIGPIPE, SIG_IGN);
    uv_loop_init(&g.loop);
    uv_timer_init(&g.loop, &g.tick);
    uv_timer_init(&g.loop, &g.arrival);
    uv_timer_init(&g.loop, &g.stop);
    uv_timer_init(&g.loop, &g.lagt);
    uv_signal_init(&g.loop, &g.sigint);
    uv_signal_start(&g.sigint, on_sigint, SIGINT);

    if (mdcc_ws_init(&g.ws, &g.loop, load_protocols, (unsigned) g.o.connections + 64,
                     "mdc-load") < 0)
        return EX_FAIL;
    g.t0 = now_s();
    for (int i = 0; i < g.o.connections; i++) {
        conn_t *c = &g.conns[i];
        c->idx = i;
        c->reqs = calloc((size_t) (g.o.depth > 0 ? g.o.depth : 4096), sizeof *c->reqs);
        if (!c->reqs) return EX_FAIL;
        if (mdcc_ws_connect(&g.ws, g.o.host, g.o.port, c, &c->wsi) < 0 && !c->closed)
            conn_lost(c, "connect failed");
    }
    g.lag_expect = now_s() + 0.05;
    uv_timer_start(&g.lagt, on_lag, 50, 50);
    uv_timer_start(&g.tick, on_tick, 1000, 1000);
    if (g.n_failed == g.o.connections) start_run();
    uv_run(&g.loop, UV_RUN_DEFAULT);
    uv_handle_t *left[1] = {(uv_handle_t *) &g.stop};
    mdcc_ws_finish(&g.ws, left, 1); /* second half of the teardown (docs/ARCHITECTURE.md) */
    for (int i = 0; i < g.o.connections; i++) {
        free(g.conns[i].reqs);
        mdcc_rx_free(&g.conns[i].rx);
        for (txbuf_t *t = g.conns[i].tx_head, *n; t; t = n) {
            n = t->next;
            free(t);
        }
    }
    free(g.conns);
    for (int k = 0; k < g.o.n_mix; k++) free(g.o.mix[k].tmpl);
    free(g.clip_a), free(g.clip_b), free(g.backlog_t), free(g.motion);
    return g.exit_code;
}
