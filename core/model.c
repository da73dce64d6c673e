/*
 * model.c - configs, the parameter table, initialisation and the forward pass of the
 * MDC-Net / HumanMAC denoiser (reference §1).
 *
 * Design. One table (`tdef_t`) lists every parameter tensor with its PyTorch name, shape,
 * initialiser and the model field that views it; the single parameter block is laid out in
 * table order, so load/save, optimisers and EMA are single loops. The table order is chosen
 * for speed, not to mirror PyTorch's registration order (names are what files match on):
 *   - each block's query, key and value weights are adjacent, so they form one (3D, D)
 *     matrix and the three projections are ONE GEMM with N = 3D;
 *   - the emb_layers.1 weights of all 2L StylizationBlocks are adjacent (and so are their
 *     biases), so the per-sample scale/shift of every block comes from ONE GEMM
 *     (B, D) x (D, 2L*2D) at the start of the pass instead of 2L thin ones.
 * The forward batches all B*K tokens of a call into each GEMM (M = B*K), fuses
 * LayerNorm+FiLM+SiLU into one pass per token, computes the pre-attention LayerNorm once
 * (PyTorch runs it three times with the same result) and folds residual adds and biases into
 * the GEMMs' C operand (beta = 1). The gate Linear reads [a ; f] as two GEMMs over the two
 * column halves of its weight, so the concatenation is never materialised.
 *
 * Config is one table too (`cfg_fields`): key, type, bounds, help. Validation, the
 * safetensors __metadata__ keys, `mdc info` and config_set all come from it.
 */
#include "model.h"

#include <cblas.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bigbuf.h"
#include "model_prof.h"
#include "nn.h"
#include "rng.h"

/* ================================================================== configs */

mdc_model_config_t mdc_model_config_paper(void) {
    mdc_model_config_t c = {
        .n_blocks = 4,
        .latent = 512,
        .ffn = 1024,
        .heads = 8,
        .n_coef = 20,
        .n_feat = 48,
        .gate = 1,
        .skips = 1,
        .cond = 1,
        .temb = MDC_TEMB_MDM,
        .dropout = 0.2f,
        .layout = MDC_LAYOUT_ROOTREL48,
        .window = 125,
        .t_his = 20,
        .t_fut = 15,
        .rate_hz = 50,
        .schedule = MDC_SCHED_COSINE,
        .n_steps = 1000,
    };
    return c;
}

mdc_model_config_t mdc_model_config_humanmac(void) {
    mdc_model_config_t c = mdc_model_config_paper();
    c.n_blocks = 8;
    c.gate = 0;
    c.temb = MDC_TEMB_HUMANMAC;
    c.t_his = 25;
    c.t_fut = 0;
    return c;
}

/* The bundled default model (models/): the paper's architecture at half width, over the
 * 51-feature layout (48 root-relative + pelvis trajectory): 4 blocks with the gate, latent
 * 256, FFN 512, 8 heads (head dim 32), K = 20, MDM time embedding; 4,373,043 parameters.
 * Why this size: it has to train on two CPU cores in about two hours. A forward costs 121
 * MFLOP per window against MDC-Net's 477, so a training step at batch 64 (forward +
 * backward, ~3x the forward) is about 23 GFLOP: at the 100-150 GFLOP/s two cores sustain,
 * 2 h buys 30-45k steps, enough for a usable in-betweener; the full-width network would
 * get a quarter of that. Dropout is lowered to 0.1 because a short run underfits rather
 * than overfits. */
static mdc_model_config_t config_default(void) {
    mdc_model_config_t c = mdc_model_config_paper();
    c.latent = 256;
    c.ffn = 512;
    c.n_feat = 51;
    c.layout = MDC_LAYOUT_TRAJ51;
    c.dropout = 0.1f;
    return c;
}

/* A model small enough for unit tests to run many forwards in milliseconds, with every
 * feature on (gate, skips, cond) and an odd K. F stays 48 so the layout check holds and the
 * tiny model can run on real root-relative windows. */
static mdc_model_config_t config_tiny(void) {
    mdc_model_config_t c = mdc_model_config_paper();
    c.n_blocks = 2;
    c.latent = 32;
    c.ffn = 64;
    c.heads = 4;
    c.n_coef = 6;
    c.window = 16;
    c.t_his = 4;
    c.t_fut = 3;
    c.dropout = 0.0f;
    return c;
}

int mdc_model_config_named(const char *name, mdc_model_config_t *out, mdc_error_t *err) {
    if (!name) return mdc_error_set(err, MDC_EINVAL, "config name is NULL");
    if (!strcmp(name, "paper"))
        *out = mdc_model_config_paper();
    else if (!strcmp(name, "humanmac"))
        *out = mdc_model_config_humanmac();
    else if (!strcmp(name, "default"))
        *out = config_default();
    else if (!strcmp(name, "tiny"))
        *out = config_tiny();
    else
        return mdc_error_set(err, MDC_ENOTFOUND,
                             "unknown config '%s' (known: paper, humanmac, default, tiny)",
                             name);
    return MDC_OK;
}

/* ------------------------------------------------------------------ config table */

enum { F_INT, F_BOOL, F_FLOAT, F_ENUM };

static const char *const temb_names[] = {"humanmac", "mdm", NULL};
static const char *const layout_names[] = {"rootrel48", "traj51", NULL};
static const char *const sched_names[] = {"cosine", "linear", "sigmoid", "sqrt", NULL};

typedef struct cfg_field {
    const char *key;
    int type;
    size_t off;
    double lo, hi;
    const char *const *names; /* F_ENUM */
    const char *help;
} cfg_field_t;

#define OFF(f) offsetof(mdc_model_config_t, f)
static const cfg_field_t cfg_fields[] = {
    {"mdc.n_blocks", F_INT, OFF(n_blocks), 1, 64, NULL, "transformer blocks"},
    {"mdc.latent", F_INT, OFF(latent), 2, 8192, NULL, "model width D"},
    {"mdc.ffn", F_INT, OFF(ffn), 1, 32768, NULL, "FFN hidden width"},
    {"mdc.heads", F_INT, OFF(heads), 1, 256, NULL, "attention heads (divide latent)"},
    {"mdc.n_coef", F_INT, OFF(n_coef), 1, 1024, NULL, "DCT coefficients K (tokens)"},
    {"mdc.n_feat", F_INT, OFF(n_feat), 1, 4096, NULL, "features per frame F"},
    {"mdc.gate", F_BOOL, OFF(gate), 0, 1, NULL, "MDC-Net gate module"},
    {"mdc.skips", F_BOOL, OFF(skips), 0, 1, NULL, "U-Net skips between mirrored blocks"},
    {"mdc.cond", F_BOOL, OFF(cond), 0, 1, NULL, "condition embedding present"},
    {"mdc.temb", F_ENUM, OFF(temb), 0, 1, temb_names, "timestep embedding kind"},
    {"mdc.dropout", F_FLOAT, OFF(dropout), 0, 0.95, NULL, "dropout (training only)"},
    {"mdc.layout", F_ENUM, OFF(layout), 0, 1, layout_names, "feature layout"},
    {"mdc.window", F_INT, OFF(window), 1, 100000, NULL, "frames per window W"},
    {"mdc.t_his", F_INT, OFF(t_his), 0, 100000, NULL, "known frames of clip A"},
    {"mdc.t_fut", F_INT, OFF(t_fut), 0, 100000, NULL, "known frames of clip B"},
    {"mdc.rate_hz", F_INT, OFF(rate_hz), 1, 10000, NULL, "frame rate (Hz)"},
    {"mdc.schedule", F_ENUM, OFF(schedule), 0, 3, sched_names, "noise schedule"},
    {"mdc.n_steps", F_INT, OFF(n_steps), 1, 100000, NULL, "diffusion training steps"},
};
#undef OFF
#define N_CFG_FIELDS ((int) (sizeof cfg_fields / sizeof cfg_fields[0]))

static int *field_int(const mdc_model_config_t *cfg, const cfg_field_t *f) {
    return (int *) ((char *) cfg + f->off);
}

const char *mdc_model_config_key(const mdc_model_config_t *cfg, int i, char *buf, size_t n) {
    if (i < 0 || i >= N_CFG_FIELDS) return NULL;
    const cfg_field_t *f = &cfg_fields[i];
    if (buf && n) {
        if (f->type == F_FLOAT) {
            /* shortest text that reads back as the same float ("0.2", not "0.200000003") */
            float v = *(const float *) ((const char *) cfg + f->off);
            for (int prec = 6; prec <= 9; prec++) {
                snprintf(buf, n, "%.*g", prec, (double) v);
                if (strtof(buf, NULL) == v) break;
            }
        } else {
            int v = *field_int(cfg, f);
            if (f->type == F_ENUM && v >= (int) f->lo && v <= (int) f->hi)
                snprintf(buf, n, "%s", f->names[v]);
            else
                snprintf(buf, n, "%d", v);
        }
    }
    return f->key;
}

int mdc_model_config_set(mdc_model_config_t *cfg, const char *key, const char *value,
                         mdc_error_t *err) {
    if (!key || !value) return mdc_error_set(err, MDC_EINVAL, "config key or value is NULL");
    for (int i = 0; i < N_CFG_FIELDS; i++) {
        const cfg_field_t *f = &cfg_fields[i];
        if (strcmp(f->key, key)) continue;
        char *end = NULL;
        errno = 0;
        if (f->type == F_FLOAT) {
            float v = strtof(value, &end);
            if (!*value || *end || errno || !(v >= f->lo && v <= f->hi))
                return mdc_error_set(err, MDC_EPARSE, "%s: expected a number in [%g, %g], got '%s'",
                                     key, f->lo, f->hi, value);
            *(float *) ((char *) cfg + f->off) = v;
            return MDC_OK;
        }
        if (f->type == F_ENUM) {
            for (int k = 0; f->names[k]; k++)
                if (!strcmp(f->names[k], value)) {
                    *field_int(cfg, f) = k;
                    return MDC_OK;
                }
            /* numeric values are accepted too, for files written by other tools */
        }
        long v = strtol(value, &end, 10);
        if (!*value || *end || errno || v < (long) f->lo || v > (long) f->hi) {
            if (f->type == F_ENUM) {
                char known[128] = "";
                for (int k = 0; f->names[k]; k++) {
                    strncat(known, k ? ", " : "", sizeof known - strlen(known) - 1);
                    strncat(known, f->names[k], sizeof known - strlen(known) - 1);
                }
                return mdc_error_set(err, MDC_EPARSE, "%s: expected one of %s, got '%s'", key,
                                     known, value);
            }
            return mdc_error_set(err, MDC_EPARSE, "%s: expected an integer in [%g, %g], got '%s'",
                                 key, f->lo, f->hi, value);
        }
        *field_int(cfg, f) = (int) v;
        return MDC_OK;
    }
    return mdc_error_set(err, MDC_ENOTFOUND, "unknown config key '%s'", key);
}

int mdc_model_config_validate(const mdc_model_config_t *cfg, mdc_error_t *err) {
    if (!cfg) return mdc_error_set(err, MDC_EINVAL, "config is NULL");
    for (int i = 0; i < N_CFG_FIELDS; i++) {
        const cfg_field_t *f = &cfg_fields[i];
        double v = f->type == F_FLOAT ? *(const float *) ((const char *) cfg + f->off)
                                      : *field_int(cfg, f);
        if (!(v >= f->lo && v <= f->hi))
            return mdc_error_set(err, MDC_ECONFIG, "%s = %g is outside [%g, %g] (%s)", f->key,
                                 v, f->lo, f->hi, f->help);
    }
    if (cfg->latent % cfg->heads)
        return mdc_error_set(err, MDC_ECONFIG, "mdc.latent = %d is not a multiple of mdc.heads = %d",
                             cfg->latent, cfg->heads);
    if (cfg->latent % 2)
        return mdc_error_set(err, MDC_ECONFIG,
                             "mdc.latent = %d must be even (sin/cos timestep halves)", cfg->latent);
    if (cfg->n_coef > cfg->window)
        return mdc_error_set(err, MDC_ECONFIG, "mdc.n_coef = %d exceeds mdc.window = %d",
                             cfg->n_coef, cfg->window);
    if (cfg->t_his + cfg->t_fut >= cfg->window)
        return mdc_error_set(err, MDC_ECONFIG,
                             "mdc.t_his + mdc.t_fut = %d leaves no frame to generate in a window "
                             "of %d",
                             cfg->t_his + cfg->t_fut, cfg->window);
    if (cfg->skips && cfg->n_blocks % 2)
        return mdc_error_set(err, MDC_ECONFIG,
                             "mdc.skips needs an even mdc.n_blocks (got %d): block i pairs with "
                             "block L-1-i",
                             cfg->n_blocks);
    int want_f = cfg->layout == MDC_LAYOUT_ROOTREL48 ? 48 : 51;
    if (cfg->n_feat != want_f)
        return mdc_error_set(err, MDC_ECONFIG, "mdc.layout = %s needs mdc.n_feat = %d, got %d",
                             layout_names[cfg->layout], want_f, cfg->n_feat);
    return MDC_OK;
}

size_t mdc_model_config_n_params(const mdc_model_config_t *c) {
    const size_t D = c->latent, FF = c->ffn, K = c->n_coef, F = c->n_feat;
    const size_t styl = (D * 2 * D + 2 * D) + 2 * D + (D * D + D);
    const size_t sa = 2 * D + 3 * D * D + styl;
    const size_t ffn = (D * FF + FF) + (FF * D + D) + styl;
    const size_t gate = c->gate ? 2 * D * D + D : 0;
    size_t n = K * D + (F * D + D) + 2 * (D * D + D) + (D * F + F);
    if (c->cond) n += K * F * D + D;
    return n + (size_t) c->n_blocks * (sa + ffn + gate);
}

/* ================================================================== the tensor table */

enum { INIT_ZERO, INIT_ONE, INIT_NORMAL, INIT_UNIFORM };

typedef struct tdef {
    char name[96];
    int ndim;
    int shape[2];
    size_t numel, off;
    int init;
    int fan_in; /* INIT_UNIFORM: bound 1/sqrt(fan_in) */
    float **view;
} tdef_t;

/* Views of one block. Shapes are PyTorch's (out, in). */
typedef struct block {
    float *sa_norm_w, *sa_norm_b;   /* (D), (D) */
    float *wqkv;                    /* (3D, D): query | key | value weights, adjacent */
    float *wq, *wk, *wv;            /* (D, D) each, views into wqkv */
    float *sa_emb_w, *sa_emb_b;     /* (2D, D), (2D): inside the all-blocks emb group */
    float *sa_sn_w, *sa_sn_b;       /* (D), (D): Stylization LayerNorm */
    float *sa_out_w, *sa_out_b;     /* (D, D), (D): Stylization out_layers.2 (zero-init) */
    float *ff_w1, *ff_b1;           /* (FF, D), (FF) */
    float *ff_w2, *ff_b2;           /* (D, FF), (D) (zero-init) */
    float *ff_emb_w, *ff_emb_b;     /* (2D, D), (2D) */
    float *ff_sn_w, *ff_sn_b;       /* (D), (D) */
    float *ff_out_w, *ff_out_b;     /* (D, D), (D) (zero-init) */
    float *gate_w, *gate_b;         /* (D, 2D), (D) */
} block_t;

struct mdc_model {
    mdc_model_config_t cfg;
    float *params; /* n_params floats, table order (a bigbuf: a reload returns its pages) */
    size_t params_bytes;
    size_t n_params;
    tdef_t *tensors;
    int n_tensors, cap_tensors;
    /* views */
    float *seq_emb;            /* (K, D) */
    float *je_w, *je_b;        /* (D, F), (D) joint_embed */
    float *ce_w, *ce_b;        /* (D, K*F), (D) cond_embed */
    float *te0_w, *te0_b;      /* (D, D), (D) time MLP first Linear */
    float *te2_w, *te2_b;      /* (D, D), (D) time MLP second Linear */
    float *emb_w_all;          /* (2L*2D, D): all Stylization emb_layers.1 weights */
    float *emb_b_all;          /* (2L*2D) */
    float *out_w, *out_b;      /* (F, D), (F) */
    block_t *blocks;           /* (L) */
};

static int add_tensor(mdc_model_t *m, float **view, int init, int fan_in, int d0, int d1,
                      const char *fmt, ...) __attribute__((format(printf, 7, 8)));

static int add_tensor(mdc_model_t *m, float **view, int init, int fan_in, int d0, int d1,
                      const char *fmt, ...) {
    if (m->n_tensors == m->cap_tensors) {
        int cap = m->cap_tensors ? 2 * m->cap_tensors : 64;
        tdef_t *t = realloc(m->tensors, (size_t) cap * sizeof *t);
        if (!t) return MDC_ENOMEM;
        m->tensors = t;
        m->cap_tensors = cap;
    }
    tdef_t *t = &m->tensors[m->n_tensors++];
    memset(t, 0, sizeof *t);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(t->name, sizeof t->name, fmt, ap);
    va_end(ap);
    t->ndim = d1 > 0 ? 2 : 1;
    t->shape[0] = d0;
    t->shape[1] = d1 > 0 ? d1 : 0;
    t->numel = (size_t) d0 * (size_t) (d1 > 0 ? d1 : 1);
    t->off = m->n_params;
    t->init = init;
    t->fan_in = fan_in;
    t->view = view;
    m->n_params += t->numel;
    return MDC_OK;
}

#define BLK "temporal_decoder_blocks.%d."

/* The whole table, in memory order (see the design note at the top). */
static int build_table(mdc_model_t *m) {
    const mdc_model_config_t *c = &m->cfg;
    const int D = c->latent, FF = c->ffn, K = c->n_coef, F = c->n_feat, L = c->n_blocks;
    int rc = 0;
#define ADD(...)                                                                               \
    do {                                                                                       \
        if ((rc = add_tensor(m, __VA_ARGS__)) < 0) return rc;                                  \
    } while (0)
    ADD(&m->seq_emb, INIT_NORMAL, 0, K, D, "sequence_embedding");
    ADD(&m->je_w, INIT_UNIFORM, F, D, F, "joint_embed.weight");
    ADD(&m->je_b, INIT_UNIFORM, F, D, 0, "joint_embed.bias");
    if (c->cond) {
        ADD(&m->ce_w, INIT_UNIFORM, K * F, D, K * F, "cond_embed.weight");
        ADD(&m->ce_b, INIT_UNIFORM, K * F, D, 0, "cond_embed.bias");
    }
    const char *tp = c->temb == MDC_TEMB_MDM ? "embed_timestep.time_embed" : "time_embed";
    ADD(&m->te0_w, INIT_UNIFORM, D, D, D, "%s.0.weight", tp);
    ADD(&m->te0_b, INIT_UNIFORM, D, D, 0, "%s.0.bias", tp);
    ADD(&m->te2_w, INIT_UNIFORM, D, D, D, "%s.2.weight", tp);
    ADD(&m->te2_b, INIT_UNIFORM, D, D, 0, "%s.2.bias", tp);
    /* all Stylization emb linears: weights of (block 0 sa, block 0 ffn, block 1 sa, ...) */
    for (int i = 0; i < L; i++) {
        ADD(&m->blocks[i].sa_emb_w, INIT_UNIFORM, D, 2 * D, D,
            BLK "sa_block.proj_out.emb_layers.1.weight", i);
        ADD(&m->blocks[i].ff_emb_w, INIT_UNIFORM, D, 2 * D, D,
            BLK "ffn.proj_out.emb_layers.1.weight", i);
    }
    for (int i = 0; i < L; i++) {
        ADD(&m->blocks[i].sa_emb_b, INIT_UNIFORM, D, 2 * D, 0,
            BLK "sa_block.proj_out.emb_layers.1.bias", i);
        ADD(&m->blocks[i].ff_emb_b, INIT_UNIFORM, D, 2 * D, 0,
            BLK "ffn.proj_out.emb_layers.1.bias", i);
    }
    for (int i = 0; i < L; i++) {
        block_t *b = &m->blocks[i];
        ADD(&b->sa_norm_w, INIT_ONE, 0, D, 0, BLK "sa_block.norm.weight", i);
        ADD(&b->sa_norm_b, INIT_ZERO, 0, D, 0, BLK "sa_block.norm.bias", i);
        ADD(&b->wq, INIT_UNIFORM, D, D, D, BLK "sa_block.query.weight", i);
        ADD(&b->wk, INIT_UNIFORM, D, D, D, BLK "sa_block.key.weight", i);
        ADD(&b->wv, INIT_UNIFORM, D, D, D, BLK "sa_block.value.weight", i);
        ADD(&b->sa_sn_w, INIT_ONE, 0, D, 0, BLK "sa_block.proj_out.norm.weight", i);
        ADD(&b->sa_sn_b, INIT_ZERO, 0, D, 0, BLK "sa_block.proj_out.norm.bias", i);
        ADD(&b->sa_out_w, INIT_ZERO, 0, D, D, BLK "sa_block.proj_out.out_layers.2.weight", i);
        ADD(&b->sa_out_b, INIT_ZERO, 0, D, 0, BLK "sa_block.proj_out.out_layers.2.bias", i);
        ADD(&b->ff_w1, INIT_UNIFORM, D, FF, D, BLK "ffn.linear1.weight", i);
        ADD(&b->ff_b1, INIT_UNIFORM, D, FF, 0, BLK "ffn.linear1.bias", i);
        ADD(&b->ff_w2, INIT_ZERO, 0, D, FF, BLK "ffn.linear2.weight", i);
        ADD(&b->ff_b2, INIT_ZERO, 0, D, 0, BLK "ffn.linear2.bias", i);
        ADD(&b->ff_sn_w, INIT_ONE, 0, D, 0, BLK "ffn.proj_out.norm.weight", i);
        ADD(&b->ff_sn_b, INIT_ZERO, 0, D, 0, BLK "ffn.proj_out.norm.bias", i);
        ADD(&b->ff_out_w, INIT_ZERO, 0, D, D, BLK "ffn.proj_out.out_layers.2.weight", i);
        ADD(&b->ff_out_b, INIT_ZERO, 0, D, 0, BLK "ffn.proj_out.out_layers.2.bias", i);
        if (c->gate) {
            ADD(&b->gate_w, INIT_UNIFORM, 2 * D, D, 2 * D, BLK "feature_fusion_gate.0.weight", i);
            ADD(&b->gate_b, INIT_UNIFORM, 2 * D, D, 0, BLK "feature_fusion_gate.0.bias", i);
        }
    }
    ADD(&m->out_w, INIT_ZERO, 0, F, D, "out.weight");
    ADD(&m->out_b, INIT_ZERO, 0, F, 0, "out.bias");
#undef ADD
    return MDC_OK;
}

int mdc_model_new(const mdc_model_config_t *cfg, mdc_model_t **out, mdc_error_t *err) {
    *out = NULL;
    int rc = mdc_model_config_validate(cfg, err);
    if (rc < 0) return rc;
    mdc_model_t *m = calloc(1, sizeof *m);
    if (!m) return mdc_error_set(err, MDC_ENOMEM, "out of memory for the model");
    m->cfg = *cfg;
    m->blocks = calloc((size_t) cfg->n_blocks, sizeof *m->blocks);
    if (!m->blocks || build_table(m) < 0) {
        mdc_model_free(m);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for the tensor table");
    }
    MDC_ASSERT(m->n_params == mdc_model_config_n_params(cfg));
    /* 64-byte alignment keeps every GEMM operand on cache lines (all sizes are even). */
    size_t bytes = (m->n_params * sizeof(float) + 63) / 64 * 64;
    m->params = mdc_bigbuf_alloc(bytes);
    if (!m->params) {
        size_t n = m->n_params;
        mdc_model_free(m);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for %zu parameters (%.1f MB)", n,
                             bytes / 1e6);
    }
    m->params_bytes = bytes;
    for (int i = 0; i < m->n_tensors; i++) *m->tensors[i].view = m->params + m->tensors[i].off;
    for (int i = 0; i < cfg->n_blocks; i++) {
        block_t *b = &m->blocks[i];
        MDC_ASSERT(b->wk == b->wq + (size_t) cfg->latent * cfg->latent);
        MDC_ASSERT(b->wv == b->wk + (size_t) cfg->latent * cfg->latent);
        b->wqkv = b->wq;
    }
    /* the all-blocks Stylization GEMM relies on this layout (see build_table) */
    m->emb_w_all = m->blocks[0].sa_emb_w;
    m->emb_b_all = m->blocks[0].sa_emb_b;
    const size_t D2 = 2 * (size_t) cfg->latent;
    for (int i = 0; i < cfg->n_blocks; i++) {
        MDC_ASSERT(m->blocks[i].sa_emb_w == m->emb_w_all + (size_t) (2 * i) * D2 * cfg->latent);
        MDC_ASSERT(m->blocks[i].ff_emb_w == m->emb_w_all + (size_t) (2 * i + 1) * D2 * cfg->latent);
        MDC_ASSERT(m->blocks[i].sa_emb_b == m->emb_b_all + (size_t) (2 * i) * D2);
        MDC_ASSERT(m->blocks[i].ff_emb_b == m->emb_b_all + (size_t) (2 * i + 1) * D2);
    }
    *out = m;
    return MDC_OK;
}

void mdc_model_free(mdc_model_t *m) {
    if (!m) return;
    mdc_bigbuf_free(m->params, m->params_bytes);
    free(m->tensors);
    free(m->blocks);
    free(m);
}

const mdc_model_config_t *mdc_model_get_config(const mdc_model_t *m) {
    return &m->cfg;
}

size_t mdc_model_n_params(const mdc_model_t *m) {
    size_t n = 0;
    for (int i = 0; i < m->n_tensors; i++) n += m->tensors[i].numel;
    return n;
}

int mdc_model_n_tensors(const mdc_model_t *m) {
    return m->n_tensors;
}

static void tensor_out(const mdc_model_t *m, int i, mdc_tensor_t *out) {
    const tdef_t *t = &m->tensors[i];
    out->name = t->name;
    out->ndim = t->ndim;
    out->shape[0] = t->shape[0];
    out->shape[1] = t->shape[1];
    out->numel = t->numel;
    out->data = m->params + t->off;
}

int mdc_model_tensor(const mdc_model_t *m, int i, mdc_tensor_t *out) {
    if (i < 0 || i >= m->n_tensors) return MDC_ERANGE;
    tensor_out(m, i, out);
    return MDC_OK;
}

int mdc_model_find_tensor(const mdc_model_t *m, const char *name, mdc_tensor_t *out) {
    for (int i = 0; i < m->n_tensors; i++)
        if (!strcmp(m->tensors[i].name, name)) {
            if (out) tensor_out(m, i, out);
            return MDC_OK;
        }
    return MDC_ENOTFOUND;
}

float *mdc_model_params(mdc_model_t *m) {
    return m->params;
}

/* PyTorch defaults (reference §1.7): nn.Linear's kaiming_uniform(a = sqrt 5) is
 * U(+-1/sqrt(fan_in)) for the weight, and its bias is U(+-1/sqrt(fan_in)); LayerNorm 1/0;
 * sequence_embedding N(0, 1); zeros where the authors zero_module() a layer. Drawn from one
 * generator in table order, so a seed gives the same model on every machine. */
void mdc_model_init(mdc_model_t *m, uint64_t seed) {
    mdc_rng_t r;
    mdc_rng_seed(&r, seed);
    for (int i = 0; i < m->n_tensors; i++) {
        const tdef_t *t = &m->tensors[i];
        float *p = m->params + t->off;
        switch (t->init) {
        case INIT_ZERO: memset(p, 0, t->numel * sizeof(float)); break;
        case INIT_ONE:
            for (size_t k = 0; k < t->numel; k++) p[k] = 1.0f;
            break;
        case INIT_NORMAL: mdc_rng_normal_fill(&r, p, t->numel); break;
        case INIT_UNIFORM: {
            double bound = 1.0 / sqrt((double) t->fan_in);
            for (size_t k = 0; k < t->numel; k++)
                p[k] = (float) ((2.0 * mdc_rng_uniform(&r) - 1.0) * bound);
            break;
        }
        }
    }
}

/* ================================================================== context */

struct mdc_ctx {
    const mdc_model_t *m;
    int max_batch;
    float *block;  /* one allocation for everything below (a bigbuf) */
    size_t block_bytes;
    float *tsin;   /* (Bm, D) sinusoidal timestep features */
    float *th;     /* (Bm, D) time MLP hidden */
    float *emb;    /* (Bm, D) time MLP + cond_embed */
    float *cemb;   /* (Bm, D) cond_embed output */
    float *semb;   /* (Bm, D) SiLU(emb) */
    float *E;      /* (Bm, 2L*2D) scale|shift of every Stylization block */
    float *h;      /* (Bm*K, D) residual stream */
    float *a;      /* (Bm*K, D) SA sub-block output */
    float *f;      /* (Bm*K, D) FFN sub-block output */
    float *n;      /* (Bm*K, D) LayerNorm / Stylization SiLU output */
    float *y;      /* (Bm*K, D) attention output, FFN linear2 output, gate pre-activation */
    float *qkv;    /* (Bm*K, 3D) */
    float *z1;     /* (Bm*K, FF) FFN hidden */
    float *probs;  /* (Bm, H, K, K) */
    float *skips;  /* (L/2, Bm*K, D) */
};

mdc_ctx_t *mdc_ctx_new(const mdc_model_t *m, int max_batch) {
    if (!m || max_batch < 1) return NULL;
    const mdc_model_config_t *c = &m->cfg;
    const size_t B = (size_t) max_batch, D = c->latent, FF = c->ffn, K = c->n_coef;
    const size_t L = c->n_blocks, H = c->heads, M = B * K;
    /* each array rounded up to 16 floats so every one starts on a 64-byte line */
#define R16(x) (((x) + 15) / 16 * 16)
    size_t sizes[] = {R16(B * D),     R16(B * D), R16(B * D), R16(B * D), R16(B * D),
                      R16(B * 4 * L * D), R16(M * D), R16(M * D), R16(M * D), R16(M * D),
                      R16(M * D),     R16(M * 3 * D), R16(M * FF), R16(B * H * K * K),
                      R16((L / 2) * M * D)};
#undef R16
    size_t total = 0;
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) total += sizes[i];
    mdc_ctx_t *ctx = calloc(1, sizeof *ctx);
    if (!ctx) return NULL;
    ctx->block_bytes = total * sizeof(float);
    ctx->block = mdc_bigbuf_alloc(ctx->block_bytes);
    if (!ctx->block) {
        free(ctx);
        return NULL;
    }
    ctx->m = m;
    ctx->max_batch = max_batch;
    float **ptrs[] = {&ctx->tsin, &ctx->th, &ctx->emb, &ctx->cemb, &ctx->semb,
                      &ctx->E,    &ctx->h,  &ctx->a,   &ctx->f,    &ctx->n,
                      &ctx->y,    &ctx->qkv, &ctx->z1, &ctx->probs, &ctx->skips};
    float *p = ctx->block;
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        *ptrs[i] = p;
        p += sizes[i];
    }
    return ctx;
}

void mdc_ctx_free(mdc_ctx_t *ctx) {
    if (!ctx) return;
    mdc_bigbuf_free(ctx->block, ctx->block_bytes);
    free(ctx);
}

int mdc_ctx_max_batch(const mdc_ctx_t *ctx) {
    return ctx->max_batch;
}

/* ================================================================== forward */

/* C (M, N) (+)= A (M, K; row stride lda) . W^T, W (N, K; row stride ldw). */
static void gemm_nt(float *C, size_t ldc, const float *A, size_t lda, const float *W,
                    size_t ldw, size_t M, size_t N, size_t K, float beta) {
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, (int) M, (int) N, (int) K, 1.0f, A,
                (int) lda, W, (int) ldw, beta, C, (int) ldc);
}

/* dst (M, D) = src (M, D) + bias (D): the C operand of a GEMM that adds a residual. */
static void residual_bias(float *dst, const float *src, const float *bias, size_t M, size_t D) {
    for (size_t r = 0; r < M; r++) {
        const float *s = src + r * D;
        float *d = dst + r * D;
        for (size_t c = 0; c < D; c++) d[c] = s[c] + bias[c];
    }
}

static void fill_rows(float *dst, const float *bias, size_t M, size_t N) {
    for (size_t r = 0; r < M; r++) memcpy(dst + r * N, bias, N * sizeof(float));
}

/* One TemporalDiffusionTransformerDecoderLayer (+ MDC-Net gate). h (M, D) is the block
 * input and receives the block output. Stylization scale|shift come from E. */
static void block_forward(const mdc_model_t *m, mdc_ctx_t *x, int i, size_t B) {
    const mdc_model_config_t *c = &m->cfg;
    const block_t *b = &m->blocks[i];
    const size_t D = c->latent, FF = c->ffn, T = c->n_coef, H = c->heads;
    const size_t M = B * T, ldE = (size_t) 4 * c->n_blocks * D;
    const float *E_sa = x->E + (size_t) (2 * i) * 2 * D, *E_ff = E_sa + 2 * D;

    /* SA: a = h + Styl(Attn(LN(h))) */
    mdc_nn_layernorm_forward(x->n, NULL, NULL, x->h, b->sa_norm_w, b->sa_norm_b, M, D);
    gemm_nt(x->qkv, 3 * D, x->n, D, b->wqkv, D, M, 3 * D, D, 0.0f);
    mdc_nn_attention_forward(x->y, x->probs, x->qkv, B, T, H, D / H);
    mdc_nn_ln_film_silu_forward(x->n, NULL, NULL, NULL, x->y, b->sa_sn_w, b->sa_sn_b, E_sa, B, T,
                                D, ldE);
    residual_bias(x->a, x->h, b->sa_out_b, M, D);
    gemm_nt(x->a, D, x->n, D, b->sa_out_w, D, M, D, D, 1.0f);

    /* FFN: f = a + Styl(linear2(GELU(linear1(a)))) */
    fill_rows(x->z1, b->ff_b1, M, FF);
    gemm_nt(x->z1, FF, x->a, D, b->ff_w1, D, M, FF, D, 1.0f);
    mdc_nn_gelu_forward(x->z1, x->z1, M * FF);
    fill_rows(x->y, b->ff_b2, M, D);
    gemm_nt(x->y, D, x->z1, FF, b->ff_w2, FF, M, D, FF, 1.0f);
    mdc_nn_ln_film_silu_forward(x->n, NULL, NULL, NULL, x->y, b->ff_sn_w, b->ff_sn_b, E_ff, B, T,
                                D, ldE);
    residual_bias(x->f, x->a, b->ff_out_b, M, D);
    gemm_nt(x->f, D, x->n, D, b->ff_out_w, D, M, D, D, 1.0f);

    if (c->gate) {
        /* g = sigmoid(W [a ; f] + b): W's first D columns read a, the last D read f */
        fill_rows(x->y, b->gate_b, M, D);
        gemm_nt(x->y, D, x->a, D, b->gate_w, 2 * D, M, D, D, 1.0f);
        gemm_nt(x->y, D, x->f, D, b->gate_w + D, 2 * D, M, D, D, 1.0f);
        mdc_nn_gate_forward(x->h, x->y, x->a, x->f, M * D);
    } else {
        float *t = x->h;
        x->h = x->f;
        x->f = t;
    }
}

int mdc_model_forward(const mdc_model_t *m, mdc_ctx_t *ctx, int B, const float *x,
                      const int *t, const float *cond, const unsigned char *has_cond,
                      float *eps) {
    if (!m || !ctx || ctx->m != m || B < 1 || B > ctx->max_batch || !x || !t || !eps)
        return MDC_EINVAL;
    const mdc_model_config_t *c = &m->cfg;
    for (int b = 0; b < B; b++)
        if (t[b] < 0 || t[b] >= c->n_steps) return MDC_EINVAL;
    const size_t D = c->latent, T = c->n_coef, F = c->n_feat, L = c->n_blocks;
    const size_t M = (size_t) B * T, Bs = (size_t) B;

    /* emb (B, D) = time MLP(sinusoid(t)) [+ cond_embed(cond)]; E = every Stylization
     * block's scale|shift in one GEMM (the stage train.c runs too) */
    const mdc_nn_embed_weights_t ew = {m->te0_w,   m->te0_b,     m->te2_w,
                                       m->te2_b,   c->cond ? m->ce_w : NULL,
                                       m->ce_b,    m->emb_w_all, m->emb_b_all};
    const mdc_nn_embed_bufs_t eb = {ctx->tsin, ctx->th,   ctx->th, ctx->emb,
                                    ctx->cemb, ctx->semb, ctx->E};
    mdc_nn_embed_forward(&ew, &eb, t, cond, has_cond, Bs, D, T * F, L, c->temb);

    /* h (M, D) = joint_embed(x) + sequence_embedding */
    for (size_t b = 0; b < Bs; b++)
        for (size_t n = 0; n < T; n++)
            residual_bias(ctx->h + (b * T + n) * D, m->seq_emb + n * D, m->je_b, 1, D);
    gemm_nt(ctx->h, D, x, F, m->je_w, F, M, D, F, 1.0f);

    for (size_t i = 0; i < L; i++) {
        float *skip = NULL;
        if (c->skips) {
            size_t j = i < L / 2 ? i : L - 1 - i;
            skip = ctx->skips + j * M * D;
            if (i < L / 2) memcpy(skip, ctx->h, M * D * sizeof(float));
        }
        block_forward(m, ctx, (int) i, Bs);
        if (c->skips && i >= L / 2)
            for (size_t k = 0; k < M * D; k++) ctx->h[k] += skip[k];
    }

    fill_rows(eps, m->out_b, M, F);
    gemm_nt(eps, F, ctx->h, D, m->out_w, D, M, F, D, 1.0f);
    return MDC_OK;
}

/* ================================================================== cost model */

int mdc_model_gemm_shapes(const mdc_model_config_t *c, int B, mdc_gemm_shape_t *out, int max) {
    const int D = c->latent, FF = c->ffn, T = c->n_coef, F = c->n_feat, L = c->n_blocks;
    const int M = B * T;
    mdc_gemm_shape_t all[MDC_MODEL_MAX_GEMM_SHAPES];
    int n = 0;
#define SH(m_, n_, k_, cnt_, what_) all[n++] = (mdc_gemm_shape_t){m_, n_, k_, cnt_, what_}
    SH(B, D, D, 2, "time_embed");
    if (c->cond) SH(B, D, T * F, 1, "cond_embed");
    SH(B, 4 * L * D, D, 1, "stylization.emb (all blocks)");
    SH(M, D, F, 1, "joint_embed");
    SH(M, 3 * D, D, L, "query|key|value");
    SH(M, D, D, L * (2 + (c->gate ? 2 : 0)), "stylization.out + gate halves");
    SH(M, FF, D, L, "ffn.linear1");
    SH(M, D, FF, L, "ffn.linear2");
    SH(M, F, D, 1, "out");
#undef SH
    if (n > max) n = max;
    memcpy(out, all, (size_t) n * sizeof *out);
    return n;
}

double mdc_model_attention_flops(const mdc_model_config_t *c, int B) {
    /* scores q.k and the weighted sum P.v: 2 x (B H T T dh) multiply-adds per block */
    const double T = c->n_coef;
    return 2.0 * 2.0 * B * T * T * c->latent * c->n_blocks;
}

double mdc_model_forward_flops(const mdc_model_config_t *cfg, int B) {
    mdc_gemm_shape_t sh[MDC_MODEL_MAX_GEMM_SHAPES];
    int n = mdc_model_gemm_shapes(cfg, B, sh, MDC_MODEL_MAX_GEMM_SHAPES);
    double f = mdc_model_attention_flops(cfg, B);
    for (int i = 0; i < n; i++) f += 2.0 * sh[i].M * sh[i].N * sh[i].K * sh[i].count;
    return f;
}
