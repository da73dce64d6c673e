/*
 * bvhmap.c - POST /v1/bvh (bvhmap.h): the viewer's BVH upload mapped by core.
 *
 * Design. One small state per request, allocated when the request line arrives: the body
 * accumulates in it (refused past SRV_BVHMAP_MAX_BYTES, the rest is read and dropped), the
 * completion queues the mapping on the libuv pool, and the pool's completion asks lws for a
 * writeable callback that sends headers and body. The state pointer lives in the connection's
 * per-session data (one slot), so the server only forwards callbacks; nothing here touches its
 * other structures. lws delivers a whole request before the next one on a connection, so one
 * slot suffices; a close while the job runs sets `gone` and the job's completion frees it.
 *
 * The JSON is the motion object of docs/MOTION.md (rate, joints, frames; floats printed with
 * the shortest %.6g..%.9g that reads back as the same float, as core's writer does) plus the
 * table's name and the automatic mapping's explanation, so the page can show what each of the
 * 17 joints came from.
 */
#include "bvhmap.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bvh.h"
#include "log.h"
#include "metrics.h"
#include "skeleton.h"
#include "skelmap.h"

typedef struct bvhreq {
    struct lws *wsi;
    char *body;
    size_t len, cap;
    int too_big;
    int queued, gone;
    uv_work_t work;
    /* reply: LWS_PRE bytes of headroom, then the body */
    char *reply;
    size_t reply_len;
    unsigned status;
    int sent_headers;
} bvhreq_t;

/* ------------------------------------------------------------------ JSON text */

typedef struct jbuf {
    char *s;
    size_t n, cap;
    int failed;
} jbuf_t;

static void jput(jbuf_t *b, const char *s, size_t n) {
    if (b->failed) return;
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->n + n + 1) cap *= 2;
        char *t = realloc(b->s, cap);
        if (!t) {
            b->failed = 1;
            return;
        }
        b->s = t, b->cap = cap;
    }
    memcpy(b->s + b->n, s, n);
    b->n += n;
    b->s[b->n] = 0;
}

static void jprintf(jbuf_t *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void jprintf(jbuf_t *b, const char *fmt, ...) {
    char tmp[512];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    jput(b, tmp, (size_t) n < sizeof tmp ? (size_t) n : sizeof tmp - 1);
}

static void jstr(jbuf_t *b, const char *s) {
    jput(b, "\"", 1);
    for (; *s; s++) {
        unsigned char c = (unsigned char) *s;
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char) c};
            jput(b, e, 2);
        } else if (c < 0x20) {
            jprintf(b, "\\u%04x", c);
        } else {
            jput(b, s, 1);
        }
    }
    jput(b, "\"", 1);
}

static void jfloat(jbuf_t *b, float v) {
    char tmp[32];
    for (int prec = 6; prec <= 9; prec++) {
        snprintf(tmp, sizeof tmp, "%.*g", prec, (double) v);
        if (strtof(tmp, NULL) == v) break;
    }
    jput(b, tmp, strlen(tmp));
}

/* ------------------------------------------------------------------ the mapping */

int srv_bvhmap_run(const char *text, size_t len, char **json, size_t *json_len,
                   unsigned *status) {
    *json = NULL, *json_len = 0, *status = 422;
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    const mdc_skelmap_t *map = NULL;
    mdc_skelmap_t *own = NULL;
    mdc_motion_t *m = NULL;
    mdc_skelmap_explain_t *ex = calloc(1, sizeof *ex);
    int rc = ex ? mdc_bvh_parse(text, len, &b, &err) : MDC_ENOMEM;
    if (rc == MDC_OK) rc = mdc_skelmap_detect(b, &map, &err);
    if (rc == MDC_OK && !strcmp(map->name, "auto")) {
        /* The same table again, with its explanation (cheap: well under a millisecond). */
        rc = mdc_skelmap_auto(b, &own, ex, &err);
        map = own;
    }
    if (rc == MDC_OK) rc = mdc_bvh_to_motion(b, map, 0, &m, &err);
    jbuf_t j = {0};
    if (rc == MDC_OK) {
        jput(&j, "{\"name\":", 8);
        jstr(&j, map->name);
        jput(&j, ",\"describe\":", 12);
        jstr(&j, map->describe);
        jprintf(&j, ",\"rate\":%.17g,\"joints\":[", m->rate);
        for (int h = 0; h < MDC_H36M_JOINTS; h++) {
            if (h) jput(&j, ",", 1);
            jstr(&j, mdc_h36m_names[h]);
        }
        jput(&j, "],\"frames\":[", 12);
        for (int f = 0; f < m->n_frames && !j.failed; f++) {
            jput(&j, f ? ",\n[" : "\n[", f ? 3 : 2);
            for (int h = 0; h < MDC_H36M_JOINTS; h++) {
                const float *p = mdc_motion_at(m, f, h);
                jput(&j, h ? ",[" : "[", h ? 2 : 1);
                for (int k = 0; k < 3; k++) {
                    if (k) jput(&j, ",", 1);
                    jfloat(&j, p[k]);
                }
                jput(&j, "]", 1);
            }
            jput(&j, "]", 1);
        }
        jput(&j, "],\"explain\":{", 13);
        if (own) {
            jput(&j, "\"naming\":", 9), jstr(&j, ex->family);
            jput(&j, ",\"units\":", 9), jstr(&j, ex->units);
            jput(&j, ",\"up\":", 6), jstr(&j, ex->up);
            jput(&j, ",\"facing\":", 10), jstr(&j, ex->facing);
            jput(&j, ",\"frames\":", 10), jstr(&j, ex->frames);
            jput(&j, ",\"joints\":[", 11);
            for (int h = 0; h < MDC_H36M_JOINTS; h++) {
                char line[600];
                snprintf(line, sizeof line, "%s <- %s", mdc_h36m_names[h], ex->joint[h]);
                if (h) jput(&j, ",", 1);
                jstr(&j, line);
            }
            jput(&j, "]", 1);
        } else {
            jput(&j, "\"naming\":", 9);
            jstr(&j, "built-in table");
        }
        jput(&j, "}}\n", 3);
        if (!j.failed) *status = 200;
    } else {
        jprintf(&j, "%s\n", err.msg[0] ? err.msg : "out of memory");
        *status = rc == MDC_ENOMEM ? 500 : 422;
    }
    mdc_motion_free(m);
    mdc_skelmap_free(own);
    mdc_bvh_free(b);
    free(ex);
    if (j.failed) {
        free(j.s);
        *status = 500;
        return MDC_ENOMEM;
    }
    *json = j.s, *json_len = j.n;
    return rc;
}

/* ------------------------------------------------------------------ the request */

static void work_run(uv_work_t *w) {
    bvhreq_t *q = w->data;
    char *json = NULL;
    size_t n = 0;
    unsigned status = 500;
    srv_bvhmap_run(q->body, q->len, &json, &n, &status);
    free(q->body);
    q->body = NULL;
    q->reply = malloc(LWS_PRE + n + 1);
    if (q->reply && json) {
        memcpy(q->reply + LWS_PRE, json, n + 1);
        q->reply_len = n;
        q->status = status;
    } else if (q->reply) {
        static const char oom[] = "out of memory\n";
        memcpy(q->reply + LWS_PRE, oom, sizeof oom);
        q->reply_len = sizeof oom - 1;
        q->status = 500;
    }
    free(json);
}

/* Uploads open at once (from the request line to the reply's free), across connections: each
 * may buffer up to SRV_BVHMAP_MAX_BYTES, so this bounds the memory uploads can take. */
static int g_open;

static void req_free(bvhreq_t *q) {
    if (!q) return;
    g_open--;
    free(q->body);
    free(q->reply);
    free(q);
}

static void work_done(uv_work_t *w, int cancelled) {
    bvhreq_t *q = w->data;
    q->queued = 0;
    if (q->gone || cancelled) {
        req_free(q);
        return;
    }
    if (!q->reply) { /* could not even allocate the reply: drop the connection */
        lws_set_timeout(q->wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
        return;
    }
    srv_log(q->status == 200 ? SRV_LOG_DEBUG : SRV_LOG_INFO, "bvh mapped", "status=%u bytes=%zu",
            q->status, q->reply_len);
    lws_callback_on_writable(q->wsi);
}

/* A short text reply for a request whose body was refused. */
static void set_text(bvhreq_t *q, unsigned status, const char *msg) {
    size_t n = strlen(msg);
    free(q->reply);
    q->reply = malloc(LWS_PRE + n + 1);
    if (!q->reply) return;
    memcpy(q->reply + LWS_PRE, msg, n + 1);
    q->reply_len = n, q->status = status;
}

static int is_bvh_post(struct lws *wsi) {
    char uri[64] = "";
    if (lws_hdr_total_length(wsi, WSI_TOKEN_POST_URI) <= 0) return 0;
    lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_POST_URI);
    return strcmp(uri, SRV_BVHMAP_PATH) == 0;
}

static int send_reply(struct lws *wsi, bvhreq_t *q) {
    unsigned char hdr[LWS_PRE + 512], *start = hdr + LWS_PRE, *p = start,
                                      *end = hdr + sizeof hdr - 1;
    const char *ctype = q->status == 200 ? "application/json" : "text/plain; charset=utf-8";
    if (lws_add_http_common_headers(wsi, q->status, ctype, (lws_filepos_t) q->reply_len, &p,
                                    end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL,
                                     (const unsigned char *) "no-store", 8, &p, end) ||
        lws_finalize_write_http_header(wsi, start, &p, end))
        return -1;
    int n = lws_write(wsi, (unsigned char *) q->reply + LWS_PRE, q->reply_len,
                      LWS_WRITE_HTTP_FINAL);
    free(q->reply);
    q->reply = NULL;
    if (n < 0) return -1;
    return lws_http_transaction_completed(wsi) ? -1 : 0;
}

int srv_bvhmap_callback(struct lws *wsi, int reason, void *in, size_t len, void **slot,
                        uv_loop_t *loop, int *handled) {
    bvhreq_t *q = *slot;
    *handled = 0;
    switch (reason) {
    case LWS_CALLBACK_HTTP:
        if (!is_bvh_post(wsi)) return 0;
        *handled = 1;
        srv_metrics_count(SRV_C_HTTP, 1);
        if (q) { /* a previous request on this connection still maps: refuse this one */
            lws_return_http_status(wsi, 503, "a BVH upload on this connection is still mapping");
            return -1;
        }
        if (g_open >= SRV_BVHMAP_MAX_OPEN) {
            lws_return_http_status(wsi, 503, "too many BVH uploads at once; try again");
            return -1;
        }
        q = calloc(1, sizeof *q);
        if (!q) return -1;
        g_open++;
        q->wsi = wsi;
        *slot = q;
        return 0; /* the body follows */
    case LWS_CALLBACK_HTTP_BODY:
        if (!q || q->queued || q->reply) return 0;
        *handled = 1;
        if (q->too_big) return 0;
        if (q->len + len > SRV_BVHMAP_MAX_BYTES) {
            q->too_big = 1;
            free(q->body);
            q->body = NULL, q->len = q->cap = 0;
            return 0;
        }
        if (q->len + len + 1 > q->cap) {
            size_t cap = q->cap ? q->cap : 65536;
            while (cap < q->len + len + 1) cap *= 2;
            char *t = realloc(q->body, cap);
            if (!t) return -1;
            q->body = t, q->cap = cap;
        }
        memcpy(q->body + q->len, in, len);
        q->len += len;
        return 0;
    case LWS_CALLBACK_HTTP_BODY_COMPLETION:
        if (!q || q->queued || q->reply) return 0;
        *handled = 1;
        if (q->too_big) {
            char msg[160];
            snprintf(msg, sizeof msg,
                     "BVH larger than %u MiB; convert it offline: mdc convert --in FILE.bvh "
                     "--out clip.json\n",
                     SRV_BVHMAP_MAX_BYTES >> 20);
            set_text(q, 413, msg);
            if (!q->reply) return -1;
            lws_callback_on_writable(wsi);
            return 0;
        }
        q->work.data = q;
        q->queued = 1;
        if (uv_queue_work(loop, &q->work, work_run, work_done) != 0) {
            q->queued = 0;
            set_text(q, 503, "cannot queue the mapping now; try again\n");
            if (!q->reply) return -1;
            lws_callback_on_writable(wsi);
        }
        return 0;
    case LWS_CALLBACK_HTTP_WRITEABLE:
        if (!q || q->queued || !q->reply) return 0;
        *handled = 1;
        *slot = NULL;
        {
            int r = send_reply(wsi, q);
            req_free(q);
            return r;
        }
    case LWS_CALLBACK_CLOSED_HTTP:
    case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
    case LWS_CALLBACK_WSI_DESTROY:
        if (!q) return 0;
        *slot = NULL;
        if (q->queued)
            q->gone = 1; /* the job's completion frees it */
        else
            req_free(q);
        return 0; /* the server's own handling of these still runs */
    default:
        return 0;
    }
}
