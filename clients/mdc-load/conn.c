/* clients/mdc-load/conn.c - receiving and checking replies, connections, the lws callback
 * (load.h). */
#include "load.h"

/* ------------------------------------------------------------------ receiving */

static req_t *find_id(conn_t *c, const char *id) {
    for (int i = 0; i < g.o.depth; i++)
        if (c->reqs[i].used && strcmp(c->reqs[i].id, id) == 0) return &c->reqs[i];
    return NULL;
}

static req_t *find_handle(conn_t *c, uint32_t h) {
    for (int i = 0; i < g.o.depth; i++)
        if (c->reqs[i].used && c->reqs[i].accepted && c->reqs[i].handle == h) return &c->reqs[i];
    return NULL;
}

static void end_req(conn_t *c, req_t *r) {
    r->used = 0;
    c->n_inflight--;
    g.t_last_done = now_s();
    refill(c);
    maybe_finish();
}

static void take_frames(req_t *r, const mdc_proto_frames_t *f) {
    mix_entry_t *e = &g.o.mix[r->mix];
    if (!r->accepted) {
        violation("%s: frames before accepted", r->id);
        return;
    }
    if (f->sample < 0 || f->sample >= e->samples) {
        violation("%s: frames of sample %d, the request has %d", r->id, f->sample, e->samples);
        return;
    }
    if (f->first != r->next_frame[f->sample] || f->count <= 0 ||
        (r->frames_promised > 0 && f->first + f->count > r->frames_promised)) {
        violation("%s: sample %d frames [%d, %d) out of order (expected first %d of %d)", r->id,
                  f->sample, f->first, f->first + f->count, r->next_frame[f->sample],
                  r->frames_promised);
        return;
    }
    if (!r->t_first) r->t_first = now_s();
    r->next_frame[f->sample] += f->count;
    r->frames_rx += f->count;
}

static void take_imu(req_t *r, const mdc_proto_imu_chunk_t *m) {
    mix_entry_t *e = &g.o.mix[r->mix];
    if (!r->accepted) {
        violation("%s: imu before accepted", r->id);
        return;
    }
    if (m->sample < 0 || m->sample >= e->samples || m->sensor < 0 || m->sensor >= e->n_sensors) {
        violation("%s: imu for sample %d sensor %d (request: %d samples, %d sensors)", r->id,
                  m->sample, m->sensor, e->samples, e->n_sensors);
        return;
    }
    if (m->first != r->imu_rows[m->sample][m->sensor] || m->count <= 0) {
        violation("%s: imu sample %d sensor %d rows [%d, %d) out of order (expected %d)", r->id,
                  m->sample, m->sensor, m->first, m->first + m->count,
                  r->imu_rows[m->sample][m->sensor]);
        return;
    }
    r->imu_rows[m->sample][m->sensor] += m->count;
    r->imu_rx += m->count;
}

static int measured_slot(void) {
    return g.st.ok + g.st.errors >= g.o.warmup;
}

static void on_done(conn_t *c, req_t *r, const mdc_proto_done_t *d) {
    mix_entry_t *e = &g.o.mix[r->mix];
    int bad = 0;
    char why[256] = "";
    if (!r->accepted)
        bad = 1, snprintf(why, sizeof why, "done without accepted");
    else if (d->samples != e->samples)
        bad = 1, snprintf(why, sizeof why, "done.samples %d, asked %d", d->samples, e->samples);
    else if (r->frames_promised > 0 && d->frames != r->frames_promised)
        bad = 1, snprintf(why, sizeof why, "done.frames %d, accepted promised %d", d->frames,
                          r->frames_promised);
    for (int s = 0; !bad && s < e->samples; s++) {
        if (r->next_frame[s] != d->frames)
            bad = 1, snprintf(why, sizeof why, "sample %d: %d frames arrived, done says %d", s,
                              r->next_frame[s], d->frames);
        for (int k = 0; !bad && k < e->n_sensors; k++)
            if (r->imu_rows[s][k] <= 0 || r->imu_rows[s][k] != r->imu_rows[0][k])
                bad = 1, snprintf(why, sizeof why,
                                  "sample %d sensor %d: %d IMU rows (sample 0: "
                                  "%d)",
                                  s, k, r->imu_rows[s][k], r->imu_rows[0][k]);
    }
    if (!bad && (d->frames_sent != r->frames_rx || d->imu_sent != r->imu_rx))
        bad = 1, snprintf(why, sizeof why,
                          "done counts %lld frames / %lld imu rows, %lld / %lld "
                          "arrived",
                          d->frames_sent, d->imu_sent, r->frames_rx, r->imu_rx);
    if (!bad && d->n_layout > 0) {
        int sum = 0;
        for (int i = 0; i < d->n_layout; i++) sum += d->layout[i];
        if (sum != d->frames)
            bad = 1, snprintf(why, sizeof why, "layout sums to %d, frames %d", sum, d->frames);
    }
    if (bad) {
        violation("%s: %s", r->id, why);
    } else if (r->timed_out) {
        g.st.ok++; /* finished after all: late, but correct */
    } else {
        if (measured_slot()) {
            double base = g.o.open_loop ? r->t_sched : r->t_sent, t = now_s();
            mdc_hist_add(&g.st.queue, (uint64_t) (d->queue_ms * 1e3 > 0 ? d->queue_ms * 1e3 : 0));
            mdc_hist_add(&g.st.first, (uint64_t) ((r->t_first - base) * 1e6));
            mdc_hist_add(&g.st.total, (uint64_t) ((t - base) * 1e6));
            g.st.batch_mean_sum += d->batch_mean;
            g.st.batch_mean_n++;
        }
        g.st.ok++;
    }
    g.st.frames += r->frames_rx;
    g.st.imu_rows += r->imu_rx;
    end_req(c, r);
}

static void on_error_msg(conn_t *c, const mdc_proto_err_t *e) {
    req_t *r = e->has_id ? find_id(c, e->id) : NULL;
    if (!r) {
        violation("connection %d: error %s for %s: %s", c->idx, mdc_proto_code_name(e->code),
                  e->has_id ? e->id : "(no id)", e->msg);
        return;
    }
    int slot = r->timed_out && e->code == MDC_PROTO_ECANCELLED ? MDC_PROTO_CODE_COUNT : -e->code;
    if (slot < 0 || slot > MDC_PROTO_CODE_COUNT) slot = -MDC_PROTO_EINTERNAL;
    g.st.err_by_code[slot]++;
    if (!g.error_sample[slot][0])
        snprintf(g.error_sample[slot], sizeof g.error_sample[slot], "%.200s", e->msg);
    g.st.errors++;
    end_req(c, r);
}


/* Messages of the --motion model request; returns 1 when m was one of them. */
static int on_motion_msg(const mdc_proto_smsg_t *m) {
    const char *id = m->type == MDC_PROTO_T_ACCEPTED   ? m->accepted.id
                     : m->type == MDC_PROTO_T_PROGRESS ? m->progress.id
                     : m->type == MDC_PROTO_T_FRAMES   ? m->frames.id
                     : m->type == MDC_PROTO_T_IMU      ? m->imu.id
                     : m->type == MDC_PROTO_T_DONE     ? m->done.id
                     : m->type == MDC_PROTO_T_ERROR    ? m->error.id
                                                       : NULL;
    if (!id || strcmp(id, MOTION_ID) != 0) return 0;
    if (m->type == MDC_PROTO_T_ACCEPTED && m->accepted.frames > 0) {
        g.motion_n = m->accepted.frames;
        g.motion = calloc((size_t) g.motion_n * 51, sizeof(float));
    } else if (m->type == MDC_PROTO_T_FRAMES && m->frames.sample == 0 && g.motion &&
               m->frames.first + m->frames.count <= g.motion_n) {
        memcpy(g.motion + (size_t) m->frames.first * 51, m->frames.data,
               sizeof(float) * 51 * (size_t) m->frames.count);
    } else if (m->type == MDC_PROTO_T_DONE) {
        if (m->done.n_layout == 3 && g.motion && m->done.frames == g.motion_n) {
            g.motion_first = m->done.layout[0];
            g.motion_gap = m->done.layout[1];
            g.motion_state = 2;
            if (!g.o.quiet)
                fprintf(stderr,
                        "mdc-load: the model generated a %d-frame motion for the contexts "
                        "(%.0f ms)\n",
                        g.motion_gap, m->done.total_ms);
            start_run();
        } else {
            fprintf(stderr, "mdc-load: --motion model: the sample's reply was incomplete\n");
            g.exit_code = EX_FAIL;
            g.finished = 1;
            uv_timer_start(&g.stop, on_stop, 0, 0);
        }
    } else if (m->type == MDC_PROTO_T_ERROR) {
        fprintf(stderr, "mdc-load: --motion model: the server refused the sample: %s: %s\n",
                mdc_proto_code_name(m->error.code), m->error.msg);
        g.exit_code = EX_FAIL;
        g.finished = 1;
        uv_timer_start(&g.stop, on_stop, 0, 0);
    }
    return 1;
}

void on_text(conn_t *c, const char *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_parse_server(data, len, NULL, &m, &e) < 0) {
        violation("connection %d: unparseable server message (%s): %.80s", c->idx, e.msg, data);
        return;
    }
    req_t *r = NULL;
    if (g.motion_state == 1 && on_motion_msg(&m)) {
        mdc_proto_smsg_free(&m);
        return;
    }
    switch (m.type) {
    case MDC_PROTO_T_HELLO:
        if (!c->got_hello) {
            c->got_hello = 1;
            if (g.n_hello++ == 0) g.hello = m.hello;
        }
        break;
    case MDC_PROTO_T_ACCEPTED:
        if (!(r = find_id(c, m.accepted.id))) {
            g.st.stray++;
            violation("stray accepted %s", m.accepted.id);
            break;
        }
        if (r->accepted) violation("%s: accepted twice", r->id);
        r->accepted = 1;
        r->handle = m.accepted.handle;
        r->frames_promised = m.accepted.frames;
        break;
    case MDC_PROTO_T_PROGRESS:
        if (!find_id(c, m.progress.id)) {
            g.st.stray++;
            violation("stray progress %s", m.progress.id);
        }
        break;
    case MDC_PROTO_T_FRAMES:
        if (!(r = find_id(c, m.frames.id))) {
            g.st.stray++;
            violation("stray frames %s", m.frames.id);
            break;
        }
        take_frames(r, &m.frames);
        break;
    case MDC_PROTO_T_IMU:
        if (!(r = find_id(c, m.imu.id))) {
            g.st.stray++;
            violation("stray imu %s", m.imu.id);
            break;
        }
        take_imu(r, &m.imu);
        break;
    case MDC_PROTO_T_DONE:
        if (!(r = find_id(c, m.done.id))) {
            g.st.stray++;
            violation("stray done %s (a second terminal message?)", m.done.id);
            break;
        }
        on_done(c, r, &m.done);
        break;
    case MDC_PROTO_T_ERROR:
        on_error_msg(c, &m.error);
        break;
    default:
        break;
    }
    mdc_proto_smsg_free(&m);
}

void on_binary(conn_t *c, const void *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_decode_bin(data, len, NULL, &m, &e) < 0) {
        violation("connection %d: bad binary message: %s", c->idx, e.msg);
        return;
    }
    uint32_t h = m.type == MDC_PROTO_T_FRAMES ? m.frames.handle : m.imu.handle;
    req_t *r = find_handle(c, h);
    if (!r) {
        g.st.stray++;
        violation("connection %d: binary message for unknown handle %u", c->idx, h);
    } else if (m.type == MDC_PROTO_T_FRAMES) {
        take_frames(r, &m.frames);
    } else {
        take_imu(r, &m.imu);
    }
    mdc_proto_smsg_free(&m);
}

/* ------------------------------------------------------------------ connections */

/* A request that can no longer end: lost when the server had accepted it (an accepted request
 * must get a terminal message), else never accepted (the connection closed, or the run
 * stopped, before the server took it: a drain's last moments, not a loss). */
void drop_request(conn_t *c, req_t *r) {
    if (r->accepted) g.st.lost++;
    else g.st.unaccepted++;
    r->used = 0;
    c->n_inflight--;
}

void conn_lost(conn_t *c, const char *why) {
    if (c->closed) return;
    c->closed = 1;
    c->wsi = NULL;
    if (!c->up) {
        c->failed = 1;
        g.n_failed++;
        if (g.n_failed == 1 && !g.o.quiet)
            fprintf(stderr, "mdc-load: connection %d failed: %s\n", c->idx, why);
    } else if (!g.finished) {
        for (int i = 0; i < g.o.depth; i++)
            if (c->reqs[i].used) drop_request(c, &c->reqs[i]);
        if (!g.o.quiet && !g.stopping_send)
            fprintf(stderr, "mdc-load: connection %d closed by the server (%s)\n", c->idx, why);
    }
    for (txbuf_t *t = c->tx_head, *n; t; t = n) {
        n = t->next;
        free(t);
    }
    c->tx_head = c->tx_tail = NULL;
    if (!g.started) start_run();
    maybe_finish();
}

static int callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                    size_t len) {
    conn_t *c = user;
    switch (reason) {
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        if (c) conn_lost(c, in && len ? (const char *) in : "connect failed");
        return 0;
    case LWS_CALLBACK_CLIENT_ESTABLISHED: {
        c->up = 1;
        g.n_up++;
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        if (mdcc_hello(&b, CLIENT_NAME) == 0) conn_queue(c, b.data, b.len);
        mdc_proto_buf_free(&b);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_RECEIVE: {
        g.st.bytes_rx += (long long) len;
        int whole = mdcc_rx_take(&c->rx, wsi, in, len);
        if (whole < 0) return -1;
        if (whole) {
            g.st.msgs_rx++;
            int was_hello = c->got_hello;
            if (lws_frame_is_binary(wsi))
                on_binary(c, c->rx.buf, c->rx.len);
            else
                on_text(c, c->rx.buf, c->rx.len);
            c->rx.len = 0;
            if (!was_hello && c->got_hello && !g.started) start_run();
        }
        return 0;
    }
    case LWS_CALLBACK_CLIENT_WRITEABLE: {
        txbuf_t *t = c->tx_head;
        if (!t) return g.finished ? -1 : 0;
        c->tx_head = t->next;
        if (!c->tx_head) c->tx_tail = NULL;
        int n = lws_write(wsi, (unsigned char *) t->data + LWS_PRE, t->len, LWS_WRITE_TEXT);
        free(t);
        if (n < 0) return -1;
        if (c->tx_head) lws_callback_on_writable(wsi);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_CLOSED:
        if (c) conn_lost(c, "closed");
        return 0;
    default:
        return 0;
    }
}

const struct lws_protocols load_protocols[] = {
    {MDC_PROTO_SUBPROTOCOL, callback, 0, 65536, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0},
};
