/*
 * sampleopts.h - the transition and sampler flags `mdc complete` and `mdc compose` share.
 *
 *   mdc_transition_params_t p = mdc_transition_default_params();
 *   for (int i = 1; i < argc; i++) {
 *       int r = mdc_cli_transition_opt("complete", argc, argv, &i, &p, 1024);
 *       if (r < 0) return 2;     // bad or missing value; the message is printed
 *       if (r > 0) continue;     // consumed
 *       ...the command's own flags...
 *   }
 *
 * Flags: --samples K (1..max_samples), --steps S, --seed S, --eta E, --sampler ddim|ddpm,
 * --pad both|last|repeat|zero|linear, --his H, --fut F, --no-blend, --no-bone-fix,
 * --no-foot-fix, --no-limits.
 * MDC_CLI_TRANSITION_OPTS_USAGE is their help text.
 *
 * The table way: mdc_cli_sample_rows fills a group of option rows (clients/common/opts.h)
 * whose help is MDC_CLI_TRANSITION_OPTS_USAGE; --samples is parsed but not listed (each
 * command says what its samples are). The rows print in the command's style.
 *
 *   mdc_cli_sample_rows_t sr;
 *   mdc_cli_sample_rows(&sr, &p, 1024);
 *   mdcc_opt_t table[] = { ..., MDC_CLI_SAMPLE_GROUP(sr), ... };
 */
#ifndef MDC_CLI_SAMPLEOPTS_H
#define MDC_CLI_SAMPLEOPTS_H

#include "opts.h"
#include "transition.h"

typedef struct mdc_cli_sample_rows {
    mdcc_opt_t rows[12];
} mdc_cli_sample_rows_t;
/* Rows into *p; --samples K in [1, max_samples]. */
void mdc_cli_sample_rows(mdc_cli_sample_rows_t *r, mdc_transition_params_t *p, int max_samples);
#define MDC_CLI_SAMPLE_GROUP(r) MDCC_GROUP((r).rows, MDCC_N((r).rows), NULL)

/* 1: argv[*i] (and its value) consumed, *i on the last one; 0: not one of these flags;
 * -1: bad or missing value, after printing "mdc CMD: --flag: ..." to stderr. */
int mdc_cli_transition_opt(const char *cmd, int argc, char **argv, int *i,
                           mdc_transition_params_t *p, int max_samples);

#define MDC_CLI_TRANSITION_OPTS_USAGE                                                              \
    "  --steps S        sampler steps (default 100)\n"                                             \
    "  --sampler NAME   ddim (default) | ddpm\n"                                                   \
    "  --eta E          DDIM eta in [0, 1] (default 0)\n"                                          \
    "  --seed S         seed (default 0)\n"                                                        \
    "  --pad NAME       both (default) | last | repeat | zero | linear\n"                          \
    "  --his H          context frames before each gap (default: the model's t_his)\n"             \
    "  --fut F          context frames after each gap (default: the model's t_fut)\n"              \
    "  --no-blend       the network's frames without seam blending\n"                              \
    "  --no-bone-fix    the network's bone lengths (default: the clips')\n"                        \
    "  --no-foot-fix    no contact-aware foot solve (default: feet pinned, above the floor)\n"     \
    "  --no-limits      knees and elbows as generated (default: no backward knee, no elbow\n"      \
    "                   folded below 36 degrees; core/poselimits.h)\n"

#endif
