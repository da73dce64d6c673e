/* clients/mdc-load/requests.c - synthetic motion, request templates, sending (load.h). */
#include "clip.h"
#include "load.h"

/* ------------------------------------------------------------------ synthetic motion */

/* A standing skeleton (metres, +Y up, facing +Z, +X its left) walking forward: legs and
 * arms swing in antiphase, the pelvis bobs twice per gait cycle. Good enough to exercise
 * the model and the IMU path; documented as synthetic in docs/CLIENTS.md. */
static void synth_pose(float *out, double t, double speed) {
    static const float rest[17][3] = {{0, 0.92f, 0},      {-0.12f, 0.92f, 0},    {-0.12f, 0.50f, 0},
                                      {-0.12f, 0.08f, 0}, {0.12f, 0.92f, 0},     {0.12f, 0.50f, 0},
                                      {0.12f, 0.08f, 0},  {0, 1.15f, 0},         {0, 1.40f, 0},
                                      {0, 1.52f, 0.04f},  {0, 1.66f, 0.02f},     {0.17f, 1.38f, 0},
                                      {0.19f, 1.12f, 0},  {0.21f, 0.88f, 0.02f}, {-0.17f, 1.38f, 0},
                                      {-0.19f, 1.12f, 0}, {-0.21f, 0.88f, 0.02f}};
    double ph = 2 * M_PI * 0.9 * t;
    double sw = 0.22 * sin(ph), bob = 0.02 * cos(2 * ph);
    for (int j = 0; j < 17; j++) {
        out[j * 3 + 0] = rest[j][0];
        out[j * 3 + 1] = rest[j][1] + (float) bob;
        out[j * 3 + 2] = rest[j][2] + (float) (speed * t);
    }
    /* right leg forward when sw > 0, left leg back; knees lift on the forward swing */
    out[2 * 3 + 2] += (float) (0.5 * sw), out[3 * 3 + 2] += (float) sw;
    out[5 * 3 + 2] -= (float) (0.5 * sw), out[6 * 3 + 2] -= (float) sw;
    out[3 * 3 + 1] += (float) (sw > 0 ? 0.08 * sw : 0),
        out[6 * 3 + 1] += (float) (sw < 0 ? -0.08 * sw : 0);
    /* arms in antiphase with the legs */
    out[12 * 3 + 2] += (float) (0.3 * sw), out[13 * 3 + 2] += (float) (0.6 * sw);
    out[15 * 3 + 2] -= (float) (0.3 * sw), out[16 * 3 + 2] -= (float) (0.6 * sw);
}

float *synth_clip(int n, double t0, double rate, double speed) {
    float *f = malloc(sizeof(float) * 51 * (size_t) (n > 0 ? n : 1));
    if (!f) return NULL;
    for (int i = 0; i < n; i++) synth_pose(f + (size_t) i * 51, t0 + i / rate, speed);
    return f;
}

/* ------------------------------------------------------------------ request templates */


/* Builds the two context clips at the model rate and one encoded template per mix entry. */
int build_templates(void) {
    const mdc_proto_hello_reply_t *h = &g.hello;
    double rate = h->rate > 0 ? h->rate : 50;
    int his = h->model.his > 0 ? h->model.his : 1, fut = h->model.fut > 0 ? h->model.fut : 1;
    int fit = h->model.window - h->model.his - h->model.fut;
    if (fit < 1) fit = 1;
    if (g.o.from) {
        mdc_motion_t *a = NULL, *b = NULL;
        if (mdcc_read_clip_or_say("mdc-load", g.o.from, rate, &a) < 0) return -1;
        if (mdcc_read_clip_or_say("mdc-load", g.o.to, rate, &b) < 0) {
            mdc_motion_free(a);
            return -1;
        }
        g.na = a->n_frames < his ? a->n_frames : his;
        g.nb = b->n_frames < fut ? b->n_frames : fut;
        g.clip_a = malloc(sizeof(float) * 51 * (size_t) g.na);
        g.clip_b = malloc(sizeof(float) * 51 * (size_t) g.nb);
        if (g.clip_a && g.clip_b) {
            memcpy(g.clip_a, a->pos + (size_t) (a->n_frames - g.na) * 51,
                   sizeof(float) * 51 * (size_t) g.na);
            memcpy(g.clip_b, b->pos, sizeof(float) * 51 * (size_t) g.nb);
        }
        mdc_motion_free(a);
        mdc_motion_free(b);
    } else {
        g.na = his;
        g.nb = fut;
    }
    /* The model's own motion: A's context from the start of its generated frames, B's from
     * their end (both inside what the model made). */
    if (g.motion_state == 2) {
        int gf = g.motion_first, gn = g.motion_gap;
        g.na = his < gn ? his : gn;
        g.nb = fut < gn ? fut : gn;
        g.clip_a = malloc(sizeof(float) * 51 * (size_t) g.na);
        g.clip_b = malloc(sizeof(float) * 51 * (size_t) g.nb);
        if (!g.clip_a || !g.clip_b) return -1;
        memcpy(g.clip_a, g.motion + (size_t) gf * 51, sizeof(float) * 51 * (size_t) g.na);
        memcpy(g.clip_b, g.motion + (size_t) (gf + gn - g.nb) * 51,
               sizeof(float) * 51 * (size_t) g.nb);
    }
    for (int k = 0; k < g.o.n_mix; k++) {
        mix_entry_t *e = &g.o.mix[k];
        if (e->gap <= 0) e->gap = fit < 30 ? fit : 30;
        if (!g.o.from && g.motion_state != 2) { /* B continues the walk after the gap */
            free(g.clip_a), free(g.clip_b);
            g.clip_a = synth_clip(g.na, 0.0, rate, 1.2);
            g.clip_b = synth_clip(g.nb, (g.na + e->gap) / rate, rate, 1.2);
        }
        if (!g.clip_a || !g.clip_b) return -1;
        mdc_proto_request_t r = mdc_proto_request_defaults(&h->limits);
        mdc_proto_clip_t clips[2];
        memset(clips, 0, sizeof clips);
        clips[0].n_frames = clips[0].trim_count = g.na;
        clips[0].frames = g.clip_a;
        clips[0].rate = rate;
        clips[1].n_frames = clips[1].trim_count = g.nb;
        clips[1].frames = g.clip_b;
        clips[1].rate = rate;
        int gap = e->gap;
        r.n_clips = 2;
        r.clips = clips;
        r.n_gaps = 1;
        r.gaps = &gap;
        r.samples = e->samples;
        r.steps = e->steps;
        r.encoding = e->binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
        r.chunk = e->chunk;
        if (e->early_steps > 0 || e->early_steps < 0) {
            /* "on": the defaults the protocol gives "early": true */
            if (e->early_steps < 0)
                mdc_proto_early_defaults(r.steps, gap, &r.early_steps, &r.early_frames);
            else
                r.early_steps = e->early_steps, r.early_frames = e->early_frames;
        }
        mdc_proto_imu_spec_t specs[MAX_SENSORS];
        for (int i = 0; i < e->n_sensors; i++) {
            specs[i] = mdc_proto_imu_spec_defaults(mdc_proto_joint_index(e->sensors[i]));
            if (e->preset[0]) snprintf(specs[i].preset, sizeof specs[i].preset, "%s", e->preset);
            specs[i].rate = e->imu_rate;
        }
        r.n_imu = e->n_sensors;
        r.imu = e->n_sensors ? specs : NULL;
        char placeholder[ID_LEN + 1];
        memset(placeholder, 'x', ID_LEN);
        placeholder[ID_LEN] = 0;
        mdc_proto_buf_t b;
        mdc_proto_buf_init(&b, 0);
        int rc = mdc_proto_encode_request(&b, MDC_PROTO_T_COMPLETE, placeholder, &r);
        if (rc < 0) {
            fprintf(stderr, "mdc-load: cannot encode mix entry %d: %s\n", k,
                    mdc_proto_code_name(rc));
            mdc_proto_buf_free(&b);
            return -1;
        }
        char needle[ID_LEN + 8];
        snprintf(needle, sizeof needle, "\"%s\"", placeholder);
        char *at = strstr(b.data, needle);
        if (!at) {
            fprintf(stderr, "mdc-load: internal: id placeholder not found in the template\n");
            mdc_proto_buf_free(&b);
            return -1;
        }
        e->id_off = (size_t) (at + 1 - b.data);
        e->tmpl_len = b.len;
        e->tmpl = malloc(b.len + 1);
        if (!e->tmpl) return -1;
        memcpy(e->tmpl, b.data, b.len + 1);
        mdc_proto_buf_free(&b);
    }
    return 0;
}

/* ------------------------------------------------------------------ sending */

void conn_queue(conn_t *c, const char *data, size_t len) {
    txbuf_t *t = malloc(sizeof *t + LWS_PRE + len + 1);
    if (!t) return;
    t->next = NULL;
    t->len = len;
    memcpy(t->data + LWS_PRE, data, len);
    if (c->tx_tail)
        c->tx_tail->next = t;
    else
        c->tx_head = t;
    c->tx_tail = t;
    if (c->wsi) lws_callback_on_writable(c->wsi);
}

static int pick_mix(void) {
    if (g.o.n_mix == 1) return 0;
    double u = rng_unit() * g.mix_total, acc = 0;
    for (int k = 0; k < g.o.n_mix; k++) {
        acc += g.o.mix[k].weight;
        if (u <= acc) return k;
    }
    return g.o.n_mix - 1;
}

static void send_on(conn_t *c, double t_sched) {
    req_t *r = NULL;
    for (int i = 0; i < g.o.depth; i++)
        if (!c->reqs[i].used) {
            r = &c->reqs[i];
            break;
        }
    if (!r) return;
    memset(r, 0, sizeof *r);
    r->used = 1;
    r->mix = pick_mix();
    snprintf(r->id, sizeof r->id, "%06u-%09u", (unsigned) c->idx % 1000000u,
             (unsigned) c->seq++ % 1000000000u);
    r->t_sched = t_sched;
    r->t_sent = now_s();
    mix_entry_t *e = &g.o.mix[r->mix];
    txbuf_t *t = malloc(sizeof *t + LWS_PRE + e->tmpl_len + 1);
    if (!t) return;
    t->next = NULL;
    t->len = e->tmpl_len;
    memcpy(t->data + LWS_PRE, e->tmpl, e->tmpl_len);
    memcpy(t->data + LWS_PRE + e->id_off, r->id, ID_LEN);
    if (c->tx_tail)
        c->tx_tail->next = t;
    else
        c->tx_head = t;
    c->tx_tail = t;
    if (c->wsi) lws_callback_on_writable(c->wsi);
    c->n_inflight++;
    g.st.sent++;
    if (g.o.open_loop) {
        double lag = r->t_sent - t_sched;
        mdc_hist_add(&g.st.send_lag, (uint64_t) (lag > 0 ? lag * 1e6 : 0));
    }
}

int may_issue(void) {
    if (g.stopping_send || !g.started) return 0;
    if (g.o.requests > 0 && g.issued >= g.o.requests) return 0;
    if (g.o.duration > 0 && now_s() - g.t0 >= g.o.duration) return 0;
    return 1;
}

static conn_t *free_conn(void) {
    for (int k = 0; k < g.o.connections; k++) {
        conn_t *c = &g.conns[(g.rr + k) % g.o.connections];
        if (c->got_hello && !c->closed && c->n_inflight < g.o.depth) {
            g.rr = (g.rr + k + 1) % g.o.connections;
            return c;
        }
    }
    return NULL;
}

static void backlog_push(double t) {
    if (g.backlog_head + g.backlog >= g.backlog_cap) {
        if (g.backlog_head > 0) {
            memmove(g.backlog_t, g.backlog_t + g.backlog_head, sizeof(double) * (size_t) g.backlog);
            g.backlog_head = 0;
        }
        if (g.backlog >= g.backlog_cap) {
            long long cap = g.backlog_cap ? g.backlog_cap * 2 : 1024;
            double *p = realloc(g.backlog_t, sizeof(double) * (size_t) cap);
            if (!p) return;
            g.backlog_t = p;
            g.backlog_cap = cap;
        }
    }
    g.backlog_t[g.backlog_head + g.backlog++] = t;
    g.st.backlog_events++;
    if (g.backlog > g.st.backlog_max) g.st.backlog_max = g.backlog;
}

void issue(double t_sched) {
    g.issued++;
    conn_t *c = free_conn();
    if (c)
        send_on(c, t_sched);
    else
        backlog_push(t_sched);
}


/* A slot on c became free: the backlog goes first (open loop), else a new request. */
void refill(conn_t *c) {
    if (c->closed) return;
    while (c->n_inflight < g.o.depth) {
        if (g.backlog > 0) {
            double t = g.backlog_t[g.backlog_head++];
            g.backlog--;
            send_on(c, t);
        } else if (!g.o.open_loop && may_issue()) {
            g.issued++;
            send_on(c, now_s());
        } else {
            break;
        }
    }
}
