/*
 * sampleopts.h - the transition and sampler flags `mdc complete` and `mdc compose` share, as a
 * group of option rows (clients/common/opts.h).
 *
 *   mdc_transition_params_t p = mdc_transition_default_params();
 *   mdc_cli_sample_rows_t sr;
 *   mdc_cli_sample_rows(&sr, &p, 1024);       // the rows point into p
 *   mdcc_opt_t table[] = { ..., MDCC_TEXT("--samples K", "what a sample is here"),
 *                          MDC_CLI_SAMPLE_GROUP(sr), ... };
 *
 * Flags: --samples K (1..max_samples; parsed, not listed: each command says what its samples
 * are), --steps S, --seed S, --eta E, --temperature T, --sampler ddim|ddpm,
 * --pad both|last|repeat|zero|linear,
 * --his H, --fut F, --no-blend, --no-bone-fix, --no-foot-fix, --no-limits, --foot-off STAGE
 * (process-wide: mdc_footfix_set_default_params). The group has no
 * style of its own: its messages read "mdc CMD: --steps ..." in the command's style.
 */
#ifndef MDC_CLI_SAMPLEOPTS_H
#define MDC_CLI_SAMPLEOPTS_H

#include "opts.h"
#include "transition.h"

typedef struct mdc_cli_sample_rows {
    mdcc_opt_t rows[14];
} mdc_cli_sample_rows_t;
/* Fills the rows, pointing into *p (which must outlive parsing); --samples K in
 * [1, max_samples]. */
void mdc_cli_sample_rows(mdc_cli_sample_rows_t *r, mdc_transition_params_t *p, int max_samples);
#define MDC_CLI_SAMPLE_GROUP(r) MDCC_GROUP((r).rows, MDCC_N((r).rows), NULL)

#endif
