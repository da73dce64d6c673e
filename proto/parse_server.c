/*
 * parse_server.c - server text messages -> structs, for clients (test client, mdc-load,
 * mdc-stream).
 *
 * Design: the same strict value checks as the client parser (types, ranges, finite numbers,
 * counts that match the arrays), but unknown fields are ignored, so a client keeps working
 * against a newer server of the same major version that added fields. Arrays are walked and
 * counted before anything is allocated, so a "count" field is never trusted: it must equal the
 * array it describes. On failure *out is zeroed and nothing is left allocated.
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define BIG 2147483647LL

static int get_i(mdc__pctx_t *c, const cJSON *o, const char *k, int req, long long lo, long long hi,
                 int *out) {
    long long v;
    int rc = mdc__get_int(c, o, k, req, lo, hi, 0, &v);
    if (rc == 0) *out = (int) v;
    return rc;
}

static int get_ll(mdc__pctx_t *c, const cJSON *o, const char *k, long long *out) {
    return mdc__get_int(c, o, k, 0, 0, (long long) MDC_PROTO_MAX_SAFE_INT, 0, out);
}

static int get_u32(mdc__pctx_t *c, const cJSON *o, const char *k, uint32_t *out) {
    long long v;
    int rc = mdc__get_int(c, o, k, 0, 0, 4294967295LL, 0, &v);
    if (rc == 0) *out = (uint32_t) v;
    return rc;
}

static int get_d(mdc__pctx_t *c, const cJSON *o, const char *k, double *out) {
    return mdc__get_num(c, o, k, 0, -1e300, 1e300, 0, out);
}

static const cJSON *get_obj(mdc__pctx_t *c, const cJSON *o, const char *k, int *rc) {
    const cJSON *it = mdc__field(o, k);
    if (it && !cJSON_IsObject(it)) {
        size_t old = mdc__push_key(c, k);
        *rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s", mdc__jtype(it));
        mdc__pop(c, old);
        return NULL;
    }
    return it;
}

/* Array field with exactly `want` rows (want < 0: any), counted. */
static const cJSON *get_arr(mdc__pctx_t *c, const cJSON *o, const char *k, int req, int want,
                            int *n, int *rc) {
    const cJSON *it = mdc__field(o, k);
    size_t old = mdc__push_key(c, k);
    *n = 0;
    if (!it) {
        if (req) *rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    } else if (!cJSON_IsArray(it)) {
        *rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array, got %s", mdc__jtype(it));
        it = NULL;
    } else {
        *n = mdc__count(it);
        if (want >= 0 && *n != want) {
            *rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "%d rows, but \"count\" says %d", *n, want);
            it = NULL;
        }
    }
    mdc__pop(c, old);
    return it;
}

static int block(mdc__pctx_t *c, const cJSON *arr, const char *k, int n, int d1, int d2,
                 float **out) {
    *out = NULL;
    if (n == 0) return 0;
    float *f = malloc((size_t) n * (size_t) d1 * (size_t) (d2 ? d2 : 1) * sizeof *f);
    if (!f) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    size_t old = mdc__push_key(c, k);
    int rc = mdc__read_block(c, arr, n, d1, d2, 1.0, 3.5e38, f); /* any float */
    mdc__pop(c, old);
    if (rc < 0)
        free(f);
    else
        *out = f;
    return rc;
}

static int parse_hello(mdc__pctx_t *c, const cJSON *o, mdc_proto_hello_reply_t *h) {
    int rc = 0;
    if ((rc = mdc__get_str(c, o, "server", 0, 0, "", h->server, sizeof h->server)) < 0 ||
        (rc = get_i(c, o, "version", 1, 0, 65535, &h->version)) < 0 ||
        (rc = get_i(c, o, "minor", 0, 0, 65535, &h->minor)) < 0 ||
        (rc = mdc__get_num(c, o, "rate", 1, 0, 1e6, 0, &h->rate)) < 0)
        return rc;
    if (h->version != MDC_PROTO_VERSION) {
        size_t old = mdc__push_key(c, "version");
        rc = mdc__fail(c, MDC_PROTO_EVERSION, "server speaks version %d, this client %d",
                       h->version, MDC_PROTO_VERSION);
        mdc__pop(c, old);
        return rc;
    }
    const cJSON *md = get_obj(c, o, "model", &rc);
    if (rc < 0) return rc;
    if (md) {
        size_t old = mdc__push_key(c, "model");
        mdc_proto_model_info_t *m = &h->model;
        if ((rc = mdc__get_str(c, md, "name", 0, 0, "", m->name, sizeof m->name)) < 0 ||
            (rc = get_i(c, md, "window", 0, 0, BIG, &m->window)) < 0 ||
            (rc = get_i(c, md, "coefs", 0, 0, BIG, &m->coefs)) < 0 ||
            (rc = get_i(c, md, "features", 0, 0, BIG, &m->features)) < 0 ||
            (rc = get_i(c, md, "blocks", 0, 0, BIG, &m->blocks)) < 0 ||
            (rc = get_i(c, md, "latent", 0, 0, BIG, &m->latent)) < 0 ||
            (rc = get_i(c, md, "heads", 0, 0, BIG, &m->heads)) < 0 ||
            (rc = get_ll(c, md, "params", &m->params)) < 0 ||
            (rc = get_i(c, md, "his", 0, 0, BIG, &m->his)) < 0 ||
            (rc = get_i(c, md, "fut", 0, 0, BIG, &m->fut)) < 0 ||
            (rc = get_i(c, md, "diffusion_steps", 0, 0, BIG, &m->diffusion_steps)) < 0 ||
            (rc = mdc__get_str(c, md, "schedule", 0, 0, "", m->schedule, sizeof m->schedule)) < 0)
            return rc;
        mdc__pop(c, old);
    }
    /* The skeleton must be the protocol's: a client would misread every frame otherwise. */
    const cJSON *sk = get_obj(c, o, "skeleton", &rc);
    if (rc < 0) return rc;
    if (sk) {
        size_t old = mdc__push_key(c, "skeleton");
        int n = 0;
        const cJSON *j = get_arr(c, sk, "joints", 1, MDC_PROTO_JOINTS, &n, &rc);
        if (rc < 0) return rc;
        int i = 0;
        for (const cJSON *it = j->child; it; it = it->next, i++)
            if (!cJSON_IsString(it) || strcmp(it->valuestring, mdc_proto_joint_names[i]) != 0) {
                mdc__push_key(c, "joints");
                mdc__push_idx(c, i);
                return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected \"%s\"",
                                 mdc_proto_joint_names[i]);
            }
        const cJSON *p = get_arr(c, sk, "parents", 1, MDC_PROTO_JOINTS, &n, &rc);
        if (rc < 0) return rc;
        i = 0;
        for (const cJSON *it = p->child; it; it = it->next, i++)
            if (!cJSON_IsNumber(it) || it->valuedouble != mdc_proto_joint_parents[i]) {
                mdc__push_key(c, "parents");
                mdc__push_idx(c, i);
                return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected %d",
                                 mdc_proto_joint_parents[i]);
            }
        mdc__pop(c, old);
    }
    const cJSON *li = get_obj(c, o, "limits", &rc);
    if (rc < 0) return rc;
    if (li) {
        size_t old = mdc__push_key(c, "limits");
        mdc_proto_limits_t *L = &h->limits;
        long long mb = 0;
        if ((rc = get_ll(c, li, "max_message_bytes", &mb)) < 0 ||
            (rc = get_i(c, li, "max_frames", 0, 0, BIG, &L->max_frames)) < 0 ||
            (rc = get_i(c, li, "max_gap", 0, 0, BIG, &L->max_gap)) < 0 ||
            (rc = get_i(c, li, "max_samples", 0, 0, BIG, &L->max_samples)) < 0 ||
            (rc = get_i(c, li, "max_steps", 0, 0, BIG, &L->max_steps)) < 0 ||
            (rc = get_i(c, li, "max_sensors", 0, 0, BIG, &L->max_sensors)) < 0 ||
            (rc = get_i(c, li, "max_clips", 0, 0, BIG, &L->max_clips)) < 0 ||
            (rc = get_d(c, li, "min_rate", &L->min_rate)) < 0 ||
            (rc = get_d(c, li, "max_rate", &L->max_rate)) < 0 ||
            (rc = get_d(c, li, "max_coord", &L->max_coord)) < 0 ||
            (rc = get_d(c, li, "max_deadline_ms", &L->max_deadline_ms)) < 0 ||
            (rc = get_i(c, li, "max_chunk", 0, 0, BIG, &L->max_chunk)) < 0 ||
            (rc = get_i(c, li, "default_steps", 0, 0, BIG, &L->default_steps)) < 0 ||
            (rc = get_i(c, li, "queue_size", 0, 0, BIG, &L->queue_size)) < 0 ||
            (rc = get_i(c, li, "max_in_flight", 0, 0, BIG, &L->max_in_flight)) < 0)
            return rc;
        L->max_message_bytes = (size_t) mb;
        mdc__pop(c, old);
    }
    int n = 0;
    const cJSON *pr = get_arr(c, o, "imu_presets", 0, -1, &n, &rc);
    if (rc < 0) return rc;
    if (pr) {
        size_t old = mdc__push_key(c, "imu_presets");
        if (n > MDC_PROTO_MAX_PRESETS) n = MDC_PROTO_MAX_PRESETS; /* keep the first ones */
        int i = 0;
        for (const cJSON *it = pr->child; it && i < n; it = it->next, i++) {
            if (!cJSON_IsString(it) || !mdc__proto_valid_label(it->valuestring)) {
                mdc__push_idx(c, i);
                return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected a preset name");
            }
            snprintf(h->presets[i], sizeof h->presets[i], "%s", it->valuestring);
        }
        h->n_presets = n;
        mdc__pop(c, old);
    }
    return 0;
}

/* quality.rig_seams and quality.rig_p95 (minor 3), when present: one row per sample, and
 * as many seams per row as quality.seams has. */
static int parse_rig_quality(mdc__pctx_t *c, const cJSON *q, mdc_proto_done_t *d,
                             mdc_proto_smsg_t *out) {
    int rc = 0, n = 0, n2 = 0;
    const cJSON *rs = get_arr(c, q, "rig_seams", 0, -1, &n, &rc);
    if (rc < 0 || !rs) return rc;
    const cJSON *rp = get_arr(c, q, "rig_p95", 1, -1, &n2, &rc);
    if (rc < 0) return rc;
    if (n != d->samples || n2 != d->samples) {
        size_t old = mdc__push_key(c, n != d->samples ? "rig_seams" : "rig_p95");
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "%d rows, but \"samples\" says %d",
                       n != d->samples ? n : n2, d->samples);
        mdc__pop(c, old);
        return rc;
    }
    int ns = d->n_seams;
    mdc_proto_rig_seam_t *s = calloc((size_t) n * (size_t) ns + 1, sizeof *s);
    mdc_proto_rig_p95_t *p = calloc((size_t) n + 1, sizeof *p);
    out->own_[2] = s, out->own_[3] = p;
    if (!s || !p) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    size_t old = mdc__push_key(c, "rig_seams");
    int i = 0;
    for (const cJSON *row = rs->child; row; row = row->next, i++) {
        size_t o2 = mdc__push_idx(c, i);
        if (!cJSON_IsArray(row) || mdc__count(row) != ns)
            return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected an array of %d seams", ns);
        int k = 0;
        for (const cJSON *it = row->child; it; it = it->next, k++) {
            size_t o3 = mdc__push_idx(c, k);
            mdc_proto_rig_seam_t *x = &s[(size_t) i * ns + k];
            if (!cJSON_IsObject(it))
                return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s",
                                 mdc__jtype(it));
            const cJSON *jn = mdc__field(it, "joint");
            if (jn && (!cJSON_IsString(jn) || !jn->valuestring))
                return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "joint: expected a string");
            if (jn) snprintf(x->joint, sizeof x->joint, "%s", jn->valuestring);
            if ((rc = get_d(c, it, "vel", &x->vel)) < 0 ||
                (rc = get_d(c, it, "acc", &x->acc)) < 0 ||
                (rc = get_d(c, it, "ratio", &x->ratio)) < 0)
                return rc;
            mdc__pop(c, o3);
        }
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    old = mdc__push_key(c, "rig_p95");
    i = 0;
    for (const cJSON *it = rp->child; it; it = it->next, i++) {
        size_t o2 = mdc__push_idx(c, i);
        if (!cJSON_IsObject(it))
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s", mdc__jtype(it));
        if ((rc = get_d(c, it, "vel", &p[i].vel)) < 0 || (rc = get_d(c, it, "acc", &p[i].acc)) < 0)
            return rc;
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    d->rig_seams = s;
    d->rig_p95 = p;
    return 0;
}

/* quality.feet (minor 4), when present: one object per sample. */
static int parse_feet(mdc__pctx_t *c, const cJSON *q, mdc_proto_done_t *d, mdc_proto_smsg_t *out) {
    int rc = 0, n = 0;
    const cJSON *fa = get_arr(c, q, "feet", 0, -1, &n, &rc);
    if (rc < 0 || !fa) return rc;
    size_t old = mdc__push_key(c, "feet");
    if (n != d->samples)
        return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "%d rows, but \"samples\" says %d", n,
                         d->samples);
    mdc_proto_feet_t *f = calloc((size_t) n + 1, sizeof *f);
    out->own_[4] = f;
    if (!f) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    int i = 0;
    for (const cJSON *it = fa->child; it; it = it->next, i++) {
        size_t o2 = mdc__push_idx(c, i);
        if (!cJSON_IsObject(it))
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s", mdc__jtype(it));
        if ((rc = get_d(c, it, "floor_depth", &f[i].floor_depth)) < 0 ||
            (rc = get_d(c, it, "floor_below", &f[i].floor_below)) < 0 ||
            (rc = get_d(c, it, "skating", &f[i].skating)) < 0)
            return rc;
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    d->feet = f;
    return 0;
}

static int parse_done(mdc__pctx_t *c, const cJSON *o, mdc_proto_smsg_t *out) {
    mdc_proto_done_t *d = &out->done;
    int rc = 0, n = 0;
    if ((rc = mdc__get_str(c, o, "id", 1, 1, "", d->id, sizeof d->id)) < 0 ||
        (rc = get_u32(c, o, "handle", &d->handle)) < 0 ||
        (rc = get_i(c, o, "samples", 0, 0, BIG, &d->samples)) < 0 ||
        (rc = get_i(c, o, "frames", 0, 0, BIG, &d->frames)) < 0 ||
        (rc = get_d(c, o, "rate", &d->rate)) < 0)
        return rc;
    const cJSON *la = get_arr(c, o, "layout", 0, -1, &n, &rc);
    if (rc < 0) return rc;
    if (la && n) {
        int *layout = malloc((size_t) n * sizeof *layout);
        if (!layout) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
        out->own_[0] = layout;
        size_t old = mdc__push_key(c, "layout");
        int i = 0;
        for (const cJSON *it = la->child; it; it = it->next, i++) {
            long long v;
            size_t o2 = mdc__push_idx(c, i);
            if ((rc = mdc__int(c, it, 0, BIG, &v)) < 0) return rc;
            mdc__pop(c, o2);
            layout[i] = (int) v;
        }
        mdc__pop(c, old);
        d->layout = layout;
        d->n_layout = n;
    }
    const cJSON *t = get_obj(c, o, "timings", &rc);
    if (rc < 0) return rc;
    if (t) {
        size_t old = mdc__push_key(c, "timings");
        if ((rc = get_d(c, t, "queue_ms", &d->queue_ms)) < 0 ||
            (rc = get_d(c, t, "first_frame_ms", &d->first_frame_ms)) < 0 ||
            (rc = get_d(c, t, "compute_ms", &d->compute_ms)) < 0 ||
            (rc = get_d(c, t, "total_ms", &d->total_ms)) < 0 ||
            (rc = get_d(c, t, "rig_ms", &d->rig_ms)) < 0)
            return rc;
        mdc__pop(c, old);
    }
    const cJSON *q = get_obj(c, o, "quality", &rc);
    if (rc < 0) return rc;
    if (q) {
        size_t old = mdc__push_key(c, "quality");
        const cJSON *se = get_arr(c, q, "seams", 0, -1, &n, &rc);
        if (rc < 0) return rc;
        if (se && n) {
            if (n != d->samples) {
                mdc__push_key(c, "seams");
                return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "%d rows, but \"samples\" says %d", n,
                                 d->samples);
            }
            int ns = mdc__count(se->child);
            if (ns > 0 && (size_t) ns * (size_t) n > (1u << 20))
                return mdc__fail(c, MDC_PROTO_ETOO_LARGE, "too many seams");
            mdc_proto_seam_t *s = ns ? calloc((size_t) n * (size_t) ns, sizeof *s) : NULL;
            if (ns && !s) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
            out->own_[1] = s;
            d->seams = s;
            d->n_seams = ns;
            mdc__push_key(c, "seams");
            size_t o2 = c->plen;
            int i = 0;
            for (const cJSON *row = se->child; row; row = row->next, i++) {
                mdc__push_idx(c, i);
                if (!cJSON_IsArray(row) || mdc__count(row) != ns)
                    return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected an array of %d seams", ns);
                size_t o3 = c->plen;
                int k = 0;
                for (const cJSON *it = row->child; it; it = it->next, k++) {
                    mdc__push_idx(c, k);
                    mdc_proto_seam_t *x = &s[(size_t) i * ns + k];
                    if (!cJSON_IsObject(it))
                        return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s",
                                         mdc__jtype(it));
                    if ((rc = get_d(c, it, "pos", &x->pos)) < 0 ||
                        (rc = get_d(c, it, "vel", &x->vel)) < 0 ||
                        (rc = get_d(c, it, "acc", &x->acc)) < 0)
                        return rc;
                    mdc__pop(c, o3);
                }
                mdc__pop(c, o2);
            }
        }
        if ((rc = parse_rig_quality(c, q, d, out)) < 0) return rc;
        if ((rc = parse_feet(c, q, d, out)) < 0) return rc;
        mdc__pop(c, old);
    }
    const cJSON *ct = get_obj(c, o, "counts", &rc);
    if (rc < 0) return rc;
    if (ct) {
        size_t old = mdc__push_key(c, "counts");
        if ((rc = get_ll(c, ct, "steps", &d->steps)) < 0 ||
            (rc = get_ll(c, ct, "frames", &d->frames_sent)) < 0 ||
            (rc = get_ll(c, ct, "imu", &d->imu_sent)) < 0 ||
            (rc = get_d(c, ct, "batch_mean", &d->batch_mean)) < 0)
            return rc;
        mdc__pop(c, old);
    }
    return 0;
}

static int parse_status(mdc__pctx_t *c, const cJSON *o, mdc_proto_smsg_t *out) {
    static const char *const states[] = {"queued", "running", "streaming"};
    mdc_proto_status_reply_t *s = &out->status;
    int rc = 0, n = 0;
    if ((rc = get_i(c, o, "queue_depth", 0, 0, BIG, &s->queue_depth)) < 0 ||
        (rc = get_i(c, o, "queue_size", 0, 0, BIG, &s->queue_size)) < 0 ||
        (rc = get_i(c, o, "active", 0, 0, BIG, &s->active)) < 0 ||
        (rc = get_i(c, o, "workers", 0, 0, BIG, &s->workers)) < 0 ||
        (rc = get_i(c, o, "connections", 0, 0, BIG, &s->connections)) < 0 ||
        (rc = mdc__get_bool(c, o, "draining", 0, 0, &s->draining)) < 0)
        return rc;
    const cJSON *rq = get_arr(c, o, "requests", 0, -1, &n, &rc);
    if (rc < 0) return rc;
    if (!rq || !n) return 0;
    mdc_proto_req_state_t *r = calloc((size_t) n, sizeof *r);
    if (!r) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
    out->own_[0] = r;
    s->requests = r;
    s->n_requests = n;
    size_t old = mdc__push_key(c, "requests");
    int i = 0;
    for (const cJSON *it = rq->child; it; it = it->next, i++) {
        size_t o2 = mdc__push_idx(c, i);
        if (!cJSON_IsObject(it))
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an object, got %s", mdc__jtype(it));
        if ((rc = mdc__get_str(c, it, "id", 1, 1, "", r[i].id, sizeof r[i].id)) < 0 ||
            (rc = get_u32(c, it, "handle", &r[i].handle)) < 0 ||
            (rc = mdc__get_enum(c, it, "state", states, 3, 0, &r[i].state)) < 0 ||
            (rc = get_i(c, it, "position", 0, -1, BIG, &r[i].position)) < 0 ||
            (rc = get_i(c, it, "step", 0, 0, BIG, &r[i].step)) < 0 ||
            (rc = get_i(c, it, "total", 0, 0, BIG, &r[i].total)) < 0 ||
            (rc = get_d(c, it, "age_ms", &r[i].age_ms)) < 0)
            return rc;
        mdc__pop(c, o2);
    }
    mdc__pop(c, old);
    return 0;
}

static int parse_one(mdc__pctx_t *c, const cJSON *o, int type, mdc_proto_smsg_t *out) {
    int rc = 0, n = 0;
    switch (type) {
    case MDC_PROTO_T_HELLO:
        return parse_hello(c, o, &out->hello);
    case MDC_PROTO_T_ACCEPTED: {
        mdc_proto_accepted_t *a = &out->accepted;
        int has;
        if ((rc = mdc__get_str(c, o, "id", 1, 1, "", a->id, sizeof a->id)) < 0 ||
            (rc = get_u32(c, o, "handle", &a->handle)) < 0 ||
            (rc = get_i(c, o, "position", 0, 0, BIG, &a->position)) < 0 ||
            (rc = mdc__get_seed(c, o, "seed", &has, &a->seed)) < 0 ||
            (rc = get_i(c, o, "frames", 0, 0, BIG, &a->frames)) < 0 ||
            (rc = get_d(c, o, "rate", &a->rate)) < 0)
            return rc;
        return 0;
    }
    case MDC_PROTO_T_PROGRESS: {
        mdc_proto_progress_t *p = &out->progress;
        if ((rc = mdc__get_str(c, o, "id", 1, 1, "", p->id, sizeof p->id)) < 0 ||
            (rc = get_i(c, o, "step", 1, 0, BIG, &p->step)) < 0 ||
            (rc = get_i(c, o, "total", 1, 0, BIG, &p->total)) < 0)
            return rc;
        return 0;
    }
    case MDC_PROTO_T_FRAMES: {
        mdc_proto_frames_t *f = &out->frames;
        if ((rc = mdc__get_str(c, o, "id", 1, 1, "", f->id, sizeof f->id)) < 0 ||
            (rc = get_u32(c, o, "handle", &f->handle)) < 0 ||
            (rc = get_i(c, o, "sample", 1, 0, BIG, &f->sample)) < 0 ||
            (rc = get_i(c, o, "first", 1, 0, BIG, &f->first)) < 0 ||
            (rc = get_i(c, o, "count", 1, 0, BIG, &f->count)) < 0 ||
            (rc = get_d(c, o, "rate", &f->rate)) < 0)
            return rc;
        const cJSON *ro = get_arr(c, o, "rotations", 0, f->count, &n, &rc);
        if (rc < 0) return rc;
        if (ro) { /* minor 3: rotations and root on the connection's rig */
            int j = n ? mdc__count(ro->child) : 0;
            if (n && (!cJSON_IsArray(ro->child) || j < 1 || j > MDC_PROTO_RIG_MAX_JOINTS)) {
                size_t old = mdc__push_key(c, "rotations");
                mdc__push_idx(c, 0);
                rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected 1..%d quaternions",
                               MDC_PROTO_RIG_MAX_JOINTS);
                mdc__pop(c, old);
                return rc;
            }
            float *q, *rt;
            if ((rc = block(c, ro, "rotations", n, j, 4, &q)) < 0) return rc;
            out->own_[1] = q;
            const cJSON *ra = get_arr(c, o, "root", 1, f->count, &n, &rc);
            if (rc < 0) return rc;
            if ((rc = block(c, ra, "root", n, 3, 0, &rt)) < 0) return rc;
            out->own_[2] = rt;
            f->n_rig_joints = j ? j : 1;
            f->rotations = q;
            f->root = rt;
        }
        const cJSON *a = get_arr(c, o, "frames", !ro, f->count, &n, &rc);
        if (rc < 0) return rc;
        if (a) {
            float *data;
            if ((rc = block(c, a, "frames", n, MDC_PROTO_JOINTS, 3, &data)) < 0) return rc;
            out->own_[0] = data;
            f->data = data;
        }
        const cJSON *ca = get_arr(c, o, "contacts", 0, f->count, &n, &rc);
        if (rc < 0) return rc;
        if (ca) {
            unsigned char *ct = malloc((size_t) n + 1);
            if (!ct) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
            out->own_[3] = ct;
            size_t old = mdc__push_key(c, "contacts");
            int i = 0;
            for (const cJSON *it = ca->child; it; it = it->next, i++) {
                size_t o2 = mdc__push_idx(c, i);
                if (!cJSON_IsArray(it) || mdc__count(it) != 2)
                    return mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected [left, right]");
                long long l, r;
                if ((rc = mdc__int(c, it->child, 0, 1, &l)) < 0 ||
                    (rc = mdc__int(c, it->child->next, 0, 1, &r)) < 0)
                    return rc;
                ct[i] = (unsigned char) (l | r << 1);
                mdc__pop(c, o2);
            }
            mdc__pop(c, old);
            f->contacts = ct;
        }
        return 0;
    }
    case MDC_PROTO_T_RIG:
        return mdc__parse_rig_reply(c, o, out);
    case MDC_PROTO_T_IMU: {
        mdc_proto_imu_chunk_t *m = &out->imu;
        if ((rc = mdc__get_str(c, o, "id", 1, 1, "", m->id, sizeof m->id)) < 0 ||
            (rc = get_u32(c, o, "handle", &m->handle)) < 0 ||
            (rc = get_i(c, o, "sample", 1, 0, BIG, &m->sample)) < 0 ||
            (rc = get_i(c, o, "sensor", 1, 0, 65534, &m->sensor)) < 0 ||
            (rc = mdc__get_str(c, o, "name", 0, 2, "", m->name, sizeof m->name)) < 0 ||
            (rc = get_i(c, o, "first", 1, 0, BIG, &m->first)) < 0 ||
            (rc = get_i(c, o, "count", 1, 0, BIG, &m->count)) < 0 ||
            (rc = get_i(c, o, "channels", 1, 6, 9, &m->channels)) < 0 ||
            (rc = get_d(c, o, "rate", &m->rate)) < 0)
            return rc;
        if (m->channels != 6 && m->channels != 9) {
            size_t old = mdc__push_key(c, "channels");
            rc = mdc__fail(c, MDC_PROTO_ERANGE, "%d channels (expected 6 or 9)", m->channels);
            mdc__pop(c, old);
            return rc;
        }
        const cJSON *a = get_arr(c, o, "data", 1, m->count, &n, &rc);
        if (rc < 0) return rc;
        float *data;
        if ((rc = block(c, a, "data", n, m->channels, 0, &data)) < 0) return rc;
        out->own_[0] = data;
        m->data = data;
        return 0;
    }
    case MDC_PROTO_T_DONE:
        return parse_done(c, o, out);
    case MDC_PROTO_T_STATUS:
        return parse_status(c, o, out);
    case MDC_PROTO_T_ERROR: {
        mdc_proto_err_t *e = &out->error;
        char code[MDC_PROTO_NAME_MAX + 1];
        const cJSON *id = mdc__field(o, "id");
        if (id && (rc = mdc__get_str(c, o, "id", 0, 1, "", e->id, sizeof e->id)) < 0) return rc;
        e->has_id = id != NULL;
        if ((rc = mdc__get_str(c, o, "code", 1, 0, "", code, sizeof code)) < 0) return rc;
        int v = mdc_proto_code_parse(code);
        e->code = v > 0 ? MDC_PROTO_EINTERNAL : v; /* unknown (newer) codes read as internal */
        const cJSON *msg = mdc__field(o, "message");
        const cJSON *path = mdc__field(o, "path");
        if ((msg && !cJSON_IsString(msg)) || (path && !cJSON_IsString(path))) {
            return mdc__fail(c, MDC_PROTO_EBAD_TYPE, "message and path must be strings");
        }
        snprintf(e->msg, sizeof e->msg, "%s", msg ? msg->valuestring : "");
        snprintf(e->path, sizeof e->path, "%s", path ? path->valuestring : "");
        return 0;
    }
    }
    return mdc__fail(c, MDC_PROTO_EUNKNOWN_TYPE, "not a server message");
}

int mdc_proto_parse_server(const char *buf, size_t len, const mdc_proto_limits_t *lim,
                           mdc_proto_smsg_t *out, mdc_proto_err_t *err) {
    mdc_proto_limits_t dl;
    mdc_proto_err_t scratch;
    if (!lim) dl = mdc_proto_default_limits(), lim = &dl;
    if (!err) err = &scratch;
    memset(err, 0, sizeof *err);
    memset(out, 0, sizeof *out);
    mdc__pctx_t c = {.lim = lim, .err = err, .strict = 0};
    /* Server messages (frames of long compositions) may exceed the request limit. */
    mdc_proto_limits_t big = *lim;
    big.max_message_bytes = (size_t) -1;
    c.lim = &big;
    cJSON *root = NULL;
    int rc = mdc__json_parse(&c, buf, len, &root);
    if (rc < 0) return rc;
    mdc__set_root(&c, "message");
    int type = MDC_PROTO_T_NONE;
    if (!cJSON_IsObject(root)) {
        rc = mdc__fail(&c, MDC_PROTO_EBAD_JSON, "expected a JSON object, got %s", mdc__jtype(root));
    } else {
        const cJSON *tv = mdc__field(root, "type");
        const char *t = tv && cJSON_IsString(tv) ? tv->valuestring : NULL;
        static const int types[] = {MDC_PROTO_T_HELLO,  MDC_PROTO_T_ACCEPTED, MDC_PROTO_T_PROGRESS,
                                    MDC_PROTO_T_FRAMES, MDC_PROTO_T_IMU,      MDC_PROTO_T_DONE,
                                    MDC_PROTO_T_ERROR,  MDC_PROTO_T_STATUS,   MDC_PROTO_T_RIG};
        for (size_t i = 0; t && i < sizeof types / sizeof types[0]; i++)
            if (strcmp(t, mdc_proto_type_name(types[i])) == 0) type = types[i];
        if (!tv)
            rc = mdc__fail(&c, MDC_PROTO_EMISSING, "no \"type\" field");
        else if (!t)
            rc = mdc__fail(&c, MDC_PROTO_EBAD_TYPE, "\"type\" is not a string");
        else if (type == MDC_PROTO_T_NONE) {
            char clip[48];
            mdc__proto_clip(clip, sizeof clip, t, strlen(t));
            rc = mdc__fail(&c, MDC_PROTO_EUNKNOWN_TYPE, "unknown server message type '%s'", clip);
        } else {
            mdc__set_root(&c, t);
            out->type = type;
            rc = parse_one(&c, root, type, out);
        }
    }
    cJSON_Delete(root);
    if (rc < 0) {
        mdc_proto_smsg_free(out);
        MDC_PROTO_ASSERT(err->code == rc && err->msg[0]);
        return rc;
    }
    return 0;
}
