/* clients/mdc-load/report.c - the report and the checker self-test (load.h). */
#include "load.h"

/* ------------------------------------------------------------------ the report */

static const double QS[] = {0.5, 0.9, 0.99, 0.999};
static const char *const QN[] = {"p50", "p90", "p99", "p99_9"};

static void print_row(FILE *f, const char *name, const mdc_hist_t *h) {
    fprintf(f, "  %-12s", name);
    if (!h->count) {
        fprintf(f, "  (no samples)\n");
        return;
    }
    for (int i = 0; i < 4; i++) fprintf(f, " %9.2f", mdc_hist_quantile(h, QS[i]) / 1e3);
    fprintf(f, " %9.2f %9.2f %7llu\n", h->max / 1e3, mdc_hist_mean(h) / 1e3,
            (unsigned long long) h->count);
}

static cJSON *hist_json(const mdc_hist_t *h) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "count", (double) h->count);
    for (int i = 0; i < 4; i++)
        cJSON_AddNumberToObject(o, QN[i], h->count ? mdc_hist_quantile(h, QS[i]) / 1e3 : 0);
    cJSON_AddNumberToObject(o, "max", h->count ? h->max / 1e3 : 0);
    cJSON_AddNumberToObject(o, "min", h->count ? h->min / 1e3 : 0);
    cJSON_AddNumberToObject(o, "mean", mdc_hist_mean(h) / 1e3);
    return o;
}

static const char *slot_name(int slot) {
    return slot == MDC_PROTO_CODE_COUNT ? "client_timeout" : mdc_proto_code_name(-slot);
}

void report(void) {
    double t_end = g.t_last_done > g.t0 ? g.t_last_done : now_s();
    double wall = now_s() - g.t0, span = t_end - g.t0;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double cpu = (double) (ru.ru_utime.tv_sec - g.ru0.ru_utime.tv_sec) +
                 (double) (ru.ru_utime.tv_usec - g.ru0.ru_utime.tv_usec) * 1e-6 +
                 (double) (ru.ru_stime.tv_sec - g.ru0.ru_stime.tv_sec) +
                 (double) (ru.ru_stime.tv_usec - g.ru0.ru_stime.tv_usec) * 1e-6;
    double cpu_frac = wall > 0 ? cpu / wall : 0;
    stats_t *s = &g.st;
    double rps = span > 0 ? s->ok / span : 0, fps = span > 0 ? s->frames / span : 0;
    double lag99 = mdc_hist_quantile(&s->loop_lag, 0.99) / 1e3;
    double send99 = mdc_hist_quantile(&s->send_lag, 0.99) / 1e3;
    long long ended = s->ok + s->errors + s->violations + s->lost + s->unaccepted;
    double err_rate = ended ? (double) (s->errors + s->lost) / (double) ended : 0;

    /* Was the client the bottleneck? */
    char warn[4][160];
    int nw = 0;
    if (cpu_frac > 0.8)
        snprintf(warn[nw++], sizeof warn[0],
                 "the client used %.0f%% of a core: it may be the "
                 "bottleneck (fewer connections, binary encoding, or several mdc-load processes)",
                 cpu_frac * 100);
    if (lag99 > 20)
        snprintf(warn[nw++], sizeof warn[0],
                 "the client's event loop lagged %.1f ms (p99): its "
                 "latencies include its own delays",
                 lag99);
    if (g.o.open_loop && send99 > 10)
        snprintf(warn[nw++], sizeof warn[0],
                 "arrivals were sent %.1f ms late (p99): the client "
                 "could not keep the target rate",
                 send99);
    if (s->backlog_events)
        snprintf(warn[nw++], sizeof warn[0],
                 "%lld arrivals found every connection at --depth "
                 "(max backlog %lld): add connections or depth, or lower --rate",
                 s->backlog_events, s->backlog_max);
    if (!g.o.quiet || !g.o.json_out) {
        FILE *f = stdout;
        fprintf(f, "mdc-load: %d connections to %s:%d, %s", g.n_hello, g.o.host, g.o.port,
                g.o.open_loop ? "open loop" : "closed loop");
        if (g.o.open_loop)
            fprintf(f, " at %.1f req/s (Poisson)", g.o.rate);
        else
            fprintf(f, ", depth %d", g.o.depth);
        fprintf(f,
                "\n  requests    %lld sent, %lld ok, %lld errors, %lld violations, %lld lost "
                "(%lld timed out)\n",
                s->sent, s->ok, s->errors, s->violations, s->lost, s->timeouts);
        if (s->unaccepted || s->unsent)
            fprintf(f,
                    "              %lld never accepted (the connection closed or the run stopped "
                    "before the server took them; not lost), %lld never sent\n",
                    s->unaccepted, s->unsent);
        fprintf(f,
                "  throughput  %.2f req/s, %.0f frames/s, %.0f IMU rows/s over %.2f s; %.1f "
                "MB received\n",
                rps, fps, span > 0 ? s->imu_rows / span : 0, span, s->bytes_rx / 1e6);
        if (s->batch_mean_n)
            fprintf(f, "  batching    mean batch size %.2f (server-reported)\n",
                    s->batch_mean_sum / (double) s->batch_mean_n);
        fprintf(f, "  latency ms        p50       p90       p99     p99.9       max      mean   "
                   "count\n");
        print_row(f, "queue wait", &s->queue);
        print_row(f, "first frame", &s->first);
        print_row(f, "total", &s->total);
        if (s->errors) {
            fprintf(f, "  errors by code:");
            for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
                if (s->err_by_code[i]) fprintf(f, " %s %lld", slot_name(i), s->err_by_code[i]);
            fputc('\n', f);
            for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
                if (s->err_by_code[i] && g.error_sample[i][0])
                    fprintf(f, "    %s: %s\n", slot_name(i), g.error_sample[i]);
        }
        if (s->violations) fprintf(f, "  first violation: %s\n", g.violation_sample);
        fprintf(f, "  client      cpu %.0f%% of a core, loop lag p99 %.2f ms", cpu_frac * 100,
                lag99);
        if (g.o.open_loop) fprintf(f, ", send lag p99 %.2f ms", send99);
        fputc('\n', f);
        for (int i = 0; i < nw; i++) fprintf(f, "  WARNING: %s\n", warn[i]);
    }
    if (g.o.json_out) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "tool", CLIENT_NAME);
        char srv[300];
        snprintf(srv, sizeof srv, "%s:%d", g.o.host, g.o.port);
        cJSON_AddStringToObject(o, "server", srv);
        cJSON_AddStringToObject(o, "server_version", g.hello.server);
        cJSON *mo = cJSON_AddObjectToObject(o, "model");
        cJSON_AddStringToObject(mo, "name", g.hello.model.name);
        cJSON_AddNumberToObject(mo, "window", g.hello.model.window);
        cJSON_AddNumberToObject(mo, "features", g.hello.model.features);
        cJSON_AddNumberToObject(mo, "params", (double) g.hello.model.params);
        cJSON_AddNumberToObject(mo, "rate", g.hello.rate);
        cJSON *lo = cJSON_AddObjectToObject(o, "load");
        cJSON_AddStringToObject(lo, "mode", g.o.open_loop ? "open" : "closed");
        cJSON_AddNumberToObject(lo, "connections", g.o.connections);
        cJSON_AddNumberToObject(lo, "connections_up", g.n_hello);
        cJSON_AddNumberToObject(lo, "depth", g.o.depth);
        if (g.o.open_loop) cJSON_AddNumberToObject(lo, "rate", g.o.rate);
        cJSON_AddNumberToObject(lo, "requests", g.o.requests);
        cJSON_AddNumberToObject(lo, "duration_s", g.o.duration);
        cJSON_AddNumberToObject(lo, "warmup", g.o.warmup);
        cJSON *mix = cJSON_AddArrayToObject(lo, "mix");
        for (int k = 0; k < g.o.n_mix; k++) {
            const mix_entry_t *e = &g.o.mix[k];
            cJSON *x = cJSON_CreateObject();
            cJSON_AddNumberToObject(x, "weight", e->weight);
            cJSON_AddNumberToObject(x, "gap", e->gap);
            cJSON_AddNumberToObject(x, "steps", e->steps);
            cJSON_AddNumberToObject(x, "samples", e->samples);
            cJSON_AddNumberToObject(x, "sensors", e->n_sensors);
            cJSON_AddStringToObject(x, "encoding", e->binary ? "binary" : "json");
            cJSON_AddItemToArray(mix, x);
        }
        cJSON *rq = cJSON_AddObjectToObject(o, "requests");
        cJSON_AddNumberToObject(rq, "sent", (double) s->sent);
        cJSON_AddNumberToObject(rq, "ok", (double) s->ok);
        cJSON_AddNumberToObject(rq, "errors", (double) s->errors);
        cJSON_AddNumberToObject(rq, "violations", (double) s->violations);
        cJSON_AddNumberToObject(rq, "lost", (double) s->lost);
        cJSON_AddNumberToObject(rq, "never_accepted", (double) s->unaccepted);
        cJSON_AddNumberToObject(rq, "never_sent", (double) s->unsent);
        cJSON_AddNumberToObject(rq, "timeouts", (double) s->timeouts);
        cJSON_AddNumberToObject(rq, "stray_messages", (double) s->stray);
        cJSON *ec = cJSON_AddObjectToObject(o, "errors_by_code");
        for (int i = 0; i <= MDC_PROTO_CODE_COUNT; i++)
            if (s->err_by_code[i])
                cJSON_AddNumberToObject(ec, slot_name(i), (double) s->err_by_code[i]);
        if (s->violations) cJSON_AddStringToObject(o, "first_violation", g.violation_sample);
        cJSON *tp = cJSON_AddObjectToObject(o, "throughput");
        cJSON_AddNumberToObject(tp, "requests_per_s", rps);
        cJSON_AddNumberToObject(tp, "frames_per_s", fps);
        cJSON_AddNumberToObject(tp, "imu_rows_per_s", span > 0 ? s->imu_rows / span : 0);
        cJSON_AddNumberToObject(tp, "seconds", span);
        cJSON_AddNumberToObject(tp, "bytes_received", (double) s->bytes_rx);
        cJSON_AddNumberToObject(tp, "batch_mean",
                                s->batch_mean_n ? s->batch_mean_sum / (double) s->batch_mean_n : 0);
        cJSON *la = cJSON_AddObjectToObject(o, "latency_ms");
        cJSON_AddItemToObject(la, "queue_wait", hist_json(&s->queue));
        cJSON_AddItemToObject(la, "first_frame", hist_json(&s->first));
        cJSON_AddItemToObject(la, "total", hist_json(&s->total));
        cJSON *cl = cJSON_AddObjectToObject(o, "client");
        cJSON_AddNumberToObject(cl, "cpu_fraction", cpu_frac);
        cJSON_AddItemToObject(cl, "loop_lag_ms", hist_json(&s->loop_lag));
        if (g.o.open_loop) cJSON_AddItemToObject(cl, "send_lag_ms", hist_json(&s->send_lag));
        cJSON_AddNumberToObject(cl, "backlog_events", (double) s->backlog_events);
        cJSON_AddNumberToObject(cl, "backlog_max", (double) s->backlog_max);
        cJSON_AddBoolToObject(cl, "bottleneck", nw > 0);
        cJSON *wa = cJSON_AddArrayToObject(cl, "warnings");
        for (int i = 0; i < nw; i++) cJSON_AddItemToArray(wa, cJSON_CreateString(warn[i]));
        char *txt = cJSON_Print(o);
        cJSON_Delete(o);
        if (txt) {
            FILE *f = strcmp(g.o.json_out, "-") == 0 ? stdout : fopen(g.o.json_out, "w");
            if (!f) {
                fprintf(stderr, "mdc-load: cannot write %s: %s\n", g.o.json_out, strerror(errno));
                g.exit_code = EX_LOCAL;
            } else {
                fprintf(f, "%s\n", txt);
                if (f != stdout) fclose(f);
            }
            free(txt);
        }
    }
    if (g.exit_code == EX_OK &&
        (s->violations || s->lost || err_rate > g.o.max_error_rate || s->ok == 0))
        g.exit_code = EX_FAIL;
}

/* ------------------------------------------------------------------ checker self-test */

/* Feeds hand-made server replies (encoded with proto's server encoders, so they are valid
 * protocol) through the same on_text/on_binary path a real run uses, and checks that the
 * checker accepts a correct stream and flags each kind of broken one. Returns failures. */
int checker_self_test(void) {
    static mix_entry_t mix;
    memset(&mix, 0, sizeof mix);
    mix.weight = 1, mix.samples = 1, mix.n_sensors = 1, mix.steps = 1;
    g.o.mix[0] = mix;
    g.o.n_mix = 1;
    g.o.depth = 2;
    g.o.connections = 1;
    conn_t c;
    memset(&c, 0, sizeof c);
    req_t slots[2];
    c.reqs = slots;
    c.got_hello = 1;
    float frames[4 * 51], imu[4 * 6];
    for (int i = 0; i < 4 * 51; i++) frames[i] = (float) i * 0.01f;
    for (int i = 0; i < 4 * 6; i++) imu[i] = 9.8f;
    int layout[3] = {1, 2, 1};
    /* op codes of a scenario: A accepted, F first count (frames), B first count (binary
     * frames), I first count (imu), D frames frames_sent imu_sent (done), E (error busy) */
    static const struct {
        const char *name, *ops;
        int ok, errors, violations;
    } cases[] = {
        {"a correct stream", "A F0,2 B2,2 I0,4 D4,4,4", 1, 0, 0},
        {"a correct stream, refused", "A E", 0, 1, 0},
        {"frames with a hole", "A F0,2 F3,1 I0,4 D4,4,4", 0, 0, 2},
        {"frames before accepted", "F0,2 A F0,4 I0,4 D4,4,4", 1, 0, 1},
        {"done before every frame arrived", "A F0,2 I0,4 D4,2,4", 0, 0, 1},
        {"done's counters disagree with what arrived", "A F0,4 I0,4 D4,5,4", 0, 0, 1},
        {"no IMU rows for a wanted sensor", "A F0,4 D4,4,0", 0, 0, 1},
        {"a second terminal message", "A F0,4 I0,4 D4,4,4 D4,4,4", 1, 0, 1},
        {"more frames than promised", "A F0,4 F4,1 I0,4 D4,4,4", 1, 0, 1},
    };
    int failures = 0;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        memset(&g.st, 0, sizeof g.st);
        mdc_hist_init(&g.st.queue), mdc_hist_init(&g.st.first), mdc_hist_init(&g.st.total);
        memset(slots, 0, sizeof slots);
        c.n_inflight = 1;
        slots[0].used = 1;
        snprintf(slots[0].id, sizeof slots[0].id, "000000-000000001");
        slots[0].t_sent = now_s();
        g.violation_sample[0] = 0;
        char ops[128];
        snprintf(ops, sizeof ops, "%s", cases[k].ops);
        for (char *t = strtok(ops, " "); t; t = strtok(NULL, " ")) {
            mdc_proto_buf_t b;
            mdc_proto_buf_init(&b, 0);
            int a1 = 0, a2 = 0, a3 = 0, binary = 0;
            sscanf(t + 1, "%d,%d,%d", &a1, &a2, &a3);
            if (t[0] == 'A') {
                mdc_proto_accepted_t m = {"000000-000000001", 7, 0, 1, 4, 50};
                mdc_proto_encode_accepted(&b, &m);
            } else if (t[0] == 'F' || t[0] == 'B') {
                mdc_proto_frames_t m = {.id = "000000-000000001",
                                        .handle = 7,
                                        .sample = 0,
                                        .first = a1,
                                        .count = a2,
                                        .rate = 50,
                                        .data = frames};
                if (t[0] == 'B')
                    mdc_proto_encode_frames_bin(&b, &m), binary = 1;
                else
                    mdc_proto_encode_frames(&b, &m);
            } else if (t[0] == 'I') {
                mdc_proto_imu_chunk_t m = {
                    "000000-000000001", 7, 0, 0, "l_wrist", a1, a2, 6, 50, imu};
                mdc_proto_encode_imu(&b, &m);
            } else if (t[0] == 'D') {
                mdc_proto_done_t m;
                memset(&m, 0, sizeof m);
                snprintf(m.id, sizeof m.id, "000000-000000001");
                m.handle = 7, m.samples = 1, m.frames = a1, m.rate = 50, m.n_layout = 3;
                m.layout = layout, m.frames_sent = a2, m.imu_sent = a3, m.steps = 1;
                m.total_ms = 1;
                mdc_proto_encode_done(&b, &m);
            } else if (t[0] == 'E') {
                mdc_proto_err_t e;
                mdc_proto_err_set(&e, MDC_PROTO_EBUSY, "000000-000000001", "queue full");
                mdc_proto_encode_error(&b, &e);
            }
            if (b.len) {
                if (binary)
                    on_binary(&c, b.data, b.len);
                else
                    on_text(&c, b.data, b.len);
            }
            mdc_proto_buf_free(&b);
        }
        int pass = g.st.ok == cases[k].ok && g.st.errors == cases[k].errors &&
                   (g.st.violations > 0) == (cases[k].violations > 0);
        printf("checker self-test: %-44s ok %lld errors %lld violations %lld  %s%s%s\n",
               cases[k].name, g.st.ok, g.st.errors, g.st.violations, pass ? "ok" : "FAILED",
               g.violation_sample[0] ? "  first: " : "", g.violation_sample);
        failures += !pass;
    }
    return failures;
}
