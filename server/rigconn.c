/*
 * rigconn.c - a connection's declared rig and the requests on it (rigconn.h).
 *
 * Design. The mapping is core's (core/rig_wire.h over skelmap.h and rig.h), the same code
 * `mdc complete --rig` and POST /v1/bvh use; this file only moves data between the protocol
 * structs and core and turns core's statuses into the protocol's codes. A rig is mapped once,
 * when declared, and its reply encoded once: declaring the same rig again resends those bytes.
 * Rotation clips become ordinary position clips at admission (worker thread), so the engine,
 * the scheduler's batching and the compose code are unchanged; only the output of a complete
 * is solved back onto the rig, per sample, before its frames are encoded.
 *
 * The clip parts of the solved sequence are the clips' own rows (rig.h copies them when the
 * clip's rate is the model rate, else slerps), so the context frames a client gets back are
 * its own rotations; the generated frames are mdc_rig_sequence's solve.
 */
#include "rigconn.h"

#include <libwebsockets.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"
#include "wire.h"

srv_rig_t *srv_rig_retain(srv_rig_t *g) {
    if (g) atomic_fetch_add(&g->refs, 1);
    return g;
}

void srv_rig_release(srv_rig_t *g) {
    if (!g || atomic_fetch_sub(&g->refs, 1) != 1) return;
    mdc_rig_wire_free(g->w);
    mdc_proto_rig_free(&g->decl);
    free(g->reply);
    free(g);
}

/* ------------------------------------------------------------------ declaration */

static srv_msg_t *err_msg(uint64_t conn_id, int code, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static srv_msg_t *err_msg(uint64_t conn_id, int code, const char *path, const char *fmt, ...) {
    mdc_proto_err_t e;
    char text[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (path && *path)
        mdc_proto_err_set(&e, code, NULL, "%s: %s", path, text);
    else
        mdc_proto_err_set(&e, code, NULL, "%s", text);
    if (path) snprintf(e.path, sizeof e.path, "%s", path);
    return srv_wire_perr(conn_id, &e);
}

static const char *rule_name(int kind) {
    static const char *const n[] = {"joint", "mean", "offset", "lerp"};
    return kind >= 0 && kind <= 3 ? n[kind] : "?";
}

/* Encodes the reply of a mapped rig into g->reply. */
static int make_reply(srv_rig_t *g) {
    const mdc_rig_wire_t *w = g->w;
    int n = w->n_joints;
    mdc_proto_rig_reply_t m;
    memset(&m, 0, sizeof m);
    char(*names)[MDC_PROTO_RIG_NAME_MAX + 1] = calloc((size_t) n, sizeof *names);
    int *unm = calloc((size_t) n, sizeof *unm);
    if (!names || !unm) {
        free(names), free(unm);
        return -1;
    }
    for (int k = 0; k < n; k++) {
        snprintf(names[k], sizeof names[k], "%.63s", w->ref->joints[w->bvh_index[k]].name);
        if (!w->mapped[k]) unm[m.n_unmapped++] = k;
    }
    m.n_joints = n;
    m.names = (const char(*)[MDC_PROTO_RIG_NAME_MAX + 1]) names;
    m.parents = w->parent;
    m.unmapped = unm;
    snprintf(m.root_joint, sizeof m.root_joint, "%s", names[w->root_joint]);
    m.scale = w->map->scale;
    snprintf(m.units, sizeof m.units, "%s", w->ex->units);
    snprintf(m.up, sizeof m.up, "%s", w->ex->up);
    snprintf(m.facing, sizeof m.facing, "%s", w->ex->facing);
    snprintf(m.family, sizeof m.family, "%s", w->ex->family);
    int is_auto = strcmp(w->map->name, "auto") == 0;
    m.n_mapping = MDC_PROTO_JOINTS;
    for (int h = 0; h < MDC_PROTO_JOINTS; h++) {
        const mdc_skelmap_rule_t *r = &w->map->rule[h];
        mdc_proto_rig_rule_t *x = &m.mapping[h];
        snprintf(x->rule, sizeof x->rule, "%s", rule_name(r->kind));
        x->n_from = r->n_src < 8 ? r->n_src : 8;
        for (int s = 0; s < x->n_from; s++)
            snprintf(x->from[s], sizeof x->from[s], "%s", r->src[s]);
        if (is_auto)
            snprintf(x->why, sizeof x->why, "%s", w->ex->joint[h]);
        else
            snprintf(x->why, sizeof x->why, "built-in table %s", w->map->name);
    }
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int rc = mdc_proto_encode_rig(&b, &m);
    free(names), free(unm);
    if (rc < 0) {
        mdc_proto_buf_free(&b);
        return -1;
    }
    g->reply_len = b.len;
    g->reply = mdc_proto_buf_take(&b);
    return g->reply ? 0 : -1;
}

static srv_msg_t *reply_msg(uint64_t conn_id, const srv_rig_t *g) {
    srv_msg_t *m = srv_msg_from(g->reply, g->reply_len, conn_id, 0);
    return m;
}

srv_msg_t *srv_rigconn_declare(uint64_t conn_id, srv_rig_t **slot, mdc_proto_rig_t *decl) {
    if (*slot) {
        if (mdc_proto_rig_same(&(*slot)->decl, decl)) return reply_msg(conn_id, *slot);
        const mdc_rig_wire_t *w = (*slot)->w;
        return err_msg(conn_id, MDC_PROTO_ERIG_CONFLICT, "rig",
                       "this connection already declared a different rig (%d joints, root %s); "
                       "open a new connection for another rig",
                       w->n_joints, w->ref->joints[w->bvh_index[w->root_joint]].name);
    }
    static const double unit_scale[4] = {1.0, 0.01, 0.001, 0.0254};
    double scale = decl->units >= 0 && decl->units < 4 ? unit_scale[decl->units] : 0;
    mdc_rig_wire_t *w = NULL;
    mdc_error_t err = {{0}};
    int rc;
    if (decl->bvh) {
        rc = mdc_rig_wire_from_bvh(decl->bvh, decl->bvh_len, decl->root_joint, scale, &w, &err);
    } else {
        int n = decl->n_joints;
        mdc_rig_wire_joint_t *j = calloc((size_t) n, sizeof *j);
        double *pq = decl->has_pose ? calloc((size_t) n * 4, sizeof *pq) : NULL;
        if (!j || (decl->has_pose && !pq)) {
            free(j), free(pq);
            return err_msg(conn_id, MDC_PROTO_EINTERNAL, "rig", "out of memory");
        }
        for (int k = 0; k < n; k++) {
            snprintf(j[k].name, sizeof j[k].name, "%s", decl->joints[k].name);
            j[k].parent = decl->joints[k].parent;
            memcpy(j[k].offset, decl->joints[k].offset, sizeof j[k].offset);
            j[k].order = decl->joints[k].order;
            for (int a = 0; pq && a < 4; a++) pq[4 * k + a] = decl->pose_rot[4 * k + a];
        }
        double pr[3] = {decl->pose_root[0], decl->pose_root[1], decl->pose_root[2]};
        rc = mdc_rig_wire_from_joints(j, n, decl->root_joint, scale, pq, decl->has_pose ? pr : NULL,
                                      &w, &err);
        free(j), free(pq);
    }
    if (rc < 0) {
        const char *form = decl->bvh ? "rig.bvh" : "rig";
        if (rc == MDC_ENOMEM) return err_msg(conn_id, MDC_PROTO_EINTERNAL, "rig", "out of memory");
        if (rc == MDC_ERANGE) return err_msg(conn_id, MDC_PROTO_ETOO_LARGE, form, "%s", err.msg);
        if (rc == MDC_ENOTFOUND && strncmp(err.msg, "root_joint:", 11) == 0)
            return err_msg(conn_id, MDC_PROTO_EBAD_FIELD, "rig.root_joint", "%s", err.msg + 12);
        if (rc == MDC_EINVAL && strstr(err.msg, "root_joint"))
            return err_msg(conn_id, MDC_PROTO_EBAD_RIG, "rig.root_joint", "%s", err.msg);
        return err_msg(conn_id, MDC_PROTO_EBAD_RIG, rc == MDC_EPARSE ? form : "rig", "%s", err.msg);
    }
    for (int k = 0; k < w->n_joints; k++) {
        const char *nm = w->ref->joints[w->bvh_index[k]].name;
        if (strlen(nm) > MDC_PROTO_RIG_NAME_MAX || strpbrk(nm, "\"\\{}")) {
            char q[96];
            srv_log_quote(q, sizeof q, nm, strlen(nm), 40);
            mdc_rig_wire_free(w);
            return err_msg(conn_id, MDC_PROTO_EBAD_RIG, "rig.bvh",
                           "joint name %s is longer than 63 characters or holds a quote, "
                           "backslash or brace; rename it",
                           q);
        }
    }
    srv_rig_t *g = calloc(1, sizeof *g);
    if (!g) {
        mdc_rig_wire_free(w);
        return err_msg(conn_id, MDC_PROTO_EINTERNAL, "rig", "out of memory");
    }
    atomic_init(&g->refs, 1);
    g->w = w;
    if (make_reply(g) < 0) {
        srv_rig_release(g);
        return err_msg(conn_id, MDC_PROTO_EINTERNAL, "rig", "could not encode the rig reply");
    }
    g->decl = *decl; /* takes the arrays over */
    memset(decl, 0, sizeof *decl);
    *slot = g;
    srv_msg_t *m = reply_msg(conn_id, g);
    char q[96];
    srv_log(SRV_LOG_INFO, "rig declared", "conn=%llu joints=%d table=%s root=%s",
            (unsigned long long) conn_id, w->n_joints,
            srv_log_quote(q, sizeof q, w->map->name, strlen(w->map->name), 40),
            w->ref->joints[w->bvh_index[w->root_joint]].name);
    return m;
}

/* ------------------------------------------------------------------ requests */

static void clip_path(const char *what, int compose, int k, char *out, size_t n) {
    if (compose)
        snprintf(out, n, "%s.clips[%d]", what, k);
    else
        snprintf(out, n, "%s.%s", what, k ? "clip_b" : "clip_a");
}

int srv_rigconn_check(const srv_rig_t *g, const mdc_proto_request_t *q, const char *what,
                      const mdc_proto_limits_t *lim, const char *id, mdc_proto_err_t *err) {
    int compose = strcmp(what, "compose") == 0;
    if (q->n_clips < 1 || !q->clips[0].n_rig_joints) return 0;
    char path[64];
    if (!g) {
        clip_path(what, compose, 0, path, sizeof path);
        mdc_proto_err_set(err, MDC_PROTO_ENO_RIG, id,
                          "%s.rotations: this connection has declared no rig; send a rig "
                          "message first",
                          path);
        snprintf(err->path, sizeof err->path, "%s.rotations", path);
        return MDC_PROTO_ENO_RIG;
    }
    for (int k = 0; k < q->n_clips; k++) {
        clip_path(what, compose, k, path, sizeof path);
        int rc = mdc_proto_check_rig_clip(&q->clips[k], g->w->n_joints, g->w->map->scale, lim, path,
                                          id, err);
        if (rc < 0) return rc;
    }
    return 0;
}

int srv_rigconn_prepare(srv_request_t *r, mdc_error_t *err) {
    const mdc_rig_wire_t *w = r->rig->w;
    mdc_proto_request_t *q = &r->preq;
    double mr = (double) mdc_model_get_config(r->model->eng->model)->rate_hz;
    r->rig_clips = calloc((size_t) q->n_clips, sizeof *r->rig_clips);
    if (!r->rig_clips) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    r->n_rig_clips = q->n_clips;
    for (int k = 0; k < q->n_clips; k++) {
        mdc_proto_clip_t *c = &q->clips[k];
        int f0 = c->trim_first, n = c->trim_count, J = c->n_rig_joints;
        double rate = c->rate > 0 ? c->rate : mr;
        int rc = mdc_rig_wire_clip(w, c->rotations + (size_t) f0 * J * 4, c->root + (size_t) f0 * 3,
                                   n, rate, &r->rig_clips[k], err);
        mdc_motion_t *m = NULL;
        if (rc == MDC_OK) rc = mdc_bvh_to_motion(r->rig_clips[k], w->map, 0, &m, err);
        if (rc == MDC_OK && m->n_frames != n)
            rc = mdc_error_set(err, MDC_ESHAPE, "clip %d: %d frames after FK, expected %d", k,
                               m->n_frames, n);
        if (rc < 0) {
            mdc_motion_free(m);
            return mdc_error_prefix(err, rc, "clip %d on the rig", k);
        }
        free(c->frames);
        c->frames = m->pos; /* the motion's positions become the clip's frames */
        m->pos = NULL;
        mdc_motion_free(m);
        c->n_frames = n;
        c->trim_first = 0;
        c->trim_count = n;
        c->rate = rate;
    }
    return MDC_OK;
}

void srv_rig_sample_close(srv_rig_sample_t *s) {
    free(s->rot);
    free(s->root);
    memset(s, 0, sizeof *s);
}

/* The sequence of a complete's sample m (his + gap + fut frames) on the request's rig, the
 * first n_prefix rows held to prefix's (rig.h; 0: none). */
static int solve_seq(const srv_request_t *r, const mdc_motion_t *m, int his, int gap,
                     const mdc_bvh_t *prefix, int n_prefix, mdc_rig_seq_t **seq, mdc_error_t *err) {
    *seq = NULL;
    const mdc_rig_wire_t *w = r->rig->w;
    double mr = m->rate;
    const mdc_bvh_t *ca = r->rig_clips[0], *cb = r->rig_clips[1];
    /* A's frames at the model rate (mdc_motion_resample's count): the context is its tail */
    double ra = 1.0 / ca->frame_time;
    int na = fabs(ra - mr) <= 1e-9 * mr ? ca->n_frames
                                        : (int) floor((ca->n_frames - 1) * mr / ra + 1e-9) + 1;
    int fut = m->n_frames - his - gap;
    mdc_motion_t *pa = mdc_motion_slice(m, 0, his), *pg = mdc_motion_slice(m, his, gap),
                 *pb = mdc_motion_slice(m, his + gap, fut);
    mdc_rig_t *rig = NULL;
    int rc = !pa || !pg || !pb ? mdc_error_set(err, MDC_ENOMEM, "out of memory") : MDC_OK;
    if (rc == MDC_OK && fabs(mr - 50.0) > 1e-9) rc = mdc_rig_wire_rig(w, mr, &rig, err);
    if (rc == MDC_OK) {
        mdc_rig_part_t parts[3] = {
            {.pos = pa, .bvh = ca, .map = w->map, .t0 = (na - his) / mr},
            {.pos = pg},
            {.pos = pb, .bvh = cb, .map = w->map},
        };
        mdc_rig_params_t p = mdc_rig_default_params();
        p.prefix = prefix;
        p.n_prefix = n_prefix;
        rc = mdc_rig_sequence(rig ? rig : w->rig50, parts, 3, mr, &p, seq, err);
    }
    if (rc == MDC_OK && (*seq)->bvh->n_frames != m->n_frames)
        rc = mdc_error_set(err, MDC_ESHAPE, "the rig sequence has %d frames, the motion %d",
                           (*seq)->bvh->n_frames, m->n_frames);
    if (rc < 0) mdc_rig_seq_free(*seq), *seq = NULL;
    mdc_rig_free(rig);
    mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb);
    return rc;
}

/* Early frames on the rig. The early rows are the sequence solved when only A's context and
 * the E committed frames are known: the rest of the gap is held at the last committed frame
 * and B's context is the clip's own head at the model rate (what the transition holds), so
 * the gap's base rotations already run over the whole gap towards B. The final sequence holds
 * those his + E rows (rig.h n_prefix) and solves the rest on from them. The early solve is
 * made again from the same inputs at the end (e: the first his + E frames of a sample, which
 * the final motion's are bit for bit), so nothing is kept between the two. */
static int early_seq(const srv_request_t *r, const mdc_motion_t *e, int his, int gap, int fut,
                     mdc_rig_seq_t **seq, mdc_error_t *err) {
    *seq = NULL;
    int ne = e->n_frames, n = his + gap + fut;
    if (ne < his + 1 || ne > his + gap)
        return mdc_error_set(err, MDC_ESHAPE, "early frames: %d frames for context %d, gap %d", ne,
                             his, gap);
    mdc_motion_t *b = NULL;
    int rc =
        fabs(r->b->rate - e->rate) < 1e-9 ? MDC_OK : mdc_motion_resample(r->b, e->rate, &b, err);
    const mdc_motion_t *bm = b ? b : r->b;
    if (rc == MDC_OK && bm->n_frames < fut)
        rc = mdc_error_set(err, MDC_ESHAPE, "early frames: clip B has %d frames, context %d",
                           bm->n_frames, fut);
    mdc_motion_t *x = rc == MDC_OK ? mdc_motion_new(n, MDC_H36M_JOINTS, e->rate) : NULL;
    if (rc == MDC_OK && !x) rc = mdc_error_set(err, MDC_ENOMEM, "out of memory");
    if (rc == MDC_OK) {
        size_t fsz = sizeof(float) * 3 * MDC_H36M_JOINTS;
        memcpy(x->pos, e->pos, fsz * (size_t) ne);
        for (int f = ne; f < his + gap; f++)
            memcpy(mdc_motion_at(x, f, 0), mdc_motion_at(e, ne - 1, 0), fsz);
        memcpy(mdc_motion_at(x, his + gap, 0), bm->pos, fsz * (size_t) fut);
        rc = solve_seq(r, x, his, gap, NULL, 0, seq, err);
    }
    mdc_motion_free(x);
    mdc_motion_free(b);
    return rc;
}

/* Rotation rows of a sequence's first n frames and, when stats, its seams and the yardstick. */
static int sample_rows(const srv_request_t *r, const mdc_rig_seq_t *seq, int n,
                       srv_rig_sample_t *out, mdc_error_t *err) {
    const mdc_rig_wire_t *w = r->rig->w;
    int J = w->n_joints;
    out->rot = malloc(sizeof(float) * 4 * (size_t) J * (size_t) n);
    out->root = malloc(sizeof(float) * 3 * (size_t) n);
    if (!out->rot || !out->root) return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    for (int f = 0; f < n; f++)
        mdc_rig_wire_frame(w, seq->bvh, f, out->rot + (size_t) f * J * 4, out->root + 3 * f);
    out->n_frames = n, out->n_joints = J;
    return MDC_OK;
}

int srv_rigconn_solve(const srv_request_t *r, const mdc_motion_t *m, int his, int gap,
                      srv_rig_sample_t *out, mdc_error_t *err) {
    memset(out, 0, sizeof *out);
    int E = r->tr ? mdc_transition_early_frames(r->tr) : 0;
    mdc_rig_seq_t *seq = NULL;
    int rc;
    if (E > 0 && m->n_frames == his + E) {
        /* early: m is A's context and the committed frames; their rows alone, no seams */
        int h2 = 0, g2 = 0, fut = 0;
        mdc_transition_layout(r->tr, &h2, &g2, &fut);
        rc = early_seq(r, m, his, gap, fut, &seq, err);
        if (rc == MDC_OK) rc = sample_rows(r, seq, m->n_frames, out, err);
        mdc_rig_seq_free(seq);
        if (rc < 0) srv_rig_sample_close(out);
        return rc;
    }
    if (E > 0) {
        mdc_motion_t *e = mdc_motion_slice(m, 0, his + E);
        mdc_rig_seq_t *es = NULL;
        rc = e ? early_seq(r, e, his, gap, m->n_frames - his - gap, &es, err)
               : mdc_error_set(err, MDC_ENOMEM, "out of memory");
        if (rc == MDC_OK) rc = solve_seq(r, m, his, gap, es->bvh, his + E, &seq, err);
        mdc_rig_seq_free(es);
        mdc_motion_free(e);
    } else {
        rc = solve_seq(r, m, his, gap, NULL, 0, &seq, err);
    }
    if (rc == MDC_OK) rc = sample_rows(r, seq, m->n_frames, out, err);
    if (rc == MDC_OK && E > 0) {
        /* the end of the early rows, against the clips' own p95 (docs/SERVER.md) */
        mdc_rig_seam_t bs;
        double v95 = 0, a95 = 0;
        if (mdc_rig_seam_at(seq, his + E, &bs, &v95, &a95, NULL) == MDC_OK)
            srv_log(SRV_LOG_DEBUG, "rig early boundary",
                    "frame=%d vel=%.1f acc=%.0f clip_vel_p95=%.1f clip_acc_p95=%.0f ratio=%.2f",
                    his + E, bs.vel, bs.acc, v95, a95, bs.worst_ratio);
    }
    mdc_rig_rot_stats_t rs;
    memset(&rs, 0, sizeof rs);
    if (rc == MDC_OK) rc = mdc_rig_seams(seq, &rs, err);
    if (rc == MDC_OK) {
        out->n_seams = rs.n_seams < 2 ? rs.n_seams : 2;
        for (int s = 0; s < out->n_seams; s++) {
            mdc_proto_rig_seam_t *x = &out->seam[s];
            x->vel = rs.seam[s].vel;
            x->acc = rs.seam[s].acc;
            x->ratio = isfinite(rs.seam[s].worst_ratio) ? rs.seam[s].worst_ratio : 0;
            int j = rs.seam[s].worst_joint;
            snprintf(x->joint, sizeof x->joint, "%.63s", j >= 0 ? seq->bvh->joints[j].name : "");
        }
        /* the yardstick: the clips' own motion (all their frames on the rig) */
        for (int k = 0; k < 2; k++) {
            double v = 0, a = 0;
            if (mdc_rig_clip_p95(r->rig_clips[k], 0, &v, &a) == MDC_OK) {
                out->p95.vel = fmax(out->p95.vel, isfinite(v) ? v : 0);
                out->p95.acc = fmax(out->p95.acc, isfinite(a) ? a : 0);
            }
        }
    }
    mdc_rig_rot_stats_free(&rs);
    mdc_rig_seq_free(seq);
    if (rc < 0) srv_rig_sample_close(out);
    return rc;
}

int srv_rigconn_solve_parts(const srv_request_t *r, const mdc_rig_part_t *parts, int n_parts,
                            double rate, float *rot, float *root, mdc_proto_rig_seam_t *seams,
                            mdc_error_t *err) {
    const mdc_rig_wire_t *w = r->rig->w;
    int total = 0;
    for (int k = 0; k < n_parts; k++) total += parts[k].pos->n_frames;
    mdc_rig_t *rig = NULL;
    mdc_rig_seq_t *seq = NULL;
    int rc = fabs(rate - 50.0) > 1e-9 ? mdc_rig_wire_rig(w, rate, &rig, err) : MDC_OK;
    mdc_rig_params_t p = mdc_rig_default_params();
    if (rc == MDC_OK)
        rc = mdc_rig_sequence(rig ? rig : w->rig50, parts, n_parts, rate, &p, &seq, err);
    if (rc == MDC_OK && seq->bvh->n_frames != total)
        rc = mdc_error_set(err, MDC_ESHAPE, "the rig sequence has %d frames, the parts %d",
                           seq->bvh->n_frames, total);
    for (int f = 0; rc == MDC_OK && f < total; f++)
        mdc_rig_wire_frame(w, seq->bvh, f, rot + (size_t) f * w->n_joints * 4, root + 3 * f);
    mdc_rig_rot_stats_t rs;
    memset(&rs, 0, sizeof rs);
    if (rc == MDC_OK && seams) rc = mdc_rig_seams(seq, &rs, err);
    for (int s = 0; rc == MDC_OK && seams && s < rs.n_seams && s < n_parts - 1; s++) {
        mdc_proto_rig_seam_t *x = &seams[s];
        x->vel = rs.seam[s].vel;
        x->acc = rs.seam[s].acc;
        x->ratio = isfinite(rs.seam[s].worst_ratio) ? rs.seam[s].worst_ratio : 0;
        int j = rs.seam[s].worst_joint;
        snprintf(x->joint, sizeof x->joint, "%.63s", j >= 0 ? seq->bvh->joints[j].name : "");
    }
    mdc_rig_rot_stats_free(&rs);
    mdc_rig_seq_free(seq);
    mdc_rig_free(rig);
    return rc;
}

mdc_proto_rig_p95_t srv_rigconn_p95(const srv_request_t *r) {
    mdc_proto_rig_p95_t p = {0, 0};
    for (int k = 0; k < r->n_rig_clips; k++) {
        double v = 0, a = 0;
        if (mdc_rig_clip_p95(r->rig_clips[k], 0, &v, &a) == MDC_OK) {
            p.vel = fmax(p.vel, isfinite(v) ? v : 0);
            p.acc = fmax(p.acc, isfinite(a) ? a : 0);
        }
    }
    return p;
}

void srv_rigconn_request_free(srv_request_t *r) {
    for (int k = 0; r->rig_clips && k < r->n_rig_clips; k++) mdc_bvh_free(r->rig_clips[k]);
    free(r->rig_clips);
    r->rig_clips = NULL;
    r->n_rig_clips = 0;
    srv_rig_release(r->rig);
    r->rig = NULL;
}
