/*
 * sampleopts.c - shared transition and sampler flags (see sampleopts.h).
 *
 * Design. The rows and mdc_cli_transition_opt take the same flags with the same ranges and
 * messages; the rows are the table way, the function the loop way for code without a table.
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

static const char *const sampler_names[] = {"ddim", "ddpm", NULL};
static const int sampler_values[] = {MDC_SAMPLER_DDIM, MDC_SAMPLER_DDPM};
/* In the order of the message; mdc_pad_parse's names. */
static const char *const pad_names[] = {"both", "last", "repeat", "zero", "linear", NULL};
static const int pad_values[] = {MDC_PAD_BOTH_ENDS, MDC_PAD_LAST_FRAME, MDC_PAD_REPEAT,
                                 MDC_PAD_ZERO, MDC_PAD_LINEAR};

void mdc_cli_sample_rows(mdc_cli_sample_rows_t *r, mdc_transition_params_t *p, int max_samples) {
    const mdc_cli_sample_rows_t rows = {{
        MDCC_INT("--samples", NULL, NULL, &p->n_samples, 1, max_samples),
        MDCC_INT("--steps", "--steps S", "sampler steps (default 100)", &p->sample.steps, 1,
                 100000),
        MDCC_CHOICE("--sampler", "--sampler NAME", "ddim (default) | ddpm", &p->sample.sampler,
                    sampler_names, sampler_values),
        MDCC_DOUBLE("--eta", "--eta E", "DDIM eta in [0, 1] (default 0)", &p->sample.eta, 0, 1),
        MDCC_INT64("--seed", "--seed S", "seed (default 0)", &p->sample.seed, 0, 0x7fffffffL),
        MDCC_CHOICE("--pad", "--pad NAME", "both (default) | last | repeat | zero | linear",
                    &p->pad, pad_names, pad_values),
        MDCC_INT("--his", "--his H", "context frames before each gap (default: the model's t_his)",
                 &p->his, 1, 100000),
        MDCC_INT("--fut", "--fut F", "context frames after each gap (default: the model's t_fut)",
                 &p->fut, 1, 100000),
        MDCC_SET("--no-blend", "--no-blend", "the network's frames without seam blending",
                 &p->seam_blend, 0),
        MDCC_SET("--no-bone-fix", "--no-bone-fix", "the network's bone lengths (default: the clips')",
                 &p->bone_fix, 0),
        MDCC_SET("--no-foot-fix", "--no-foot-fix",
                 "no contact-aware foot solve (default: feet pinned, above the floor)",
                 &p->foot_fix, 0),
        MDCC_SET("--no-limits", "--no-limits",
                 "knees and elbows as generated (default: no backward knee, no elbow\n"
                 "folded below 36 degrees; core/poselimits.h)",
                 &p->limits, 0),
    }};
    *r = rows;
}
