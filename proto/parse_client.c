/*
 * parse_client.c - client messages (hello, complete, compose, cancel, status) -> structs.
 *
 * Design: parse into a local message and copy it to *out only when everything validated, so
 * a failure leaves *out zeroed and frees whatever was allocated on the way: the caller never
 * sees partial state. The request id is read first (when it is a valid id) so that every
 * later error can carry it, which lets the client match the error to its request. complete
 * and compose share one request struct and one reader: complete is compose with two clips
 * named clip_a and clip_b and one gap. Unknown fields are rejected (a typo like "step" must not
 * silently run 50 steps), except "x_*" extension fields, which are ignored.
 */
#include "proto_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const samplers[] = {"ddim", "ddpm"};
static const char *const paddings[] = {"zero", "repeat", "last", "both", "linear"};
static const char *const encodings[] = {"json", "binary"};
static const char *const places[] = {"align", "translate", "none"};      /* mdc_proto_place_t */
static const char *const outputs[] = {"positions", "rotations", "both"}; /* mdc_proto_output_t */

#define NELEM(a) ((int) (sizeof(a) / sizeof((a)[0])))

/* ------------------------------------------------------------------ pieces */

static int parse_clip(mdc__pctx_t *c, const cJSON *it, mdc_proto_clip_t *clip) {
    static const char *const fields[] = {"frames", "rate", "units", "first", "count"};
    static const char *const units[] = {"m", "cm", "mm"};
    static const double scales[] = {1.0, 0.01, 0.001};
    if (!cJSON_IsObject(it))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                         "expected an object {\"frames\": [[[x, y, z] x 17] ...], \"rate\": Hz}, "
                         "got %s",
                         mdc__jtype(it));
    if (mdc__field(it, "rotations")) return mdc__parse_rot_clip(c, it, clip);
    int rc = mdc__check_fields(c, it, fields, NELEM(fields));
    if (rc < 0) return rc;
    int u = 0;
    if ((rc = mdc__get_enum(c, it, "units", units, NELEM(units), 0, &u)) < 0) return rc;
    double rate = 0;
    if (mdc__field(it, "rate") &&
        (rc = mdc__get_num(c, it, "rate", 1, c->lim->min_rate, c->lim->max_rate, 0, &rate)) < 0)
        return rc;
    const cJSON *fr = mdc__field(it, "frames");
    size_t old = mdc__push_key(c, "frames");
    if (!fr) {
        rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
    } else if (!cJSON_IsArray(fr)) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of frames, got %s",
                       mdc__jtype(fr));
    } else {
        int n = mdc__count(fr);
        if (n == 0) {
            rc = mdc__fail(c, MDC_PROTO_ERANGE, "no frames: a clip needs at least 1 frame");
        } else if (n > c->lim->max_frames) {
            rc = mdc__fail(c, MDC_PROTO_ETOO_LARGE, "%d frames, more than the limit of %d", n,
                           c->lim->max_frames);
        } else {
            float *f = malloc((size_t) n * MDC_PROTO_JOINTS * 3 * sizeof *f);
            if (!f) {
                rc = mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory for %d frames", n);
            } else {
                rc =
                    mdc__read_block(c, fr, n, MDC_PROTO_JOINTS, 3, scales[u], c->lim->max_coord, f);
                if (rc < 0)
                    free(f);
                else
                    clip->frames = f, clip->n_frames = n;
            }
        }
    }
    mdc__pop(c, old);
    if (rc < 0) return rc;
    clip->rate = rate;
    long long first = 0, count = 0;
    if ((rc = mdc__get_int(c, it, "first", 0, 0, clip->n_frames - 1, 0, &first)) < 0 ||
        (rc = mdc__get_int(c, it, "count", 0, 1, clip->n_frames - first, clip->n_frames - first,
                           &count)) < 0) {
        free(clip->frames);
        clip->frames = NULL;
        clip->n_frames = 0;
        return rc;
    }
    clip->trim_first = (int) first;
    clip->trim_count = (int) count;
    return 0;
}

static int parse_vec(mdc__pctx_t *c, const cJSON *obj, const char *key, int n, double maxabs,
                     float *out) {
    const cJSON *it = mdc__field(obj, key);
    if (!it) return 0;
    size_t old = mdc__push_key(c, key);
    int rc = 0;
    if (!cJSON_IsArray(it)) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of %d numbers, got %s", n,
                       mdc__jtype(it));
    } else if (mdc__count(it) != n) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD, "expected %d numbers, got %d", n, mdc__count(it));
    } else {
        int i = 0;
        for (const cJSON *v = it->child; v && rc == 0; v = v->next, i++) {
            size_t o2 = mdc__push_idx(c, i);
            double x;
            rc = mdc__num(c, v, &x);
            if (rc == 0 && fabs(x) > maxabs)
                rc = mdc__fail(c, MDC_PROTO_ERANGE, "%.9g is out of range [-%g, %g]", x, maxabs,
                               maxabs);
            if (rc == 0) out[i] = (float) x;
            mdc__pop(c, o2);
        }
    }
    mdc__pop(c, old);
    return rc;
}

static int parse_sensor(mdc__pctx_t *c, const cJSON *it, mdc_proto_imu_spec_t *s) {
    static const char *const fields[] = {
        "joint",       "name",        "preset",        "rate",    "mag",
        "seed",        "offset",      "rotation",      "segment", "free_accel",
        "temperature", "acc_range_g", "gyro_range_dps"};
    if (!cJSON_IsObject(it))
        return mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                         "expected an object {\"joint\": \"l_wrist\", \"preset\": \"ideal\", "
                         "\"rate\": Hz}, got %s",
                         mdc__jtype(it));
    int rc = mdc__check_fields(c, it, fields, NELEM(fields));
    if (rc < 0) return rc;
    char joint[MDC_PROTO_NAME_MAX + 1];
    if ((rc = mdc__get_str(c, it, "joint", 1, 0, NULL, joint, sizeof joint)) < 0) return rc;
    s->joint = mdc_proto_joint_index(joint);
    if (s->joint < 0) {
        size_t old = mdc__push_key(c, "joint");
        char clip[48];
        mdc__proto_clip(clip, sizeof clip, joint, strlen(joint));
        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                       "unknown joint '%s' (pelvis, r_hip, r_knee, r_ankle, l_hip, l_knee, "
                       "l_ankle, spine, thorax, neck, head, l_shoulder, l_elbow, l_wrist, "
                       "r_shoulder, r_elbow, r_wrist)",
                       clip);
        mdc__pop(c, old);
        return rc;
    }
    if ((rc = mdc__get_str(c, it, "name", 0, 2, mdc_proto_joint_names[s->joint], s->name,
                           sizeof s->name)) < 0 ||
        (rc = mdc__get_str(c, it, "preset", 0, 2, "ideal", s->preset, sizeof s->preset)) < 0)
        return rc;
    s->rate = 0;
    if (mdc__field(it, "rate") &&
        (rc = mdc__get_num(c, it, "rate", 1, c->lim->min_rate, c->lim->max_rate, 0, &s->rate)) < 0)
        return rc;
    if ((rc = mdc__get_bool(c, it, "mag", 0, 0, &s->mag)) < 0 ||
        (rc = mdc__get_seed(c, it, "seed", &s->has_seed, &s->seed)) < 0)
        return rc;
    s->offset[0] = s->offset[1] = s->offset[2] = 0.0f;
    s->rotation[0] = 1.0f;
    s->rotation[1] = s->rotation[2] = s->rotation[3] = 0.0f;
    if ((rc = parse_vec(c, it, "offset", 3, 1.0, s->offset)) < 0 ||
        (rc = parse_vec(c, it, "rotation", 4, 2.0, s->rotation)) < 0)
        return rc;
    double q = 0;
    for (int k = 0; k < 4; k++) q += (double) s->rotation[k] * s->rotation[k];
    q = sqrt(q);
    if (fabs(q - 1.0) > 1e-3) {
        size_t old = mdc__push_key(c, "rotation");
        rc = mdc__fail(c, MDC_PROTO_ERANGE,
                       "not a unit quaternion [w, x, y, z]: norm %.6g (allowed 1 +- 0.001)", q);
        mdc__pop(c, old);
        return rc;
    }
    for (int k = 0; k < 4; k++) s->rotation[k] = (float) (s->rotation[k] / q);
    s->segment = -1;
    if ((rc = mdc__get_enum(c, it, "segment", mdc_proto_segment_names, MDC_PROTO_SEGMENTS, -1,
                            &s->segment)) < 0)
        return rc;
    if ((rc = mdc__get_bool(c, it, "free_accel", 0, 0, &s->free_accel)) < 0 ||
        (rc = mdc__get_num(c, it, "temperature", 0, -60.0, 150.0, 25.0, &s->temperature)) < 0 ||
        (rc = mdc__get_num(c, it, "acc_range_g", 0, 0.0, 1000.0, 0.0, &s->acc_range_g)) < 0 ||
        (rc = mdc__get_num(c, it, "gyro_range_dps", 0, 0.0, 100000.0, 0.0, &s->gyro_range_dps)) < 0)
        return rc;
    return 0;
}

/* Fields shared by complete and compose. */
static int parse_common(mdc__pctx_t *c, const cJSON *obj, mdc_proto_request_t *r) {
    const mdc_proto_limits_t *L = c->lim;
    long long v;
    int rc;
    if ((rc = mdc__get_int(c, obj, "samples", 0, 1, L->max_samples, 1, &v)) < 0) return rc;
    r->samples = (int) v;
    long long dsteps = L->default_steps > 0 ? L->default_steps : 50;
    if (dsteps > L->max_steps) dsteps = L->max_steps;
    if ((rc = mdc__get_int(c, obj, "steps", 0, 1, L->max_steps, dsteps, &v)) < 0) return rc;
    r->steps = (int) v;
    if ((rc = mdc__get_num(c, obj, "eta", 0, 0.0, 1.0, 0.0, &r->eta)) < 0 ||
        (rc = mdc__get_num(c, obj, "temperature", 0, 0.0, 2.0, -1.0, &r->temperature)) < 0 ||
        (rc = mdc__get_seed(c, obj, "seed", &r->has_seed, &r->seed)) < 0 ||
        (rc = mdc__get_enum(c, obj, "sampler", samplers, NELEM(samplers), 0, &r->sampler)) < 0 ||
        (rc = mdc__get_enum(c, obj, "padding", paddings, NELEM(paddings), MDC_PROTO_PAD_BOTH,
                            &r->padding)) < 0 ||
        (rc = mdc__get_enum(c, obj, "encoding", encodings, NELEM(encodings), 0, &r->encoding)) < 0)
        return rc;
    if ((rc = mdc__get_int(c, obj, "context_a", 0, 0, L->max_frames, 0, &v)) < 0) return rc;
    r->context_a = (int) v;
    if ((rc = mdc__get_int(c, obj, "context_b", 0, 0, L->max_frames, 0, &v)) < 0) return rc;
    r->context_b = (int) v;
    if ((rc = mdc__get_num(c, obj, "deadline_ms", 0, 0.0, L->max_deadline_ms, 0.0,
                           &r->deadline_ms)) < 0)
        return rc;
    if ((rc = mdc__get_int(c, obj, "chunk", 0, 0, L->max_chunk, 0, &v)) < 0) return rc;
    r->chunk = (int) v;

    const cJSON *imu = mdc__field(obj, "imu");
    if (!imu) return 0;
    size_t old = mdc__push_key(c, "imu");
    if (!cJSON_IsArray(imu)) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of sensors, got %s",
                       mdc__jtype(imu));
    } else {
        int n = mdc__count(imu);
        if (n > L->max_sensors) {
            rc = mdc__fail(c, MDC_PROTO_ETOO_LARGE, "%d sensors, more than the limit of %d", n,
                           L->max_sensors);
        } else if (n > 0) {
            r->imu = calloc((size_t) n, sizeof *r->imu);
            if (!r->imu) rc = mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
            r->n_imu = r->imu ? n : 0;
            int i = 0;
            for (const cJSON *s = imu->child; s && rc == 0; s = s->next, i++) {
                size_t o2 = mdc__push_idx(c, i);
                rc = parse_sensor(c, s, &r->imu[i]);
                for (int k = 0; rc == 0 && k < i; k++)
                    if (strcmp(r->imu[k].name, r->imu[i].name) == 0)
                        rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                                       "duplicate sensor name '%s' (same as imu[%d]; give each "
                                       "sensor a distinct \"name\")",
                                       r->imu[i].name, k);
                mdc__pop(c, o2);
            }
        }
    }
    mdc__pop(c, old);
    return rc;
}

/* minor 5: "early": true, false, or {"steps": k, "frames": E} (each optional: the defaults of
 * mdc_proto_early_defaults). Needs steps and the gap, so it runs after parse_common. */
static int parse_early(mdc__pctx_t *c, const cJSON *obj, int type, mdc_proto_request_t *r) {
    const cJSON *it = mdc__field(obj, "early");
    r->early_steps = r->early_frames = 0;
    if (!it || cJSON_IsFalse(it)) return 0;
    size_t old = mdc__push_key(c, "early");
    int rc = 0;
    if (!cJSON_IsTrue(it) && !cJSON_IsObject(it)) {
        rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                       "expected true, false or an object {\"steps\", \"frames\"}, got %s",
                       mdc__jtype(it));
        goto out;
    }
    /* what cannot have early frames is refused, never silently served whole */
    if (type != MDC_PROTO_T_COMPLETE) {
        rc = mdc__fail(c, MDC_PROTO_EUNSUPPORTED,
                       "early frames are served for complete only; a compose streams each "
                       "junction when it is done");
        goto out;
    }
    if (r->sampler != MDC_PROTO_SAMPLER_DDIM) {
        rc = mdc__fail(c, MDC_PROTO_EUNSUPPORTED, "early frames need the ddim sampler");
        goto out;
    }
    /* output "rotations" and "both" are served: the early rows are held by the final solve */
    if (r->contacts) {
        rc = mdc__fail(c, MDC_PROTO_EUNSUPPORTED,
                       "early frames are not served with contacts (they are solved on the whole "
                       "transition)");
        goto out;
    }
    int gap = r->gaps[0];
    if (r->steps < 2 || gap < 2) {
        rc = mdc__fail(c, MDC_PROTO_ERANGE,
                       "early frames need steps >= 2 and gap >= 2 (steps %d, gap %d): a step "
                       "after the commit and a frame after the committed ones",
                       r->steps, gap);
        goto out;
    }
    int ks, ke;
    mdc_proto_early_defaults(r->steps, gap, &ks, &ke);
    if (cJSON_IsObject(it)) {
        static const char *const fields[] = {"steps", "frames"};
        long long v;
        if ((rc = mdc__check_fields(c, it, fields, 2)) < 0 ||
            (rc = mdc__get_int(c, it, "steps", 0, 1, r->steps - 1, ks, &v)) < 0)
            goto out;
        ks = (int) v;
        if ((rc = mdc__get_int(c, it, "frames", 0, 1, gap - 1, ke, &v)) < 0) goto out;
        ke = (int) v;
    }
    r->early_steps = ks;
    r->early_frames = ke;
out:
    mdc__pop(c, old);
    return rc;
}

static int parse_request(mdc__pctx_t *c, const cJSON *obj, int type, mdc_proto_request_t *r) {
    static const char *const complete_fields[] = {
        "type",     "id",    "clip_a",  "clip_b",  "gap",       "samples",   "steps",
        "eta",      "seed",  "sampler", "padding", "context_a", "context_b", "deadline_ms",
        "encoding", "chunk", "imu",     "output",  "contacts",  "early",     "temperature"};
    static const char *const compose_fields[] = {
        "type",  "id",      "clips",   "gaps",      "samples",   "steps",       "eta",
        "seed",  "sampler", "padding", "context_a", "context_b", "deadline_ms", "encoding",
        "chunk", "imu",     "place",   "output",    "contacts",  "early",       "temperature"};
    const mdc_proto_limits_t *L = c->lim;
    int rc = type == MDC_PROTO_T_COMPLETE
                 ? mdc__check_fields(c, obj, complete_fields, NELEM(complete_fields))
                 : mdc__check_fields(c, obj, compose_fields, NELEM(compose_fields));
    if (rc < 0) return rc;
    if (type == MDC_PROTO_T_COMPLETE) {
        r->clips = calloc(2, sizeof *r->clips);
        r->gaps = calloc(1, sizeof *r->gaps);
        if (!r->clips || !r->gaps) return mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
        r->n_clips = 2;
        r->n_gaps = 1;
        long long g;
        if ((rc = mdc__get_int(c, obj, "gap", 1, 1, L->max_gap, 0, &g)) < 0) return rc;
        r->gaps[0] = (int) g;
        static const char *const names[2] = {"clip_a", "clip_b"};
        for (int k = 0; k < 2; k++) {
            const cJSON *it = mdc__field(obj, names[k]);
            size_t old = mdc__push_key(c, names[k]);
            rc = it ? parse_clip(c, it, &r->clips[k])
                    : mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
            mdc__pop(c, old);
            if (rc < 0) return rc;
        }
    } else {
        const cJSON *clips = mdc__field(obj, "clips");
        size_t old = mdc__push_key(c, "clips");
        int n = 0;
        if (!clips)
            rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
        else if (!cJSON_IsArray(clips))
            rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE, "expected an array of clips, got %s",
                           mdc__jtype(clips));
        else if ((n = mdc__count(clips)) < 2)
            rc = mdc__fail(c, MDC_PROTO_ERANGE, "%d clips: compose needs at least 2", n);
        else if (n > L->max_clips)
            rc = mdc__fail(c, MDC_PROTO_ETOO_LARGE, "%d clips, more than the limit of %d", n,
                           L->max_clips);
        if (rc == 0) {
            r->clips = calloc((size_t) n, sizeof *r->clips);
            r->gaps = calloc((size_t) n - 1, sizeof *r->gaps);
            if (!r->clips || !r->gaps)
                rc = mdc__fail(c, MDC_PROTO_EINTERNAL, "out of memory");
            else
                r->n_clips = n, r->n_gaps = n - 1;
            int i = 0;
            for (const cJSON *it = clips->child; it && rc == 0; it = it->next, i++) {
                size_t o2 = mdc__push_idx(c, i);
                rc = parse_clip(c, it, &r->clips[i]);
                mdc__pop(c, o2);
            }
        }
        mdc__pop(c, old);
        if (rc < 0) return rc;
        /* "gaps": one integer for every junction, or an array of n - 1 integers. */
        const cJSON *gaps = mdc__field(obj, "gaps");
        old = mdc__push_key(c, "gaps");
        long long g;
        if (!gaps) {
            rc = mdc__fail(c, MDC_PROTO_EMISSING, "required field is missing");
        } else if (cJSON_IsNumber(gaps)) {
            if ((rc = mdc__int(c, gaps, 1, L->max_gap, &g)) == 0)
                for (int i = 0; i < n - 1; i++) r->gaps[i] = (int) g;
        } else if (!cJSON_IsArray(gaps)) {
            rc = mdc__fail(c, MDC_PROTO_EBAD_TYPE,
                           "expected an integer or an array of %d integers, got %s", n - 1,
                           mdc__jtype(gaps));
        } else if (mdc__count(gaps) != n - 1) {
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                           "expected %d gaps (one per junction of %d clips), got %d", n - 1, n,
                           mdc__count(gaps));
        } else {
            int i = 0;
            for (const cJSON *it = gaps->child; it && rc == 0; it = it->next, i++) {
                size_t o2 = mdc__push_idx(c, i);
                if ((rc = mdc__int(c, it, 1, L->max_gap, &g)) == 0) r->gaps[i] = (int) g;
                mdc__pop(c, o2);
            }
        }
        mdc__pop(c, old);
        if (rc < 0) return rc;
        if ((rc = mdc__get_enum(c, obj, "place", places, NELEM(places), MDC_PROTO_PLACE_ALIGN,
                                &r->place)) < 0)
            return rc;
    }
    /* minor 3: all clips positions or all rotations; what frames replies carry */
    for (int i = 1; i < r->n_clips; i++)
        if (!!r->clips[i].n_rig_joints != !!r->clips[0].n_rig_joints) {
            size_t old = mdc__push_key(c, type == MDC_PROTO_T_COMPLETE ? "clip_b" : "clips");
            if (type != MDC_PROTO_T_COMPLETE) mdc__push_idx(c, i);
            rc = mdc__fail(c, MDC_PROTO_EBAD_FIELD,
                           "a %s clip after a %s clip; all clips of a request are rotations or "
                           "all are positions",
                           r->clips[i].n_rig_joints ? "rotation" : "position",
                           r->clips[0].n_rig_joints ? "rotation" : "position");
            mdc__pop(c, old);
            return rc;
        }
    int rot = r->clips[0].n_rig_joints > 0;
    if ((rc = mdc__get_enum(c, obj, "output", outputs, NELEM(outputs),
                            rot ? MDC_PROTO_OUT_ROTATIONS : MDC_PROTO_OUT_POSITIONS, &r->output)) <
            0 ||
        (rc = mdc__get_bool(c, obj, "contacts", 0, 0, &r->contacts)) < 0)
        return rc;
    if (!rot && r->output != MDC_PROTO_OUT_POSITIONS) {
        size_t old = mdc__push_key(c, "output");
        rc = mdc__fail(c, MDC_PROTO_EUNSUPPORTED,
                       "\"%s\" needs rotation clips on a declared rig (PROTOCOL.md, rigs and "
                       "rotations); position clips give \"positions\"",
                       mdc_proto_output_name(r->output));
        mdc__pop(c, old);
        return rc;
    }
    if ((rc = parse_common(c, obj, r)) < 0) return rc;
    return parse_early(c, obj, type, r);
}

/* ------------------------------------------------------------------ entry */

int mdc_proto_parse_client(const char *buf, size_t len, const mdc_proto_limits_t *lim,
                           mdc_proto_msg_t *out, mdc_proto_err_t *err) {
    mdc_proto_limits_t dl;
    mdc_proto_err_t scratch;
    if (!lim) dl = mdc_proto_default_limits(), lim = &dl;
    if (!err) err = &scratch;
    memset(err, 0, sizeof *err);
    memset(out, 0, sizeof *out);
    mdc__pctx_t c = {.lim = lim, .err = err, .strict = 1};
    cJSON *root = NULL;
    int rc = mdc__json_parse(&c, buf, len, &root);
    if (rc < 0) return rc;

    mdc_proto_msg_t m;
    memset(&m, 0, sizeof m);
    mdc__set_root(&c, "message");
    if (!cJSON_IsObject(root)) {
        rc = mdc__fail(&c, MDC_PROTO_EBAD_JSON, "expected a JSON object {\"type\": ...}, got %s",
                       mdc__jtype(root));
        goto done;
    }
    /* The id first, so later errors can name the request. */
    const cJSON *idv = mdc__field(root, "id");
    if (idv && cJSON_IsString(idv) && idv->valuestring && mdc__proto_valid_id(idv->valuestring)) {
        snprintf(err->id, sizeof err->id, "%s", idv->valuestring);
        err->has_id = 1;
    }
    const cJSON *tv = mdc__field(root, "type");
    if (!tv) {
        rc = mdc__fail(&c, MDC_PROTO_EMISSING,
                       "no \"type\" field (hello, complete, compose, "
                       "cancel, status, rig)");
        goto done;
    }
    if (!cJSON_IsString(tv) || !tv->valuestring) {
        mdc__push_key(&c, "type");
        rc = mdc__fail(&c, MDC_PROTO_EBAD_TYPE, "expected a string, got %s", mdc__jtype(tv));
        goto done;
    }
    const char *t = tv->valuestring;
    if (strcmp(t, "hello") == 0)
        m.type = MDC_PROTO_T_HELLO;
    else if (strcmp(t, "complete") == 0)
        m.type = MDC_PROTO_T_COMPLETE;
    else if (strcmp(t, "compose") == 0)
        m.type = MDC_PROTO_T_COMPOSE;
    else if (strcmp(t, "cancel") == 0)
        m.type = MDC_PROTO_T_CANCEL;
    else if (strcmp(t, "status") == 0)
        m.type = MDC_PROTO_T_STATUS;
    else if (strcmp(t, "rig") == 0)
        m.type = MDC_PROTO_T_RIG;
    else {
        char clip[48];
        mdc__proto_clip(clip, sizeof clip, t, strlen(t));
        mdc__push_key(&c, "type");
        rc = mdc__fail(&c, MDC_PROTO_EUNKNOWN_TYPE,
                       "unknown message type '%s' (client messages: hello, complete, compose, "
                       "cancel, status, rig)",
                       clip);
        goto done;
    }
    mdc__set_root(&c, t);

    switch (m.type) {
    case MDC_PROTO_T_HELLO: {
        static const char *const f[] = {"type", "client", "version", "minor"};
        long long ver, minor;
        if ((rc = mdc__check_fields(&c, root, f, NELEM(f))) < 0 ||
            (rc = mdc__get_str(&c, root, "client", 0, 0, "", m.hello.client,
                               sizeof m.hello.client)) < 0 ||
            (rc = mdc__get_int(&c, root, "version", 1, 0, 65535, 0, &ver)) < 0 ||
            (rc = mdc__get_int(&c, root, "minor", 0, 0, 65535, 0, &minor)) < 0)
            break;
        if (ver != MDC_PROTO_VERSION) {
            mdc__push_key(&c, "version");
            rc = mdc__fail(&c, MDC_PROTO_EVERSION,
                           "protocol version %lld is not supported; this server speaks %s "
                           "(version %d)",
                           ver, MDC_PROTO_SUBPROTOCOL, MDC_PROTO_VERSION);
            break;
        }
        m.hello.version = (int) ver;
        m.hello.minor = (int) minor;
        break;
    }
    case MDC_PROTO_T_CANCEL:
    case MDC_PROTO_T_STATUS: {
        static const char *const f[] = {"type", "id"};
        if ((rc = mdc__check_fields(&c, root, f, NELEM(f))) < 0) break;
        rc = mdc__get_str(&c, root, "id", m.type == MDC_PROTO_T_CANCEL, 1, "", m.id, sizeof m.id);
        break;
    }
    case MDC_PROTO_T_COMPLETE:
    case MDC_PROTO_T_COMPOSE:
        if ((rc = mdc__get_str(&c, root, "id", 1, 1, "", m.id, sizeof m.id)) < 0) break;
        rc = parse_request(&c, root, m.type, &m.req);
        break;
    case MDC_PROTO_T_RIG:
        rc = mdc__parse_rig(&c, root, &m.rig);
        break;
    }
done:
    cJSON_Delete(root);
    if (rc < 0) {
        mdc_proto_request_free(&m.req);
        mdc_proto_rig_free(&m.rig);
        MDC_PROTO_ASSERT(err->code == rc && err->msg[0]);
        return rc;
    }
    *out = m;
    return 0;
}
