/*
 * tests/unit/core/rig.c - core/rig.c: output on a full BVH rig.
 *
 * On real clips from ../shared/data (skipped when absent):
 *   - a clip's own frames, cut into A | gap | B, with the gap's true positions given as if
 *     generated: copied rows are the file's rows bit for bit; the solved gap frames' limb
 *     directions are exact and every mapped point is within 2 mm of the truth (printed);
 *   - the rotation-space seams of that reconstruction (the worst joint, and the head) are
 *     those of the real clip cut at the same frames;
 *   - retargeting Bandai clips onto the CMU rig: the rig's bones, the limb directions of the
 *     motion, and the lower ankle on the scaled motion's height;
 *   - a rig lacking a mapped joint is refused, naming it;
 *   - a held prefix (n_prefix): held rows bit for bit, the rest solved on from them with no
 *     seam (boundary rates printed against the clip's p95), n_prefix 0 bit for bit the same.
 */
#include "rig.h"

#include "skelmap.h"
#include "skeleton.h"
#include "testutil.h"

static char path_walk[1024], path_bow[1024], path_cmu[1024];

static int have_data(void) {
    const char *sh = getenv("MDC_SHARED_DIR");
    if (!sh) sh = "../shared";
    const char *d1 = "data/bandai/Bandai-Namco-Research-Motiondataset-1/data";
    snprintf(path_walk, sizeof path_walk, "%s/%s/dataset-1_walk_normal_001.bvh", sh, d1);
    snprintf(path_bow, sizeof path_bow, "%s/%s/dataset-1_bow_normal_001.bvh", sh, d1);
    snprintf(path_cmu, sizeof path_cmu, "%s/data/cmu/train/03/03_01.bvh", sh);
    FILE *f = fopen(path_walk, "rb"), *g = fopen(path_cmu, "rb"), *h = fopen(path_bow, "rb");
    int ok = f && g && h;
    if (f) fclose(f);
    if (g) fclose(g);
    if (h) fclose(h);
    return ok;
}

static mdc_motion_t *positions(const mdc_bvh_t *b, const mdc_skelmap_t *map, double rate) {
    mdc_motion_t *m = NULL;
    mdc_error_t err = {{0}};
    if (mdc_bvh_to_motion(b, map, rate, &m, &err) < 0) fprintf(stderr, "%s\n", err.msg);
    return m;
}

static double angle_deg(const float *a0, const float *a1, const float *b0, const float *b1) {
    double u[3], v[3], nu = 0, nv = 0, d = 0;
    for (int k = 0; k < 3; k++) u[k] = a1[k] - a0[k], v[k] = b1[k] - b0[k];
    for (int k = 0; k < 3; k++) nu += u[k] * u[k], nv += v[k] * v[k], d += u[k] * v[k];
    double c = d / sqrt(nu * nv);
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    return acos(c) * 180 / 3.14159265358979;
}

static const int limbs[8] = {MDC_J_R_KNEE,  MDC_J_R_ANKLE, MDC_J_L_KNEE,  MDC_J_L_ANKLE,
                             MDC_J_L_ELBOW, MDC_J_L_WRIST, MDC_J_R_ELBOW, MDC_J_R_WRIST};

/* A | gap | B cut from one clip; the gap's true positions stand in for generated ones. */
static void self_reconstruction(const char *path, const char *what) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(path, &b, &err) == 0, "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *map = NULL;
    T_CHECK(mdc_skelmap_detect(b, &map, &err) == 0, "%s", err.msg);
    mdc_rig_t *rig = NULL;
    T_CHECK(mdc_rig_new(b, map, "walk", &rig, &err) == 0, "%s", err.msg);
    if (!rig) {
        mdc_bvh_free(b);
        return;
    }
    double rate = mdc_rig_rate(rig);
    mdc_motion_t *m = positions(b, map, 0);
    T_CHECK(m && m->n_frames > 120, "clip too short");
    int na = 40, ng = 45, nb = 20, off = 30;
    mdc_motion_t *pa = mdc_motion_slice(m, off, na), *pg = mdc_motion_slice(m, off + na, ng),
                 *pb = mdc_motion_slice(m, off + na + ng, nb);
    mdc_rig_part_t parts[3] = {
        {.pos = pa, .bvh = b, .map = map, .t0 = off / rate},
        {.pos = pg},
        {.pos = pb, .bvh = b, .map = map, .t0 = (off + na + ng) / rate},
    };
    mdc_rig_seq_t *seq = NULL;
    mdc_rig_params_t p = mdc_rig_default_params();
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &p, &seq, &err) == 0, "%s", err.msg);
    if (seq) {
        int nc = b->n_channels, drop = map->drop_frames; /* rows after the table's drop */
        T_CHECK(seq->bvh->n_frames == na + ng + nb, "%d frames, expected %d", seq->bvh->n_frames,
                na + ng + nb);
        T_CHECK(seq->copied[0] && seq->copied[2], "clip parts not copied");
        T_CHECK(seq->row0[0] == off + drop && seq->row0[2] == off + na + ng + drop &&
                    seq->row0[1] == -1,
                "row0 %d %d %d", seq->row0[0], seq->row0[1], seq->row0[2]);
        T_CHECK(!memcmp(seq->bvh->values, b->values + (size_t) (off + drop) * nc,
                        (size_t) na * nc * sizeof(double)),
                "A's rows differ from the file's");
        T_CHECK(!memcmp(seq->bvh->values + (size_t) (na + ng) * nc,
                        b->values + (size_t) (off + na + ng + drop) * nc,
                        (size_t) nb * nc * sizeof(double)),
                "B's rows differ from the file's");
        /* Read back through the same table, which drops the output's first frames too. */
        mdc_motion_t *o = positions(seq->bvh, map, 0);
        double worst = 0, worst_dir = 0, sum = 0;
        int worst_j = 0;
        for (int f = na; f < na + ng; f++) {
            for (int j = 0; j < MDC_H36M_JOINTS; j++) {
                const float *x = mdc_motion_at(o, f - drop, j), *y = mdc_motion_at(m, off + f, j);
                double d = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                                (x[2] - y[2]) * (x[2] - y[2]));
                sum += d;
                if (d > worst) worst = d, worst_j = j;
            }
            for (int k = 0; k < 8; k++) {
                int j = limbs[k], pj = mdc_h36m_parents[j];
                double a = angle_deg(mdc_motion_at(o, f - drop, pj), mdc_motion_at(o, f - drop, j),
                                     mdc_motion_at(m, off + f, pj), mdc_motion_at(m, off + f, j));
                if (a > worst_dir) worst_dir = a;
            }
        }
        printf("self reconstruction on %s: %d solved frames, mapped points mean %.2f mm, worst "
               "%.2f mm (%s); limb directions worst %.4f deg\n",
               what, ng, 1000 * sum / (ng * 17), 1000 * worst, mdc_h36m_names[worst_j], worst_dir);
        /* The truth is a pose of the rig, so the fit reaches it: 0.48 mm at worst on the
         * Bandai walk, 0.31 mm on CMU 03_01 (1.64 and 0.22 mm with one driver at a time). */
        T_CHECK(worst < 0.002, "worst mapped point %.2f mm >= 2 mm", 1000 * worst);
        T_CHECK(worst_dir < 0.05, "limb direction off by %.4f deg", worst_dir);
        /* Euler curves of the generated frames run on without wraps (importers interpolate
         * channel values; a 360-degree wrap would spin a joint). Near gimbal lock, which the
         * Bandai rig's channel order reaches at the spine (middle angle 87-88 degrees in the
         * file itself), the outer angles of any continuous curve swing fast, so the bound is
         * loose; the clip's own figure is printed beside it. */
        double gen = 0, own = 0;
        for (int f = 1; f < seq->bvh->n_frames; f++)
            for (int k = 0; k < b->n_joints; k++) {
                const mdc_bvh_joint_t *jt = &b->joints[k];
                for (int c = 0; c < jt->n_channels; c++) {
                    if (jt->channel[c] < 3) continue;
                    int col = jt->first_channel + c;
                    double d = fabs(seq->bvh->values[(size_t) f * nc + col] -
                                    seq->bvh->values[(size_t) (f - 1) * nc + col]);
                    int both_gen = f - 1 >= na && f < na + ng;
                    if (both_gen)
                        gen = fmax(gen, d);
                    else if (f < na || f > na + ng)
                        own = fmax(own, fmin(d, fabs(360 - fmod(d, 360)))); /* on the circle */
                }
            }
        printf("largest frame-to-frame change of a rotation channel: generated %.1f deg, the "
               "clip's own (modulo 360) %.1f deg\n",
               gen, own);
        T_CHECK(gen < 90, "generated Euler curves jump %.1f deg (clip %.1f)", gen, own);
        mdc_rig_rot_stats_t rs;
        T_CHECK(mdc_rig_seams(seq, &rs, &err) == 0, "%s", err.msg);
        printf("rotation seams: vel %.0f/%.0f deg/s acc %.0f/%.0f deg/s^2 (worst %s/%s); clip "
               "p95 vel %.0f acc %.0f\n",
               rs.seam[0].vel, rs.seam[1].vel, rs.seam[0].acc, rs.seam[1].acc,
               b->joints[rs.seam[0].worst_joint].name, b->joints[rs.seam[1].worst_joint].name,
               rs.clip_vel_p95, rs.clip_acc_p95);
        T_CHECK(rs.n_seams == 2, "%d seams", rs.n_seams);
        /* Against the real clip cut at the same frames (its own rows through the gap): the
         * seams' worst joint, and the head, whose turn about its own axis is not in the 17
         * points (the neck point is the skull base, docs/RIGS.md) and comes from the base
         * pose blended between the clips. On CMU 03_01 the head's seam is 2.2 x the clip's
         * p95 (9,339 deg/s^2 against 4,196), but the real head there is as fast (9,478): the
         * clip's own motion at that cut, not the blend. */
        mdc_rig_seq_t truth = *seq;
        mdc_bvh_t tb = *b;
        tb.values = b->values + (size_t) (off + drop) * nc;
        tb.n_frames = na + ng + nb;
        truth.bvh = &tb;
        mdc_rig_rot_stats_t rt;
        T_CHECK(mdc_rig_seams(&truth, &rt, &err) == 0, "%s", err.msg);
        int head = mdc_bvh_find(b, map->rule[MDC_J_NECK].src[0]); /* the skull base joint */
        double *va = malloc((size_t) (na + ng + nb) * sizeof(double)),
               *aa = malloc((size_t) (na + ng + nb) * sizeof(double)),
               *at = malloc((size_t) (na + ng + nb) * sizeof(double));
        if (head >= 0 && va && aa && at && rt.n_seams == 2) {
            mdc_rig_joint_rates(seq->bvh, head, va, aa);
            mdc_rig_joint_rates(&tb, head, va, at);
            for (int sd = 0; sd < 2; sd++) {
                int sx = sd ? na + ng : na; /* first frame after the seam */
                double hs = fmax(aa[sx - 2], aa[sx - 1]), ht = fmax(at[sx - 2], at[sx - 1]);
                printf("seam %d: worst joint %.0f deg/s^2 (the real clip %.0f), %s %.0f (real "
                       "%.0f); clip p95 %.0f\n",
                       sd, rs.seam[sd].acc, rt.seam[sd].acc, b->joints[head].name, hs, ht,
                       rs.clip_acc_p95);
                T_CHECK(rs.seam[sd].acc <= 1.05 * rt.seam[sd].acc + 0.05 * rs.clip_acc_p95,
                        "seam %d acc %.0f > 1.05 x the real clip's %.0f", sd, rs.seam[sd].acc,
                        rt.seam[sd].acc);
                T_CHECK(hs <= 1.1 * ht + 0.05 * rs.clip_acc_p95,
                        "seam %d: head acc %.0f > 1.1 x the real clip's %.0f", sd, hs, ht);
            }
        }
        free(va), free(aa), free(at);
        mdc_rig_rot_stats_free(&rt);
        mdc_rig_rot_stats_free(&rs);
        mdc_motion_free(o);
    }
    mdc_rig_seq_free(seq);
    mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb), mdc_motion_free(m);
    mdc_rig_free(rig);
    mdc_bvh_free(b);
}

static void test_self_reconstruction(void) {
    self_reconstruction(path_walk, "the Bandai walk");
    self_reconstruction(path_cmu, "CMU 03_01");
}

/* Bandai walk -> bow retargeted onto the CMU rig (a different skeleton and rate). */
static void test_retarget(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *w = NULL, *bw = NULL, *c = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &w, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_bvh_load(path_bow, &bw, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_bvh_load(path_cmu, &c, &err) == 0, "%s", err.msg);
    const mdc_skelmap_t *mw = NULL, *mc = NULL;
    mdc_skelmap_detect(w, &mw, &err);
    mdc_skelmap_detect(c, &mc, &err);
    mdc_rig_t *rig = NULL;
    T_CHECK(mdc_rig_new(c, mc, "cmu", &rig, &err) == 0, "%s", err.msg);
    mdc_motion_t *a = positions(w, mw, 50), *b = positions(bw, mw, 50);
    if (!rig || !a || !b) goto out;
    T_CHECK(!mdc_rig_matches(rig, w, mw), "a Bandai clip matches the CMU rig");
    mdc_motion_t *pa = mdc_motion_slice(a, a->n_frames - 20, 20), *pb = mdc_motion_slice(b, 0, 15);
    /* A stand-in gap: the straight blend from A's last to B's first frame. */
    mdc_motion_t *pg = mdc_motion_new(30, MDC_H36M_JOINTS, 50);
    for (int f = 0; f < 30; f++)
        for (int k = 0; k < 51; k++) {
            double u = (f + 1) / 31.0;
            pg->pos[f * 51 + k] = (float) ((1 - u) * pa->pos[19 * 51 + k] + u * pb->pos[k]);
        }
    mdc_rig_part_t parts[3] = {
        {.pos = pa, .bvh = w, .map = mw, .t0 = (a->n_frames - 20) / 50.0},
        {.pos = pg},
        {.pos = pb, .bvh = bw, .map = mw},
    };
    mdc_rig_seq_t *seq = NULL;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, 50, NULL, &seq, &err) == 0, "%s", err.msg);
    if (seq) {
        double s = seq->scale[0];
        printf("retarget Bandai -> CMU rig: scale %.3f (rig legs %.3f m), %d frames at %g Hz\n", s,
               mdc_rig_leg_length(rig), seq->bvh->n_frames, mdc_rig_rate(rig));
        T_CHECK(!seq->copied[0] && s > 0.5 && s < 2, "scale %.3f", s);
        mdc_motion_t *o = positions(seq->bvh, mc, 0);
        /* Clip A's first output frame against its scaled positions: limb directions exact,
         * lower ankle on the scaled height. */
        double worst_dir = 0, worst_floor = 0;
        /* Read back through the CMU table, whose first frames are dropped as a T-pose. */
        int nA = seq->first[1], drop = mc->drop_frames;
        for (int f = drop; f < nA; f++) {
            double tm = f / mdc_rig_rate(rig) * 50;
            int fi = (int) floor(tm + 0.5);
            if (fabs(tm - fi) > 1e-6) continue; /* compare on the model's grid only */
            const float *P = pa->pos + (size_t) fi * 51;
            for (int k = 0; k < 8; k++) {
                int j = limbs[k], pj = mdc_h36m_parents[j];
                double d = angle_deg(mdc_motion_at(o, f - drop, pj), mdc_motion_at(o, f - drop, j),
                                     P + 3 * pj, P + 3 * j);
                if (d > worst_dir) worst_dir = d;
            }
            double want = s * fmin(P[3 * MDC_J_R_ANKLE + 1], P[3 * MDC_J_L_ANKLE + 1]);
            double have = fmin(mdc_motion_at(o, f - drop, MDC_J_R_ANKLE)[1],
                               mdc_motion_at(o, f - drop, MDC_J_L_ANKLE)[1]);
            if (fabs(want - have) > worst_floor) worst_floor = fabs(want - have);
        }
        printf("retargeted clip frames: limb directions worst %.4f deg, lower ankle %.2f mm "
               "from the scaled height\n",
               worst_dir, 1000 * worst_floor);
        T_CHECK(worst_dir < 0.05, "limb direction off by %.4f deg", worst_dir);
        T_CHECK(worst_floor < 0.002, "ankle %.2f mm off", 1000 * worst_floor);
        /* Every bone of every solved frame against the target it was solved for. */
        double bone_worst[MDC_H36M_JOINTS] = {0}, head_worst = 0, hipline_worst = 0;
        for (int f = drop; f < seq->bvh->n_frames; f++) {
            const float *T = seq->target + (size_t) f * 51;
            if (isnan(T[0])) continue;
            for (int j = 1; j < MDC_H36M_JOINTS; j++) {
                int pj = mdc_h36m_parents[j];
                double d = angle_deg(mdc_motion_at(o, f - drop, pj), mdc_motion_at(o, f - drop, j),
                                     T + 3 * pj, T + 3 * j);
                if (d > bone_worst[j]) bone_worst[j] = d;
            }
            const float *oth = mdc_motion_at(o, f - drop, MDC_J_THORAX),
                        *ohd = mdc_motion_at(o, f - drop, MDC_J_HEAD);
            head_worst =
                fmax(head_worst, angle_deg(oth, ohd, T + 3 * MDC_J_THORAX, T + 3 * MDC_J_HEAD));
            hipline_worst =
                fmax(hipline_worst, angle_deg(mdc_motion_at(o, f - drop, MDC_J_R_HIP),
                                              mdc_motion_at(o, f - drop, MDC_J_L_HIP),
                                              T + 3 * MDC_J_R_HIP, T + 3 * MDC_J_L_HIP));
        }
        printf("retargeted, every bone's worst direction error (deg):");
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            printf(" %s %.1f", mdc_h36m_names[j], bone_worst[j]);
        printf("\n(neck and head points mean different things in the two tables; solved: thorax "
               "-> head top worst %.4f deg, hip line worst %.4f deg)\n",
               head_worst, hipline_worst);
        T_CHECK(head_worst < 0.05 && hipline_worst < 0.05, "thorax -> head %.4f, hip line %.4f deg",
                head_worst, hipline_worst);
        /* The torso is a best fit of rigid segments (within 5 degrees); limbs are exact. */
        for (int j = 1; j < MDC_H36M_JOINTS; j++)
            if (j != MDC_J_NECK && j != MDC_J_HEAD && j != MDC_J_R_HIP && j != MDC_J_L_HIP)
                T_CHECK(bone_worst[j] < 5, "%s %.2f deg off", mdc_h36m_names[j], bone_worst[j]);
        mdc_motion_free(o);
    }
    mdc_rig_seq_free(seq);
    mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb);
out:
    mdc_motion_free(a), mdc_motion_free(b);
    mdc_rig_free(rig);
    mdc_bvh_free(w), mdc_bvh_free(bw), mdc_bvh_free(c);
}

static void test_missing_joint(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &b, &err) == 0, "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *map = mdc_skelmap_builtin("bandai");
    int k = mdc_bvh_find(b, "LowerLeg_R");
    T_CHECK(k >= 0, "no LowerLeg_R");
    if (k >= 0) snprintf(b->joints[k].name, sizeof b->joints[k].name, "Knee_R");
    mdc_rig_t *rig = NULL;
    int rc = mdc_rig_new(b, map, "broken.bvh", &rig, &err);
    printf("missing joint: %s\n", err.msg);
    T_CHECK(rc == MDC_ENOTFOUND && !rig, "rc %d", rc);
    T_CHECK(strstr(err.msg, "LowerLeg_R") && strstr(err.msg, "broken.bvh") &&
                strstr(err.msg, "--rig a"),
            "message: %s", err.msg);
    mdc_rig_free(rig);
    mdc_bvh_free(b);
}

/* A rig whose pelvis cannot move (no position channels at or above it) is refused. */
static void test_fixed_root(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &b, &err) == 0, "%s", err.msg);
    if (!b) return;
    for (int i = 0; i < b->n_joints; i++) {
        mdc_bvh_joint_t *j = &b->joints[i];
        int n = 0;
        for (int c = 0; c < j->n_channels; c++)
            if (j->channel[c] >= 3) j->channel[n++] = j->channel[c];
        j->n_channels = n; /* rotations only (the rows no longer fit; only the check runs) */
    }
    mdc_rig_t *rig = NULL;
    int rc = mdc_rig_new(b, mdc_skelmap_builtin("bandai"), "fixed.bvh", &rig, &err);
    printf("fixed root: %s\n", err.msg);
    T_CHECK(rc < 0 && !rig && strstr(err.msg, "Hips") && strstr(err.msg, "position"), "rc %d: %s",
            rc, err.msg);
    mdc_rig_free(rig);
    mdc_bvh_free(b);
}

/* Edge shapes: a lone clip part; one-frame clips around a one-frame gap; a placed clip keeps
 * every channel but the root's, and its root carries the placement. */
static void test_edges(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &b, &err) == 0, "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *map = mdc_skelmap_builtin("bandai");
    mdc_rig_t *rig = NULL;
    T_CHECK(mdc_rig_new(b, map, "walk", &rig, &err) == 0, "%s", err.msg);
    mdc_motion_t *m = positions(b, map, 0);
    if (!rig || !m) goto out;
    double r = mdc_rig_rate(rig);
    mdc_motion_t *one_a = mdc_motion_slice(m, 10, 1), *one_g = mdc_motion_slice(m, 11, 1),
                 *one_b = mdc_motion_slice(m, 12, 1), *many = mdc_motion_slice(m, 0, 40);
    mdc_rig_part_t lone = {.pos = many, .bvh = b, .map = map};
    mdc_rig_seq_t *seq = NULL;
    T_CHECK(mdc_rig_sequence(rig, &lone, 1, r, NULL, &seq, &err) == 0, "%s", err.msg);
    T_CHECK(seq && seq->bvh->n_frames == 40 && seq->copied[0], "lone clip: %d frames",
            seq ? seq->bvh->n_frames : -1);
    mdc_rig_rot_stats_t rs;
    T_CHECK(seq && mdc_rig_seams(seq, &rs, &err) == 0 && rs.n_seams == 0, "lone clip seams");
    mdc_rig_seq_free(seq), seq = NULL;
    mdc_rig_part_t tiny[3] = {{.pos = one_a}, {.pos = one_g}, {.pos = one_b}};
    T_CHECK(mdc_rig_sequence(rig, tiny, 3, r, NULL, &seq, &err) == 0, "%s", err.msg);
    T_CHECK(seq && seq->bvh->n_frames == 3, "one-frame parts: %d frames",
            seq ? seq->bvh->n_frames : -1);
    if (seq) {
        int finite = 1;
        for (size_t k = 0; k < (size_t) 3 * b->n_channels; k++)
            finite &= isfinite(seq->bvh->values[k]);
        T_CHECK(finite, "non-finite channel values");
        T_CHECK(mdc_rig_seams(seq, &rs, &err) == 0, "%s", err.msg);
        mdc_rig_rot_stats_free(&rs);
    }
    mdc_rig_seq_free(seq), seq = NULL;
    /* Placement: turned 90 degrees about +Y and moved 1 m along x. */
    mdc_motion_t *placed = mdc_motion_copy(many);
    for (int f = 0; placed && f < placed->n_frames; f++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            float *p = mdc_motion_at(placed, f, j), x = p[0], z = p[2];
            p[0] = z + 1.0f, p[2] = -x; /* yaw 90: x' = z, z' = -x */
        }
    mdc_rig_part_t pl = {.pos = placed, .bvh = b, .map = map, .yaw = 1.5707963267948966, .dx = 1};
    T_CHECK(mdc_rig_sequence(rig, &pl, 1, r, NULL, &seq, &err) == 0, "%s", err.msg);
    if (seq) {
        int nc = b->n_channels, same = 1, root_changed = 0;
        const mdc_bvh_joint_t *root = &b->joints[0];
        for (int f = 0; f < 40; f++)
            for (int c = 0; c < nc; c++) {
                double x = seq->bvh->values[(size_t) f * nc + c],
                       y = b->values[(size_t) f * nc + c];
                int is_root =
                    c >= root->first_channel && c < root->first_channel + root->n_channels;
                if (is_root)
                    root_changed |= fabs(x - y) > 1e-6;
                else
                    same &= x == y;
            }
        T_CHECK(same && root_changed, "placed rows: others same %d, root changed %d", same,
                root_changed);
        mdc_motion_t *o = positions(seq->bvh, map, 0);
        double worst = 0;
        for (int k = 0; o && k < 40 * 51; k++)
            worst = fmax(worst, fabs(o->pos[k] - placed->pos[k]));
        printf("placed clip: 17 points %.4f mm from the placed positions\n", 1000 * worst);
        T_CHECK(o && worst < 1e-4, "placed clip off by %.4f mm", 1000 * worst);
        mdc_motion_free(o);
    }
    mdc_rig_seq_free(seq);
    mdc_motion_free(placed);
    mdc_motion_free(one_a), mdc_motion_free(one_g), mdc_motion_free(one_b), mdc_motion_free(many);
out:
    mdc_motion_free(m);
    mdc_rig_free(rig);
    mdc_bvh_free(b);
}

/* A clip on the rig's hierarchy at another rate is interpolated per joint: on a 60 Hz copy
 * of a 30 Hz rig, every other output frame is a clip frame, and its 17 points are the
 * clip's. */
static void test_other_rate(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL, *fast = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &b, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_bvh_load(path_walk, &fast, &err) == 0, "%s", err.msg);
    if (!b || !fast) goto out;
    fast->frame_time = b->frame_time / 2;
    const mdc_skelmap_t *map = mdc_skelmap_builtin("bandai");
    mdc_rig_t *rig = NULL;
    T_CHECK(mdc_rig_new(fast, map, "walk at 60 Hz", &rig, &err) == 0, "%s", err.msg);
    mdc_motion_t *m = positions(b, map, 0);
    if (rig && m) {
        mdc_motion_t *part = mdc_motion_slice(m, 20, 30);
        mdc_rig_part_t pt = {.pos = part, .bvh = b, .map = map, .t0 = 20 / mdc_bvh_rate(b)};
        mdc_rig_seq_t *seq = NULL;
        T_CHECK(mdc_rig_sequence(rig, &pt, 1, mdc_bvh_rate(b), NULL, &seq, &err) == 0, "%s",
                err.msg);
        if (seq) {
            T_CHECK(!seq->copied[0] && seq->bvh->n_frames == 59, "copied %d, %d frames",
                    seq->copied[0], seq->bvh->n_frames);
            mdc_motion_t *o = positions(seq->bvh, map, 0);
            double worst = 0;
            for (int f = 0; o && f < 30; f++)
                for (int k = 0; k < 51; k++)
                    worst =
                        fmax(worst, fabs(o->pos[(size_t) 2 * f * 51 + k] - part->pos[f * 51 + k]));
            printf("other rate: clip frames of the 60 Hz output %.4f mm from the clip's\n",
                   1000 * worst);
            T_CHECK(o && worst < 1e-4, "interpolated clip off by %.4f mm", 1000 * worst);
            mdc_motion_free(o);
        }
        mdc_rig_seq_free(seq);
        mdc_motion_free(part);
    }
    mdc_motion_free(m);
    mdc_rig_free(rig);
out:
    mdc_bvh_free(b), mdc_bvh_free(fast);
}

/* A held prefix (rig.h n_prefix): the early solve of A's tail and E generated frames (the
 * rest of the gap unknown: held at the last known frame), then the whole gap solved with the
 * early rows held. The held rows are the early ones bit for bit; the rest follows the true
 * positions; the boundary moves like the rest of the gap (rates printed against the clip's
 * own p95); n_prefix 0 changes nothing, bit for bit; a bad prefix is refused. */
static void test_prefix(void) {
    mdc_error_t err = {{0}};
    mdc_bvh_t *b = NULL;
    T_CHECK(mdc_bvh_load(path_walk, &b, &err) == 0, "%s", err.msg);
    if (!b) return;
    const mdc_skelmap_t *map = NULL;
    T_CHECK(mdc_skelmap_detect(b, &map, &err) == 0, "%s", err.msg);
    mdc_rig_t *rig = NULL;
    T_CHECK(mdc_rig_new(b, map, "walk", &rig, &err) == 0, "%s", err.msg);
    if (!rig) {
        mdc_bvh_free(b);
        return;
    }
    double rate = mdc_rig_rate(rig);
    mdc_motion_t *m = positions(b, map, 0);
    int na = 40, ng = 45, nb = 20, off = 30, E = 12, P = na + E;
    mdc_motion_t *pa = mdc_motion_slice(m, off, na), *pg = mdc_motion_slice(m, off + na, ng),
                 *pb = mdc_motion_slice(m, off + na + ng, nb);
    mdc_motion_t *pe = mdc_motion_slice(m, off + na, ng); /* E known frames, then held */
    for (int f = E; f < ng; f++)
        memcpy(mdc_motion_at(pe, f, 0), mdc_motion_at(pe, E - 1, 0), sizeof(float) * 51);
    mdc_rig_part_t parts[3] = {
        {.pos = pa, .bvh = b, .map = map, .t0 = off / rate},
        {.pos = pg},
        {.pos = pb, .bvh = b, .map = map, .t0 = (off + na + ng) / rate},
    };
    mdc_rig_part_t eparts[3] = {parts[0], {.pos = pe}, parts[2]};
    mdc_rig_params_t p = mdc_rig_default_params();
    mdc_rig_seq_t *s0 = NULL, *se = NULL, *sf = NULL, *sz = NULL, *bad = NULL;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &p, &s0, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_rig_sequence(rig, eparts, 3, rate, &p, &se, &err) == 0, "%s", err.msg);
    if (!s0 || !se) goto out;
    /* a prefix given with n_prefix 0: the plain solve, bit for bit */
    mdc_rig_params_t pz = p;
    pz.prefix = se->bvh;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &pz, &sz, &err) == 0, "%s", err.msg);
    int nc = b->n_channels, n = na + ng + nb;
    T_CHECK(sz && !memcmp(sz->bvh->values, s0->bvh->values, (size_t) n * nc * sizeof(double)),
            "n_prefix 0 changed the rows");
    mdc_rig_params_t pf = p;
    pf.prefix = se->bvh;
    pf.n_prefix = P;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &pf, &sf, &err) == 0, "%s", err.msg);
    if (!sf) goto out;
    T_CHECK(!memcmp(sf->bvh->values, se->bvh->values, (size_t) P * nc * sizeof(double)),
            "held rows differ from the prefix");
    T_CHECK(memcmp(sf->bvh->values + (size_t) P * nc, se->bvh->values + (size_t) P * nc,
                   (size_t) (ng - E) * nc * sizeof(double)) != 0,
            "the frames after the prefix were not solved again");
    T_CHECK(!memcmp(sf->bvh->values + (size_t) (na + ng) * nc,
                    b->values + (size_t) (off + na + ng + map->drop_frames) * nc,
                    (size_t) nb * nc * sizeof(double)),
            "B's rows differ from the file's");
    /* the frames after the prefix follow the true positions */
    mdc_motion_t *o = positions(sf->bvh, map, 0);
    double worst = 0;
    int drop = map->drop_frames;
    for (int f = P; o && f < na + ng; f++)
        for (int j = 0; j < MDC_H36M_JOINTS; j++) {
            const float *x = mdc_motion_at(o, f - drop, j), *y = mdc_motion_at(m, off + f, j);
            double d = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                            (x[2] - y[2]) * (x[2] - y[2]));
            if (d > worst) worst = d;
        }
    mdc_motion_free(o);
    T_CHECK(worst < 0.002, "after the prefix: worst mapped point %.2f mm >= 2 mm", 1000 * worst);
    /* the boundary against the clip's own p95 and against the same frame without a prefix */
    mdc_rig_seam_t bs, b0;
    double v95 = 0, a95 = 0;
    T_CHECK(mdc_rig_seam_at(sf, P, &bs, &v95, &a95, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_rig_seam_at(s0, P, &b0, NULL, NULL, &err) == 0, "%s", err.msg);
    double gv = 0, ga = 0; /* the worst inside the held-prefix solve's gap, off the boundary */
    for (int f = na + 3; f < na + ng - 2; f++) {
        if (f >= P - 1 && f <= P + 1) continue;
        mdc_rig_seam_t x;
        if (mdc_rig_seam_at(sf, f, &x, NULL, NULL, NULL) == 0)
            gv = fmax(gv, x.vel), ga = fmax(ga, x.acc);
    }
    printf("held prefix (%d frames, %d of a %d-frame gap): boundary vel %.1f deg/s acc %.0f "
           "deg/s^2 (worst joint %s at %.2fx its own p95); clip p95 vel %.1f acc %.0f; same "
           "frame without a prefix vel %.1f acc %.0f (%.2fx); elsewhere in the gap at most vel "
           "%.1f acc %.0f; mapped points after it within %.2f mm\n",
           P, E, ng, bs.vel, bs.acc,
           bs.worst_joint >= 0 ? sf->bvh->joints[bs.worst_joint].name : "-", bs.worst_ratio, v95,
           a95, b0.vel, b0.acc, b0.worst_ratio, gv, ga, 1000 * worst);
    /* no pop: the boundary is within 1.5x what the same frame has without a prefix (or under
     * each joint's own clip p95), never above the rest of the gap */
    T_CHECK(bs.worst_ratio <= fmax(1.0, 1.5 * b0.worst_ratio),
            "boundary at %.2fx its joint's p95, %.2fx without a prefix", bs.worst_ratio,
            b0.worst_ratio);
    T_CHECK(bs.acc <= 1.5 * fmax(b0.acc, a95) && bs.acc <= ga,
            "boundary acceleration %.0f (without a prefix %.0f, p95 %.0f, gap %.0f)", bs.acc,
            b0.acc, a95, ga);
    T_CHECK(bs.vel <= 1.5 * fmax(b0.vel, v95) && bs.vel <= gv,
            "boundary velocity %.1f (without a prefix %.1f, p95 %.1f, gap %.1f)", bs.vel, b0.vel,
            v95, gv);
    /* refused: more frames than the prefix has, or than the sequence */
    mdc_rig_params_t pb2 = p;
    pb2.prefix = se->bvh;
    pb2.n_prefix = n + 1;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &pb2, &bad, &err) == MDC_EINVAL && !bad,
            "a prefix longer than the sequence was taken");
    pb2.prefix = NULL;
    pb2.n_prefix = 3;
    T_CHECK(mdc_rig_sequence(rig, parts, 3, rate, &pb2, &bad, &err) == MDC_EINVAL && !bad,
            "n_prefix without a prefix was taken");
out:
    mdc_rig_seq_free(s0), mdc_rig_seq_free(se), mdc_rig_seq_free(sf), mdc_rig_seq_free(sz);
    mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb), mdc_motion_free(pe);
    mdc_motion_free(m);
    mdc_rig_free(rig);
    mdc_bvh_free(b);
}

int main(void) {
    if (!have_data()) T_SKIP("../shared/data is absent (needs the Bandai and CMU clips)");
    T_RUN(test_self_reconstruction);
    T_RUN(test_retarget);
    T_RUN(test_missing_joint);
    T_RUN(test_fixed_root);
    T_RUN(test_edges);
    T_RUN(test_other_rate);
    T_RUN(test_prefix);
    return T_DONE();
}
