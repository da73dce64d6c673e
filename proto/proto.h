/*
 * proto.h - the mdcd wire protocol "mdc.v1": message structs <-> JSON text and binary frames.
 *
 * Pure functions, no I/O, no threads, no dependency on core/: frames are float arrays
 * (count, 17, 3) in metres, IMU chunks are float arrays (count, channels). PROTOCOL.md is the
 * normative description of every message; this header is its C face.
 *
 * Server side (mdcd), per incoming WebSocket text message:
 *
 *   mdc_proto_limits_t lim = mdc_proto_default_limits();   // then apply the server config
 *   mdc_proto_msg_t msg;  mdc_proto_err_t perr;
 *   if (mdc_proto_parse_client(data, len, &lim, &msg, &perr) < 0) {
 *       mdc_proto_buf_t b;  mdc_proto_buf_init(&b, LWS_PRE);
 *       mdc_proto_encode_error(&b, &perr);      // {"type":"error","id":...,"code":...}
 *       ... lws_write(wsi, (unsigned char *) b.data, b.len, LWS_WRITE_TEXT) ...
 *       mdc_proto_buf_free(&b);                 // the connection stays usable
 *   } else {
 *       switch (msg.type) { case MDC_PROTO_T_COMPLETE: ... msg.req.clips[0] is clip A ... }
 *       mdc_proto_msg_free(&msg);               // or keep it: it owns its arrays
 *   }
 *   // replies: mdc_proto_encode_accepted / _progress / _frames / _imu / _done / _status /
 *   // _hello; frames and IMU also as binary: mdc_proto_encode_frames_bin / _imu_bin.
 *   // server-made errors: mdc_proto_err_set(&perr, MDC_PROTO_EBUSY, id, "queue full (%d)", n)
 *
 * Client side (test client, mdc-load, mdc-stream): build requests with mdc_proto_encode_hello_c
 * / _request / _cancel / _status_c, decode replies with mdc_proto_parse_server (text) and
 * mdc_proto_decode_bin (binary), then mdc_proto_smsg_free.
 *
 * Return values: 0 on success, else a negative mdc_proto_code_t (MDC_PROTO_E*), whose wire
 * name ("bad_json", "out_of_range", ...) is mdc_proto_code_name(). A failing parse leaves
 * *out zeroed (nothing to free, no partial state) and fills *err: the code, the request id
 * when it could be read, the JSON path of the offending value and a message that names it
 * ("complete.clip_a.frames[3][16][2]: expected a finite number, got NaN").
 *
 * Memory: a parsed message owns its arrays until mdc_proto_msg_free / mdc_proto_smsg_free
 * (both accept zeroed structs and may be called twice). Encoder inputs are borrowed; each
 * encoder writes one whole message into a growable mdc_proto_buf_t, replacing what it held,
 * with `headroom` bytes kept in front of data (LWS_PRE); reuse one buffer per connection.
 *
 * Threads: every function is reentrant on distinct arguments. (cJSON's parser writes one
 * global error slot; proto never reads it, so concurrent parses are safe in practice, though
 * ThreadSanitizer may report it.) Numbers are formatted in the "C" numeric locale: do not
 * change LC_NUMERIC in programs that use proto.
 */
#ifndef MDC_PROTO_H
#define MDC_PROTO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------ version and sizes */

#define MDC_PROTO_SUBPROTOCOL "mdc.v1" /* Sec-WebSocket-Protocol name */
#define MDC_PROTO_VERSION     1        /* major: bumps only for incompatible changes */
#define MDC_PROTO_MINOR                                                                            \
    5 /* minor: new optional fields / messages (1: compose                                         \
       * served, its "place" field; 2: model_fault; 3: rigs,                                       \
       * rotation clips and frames, contacts, rig seams, the                                       \
       * token as a subprotocol value; 4: quality.feet in                                          \
       * done; 5: early frames, the "early" field) */

#define MDC_PROTO_JOINTS   17 /* Human3.6M layout, names below */
#define MDC_PROTO_ID_MAX   64 /* request id: 1..64 chars of [A-Za-z0-9_.:-] */
#define MDC_PROTO_NAME_MAX 64 /* client/server/model names, printable ASCII */
/* sensor label and preset name: 1..31 chars of [A-Za-z0-9_.-] (core/imu.h MDC_IMU_NAME_MAX is
 * 32 with the NUL) */
#define MDC_PROTO_SENSOR_MAX  31
#define MDC_PROTO_MAX_PRESETS 32

/* Joint names on the wire and their parents (-1 for the pelvis); same order and values as
 * core/skeleton.h (a unit test checks it), copied so proto does not depend on core. */
extern const char *const mdc_proto_joint_names[MDC_PROTO_JOINTS];
extern const int mdc_proto_joint_parents[MDC_PROTO_JOINTS];
/* Index for a wire joint name, or -1. */
int mdc_proto_joint_index(const char *name);

/* Body segments an IMU can follow, in core/imu.h's mdc_imu_segment_t order (a test checks). */
#define MDC_PROTO_SEGMENTS 15
extern const char *const mdc_proto_segment_names[MDC_PROTO_SEGMENTS];
int mdc_proto_segment_index(const char *name);

/* ------------------------------------------------------------------ error codes */

/* X(NAME, value, "wire_code", "meaning"). The wire codes are stable: never renamed or reused.
 * "Sent by" is documented in PROTOCOL.md. */
#define MDC_PROTO_CODE_MAP(X)                                                                      \
    X(OK, 0, "ok", "success")                                                                      \
    X(EBAD_JSON, -1, "bad_json", "not a JSON object (syntax error, trailing bytes, not UTF-8)")    \
    X(EBAD_TYPE, -2, "bad_type", "a field has the wrong JSON type")                                \
    X(EBAD_FIELD, -3, "bad_field", "unknown or duplicate field, or a value not allowed")           \
    X(EMISSING, -4, "missing_field", "a required field is absent")                                 \
    X(ERANGE, -5, "out_of_range", "a number is outside its documented range")                      \
    X(ENOT_FINITE, -6, "not_finite", "NaN, Infinity or a number too large for its type")           \
    X(ETOO_LARGE, -7, "too_large", "message, array or request larger than the limits")             \
    X(EUNKNOWN_TYPE, -8, "unknown_type", "the message type is not known")                          \
    X(EVERSION, -9, "unsupported_version", "protocol version not supported")                       \
    X(EUNSUPPORTED, -10, "unsupported", "a valid request this server does not offer")              \
    X(EBUSY, -11, "busy", "the request queue is full; retry later")                                \
    X(ECANCELLED, -12, "cancelled", "the request was cancelled by the client")                     \
    X(EDEADLINE, -13, "deadline", "the request's deadline passed")                                 \
    X(ESHUTDOWN, -14, "shutting_down", "the server is draining")                                   \
    X(EUNKNOWN_ID, -15, "unknown_id", "no request with that id on this connection")                \
    X(EDUP_ID, -16, "duplicate_id", "a request with that id is still running")                     \
    X(EINTERNAL, -17, "internal", "server-side failure (out of memory, model error)")              \
    X(EBAD_BINARY, -18, "bad_binary", "a binary message is malformed")                             \
    X(ELIMIT, -19, "limit", "per-connection limit reached (requests in flight, output)")           \
    X(EMODEL_FAULT, -20, "model_fault", "the model produced NaN or Inf while sampling")            \
    X(EBAD_RIG, -21, "bad_rig", "a rig declaration that cannot be used (tree, names, mapping)")    \
    X(ERIG_CONFLICT, -22, "rig_conflict", "a second, different rig on the same connection")        \
    X(ENO_RIG, -23, "no_rig", "rotation clips on a connection that declared no rig")

typedef enum mdc_proto_code {
#define MDC_PROTO_CODE_ENUM_(name, value, wire, msg) MDC_PROTO_##name = value,
    MDC_PROTO_CODE_MAP(MDC_PROTO_CODE_ENUM_)
#undef MDC_PROTO_CODE_ENUM_
} mdc_proto_code_t;

#define MDC_PROTO_CODE_COUNT 24 /* entries in the table (0 .. -23) */

/* Wire name ("bad_json") for a code; "internal" for values not in the table. */
const char *mdc_proto_code_name(int code);
/* One-line meaning for a code. */
const char *mdc_proto_code_text(int code);
/* Code for a wire name, or 1 (not a code) when unknown. */
int mdc_proto_code_parse(const char *wire);

typedef struct mdc_proto_err {
    int code;                      /* MDC_PROTO_E* (negative), 0 when no error */
    int has_id;                    /* 1 when id holds the request id */
    char id[MDC_PROTO_ID_MAX + 1]; /* request id, if it could be read */
    char path[128];                /* JSON path of the offending value, "" if none */
    char msg[512];                 /* "path: what was wrong", ready to show */
} mdc_proto_err_t;

/* Fills err (code, id or NULL, formatted message; path cleared) and returns code. err may be
 * NULL. Servers use it for their own errors (busy, deadline, ...). */
int mdc_proto_err_set(mdc_proto_err_t *err, int code, const char *id, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* ------------------------------------------------------------------ limits */

/* Bounds a parse. The server fills it from its config and sends it in its hello. A parse
 * never allocates more than about max_message_bytes * 70 (cJSON nodes) plus the frames. */
typedef struct mdc_proto_limits {
    size_t max_message_bytes;  /* text message size (1 MiB) */
    int max_frames;            /* frames per input clip (1000) */
    int max_gap;               /* generated frames per gap at the model rate (1000) */
    int max_samples;           /* samples per request (16) */
    int max_steps;             /* sampler steps (1000) */
    int max_sensors;           /* IMU sensors per request (16) */
    int max_clips;             /* clips in a compose request (64); complete uses 2 */
    double min_rate, max_rate; /* clip and sensor rates in Hz (1, 1000) */
    double max_coord;          /* |x|,|y|,|z| after unit scaling, metres (100) */
    double max_deadline_ms;    /* (600000) */
    int max_chunk;             /* frames per reply message the client may ask for (1000) */
    int default_steps;         /* filled in when a request has no "steps" (50) */
    /* Informational, sent in the server hello (not used by the parser): */
    int queue_size;    /* requests the server queues before answering busy (64) */
    int max_in_flight; /* requests one connection may have queued or running (16) */
} mdc_proto_limits_t;

mdc_proto_limits_t mdc_proto_default_limits(void);

/* ------------------------------------------------------------------ message types */

typedef enum mdc_proto_type {
    MDC_PROTO_T_NONE = 0,
    /* client -> server ("hello" and "status" are also server replies) */
    MDC_PROTO_T_HELLO,
    MDC_PROTO_T_COMPLETE,
    MDC_PROTO_T_COMPOSE, /* many clips and gaps, served since minor version 1 */
    MDC_PROTO_T_CANCEL,
    MDC_PROTO_T_STATUS,
    /* server -> client */
    MDC_PROTO_T_ACCEPTED,
    MDC_PROTO_T_PROGRESS,
    MDC_PROTO_T_FRAMES,
    MDC_PROTO_T_IMU,
    MDC_PROTO_T_DONE,
    MDC_PROTO_T_ERROR,
    MDC_PROTO_T_RIG, /* (minor 3) client: a rig declaration; server: the mapping made */
} mdc_proto_type_t;

/* "complete" for MDC_PROTO_T_COMPLETE ...; "none" when unknown. */
const char *mdc_proto_type_name(int type);

typedef enum mdc_proto_sampler {
    MDC_PROTO_SAMPLER_DDIM = 0, /* same values as core's mdc_sampler_kind_t */
    MDC_PROTO_SAMPLER_DDPM = 1,
} mdc_proto_sampler_t;

/* Same values and names as core's mdc_pad_t / mdc_pad_parse: "zero", "repeat", "last",
 * "both", "linear". */
typedef enum mdc_proto_pad {
    MDC_PROTO_PAD_ZERO = 0,
    MDC_PROTO_PAD_REPEAT = 1,
    MDC_PROTO_PAD_LAST = 2,
    MDC_PROTO_PAD_BOTH = 3,
    MDC_PROTO_PAD_LINEAR = 4,
} mdc_proto_pad_t;

typedef enum mdc_proto_encoding {
    MDC_PROTO_ENC_JSON = 0,   /* frames / imu as JSON text messages */
    MDC_PROTO_ENC_BINARY = 1, /* frames / imu as binary messages (layout below) */
} mdc_proto_encoding_t;

/* compose "place": how each clip is put after the previous one (core/compose.h). Zero is the
 * default, so a request struct built by hand (or by an encoder that omits the field) aligns. */
typedef enum mdc_proto_place {
    MDC_PROTO_PLACE_ALIGN = 0,     /* "align": moved and turned to continue the previous clip */
    MDC_PROTO_PLACE_TRANSLATE = 1, /* "translate": moved on the ground plane only */
    MDC_PROTO_PLACE_NONE = 2,      /* "none": clips stay where they are */
} mdc_proto_place_t;

const char *mdc_proto_sampler_name(int s); /* "ddim", "ddpm" */
const char *mdc_proto_pad_name(int p);
const char *mdc_proto_encoding_name(int e); /* "json", "binary" */

/* ------------------------------------------------------------------ client messages */

typedef struct mdc_proto_hello {
    char client[MDC_PROTO_NAME_MAX + 1]; /* "mdc-stream/0.1", "" if not given */
    int version;                         /* protocol major the client speaks (1) */
    int minor;                           /* its minor, 0 if not given */
} mdc_proto_hello_t;

/* One input clip. frames is (n_frames, 17, 3) float metres (units already applied), +Y up.
 * A rotation clip (minor 3, n_rig_joints > 0) has rotations and root instead and frames NULL
 * (the server fills frames by forward kinematics through the connection's rig). */
typedef struct mdc_proto_clip {
    int n_frames;
    float *frames;              /* owned by the message */
    int n_rig_joints;           /* 0: a position clip; else quaternions per frame */
    float *rotations;           /* (n_frames, n_rig_joints, 4) w x y z, unit (normalised) */
    float *root;                /* (n_frames, 3) the rig's root_joint position, rig units */
    double rate;                /* Hz; 0 = not given (the model rate) */
    int trim_first, trim_count; /* frames [first, first + count) of the clip are used; the
                                 * parser sets first 0, count n_frames when not given */
} mdc_proto_clip_t;

/* A virtual IMU sensor wanted by the request. */
typedef struct mdc_proto_imu_spec {
    char name[MDC_PROTO_SENSOR_MAX + 1];   /* label in "imu" replies; default the joint name;
                                            * unique within the request */
    int joint;                             /* 0..16: segment ending at this joint (l_wrist:
                                            * the left forearm at the wrist) */
    char preset[MDC_PROTO_SENSOR_MAX + 1]; /* hardware model, default "ideal"; the server
                                            * checks it is one of its presets */
    double rate;                           /* Hz; 0 = the output frame rate */
    int mag;                               /* 1: also a magnetometer (9 channels, else 6) */
    int has_seed;
    uint64_t seed;      /* noise seed; default derived from the request */
    float offset[3];    /* sensor position in the segment frame, metres */
    float rotation[4];  /* mounting rotation quaternion w, x, y, z (unit):
                         * sensor axes in the segment frame */
    int segment;        /* -1: the joint's default segment (core: mdc_imu_default_segment),
                         * else an index into mdc_proto_segment_names */
    int free_accel;     /* 1: world-frame free acceleration instead of specific force */
    double temperature; /* degC of the part (25) */
    double acc_range_g, gyro_range_dps; /* full scale override; 0 = the preset's */
} mdc_proto_imu_spec_t;

/* A "complete" (n_clips == 2, n_gaps == 1: clip A, gap, clip B) or "compose" (n_clips >= 2,
 * n_gaps == n_clips - 1) request. Every field is filled: absent optional fields get the
 * documented defaults. */
typedef struct mdc_proto_request {
    int n_clips;
    mdc_proto_clip_t *clips; /* (n_clips) owned */
    int n_gaps;
    int *gaps;   /* (n_gaps) owned: frames to generate at the model rate, >= 1 */
    int samples; /* >= 1 (1) */
    int steps;   /* sampler steps, 1..max_steps (limits.default_steps) */
    double eta;  /* DDIM eta, 0..1 (0) */
    int has_seed;
    uint64_t seed;            /* (has_seed 0: the server picks one and reports it in accepted) */
    int sampler;              /* mdc_proto_sampler_t (ddim) */
    int padding;              /* mdc_proto_pad_t (both) */
    int context_a, context_b; /* known frames used before/after each gap; 0 = model default */
    double deadline_ms;       /* 0 = none; else the request fails with "deadline" after it */
    int encoding;             /* mdc_proto_encoding_t for frames and imu replies (json) */
    int chunk;                /* frames per "frames" reply; 0 = server's choice */
    int n_imu;
    mdc_proto_imu_spec_t *imu; /* (n_imu) owned, may be NULL when n_imu == 0 */
    int place;                 /* compose only: mdc_proto_place_t (align) */
    int output;                /* mdc_proto_output_t (minor 3): positions for position clips,
                                * rotations for rotation clips unless the request says */
    int contacts;              /* 1: frames replies carry per-frame foot contacts (minor 3) */
    int early_steps;           /* minor 5, complete only: early frames (PROTOCOL.md): commit
                                * early_frames gap frames after this many sampler steps;
                                * 0 (default) = off, both 0 */
    int early_frames;
    double temperature; /* minor 5: sampling temperature, 0..2 (the initial noise's
                         * scale); -1 (default): absent, the server's own */
} mdc_proto_request_t;

/* The early frames `"early": true` asks for, given the request's steps and gap: the steps
 * are a fifth of the sampler steps (at least 1, at most steps - 1), the frames
 * MDC_PROTO_EARLY_FRAMES (at most gap - 1). 0, 0 when the request cannot have any (steps < 2
 * or gap < 2). */
#define MDC_PROTO_EARLY_FRAMES 30
void mdc_proto_early_defaults(int steps, int gap, int *early_steps, int *early_frames);

/* What `frames` replies carry (minor 3 "output"). */
typedef enum mdc_proto_output {
    MDC_PROTO_OUT_POSITIONS = 0, /* 17 joint positions (the only output before minor 3) */
    MDC_PROTO_OUT_ROTATIONS = 1, /* rig rotations and root translation */
    MDC_PROTO_OUT_BOTH = 2,
} mdc_proto_output_t;
const char *mdc_proto_output_name(int o); /* "positions", "rotations", "both" */

/* ------------------------------------------------------------------ rigs (minor 3) */

#define MDC_PROTO_RIG_MAX_JOINTS 256  /* joints of a declared rig (End Sites not counted) */
#define MDC_PROTO_RIG_NAME_MAX   63   /* bytes of a rig joint name */
#define MDC_PROTO_RIG_QUAT_TOL   1e-3 /* | |q| - 1 | allowed for a rotation quaternion */

/* Euler orders of a rig joint (R = R_a R_b R_c, as BVH channels compose). */
extern const char *const mdc_proto_rig_orders[6]; /* "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX" */
#define MDC_PROTO_RIG_ORDER_ZXY 4

typedef struct mdc_proto_rig_joint {
    char name[MDC_PROTO_RIG_NAME_MAX + 1];
    int parent;       /* -1 for the root, else an index into the declared list */
    double offset[3]; /* rest offset from the parent, rig units */
    int order;        /* index into mdc_proto_rig_orders (ZXY) */
} mdc_proto_rig_joint_t;

/* A rig declaration: bvh (text, owned, NUL-terminated) or joints (owned), never both. The
 * parser checks the joint list's tree (one root, parents in range, no cycle) and names; the
 * BVH text is parsed and every rig mapped by the server (core/). */
typedef struct mdc_proto_rig {
    char *bvh;
    size_t bvh_len;
    int n_joints;
    mdc_proto_rig_joint_t *joints;               /* (n_joints) declared order */
    char root_joint[MDC_PROTO_RIG_NAME_MAX + 1]; /* "" = the root */
    int units;                                   /* -1 inferred, else 0 m, 1 cm, 2 mm, 3 in */
    int has_pose;
    float *pose_rot; /* (n_joints, 4) normalised, when has_pose */
    float pose_root[3];
} mdc_proto_rig_t;

/* Frees what a rig declaration owns. */
void mdc_proto_rig_free(mdc_proto_rig_t *r);
/* 1 when two declarations are the same rig (PROTOCOL.md "Once per connection"). */
int mdc_proto_rig_same(const mdc_proto_rig_t *a, const mdc_proto_rig_t *b);
/* Checks a parsed rotation clip against a rig of n_joints joints and scale (rig units ->
 * metres): joint count and |root| * scale <= lim->max_coord. path is the clip's JSON path
 * ("complete.clip_a"). 0, or bad_field / out_of_range with err filled (id set from id). */
int mdc_proto_check_rig_clip(const mdc_proto_clip_t *clip, int n_joints, double scale,
                             const mdc_proto_limits_t *lim, const char *path, const char *id,
                             mdc_proto_err_t *err);

/* One parsed client message. `id` is the request id for complete, compose and cancel, and
 * optional for status ("" = all requests of the connection). */
typedef struct mdc_proto_msg {
    int type; /* mdc_proto_type_t */
    char id[MDC_PROTO_ID_MAX + 1];
    mdc_proto_hello_t hello; /* type HELLO */
    mdc_proto_request_t req; /* type COMPLETE or COMPOSE */
    mdc_proto_rig_t rig;     /* type RIG */
} mdc_proto_msg_t;

/* Parses one client text message (buf need not be NUL-terminated). Strict: unknown fields
 * are rejected (bad_field) except names starting with "x_", which are ignored; duplicates
 * are rejected; numbers must be finite and in range; arrays no longer than the limits.
 * lim NULL means mdc_proto_default_limits(). On failure *out is zeroed and err filled. */
int mdc_proto_parse_client(const char *buf, size_t len, const mdc_proto_limits_t *lim,
                           mdc_proto_msg_t *out, mdc_proto_err_t *err);
void mdc_proto_msg_free(mdc_proto_msg_t *msg);

/* ------------------------------------------------------------------ server messages */

/* Model summary sent in the server hello. */
typedef struct mdc_proto_model_info {
    char name[MDC_PROTO_NAME_MAX + 1]; /* model file or card name */
    int window;                        /* W, frames per window (125) */
    int coefs;                         /* K, DCT coefficients kept (20) */
    int features;                      /* F, 48 (root-relative) or 51 (with trajectory) */
    int blocks, latent, heads;
    long long params;                        /* parameter count */
    int his, fut;                            /* default context frames before / after a gap */
    int diffusion_steps;                     /* T (1000) */
    char schedule[MDC_PROTO_SENSOR_MAX + 1]; /* "cosine" */
} mdc_proto_model_info_t;

typedef struct mdc_proto_hello_reply {
    char server[MDC_PROTO_NAME_MAX + 1]; /* "mdcd/0.1.0" */
    int version, minor;                  /* protocol spoken (MDC_PROTO_VERSION, _MINOR) */
    double rate;                         /* model frame rate, Hz (50) */
    mdc_proto_model_info_t model;
    mdc_proto_limits_t limits; /* the server's parse limits and queue sizes */
    int n_presets;
    char presets[MDC_PROTO_MAX_PRESETS][MDC_PROTO_SENSOR_MAX + 1]; /* IMU presets offered */
    /* skeleton names and parents are the protocol's (mdc_proto_joint_*): always sent */
} mdc_proto_hello_reply_t;

typedef struct mdc_proto_accepted {
    char id[MDC_PROTO_ID_MAX + 1];
    uint32_t handle; /* server-assigned, unique per connection; tags binary messages */
    int position;    /* requests ahead of this one in the queue (0 = next) */
    uint64_t seed;   /* the seed used (the client's or the one the server picked) */
    int frames;      /* output frames per sample, 0 if not known yet */
    double rate;     /* output frame rate, Hz */
} mdc_proto_accepted_t;

typedef struct mdc_proto_progress {
    char id[MDC_PROTO_ID_MAX + 1];
    int step, total; /* sampler steps done / total for this request (all stages) */
} mdc_proto_progress_t;

/* Frames [first, first + count) of sample `sample`; data (count, 17, 3) metres. On a rig
 * (minor 3) rotations and root carry the rig's pose and data may be NULL (output rotations);
 * contacts, when not NULL, one byte per frame (bit 0 left foot planted, bit 1 right). */
typedef struct mdc_proto_frames {
    char id[MDC_PROTO_ID_MAX + 1]; /* JSON form */
    uint32_t handle;               /* binary form (from accepted) */
    int sample;
    int first, count;
    double rate;
    const float *data;             /* borrowed when encoding; owned by the smsg when decoded */
    int n_rig_joints;              /* 0: no rotations */
    const float *rotations;        /* (count, n_rig_joints, 4) w x y z */
    const float *root;             /* (count, 3) rig units */
    const unsigned char *contacts; /* (count) or NULL */
} mdc_proto_frames_t;

/* IMU samples [first, first + count) of sensor `sensor` (index into the request's imu list)
 * for sample `sample`; data (count, channels): accel xyz m/s^2 (specific force, sensor
 * frame), gyro xyz rad/s, then mag xyz microtesla when channels == 9. */
typedef struct mdc_proto_imu_chunk {
    char id[MDC_PROTO_ID_MAX + 1];
    uint32_t handle;
    int sample;
    int sensor;
    char name[MDC_PROTO_SENSOR_MAX + 1]; /* the sensor's label (JSON form only) */
    int first, count;
    int channels; /* 6 or 9 */
    double rate;
    const float *data;
} mdc_proto_imu_chunk_t;

/* Seam quality of one seam: jump in position, velocity and acceleration at the seam compared
 * with one frame inside the known clip (m, m/s, m/s^2; max over joints). */
typedef struct mdc_proto_seam {
    double pos, vel, acc;
} mdc_proto_seam_t;

/* Rotation-space seam figures of one seam on a rig (core/rig.h mdc_rig_seams). */
typedef struct mdc_proto_rig_seam {
    double vel, acc;                        /* deg/s, deg/s^2: worst over the rig's joints */
    char joint[MDC_PROTO_RIG_NAME_MAX + 1]; /* worst relative to its own clip p95 */
    double ratio;                           /* that multiple */
} mdc_proto_rig_seam_t;

typedef struct mdc_proto_rig_p95 {
    double vel, acc; /* the clips' own 95th percentiles, deg/s and deg/s^2 */
} mdc_proto_rig_p95_t;

/* Feet of one sample's generated frames (minor 4; core/tquality.h): against the floor of the
 * known frames (their lowest ankle). */
typedef struct mdc_proto_feet {
    double floor_depth; /* m: deepest ankle under that floor (0 when none) */
    double floor_below; /* share of generated frames with an ankle more than 1 cm under it */
    double skating;     /* share of frame steps with a skating ankle */
} mdc_proto_feet_t;

typedef struct mdc_proto_done {
    char id[MDC_PROTO_ID_MAX + 1];
    uint32_t handle;
    int samples; /* samples produced */
    int frames;  /* frames per sample */
    double rate;
    int n_layout;
    int *layout; /* (n_layout) frame counts of the output's parts in order: clip, gap,
                  * clip, ... (complete: 3 entries: A context, gap, B context) */
    double queue_ms, first_frame_ms, compute_ms, total_ms;
    int n_seams;             /* seams per sample: 2 per gap (entry and exit) */
    mdc_proto_seam_t *seams; /* (samples, n_seams), may be NULL when n_seams == 0 */
    long long steps;         /* sampler steps run (all samples) */
    long long frames_sent;   /* frame rows sent (all samples) */
    long long imu_sent;      /* IMU rows sent (all samples and sensors) */
    double batch_mean;       /* mean batch size of the network evaluations it took part in */
    /* rig requests (minor 3); NULL otherwise: rig_seams (samples, n_seams), rig_p95 (samples) */
    const mdc_proto_rig_seam_t *rig_seams;
    const mdc_proto_rig_p95_t *rig_p95;
    double rig_ms; /* rig requests: time spent on the rig (clips in, solve out), in compute_ms */
    const mdc_proto_feet_t *feet; /* minor 4: (samples), NULL when not reported (compose) */
} mdc_proto_done_t;

/* One of the 17 joints' mapping onto a rig, in the rig reply. */
typedef struct mdc_proto_rig_rule {
    char rule[8];                             /* "joint", "mean", "offset", "lerp" */
    int n_from;                               /* 0..8 */
    char from[8][MDC_PROTO_RIG_NAME_MAX + 1]; /* rig joints it is computed from */
    char why[256];                            /* the mapper's reason */
} mdc_proto_rig_rule_t;

/* The server's answer to a rig declaration. */
typedef struct mdc_proto_rig_reply {
    int n_joints;
    const char (*names)[MDC_PROTO_RIG_NAME_MAX + 1]; /* (n_joints) rig order */
    const int *parents;                              /* (n_joints), -1 for the root */
    char root_joint[MDC_PROTO_RIG_NAME_MAX + 1];
    double scale; /* rig units -> metres */
    char units[128], up[128], facing[256], family[128];
    int n_mapping;                                  /* 17 from a server (fewer tolerated) */
    mdc_proto_rig_rule_t mapping[MDC_PROTO_JOINTS]; /* protocol joint order */
    int n_unmapped;
    const int *unmapped; /* (n_unmapped) indices into names */
} mdc_proto_rig_reply_t;

typedef enum mdc_proto_req_state_kind {
    MDC_PROTO_STATE_QUEUED = 0,
    MDC_PROTO_STATE_RUNNING = 1,
    MDC_PROTO_STATE_STREAMING = 2, /* computed, replies being written */
} mdc_proto_req_state_kind_t;
const char *mdc_proto_state_name(int state); /* "queued", "running", "streaming" */

typedef struct mdc_proto_req_state {
    char id[MDC_PROTO_ID_MAX + 1];
    uint32_t handle;
    int state;    /* mdc_proto_req_state_kind_t */
    int position; /* queue position when queued, else -1 */
    int step, total;
    double age_ms; /* since accepted */
} mdc_proto_req_state_t;

typedef struct mdc_proto_status_reply {
    int queue_depth; /* requests waiting, server-wide */
    int queue_size;  /* capacity */
    int active;      /* requests running, server-wide */
    int workers;
    int connections;
    int draining; /* 1 while shutting down */
    int n_requests;
    const mdc_proto_req_state_t *requests; /* this connection's (or the one asked for) */
} mdc_proto_status_reply_t;

/* One decoded server message (text via mdc_proto_parse_server, binary via
 * mdc_proto_decode_bin). Only the member matching `type` is meaningful. */
typedef struct mdc_proto_smsg {
    int type; /* mdc_proto_type_t */
    mdc_proto_hello_reply_t hello;
    mdc_proto_accepted_t accepted;
    mdc_proto_progress_t progress;
    mdc_proto_frames_t frames;
    mdc_proto_imu_chunk_t imu;
    mdc_proto_done_t done;
    mdc_proto_err_t error; /* type ERROR: code, id, msg as sent */
    mdc_proto_status_reply_t status;
    mdc_proto_rig_reply_t rig; /* type RIG */
    void *own_[6];             /* internal: allocations behind the const pointers above */
} mdc_proto_smsg_t;

/* Parses one server text message (for clients). Same strictness as parse_client, except that
 * unknown fields are ignored (newer minor servers may add them). */
int mdc_proto_parse_server(const char *buf, size_t len, const mdc_proto_limits_t *lim,
                           mdc_proto_smsg_t *out, mdc_proto_err_t *err);
void mdc_proto_smsg_free(mdc_proto_smsg_t *m);

/* ------------------------------------------------------------------ binary messages */

/* Binary frames / imu message (all little-endian; PROTOCOL.md has the table):
 *   off size
 *     0   4  magic "MDCB"
 *     4   1  version (1)
 *     5   1  kind: 1 frames, 2 imu
 *     6   2  header bytes (32); payload starts here (later versions may grow it)
 *     8   4  handle (u32, from accepted)
 *    12   2  sample (u16)
 *    14   2  sensor (u16; 0xFFFF for frames)
 *    16   4  first index (u32)
 *    20   4  count (u32)
 *    24   2  dim1: 17 for frames, channels (6 or 9) for imu
 *    26   2  dim2: 3 for frames, 1 for imu
 *    28   4  rate, Hz (float32)
 *    32      count * dim1 * dim2 float32 values */
#define MDC_PROTO_BIN_MAGIC   "MDCB"
#define MDC_PROTO_BIN_VERSION 1
#define MDC_PROTO_BIN_HEADER  32
#define MDC_PROTO_BIN_FRAMES  1
#define MDC_PROTO_BIN_IMU     2
#define MDC_PROTO_BIN_RIG     3      /* (minor 3) rig frames: root xyz + J quaternions a row */
#define MDC_PROTO_BIN_NOFLAGS 0xffff /* offset 14 of frames and rig frames */
#define MDC_PROTO_BIN_CONTACT 0xfffe /* ... when one contact byte per frame follows */

/* Decodes a binary message into out->type FRAMES or IMU (id "", handle set; data owned).
 * Checks magic, version, kind, dims, that the length is exactly header + payload (so the
 * allocation never exceeds len) and that every value is finite. lim may be NULL (unused in
 * version 1). */
int mdc_proto_decode_bin(const void *buf, size_t len, const mdc_proto_limits_t *lim,
                         mdc_proto_smsg_t *out, mdc_proto_err_t *err);

/* ------------------------------------------------------------------ output buffer */

typedef struct mdc_proto_buf {
    char *data; /* message bytes (NUL-terminated for text, not counted in len) */
    size_t len;
    size_t cap;      /* bytes available at data */
    size_t headroom; /* bytes reserved before data (data - headroom is the allocation) */
    int failed;      /* sticky: an append ran out of memory */
} mdc_proto_buf_t;

void mdc_proto_buf_init(mdc_proto_buf_t *b, size_t headroom);
void mdc_proto_buf_free(mdc_proto_buf_t *b);
/* Empties the buffer, keeping its memory, for the next message. */
void mdc_proto_buf_reset(mdc_proto_buf_t *b);
/* Hands the allocation to the caller (free(ptr) frees it; the message is at ptr + headroom)
 * and re-initialises b. Returns NULL if nothing is allocated. */
char *mdc_proto_buf_take(mdc_proto_buf_t *b);

/* ------------------------------------------------------------------ encoders */

/* Every encoder REPLACES b's contents with one complete message (text: JSON + NUL; binary:
 * header + payload) and returns 0, EINTERNAL when out of memory, or ERANGE / ENOT_FINITE
 * when the struct holds values the protocol cannot carry (a non-finite float, a bad id):
 * encoders never emit invalid JSON. */

/* server -> client */
int mdc_proto_encode_hello(mdc_proto_buf_t *b, const mdc_proto_hello_reply_t *m);
int mdc_proto_encode_accepted(mdc_proto_buf_t *b, const mdc_proto_accepted_t *m);
int mdc_proto_encode_progress(mdc_proto_buf_t *b, const mdc_proto_progress_t *m);
int mdc_proto_encode_frames(mdc_proto_buf_t *b, const mdc_proto_frames_t *m);
int mdc_proto_encode_imu(mdc_proto_buf_t *b, const mdc_proto_imu_chunk_t *m);
int mdc_proto_encode_done(mdc_proto_buf_t *b, const mdc_proto_done_t *m);
int mdc_proto_encode_status(mdc_proto_buf_t *b, const mdc_proto_status_reply_t *m);
/* {"type":"error","id":<id or null>,"code":"...","message":"...","path":"..."} */
int mdc_proto_encode_error(mdc_proto_buf_t *b, const mdc_proto_err_t *e);
/* binary forms (handle, not id) */
int mdc_proto_encode_frames_bin(mdc_proto_buf_t *b, const mdc_proto_frames_t *m);
int mdc_proto_encode_imu_bin(mdc_proto_buf_t *b, const mdc_proto_imu_chunk_t *m);
/* kind 3: m->rotations and m->root (n_rig_joints 1..256), contacts appended when set */
int mdc_proto_encode_rigframes_bin(mdc_proto_buf_t *b, const mdc_proto_frames_t *m);
/* the rig reply */
int mdc_proto_encode_rig(mdc_proto_buf_t *b, const mdc_proto_rig_reply_t *m);

/* client -> server */
int mdc_proto_encode_hello_c(mdc_proto_buf_t *b, const mdc_proto_hello_t *m);
/* type COMPLETE when r->n_clips == 2 and the caller passes MDC_PROTO_T_COMPLETE, else
 * COMPOSE; every field is written (frames with float32 round-trip precision). */
int mdc_proto_encode_request(mdc_proto_buf_t *b, int type, const char *id,
                             const mdc_proto_request_t *r);
int mdc_proto_encode_cancel(mdc_proto_buf_t *b, const char *id);
/* a rig declaration (bvh or joints form, with root_joint, units and pose when set) */
int mdc_proto_encode_rig_c(mdc_proto_buf_t *b, const mdc_proto_rig_t *r);
/* id NULL or "" asks for all of the connection's requests */
int mdc_proto_encode_status_c(mdc_proto_buf_t *b, const char *id);

/* A request with defaults (no clips, samples 1, steps lim->default_steps or 50, ddim,
 * padding both, json), for clients that build one by hand. */
mdc_proto_request_t mdc_proto_request_defaults(const mdc_proto_limits_t *lim);
/* A sensor spec with the parser's defaults for `joint` (name = joint name, preset "ideal",
 * default segment, identity rotation, 25 degC). */
mdc_proto_imu_spec_t mdc_proto_imu_spec_defaults(int joint);
/* Frees what a parsed request owns (mdc_proto_msg_free calls it). */
void mdc_proto_request_free(mdc_proto_request_t *r);

/* ------------------------------------------------------------------ fuzzing */

/* Feeds arbitrary bytes to every parser (client text, server text, binary) with default
 * limits and frees the results; returns 0. The libFuzzer entry and the robustness test
 * call it. Aborts (MDC-style assert) only if a parser breaks its own contract. */
int mdc_proto_fuzz_one(const uint8_t *data, size_t size);

#ifdef __cplusplus
}
#endif
#endif
