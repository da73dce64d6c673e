/*
 * rig.c - rigs and rotations on the wire (proto/PROTOCOL.md, minor 3) against a real mdcd
 * running the bundled model: a Bandai rig declared from its BVH hierarchy and a CMU rig,
 * clips A and B sent as the files' own local rotations, frames received as rotations on the
 * same rig (JSON and binary), with positions and foot contacts; the mapped joints' positions
 * computed from the returned rotations (forward kinematics through the same table) follow the
 * generated 17-joint motion, the rig's unmapped joints are present and move smoothly, and
 * `done` carries rotation-space seam figures. Early frames on the rig: the rotations of A's
 * context and the committed frames come before the last step, and the rest continues them
 * without a pop. Every refusal of the spec's "bad input" list is
 * answered with its code and leaves the connection usable. Skips (77) without
 * ../shared/data or the bundled model.
 */
#include <math.h>

#include "itest.h"
#include "rig_wire.h"
#include "testutil.h"

static char g_dir[256];
static mdcd_t g_d;

static const char *BANDAI_A =
    "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk-left_tired_001.bvh";
static const char *BANDAI_B =
    "data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_run_masculinity_001.bvh";
static const char *CMU_A = "data/cmu/train/03/03_01.bvh";
static const char *CMU_B = "data/cmu/train/03/03_02.bvh";

/* A BVH file, parsed, with the wire rig core makes of it (the test's own reference). */
typedef struct file {
    char *text;
    size_t len, hier_len; /* bytes up to MOTION */
    mdc_bvh_t *bvh;
    mdc_rig_wire_t *w;
} file_t;

static int file_open(const char *rel, const char *root_joint, file_t *f) {
    memset(f, 0, sizeof *f);
    f->text = itest_read_file(t_path(t_shared_dir(), rel), &f->len);
    if (!f->text) return -1;
    char *m = strstr(f->text, "MOTION");
    f->hier_len = m ? (size_t) (m - f->text) : f->len;
    mdc_error_t err = {{0}};
    if (mdc_bvh_parse(f->text, f->len, &f->bvh, &err) < 0 ||
        mdc_rig_wire_from_bvh(f->text, f->len, root_joint, 0, &f->w, &err) < 0) {
        fprintf(stderr, "%s: %s\n", rel, err.msg);
        return -2;
    }
    return 0;
}

static void file_close(file_t *f) {
    free(f->text);
    mdc_bvh_free(f->bvh);
    mdc_rig_wire_free(f->w);
}

/* Frames [first, first + n) of a file as a rotation clip on rig w (w's wire order). */
static mdc_proto_clip_t rot_clip(const mdc_rig_wire_t *w, const mdc_bvh_t *b, int first, int n) {
    mdc_proto_clip_t c;
    memset(&c, 0, sizeof c);
    c.n_frames = n;
    c.n_rig_joints = w->n_joints;
    c.rotations = malloc(sizeof(float) * 4 * (size_t) w->n_joints * (size_t) n);
    c.root = malloc(sizeof(float) * 3 * (size_t) n);
    for (int f = 0; f < n; f++)
        mdc_rig_wire_frame(w, b, first + f, c.rotations + (size_t) f * w->n_joints * 4,
                           c.root + 3 * f);
    c.rate = mdc_bvh_rate(b);
    c.trim_first = 0;
    c.trim_count = n;
    return c;
}

static char *rig_json(const char *bvh, size_t len, const char *root_joint) {
    mdc_proto_rig_t r;
    memset(&r, 0, sizeof r);
    r.bvh = strndup(bvh, len);
    r.bvh_len = len;
    r.units = -1;
    if (root_joint) snprintf(r.root_joint, sizeof r.root_joint, "%s", root_joint);
    mdc_proto_buf_t b;
    mdc_proto_buf_init(&b, 0);
    int rc = mdc_proto_encode_rig_c(&b, &r);
    free(r.bvh);
    char *s = rc == 0 ? strdup(b.data) : NULL;
    mdc_proto_buf_free(&b);
    return s;
}

static int g_early_steps, g_early_frames; /* early frames of the next complete_json */

static char *complete_json(const char *id, mdc_proto_clip_t *a, mdc_proto_clip_t *b, int gap,
                           int steps, int output, int contacts, int binary) {
    mdc_proto_request_t r = mdc_proto_request_defaults(NULL);
    mdc_proto_clip_t clips[2] = {*a, *b};
    int gaps[1] = {gap};
    r.n_clips = 2, r.clips = clips, r.n_gaps = 1, r.gaps = gaps;
    r.steps = steps, r.has_seed = 1, r.seed = 5;
    r.output = output, r.contacts = contacts;
    r.encoding = binary ? MDC_PROTO_ENC_BINARY : MDC_PROTO_ENC_JSON;
    r.chunk = 16;
    r.early_steps = g_early_steps, r.early_frames = g_early_frames;
    mdc_proto_buf_t bb;
    mdc_proto_buf_init(&bb, 0);
    int rc = mdc_proto_encode_request(&bb, MDC_PROTO_T_COMPLETE, id, &r);
    char *s = rc == 0 ? strdup(bb.data) : NULL;
    mdc_proto_buf_free(&bb);
    return s;
}

/* ------------------------------------------------------------------ collecting a stream */

typedef struct got {
    int n_frames, n_joints, his, gap;
    float *rot, *root, *pos;
    unsigned char *contacts;
    int *have_rot, *have_pos, *have_ct;
    int done, error_code;
    char error[512];
    mdc_proto_rig_seam_t seams[8];
    mdc_proto_rig_p95_t p95;
    int n_layout, layout[16];
    int n_rig_seams;
    int kind3, kind1; /* binary messages of each kind */
    double total_ms;
    int early_rot;          /* frames with rotations that came before a progress below total */
    int progress_after_rot; /* progress messages below the total after rotation frames */
} got_t;

static void got_free(got_t *g) {
    free(g->rot), free(g->root), free(g->pos), free(g->contacts);
    free(g->have_rot), free(g->have_pos), free(g->have_ct);
    memset(g, 0, sizeof *g);
}

static void take_frames(got_t *g, const mdc_proto_frames_t *f) {
    for (int i = 0; i < f->count; i++) {
        int k = f->first + i;
        if (k < 0 || k >= g->n_frames) continue;
        if (f->n_rig_joints) {
            T_CHECK(f->n_rig_joints == g->n_joints, "frames with %d joints", f->n_rig_joints);
            if (f->n_rig_joints != g->n_joints) continue;
            memcpy(g->rot + (size_t) k * g->n_joints * 4,
                   f->rotations + (size_t) i * g->n_joints * 4, sizeof(float) * 4 * g->n_joints);
            memcpy(g->root + 3 * k, f->root + 3 * i, sizeof(float) * 3);
            g->have_rot[k]++;
        }
        if (f->data) {
            memcpy(g->pos + (size_t) k * 51, f->data + (size_t) i * 51, sizeof(float) * 51);
            g->have_pos[k]++;
        }
        if (f->contacts) g->contacts[k] = f->contacts[i], g->have_ct[k]++;
    }
}

static int collect(wsc_t *c, const char *id, int n_joints, got_t *g, int timeout_ms) {
    memset(g, 0, sizeof *g);
    g->n_joints = n_joints;
    double end = itest_now() + timeout_ms * 1e-3 * itest_scale();
    while (!g->done && !g->error_code) {
        int left = (int) ((end - itest_now()) * 1e3);
        if (left <= 0) return -2;
        wsc_msg_t m;
        if (wsc_recv(c, left, &m) < 0) return -1;
        mdc_proto_smsg_t s;
        mdc_proto_err_t e;
        int rc = m.opcode == WSC_BINARY ? mdc_proto_decode_bin(m.data, m.len, NULL, &s, &e)
                 : m.opcode == WSC_TEXT ? mdc_proto_parse_server(m.data, m.len, NULL, &s, &e)
                                        : -1;
        T_CHECK(rc == 0, "unreadable reply: %s (%.120s)", e.msg,
                m.opcode == WSC_TEXT ? m.data : "");
        if (m.opcode == WSC_BINARY && rc == 0) {
            g->kind3 += m.data[5] == 3;
            g->kind1 += m.data[5] == 1;
        }
        wsc_msg_free(&m);
        if (rc < 0) continue;
        if (s.type == MDC_PROTO_T_ACCEPTED && !strcmp(s.accepted.id, id)) {
            g->n_frames = s.accepted.frames;
            int n = g->n_frames > 0 ? g->n_frames : 1;
            g->rot = calloc((size_t) n * n_joints * 4, sizeof(float));
            g->root = calloc((size_t) n * 3, sizeof(float));
            g->pos = calloc((size_t) n * 51, sizeof(float));
            g->contacts = calloc((size_t) n, 1);
            g->have_rot = calloc((size_t) n, sizeof(int));
            g->have_pos = calloc((size_t) n, sizeof(int));
            g->have_ct = calloc((size_t) n, sizeof(int));
        } else if (s.type == MDC_PROTO_T_PROGRESS && !strcmp(s.progress.id, id) && g->rot &&
                   s.progress.step < s.progress.total) {
            int nr = 0;
            for (int f = 0; f < g->n_frames; f++) nr += g->have_rot[f] > 0;
            if (nr > 0)
                g->progress_after_rot++, g->early_rot = nr > g->early_rot ? nr : g->early_rot;
        } else if (s.type == MDC_PROTO_T_FRAMES && g->rot) {
            take_frames(g, &s.frames);
        } else if (s.type == MDC_PROTO_T_DONE && !strcmp(s.done.id, id)) {
            g->done = 1;
            g->his = s.done.n_layout == 3 ? s.done.layout[0] : 0;
            g->gap = s.done.n_layout == 3 ? s.done.layout[1] : 0;
            g->total_ms = s.done.total_ms;
            g->n_layout = s.done.n_layout < 16 ? s.done.n_layout : 16;
            memcpy(g->layout, s.done.layout, sizeof(int) * (size_t) g->n_layout);
            if (s.done.rig_seams && s.done.n_seams >= 2 && s.done.n_seams <= 8) {
                g->n_rig_seams = s.done.n_seams;
                memcpy(g->seams, s.done.rig_seams, sizeof g->seams[0] * (size_t) s.done.n_seams);
                g->p95 = s.done.rig_p95[0];
            }
        } else if (s.type == MDC_PROTO_T_ERROR && s.error.has_id && !strcmp(s.error.id, id)) {
            g->error_code = s.error.code;
            snprintf(g->error, sizeof g->error, "%s", s.error.msg);
        }
        mdc_proto_smsg_free(&s);
    }
    return 0;
}

/* ------------------------------------------------------------------ checks of one result */

static double qangle(const float *a, const float *b) {
    double d = fabs((double) a[0] * b[0] + (double) a[1] * b[1] + (double) a[2] * b[2] +
                    (double) a[3] * b[3]);
    return 2 * acos(d > 1 ? 1 : d) * 180 / M_PI;
}

/* The mapped joints' positions computed from the returned rotations against the returned
 * positions (the generated motion), unit quaternions, and unmapped joints that move
 * smoothly. */
static void check_result(const char *what, const mdc_rig_wire_t *w, const got_t *g, double tol_m) {
    int n = g->n_frames, J = w->n_joints, complete = 1;
    for (int f = 0; f < n; f++) complete &= g->have_rot[f] == 1 && g->have_pos[f] == 1;
    T_CHECK(g->done && complete && n > 0, "%s: done %d, every frame once: %d (%s)", what, g->done,
            complete, g->error);
    if (!g->done || !complete) return;
    double worst_norm = 0;
    for (size_t i = 0; i < (size_t) n * J; i++) {
        const float *q = g->rot + 4 * i;
        worst_norm = fmax(worst_norm, fabs(sqrt((double) q[0] * q[0] + (double) q[1] * q[1] +
                                                (double) q[2] * q[2] + (double) q[3] * q[3]) -
                                           1));
    }
    /* FK through the table: the returned rotations as a clip on the rig, 17 points */
    mdc_error_t err = {{0}};
    mdc_bvh_t *clip = NULL;
    mdc_motion_t *m = NULL;
    T_CHECK(mdc_rig_wire_clip(w, g->rot, g->root, n, 50, &clip, &err) == 0, "%s", err.msg);
    T_CHECK(clip && mdc_bvh_to_motion(clip, w->map, 0, &m, &err) == 0, "%s", err.msg);
    double worst_gen = 0, sum_gen = 0, worst_ctx = 0;
    int cnt = 0;
    for (int f = 0; m && f < n; f++)
        for (int h = 0; h < 17; h++) {
            const float *a = m->pos + ((size_t) f * 17 + h) * 3,
                        *b = g->pos + ((size_t) f * 17 + h) * 3;
            double d = sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
            if (f >= g->his && f < g->his + g->gap)
                worst_gen = fmax(worst_gen, d), sum_gen += d, cnt++;
            else
                worst_ctx = fmax(worst_ctx, d);
        }
    /* unmapped joints: present in every frame, and inside the gap they turn no faster per
     * frame than 3x the fastest turn of any joint in the context frames (and at most 30 deg) */
    double ctx_step = 0, gap_step = 0;
    int n_unmapped = 0;
    for (int k = 0; k < J; k++) {
        if (w->mapped[k]) continue;
        n_unmapped++;
        for (int f = 1; f < n; f++) {
            double a =
                qangle(g->rot + ((size_t) (f - 1) * J + k) * 4, g->rot + ((size_t) f * J + k) * 4);
            if (f <= g->his - 1 || f > g->his + g->gap)
                ctx_step = fmax(ctx_step, a);
            else
                gap_step = fmax(gap_step, a);
        }
    }
    printf("  %s: %d frames (A %d + gap %d + B), %d joints (%d unmapped); |q| within %.1g of 1; "
           "positions from the returned rotations vs the generated motion: mean %.4f m, worst "
           "%.4f m (tol %.2f); context frames worst %.4f m; unmapped joints turn at most %.1f "
           "deg/frame in the gap (%.1f in the clips)\n",
           what, n, g->his, g->gap, J, n_unmapped, worst_norm, cnt ? sum_gen / cnt : 0, worst_gen,
           tol_m, worst_ctx, gap_step, ctx_step);
    T_CHECK(worst_norm < 1e-5, "%s: |q| off by %.3g", what, worst_norm);
    T_CHECK(m && worst_gen < tol_m, "%s: generated joints %.4f m from the motion", what, worst_gen);
    T_CHECK(m && worst_ctx < tol_m, "%s: context joints %.4f m", what, worst_ctx);
    T_CHECK(n_unmapped > 0 && gap_step <= fmax(30.0, 0) && gap_step <= fmax(3 * ctx_step, 2.0),
            "%s: unmapped joints jump %.1f deg/frame in the gap (clips %.1f)", what, gap_step,
            ctx_step);
    T_CHECK(g->n_rig_seams == 2 && isfinite(g->seams[0].acc) && g->seams[0].joint[0] &&
                g->seams[1].joint[0] && g->p95.acc > 0,
            "%s: rig seams in done (%d)", what, g->n_rig_seams);
    printf("  %s: done.rig_seams entry vel %.0f deg/s acc %.0f deg/s^2 (worst %s x%.2f), exit "
           "vel %.0f acc %.0f (worst %s x%.2f); clips' own p95 %.0f deg/s, %.0f deg/s^2\n",
           what, g->seams[0].vel, g->seams[0].acc, g->seams[0].joint, g->seams[0].ratio,
           g->seams[1].vel, g->seams[1].acc, g->seams[1].joint, g->seams[1].ratio, g->p95.vel,
           g->p95.acc);
    mdc_bvh_free(clip);
    mdc_motion_free(m);
}

/* ------------------------------------------------------------------ cases */

/* Declares f's rig on c and checks the reply against the test's own mapping. */
static int declare(wsc_t *c, const file_t *f, const char *root_joint, const char *what) {
    char *j = rig_json(f->text, f->hier_len, root_joint);
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(c, j, -1, &s, 10000);
    free(j);
    int ok = rc == 0 && s.type == MDC_PROTO_T_RIG;
    T_CHECK(ok, "%s: rig reply (type %d: %s)", what, s.type,
            s.type == MDC_PROTO_T_ERROR ? s.error.msg : "");
    if (ok) {
        int same = s.rig.n_joints == f->w->n_joints;
        for (int k = 0; same && k < s.rig.n_joints; k++)
            same = !strcmp(s.rig.names[k], f->bvh->joints[f->w->bvh_index[k]].name) &&
                   s.rig.parents[k] == f->w->parent[k];
        T_CHECK(same && s.rig.n_mapping == 17 && s.rig.n_unmapped > 0, "%s: reply joints/mapping",
                what);
        printf("  %s: rig reply: %d joints, root %s, scale %g, family '%s', pelvis from %s, "
               "%d unmapped (first %s)\n",
               what, s.rig.n_joints, s.rig.root_joint, s.rig.scale, s.rig.family,
               s.rig.mapping[0].from[0], s.rig.n_unmapped,
               s.rig.n_unmapped ? s.rig.names[s.rig.unmapped[0]] : "-");
    }
    mdc_proto_smsg_free(&s);
    return ok ? 0 : -1;
}

static void run_pair(const char *what, const char *fa, const char *fb, const char *root_joint,
                     int a0, int b0) {
    file_t A, B;
    int ra = file_open(fa, root_joint, &A), rb = ra == 0 ? file_open(fb, root_joint, &B) : -1;
    if (ra == -1 || rb == -1) {
        if (ra == 0) file_close(&A);
        T_SKIP_CASE("%s or %s not found (../shared/data)", fa, fb);
    }
    T_CHECK(ra == 0 && rb == 0, "%s: files", what);
    if (ra || rb) return;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) == 0, "connect");
    if (declare(&c, &A, root_joint, what) < 0) {
        wsc_close(&c);
        file_close(&A), file_close(&B);
        return;
    }
    /* A's tail and B's head, 1.2 s each at the files' own rate */
    int n = (int) (mdc_bvh_rate(A.bvh) * 1.2);
    mdc_proto_clip_t ca = rot_clip(A.w, A.bvh, a0, n), cb = rot_clip(A.w, B.bvh, b0, n);
    char *j = complete_json("rig-json", &ca, &cb, 30, 10, MDC_PROTO_OUT_BOTH, 1, 0);
    wsc_send_text(&c, j, -1);
    free(j);
    got_t g;
    collect(&c, "rig-json", A.w->n_joints, &g, 60000);
    char label[96];
    snprintf(label, sizeof label, "%s json", what);
    check_result(label, A.w, &g, 0.05);
    int ct_all = g.n_frames > 0, planted = 0;
    for (int f = 0; f < g.n_frames; f++) ct_all &= g.have_ct[f] == 1, planted += g.contacts[f] != 0;
    printf("  %s: contacts on every frame: %s; frames with a planted foot: %d of %d\n", label,
           ct_all ? "yes" : "no", planted, g.n_frames);
    T_CHECK(ct_all && planted > 0, "%s: contacts", label);

    /* the same request in binary: kind 3 then kind 1 per chunk, the same values */
    j = complete_json("rig-bin", &ca, &cb, 30, 10, MDC_PROTO_OUT_BOTH, 1, 1);
    wsc_send_text(&c, j, -1);
    free(j);
    got_t gb;
    collect(&c, "rig-bin", A.w->n_joints, &gb, 60000);
    double diff = INFINITY;
    if (gb.done && g.done && gb.n_frames == g.n_frames) {
        diff = 0;
        for (size_t i = 0; i < (size_t) g.n_frames * A.w->n_joints * 4; i++)
            diff = fmax(diff, fabs(g.rot[i] - gb.rot[i]));
        for (int f = 0; f < g.n_frames; f++)
            diff = fmax(diff, gb.contacts[f] != g.contacts[f] ? 1.0 : 0.0);
    }
    printf("  %s binary: %d kind-3 and %d kind-1 messages, rotations and contacts equal the "
           "JSON ones within %.2g\n",
           what, gb.kind3, gb.kind1, diff);
    T_CHECK(gb.done && gb.kind3 > 0 && gb.kind3 == gb.kind1 && diff < 1e-6, "%s: binary", what);
    got_free(&gb);
    got_free(&g);
    free(ca.rotations), free(ca.root), free(cb.rotations), free(cb.root);
    wsc_close(&c);
    file_close(&A), file_close(&B);
}

static void test_bandai(void) {
    run_pair("bandai", BANDAI_A, BANDAI_B, "Hips", 40, 10);
}

/* Early frames on a rig (PROTOCOL.md "Early frames"): output "both" and "rotations" with
 * early {steps 4, frames 10} of 12 steps. A's context and the 10 committed frames come with
 * their rotations before the last step; every frame comes once; the returned rotations follow
 * the final positions in every frame (the early ones too: what was played is the final
 * answer's); the first frame solved after the early ones turns no faster than the rest of the
 * gap (no pop; printed against the clips' p95); binary and JSON give the same rotations bit
 * for bit, and "rotations" alone the same rotations as "both". */
static void test_early(void) {
    file_t A, B;
    int ra = file_open(BANDAI_A, "Hips", &A), rb = ra == 0 ? file_open(BANDAI_B, "Hips", &B) : -1;
    if (ra == -1 || rb == -1) {
        if (ra == 0) file_close(&A);
        T_SKIP_CASE("%s or %s not found (../shared/data)", BANDAI_A, BANDAI_B);
    }
    T_CHECK(ra == 0 && rb == 0, "early: files");
    if (ra || rb) return;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) == 0, "connect");
    if (declare(&c, &A, "Hips", "early") < 0) {
        wsc_close(&c);
        file_close(&A), file_close(&B);
        return;
    }
    int n = (int) (mdc_bvh_rate(A.bvh) * 1.2), J = A.w->n_joints, E = 10;
    mdc_proto_clip_t ca = rot_clip(A.w, A.bvh, 40, n), cb = rot_clip(A.w, B.bvh, 10, n);
    got_t g[3];
    const char *ids[3] = {"early-json", "early-bin", "early-rot"};
    const int outs[3] = {MDC_PROTO_OUT_BOTH, MDC_PROTO_OUT_BOTH, MDC_PROTO_OUT_ROTATIONS};
    g_early_steps = 4, g_early_frames = E;
    for (int k = 0; k < 3; k++) {
        char *j = complete_json(ids[k], &ca, &cb, 30, 12, outs[k], 0, k == 1);
        wsc_send_text(&c, j, -1);
        free(j);
        collect(&c, ids[k], J, &g[k], 60000);
    }
    g_early_steps = g_early_frames = 0;
    check_result("early json", A.w, &g[0], 0.05);
    int his = g[0].his, P = his + E;
    for (int k = 0; k < 3; k++) {
        printf("  early %s: %d rotation frames before the last step (%d progress messages "
               "after them), context %d + %d early; done %d %s\n",
               ids[k], g[k].early_rot, g[k].progress_after_rot, g[k].his, E, g[k].done, g[k].error);
        T_CHECK(g[k].done && g[k].early_rot == P && g[k].progress_after_rot > 0,
                "%s: %d rotation frames before the last step, expected %d (done %d: %s)", ids[k],
                g[k].early_rot, P, g[k].done, g[k].error);
    }
    /* no pop: the largest per-frame turn of any joint from the last early frame to the first
     * solved after it, against the same figure elsewhere in the gap */
    double bturn = 0, gturn = 0;
    for (int f = his + 1; g[0].done && f < his + g[0].gap; f++)
        for (int k = 0; k < J; k++) {
            double a = qangle(g[0].rot + ((size_t) (f - 1) * J + k) * 4,
                              g[0].rot + ((size_t) f * J + k) * 4);
            if (f == P)
                bturn = fmax(bturn, a);
            else
                gturn = fmax(gturn, a);
        }
    double rate = 50.0;
    printf("  early: boundary (frame %d) turn at most %.2f deg/frame = %.0f deg/s; elsewhere in "
           "the gap at most %.2f deg/frame; clips' own p95 %.0f deg/s\n",
           P, bturn, bturn * rate, gturn, g[0].p95.vel);
    T_CHECK(g[0].done && bturn <= gturn, "early: boundary turn %.2f deg/frame above the gap's %.2f",
            bturn, gturn);
    int same = g[0].done && g[1].done && g[2].done && g[1].n_frames == g[0].n_frames &&
               g[2].n_frames == g[0].n_frames;
    size_t nr = same ? (size_t) g[0].n_frames * J * 4 : 0;
    same = same && !memcmp(g[0].rot, g[1].rot, nr * sizeof(float)) &&
           !memcmp(g[0].rot, g[2].rot, nr * sizeof(float)) &&
           !memcmp(g[0].root, g[1].root, (size_t) g[0].n_frames * 3 * sizeof(float));
    T_CHECK(same && g[1].kind3 > 0 && g[1].kind3 == g[1].kind1,
            "early: binary (%d kind-3, %d kind-1) or rotations-only differ from JSON", g[1].kind3,
            g[1].kind1);
    for (int k = 0; k < 3; k++) got_free(&g[k]);
    free(ca.rotations), free(ca.root), free(cb.rotations), free(cb.root);
    wsc_close(&c);
    file_close(&A), file_close(&B);
}

/* compose on a rig: three Bandai clips, rotations and positions out, streamed part by part */
static void test_compose(void) {
    file_t A, B;
    int ra = file_open(BANDAI_A, "Hips", &A), rb = ra == 0 ? file_open(BANDAI_B, "Hips", &B) : -1;
    if (ra == -1 || rb == -1) {
        if (ra == 0) file_close(&A);
        T_SKIP_CASE("Bandai files not found (../shared/data)");
    }
    if (ra || rb) return;
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) == 0, "connect");
    if (declare(&c, &A, "Hips", "compose") < 0) {
        wsc_close(&c);
        file_close(&A), file_close(&B);
        return;
    }
    int n = 36;
    mdc_proto_clip_t cl[3] = {rot_clip(A.w, A.bvh, 10, n), rot_clip(A.w, B.bvh, 20, n),
                              rot_clip(A.w, A.bvh, 80, n)};
    mdc_proto_request_t r = mdc_proto_request_defaults(NULL);
    int gaps[2] = {20, 25};
    r.n_clips = 3, r.clips = cl, r.n_gaps = 2, r.gaps = gaps;
    r.steps = 8, r.has_seed = 1, r.seed = 3, r.output = MDC_PROTO_OUT_BOTH, r.chunk = 16;
    r.contacts = 1;
    mdc_proto_buf_t bb;
    mdc_proto_buf_init(&bb, 0);
    T_CHECK(mdc_proto_encode_request(&bb, MDC_PROTO_T_COMPOSE, "rig-compose", &r) == 0, "encode");
    wsc_send_text(&c, bb.data, -1);
    mdc_proto_buf_free(&bb);
    got_t g;
    collect(&c, "rig-compose", A.w->n_joints, &g, 60000);
    int complete = g.done && g.n_frames > 0;
    int planted = 0;
    for (int f = 0; complete && f < g.n_frames; f++)
        complete = g.have_rot[f] == 1 && g.have_pos[f] == 1 && g.have_ct[f] == 1,
        planted += g.contacts[f] != 0;
    T_CHECK(complete && g.n_layout == 5 && g.n_rig_seams == 4,
            "compose: done %d (%s), layout %d, "
            "rig seams %d",
            g.done, g.error, g.n_layout, g.n_rig_seams);
    if (complete) {
        mdc_error_t err = {{0}};
        mdc_bvh_t *clip = NULL;
        mdc_motion_t *m = NULL;
        T_CHECK(mdc_rig_wire_clip(A.w, g.rot, g.root, g.n_frames, 50, &clip, &err) == 0 &&
                    mdc_bvh_to_motion(clip, A.w->map, 0, &m, &err) == 0,
                "%s", err.msg);
        double worst = 0, sum = 0;
        for (size_t i = 0; m && i < (size_t) g.n_frames * 17; i++) {
            const float *a = m->pos + 3 * i, *b = g.pos + 3 * i;
            double d = sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
            worst = fmax(worst, d), sum += d;
        }

        printf("  compose on the rig: %d frames, layout %d,%d,%d,%d,%d; positions from the "
               "returned rotations vs the streamed positions: mean %.4f m, worst %.4f m (tol "
               "0.05, clips placed by align); rig seams of junction 1: vel %.0f/%.0f deg/s; "
               "contacts on every frame, %d with a foot planted\n",
               g.n_frames, g.layout[0], g.layout[1], g.layout[2], g.layout[3], g.layout[4],
               sum / (g.n_frames * 17.0), worst, g.seams[2].vel, g.seams[3].vel, planted);
        T_CHECK(planted > 0, "compose: no contact at all");
        T_CHECK(m && worst < 0.05, "compose: worst %.4f m", worst);
        mdc_bvh_free(clip);
        mdc_motion_free(m);
    }
    got_free(&g);
    for (int k = 0; k < 3; k++) free(cl[k].rotations), free(cl[k].root);
    wsc_close(&c);
    file_close(&A), file_close(&B);
}

static void test_cmu(void) {
    run_pair("cmu", CMU_A, CMU_B, NULL, 200, 100);
}

/* ------------------------------------------------------------------ bad input */

static int alive(wsc_t *c) {
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(c, "{\"type\":\"hello\",\"version\":1}", -1, &s, 5000);
    int ok = rc == 0 && s.type == MDC_PROTO_T_HELLO && s.hello.minor == MDC_PROTO_MINOR;
    mdc_proto_smsg_free(&s);
    return ok;
}

static void expect(wsc_t *c, const char *what, const char *text, const char *code,
                   const char *needle) {
    mdc_proto_smsg_t s;
    int rc = itest_roundtrip(c, text, -1, &s, 10000);
    const char *got = rc == 0 && s.type == MDC_PROTO_T_ERROR ? mdc_proto_code_name(s.error.code)
                      : rc == 0 && s.type == MDC_PROTO_T_RIG ? "(rig reply)"
                                                             : "(none)";
    T_CHECK(!strcmp(got, code) && (!needle || (rc == 0 && strstr(s.error.msg, needle))),
            "%s: expected %s ('%s'), got %s: %s", what, code, needle ? needle : "", got,
            rc == 0 && s.type == MDC_PROTO_T_ERROR ? s.error.msg : "");
    printf("  %-34s -> %-13s %.110s\n", what, got,
           rc == 0 && s.type == MDC_PROTO_T_ERROR ? s.error.msg : "");
    mdc_proto_smsg_free(&s);
    T_CHECK(alive(c), "%s: the connection no longer answers", what);
}

/* A 22-joint humanoid joint list (the PROTOCOL.md example) with one joint changed. */
static char *joint_list(int dup_name, int cycle, int nan_offset, int extra) {
    static const char *names[22] = {
        "Hips",          "LeftUpLeg", "LeftLeg",      "LeftFoot", "LeftToeBase", "RightUpLeg",
        "RightLeg",      "RightFoot", "RightToeBase", "Spine",    "Spine1",      "Spine2",
        "Neck",          "Head",      "LeftShoulder", "LeftArm",  "LeftForeArm", "LeftHand",
        "RightShoulder", "RightArm",  "RightForeArm", "RightHand"};
    static const int par[22] = {-1, 0,  1,  2,  3,  0,  5,  6,  7,  0,  9,
                                10, 11, 12, 11, 14, 15, 16, 11, 18, 19, 20};
    static const double off[22][3] = {
        {0, 92, 0},  {9, 0, 0},   {0, -42, 0}, {0, -40, 0}, {0, -5, 12}, {-9, 0, 0},
        {0, -42, 0}, {0, -40, 0}, {0, -5, 12}, {0, 10, 0},  {0, 12, 0},  {0, 12, 0},
        {0, 14, 0},  {0, 10, 0},  {5, 10, 0},  {12, 0, 0},  {27, 0, 0},  {25, 0, 0},
        {-5, 10, 0}, {-12, 0, 0}, {-27, 0, 0}, {-25, 0, 0}};
    size_t cap = 64 * 1024 + (size_t) extra * 80;
    char *s = malloc(cap);
    size_t n = (size_t) snprintf(s, cap, "{\"type\":\"rig\",\"joints\":[");
    for (int k = 0; k < 22 + extra; k++) {
        const char *nm = k < 22 ? names[k] : "Extra";
        int p = k < 22 ? par[k] : 21;
        if (dup_name && k == 9) nm = "LeftLeg";
        if (cycle && k == 2) p = 3; /* 2 -> 3 -> 2 */
        char extra_name[32];
        if (k >= 22) snprintf(extra_name, sizeof extra_name, "Extra%d", k), nm = extra_name;
        n += (size_t) snprintf(s + n, cap - n,
                               "%s{\"name\":\"%s\",\"parent\":%d,\"offset\":[%g,%s,%g]}",
                               k ? "," : "", nm, k >= 23 ? k - 1 : p, k < 22 ? off[k][0] : 1.0,
                               nan_offset && k == 4 ? "NaN" : "0", k < 22 ? off[k][2] : 0.0);
        /* the y of every offset: written separately to keep the NaN case simple */
        if (k < 22 && !(nan_offset && k == 4)) {
            char *z = strrchr(s, '[');
            char buf[80];
            int m = snprintf(buf, sizeof buf, "[%g,%g,%g]}", off[k][0], off[k][1], off[k][2]);
            n = (size_t) (z - s);
            memcpy(z, buf, (size_t) m + 1);
            n += (size_t) m;
        }
    }
    snprintf(s + n, cap - n, "],\"root_joint\":\"Hips\",\"units\":\"cm\"}");
    return s;
}

static void test_bad_input(void) {
    wsc_t c;
    T_CHECK(wsc_connect(&c, g_d.port, MDC_PROTO_SUBPROTOCOL, 5000) == 0, "connect");
    /* rotations before any rig: a one-joint rotation clip */
    const char *rot_early = "{\"type\":\"complete\",\"id\":\"early\",\"gap\":10,"
                            "\"clip_a\":{\"rotations\":[[[1,0,0,0]]],\"root\":[[0,0,0]]},"
                            "\"clip_b\":{\"rotations\":[[[1,0,0,0]]],\"root\":[[0,0,0]]}}";
    expect(&c, "rotations before a rig", rot_early, "no_rig", "declared no rig");
    char *t = joint_list(0, 1, 0, 0);
    expect(&c, "a rig with a cycle", t, "bad_rig", "cycle");
    free(t);
    t = joint_list(1, 0, 0, 0);
    expect(&c, "duplicate joint names", t, "bad_rig", "unique");
    free(t);
    t = joint_list(0, 0, 1, 0);
    expect(&c, "a NaN offset", t, "not_finite", "offset");
    free(t);
    t = joint_list(0, 0, 0, 240);
    expect(&c, "262 joints", t, "too_large", "256");
    free(t);
    expect(&c, "not humanoid",
           "{\"type\":\"rig\",\"joints\":[{\"name\":\"Base\",\"parent\":-1,\"offset\":[0,0,0]},"
           "{\"name\":\"Arm\",\"parent\":0,\"offset\":[0,10,0]}]}",
           "bad_rig", "humanoid");
    t = joint_list(0, 0, 0, 0);
    char *bad_root = strdup(t);
    char *p = strstr(bad_root, "\"root_joint\":\"Hips\"");
    if (p) memcpy(p, "\"root_joint\":\"hips\"", 19);
    expect(&c, "root_joint not a joint", bad_root, "bad_field", "hips");
    free(bad_root);
    /* the good rig, twice (same reply), then a different one */
    mdc_proto_smsg_t s1, s2;
    int r1 = itest_roundtrip(&c, t, -1, &s1, 10000), r2 = itest_roundtrip(&c, t, -1, &s2, 10000);
    T_CHECK(r1 == 0 && r2 == 0 && s1.type == MDC_PROTO_T_RIG && s2.type == MDC_PROTO_T_RIG &&
                s1.rig.n_joints == 22 && s2.rig.n_joints == 22,
            "the same rig twice: types %d %d (%s)", s1.type, s2.type,
            s1.type == MDC_PROTO_T_ERROR ? s1.error.msg : "");
    printf("  %-34s -> rig reply both times (%d joints, family '%s', %d unmapped)\n",
           "the same rig declared twice", s1.rig.n_joints, s1.rig.family, s1.rig.n_unmapped);
    mdc_proto_smsg_free(&s1), mdc_proto_smsg_free(&s2);
    char *other = strdup(t);
    p = strstr(other, "[0,92,0]");
    if (p) memcpy(p, "[0,93,0]", 8);
    expect(&c, "a different rig on the same conn", other, "rig_conflict", "different rig");
    free(other);
    free(t);
    /* rotations for the wrong joint count, a non-unit quaternion, a root out of range */
    const char *wrong_count =
        "{\"type\":\"complete\",\"id\":\"count\",\"gap\":10,"
        "\"clip_a\":{\"rotations\":[[[1,0,0,0],[1,0,0,0]]],\"root\":[[0,0,0]]},"
        "\"clip_b\":{\"rotations\":[[[1,0,0,0],[1,0,0,0]]],\"root\":[[0,0,0]]}}";
    expect(&c, "rotations for 2 of 22 joints", wrong_count, "bad_field", "expected 22 quaternions");
    const char *not_unit = "{\"type\":\"complete\",\"id\":\"unit\",\"gap\":10,"
                           "\"clip_a\":{\"rotations\":[[[0.9,0,0,0]]],\"root\":[[0,0,0]]},"
                           "\"clip_b\":{\"rotations\":[[[1,0,0,0]]],\"root\":[[0,0,0]]}}";
    expect(&c, "a quaternion of norm 0.9", not_unit, "out_of_range", "tolerance 0.001");
    /* contacts on a position request (no rig needed) */
    itest_opt_t o = itest_default_opt();
    o.frames_a = o.frames_b = 30;
    char *pj = itest_request_json("pos-ct", &o);
    char *q = strstr(pj, "\"encoding\":\"json\"");
    T_CHECK(q != NULL, "request has an encoding field");
    if (q) {
        char *j2 = malloc(strlen(pj) + 32);
        memcpy(j2, pj, (size_t) (q - pj));
        strcpy(j2 + (q - pj), "\"contacts\":true,");
        strcat(j2, q);
        wsc_send_text(&c, j2, -1);
        free(j2);
        got_t g;
        collect(&c, "pos-ct", 1, &g, 30000);
        int all = g.done && g.n_frames > 0, rot = 0;
        for (int f = 0; all && f < g.n_frames; f++) all = g.have_ct[f] == 1 && g.have_pos[f] == 1;
        for (int f = 0; f < g.n_frames; f++) rot += g.have_rot[f];
        printf("  %-34s -> done %d, contacts on all %d frames: %s, no rotations: %s\n",
               "contacts on a position request", g.done, g.n_frames, all ? "yes" : "no",
               rot ? "no" : "yes");
        T_CHECK(all && !rot, "contacts on a position request");
        got_free(&g);
    }
    free(pj);
    wsc_close(&c);
}

int main(void) {
    char model[1024];
    snprintf(model, sizeof model, "%s", t_path(t_source_dir(), "models/default.safetensors"));
    if (access(model, R_OK) != 0) {
        printf("SKIP: the bundled model %s is not there\n", model);
        return 77;
    }
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) return 1;
    const char *extra[] = {"--workers", "1", NULL};
    if (mdcd_start(&g_d, g_dir, model, extra) < 0) return 1;
    T_RUN(test_bad_input);
    T_RUN(test_bandai);
    T_RUN(test_cmu);
    T_RUN(test_compose);
    T_RUN(test_early);
    int code = 0;
    mdcd_stop(&g_d, SIGTERM, 20000, &code);
    T_CHECK(code == 0, "mdcd exit %d", code);
    return T_DONE();
}
