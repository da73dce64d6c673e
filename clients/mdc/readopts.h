/*
 * readopts.h - the input flags every `mdc` command that reads a motion shares: the BVH
 * mapping table, and frame rate, units, axes, .npz member and smoothing of position files
 * from video pose estimators (core/pose_input.h has what each means). They are two groups of
 * option rows (clients/common/opts.h) with their help rows and a style of their own.
 *
 *   mdc_read_opts_t ro = mdc_read_opts_default();
 *   mdc_cli_read_rows_t rr;
 *   mdc_cli_read_rows(&rr, &ro);                     // the rows point into ro
 *   mdcc_opt_t table[] = { ...the command's rows..., MDC_CLI_READ_GROUPS(rr) };
 *   ...parse with mdcc_opt_take_style...
 *   mdc_motion_read_opts(path, &ro, model_rate, &m, &err);
 *
 * Flags (each also as --flag=VALUE): --skeleton MAP (the BVH mapping table, for every BVH
 * the process reads: mdc_skelmap_set_preferred), --rate HZ and --in-rate HZ (rate of a file
 * that carries none), --units m|cm|mm|FACTOR, --axes yup|zup|camera, --key NAME, --smooth HZ,
 * --center, --ground, --no-ground. Their messages read "mdc: --flag ..." in every command.
 * A command whose --rate already means something else (mdc imu: the sensor rate; mdc
 * convert: the output rate; mdc render: the rate to read at) puts its own --rate row before
 * the groups, which then takes it, and users give --in-rate there. MDC_CLI_POSE_GROUP is the
 * second group alone, for a command with its own --skeleton row (mdc convert).
 */
#ifndef MDC_CLI_READOPTS_H
#define MDC_CLI_READOPTS_H

#include "opts.h"
#include "pose_input.h"

/* skeleton: the "BVH input" heading and --skeleton; pose: the position-file heading and the
 * other flags. */
typedef struct mdc_cli_read_rows {
    mdcc_opt_t skeleton[2];
    mdcc_opt_t pose[10];
} mdc_cli_read_rows_t;
/* Fills the rows, pointing into *o (which must outlive parsing). */
void mdc_cli_read_rows(mdc_cli_read_rows_t *r, mdc_read_opts_t *o);
/* "mdc: --flag needs a value", --flag=VALUE accepted. */
extern const mdcc_opt_style_t mdc_cli_read_style;
#define MDC_CLI_READ_GROUPS(r)                                                                     \
    MDCC_GROUP((r).skeleton, MDCC_N((r).skeleton), &mdc_cli_read_style),                           \
        MDCC_GROUP((r).pose, MDCC_N((r).pose), &mdc_cli_read_style)
#define MDC_CLI_POSE_GROUP(r) MDCC_GROUP((r).pose, MDCC_N((r).pose), &mdc_cli_read_style)

/* --skeleton NAME|FILE|auto as an FN row's work for the commands with a --skeleton row of
 * their own (train, eval): sets the process-wide table of mdc_skelmap_set_preferred, which
 * every BVH read (mdc_skelmap_detect) then uses. 0 done, -1 after printing
 * "mdc <cmd>: --skeleton: ...". */
int mdc_cli_skeleton(const char *cmd, const char *value);

#endif
