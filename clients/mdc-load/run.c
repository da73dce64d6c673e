/* clients/mdc-load/run.c - the run: start, arrivals, timers, signals, stop (load.h). */
#include "load.h"

/* ------------------------------------------------------------------ the run */

static void on_arrival(uv_timer_t *t);

/* Called when every connection has either greeted or failed. */
void start_run(void) {
    if (g.started || g.finished) return;
    if (g.n_hello + g.n_failed < g.o.connections) return;
    if (g.n_hello == 0) {
        fprintf(stderr,
                "mdc-load: no connection to %s:%d could be opened (%d failed): is mdcd "
                "running there?\n",
                g.o.host, g.o.port, g.n_failed);
        g.exit_code = EX_DOWN;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
        return;
    }
    if (g.o.motion_model && g.motion_state == 0) {
        /* A standing pose on both sides and the longest gap the window allows: what the
         * model puts in between is its own motion. */
        const mdc_proto_hello_reply_t *h = &g.hello;
        double rate = h->rate > 0 ? h->rate : 50;
        int his = h->model.his > 0 ? h->model.his : 1, fut = h->model.fut > 0 ? h->model.fut : 1;
        int gap = h->model.window - h->model.his - h->model.fut;
        if (gap < 1) gap = 1;
        float *a = synth_clip(his, 0, rate, 0.0), *b = synth_clip(fut, 0, rate, 0.0);
        mdc_proto_request_t r = mdc_proto_request_defaults(&h->limits);
        mdc_proto_clip_t clips[2];
        memset(clips, 0, sizeof clips);
        clips[0].n_frames = clips[0].trim_count = his;
        clips[0].frames = a;
        clips[0].rate = rate;
        clips[1].n_frames = clips[1].trim_count = fut;
        clips[1].frames = b;
        clips[1].rate = rate;
        r.n_clips = 2;
        r.clips = clips;
        r.n_gaps = 1;
        r.gaps = &gap;
        r.steps = g.o.mix[0].steps;
        mdc_proto_buf_t buf;
        mdc_proto_buf_init(&buf, 0);
        conn_t *c = NULL;
        for (int i = 0; i < g.o.connections && !c; i++)
            if (g.conns[i].got_hello && !g.conns[i].closed) c = &g.conns[i];
        if (a && b && c &&
            mdc_proto_encode_request(&buf, MDC_PROTO_T_COMPLETE, MOTION_ID, &r) == 0) {
            conn_queue(c, buf.data, buf.len);
            g.motion_state = 1;
        }
        mdc_proto_buf_free(&buf);
        free(a), free(b);
        if (g.motion_state == 1) return; /* start_run runs again when the motion is in */
        fprintf(stderr, "mdc-load: --motion model: cannot send the sample request\n");
    }
    if (build_templates() < 0) {
        g.exit_code = EX_LOCAL;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
        return;
    }
    if (g.o.open_loop && g.o.depth <= 0)
        g.o.depth = g.hello.limits.max_in_flight > 0 ? g.hello.limits.max_in_flight : 16;
    if (!g.o.quiet) {
        const mix_entry_t *e = &g.o.mix[0];
        fprintf(stderr,
                "mdc-load: %s, model %s (window %d, context %d+%d) at %g Hz; %d of %d "
                "connections up; %s; gap %d, steps %d, samples %d, %d sensors, %s%s\n",
                g.hello.server, g.hello.model.name, g.hello.model.window, g.hello.model.his,
                g.hello.model.fut, g.hello.rate, g.n_hello, g.o.connections,
                g.o.open_loop ? "open loop" : "closed loop", e->gap, e->steps, e->samples,
                e->n_sensors, e->binary ? "binary" : "json",
                g.o.n_mix > 1 ? " (first of the mix)" : "");
    }
    getrusage(RUSAGE_SELF, &g.ru0);
    g.started = 1;
    g.t0 = now_s();
    if (g.o.open_loop) {
        g.next_arrival = g.t0;
        on_arrival(&g.arrival);
    } else {
        for (int i = 0; i < g.o.connections; i++)
            if (g.conns[i].got_hello && !g.conns[i].closed) refill(&g.conns[i]);
    }
    maybe_finish();
}

static void on_arrival(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    while (may_issue() && g.next_arrival <= now) {
        issue(g.next_arrival);
        g.next_arrival += -log(rng_unit()) / g.o.rate;
    }
    if (may_issue()) {
        double wait = (g.next_arrival - now_s()) * 1e3;
        uv_timer_start(&g.arrival, on_arrival, wait > 0 ? (uint64_t) wait : 0, 0);
    } else {
        maybe_finish();
    }
}

void maybe_finish(void) {
    if (g.finished || !g.started) return;
    int inflight = 0, open = 0;
    for (int i = 0; i < g.o.connections; i++) {
        inflight += g.conns[i].n_inflight;
        open += !g.conns[i].closed;
    }
    /* Every connection closed (a server's drain ends with that): nothing more can be sent. */
    int sending_over = !may_issue() || open == 0;
    if (sending_over && !g.t_end_send) g.t_end_send = now_s();
    if (sending_over && inflight == 0 && g.backlog == 0) {
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
    }
}

void on_tick(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    if (!g.started) {
        if (now - g.t0 > 10 + g.o.timeout_s / 4) { /* connections that never resolve */
            fprintf(stderr, "mdc-load: only %d of %d connections greeted within 10 s\n", g.n_hello,
                    g.o.connections);
            for (int i = 0; i < g.o.connections; i++)
                if (!g.conns[i].got_hello && !g.conns[i].closed) {
                    g.conns[i].closed = 1;
                    g.n_failed++;
                }
            start_run();
        }
        return;
    }
    for (int i = 0; i < g.o.connections; i++) {
        conn_t *c = &g.conns[i];
        for (int k = 0; k < g.o.depth && !c->closed; k++) {
            req_t *r = &c->reqs[k];
            if (!r->used || r->timed_out || now - r->t_sent < g.o.timeout_s) continue;
            r->timed_out = 1;
            g.st.timeouts++;
            mdc_proto_buf_t b;
            mdc_proto_buf_init(&b, 0);
            if (mdc_proto_encode_cancel(&b, r->id) == 0) conn_queue(c, b.data, b.len);
            mdc_proto_buf_free(&b);
        }
    }
    /* A request whose cancel is never answered must not hold the run forever. */
    if (g.t_end_send && now - g.t_end_send > g.o.timeout_s + 10) {
        for (int i = 0; i < g.o.connections; i++)
            for (int k = 0; k < g.o.depth; k++)
                if (g.conns[i].reqs[k].used) drop_request(&g.conns[i], &g.conns[i].reqs[k]);
        g.st.unsent += g.backlog;
        g.backlog = 0;
        maybe_finish();
    }
    maybe_finish();
    if (g.o.progress && !g.finished) {
        double el = now - g.t0;
        fprintf(stderr,
                "mdc-load: %.0f s: %lld sent, %lld ok, %lld errors, %lld violations, "
                "%.1f req/s%s\n",
                el, g.st.sent, g.st.ok, g.st.errors, g.st.violations, el > 0 ? g.st.ok / el : 0.0,
                g.backlog ? " (backlog)" : "");
    }
}

void on_lag(uv_timer_t *t) {
    (void) t;
    double now = now_s();
    double lag = now - g.lag_expect;
    mdc_hist_add(&g.st.loop_lag, (uint64_t) (lag > 0 ? lag * 1e6 : 0));
    g.lag_expect = now + 0.05;
}

void on_sigint(uv_signal_t *h, int sig) {
    (void) h, (void) sig;
    if (g.stopping_send) {
        fprintf(stderr, "\nmdc-load: interrupted again, stopping now\n");
        g.st.unsent += g.backlog;
        g.backlog = 0;
        for (int i = 0; i < g.o.connections; i++)
            for (int k = 0; k < g.o.depth; k++)
                if (g.conns[i].reqs[k].used) drop_request(&g.conns[i], &g.conns[i].reqs[k]);
        if (!g.started) g.started = 1;
        maybe_finish();
        return;
    }
    fprintf(stderr, "\nmdc-load: interrupted: no new requests, waiting for those in flight "
                    "(Ctrl-C again to stop now)\n");
    g.stopping_send = 1;
    g.st.unsent += g.backlog;
    g.backlog = 0;
    maybe_finish();
}

static void close_cb(uv_handle_t *h) {
    (void) h;
}


void on_stop(uv_timer_t *t) {
    (void) t;
    if (g.started) report();
    mdcc_ws_stop(&g.ws);
    uv_close((uv_handle_t *) &g.tick, close_cb);
    uv_close((uv_handle_t *) &g.arrival, close_cb);
    uv_close((uv_handle_t *) &g.lagt, close_cb);
    uv_close((uv_handle_t *) &g.sigint, close_cb);
}
