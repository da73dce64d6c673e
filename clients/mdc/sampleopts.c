/*
 * sampleopts.c - shared transition and sampler flags (see sampleopts.h).
 */
#include "sampleopts.h"

#include <stdio.h>
#include <string.h>

#include "cmd.h"

int mdc_cli_transition_opt(const char *cmd, int argc, char **argv, int *i,
                           mdc_transition_params_t *p, int max_samples) {
    const char *a = argv[*i];
    if (!strcmp(a, "--no-blend")) {
        p->seam_blend = 0;
        return 1;
    }
    if (!strcmp(a, "--no-bone-fix")) {
        p->bone_fix = 0;
        return 1;
    }
    if (!strcmp(a, "--no-foot-fix")) {
        p->foot_fix = 0;
        return 1;
    }
    if (!strcmp(a, "--no-limits")) {
        p->limits = 0;
        return 1;
    }
    static const char *const valued[] = {"--samples", "--steps", "--seed", "--eta",
                                         "--sampler", "--pad",   "--his",  "--fut"};
    int known = 0;
    for (size_t k = 0; k < sizeof valued / sizeof *valued && !known; k++)
        known = !strcmp(a, valued[k]);
    if (!known) return 0;
    if (*i + 1 >= argc) {
        fprintf(stderr, "mdc %s: %s needs a value\n", cmd, a);
        return -1;
    }
    const char *val = argv[++*i];
    long v;
    double d;
    if (!strcmp(a, "--samples")) {
        if (mdc_cli_int(cmd, a, val, 1, max_samples, &v)) return -1;
        p->n_samples = (int) v;
    } else if (!strcmp(a, "--steps")) {
        if (mdc_cli_int(cmd, a, val, 1, 100000, &v)) return -1;
        p->sample.steps = (int) v;
    } else if (!strcmp(a, "--seed")) {
        if (mdc_cli_int(cmd, a, val, 0, 0x7fffffffL, &v)) return -1;
        p->sample.seed = (uint64_t) v;
    } else if (!strcmp(a, "--eta")) {
        if (mdc_cli_double(cmd, a, val, 0, 1, &d)) return -1;
        p->sample.eta = d;
    } else if (!strcmp(a, "--sampler")) {
        if (!strcmp(val, "ddim"))
            p->sample.sampler = MDC_SAMPLER_DDIM;
        else if (!strcmp(val, "ddpm"))
            p->sample.sampler = MDC_SAMPLER_DDPM;
        else {
            fprintf(stderr, "mdc %s: --sampler: expected ddim or ddpm, got '%s'\n", cmd, val);
            return -1;
        }
    } else if (!strcmp(a, "--pad")) {
        int pad = mdc_pad_parse(val);
        if (pad < 0) {
            fprintf(stderr,
                    "mdc %s: --pad: expected both, last, repeat, zero or linear, got '%s'\n", cmd,
                    val);
            return -1;
        }
        p->pad = pad;
    } else if (!strcmp(a, "--his")) {
        if (mdc_cli_int(cmd, a, val, 1, 100000, &v)) return -1;
        p->his = (int) v;
    } else { /* --fut */
        if (mdc_cli_int(cmd, a, val, 1, 100000, &v)) return -1;
        p->fut = (int) v;
    }
    return 1;
}
