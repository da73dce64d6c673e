/*
 * eval_rig.h - `mdc eval --rig`: transitions on held-out clips written on the clips' own rigs
 * (core/rig.h), scored in rotation space.
 *
 * For each BVH clip of the split (the dataset's split by clip key), windows his + gap + fut
 * are cut at the model rate; A and B are the clip's own frames, the gap is generated, and the
 * result is written on the clip's rig. Per window: angular velocity and acceleration at both
 * seams against the clip's own 95th percentile, the joint worst relative to its own p95, and
 * how far the 17 points of the solved frames are from the positions they were solved for.
 */
#ifndef MDC_CLI_EVAL_RIG_H
#define MDC_CLI_EVAL_RIG_H

#include "dataset.h"
#include "transition.h"

/* Runs the evaluation and prints a table and a summary; 0 on success, 1 after printing an
 * error. windows: at most this many windows over all clips (0: one per clip, mid-clip). */
int mdc_cli_eval_rig(const mdc_engine_t *eng, const mdc_dataset_t *ds, const char *const *data,
                     int n_data, int split, const mdc_transition_params_t *tp, int windows,
                     int quiet);
#endif
