/*
 * eval_report.h - `mdc eval`'s per-window results and what is made of them besides the main
 * tables: the per-window and per-clip CSV files (--csv PREFIX) and the per-action table
 * (--by-action).
 *
 * cmd_eval.c scores every window of a gap with every method into an eval_wres_t, and hands
 * the whole gap over in an eval_report_t (borrowed: nothing here keeps a pointer).
 *
 *   FILE *wf, *cf;
 *   if (mdc_cli_eval_csv_open("out/run1", &wf, &cf) < 0) return 2;  // message printed
 *   mdc_cli_eval_csv_rows(wf, cf, &report);                           // per gap
 *   mdc_cli_eval_by_group(&report);                                   // table on stdout
 *   fclose(wf), fclose(cf);
 */
#ifndef MDC_CLI_EVAL_REPORT_H
#define MDC_CLI_EVAL_REPORT_H

#include <stdio.h>

/* One window, one method. Accuracy is best of K; the rest is the mean over the K samples. */
typedef struct eval_wres {
    double ade, fde, mpjpe, gmpjpe; /* m: pose-vector L2; per-joint root-relative; world */
    double skate;                   /* share of frame steps with a skating ankle */
    double below, depth;            /* share of frames with an ankle > 1 cm under; deepest (m) */
    double flt, lift;               /* share of frames with both feet up; lower ankle height (m) */
    double ang_out, ang_max;        /* share of frames with an angle outside the range; worst deg */
    double knee_back;               /* worst knee bend past straight (deg, 0 when none) */
    double spd_ratio, spd_over;     /* top joint speed / the clip's; share of samples > 1.25 */
    int done;                       /* 1 once scored */
} eval_wres_t;

typedef struct eval_report {
    int gap, his, fut, n_win, n_methods;
    const char *const *method;     /* (n_methods) names; NULL for a method not run */
    const int *win_clip;           /* (n_win) clip number of each window */
    const int *win_start;          /* (n_win) first frame of the window in its clip */
    const char *const *clip_name;  /* (n_clips) */
    const char *const *clip_group; /* (n_clips) the per-action table's group ("bandai2:walk") */
    int n_clips;
    eval_wres_t *const *res; /* [method][window]; NULL for a method not run */
} eval_report_t;

/* Opens PREFIX.windows.csv and PREFIX.clips.csv and writes their header lines. The folder of
 * PREFIX must exist: -1 with a message on stderr when it does not (nothing created), or when
 * a file cannot be opened (exit 1 then; the return tells: -2 for a missing folder, -1 else). */
int mdc_cli_eval_csv_open(const char *prefix, FILE **windows, FILE **clips);
/* The folder check of mdc_cli_eval_csv_open alone (creates nothing): 0 or -2 with a message. */
int mdc_cli_eval_csv_check(const char *prefix);
/* Appends one row per window and method, and one per clip and method (means over its
 * windows). */
void mdc_cli_eval_csv_rows(FILE *windows, FILE *clips, const eval_report_t *r);
/* Prints the per-group table: windows, clips and the mean ADE, MPJPE, skating, floor, float,
 * angle and speed figures of every method, one block per group. */
void mdc_cli_eval_by_group(const eval_report_t *r);

#endif
