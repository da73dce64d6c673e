/*
 * mdc-stream - one transition (or one composition) from a running mdcd, streamed to files.
 *
 *   mdc-stream --from A.bvh --to B.bvh --gap 90 --out T.bvh [--imu-out T_imu.csv
 *              --sensor l_wrist --sensor pelvis:bmi160] [--server 127.0.0.1:8700]
 *   mdc-stream --compose A.bvh B.bvh C.bvh --gaps 30,60 --out SHOW.bvh [--place align]
 *
 * Design: one libwebsockets client connection on a libuv loop this program owns (the
 * daemon's stack, so the client exercises the same code paths a front end would). The flow
 * is a small state machine driven by the server's messages: connect -> hello (learn the
 * model rate, context sizes and limits) -> read both clips AT THE MODEL RATE (BVH resampled
 * at the channel level by core, so bone lengths stay exact) and send only A's tail and B's
 * head that the model uses (keeps the message far below max_message_bytes even for long
 * 120 fps captures) -> accepted -> progress -> frames/imu chunks (checked: in order, no
 * gaps, finite) -> done -> write the files with core's writers. Every message goes through
 * proto/ (encoders and the strict server parser); nothing of the wire format is hand-made,
 * except the optional compose "place" field, which proto's request encoder does not write and
 * which is appended to its output when it is not the default.
 *
 * --compose sends a `compose` instead: every clip whole (at the model rate), one gap per
 * junction, and writes the whole composed sequence (clip, gap, clip, ...) the server streams
 * part by part; the layout is printed from `done`.
 *
 * Failures are classified into exit codes a script can act on (see usage()): the server is
 * down (the TCP connect is probed first so "connection refused" is reported as such, not
 * as an lws handshake error), busy (retry later), refuses the input (the server's code and
 * message are printed), or the request failed for another reason. SIGINT sends `cancel` and
 * waits for the server's `cancelled`; a second SIGINT quits at once.
 */
#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include <libwebsockets.h>
#include <uv.h>

#include "clip.h"
#include "imu.h"
#include "motion.h"
#include "opts.h"
#include "proto.h"
#include "skelmap.h"
#include "wsclient.h"

#define CLIENT_NAME "mdc-stream/0.1"

/* Exit codes (documented in --help and docs/CLIENTS.md). */
enum {
    EX_OK = 0,
    EX_FAILED = 1,   /* the request failed: internal, deadline, cancelled, lost connection */
    EX_USAGE = 2,    /* bad command line */
    EX_LOCAL = 3,    /* an input file cannot be read or an output file cannot be written */
    EX_DOWN = 4,     /* no server: connection refused, unreachable, handshake refused */
    EX_BUSY = 5,     /* the server is busy or draining: retry later */
    EX_REFUSED = 6,  /* the server refused the input (its code and message are printed) */
    EX_PROTOCOL = 7, /* the server's replies broke the protocol, or no reply in time */
};

#define MAX_SENSORS 16
#define MAX_CLIPS   1024 /* core/compose.h MDC_COMPOSE_MAX_CLIPS */

typedef struct opts {
    char host[256];
    int port;
    const char *from, *to, *out, *imu_out;
    int gap, samples, steps, has_seed, binary, context_a, context_b, chunk, quiet, mag;
    uint64_t seed;
    double eta, temperature, deadline_ms, imu_rate, timeout_s;
    int sampler, padding;
    int n_sensors;
    mdc_proto_imu_spec_t sensors[MAX_SENSORS];
    const char *id;
    int n_clips;         /* --compose: clips (0 = a `complete` from --from/--to) */
    const char **clips;  /* (n_clips) paths */
    const char *gaps;    /* --gaps: "N" or "N,M,..." (default: --gap for every junction) */
    int *gap_list;       /* (n_clips - 1) parsed from --gaps or --gap */
    const char *place;   /* --place: align | translate | none (NULL: the server's default) */
} opts_t;

typedef struct txmsg {
    mdc_proto_buf_t b;
    int used;
} txmsg_t;

typedef struct app {
    opts_t o;
    uv_loop_t loop;
    uv_timer_t timer;
    uv_signal_t sigint;
    mdcc_ws_t ws;
    struct lws *wsi;
    int closing;
    int exit_code;
    double t_start, t_sent;

    txmsg_t tx[4]; /* FIFO of pending outgoing messages */
    int tx_head, tx_count;

    mdcc_rx_t rx;

    int got_hello, sent, accepted, cancel_sent, interrupted;
    mdc_proto_hello_reply_t hello;
    uint32_t handle;
    uint64_t seed_used; /* from accepted */
    int out_frames;     /* from accepted */
    double out_rate;
    float **frames;  /* (samples) each (out_frames, 17, 3) */
    int *next_frame; /* per sample */
    float **imu;     /* (samples * n_sensors) each (rows, channels) */
    int *imu_rows, *imu_cap, *imu_channels;
    double *imu_rate;
    int last_pct;
} app_t;

static app_t g;

/* ------------------------------------------------------------------ messages to the user */

static void die_later(int code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void finish(int code);

static void die_later(int code, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "mdc-stream: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    finish(code);
}

static double now_s(void) { return mdcc_now(); }

static void print_options(FILE *f); /* the option rows, from the table below */

static void usage(FILE *f) {
    fprintf(
        f,
        "usage: mdc-stream --from A --to B --gap N --out OUT [options]\n"
        "       mdc-stream --compose A B C ... --gaps N[,M,...] --out OUT [options]\n"
        "\n"
        "Asks a running mdcd for one transition from the end of clip A to the start of clip B\n"
        "and writes A's tail, the generated frames and B's head, plus the virtual IMU readings.\n"
        "With --compose, asks for one sequence of all the clips with every junction generated\n"
        "(clip 0, gap 0, clip 1, ...), streamed part by part, and writes the whole of it.\n"
        "\n");
    print_options(f);
    fprintf(
        f,
        "\n"
        "Progress goes to stderr (a live line on a terminal, every 25%% otherwise).\n"
        "Ctrl-C cancels the request on the server (a second Ctrl-C quits at once).\n"
        "\n"
        "exit codes:\n"
        "  0  success: every output file written\n"
        "  1  the request failed on the server (internal, deadline, cancelled) or the\n"
        "     connection was lost mid-request\n"
        "  2  usage error\n"
        "  3  an input file cannot be read, or an output file cannot be written\n"
        "  4  the server is down: connection refused, host unreachable, or the WebSocket\n"
        "     handshake (subprotocol mdc.v1) refused\n"
        "  5  the server is busy (queue full, per-connection limit) or shutting down:\n"
        "     retry later\n"
        "  6  the server refused the input: its error code and message are printed\n"
        "     (bad_field, out_of_range, too_large, unsupported, ...)\n"
        "  7  protocol violation by the server, or no reply within --timeout\n");
}

/* Exit code for a server error code. */
static int code_exit(int code) {
    switch (code) {
    case MDC_PROTO_EBUSY:
    case MDC_PROTO_ELIMIT:
    case MDC_PROTO_ESHUTDOWN:
        return EX_BUSY;
    case MDC_PROTO_EBAD_JSON:
    case MDC_PROTO_EBAD_TYPE:
    case MDC_PROTO_EBAD_FIELD:
    case MDC_PROTO_EMISSING:
    case MDC_PROTO_ERANGE:
    case MDC_PROTO_ENOT_FINITE:
    case MDC_PROTO_ETOO_LARGE:
    case MDC_PROTO_EUNKNOWN_TYPE:
    case MDC_PROTO_EVERSION:
    case MDC_PROTO_EUNSUPPORTED:
    case MDC_PROTO_EDUP_ID:
        return EX_REFUSED;
    default:
        return EX_FAILED;
    }
}

/* ------------------------------------------------------------------ outgoing queue */

static txmsg_t *tx_push(void) {
    if (g.tx_count == 4) return NULL;
    txmsg_t *t = &g.tx[(g.tx_head + g.tx_count++) % 4];
    mdc_proto_buf_init(&t->b, LWS_PRE);
    t->used = 1;
    return t;
}

static void tx_flush_request(void) {
    if (g.wsi) lws_callback_on_writable(g.wsi);
}

/* ------------------------------------------------------------------ the request */

static int read_clip(const char *path, double rate, mdc_motion_t **out) {
    char why[1200];
    if (mdcc_read_clip(path, rate, out, why, sizeof why) < 0) {
        die_later(EX_LOCAL, "%s", why);
        return -1;
    }
    return 0;
}

/* Reads both clips at the model rate and queues the `complete`: only A's last and B's first
 * context frames travel (what the model conditions on), with the canonical-frame anchor
 * (A's last frame) among them. */
static void send_compose(void);

static void send_request(void) {
    if (g.o.n_clips) {
        send_compose();
        return;
    }
    double rate = g.hello.rate;
    mdc_motion_t *a = NULL, *b = NULL;
    if (read_clip(g.o.from, rate, &a) < 0) return;
    if (read_clip(g.o.to, rate, &b) < 0) {
        mdc_motion_free(a);
        return;
    }
    int need_a = g.o.context_a ? g.o.context_a : g.hello.model.his;
    int need_b = g.o.context_b ? g.o.context_b : g.hello.model.fut;
    if (need_a < 1) need_a = 1;
    if (need_b < 1) need_b = 1;
    int na = a->n_frames < need_a ? a->n_frames : need_a;
    int nb = b->n_frames < need_b ? b->n_frames : need_b;
    mdc_proto_request_t r = mdc_proto_request_defaults(&g.hello.limits);
    mdc_proto_clip_t clips[2];
    memset(clips, 0, sizeof clips);
    clips[0].n_frames = na;
    clips[0].frames = a->pos + (size_t) (a->n_frames - na) * 51;
    clips[0].rate = rate;
    clips[0].trim_count = na;
    clips[1].n_frames = nb;
    clips[1].frames = b->pos;
    clips[1].rate = rate;
    clips[1].trim_count = nb;
    int gap = g.o.gap;
    r.n_clips = 2;
    r.clips = clips;
    r.n_gaps = 1;
    r.gaps = &gap;
    r.samples = g.o.samples;
    if (g.o.steps) r.steps = g.o.steps;
    r.eta = g.o.eta;
    r.temperature = g.o.temperature;
    r.has_seed = g.o.has_seed;
    r.seed = g.o.seed;
    r.sampler = g.o.sampler;
    r.padding = g.o.padding;
    r.context_a = g.o.context_a;
    r.context_b = g.o.context_b;
    r.deadline_ms = g.o.deadline_ms;
    r.encoding = g.o.binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
    r.chunk = g.o.chunk;
    for (int i = 0; i < g.o.n_sensors; i++) {
        g.o.sensors[i].rate = g.o.imu_rate;
        g.o.sensors[i].mag = g.o.mag;
    }
    r.n_imu = g.o.n_sensors;
    r.imu = g.o.n_sensors ? g.o.sensors : NULL;
    txmsg_t *t = tx_push();
    int rc =
        t ? mdc_proto_encode_request(&t->b, MDC_PROTO_T_COMPLETE, g.o.id, &r) : MDC_PROTO_EINTERNAL;
    mdc_motion_free(a);
    mdc_motion_free(b);
    if (rc < 0) {
        die_later(EX_LOCAL,
                  "cannot encode the request (%s): the clips hold values the "
                  "protocol cannot carry",
                  mdc_proto_code_name(rc));
        return;
    }
    if (!g.o.quiet)
        fprintf(stderr, "mdc-stream: sending %d frames of A and %d of B at %g Hz, gap %d\n", na, nb,
                rate, gap);
    g.sent = 1;
    g.t_sent = now_s();
    tx_flush_request();
}


/* Appends ,"place":"..." to the encoded request in b (proto's encoder has no such field). */
static int add_place(mdc_proto_buf_t *b, const char *place) {
    size_t extra = strlen(place) + 12, n = b->len + extra;
    char *alloc = malloc(LWS_PRE + n + 1);
    if (!alloc || b->len < 2 || b->data[b->len - 1] != '}') {
        free(alloc);
        return -1;
    }
    char *d = alloc + LWS_PRE;
    int len = snprintf(d, n + 1, "%.*s,\"place\":\"%s\"}", (int) b->len - 1, b->data, place);
    mdc_proto_buf_free(b);
    b->data = d;
    b->len = (size_t) len;
    b->cap = n + 1;
    b->headroom = LWS_PRE;
    b->failed = 0;
    return 0;
}

/* Reads every clip at the model rate and queues the `compose`: whole clips (every frame of a
 * clip body is in the output), the gaps, the shared options. */
static void send_compose(void) {
    const double rate = g.hello.rate;
    const int n = g.o.n_clips;
    mdc_motion_t **m = calloc((size_t) n, sizeof *m);
    mdc_proto_clip_t *clips = calloc((size_t) n, sizeof *clips);
    int *gaps = calloc((size_t) n, sizeof *gaps);
    if (!m || !clips || !gaps) {
        free(m), free(clips), free(gaps);
        die_later(EX_FAILED, "out of memory");
        return;
    }
    int ok = 1, total = 0;
    for (int k = 0; k < n && ok; k++) {
        if (read_clip(g.o.clips[k], rate, &m[k]) < 0) {
            ok = 0;
            break;
        }
        clips[k].n_frames = m[k]->n_frames;
        clips[k].frames = m[k]->pos;
        clips[k].rate = rate;
        clips[k].trim_count = m[k]->n_frames;
        total += m[k]->n_frames;
    }
    for (int k = 0; ok && k < n - 1; k++) {
        gaps[k] = g.o.gap_list[k];
        total += gaps[k];
    }
    int rc = 0;
    txmsg_t *t = NULL;
    if (ok) {
        mdc_proto_request_t r = mdc_proto_request_defaults(&g.hello.limits);
        r.n_clips = n;
        r.clips = clips;
        r.n_gaps = n - 1;
        r.gaps = gaps;
        r.samples = g.o.samples;
        if (g.o.steps) r.steps = g.o.steps;
        r.eta = g.o.eta;
        r.temperature = g.o.temperature;
        r.has_seed = g.o.has_seed;
        r.seed = g.o.seed;
        r.sampler = g.o.sampler;
        r.padding = g.o.padding;
        r.context_a = g.o.context_a;
        r.context_b = g.o.context_b;
        r.deadline_ms = g.o.deadline_ms;
        r.encoding = g.o.binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
        r.chunk = g.o.chunk;
        for (int i = 0; i < g.o.n_sensors; i++) {
            g.o.sensors[i].rate = g.o.imu_rate;
            g.o.sensors[i].mag = g.o.mag;
        }
        r.n_imu = g.o.n_sensors;
        r.imu = g.o.n_sensors ? g.o.sensors : NULL;
        t = tx_push();
        rc = t ? mdc_proto_encode_request(&t->b, MDC_PROTO_T_COMPOSE, g.o.id, &r)
               : MDC_PROTO_EINTERNAL;
        if (rc == 0 && g.o.place && add_place(&t->b, g.o.place) < 0) rc = MDC_PROTO_EINTERNAL;
        if (rc < 0)
            die_later(EX_LOCAL,
                      "cannot encode the request (%s): the clips hold values the protocol "
                      "cannot carry",
                      mdc_proto_code_name(rc));
        else if (g.hello.limits.max_message_bytes &&
                 t->b.len > g.hello.limits.max_message_bytes)
            die_later(EX_LOCAL,
                      "the compose request is %zu bytes, more than the server's "
                      "max_message_bytes (%zu): use fewer or shorter clips",
                      t->b.len, g.hello.limits.max_message_bytes);
        else {
            if (!g.o.quiet)
                fprintf(stderr,
                        "mdc-stream: sending a compose of %d clips (%d frames with the gaps) at "
                        "%g Hz, %zu bytes\n",
                        n, total, rate, t->b.len);
            g.sent = 1;
            g.t_sent = now_s();
            tx_flush_request();
        }
    }
    for (int k = 0; k < n; k++) mdc_motion_free(m[k]);
    free(m), free(clips), free(gaps);
}

/* ------------------------------------------------------------------ results */

static void sample_path(const char *out, int k, const char *suffix, char *buf, size_t n) {
    const char *dot = strrchr(out, '.');
    const char *slash = strrchr(out, '/');
    if (dot && slash && dot < slash) dot = NULL;
    int stem = dot ? (int) (dot - out) : (int) strlen(out);
    char ks[32] = "";
    if (k > 0) snprintf(ks, sizeof ks, "_s%d", k);
    if (suffix)
        snprintf(buf, n, "%.*s%s%s", stem, out, ks, suffix);
    else
        snprintf(buf, n, "%.*s%s%s", stem, out, ks, dot ? dot : "");
}

static int alloc_results(void) {
    int S = g.o.samples, N = g.o.n_sensors;
    g.frames = calloc((size_t) S, sizeof *g.frames);
    g.next_frame = calloc((size_t) S, sizeof *g.next_frame);
    g.imu = calloc((size_t) (S * N + 1), sizeof *g.imu);
    g.imu_rows = calloc((size_t) (S * N + 1), sizeof(int));
    g.imu_cap = calloc((size_t) (S * N + 1), sizeof(int));
    g.imu_channels = calloc((size_t) (N + 1), sizeof(int));
    g.imu_rate = calloc((size_t) (N + 1), sizeof(double));
    if (!g.frames || !g.next_frame || !g.imu || !g.imu_rows || !g.imu_cap || !g.imu_channels ||
        !g.imu_rate)
        return -1;
    return 0;
}

static void take_frames(const mdc_proto_frames_t *f) {
    if (f->sample < 0 || f->sample >= g.o.samples) {
        die_later(EX_PROTOCOL, "server sent frames of sample %d; the request has %d", f->sample,
                  g.o.samples);
        return;
    }
    int s = f->sample;
    if (f->first != g.next_frame[s] || f->count <= 0 ||
        (g.out_frames > 0 && f->first + f->count > g.out_frames)) {
        die_later(EX_PROTOCOL,
                  "frames out of order: sample %d got [%d, %d), expected first %d "
                  "of %d",
                  s, f->first, f->first + f->count, g.next_frame[s], g.out_frames);
        return;
    }
    int cap = g.out_frames > 0 ? g.out_frames : f->first + f->count;
    if (!g.frames[s] || f->first + f->count > cap) cap = f->first + f->count;
    float *p =
        realloc(g.frames[s], sizeof(float) * 51 * (size_t) (cap > g.next_frame[s] ? cap : 1));
    if (!p) {
        die_later(EX_FAILED, "out of memory");
        return;
    }
    g.frames[s] = p;
    memcpy(p + (size_t) f->first * 51, f->data, sizeof(float) * 51 * (size_t) f->count);
    g.next_frame[s] += f->count;
}

static void take_imu(const mdc_proto_imu_chunk_t *c) {
    int N = g.o.n_sensors;
    if (c->sample < 0 || c->sample >= g.o.samples || c->sensor < 0 || c->sensor >= N) {
        die_later(EX_PROTOCOL,
                  "server sent IMU for sample %d sensor %d (request: %d samples, %d "
                  "sensors)",
                  c->sample, c->sensor, g.o.samples, N);
        return;
    }
    int k = c->sample * N + c->sensor;
    if (c->first != g.imu_rows[k] || c->count <= 0 ||
        (g.imu_channels[c->sensor] && g.imu_channels[c->sensor] != c->channels)) {
        die_later(EX_PROTOCOL,
                  "IMU out of order: sample %d sensor %d got [%d, %d) with %d "
                  "channels, expected first %d",
                  c->sample, c->sensor, c->first, c->first + c->count, c->channels, g.imu_rows[k]);
        return;
    }
    g.imu_channels[c->sensor] = c->channels;
    g.imu_rate[c->sensor] = c->rate;
    int need = c->first + c->count;
    if (need > g.imu_cap[k]) {
        int cap = need * 2;
        float *p = realloc(g.imu[k], sizeof(float) * (size_t) cap * (size_t) c->channels);
        if (!p) {
            die_later(EX_FAILED, "out of memory");
            return;
        }
        g.imu[k] = p;
        g.imu_cap[k] = cap;
    }
    memcpy(g.imu[k] + (size_t) c->first * c->channels, c->data,
           sizeof(float) * (size_t) c->count * (size_t) c->channels);
    g.imu_rows[k] = need;
}

/* Writes one motion file per sample and one IMU CSV per sample (core's writers, the same
 * formats as `mdc complete` and `mdc imu`). */
static int write_results(const mdc_proto_done_t *d) {
    mdc_error_t err = {{0}};
    for (int s = 0; s < g.o.samples; s++) {
        if (g.next_frame[s] != d->frames) {
            die_later(EX_PROTOCOL, "sample %d: %d frames received, done says %d", s,
                      g.next_frame[s], d->frames);
            return -1;
        }
        mdc_motion_t *m = mdc_motion_new(d->frames, MDC_PROTO_JOINTS, d->rate);
        if (!m) {
            die_later(EX_FAILED, "out of memory");
            return -1;
        }
        memcpy(m->pos, g.frames[s], sizeof(float) * 51 * (size_t) d->frames);
        char path[4096];
        sample_path(g.o.out, s, NULL, path, sizeof path);
        int rc = mdc_motion_write(m, path, &err);
        mdc_motion_free(m);
        if (rc < 0) {
            die_later(EX_LOCAL, "%s", err.msg);
            return -1;
        }
        if (!g.o.quiet)
            fprintf(stderr, "mdc-stream: wrote %s (%d frames at %g Hz)\n", path, d->frames,
                    d->rate);
    }
    int N = g.o.n_sensors;
    if (!N) return 0;
    for (int s = 0; s < g.o.samples; s++) {
        int rows = g.imu_rows[s * N];
        for (int i = 1; i < N; i++)
            if (g.imu_rows[s * N + i] != rows || g.imu_rate[i] != g.imu_rate[0] ||
                g.imu_channels[i] != g.imu_channels[0]) {
                die_later(EX_PROTOCOL,
                          "sample %d: sensors differ in rows, rate or channels "
                          "(%d vs %d rows)",
                          s, g.imu_rows[s * N + i], rows);
                return -1;
            }
        if (rows <= 0) {
            die_later(EX_PROTOCOL, "sample %d: no IMU data arrived", s);
            return -1;
        }
        mdc_imu_output_t o;
        memset(&o, 0, sizeof o);
        o.n_sensors = N;
        o.n_samples = rows;
        o.rate = g.imu_rate[0];
        o.magnetometer = g.imu_channels[0] == 9;
        o.seed = g.seed_used;
        o.data = calloc((size_t) N * (size_t) rows * MDC_IMU_CHANNELS, sizeof(float));
        o.names = calloc((size_t) N, sizeof *o.names);
        o.presets = calloc((size_t) N, sizeof *o.presets);
        if (!o.data || !o.names || !o.presets) {
            free(o.data), free(o.names), free(o.presets);
            die_later(EX_FAILED, "out of memory");
            return -1;
        }
        for (int i = 0; i < N; i++) {
            snprintf(o.names[i], MDC_IMU_NAME_MAX, "%s", g.o.sensors[i].name);
            snprintf(o.presets[i], MDC_IMU_NAME_MAX, "%s", g.o.sensors[i].preset);
            int ch = g.imu_channels[i];
            for (int k = 0; k < rows; k++)
                memcpy(mdc_imu_at(&o, i, k), g.imu[s * N + i] + (size_t) k * ch,
                       sizeof(float) * (size_t) ch);
        }
        char path[4096];
        if (g.o.imu_out)
            sample_path(g.o.imu_out, s, NULL, path, sizeof path);
        else
            sample_path(g.o.out, s, "_imu.csv", path, sizeof path);
        int rc = mdc_imu_write_csv(&o, path, &err);
        free(o.data), free(o.names), free(o.presets);
        if (rc < 0) {
            die_later(EX_LOCAL, "%s", err.msg);
            return -1;
        }
        if (!g.o.quiet)
            fprintf(stderr, "mdc-stream: wrote %s (%d sensors, %d rows at %g Hz)\n", path, N, rows,
                    g.imu_rate[0]);
    }
    return 0;
}

/* ------------------------------------------------------------------ server messages */

static void show_progress(int step, int total) {
    if (g.o.quiet || total <= 0) return;
    if (isatty(STDERR_FILENO)) {
        fprintf(stderr, "\rmdc-stream: step %d/%d", step, total);
        if (step >= total) fputc('\n', stderr);
    } else {
        int pct = step * 4 / total;
        if (pct != g.last_pct) fprintf(stderr, "mdc-stream: step %d/%d\n", step, total);
        g.last_pct = pct;
    }
}

static void on_server_error(const mdc_proto_err_t *e) {
    int ours = !e->has_id || strcmp(e->id, g.o.id) == 0;
    if (!ours) return; /* not about our request: nothing else is in flight */
    int code = e->code;
    const char *what = code_exit(code) == EX_BUSY      ? "the server is busy"
                       : code_exit(code) == EX_REFUSED ? "the server refused the request"
                                                       : "the request failed";
    if (code == MDC_PROTO_ECANCELLED) what = "cancelled";
    die_later(code_exit(code), "%s: %s: %s", what, mdc_proto_code_name(code), e->msg);
}

static void on_text(const char *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_parse_server(data, len, &g.hello.limits, &m, &e) < 0) {
        die_later(EX_PROTOCOL, "unreadable server message (%s): %.120s", e.msg, data);
        return;
    }
    switch (m.type) {
    case MDC_PROTO_T_HELLO:
        g.hello = m.hello;
        g.got_hello = 1;
        if (!g.o.quiet)
            fprintf(stderr, "mdc-stream: %s, model %s (F=%d, window %d, context %d+%d) at %g Hz\n",
                    m.hello.server, m.hello.model.name, m.hello.model.features,
                    m.hello.model.window, m.hello.model.his, m.hello.model.fut, m.hello.rate);
        send_request();
        break;
    case MDC_PROTO_T_ACCEPTED:
        if (strcmp(m.accepted.id, g.o.id) != 0) break;
        g.accepted = 1;
        g.handle = m.accepted.handle;
        g.out_frames = m.accepted.frames;
        g.out_rate = m.accepted.rate;
        g.seed_used = m.accepted.seed;
        if (!g.o.quiet)
            fprintf(stderr,
                    "mdc-stream: accepted (queue position %d, seed %llu, %d frames at %g "
                    "Hz)\n",
                    m.accepted.position, (unsigned long long) m.accepted.seed, m.accepted.frames,
                    m.accepted.rate);
        break;
    case MDC_PROTO_T_PROGRESS:
        if (strcmp(m.progress.id, g.o.id) == 0) show_progress(m.progress.step, m.progress.total);
        break;
    case MDC_PROTO_T_FRAMES:
        if (strcmp(m.frames.id, g.o.id) == 0) take_frames(&m.frames);
        break;
    case MDC_PROTO_T_IMU:
        if (strcmp(m.imu.id, g.o.id) == 0) take_imu(&m.imu);
        break;
    case MDC_PROTO_T_DONE:
        if (strcmp(m.done.id, g.o.id) != 0) break;
        if (!g.o.quiet) {
            fprintf(stderr,
                    "mdc-stream: done: %d sample(s) x %d frames; queue %.1f ms, first "
                    "frame %.1f ms, compute %.1f ms, total %.1f ms\n",
                    m.done.samples, m.done.frames, m.done.queue_ms, m.done.first_frame_ms,
                    m.done.compute_ms, m.done.total_ms);
            if (g.o.n_clips && m.done.n_layout > 0) {
                fprintf(stderr, "mdc-stream: layout (clip, gap, clip, ...) ");
                for (int i = 0; i < m.done.n_layout; i++)
                    fprintf(stderr, "%s%d", i ? "," : "", m.done.layout[i]);
                fputc('\n', stderr);
            }
        }
        if (write_results(&m.done) == 0) finish(g.interrupted ? EX_FAILED : EX_OK);
        break;
    case MDC_PROTO_T_ERROR:
        on_server_error(&m.error);
        break;
    default:
        break;
    }
    mdc_proto_smsg_free(&m);
}

static void on_binary(const void *data, size_t len) {
    mdc_proto_smsg_t m;
    mdc_proto_err_t e;
    if (mdc_proto_decode_bin(data, len, NULL, &m, &e) < 0) {
        die_later(EX_PROTOCOL, "bad binary message from the server: %s", e.msg);
        return;
    }
    if (!g.accepted) {
        die_later(EX_PROTOCOL, "binary message before `accepted`");
    } else if (m.type == MDC_PROTO_T_FRAMES && m.frames.handle == g.handle) {
        take_frames(&m.frames);
    } else if (m.type == MDC_PROTO_T_IMU && m.imu.handle == g.handle) {
        take_imu(&m.imu);
    }
    mdc_proto_smsg_free(&m);
}

/* ------------------------------------------------------------------ loop plumbing */

static void close_cb(uv_handle_t *h) {
    (void) h;
}

/* Runs on the loop, outside any lws callback: the first half of lws's two-step teardown
 * (destroy once inside the loop, once more after uv_run returns; docs/ARCHITECTURE.md). */
static void on_stop(uv_timer_t *t) {
    (void) t;
    mdcc_ws_stop(&g.ws);
    uv_close((uv_handle_t *) &g.timer, close_cb);
    uv_close((uv_handle_t *) &g.sigint, close_cb);
}

static uv_timer_t stop_timer;
static int stop_scheduled;

static void finish(int code) {
    if (g.closing) return;
    g.closing = 1;
    g.exit_code = code;
    if (!stop_scheduled) {
        stop_scheduled = 1;
        uv_timer_start(&stop_timer, on_stop, 0, 0);
    }
}

static double last_rx;

static void on_tick(uv_timer_t *t) {
    (void) t;
    if (g.closing) return;
    if (now_s() - last_rx > g.o.timeout_s)
        die_later(EX_PROTOCOL,
                  "no message from the server for %.0f s (%s); giving up "
                  "(--timeout)",
                  g.o.timeout_s,
                  !g.got_hello  ? "waiting for hello"
                  : !g.accepted ? "waiting for accepted"
                                : "waiting for results");
}

static void on_sigint(uv_signal_t *h, int sig) {
    (void) h, (void) sig;
    if (g.accepted && !g.cancel_sent && !g.closing) {
        txmsg_t *t = tx_push();
        if (t && mdc_proto_encode_cancel(&t->b, g.o.id) == 0) {
            g.cancel_sent = 1;
            g.interrupted = 1;
            fprintf(stderr, "\nmdc-stream: cancelling (Ctrl-C again to quit at once)\n");
            tx_flush_request();
            return;
        }
    }
    fprintf(stderr, "\nmdc-stream: interrupted\n");
    finish(130);
}

static int callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                    size_t len) {
    (void) user;
    switch (reason) {
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        g.wsi = NULL;
        if (!g.closing)
            die_later(EX_DOWN, "cannot open a WebSocket (subprotocol %s) to %s:%d: %s",
                      MDC_PROTO_SUBPROTOCOL, g.o.host, g.o.port,
                      in && len ? (const char *) in : "handshake failed");
        return 0;
    case LWS_CALLBACK_CLIENT_ESTABLISHED: {
        last_rx = now_s();
        txmsg_t *t = tx_push();
        if (!t || mdcc_hello(&t->b, CLIENT_NAME) < 0) {
            die_later(EX_FAILED, "out of memory");
            return 0;
        }
        lws_callback_on_writable(wsi);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_RECEIVE: {
        last_rx = now_s();
        int whole = mdcc_rx_take(&g.rx, wsi, in, len);
        if (whole < 0) {
            die_later(EX_FAILED, "out of memory");
            return -1;
        }
        if (whole) {
            if (!g.closing) {
                if (lws_frame_is_binary(wsi))
                    on_binary(g.rx.buf, g.rx.len);
                else
                    on_text(g.rx.buf, g.rx.len);
            }
            g.rx.len = 0;
        }
        return 0;
    }
    case LWS_CALLBACK_CLIENT_WRITEABLE: {
        if (!g.tx_count) return 0;
        txmsg_t *t = &g.tx[g.tx_head];
        int n = lws_write(wsi, (unsigned char *) t->b.data, t->b.len, LWS_WRITE_TEXT);
        mdc_proto_buf_free(&t->b);
        t->used = 0;
        g.tx_head = (g.tx_head + 1) % 4;
        g.tx_count--;
        if (n < 0) {
            die_later(EX_FAILED, "write to the server failed");
            return -1;
        }
        if (g.tx_count) lws_callback_on_writable(wsi);
        return 0;
    }
    case LWS_CALLBACK_CLIENT_CLOSED:
        g.wsi = NULL;
        if (!g.closing)
            die_later(EX_FAILED, "the server closed the connection%s",
                      g.accepted ? " before the request finished" : "");
        return 0;
    default:
        return 0;
    }
}

static const struct lws_protocols protocols[] = {
    {MDC_PROTO_SUBPROTOCOL, callback, 0, 65536, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0},
};

/* A plain TCP connect first, so "nothing listens there" is reported as what it is. */
static int probe(const char *host, int port) {
    char ps[16];
    snprintf(ps, sizeof ps, "%d", port);
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_socktype = SOCK_STREAM;
    int rc = getaddrinfo(host, ps, &hints, &res);
    if (rc != 0) {
        fprintf(stderr, "mdc-stream: cannot resolve %s: %s\n", host, gai_strerror(rc));
        return -1;
    }
    int err = 0;
    for (struct addrinfo *ai = res; ai; ai = ai->ai_next) {
        int fd = socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol);
        if (fd < 0) continue;
        struct timeval tv = {5, 0};
        setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
        if (connect(fd, ai->ai_addr, ai->ai_addrlen) == 0) {
            close(fd);
            freeaddrinfo(res);
            return 0;
        }
        err = errno;
        close(fd);
    }
    freeaddrinfo(res);
    if (err == ECONNREFUSED)
        fprintf(stderr,
                "mdc-stream: connection refused by %s:%d: no mdcd is listening there "
                "(start one: mdcd --model M.safetensors --port %d)\n",
                host, port, port);
    else
        fprintf(stderr, "mdc-stream: cannot connect to %s:%d: %s\n", host, port,
                strerror(err ? err : EHOSTUNREACH));
    return -1;
}

/* ------------------------------------------------------------------ command line */

static int parse_server(const char *s, opts_t *o) {
    return mdcc_parse_server("mdc-stream", s, o->host, sizeof o->host, &o->port);
}

static int parse_sensor(const char *spec, opts_t *o) {
    if (o->n_sensors == MAX_SENSORS) {
        fprintf(stderr, "mdc-stream: --sensor: at most %d sensors\n", MAX_SENSORS);
        return -1;
    }
    char buf[128];
    snprintf(buf, sizeof buf, "%s", spec);
    char *preset = strchr(buf, ':'), *name = NULL;
    if (preset) {
        *preset++ = 0;
        name = strchr(preset, ':');
        if (name) *name++ = 0;
    }
    int j = mdc_proto_joint_index(buf);
    if (j < 0) {
        fprintf(stderr, "mdc-stream: --sensor '%s': unknown joint '%s' (joints:", spec, buf);
        for (int i = 0; i < MDC_PROTO_JOINTS; i++) fprintf(stderr, " %s", mdc_proto_joint_names[i]);
        fprintf(stderr, ")\n");
        return -1;
    }
    mdc_proto_imu_spec_t s = mdc_proto_imu_spec_defaults(j);
    if (preset && *preset) snprintf(s.preset, sizeof s.preset, "%s", preset);
    if (name && *name) snprintf(s.name, sizeof s.name, "%s", name);
    for (int i = 0; i < o->n_sensors; i++)
        if (strcmp(o->sensors[i].name, s.name) == 0) {
            fprintf(stderr,
                    "mdc-stream: --sensor '%s': the name '%s' is taken; give it another "
                    "(JOINT:PRESET:NAME)\n",
                    spec, s.name);
            return -1;
        }
    o->sensors[o->n_sensors++] = s;
    return 0;
}

static int opt_server(const char *v, void *user) {
    return parse_server(v, user);
}
static int opt_sensor(const char *v, void *user) {
    return parse_sensor(v, user);
}

static const char *const place_names[] = {"align", "translate", "none", NULL};
static const char *const sampler_names[] = {"ddim", "ddpm", NULL};
static const int sampler_values[] = {MDC_PROTO_SAMPLER_DDIM, MDC_PROTO_SAMPLER_DDPM};
static const char *const padding_names[] = {"zero", "repeat", "last", "both", "linear", NULL};
static int place_k = -1;

/* The command line: parsing, ranges and the option rows of --help (clients/common/opts.h). */
static const mdcc_opt_t options[] = {
    MDCC_STRING("--from", "--from FILE",
                "clip A (.bvh, .json or .csv, 17-joint layout via core's mapping)", &g.o.from),
    MDCC_STRING("--to", "--to FILE", "clip B", &g.o.to),
    MDCC_FN("--skeleton", "--skeleton MAP",
            "BVH mapping table: built-in name, table file or 'auto' (default:\n"
            "the built-in that fits, else automatic; docs/RIGS.md)",
            mdcc_opt_skeleton, "mdc-stream"),
    MDCC_INT("--gap", "--gap N", "frames to generate at the model rate", &g.o.gap, 1, 1000000),
    MDCC_STRING("--out", "--out FILE",
                "result, format by extension: .bvh, .json or .csv; sample k > 0\n"
                "goes to NAME_sK.EXT",
                &g.o.out),
    MDCC_TEXT("--compose CLIP...", "instead of --from/--to: two or more clips, in order (every\n"
                                   "argument up to the next option)"),
    MDCC_STRING("--gaps", "--gaps LIST",
                "with --compose: frames per junction, one number for all or a\n"
                "comma-separated list with one per junction (default: --gap)",
                &g.o.gaps),
    MDCC_CHOICE("--place", "--place MODE",
                "with --compose: align (server default: turn and move each clip\n"
                "to continue the last) | translate | none",
                &place_k, place_names, NULL),
    MDCC_TEXT(NULL, "options:"),
    MDCC_FN("--server", "--server HOST:PORT",
            "mdcd address (default $MDC_SERVER or 127.0.0.1:8700); a\n"
            "ws://HOST:PORT/ URL is accepted too",
            opt_server, &g.o),
    MDCC_INT("--samples", "--samples K", "independent samples (default 1)", &g.o.samples, 1, 4096),
    MDCC_INT("--steps", "--steps S", "sampler steps (default: the server's default_steps)",
             &g.o.steps, 1, 100000),
    MDCC_U64("--seed", "--seed S", "seed (default: the server picks one and it is printed)",
             &g.o.seed, &g.o.has_seed),
    MDCC_DOUBLE("--eta", "--eta E", "DDIM eta in [0, 1] (default 0)", &g.o.eta, 0, 1),
    MDCC_DOUBLE("--temperature", "--temperature T",
                "sampling temperature in [0, 2] (default: the server's)", &g.o.temperature, 0, 2),
    MDCC_CHOICE("--sampler", "--sampler NAME", "ddim (default) | ddpm", &g.o.sampler, sampler_names,
                sampler_values),
    MDCC_CHOICE("--padding", "--padding NAME", "both (default) | zero | repeat | last | linear",
                &g.o.padding, padding_names, NULL),
    MDCC_INT("--context-a", "--context-a N",
             "frames of A used as context (default: the model's his)", &g.o.context_a, 1, 1000000),
    MDCC_INT("--context-b", "--context-b N",
             "frames of B used as context (default: the model's fut)", &g.o.context_b, 1, 1000000),
    MDCC_DOUBLE("--deadline", "--deadline MS",
                "the server gives up after MS milliseconds (default none)", &g.o.deadline_ms, 0,
                1e9),
    MDCC_FLAG("--binary", "--binary", "ask for binary frames/IMU (less bandwidth; same result)",
              &g.o.binary),
    MDCC_INT("--chunk", "--chunk N", "frames per streamed message (default: the server's)",
             &g.o.chunk, 1, 1000000),
    MDCC_FN("--sensor", "--sensor SPEC",
            "a virtual IMU, JOINT[:PRESET[:NAME]], e.g. l_wrist or\n"
            "pelvis:bmi160:hip (repeatable, up to 16)",
            opt_sensor, &g.o),
    MDCC_DOUBLE("--imu-rate", "--imu-rate HZ", "sensor rate (default: the output frame rate)",
                &g.o.imu_rate, 1, 100000),
    MDCC_FLAG("--mag", "--mag", "also the magnetometer (9 channels instead of 6)", &g.o.mag),
    MDCC_STRING("--imu-out", "--imu-out FILE",
                "IMU CSV (default: OUT with _imu.csv when sensors are asked for)", &g.o.imu_out),
    MDCC_STRING("--id", "--id ID", "request id (default mdc-stream-PID)", &g.o.id),
    MDCC_DOUBLE("--timeout", "--timeout S",
                "give up when the server is silent for S seconds (default 120)", &g.o.timeout_s,
                0.1, 1e6),
    MDCC_FLAG("--quiet", "--quiet", "no progress output", &g.o.quiet),
    MDCC_TEXT("--help", "this text"),
};
static const int n_options = MDCC_N(options);

static void print_options(FILE *f) {
    mdcc_opt_help(f, options, n_options, 19);
}

static int parse_args(int argc, char **argv, opts_t *o) {
    static char idbuf[64];
    memset(o, 0, sizeof *o);
    o->samples = 1;
    o->temperature = -1; /* not sent */
    o->timeout_s = 120;
    o->padding = MDC_PROTO_PAD_BOTH;
    const char *env = getenv("MDC_SERVER");
    if (parse_server(env && *env ? env : "127.0.0.1:8700", o) < 0) return -1;
    snprintf(idbuf, sizeof idbuf, "mdc-stream-%d", (int) getpid());
    o->id = idbuf;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--compose")) {
            if (o->n_clips) {
                fprintf(stderr, "mdc-stream: --compose given twice\n");
                return -1;
            }
            o->clips = (const char **) argv + i + 1;
            while (i + 1 < argc && strncmp(argv[i + 1], "--", 2) != 0) {
                if (++o->n_clips > MAX_CLIPS) {
                    fprintf(stderr, "mdc-stream: --compose: at most %d clips\n", MAX_CLIPS);
                    return -1;
                }
                i++;
            }
            if (o->n_clips < 2) {
                fprintf(stderr, "mdc-stream: --compose needs at least two clips\n");
                return -1;
            }
            continue;
        }
        int rc = mdcc_opt_take("mdc-stream", options, n_options, argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            exit(0);
        }
        if (rc < 0) return -1;
    }
    o->place = place_k >= 0 ? place_names[place_k] : NULL;
    if (o->n_clips) {
        if (o->from || o->to) {
            fprintf(stderr, "mdc-stream: --compose replaces --from and --to\n");
            return -1;
        }
        if (!o->out || (!o->gap && !o->gaps)) {
            fprintf(stderr, "mdc-stream: --compose needs --out and --gaps (or --gap)\n");
            return -1;
        }
        o->gap_list = calloc((size_t) o->n_clips, sizeof *o->gap_list);
        if (!o->gap_list) return -1;
        /* --gaps: one value for all junctions, or exactly one per junction */
        int got = 0;
        for (const char *p = o->gaps; p && *p;) {
            char *end;
            errno = 0;
            long v = strtol(p, &end, 10);
            if (end == p || errno || v < 1 || v > 1000000 || (*end && *end != ',') ||
                got == o->n_clips - 1) {
                fprintf(stderr,
                        "mdc-stream: --gaps '%s': expected 1 or %d gap lengths (frames >= 1), "
                        "comma-separated\n",
                        o->gaps, o->n_clips - 1);
                return -1;
            }
            o->gap_list[got++] = (int) v;
            p = *end ? end + 1 : end;
        }
        if (got > 1 && got != o->n_clips - 1) {
            fprintf(stderr, "mdc-stream: --gaps '%s': %d values for %d junctions\n", o->gaps, got,
                    o->n_clips - 1);
            return -1;
        }
        for (int k = got == 1 ? 1 : got ? o->n_clips : 0; k < o->n_clips - 1; k++)
            o->gap_list[k] = got == 1 ? o->gap_list[0] : o->gap;
    } else if (o->gaps || o->place) {
        fprintf(stderr, "mdc-stream: --gaps and --place go with --compose\n");
        return -1;
    } else if (!o->from || !o->to || !o->out || !o->gap) {
        fprintf(stderr, "mdc-stream: --from, --to, --gap and --out are required (see --help)\n");
        return -1;
    }
    if (o->imu_out && !o->n_sensors) {
        fprintf(stderr, "mdc-stream: --imu-out needs at least one --sensor\n");
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ main */

int main(int argc, char **argv) {
    if (parse_args(argc, argv, &g.o) < 0) return EX_USAGE;
    /* Fail fast on unreadable inputs, before talking to anyone. */
    for (int k = 0; k < (g.o.n_clips ? g.o.n_clips : 2); k++) {
        const char *p = g.o.n_clips ? g.o.clips[k] : k ? g.o.to : g.o.from;
        if (access(p, R_OK) != 0) {
            fprintf(stderr, "mdc-stream: %s: %s\n", p, strerror(errno));
            return EX_LOCAL;
        }
        /* A BVH skeleton that nothing maps is bad input (exit 2), told before connecting. */
        if (mdcc_is_bvh(p)) {
            mdc_motion_t *m = NULL;
            mdc_error_t e = {{0}};
            int rc = mdc_motion_read_rate(p, 0, &m, &e);
            mdc_motion_free(m);
            if (rc == MDC_ENOTFOUND) {
                fprintf(stderr, "mdc-stream: %s\n", e.msg); /* e.msg names the file */
                return EX_USAGE;
            }
        }
    }
    /* ... and on an output folder that cannot take the result, before the server works. */
    for (int k = 0; k < 2; k++) {
        const char *p = k ? g.o.imu_out : g.o.out;
        if (!p) continue;
        char dir[4096];
        snprintf(dir, sizeof dir, "%s", p);
        char *slash = strrchr(dir, '/');
        if (slash == dir)
            dir[1] = 0;
        else if (slash)
            *slash = 0;
        else
            snprintf(dir, sizeof dir, ".");
        if (access(dir, W_OK) != 0) {
            fprintf(stderr, "mdc-stream: %s: cannot write in %s: %s\n", p, dir, strerror(errno));
            return EX_LOCAL;
        }
    }
    if (probe(g.o.host, g.o.port) < 0) return EX_DOWN;
    if (alloc_results() < 0) {
        fprintf(stderr, "mdc-stream: out of memory\n");
        return EX_FAILED;
    }
    mdcc_ws_log_level("MDC_STREAM_LWS_DEBUG");
    uv_loop_init(&g.loop);
    uv_timer_init(&g.loop, &g.timer);
    uv_timer_init(&g.loop, &stop_timer);
    uv_signal_init(&g.loop, &g.sigint);
    uv_signal_start(&g.sigint, on_sigint, SIGINT);
    signal(SIGPIPE, SIG_IGN);

    if (mdcc_ws_init(&g.ws, &g.loop, protocols, 0, "mdc-stream") < 0) return EX_FAILED;
    g.t_start = last_rx = now_s();
    if (mdcc_ws_connect(&g.ws, g.o.host, g.o.port, NULL, &g.wsi) < 0 && !g.closing)
        die_later(EX_DOWN, "cannot connect to %s:%d", g.o.host, g.o.port);
    uv_timer_start(&g.timer, on_tick, 250, 250);
    uv_run(&g.loop, UV_RUN_DEFAULT);
    uv_handle_t *left[1] = {(uv_handle_t *) &stop_timer};
    mdcc_ws_finish(&g.ws, left, 1); /* second half of the teardown (ARCHITECTURE.md) */
    for (int i = 0; i < g.o.samples; i++) free(g.frames[i]);
    for (int i = 0; i < g.o.samples * g.o.n_sensors; i++) free(g.imu[i]);
    free(g.frames), free(g.next_frame), free(g.imu), free(g.imu_rows), free(g.imu_cap);
    free(g.imu_channels), free(g.imu_rate), free(g.o.gap_list);
    mdcc_rx_free(&g.rx);
    for (int i = 0; i < 4; i++)
        if (g.tx[i].used) mdc_proto_buf_free(&g.tx[i].b);
    return g.exit_code;
}
