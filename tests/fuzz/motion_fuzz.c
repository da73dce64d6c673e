/*
 * motion_fuzz.c - libFuzzer entry for the JSON and CSV motion readers.
 *
 * Design: clips reach mdc_motion_parse_json/_csv from files users pass to `mdc complete`,
 * `mdc convert` and the load generator, so both readers see every input (a JSON input fails
 * fast in the CSV reader and the other way round, so each explores its own format). A
 * reader that succeeds must return what motion.h promises: at least one frame and one joint,
 * a finite positive rate, and only finite positions (mdc_motion_check_finite agrees). A
 * refusal must carry a message. Any broken contract aborts, so libFuzzer keeps the input.
 *
 *   scripts/fuzz.sh motion 60
 */
#include <math.h>
#include <stdint.h>

#include "fuzz_util.h"
#include "motion.h"
#include "pose_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(int rc, mdc_motion_t *m, const mdc_error_t *err) {
    if (rc < 0) {
        FUZZ_REQUIRE(m == NULL && err->msg[0] != 0);
        return;
    }
    FUZZ_REQUIRE(m != NULL && m->n_frames >= 1 && m->n_joints >= 1);
    FUZZ_REQUIRE(isfinite(m->rate) && m->rate > 0);
    mdc_error_t e2 = {{0}};
    FUZZ_REQUIRE(mdc_motion_check_finite(m, &e2) == MDC_OK);
    mdc_motion_free(m);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    mdc_error_t err = {{0}};
    mdc_motion_t *m = NULL;
    int rc = mdc_motion_parse_json((const char *) data, size, &m, &err);
    check(rc, m, &err);
    mdc_error_t err2 = {{0}};
    m = NULL;
    rc = mdc_motion_parse_csv((const char *) data, size, &m, &err2);
    check(rc, m, &err2);
    /* The pose readers with a rate given (files without one are refused before parsing). */
    mdc_error_t e[4] = {{{0}}};
    int has_rate = 0;
    m = NULL;
    check(mdc_pose_parse_npy(data, size, "fuzz", 50, &m, &e[0]), m, &e[0]);
    m = NULL;
    check(mdc_pose_parse_npz(data, size, "fuzz", NULL, 50, &m, &e[1]), m, &e[1]);
    m = NULL;
    check(mdc_pose_parse_json((const char *) data, size, "fuzz", 50, &m, &has_rate, &e[2]), m,
          &e[2]);
    m = NULL;
    check(mdc_pose_parse_csv((const char *) data, size, "fuzz", 50, &m, &e[3]), m, &e[3]);
    return 0;
}
