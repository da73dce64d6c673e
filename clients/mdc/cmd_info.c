/*
 * cmd_info.c - `mdc info`: a model's configuration and parameter count.
 *
 * The count is summed over the tensors the model actually allocated (and checked against
 * the closed-form mdc_model_config_n_params), then broken down per component (embeddings,
 * output, and per block: attention, FFN, their Stylization, the gate) so it can be compared
 * line by line with the published figures (16,838,704 for MDC-Net, 28,401,712 for
 * HumanMAC). Components are recognised by tensor name, so the breakdown also describes files
 * converted from the official checkpoints.
 *
 * With neither --config nor --model it describes the default model, the file mdcd and the
 * other commands use: the one installed beside this executable
 * (<bindir>/../share/mdcd/models/default.safetensors, which is
 * /usr/share/mdcd/models/default.safetensors for the .deb), or, when this executable runs from
 * the build tree it was built in, the source tree's models/default.safetensors. A missing
 * file is a runtime failure (exit 1) that names the path and the alternatives.
 */
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cmd.h"
#include "model.h"
#include "opts.h"

/* 16838704 -> "16,838,704" */
static const char *commas(size_t v, char *buf) {
    char tmp[32];
    int n = snprintf(tmp, sizeof tmp, "%zu", v), k = 0;
    for (int i = 0; i < n; i++) {
        if (i && (n - i) % 3 == 0) buf[k++] = ',';
        buf[k++] = tmp[i];
    }
    buf[k] = 0;
    return buf;
}

enum { C_SEQ, C_JOINT, C_COND, C_TIME, C_OUT, C_SA_STYL, C_SA, C_FF_STYL, C_FF, C_GATE, C_OTHER, C_N };

static int classify(const char *name, int *block) {
    *block = -1;
    if (!strncmp(name, "temporal_decoder_blocks.", 24)) {
        const char *p = name + 24;
        *block = atoi(p);
        p = strchr(p, '.');
        if (!p) return C_OTHER;
        p++;
        if (!strncmp(p, "sa_block.proj_out.", 18)) return C_SA_STYL;
        if (!strncmp(p, "sa_block.", 9)) return C_SA;
        if (!strncmp(p, "ffn.proj_out.", 13)) return C_FF_STYL;
        if (!strncmp(p, "ffn.", 4)) return C_FF;
        if (!strncmp(p, "feature_fusion_gate.", 20)) return C_GATE;
        return C_OTHER;
    }
    if (!strcmp(name, "sequence_embedding")) return C_SEQ;
    if (!strncmp(name, "joint_embed.", 12)) return C_JOINT;
    if (!strncmp(name, "cond_embed.", 11)) return C_COND;
    if (!strncmp(name, "time_embed.", 11) || !strncmp(name, "embed_timestep.", 15)) return C_TIME;
    if (!strncmp(name, "out.", 4)) return C_OUT;
    return C_OTHER;
}

/* The command line: rows point into opt (filled by run); usage() lists them. */
static struct {
    const char *config, *path;
    int list;
} opt;

static const mdcc_opt_t options[] = {
    MDCC_STRING("--config", "--config NAME",
                "a built-in configuration: paper, humanmac, default, tiny", &opt.config),
    MDCC_STRING("--model", "--model FILE", "a weights file (safetensors written by mdc)",
                &opt.path),
    MDCC_FLAG("--tensors", "--tensors", "also list every tensor with its shape", &opt.list),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc info [--config NAME | --model FILE] [--tensors]\n\n"
               "Prints a model's configuration, its parameter count summed over the allocated\n"
               "tensors, and the per-component breakdown (embeddings, output, one block).\n"
               "With neither option: the installed default model\n"
               "(../share/mdcd/models/default.safetensors beside the executable; in a build\n"
               "tree, the source tree's models/default.safetensors).\n");
    mdcc_opt_help(f, options, MDCC_N(options), 16);
}

/* One message for an unknown option and a missing value, then the usage. */
static const mdcc_opt_style_t style = {
    .prog = "mdc info",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: unknown or incomplete option '%s'\n\n",
    .unknown = "%s: unknown or incomplete option '%s'\n\n",
    .usage = usage,
    .usage_on_missing = 1,
};

/* The default model's path into out (see the file comment); 0, or -1 when the executable's
 * own path cannot be read. The file itself may be absent. */
static int default_model(char *out, size_t n) {
    char exe[PATH_MAX];
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (len <= 0) return -1;
    exe[len] = 0;
    char *slash = strrchr(exe, '/');
    if (!slash) return -1;
    *slash = 0; /* exe is now the executable's folder */
#if defined(MDC_BUILD_CLIENTS_DIR) && defined(MDC_SOURCE_DIR)
    char built[PATH_MAX];
    if (realpath(MDC_BUILD_CLIENTS_DIR, built) && strcmp(built, exe) == 0) {
        snprintf(out, n, "%s/models/default.safetensors", MDC_SOURCE_DIR);
        return 0;
    }
#endif
    snprintf(out, n, "%s/../share/mdcd/models/default.safetensors", exe);
    char real[PATH_MAX];
    if (realpath(out, real)) snprintf(out, n, "%s", real); /* "/usr/share/..." when present */
    return 0;
}

static int run(int argc, char **argv) {
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 0;
        }
        if (rc != 0) return 2;
    }
    const char *config = opt.config, *path = opt.path;
    int list = opt.list;
    if (config && path) {
        fprintf(stderr, "mdc info: give --config or --model, not both\n");
        return 2;
    }
    mdc_error_t err = {0};
    mdc_model_t *m = NULL;
    char def_path[PATH_MAX + 64];
    if (!path && !config) {
        struct stat st;
        if (default_model(def_path, sizeof def_path) < 0) {
            fprintf(stderr, "mdc info: cannot tell where this executable lives (/proc/self/exe); "
                            "give --model FILE or --config NAME\n");
            return 1;
        }
        if (stat(def_path, &st) != 0) {
            fprintf(stderr,
                    "mdc info: no installed default model at %s; give --model FILE, or "
                    "--config paper for the built-in paper configuration\n",
                    def_path);
            return 1;
        }
        path = def_path;
    }
    if (path) {
        if (mdc_model_load(path, &m, &err) < 0) {
            fprintf(stderr, "mdc info: %s\n", err.msg);
            return 1;
        }
        printf("model: %s\n", path);
    } else {
        mdc_model_config_t cfg;
        if (mdc_model_config_named(config, &cfg, &err) < 0) {
            fprintf(stderr, "mdc info: --config: %s\n", err.msg);
            return 2;
        }
        if (mdc_model_new(&cfg, &m, &err) < 0) {
            fprintf(stderr, "mdc info: %s\n", err.msg);
            return 1;
        }
        printf("config: %s\n", config);
    }
    const mdc_model_config_t *cfg = mdc_model_get_config(m);
    char val[64], b1[32], b2[32];
    for (int i = 0;; i++) {
        const char *k = mdc_model_config_key(cfg, i, val, sizeof val);
        if (!k) break;
        printf("  %-14s %s\n", k, val);
    }

    size_t comp[C_N] = {0}, blk0[C_N] = {0}, total = 0;
    for (int i = 0; i < mdc_model_n_tensors(m); i++) {
        mdc_tensor_t t;
        mdc_model_tensor(m, i, &t);
        int b, c = classify(t.name, &b);
        comp[c] += t.numel;
        if (b == 0) blk0[c] += t.numel;
        total += t.numel;
        if (list) {
            if (t.ndim == 2)
                printf("  tensor %-64s (%d, %d)\n", t.name, t.shape[0], t.shape[1]);
            else
                printf("  tensor %-64s (%d)\n", t.name, t.shape[0]);
        }
    }
    size_t formula = mdc_model_config_n_params(cfg);
    printf("parameters: %s (summed over %d tensors; config formula %s)\n", commas(total, b1),
           mdc_model_n_tensors(m), commas(formula, b2));

    const size_t nonblock = comp[C_SEQ] + comp[C_JOINT] + comp[C_COND] + comp[C_TIME] + comp[C_OUT];
    const size_t sa = blk0[C_SA] + blk0[C_SA_STYL], ff = blk0[C_FF] + blk0[C_FF_STYL];
    const size_t one = sa + ff + blk0[C_GATE];
    struct {
        const char *label;
        size_t v;
    } rows[] = {
        {"sequence_embedding", comp[C_SEQ]},
        {"joint_embed", comp[C_JOINT]},
        {"cond_embed", comp[C_COND]},
        {"time_embed (MLP)", comp[C_TIME]},
        {"output", comp[C_OUT]},
        {"non-block total", nonblock},
        {"  Stylization (one)", blk0[C_SA_STYL]},
        {"  SA sub-block", sa},
        {"  FFN sub-block", ff},
        {"  gate", blk0[C_GATE]},
        {"one block", one},
    };
    printf("breakdown:\n");
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++)
        printf("  %-22s %12s\n", rows[i].label, commas(rows[i].v, b1));
    printf("  %-22s %12s   (%d x %s + %s)\n", "total", commas(total, b1), cfg->n_blocks,
           commas(one, b2), commas(nonblock, val));
    int ok = total == formula && total == mdc_model_n_params(m) &&
             nonblock + (size_t) cfg->n_blocks * one + comp[C_OTHER] == total;
    mdc_model_free(m);
    if (!ok) {
        fprintf(stderr, "mdc info: internal error: tensor sum, formula and breakdown disagree\n");
        return 1;
    }
    return 0;
}

MDC_COMMAND(info, "print a model's configuration and parameter count", run)
