/*
 * metrics.c - tests server/metrics.c's quality series: histograms and above-p95 counters per
 * model generation, the bound on the generations kept (the oldest dropped, its late
 * transitions counted as dropped), the roles current / previous / older, and that the
 * exposition stays parseable in shape (every sample line is NAME{labels} VALUE).
 *
 * The daemon's sources are not a library, so the module under test is compiled in here.
 */
#ifndef MDC_VERSION
#define MDC_VERSION "test"
#endif
#include "../../../server/metrics.c"

#include <stdlib.h>
#include <string.h>

#include "testutil.h"

static char *render(void) {
    size_t need = srv_metrics_render(NULL, 0);
    char *buf = malloc(need + 1);
    srv_metrics_render(buf, need + 1);
    return buf;
}

/* The value of the sample line that starts with `series ` (exactly), or -1. */
static double value(const char *text, const char *series) {
    size_t n = strlen(series);
    for (const char *p = text; p && *p; p = strchr(p, '\n') ? strchr(p, '\n') + 1 : NULL)
        if (!strncmp(p, series, n) && p[n] == ' ') return atof(p + n + 1);
    return -1;
}

static void test_quality_generations(void) {
    const double p95[SRV_Q_COUNT] = {0.1, 1.5, 70, 0.002, 0, 0.46};
    srv_metrics_quality_setup(p95, 2);
    srv_metrics_quality_generation(1);
    const double good[SRV_Q_COUNT] = {0.05, 0.5, 20, 0, 0, 0.1};
    const double bad[SRV_Q_COUNT] = {0.3, 4, 300, 0.02, 0.2, 0.6};
    for (int i = 0; i < 3; i++) srv_metrics_quality_observe(1, good);
    srv_metrics_quality_observe(1, bad);
    char *t = render();
    T_CHECK(value(t, "mdcd_model_generation") == 1, "generation gauge");
    T_CHECK(value(t, "mdcd_transitions_scored_total{generation=\"1\"}") == 4, "scored 4");
    T_CHECK(value(t, "mdcd_transition_above_p95_total{figure=\"seam_acc\",generation=\"1\"}") == 1,
            "one above p95 in seam_acc");
    T_CHECK(value(t, "mdcd_transition_above_p95_total{figure=\"floor_below\",generation=\"1\"}") ==
                1,
            "p95 0: only the transition with frames below counts");
    T_CHECK(value(t, "mdcd_transition_seam_acceleration_meters_per_second_squared_bucket{"
                     "generation=\"1\",le=\"20\"}") == 3,
            "the le=20 bucket holds the three good ones");
    T_CHECK(value(t, "mdcd_transition_floor_below_ratio_bucket{generation=\"1\",le=\"0\"}") == 3,
            "exact zeros fall in le=0");
    T_CHECK(value(t, "mdcd_transition_skating_ratio_count{generation=\"1\"}") == 4, "count 4");
    T_CHECK(value(t, "mdcd_quality_generation{generation=\"1\",role=\"current\"}") == 1, "current");
    free(t);

    /* a reload: generation 2 current, 1 previous; a late transition of 1 still counts */
    srv_metrics_quality_generation(2);
    srv_metrics_quality_observe(2, bad);
    srv_metrics_quality_observe(1, good);
    t = render();
    T_CHECK(value(t, "mdcd_quality_generation{generation=\"2\",role=\"current\"}") == 1 &&
                value(t, "mdcd_quality_generation{generation=\"1\",role=\"previous\"}") == 1,
            "roles after one reload");
    T_CHECK(value(t, "mdcd_transitions_scored_total{generation=\"1\"}") == 5 &&
                value(t, "mdcd_transitions_scored_total{generation=\"2\"}") == 1,
            "per generation counts 5 and 1");
    free(t);

    /* keep 2: generation 3 drops 1; a transition of 1 now counts as dropped */
    srv_metrics_quality_generation(3);
    srv_metrics_quality_observe(1, good);
    t = render();
    T_CHECK(value(t, "mdcd_transitions_scored_total{generation=\"1\"}") == -1, "1 dropped");
    T_CHECK(value(t, "mdcd_transitions_scored_total{generation=\"3\"}") == 0 &&
                value(t, "mdcd_transitions_scored_total{generation=\"2\"}") == 1,
            "3 starts at 0, 2 kept");
    T_CHECK(value(t, "mdcd_transition_quality_dropped_total") == 1, "late transition dropped");
    T_CHECK(value(t, "mdcd_quality_generation{generation=\"2\",role=\"previous\"}") == 1,
            "2 is previous");
    int lines = 0, bad_lines = 0;
    for (char *p = t; *p;) {
        char *e = strchr(p, '\n');
        if (!e) break;
        if (*p != '#') {
            lines++;
            char *sp = memchr(p, ' ', (size_t) (e - p));
            bad_lines +=
                !sp || (memchr(p, '{', (size_t) (e - p)) && !memchr(p, '}', (size_t) (e - p)));
        }
        p = e + 1;
    }
    T_CHECK(lines > 100 && bad_lines == 0, "%d sample lines, %d malformed", lines, bad_lines);
    printf("  %d sample lines; generations kept 2 and 3, 1 dropped\n", lines);
    free(t);
}

int main(void) {
    T_RUN(test_quality_generations);
    return T_DONE();
}
