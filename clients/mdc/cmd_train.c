/*
 * cmd_train.c - `mdc train`: train a model on motion clips, with checkpoints and resume.
 *
 * The loop is the trainer's (core/train.h) over batches from the dataset (core/dataset.h):
 * each step draws B augmented training windows with the trainer's data generator, takes one
 * optimizer step, and every --log-every steps prints a progress line (step, mean loss since
 * the last line, samples/s, ETA) and appends a row to RUN/log.csv; every --val-every steps
 * it also computes the validation loss of the EMA model on a fixed set of validation windows
 * with fixed t and noise (so the figures of one run are comparable with each other).
 *
 * Checkpoints: RUN/ckpt.safetensors (model, EMA, Adam moments, step, generators) and
 * RUN/model.safetensors (the EMA weights, loadable by any mdc command), both written
 * atomically every --ckpt-every steps, at the end, and when SIGINT or SIGTERM arrives: the
 * handler only sets a flag; the loop checkpoints at the next step boundary and exits 0.
 * `--resume RUN` reloads everything from RUN/ckpt.safetensors (the config comes from the
 * file) and continues; with the same data and flags the losses are bit-identical to an
 * uninterrupted run. log.csv is appended to, so a resumed run keeps one log.
 *
 * `--bench` times training steps on random batches of the config (no data needed) and
 * prints samples/s; scripts/bench-train.sh runs it beside tests/ref/bench_train.py.
 *
 * Threads: --threads T (default: all cores) pthreads run the trainer's row-wise ops and, by
 * default, its GEMMs too (each split in T single-threaded sgemm calls, OpenBLAS set to one
 * thread; --split-gemm 0 hands the GEMMs to T OpenBLAS threads instead, whose idle workers
 * spin and slow the row-wise regions). Runs are reproducible for a given T; a different T
 * changes only the summation order of LayerNorm parameter gradients (float round-off).
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cmd.h"
#include "dataset.h"
#include "diffusion.h"
#include "model.h"
#include "readopts.h"
#include "safetensors.h"
#include "train.h"

#define MAX_DATA 32
#define VAL_WINDOWS 256

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig) {
    (void) sig;
    g_stop = 1;
}

typedef struct opts {
    const char *config, *out, *resume;
    const char *data[MAX_DATA], *val[MAX_DATA], *set[MAX_DATA];
    int n_data, n_val, n_set;
    long steps, batch, threads, seed, ckpt_every, log_every, val_every, epoch_steps, ema_start;
    long his_max, fut_max;
    double lr, gamma, cond_keep, dropout, val_fraction;
    int milestones[MDC_TRAIN_MAX_MILESTONES], n_milestones, bench;
    long split_gemm;
    int scheme; /* mdc_split_scheme_t, -1 = not given */
} opts_t;

static int parse_milestones(const char *s, opts_t *o) {
    o->n_milestones = 0;
    if (!*s) return 0;
    const char *p = s;
    while (*p) {
        char *end;
        long v = strtol(p, &end, 10);
        if (end == p || v < 0 || o->n_milestones == MDC_TRAIN_MAX_MILESTONES) return -1;
        o->milestones[o->n_milestones++] = (int) v;
        p = *end == ',' ? end + 1 : end;
        if (*end && *end != ',') return -1;
    }
    return 0;
}

/* The command line: rows point into opt; parse() copies it out. */
static opts_t opt;

static int opt_skeleton(const char *v, void *user) {
    (void) user;
    return mdc_cli_skeleton("train", v);
}

/* --data and --val-data (user: the flag) */
static int opt_data(const char *v, void *flag) {
    int val = ((const char *) flag)[2] == 'v';
    if ((val ? opt.n_val : opt.n_data) == MAX_DATA) {
        fprintf(stderr, "mdc train: at most %d %s paths\n", MAX_DATA, (const char *) flag);
        return -1;
    }
    if (val)
        opt.val[opt.n_val++] = v;
    else
        opt.data[opt.n_data++] = v;
    return 0;
}

static int opt_set(const char *v, void *user) {
    (void) user;
    if (opt.n_set == MAX_DATA || !strchr(v, '=')) {
        fprintf(stderr, "mdc train: --set KEY=VALUE (at most %d), got '%s'\n", MAX_DATA, v);
        return -1;
    }
    opt.set[opt.n_set++] = v;
    return 0;
}

static int opt_scheme(const char *v, void *user) {
    (void) user;
    if ((opt.scheme = mdc_split_scheme_parse(v)) < 0) {
        fprintf(stderr, "mdc train: --split-scheme: expected stratified or hash, got '%s'\n", v);
        return -1;
    }
    return 0;
}

static int opt_milestones(const char *v, void *user) {
    (void) user;
    if (parse_milestones(v, &opt)) {
        fprintf(stderr,
                "mdc train: --milestones: expected epochs like 75,150 (at most "
                "%d)\n",
                MDC_TRAIN_MAX_MILESTONES);
        return -1;
    }
    return 0;
}

static const mdcc_opt_t options[] = {
    MDCC_STRING("--config", "--config C",
                "paper | humanmac | default | tiny, or a model .safetensors to\n"
                "start from (its config and weights)",
                &opt.config),
    MDCC_FN("--set", "--set KEY=VALUE",
            "change a field of the named config (repeatable), e.g.\n"
            "--set latent=384 --set ffn=768 --set window=100",
            opt_set, NULL),
    MDCC_FN("--data", "--data PATH", "BVH/CSV file or folder (recursive); split by clip key",
            opt_data, "--data"),
    MDCC_FN("--val-data", "--val-data PATH", "file or folder used for validation only", opt_data,
            "--val-data"),
    MDCC_FN("--skeleton", "--skeleton MAP",
            "BVH mapping table: built-in name, table file or 'auto'\n"
            "(default: the built-in that fits, else automatic; docs/RIGS.md)",
            opt_skeleton, NULL),
    MDCC_STRING("--out", "--out RUN", "run folder: ckpt.safetensors, model.safetensors, log.csv",
                &opt.out),
    MDCC_STRING("--resume", "--resume RUN",
                "continue the run in RUN from its checkpoint (its config;\n"
                "--config is then ignored; pass the same data and flags)",
                &opt.resume),
    MDCC_INT64("--steps", "--steps N", "total optimizer steps (default 20000)", &opt.steps, 1,
               1000000000L),
    MDCC_INT64("--batch", "--batch B", "windows per step (default 64)", &opt.batch, 1, 4096),
    MDCC_DOUBLE("--lr", "--lr LR", "base learning rate (default 3e-4)", &opt.lr, 0, 1),
    MDCC_FN("--milestones", "--milestones E,..",
            "epochs where lr *= --gamma (default 75,150,225,275,350,450)", opt_milestones, NULL),
    MDCC_DOUBLE("--gamma", "--gamma G", "(default 0.9)", &opt.gamma, 1e-6, 10),
    MDCC_INT64("--epoch-steps", "--epoch-steps N",
               "steps per epoch (default: training windows / batch)", &opt.epoch_steps, 1,
               1000000000L),
    MDCC_INT64("--ema-start", "--ema-start N",
               "steps during which the EMA is a copy (default 2000)", &opt.ema_start, 0,
               1000000000L),
    MDCC_DOUBLE("--cond-keep", "--cond-keep P",
                "probability a batch keeps its condition (default 0.8)", &opt.cond_keep, 0, 1),
    MDCC_DOUBLE("--dropout", "--dropout P", "override the config's dropout", &opt.dropout, 0, 0.95),
    MDCC_INT64("--his-max", "--his-max N", "vary known start frames per window in [t_his, N]",
               &opt.his_max, 1, 100000),
    MDCC_INT64("--fut-max", "--fut-max N", "vary known end frames per window in [t_fut, N]",
               &opt.fut_max, 0, 100000),
    MDCC_DOUBLE("--val-fraction", "--val-fraction F", "share of clip keys held out (default 0.1)",
                &opt.val_fraction, 0, 1),
    MDCC_FN("--split-scheme", "--split-scheme S",
            "stratified (default: about F of each action/style stratum)\n"
            "| hash (the bundled model's split; core/dataset.h); written\n"
            "into the model file as train.split, kept on --resume",
            opt_scheme, NULL),
    MDCC_INT64("--threads", "--threads T", "trainer threads (default: all cores)", &opt.threads, 1,
               256),
    MDCC_INT64("--split-gemm", "--split-gemm 0|1",
               "1 (default with T > 1): the trainer splits GEMMs over its T\n"
               "threads, OpenBLAS at 1; 0: GEMMs on T OpenBLAS threads",
               &opt.split_gemm, 0, 1),
    MDCC_INT64("--seed", "--seed S", "seeds init, t/noise/dropout and the data order (default 0)",
               &opt.seed, 0, 0x7fffffffL),
    MDCC_INT64("--ckpt-every", "--ckpt-every N", "checkpoint interval in steps (default 1000)",
               &opt.ckpt_every, 1, 1000000000L),
    MDCC_INT64("--log-every", "--log-every N",
               "progress line and log.csv row interval (default 50)", &opt.log_every, 1,
               1000000000L),
    MDCC_INT64("--val-every", "--val-every N", "validation-loss interval (default 500; 0 = never)",
               &opt.val_every, 0, 1000000000L),
    MDCC_FLAG("--bench", "--bench", "time training steps on random batches and exit", &opt.bench),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc train --config C --data DIR [--data DIR ...] --out RUN [options]\n"
               "       mdc train --resume RUN --data DIR [...] [options]\n"
               "       mdc train --bench --config C [--batch B] [--steps N] [--threads T]\n");
    mdcc_opt_help(f, options, MDCC_N(options), 19);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc train",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s\n",
    .unknown_last_missing = 1,
    .usage = usage,
};

/* 0 parsed into *o, 1 --help printed, 2 usage error (printed). */
static int parse(int argc, char **argv, opts_t *o) {
    memset(&opt, 0, sizeof opt);
    opt.steps = 20000, opt.batch = 64, opt.seed = 0, opt.ckpt_every = 1000, opt.log_every = 50;
    opt.val_every = 500, opt.epoch_steps = 0, opt.ema_start = 2000, opt.lr = 3e-4;
    opt.gamma = 0.9, opt.cond_keep = 0.8, opt.dropout = -1, opt.val_fraction = 0.1;
    opt.his_max = -1, opt.fut_max = -1;
    opt.split_gemm = -1;
    opt.scheme = -1;
    mdc_train_params_t d = mdc_train_default_params();
    opt.n_milestones = d.n_milestones;
    memcpy(opt.milestones, d.milestones, sizeof opt.milestones);
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return 2;
    }
    *o = opt;
    return 0;
}

static int ends_with(const char *s, const char *e) {
    size_t n = strlen(s), k = strlen(e);
    return n >= k && !strcmp(s + n - k, e);
}

/* The model to train: a named config (initialised with the seed), a model file, or (resume)
 * a model whose config is read from the checkpoint's metadata. */
static int make_model(const opts_t *o, const char *ckpt, mdc_model_t **m, mdc_error_t *err) {
    mdc_model_config_t cfg;
    if (ckpt) {
        mdc_safetensors_t *st = NULL;
        int rc = mdc_safetensors_open(ckpt, &st, err);
        if (rc < 0) return rc;
        cfg = mdc_model_config_paper();
        char buf[64];
        for (int i = 0;; i++) {
            const char *k = mdc_model_config_key(&cfg, i, buf, sizeof buf);
            if (!k) break;
            const char *v = mdc_safetensors_meta(st, k);
            if (!v) {
                mdc_safetensors_free(st);
                return mdc_error_set(err, MDC_EFORMAT, "%s: no %s in the metadata", ckpt, k);
            }
            if ((rc = mdc_model_config_set(&cfg, k, v, err)) < 0) {
                mdc_safetensors_free(st);
                return rc;
            }
        }
        mdc_safetensors_free(st);
        return mdc_model_new(&cfg, m, err);
    }
    if (ends_with(o->config, ".safetensors")) {
        if (o->n_set)
            return mdc_error_set(err, MDC_EINVAL,
                                 "--set changes a named config, not a model file's (%s)",
                                 o->config);
        return mdc_model_load(o->config, m, err);
    }
    int rc = mdc_model_config_named(o->config, &cfg, err);
    if (rc < 0) return rc;
    for (int i = 0; i < o->n_set; i++) {
        char key[96];
        const char *eq = strchr(o->set[i], '=');
        snprintf(key, sizeof key, "%s%.*s", strncmp(o->set[i], "mdc.", 4) ? "mdc." : "",
                 (int) (eq - o->set[i]), o->set[i]);
        if ((rc = mdc_model_config_set(&cfg, key, eq + 1, err)) < 0) return rc;
    }
    if ((rc = mdc_model_config_validate(&cfg, err)) < 0) return rc;
    if ((rc = mdc_model_new(&cfg, m, err)) < 0) return rc;
    mdc_model_init(*m, (uint64_t) o->seed);
    return MDC_OK;
}

/* Validation loss of model on fixed windows with fixed (t, eps): mean MSE. */
typedef struct valset {
    int n, K, F;
    float *x0, *cond, *eps, *xt, *pred;
    int *t;
} valset_t;

static int valset_build(valset_t *v, const mdc_dataset_t *ds, const mdc_model_config_t *c,
                        const mdc_schedule_t *s, mdc_error_t *err) {
    memset(v, 0, sizeof *v);
    long nv = mdc_dataset_n_val_windows(ds, MDC_SPLIT_VAL);
    if (nv <= 0) return MDC_OK;
    v->n = nv < VAL_WINDOWS ? (int) nv : VAL_WINDOWS;
    v->K = c->n_coef, v->F = c->n_feat;
    size_t kf = (size_t) v->K * v->F;
    v->x0 = malloc(v->n * kf * sizeof(float));
    v->cond = malloc(v->n * kf * sizeof(float));
    v->eps = malloc(v->n * kf * sizeof(float));
    v->xt = malloc(v->n * kf * sizeof(float));
    v->pred = malloc(v->n * kf * sizeof(float));
    v->t = malloc(v->n * sizeof(int));
    if (!v->x0 || !v->cond || !v->eps || !v->xt || !v->pred || !v->t)
        return mdc_error_set(err, MDC_ENOMEM, "out of memory for validation windows");
    mdc_rng_t r;
    mdc_rng_seed(&r, 0x7a11da7e);
    for (int i = 0; i < v->n; i++) {
        long w = (long) ((double) i * nv / v->n); /* spread over the whole split */
        int rc = mdc_dataset_window(ds, MDC_SPLIT_VAL, w, NULL, v->x0 + i * kf, v->cond + i * kf,
                                    err);
        if (rc < 0) return rc;
        v->t[i] = 1 + (int) mdc_rng_below(&r, (uint64_t) (c->n_steps - 1));
        mdc_rng_normal_fill(&r, v->eps + i * kf, kf);
        double ab = s->alpha_bar[v->t[i]];
        for (size_t k = 0; k < kf; k++)
            v->xt[i * kf + k] = (float) (sqrt(ab) * v->x0[i * kf + k] +
                                         sqrt(1 - ab) * v->eps[i * kf + k]);
    }
    return MDC_OK;
}

static void valset_free(valset_t *v) {
    free(v->x0), free(v->cond), free(v->eps), free(v->xt), free(v->pred), free(v->t);
}

static double valset_loss(const valset_t *v, const mdc_model_t *m, mdc_ctx_t *ctx) {
    const int mb = mdc_ctx_max_batch(ctx);
    const size_t kf = (size_t) v->K * v->F;
    double s = 0;
    for (int i = 0; i < v->n; i += mb) {
        int b = v->n - i < mb ? v->n - i : mb;
        mdc_model_forward(m, ctx, b, v->xt + i * kf, v->t + i, v->cond + i * kf, NULL,
                          v->pred + i * kf);
    }
    for (size_t k = 0; k < v->n * kf; k++) {
        double d = (double) v->pred[k] - v->eps[k];
        s += d * d;
    }
    return s / (double) (v->n * kf);
}

static void fmt_eta(double s, char *buf, size_t n) {
    if (!(s >= 0) || s > 1e8) {
        snprintf(buf, n, "?");
        return;
    }
    long t = (long) (s + 0.5);
    if (t >= 3600)
        snprintf(buf, n, "%ldh%02ldm", t / 3600, t / 60 % 60);
    else
        snprintf(buf, n, "%ldm%02lds", t / 60, t % 60);
}

/* Adds the split to a written file's metadata ("train.split": the scheme name,
 * "train.val_fraction"), so `mdc eval` scores the model on clips its training never saw and
 * --resume keeps the split. Keys outside "mdc." are ignored by the model and checkpoint
 * loaders. The file is rewritten atomically (safetensors.h); the tensors' bytes are copied as
 * read, which is host order on the little-endian hosts mdc supports. */
static int stamp_split(const char *path, int scheme, double val_fraction, mdc_error_t *err) {
    mdc_safetensors_t *st = NULL;
    int rc = mdc_safetensors_open(path, &st, err);
    if (rc < 0) return rc;
    mdc_st_entry_t *ent = calloc((size_t) st->n_tensors + 1, sizeof *ent);
    const char **meta = calloc(2 * ((size_t) st->n_meta + 2), sizeof *meta);
    if (!ent || !meta) {
        free(ent), free(meta);
        mdc_safetensors_free(st);
        return mdc_error_set(err, MDC_ENOMEM, "out of memory rewriting %s", path);
    }
    for (int i = 0; i < st->n_tensors; i++) {
        const mdc_st_tensor_t *t = &st->tensors[i];
        ent[i] = (mdc_st_entry_t){t->name, t->dtype, t->ndim, t->shape,
                                  mdc_safetensors_data(st, t)};
    }
    int nm = 0;
    for (int i = 0; i < st->n_meta; i++)
        if (strncmp(st->meta_keys[i], "train.", 6)) {
            meta[2 * nm] = st->meta_keys[i];
            meta[2 * nm + 1] = st->meta_values[i];
            nm++;
        }
    char frac[32];
    snprintf(frac, sizeof frac, "%g", val_fraction);
    meta[2 * nm] = "train.split", meta[2 * nm + 1] = mdc_split_scheme_name(scheme), nm++;
    meta[2 * nm] = "train.val_fraction", meta[2 * nm + 1] = frac, nm++;
    rc = mdc_safetensors_write(path, ent, st->n_tensors, meta, nm, err);
    free(ent), free(meta);
    mdc_safetensors_free(st);
    return rc;
}

static int checkpoint(mdc_trainer_t *tr, const char *run, int scheme, double val_fraction,
                      mdc_error_t *err) {
    char path[4096];
    snprintf(path, sizeof path, "%s/ckpt.safetensors", run);
    int rc = mdc_trainer_save(tr, path, err);
    if (rc == 0) rc = stamp_split(path, scheme, val_fraction, err);
    if (rc < 0) return rc;
    snprintf(path, sizeof path, "%s/model.safetensors", run);
    rc = mdc_model_save(mdc_trainer_ema(tr), path, err);
    if (rc == 0) rc = stamp_split(path, scheme, val_fraction, err);
    return rc;
}

/* Statuses that mean the command line asked for something impossible (exit 2). */
static int usage_error(int rc) {
    return rc == MDC_EINVAL || rc == MDC_ECONFIG || rc == MDC_ENOTFOUND || rc == MDC_EPARSE;
}

/* ------------------------------------------------------------------ bench */

static int bench(const opts_t *o) {
    mdc_error_t err = {{0}};
    mdc_model_t *m = NULL;
    int rc = make_model(o, NULL, &m, &err);
    if (rc < 0) {
        fprintf(stderr, "mdc train: %s\n", err.msg);
        return usage_error(rc) ? 2 : 1;
    }
    const mdc_model_config_t *c = mdc_model_get_config(m);
    mdc_train_params_t tp = mdc_train_default_params();
    tp.seed = (uint64_t) o->seed;
    tp.threads = (int) o->threads;
    tp.split_gemm = o->split_gemm;
    if (o->dropout >= 0) tp.dropout = o->dropout;
    mdc_trainer_t *tr = NULL;
    if (mdc_trainer_new(m, (int) o->batch, &tp, &tr, &err) < 0) {
        fprintf(stderr, "mdc train: %s\n", err.msg);
        mdc_model_free(m);
        return 1;
    }
    const int B = (int) o->batch;
    size_t n = (size_t) B * c->n_coef * c->n_feat;
    float *x0 = malloc(n * sizeof(float)), *cond = malloc(n * sizeof(float));
    mdc_rng_t r;
    mdc_rng_seed(&r, 1);
    mdc_rng_normal_fill(&r, x0, n);
    mdc_rng_normal_fill(&r, cond, n);
    double loss = 0;
    long steps = o->steps == 20000 ? 20 : o->steps;
    for (int w = 0; w < 3; w++) mdc_trainer_step(tr, B, x0, cond, &loss, &err); /* warm-up */
    double best = 1e30, total = 0;
    for (long s = 0; s < steps; s++) {
        double t0 = mdc_cli_now();
        mdc_trainer_step(tr, B, x0, cond, &loss, &err);
        double dt = mdc_cli_now() - t0;
        total += dt;
        if (dt < best) best = dt;
    }
    double flops = mdc_train_step_flops(c, B);
    printf("mdc train --bench: config %s, %zu params, batch %d, dropout %.2f, threads %ld\n",
           o->config, mdc_model_n_params(m), B, tp.dropout < 0 ? c->dropout : tp.dropout,
           o->threads);
    printf("  %ld steps: mean %.1f ms/step, best %.1f ms -> %.1f samples/s (mean), %.1f "
           "(best); %.1f GFLOP/s\n",
           steps, 1e3 * total / steps, 1e3 * best, B * steps / total, B / best,
           flops * steps / total / 1e9);
    printf("samples_per_s %.3f\n", B * steps / total);
    free(x0), free(cond);
    mdc_trainer_free(tr);
    mdc_model_free(m);
    return 0;
}

/* ------------------------------------------------------------------ train */

static int run(int argc, char **argv) {
    opts_t o;
    int rc = parse(argc, argv, &o);
    if (rc) return rc == 1 ? 0 : rc;
    int threads = mdc_cli_set_threads((int) o.threads);
    o.threads = threads;
    /* Default: with several threads the trainer splits the GEMMs itself (OpenBLAS at one
     * thread), so no OpenBLAS worker spins while the row-wise regions need the cores; on the
     * shared 2-core machine this measured 1.3-1.6x faster than OpenBLAS's own threads. */
    if (o.split_gemm < 0) o.split_gemm = threads > 1;
    if (o.split_gemm) mdc_cli_set_threads(1);
    if (o.bench) {
        if (!o.config) o.config = "default";
        return bench(&o);
    }
    const char *run_dir = o.resume ? o.resume : o.out;
    if (!run_dir || (!o.resume && !o.config) || (o.n_data == 0 && o.n_val == 0)) {
        usage(stderr);
        return 2;
    }
    if (o.resume && o.out && strcmp(o.out, o.resume)) {
        fprintf(stderr, "mdc train: --resume continues in its own folder; drop --out\n");
        return 2;
    }
    int made_dir = !o.resume && mkdir(run_dir, 0755) == 0;
    if (!o.resume && !made_dir && errno != EEXIST) {
        fprintf(stderr, "mdc train: cannot create %s: %s\n", run_dir, strerror(errno));
        return 1;
    }
    char ckpt[4096], logp[4096];
    snprintf(ckpt, sizeof ckpt, "%s/ckpt.safetensors", run_dir);
    snprintf(logp, sizeof logp, "%s/log.csv", run_dir);
    if (!o.resume && access(ckpt, F_OK) == 0) {
        fprintf(stderr, "mdc train: %s already holds a checkpoint; use --resume %s or another "
                        "--out\n", run_dir, run_dir);
        return 2;
    }

    mdc_error_t err = {{0}};
    mdc_model_t *m = NULL;
    if ((rc = make_model(&o, o.resume ? ckpt : NULL, &m, &err)) < 0) {
        fprintf(stderr, "mdc train: %s\n", err.msg);
        return usage_error(rc) ? 2 : 1;
    }
    const mdc_model_config_t *c = mdc_model_get_config(m);

    /* data: a resumed run keeps its checkpoint's split (a checkpoint without one predates
     * the stratified split: hash) */
    if (o.resume) {
        mdc_safetensors_t *st = NULL;
        if ((rc = mdc_safetensors_open(ckpt, &st, &err)) < 0) {
            fprintf(stderr, "mdc train: %s\n", err.msg);
            mdc_model_free(m);
            return 1;
        }
        const char *v = mdc_safetensors_meta(st, "train.split");
        int had = v ? mdc_split_scheme_parse(v) : MDC_SCHEME_HASH;
        const char *vf = mdc_safetensors_meta(st, "train.val_fraction");
        double had_frac = vf ? atof(vf) : 0.1;
        const int has_vf = vf != NULL;
        mdc_safetensors_free(st);
        if (had < 0 || (o.scheme >= 0 && o.scheme != had) ||
            (has_vf && fabs(had_frac - o.val_fraction) > 1e-9 && o.val_fraction != 0.1)) {
            fprintf(stderr,
                    "mdc train: --resume %s: the run was split '%s' with val fraction %g; drop "
                    "--split-scheme/--val-fraction or pass those\n",
                    run_dir, had >= 0 ? mdc_split_scheme_name(had) : "(unknown)", had_frac);
            mdc_model_free(m);
            return 2;
        }
        o.scheme = had, o.val_fraction = had_frac;
    }
    if (o.scheme < 0) o.scheme = MDC_SCHEME_STRATIFIED;
    mdc_dataset_params_t dp = mdc_dataset_default_params(c);
    dp.val_fraction = o.val_fraction;
    dp.scheme = o.scheme;
    if (o.his_max >= 0) dp.his_max = (int) o.his_max;
    if (o.fut_max >= 0) dp.fut_max = (int) o.fut_max;
    mdc_dataset_t *ds = NULL;
    int status = 1;
    mdc_trainer_t *tr = NULL;
    mdc_ctx_t *vctx = NULL;
    valset_t vs;
    memset(&vs, 0, sizeof vs);
    mdc_schedule_t sched;
    memset(&sched, 0, sizeof sched);
    FILE *log = NULL;
    float *x0 = NULL, *cond = NULL;
    if ((rc = mdc_dataset_new(&dp, &ds, &err)) < 0) goto fail;
    double t_load = mdc_cli_now();
    for (int i = 0; i < o.n_data; i++)
        if ((rc = mdc_dataset_add_path(ds, o.data[i], MDC_SPLIT_AUTO, &err)) < 0) goto fail;
    for (int i = 0; i < o.n_val; i++)
        if ((rc = mdc_dataset_add_path(ds, o.val[i], MDC_SPLIT_VAL, &err)) < 0) goto fail;
    long n_train = mdc_dataset_n_windows(ds, MDC_SPLIT_TRAIN);
    fprintf(stderr,
            "mdc train: data: %s split, %d training clips (%ld frames, %ld windows), %d "
            "validation clips (%ld frames), %d clips shorter than %d frames skipped; loaded in "
            "%.1f s\n",
            mdc_split_scheme_name(o.scheme), mdc_dataset_n_clips(ds, 0),
            mdc_dataset_n_frames(ds, 0), n_train,
            mdc_dataset_n_clips(ds, 1), mdc_dataset_n_frames(ds, 1), mdc_dataset_n_short(ds),
            c->window, mdc_cli_now() - t_load);
    if (n_train <= 0) {
        rc = mdc_error_set(&err, MDC_ENOTFOUND, "no training window of %d frames in the data",
                           c->window);
        goto fail;
    }

    /* trainer */
    mdc_train_params_t tp = mdc_train_default_params();
    tp.lr = o.lr;
    tp.gamma = o.gamma;
    tp.n_milestones = o.n_milestones;
    memcpy(tp.milestones, o.milestones, sizeof tp.milestones);
    tp.steps_per_epoch = o.epoch_steps ? (int) o.epoch_steps
                                       : (int) (n_train / o.batch > 0 ? n_train / o.batch : 1);
    tp.ema_start = (int) o.ema_start;
    tp.cond_keep = o.cond_keep;
    tp.dropout = o.dropout;
    tp.seed = (uint64_t) o.seed;
    tp.threads = threads > 64 ? 64 : threads;
    tp.split_gemm = o.split_gemm;
    if ((rc = mdc_trainer_new(m, (int) o.batch, &tp, &tr, &err)) < 0) goto fail;
    if (o.resume) {
        if ((rc = mdc_trainer_load(tr, ckpt, &err)) < 0) goto fail;
        fprintf(stderr, "mdc train: resumed %s at step %lld\n", ckpt,
                (long long) mdc_trainer_steps(tr));
    }
    fprintf(stderr,
            "mdc train: %zu parameters, batch %ld, lr %.3g, epoch = %d steps, %d threads, "
            "%.0f MB of training state\n",
            mdc_model_n_params(m), o.batch, o.lr, tp.steps_per_epoch, threads,
            mdc_trainer_bytes(tr) / 1e6);

    if ((rc = mdc_schedule_init(&sched, c->schedule, c->n_steps, &err)) < 0) goto fail;
    if ((rc = valset_build(&vs, ds, c, &sched, &err)) < 0) goto fail;
    if (vs.n > 0 && !(vctx = mdc_ctx_new(mdc_trainer_ema(tr), 64))) {
        rc = mdc_error_set(&err, MDC_ENOMEM, "out of memory for the validation context");
        goto fail;
    }

    int new_log = access(logp, F_OK) != 0;
    if (!(log = fopen(logp, "a"))) {
        rc = mdc_error_set(&err, MDC_EIO, "cannot open %s: %s", logp, strerror(errno));
        goto fail;
    }
    if (new_log) fprintf(log, "step,loss,val_loss,lr,samples_per_s,elapsed_s\n");

    size_t kf = (size_t) c->n_coef * c->n_feat;
    x0 = malloc(o.batch * kf * sizeof(float));
    cond = malloc(o.batch * kf * sizeof(float));
    if (!x0 || !cond) {
        rc = mdc_error_set(&err, MDC_ENOMEM, "out of memory for a batch");
        goto fail;
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    const double t0 = mdc_cli_now();
    double t_mark = t0, loss_sum = 0;
    long n_sum = 0, start = (long) mdc_trainer_steps(tr), done_here = 0;
    status = 0;
    while (mdc_trainer_steps(tr) < o.steps && !g_stop) {
        double loss;
        if ((rc = mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, (int) o.batch,
                                     mdc_trainer_data_rng(tr), x0, cond, &err)) < 0 ||
            (rc = mdc_trainer_step(tr, (int) o.batch, x0, cond, &loss, &err)) < 0) {
            status = 1;
            break;
        }
        loss_sum += loss, n_sum++, done_here++;
        long step = (long) mdc_trainer_steps(tr);
        int last = step == o.steps;
        if (step % o.log_every == 0 || last) {
            double now = mdc_cli_now(), sps = n_sum * o.batch / (now - t_mark);
            double rate = done_here / (now - t0);
            double vl = NAN;
            if (vs.n > 0 && o.val_every > 0 && (step % o.val_every == 0 || last))
                vl = valset_loss(&vs, mdc_trainer_ema(tr), vctx);
            char eta[32];
            fmt_eta((o.steps - step) / rate, eta, sizeof eta);
            fprintf(stderr, "step %ld/%ld  loss %.5f", step, o.steps, loss_sum / n_sum);
            if (!isnan(vl)) fprintf(stderr, "  val %.5f", vl);
            fprintf(stderr, "  %.1f samples/s  lr %.3g  ETA %s\n", sps, mdc_trainer_lr(tr), eta);
            fprintf(log, "%ld,%.7g,", step, loss_sum / n_sum);
            if (!isnan(vl)) fprintf(log, "%.7g", vl);
            fprintf(log, ",%.6g,%.2f,%.1f\n", mdc_trainer_lr(tr), sps, now - t0);
            fflush(log);
            loss_sum = 0, n_sum = 0, t_mark = now;
        }
        if (step % o.ckpt_every == 0 || last) {
            if ((rc = checkpoint(tr, run_dir, o.scheme, o.val_fraction, &err)) < 0) {
                status = 1;
                break;
            }
        }
    }
    if (status == 0 && g_stop) {
        if ((rc = checkpoint(tr, run_dir, o.scheme, o.val_fraction, &err)) < 0) {
            status = 1;
        } else {
            fprintf(stderr,
                    "mdc train: stopped by signal at step %lld; checkpoint written; continue "
                    "with: mdc train --resume %s --data ...\n",
                    (long long) mdc_trainer_steps(tr), run_dir);
        }
    }
    if (status == 0 && !g_stop)
        fprintf(stderr, "mdc train: done: %lld steps (%ld in this run, %.1f s); model in "
                        "%s/model.safetensors\n",
                (long long) mdc_trainer_steps(tr), (long) (mdc_trainer_steps(tr) - start),
                mdc_cli_now() - t0, run_dir);
    if (status) fprintf(stderr, "mdc train: %s\n", err.msg);
    goto done;
fail:
    fprintf(stderr, "mdc train: %s\n", err.msg);
    status = usage_error(rc) ? 2 : 1;
    if (status == 2 && made_dir) rmdir(run_dir); /* bad input: leave nothing behind */
done:
    if (log) fclose(log);
    free(x0), free(cond);
    valset_free(&vs);
    mdc_ctx_free(vctx);
    mdc_schedule_close(&sched);
    mdc_trainer_free(tr);
    mdc_dataset_free(ds);
    mdc_model_free(m);
    return status;
}

MDC_COMMAND(train, "train a model on motion clips (checkpoints, resume, --bench)", run)
