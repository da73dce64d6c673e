/*
 * testutil.h - the tiny harness every C test in tests/ uses.
 *
 * A test is a plain program: main() calls T_RUN(fn) for each case, and T_DONE() prints
 * "N passed, N failed" and returns the exit code. Checks never stop the program; they count a
 * failure, print file:line and the values compared, and the case goes on so one run reports
 * every mismatch.
 *
 * Skips are counted, never passed. A case that cannot run (a data file absent) calls
 * T_SKIP_CASE(why) and returns; T_RUN then counts it as skipped, not passed, and T_DONE prints
 * one line in a fixed form that CI collects (.ci/run):
 *     skipped 2 of 9 cases: test_real_cmu, test_real_bandai
 * T_DONE returns 1 when any check failed, 77 when every case was skipped (ctest's
 * SKIP_RETURN_CODE, set on every test in tests/CMakeLists.txt, so ctest says "Skipped"),
 * 0 otherwise. T_SKIP(why) exits 77 at once, for a program that cannot run at all (no temp
 * dir, no model): call it before the first T_RUN. A case that finds its file present but
 * unreadable fails; only an absent file is a skip (t_file_exists).
 *
 *   static void test_dct_roundtrip(void) {
 *       T_CHECK(x == 1, "x was %d", x);
 *       T_CLOSE(a, b, 1e-6);                       // |a-b| <= tol
 *       T_RELCLOSE(a, b, 1e-5, 1e-8);              // |a-b| <= rel*|b| + abs
 *   }
 *   int main(void) { T_RUN(test_dct_roundtrip); return T_DONE(); }
 */
#ifndef MDC_TESTUTIL_H
#define MDC_TESTUTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int t_failures_ = 0; /* failed checks in the current case */
static int t_passed_ = 0, t_failed_ = 0, t_skipped_ = 0;
static int t_case_skipped_ __attribute__((unused)) = 0; /* T_SKIP_CASE was called in this case */
static char t_skip_names_[2048]; /* the skipped cases' names, comma-separated */

#define T_CHECK(cond, ...)                                                                     \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);                    \
            fprintf(stderr, __VA_ARGS__);                                                      \
            fprintf(stderr, "\n");                                                             \
            t_failures_++;                                                                     \
        }                                                                                      \
    } while (0)

#define T_CLOSE(a, b, tol)                                                                     \
    do {                                                                                       \
        double ta_ = (double) (a), tb_ = (double) (b);                                         \
        T_CHECK(fabs(ta_ - tb_) <= (tol), "%s = %.9g, %s = %.9g, diff %.3g > %.3g", #a, ta_,   \
                #b, tb_, fabs(ta_ - tb_), (double) (tol));                                     \
    } while (0)

#define T_RELCLOSE(a, b, rel, abs_)                                                            \
    do {                                                                                       \
        double ta_ = (double) (a), tb_ = (double) (b);                                         \
        T_CHECK(fabs(ta_ - tb_) <= (rel) * fabs(tb_) + (abs_), "%s = %.9g, %s = %.9g", #a,     \
                ta_, #b, tb_);                                                                 \
    } while (0)

#define T_RUN(fn)                                                                              \
    do {                                                                                       \
        t_failures_ = 0;                                                                       \
        t_case_skipped_ = 0;                                                                   \
        fn();                                                                                  \
        if (t_failures_) {                                                                     \
            t_failed_++;                                                                       \
            printf("not ok  %s (%d failed checks)\n", #fn, t_failures_);                       \
        } else if (t_case_skipped_) {                                                          \
            t_skipped_++;                                                                      \
            t_skip_name_(#fn);                                                                 \
            printf("skip    %s\n", #fn);                                                       \
        } else {                                                                               \
            t_passed_++;                                                                       \
            printf("ok      %s\n", #fn);                                                       \
        }                                                                                      \
        fflush(stdout);                                                                        \
    } while (0)

static inline void t_skip_name_(const char *name) {
    size_t n = strlen(t_skip_names_);
    snprintf(t_skip_names_ + n, sizeof t_skip_names_ - n, "%s%s", n ? ", " : "", name);
}

static inline int t_done_(void) {
    printf("%d passed, %d failed\n", t_passed_, t_failed_);
    if (t_skipped_)
        printf("skipped %d of %d cases: %s\n", t_skipped_, t_passed_ + t_failed_ + t_skipped_,
               t_skip_names_);
    fflush(stdout);
    if (t_failed_) return 1;
    return t_skipped_ && !t_passed_ ? 77 : 0;
}
#define T_DONE() t_done_()

/* Counts a case main() decides not to run (a tool is missing) as skipped, with the reason. */
#define T_SKIP_RUN(fn, ...)                                                                    \
    do {                                                                                       \
        t_skipped_++;                                                                          \
        t_skip_name_(#fn);                                                                     \
        printf("skip    %s: ", #fn);                                                           \
        printf(__VA_ARGS__);                                                                   \
        printf("\n");                                                                          \
        fflush(stdout);                                                                        \
    } while (0)

/* Marks the current case skipped, with the reason on stdout; the case then returns. Checks
 * that fail in the same case still make it a failure. */
#define T_SKIP_CASE(...)                                                                       \
    do {                                                                                       \
        printf("        SKIP: ");                                                              \
        printf(__VA_ARGS__);                                                                   \
        printf("\n");                                                                          \
        t_case_skipped_ = 1;                                                                   \
    } while (0)

#define T_SKIP(...)                                                                            \
    do {                                                                                       \
        printf("SKIP: ");                                                                      \
        printf(__VA_ARGS__);                                                                   \
        printf("\n");                                                                          \
        exit(77);                                                                              \
    } while (0)

/* Path helpers: $MDC_SHARED_DIR (set by ctest) or ../shared beside the source tree. */
static inline const char *t_shared_dir(void) {
    const char *s = getenv("MDC_SHARED_DIR");
    return s && *s ? s : "../shared";
}
static inline const char *t_source_dir(void) {
    const char *s = getenv("MDC_SOURCE_DIR");
    return s && *s ? s : ".";
}
static inline const char *t_build_dir(void) {
    const char *s = getenv("MDC_BUILD_DIR");
    return s && *s ? s : ".";
}
/* 1 when path names something that exists (readable or not): a case skips only when its
 * input is absent, and fails when the input is there but does not load. */
static inline int t_file_exists(const char *path) { return access(path, F_OK) == 0; }
/* Joins into a static rotating buffer (8 slots), for test convenience only. */
static inline const char *t_path(const char *a, const char *b) {
    static char bufs[8][1024];
    static int slot = 0;
    char *p = bufs[slot++ & 7];
    snprintf(p, 1024, "%s/%s", a, b);
    return p;
}

#endif
