/*
 * readopts.h - the input flags every `mdc` command that reads a motion shares: frame rate,
 * units, axes, .npz member and smoothing of position files from video pose estimators
 * (core/pose_input.h has what each means).
 *
 *   mdc_read_opts_t ro = mdc_read_opts_default();
 *   for (int i = 1; i < argc; i++) {
 *       if (!strcmp(argv[i], "--rate")) { ...a command's own --rate, if it has one... }
 *       int r = mdc_cli_read_opt(argc, argv, &i, &ro);
 *       if (r < 0) return 2;          // bad value; the message is printed
 *       if (r > 0) continue;          // consumed (i moved past the value)
 *       ...the command's other flags...
 *   }
 *   mdc_motion_read_opts(path, &ro, model_rate, &m, &err);
 *
 * The table way (every command): the flags as rows of an option table (clients/common/opts.h),
 * with their help rows and their own messages ("mdc: --rate ..."):
 *
 *   mdc_cli_read_rows_t rr;
 *   mdc_cli_read_rows(&rr, &ro);
 *   mdcc_opt_t table[] = { ...the command's rows..., MDC_CLI_READ_GROUPS(rr) };
 *
 * A command's own row for a flag (mdc imu's --rate) goes before the groups and wins.
 *
 * Flags (each also as --flag=VALUE): --skeleton MAP (the BVH mapping table, for every BVH
 * the process reads: mdc_skelmap_set_preferred), --rate HZ and --in-rate HZ (rate of a file
 * that carries none), --units m|cm|mm|FACTOR, --axes yup|zup|camera, --key NAME, --smooth HZ, --center,
 * --ground, --no-ground. A command whose --rate already means something else (mdc imu: the
 * sensor rate; mdc convert: the output rate) tests its own --rate first, and users give
 * --in-rate there. MDC_CLI_READ_OPTS_USAGE is the help text for these flags.
 */
#ifndef MDC_CLI_READOPTS_H
#define MDC_CLI_READOPTS_H

#include "opts.h"
#include "pose_input.h"

/* The rows: skeleton (the "BVH input" heading and --skeleton), pose (the position-file
 * heading and the other flags); they point into the mdc_read_opts_t given. */
typedef struct mdc_cli_read_rows {
    mdcc_opt_t skeleton[2];
    mdcc_opt_t pose[10];
} mdc_cli_read_rows_t;
void mdc_cli_read_rows(mdc_cli_read_rows_t *r, mdc_read_opts_t *o);
/* "mdc: --flag needs a value", --flag=VALUE accepted. */
extern const mdcc_opt_style_t mdc_cli_read_style;
#define MDC_CLI_READ_GROUPS(r)                                                                     \
    MDCC_GROUP((r).skeleton, MDCC_N((r).skeleton), &mdc_cli_read_style),                           \
        MDCC_GROUP((r).pose, MDCC_N((r).pose), &mdc_cli_read_style)
#define MDC_CLI_POSE_GROUP(r) MDCC_GROUP((r).pose, MDCC_N((r).pose), &mdc_cli_read_style)

/* Consumes argv[*i] (and its value) when it is one of the flags above: returns 1 and leaves
 * *i on the last consumed argument; 0 when argv[*i] is not one of them; -1 on a bad or
 * missing value, after printing "mdc: --flag: ..." to stderr. */
int mdc_cli_read_opt(int argc, char **argv, int *i, mdc_read_opts_t *o);

/* --skeleton NAME|FILE|auto for the commands that parse their flags themselves (train,
 * eval): sets the process-wide table of mdc_skelmap_set_preferred, which every BVH read
 * (mdc_skelmap_detect) then uses. 0 done, -1 after printing "mdc <cmd>: --skeleton: ...".
 * mdc_cli_read_opt takes --skeleton too. */
int mdc_cli_skeleton(const char *cmd, const char *value);

#define MDC_CLI_SKELETON_USAGE                                                                \
    "BVH input (docs/RIGS.md):\n"                                                             \
    "  --skeleton MAP   mapping table: a built-in name, a table file, or 'auto'; default:\n"  \
    "                   the built-in table that fits, else the automatic mapping from the\n" \
    "                   joint names and topology (mdc convert FILE.bvh --explain shows it)\n"

#define MDC_CLI_READ_OPTS_USAGE MDC_CLI_SKELETON_USAGE MDC_CLI_POSE_OPTS_USAGE

#define MDC_CLI_POSE_OPTS_USAGE                                                               \
    "position files from video pose estimators (.npy, .npz, bare JSON arrays, headerless\n"   \
    "CSV: 17 Human3.6M joints per frame; docs/MOTION.md):\n"                                   \
    "  --rate HZ / --in-rate HZ  frame rate of a file that carries none (required for them)\n" \
    "  --units m|cm|mm|F  file units (F: metres per unit); default m\n"                        \
    "  --axes yup|zup|camera  file axes: yup (ours), zup (world Z up: x,z,-y), camera\n"        \
    "                   (x right, y down, z forward: x,-y,-z; lowest ankle to 0.1 m)\n"     \
    "  --key NAME       .npz member; default: the only one, else positions_3d, pose, poses,\n" \
    "                   keypoints, kpts or arr_0\n"                                            \
    "  --smooth HZ      zero-phase low-pass at HZ (-3 dB; no lag): 6 for everyday motion,\n"   \
    "                   4 smooths harder, 8-10 for sport; default off\n"                        \
    "  --center         first frame's pelvis at x = z = 0\n"                                   \
    "  --ground / --no-ground  lowest ankle to y = 0.1 m (default: on for --axes camera)\n"

#endif
