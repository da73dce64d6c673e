/*
 * sampleopts.c - shared transition and sampler flags (see sampleopts.h).
 *
 * Design. Rows, not a parsing function, so the commands' tables list them in their --help
 * and the ranges and messages are the table's (clients/common/opts.c). CHOICE rows print
 * "expected ddim or ddpm, got 'X'", with the names in the order of that message.
 */
#include "sampleopts.h"

#include <stdio.h>
#include <string.h>

#include "footfix.h"

static const char *const sampler_names[] = {"ddim", "ddpm", NULL};
static const int sampler_values[] = {MDC_SAMPLER_DDIM, MDC_SAMPLER_DDPM};
/* In the order of the message; mdc_pad_parse's names. */
static const char *const pad_names[] = {"both", "last", "repeat", "zero", "linear", NULL};
static const int pad_values[] = {MDC_PAD_BOTH_ENDS, MDC_PAD_LAST_FRAME, MDC_PAD_REPEAT,
                                 MDC_PAD_ZERO, MDC_PAD_LINEAR};

/* --foot-off STAGE: one new stage of the foot solve off (core/footfix.h), for the whole
 * process (the engine takes the foot solve's defaults). */
static int foot_off(const char *v, void *user) {
    (void) user;
    mdc_footfix_params_t p = mdc_footfix_default_params();
    if (!strcmp(v, "speed"))
        p.speed_factor = 0;
    else if (!strcmp(v, "floor"))
        p.floor_guard = 0;
    else if (!strcmp(v, "knee"))
        p.knee_forward = 0;
    else if (!strcmp(v, "swing"))
        p.swing_clear = 0;
    else {
        fprintf(stderr, "--foot-off: expected speed, floor, knee or swing, got '%s'\n", v);
        return -1;
    }
    mdc_footfix_set_default_params(&p);
    return 0;
}

void mdc_cli_sample_rows(mdc_cli_sample_rows_t *r, mdc_transition_params_t *p, int max_samples) {
    const mdc_cli_sample_rows_t rows = {{
        MDCC_INT("--samples", NULL, NULL, &p->n_samples, 1, max_samples),
        MDCC_INT("--steps", "--steps S", "sampler steps (default 50)", &p->sample.steps, 1, 100000),
        MDCC_CHOICE("--sampler", "--sampler NAME", "ddim (default) | ddpm", &p->sample.sampler,
                    sampler_names, sampler_values),
        MDCC_DOUBLE("--eta", "--eta E", "DDIM eta in [0, 1] (default 0)", &p->sample.eta, 0, 1),
        MDCC_DOUBLE("--temperature", "--temperature T",
                    "scale of the initial noise in [0, 2] (default " MDCC_STR(
                        MDC_TRANSITION_TEMPERATURE) "; 1: the model's prior)",
                    &p->sample.temperature, 0, 2),
        MDCC_INT64("--seed", "--seed S", "seed (default 0)", &p->sample.seed, 0, 0x7fffffffL),
        MDCC_CHOICE("--pad", "--pad NAME", "both (default) | last | repeat | zero | linear",
                    &p->pad, pad_names, pad_values),
        MDCC_INT("--his", "--his H", "context frames before each gap (default: the model's t_his)",
                 &p->his, 1, 100000),
        MDCC_INT("--fut", "--fut F", "context frames after each gap (default: the model's t_fut)",
                 &p->fut, 1, 100000),
        MDCC_SET("--no-blend", "--no-blend", "the network's frames without seam blending",
                 &p->seam_blend, 0),
        MDCC_SET("--no-bone-fix", "--no-bone-fix",
                 "the network's bone lengths (default: the clips')", &p->bone_fix, 0),
        MDCC_SET("--no-foot-fix", "--no-foot-fix",
                 "no contact-aware foot solve (default: feet pinned, above the floor)",
                 &p->foot_fix, 0),
        MDCC_SET("--no-limits", "--no-limits",
                 "knees and elbows as generated (default: no backward knee, no elbow\n"
                 "folded below 36 degrees; core/poselimits.h)",
                 &p->limits, 0),
        MDCC_FN("--foot-off", "--foot-off STAGE",
                "turn one stage of the foot solve off (repeatable): speed (the upper-body\n"
                "speed limit), floor (the floor guarantee), knee (knees bent forwards),\n"
                "swing (swing clearance); core/footfix.h",
                foot_off, NULL),
    }};
    *r = rows;
}
