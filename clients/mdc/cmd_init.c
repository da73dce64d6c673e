/*
 * cmd_init.c - `mdc init`: write a freshly initialised (untrained) model file.
 *
 * Useful to try the pipeline before a trained model exists, to seed a training run, and in
 * tests that need a model of a given shape. The weights follow the PyTorch default
 * initialisation with the spec's zero-inits, so the network outputs exactly zero eps.
 */
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "model.h"
#include "opts.h"

/* The command line: rows point into opt (filled by run); usage() lists them. */
static struct {
    const char *config, *out;
    long seed;
} opt;

static const mdcc_opt_t options[] = {
    MDCC_STRING("--config", "--config NAME", "paper | humanmac | default | tiny", &opt.config),
    MDCC_INT64("--seed", "--seed S", "initialisation seed (default 0)", &opt.seed, 0, 0x7fffffffL),
    MDCC_STRING("--out", NULL, NULL, &opt.out), /* in the usage line */
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc init --config NAME --out FILE.safetensors [--seed S]\n");
    mdcc_opt_help(f, options, MDCC_N(options), 15);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc init",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s\n",
    .unknown_last_missing = 1,
    .usage = usage,
};

static int run(int argc, char **argv) {
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 0;
        }
        if (rc != 0) return 2;
    }
    if (!opt.config || !opt.out) {
        usage(stderr);
        return 2;
    }
    const char *config = opt.config, *out = opt.out;
    long seed = opt.seed;
    mdc_error_t err = {{0}};
    mdc_model_config_t cfg;
    if (mdc_model_config_named(config, &cfg, &err) < 0) {
        fprintf(stderr, "mdc init: %s\n", err.msg);
        return 2;
    }
    mdc_model_t *m = NULL;
    if (mdc_model_new(&cfg, &m, &err) < 0) {
        fprintf(stderr, "mdc init: %s\n", err.msg);
        return 1;
    }
    mdc_model_init(m, (uint64_t) seed);
    int rc = mdc_model_save(m, out, &err);
    if (rc < 0) {
        fprintf(stderr, "mdc init: %s\n", err.msg);
        mdc_model_free(m);
        return 1;
    }
    printf("wrote %s: config %s, %zu parameters (untrained)\n", out, config, mdc_model_n_params(m));
    mdc_model_free(m);
    return 0;
}

MDC_COMMAND(init, "write an untrained model file of a named configuration", run)
