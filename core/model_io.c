/*
 * model_io.c - model weights as safetensors: mdc_model_load / mdc_model_save.
 *
 * File layout: every parameter tensor under its PyTorch state_dict name, F32, PyTorch shape;
 * __metadata__ holds "format": "pt" (what Python's safetensors.torch writes) and the full
 * model config as "mdc.*" keys (mdc_model_config_key), so a file describes itself and
 * `safetensors.torch.load_file` gives a state_dict the authors' classes accept unchanged.
 *
 * Load is strict on purpose — a model that loads is a model whose every parameter came from
 * the file: the config must be complete and valid, every tensor the config implies must be
 * present as F32 with exactly its shape, and the file may hold nothing else. Each refusal
 * names the tensor and says what was expected; shape and membership errors also print the
 * config from __metadata__, since a mismatch usually means that config is wrong.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "safetensors.h"

/* "n_blocks 4, latent 512, ffn 1024, heads 8, K 20, F 48, gate 1, skips 1, cond 1, temb mdm" */
static void describe(const mdc_model_config_t *c, char *buf, size_t n) {
    snprintf(buf, n,
             "n_blocks %d, latent %d, ffn %d, heads %d, n_coef %d, n_feat %d, gate %d, cond %d, "
             "temb %s",
             c->n_blocks, c->latent, c->ffn, c->heads, c->n_coef, c->n_feat, c->gate, c->cond,
             c->temb == MDC_TEMB_MDM ? "mdm" : "humanmac");
}

static void shape_str(char *buf, size_t n, int ndim, const uint64_t *shape) {
    size_t k = (size_t) snprintf(buf, n, "[");
    for (int d = 0; d < ndim && k < n; d++)
        k += (size_t) snprintf(buf + k, n - k, "%s%llu", d ? ", " : "", (unsigned long long) shape[d]);
    if (k < n) snprintf(buf + k, n - k, "]");
}

static int config_from_meta(const mdc_safetensors_t *st, mdc_model_config_t *cfg,
                            mdc_error_t *err) {
    memset(cfg, 0, sizeof *cfg);
    char buf[64];
    for (int i = 0; mdc_model_config_key(cfg, i, buf, sizeof buf); i++) {
        const char *key = mdc_model_config_key(cfg, i, NULL, 0);
        const char *v = mdc_safetensors_meta(st, key);
        if (!v)
            return mdc_error_set(err, MDC_ECONFIG,
                                 "__metadata__ lacks \"%s\": not an mdc model file (every mdc.* "
                                 "config key must be present)",
                                 key);
        if (mdc_model_config_set(cfg, key, v, err) < 0)
            return mdc_error_prefix(err, MDC_ECONFIG, "__metadata__");
    }
    for (int i = 0; i < st->n_meta; i++) {
        const char *k = st->meta_keys[i];
        if (strncmp(k, "mdc.", 4)) continue; /* other tools' keys ("format") are fine */
        mdc_model_config_t probe = *cfg;
        if (mdc_model_config_set(&probe, k, st->meta_values[i], NULL) == MDC_ENOTFOUND)
            return mdc_error_set(err, MDC_ECONFIG,
                                 "__metadata__ has unknown config key \"%s\" (written by a newer "
                                 "mdc?)",
                                 k);
    }
    int rc = mdc_model_config_validate(cfg, err);
    if (rc < 0) return mdc_error_prefix(err, MDC_ECONFIG, "__metadata__ config");
    return MDC_OK;
}

int mdc_model_load(const char *path, mdc_model_t **out, mdc_error_t *err) {
    *out = NULL;
    mdc_safetensors_t *st = NULL;
    int rc = mdc_safetensors_open(path, &st, err);
    if (rc < 0) return rc;
    mdc_model_config_t cfg;
    mdc_model_t *m = NULL;
    char cdesc[200], want[64], have[64];
    if ((rc = config_from_meta(st, &cfg, err)) < 0 || (rc = mdc_model_new(&cfg, &m, err)) < 0)
        goto fail;
    describe(&cfg, cdesc, sizeof cdesc);
    for (int i = 0; i < mdc_model_n_tensors(m); i++) {
        mdc_tensor_t t;
        mdc_model_tensor(m, i, &t);
        uint64_t ws[2] = {(uint64_t) t.shape[0], (uint64_t) t.shape[1]};
        shape_str(want, sizeof want, t.ndim, ws);
        const mdc_st_tensor_t *ft = mdc_safetensors_find(st, t.name);
        if (!ft) {
            rc = mdc_error_set(err, MDC_EFORMAT,
                               "tensor '%s' (F32 %s) is missing; the config in __metadata__ (%s) "
                               "needs it",
                               t.name, want, cdesc);
            goto fail;
        }
        if (ft->dtype != MDC_ST_F32) {
            rc = mdc_error_set(err, MDC_EFORMAT, "tensor '%s' is %s; expected F32", t.name,
                               mdc_st_dtype_name(ft->dtype));
            goto fail;
        }
        int same = ft->ndim == t.ndim;
        for (int d = 0; same && d < t.ndim; d++) same = ft->shape[d] == ws[d];
        if (!same) {
            shape_str(have, sizeof have, ft->ndim, ft->shape);
            rc = mdc_error_set(err, MDC_ESHAPE,
                               "tensor '%s' has shape %s; the config in __metadata__ (%s) expects "
                               "%s",
                               t.name, have, cdesc, want);
            goto fail;
        }
        mdc_safetensors_read_f32(st, ft, t.data);
        /* One NaN or Inf poisons every output of the network (a sampler step could never
         * succeed), so such a file is refused here, where the message can name the tensor. */
        for (size_t e = 0; e < t.numel; e++)
            if (!isfinite(t.data[e])) {
                rc = mdc_error_set(err, MDC_ENUMERIC,
                                   "tensor '%s' element %zu is %s; a model's weights must all "
                                   "be finite (a diverged training run or a corrupt file)",
                                   t.name, e, isnan(t.data[e]) ? "NaN" : "infinite");
                goto fail;
            }
    }
    for (int i = 0; i < st->n_tensors; i++)
        if (mdc_model_find_tensor(m, st->tensors[i].name, NULL) < 0) {
            rc = mdc_error_set(err, MDC_EFORMAT,
                               "tensor '%s' in the file is not part of a model with the config in "
                               "__metadata__ (%s)",
                               st->tensors[i].name, cdesc);
            goto fail;
        }
    mdc_safetensors_free(st);
    *out = m;
    return MDC_OK;
fail:
    mdc_model_free(m);
    mdc_safetensors_free(st);
    return mdc_error_prefix(err, rc, "%s", path);
}

int mdc_model_save(const mdc_model_t *m, const char *path, mdc_error_t *err) {
    const int n = mdc_model_n_tensors(m);
    mdc_st_entry_t *e = calloc((size_t) n, sizeof *e);
    uint64_t *shapes = calloc((size_t) n * 2, sizeof *shapes);
    enum { MAXK = 64 };
    const char *meta[2 * (MAXK + 1)];
    char vals[MAXK][64];
    if (!e || !shapes) {
        free(e);
        free(shapes);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory");
    }
    for (int i = 0; i < n; i++) {
        mdc_tensor_t t;
        mdc_model_tensor(m, i, &t);
        shapes[2 * i] = (uint64_t) t.shape[0];
        shapes[2 * i + 1] = (uint64_t) t.shape[1];
        e[i] = (mdc_st_entry_t){t.name, MDC_ST_F32, t.ndim, shapes + 2 * i, t.data};
    }
    int nm = 0;
    meta[2 * nm] = "format";
    meta[2 * nm++ + 1] = "pt";
    const mdc_model_config_t *cfg = mdc_model_get_config(m);
    for (int i = 0; i < MAXK; i++) {
        const char *k = mdc_model_config_key(cfg, i, vals[i], sizeof vals[i]);
        if (!k) break;
        meta[2 * nm] = k;
        meta[2 * nm++ + 1] = vals[i];
    }
    int rc = mdc_safetensors_write(path, e, n, meta, nm, err);
    free(e);
    free(shapes);
    return rc;
}
