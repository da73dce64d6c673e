/*
 * eval_report.c - the per-window and per-clip CSV files and the per-action table of
 * `mdc eval` (eval_report.h).
 *
 * Design. Everything is computed from the per-window results cmd_eval.c already holds, so
 * the CSV, the per-action table and the main tables cannot disagree: a clip's or a group's
 * figure is the plain mean over its windows (each window counts once, whatever K was). The
 * CSV is plain RFC 4180 with a header line; clip names are file stems and never need quoting,
 * but a comma or quote in one is quoted anyway.
 */
#include "eval_report.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *const COLS =
    "ade_m,fde_m,mpjpe_m,global_mpjpe_m,skate,floor_below_frames,floor_depth_m,float_frames,"
    "lift_m,angle_out_frames,angle_excess_deg,knee_back_deg,speed_ratio,speed_over_1.25";

int mdc_cli_eval_csv_check(const char *prefix) {
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", prefix);
    char *slash = strrchr(dir, '/');
    if (slash) {
        if (slash == dir)
            slash[1] = 0;
        else
            *slash = 0;
        struct stat st;
        if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
            fprintf(stderr,
                    "mdc eval: --csv %s: the folder %s does not exist; create it or pass a prefix "
                    "in an existing folder (the files are PREFIX.windows.csv and "
                    "PREFIX.clips.csv)\n",
                    prefix, dir);
            return -2;
        }
    }
    if (!*prefix || prefix[strlen(prefix) - 1] == '/') {
        fprintf(stderr,
                "mdc eval: --csv %s: expected a file prefix such as out/run1, not a "
                "folder\n",
                prefix);
        return -2;
    }
    return 0;
}

int mdc_cli_eval_csv_open(const char *prefix, FILE **windows, FILE **clips) {
    *windows = *clips = NULL;
    int rc = mdc_cli_eval_csv_check(prefix);
    if (rc < 0) return rc;
    char path[4200];
    snprintf(path, sizeof path, "%s.windows.csv", prefix);
    *windows = fopen(path, "w");
    if (!*windows) {
        fprintf(stderr, "mdc eval: --csv: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    snprintf(path, sizeof path, "%s.clips.csv", prefix);
    *clips = fopen(path, "w");
    if (!*clips) {
        fprintf(stderr, "mdc eval: --csv: cannot write %s: %s\n", path, strerror(errno));
        fclose(*windows);
        *windows = NULL;
        return -1;
    }
    fprintf(*windows, "gap,method,clip,group,start,%s\n", COLS);
    fprintf(*clips, "gap,method,clip,group,windows,%s\n", COLS);
    return 0;
}

static void csv_str(FILE *f, const char *s) {
    if (!strpbrk(s, ",\"\n")) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"') fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

static void csv_vals(FILE *f, const eval_wres_t *w) {
    fprintf(f, ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", w->ade,
            w->fde, w->mpjpe, w->gmpjpe, w->skate, w->below, w->depth, w->flt, w->lift, w->ang_out,
            w->ang_max, w->knee_back, w->spd_ratio, w->spd_over);
}

static void add(eval_wres_t *s, const eval_wres_t *w) {
    s->ade += w->ade, s->fde += w->fde, s->mpjpe += w->mpjpe, s->gmpjpe += w->gmpjpe;
    s->skate += w->skate, s->below += w->below, s->depth += w->depth, s->flt += w->flt;
    s->lift += w->lift, s->ang_out += w->ang_out, s->ang_max += w->ang_max;
    s->knee_back += w->knee_back, s->spd_ratio += w->spd_ratio, s->spd_over += w->spd_over;
    s->done++;
}

static void mean(eval_wres_t *s) {
    const double n = s->done > 0 ? s->done : 1;
    s->ade /= n, s->fde /= n, s->mpjpe /= n, s->gmpjpe /= n, s->skate /= n, s->below /= n;
    s->depth /= n, s->flt /= n, s->lift /= n, s->ang_out /= n, s->ang_max /= n;
    s->knee_back /= n, s->spd_ratio /= n, s->spd_over /= n;
}

void mdc_cli_eval_csv_rows(FILE *windows, FILE *clips, const eval_report_t *r) {
    for (int m = 0; m < r->n_methods; m++) {
        if (!r->method[m] || !r->res[m]) continue;
        for (int w = 0; w < r->n_win; w++) {
            const int c = r->win_clip[w];
            fprintf(windows, "%d,", r->gap);
            csv_str(windows, r->method[m]);
            fputc(',', windows);
            csv_str(windows, r->clip_name[c]);
            fputc(',', windows);
            csv_str(windows, r->clip_group[c]);
            fprintf(windows, ",%d", r->win_start[w]);
            csv_vals(windows, &r->res[m][w]);
        }
        /* windows are in clip order, so a clip's windows are consecutive */
        for (int w0 = 0; w0 < r->n_win;) {
            int w1 = w0;
            eval_wres_t s;
            memset(&s, 0, sizeof s);
            while (w1 < r->n_win && r->win_clip[w1] == r->win_clip[w0]) add(&s, &r->res[m][w1++]);
            mean(&s);
            const int c = r->win_clip[w0];
            fprintf(clips, "%d,", r->gap);
            csv_str(clips, r->method[m]);
            fputc(',', clips);
            csv_str(clips, r->clip_name[c]);
            fputc(',', clips);
            csv_str(clips, r->clip_group[c]);
            fprintf(clips, ",%d", w1 - w0);
            csv_vals(clips, &s);
            w0 = w1;
        }
    }
    fflush(windows);
    fflush(clips);
}

void mdc_cli_eval_by_group(const eval_report_t *r) {
    /* distinct groups in first-seen order of the clips */
    const char **g = calloc((size_t) r->n_clips + 1, sizeof *g);
    int *gof = calloc((size_t) r->n_clips + 1, sizeof *gof);
    if (!g || !gof) {
        free(g), free(gof);
        return;
    }
    int ng = 0;
    for (int c = 0; c < r->n_clips; c++) {
        int k = 0;
        while (k < ng && strcmp(g[k], r->clip_group[c])) k++;
        if (k == ng) g[ng++] = r->clip_group[c];
        gof[c] = k;
    }
    printf("\nper action (%d+%d+%d frames; group: source and action of the clip; means over "
           "windows)\n",
           r->his, r->gap, r->fut);
    printf("%-28s %5s %7s %-22s %8s %8s %7s %9s %7s %8s %8s\n", "action", "clips", "windows",
           "method", "ADE", "MPJPE_mm", "skate%", "below_fr%", "float%", "angle%", ">1.25x%");
    int *seen = calloc((size_t) r->n_clips + 1, sizeof *seen);
    for (int k = 0; k < ng && seen; k++) {
        int n_clips = 0, n_win = 0;
        memset(seen, 0, sizeof(int) * (size_t) (r->n_clips + 1));
        for (int w = 0; w < r->n_win; w++)
            if (gof[r->win_clip[w]] == k) {
                n_win++;
                if (!seen[r->win_clip[w]]) seen[r->win_clip[w]] = 1, n_clips++;
            }
        if (n_win == 0) continue;
        for (int m = 0; m < r->n_methods; m++) {
            if (!r->method[m] || !r->res[m]) continue;
            eval_wres_t s;
            memset(&s, 0, sizeof s);
            for (int w = 0; w < r->n_win; w++)
                if (gof[r->win_clip[w]] == k) add(&s, &r->res[m][w]);
            mean(&s);
            printf("%-28.28s %5d %7d %-22.22s %8.4f %8.1f %7.2f %9.2f %7.2f %8.2f %8.1f\n", g[k],
                   n_clips, n_win, r->method[m], s.ade, s.mpjpe * 1000, s.skate * 100,
                   s.below * 100, s.flt * 100, s.ang_out * 100, s.spd_over * 100);
        }
    }
    free(seen);
    free(g), free(gof);
}
