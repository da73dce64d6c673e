/*
 * layout.c - NAME_layout.json beside a written sequence (layout.h).
 *
 * The reader is deliberately narrow: it looks for the "rate" number and the "counts" array of
 * non-negative integers that the writer produces and refuses anything else there.
 */
#include "layout.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"

void mdc_cli_layout_path(const char *out, char *buf, size_t n) {
    const char *dot = strrchr(out, '.'), *slash = strrchr(out, '/');
    if (!dot || (slash && dot < slash)) dot = out + strlen(out);
    snprintf(buf, n, "%.*s_layout.json", (int) (dot - out), out);
}

int mdc_cli_layout_write(const char *out, double rate, const int *counts, int n,
                         const char *const *clips, mdc_error_t *err) {
    if (n < 1 || n % 2 == 0)
        return mdc_error_set(err, MDC_EINVAL, "layout of %d parts (expected clip, gap, clip...)",
                             n);
    char path[4096];
    mdc_cli_layout_path(out, path, sizeof path);
    FILE *f = fopen(path, "w");
    if (!f) return mdc_error_set(err, MDC_EIO, "cannot write %s: %s", path, strerror(errno));
    long total = 0;
    for (int i = 0; i < n; i++) total += counts[i];
    fprintf(f, "{\"format\": \"mdc-layout\", \"rate\": %.9g, \"frames\": %ld, \"counts\": [", rate,
            total);
    for (int i = 0; i < n; i++) fprintf(f, "%s%d", i ? ", " : "", counts[i]);
    fprintf(f, "],\n \"parts\": [");
    for (int i = 0; i < n; i++) fprintf(f, "%s\"%s\"", i ? ", " : "", i % 2 ? "gap" : "clip");
    fprintf(f, "]");
    if (clips) {
        fprintf(f, ",\n \"clips\": [");
        for (int i = 0; i < (n + 1) / 2; i++) {
            if (i) fprintf(f, ", ");
            const char *base = strrchr(clips[i], '/');
            mdc_cli_json_str(f, base ? base + 1 : clips[i]);
        }
        fprintf(f, "]");
    }
    fprintf(f, "}\n");
    if (fclose(f) != 0) return mdc_error_set(err, MDC_EIO, "cannot write %s", path);
    return MDC_OK;
}

int mdc_cli_layout_read(const char *motion_path, int *counts, int max, double *rate,
                        mdc_error_t *err) {
    char path[4096];
    mdc_cli_layout_path(motion_path, path, sizeof path);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    char buf[16384];
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    int too_long = !feof(f);
    fclose(f);
    buf[len] = 0;
    if (too_long) return mdc_error_set(err, MDC_EPARSE, "%s: longer than a layout", path);
    if (!strstr(buf, "\"mdc-layout\""))
        return mdc_error_set(err, MDC_EPARSE,
                             "%s: not an mdc layout (no \"format\": "
                             "\"mdc-layout\")",
                             path);
    const char *r = strstr(buf, "\"rate\":");
    if (rate) *rate = r ? strtod(r + 7, NULL) : 0;
    const char *c = strstr(buf, "\"counts\":");
    if (!c || !(c = strchr(c, '[')))
        return mdc_error_set(err, MDC_EPARSE, "%s: no \"counts\" array", path);
    c++;
    int n = 0;
    for (;;) {
        while (*c == ' ' || *c == '\n' || *c == '\t' || *c == '\r') c++;
        if (*c == ']') break;
        char *end;
        errno = 0;
        long v = strtol(c, &end, 10);
        if (end == c || errno || v < 0 || v > 100000000 || n >= max)
            return mdc_error_set(err, MDC_EPARSE,
                                 "%s: \"counts\" must hold at most %d "
                                 "non-negative frame counts",
                                 path, max);
        counts[n++] = (int) v;
        c = end;
        while (*c == ' ' || *c == '\n' || *c == '\t' || *c == '\r') c++;
        if (*c == ',')
            c++;
        else if (*c != ']')
            return mdc_error_set(err, MDC_EPARSE, "%s: \"counts\" is not a list of numbers", path);
    }
    if (n < 1 || n % 2 == 0)
        return mdc_error_set(err, MDC_EPARSE, "%s: %d counts (expected clip, gap, clip, ...)", path,
                             n);
    return n;
}
