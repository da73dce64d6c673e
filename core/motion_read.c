/*
 * motion_read.c - reading a motion file: the file-name dispatch and the BVH path, shared by
 * every reader of core.
 *
 *   mdc_motion_read(path)              .bvh, .json, .csv at the file's own rate
 *   mdc_motion_read_rate(path, rate)   the same, resampled to rate (0: the file's own)
 *   mdc_motion_read_opts(path, opts)   core/pose_input.c: also pose-estimator arrays (.npy,
 *                                      .npz, bare JSON, headerless CSV), units, axes, smoothing
 *
 * Design. The three are layers, not copies: read_opts reads a .bvh through read_rate, and
 * read_rate reads anything else through read; the extension is classified once
 * (mdc__motion_ext), and a BVH is turned into 17 joints in one function (read_bvh). BVH files
 * are resampled at the channel level (rotations by slerp, before forward kinematics), which
 * keeps bone lengths exact; position files (JSON, CSV) go through mdc_motion_resample.
 * Everything that feeds the model (mdc complete, the dataset, the daemon's file paths) reads
 * through here so the same clip gives the same frames everywhere.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "bvh.h"
#include "motion.h"
#include "motion_internal.h"
#include "skelmap.h"

const char *mdc__motion_ext_name(const char *path) {
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    return dot && (!slash || dot > slash) ? dot + 1 : "";
}

mdc__motion_ext_t mdc__motion_ext(const char *path) {
    static const struct {
        const char *name;
        mdc__motion_ext_t kind;
    } kinds[] = {{"bvh", MDC__EXT_BVH},
                 {"json", MDC__EXT_JSON},
                 {"csv", MDC__EXT_CSV},
                 {"npy", MDC__EXT_NPY},
                 {"npz", MDC__EXT_NPZ}};
    const char *ext = mdc__motion_ext_name(path);
    for (size_t i = 0; i < sizeof kinds / sizeof *kinds; i++)
        if (strcasecmp(ext, kinds[i].name) == 0) return kinds[i].kind;
    return MDC__EXT_OTHER;
}

/* A BVH file as 17 joints through the skeleton table that fits, at `rate` (0: native). */
static int read_bvh(const char *path, double rate, mdc_motion_t **out, mdc_error_t *err) {
    mdc_bvh_t *b = NULL;
    int rc = mdc_bvh_load(path, &b, err);
    if (rc < 0) return rc;
    const mdc_skelmap_t *map = NULL;
    rc = mdc_skelmap_detect(b, &map, err);
    if (rc == MDC_OK) rc = mdc_bvh_to_motion(b, map, rate, out, err);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    mdc_bvh_free(b);
    return rc;
}

int mdc_motion_read(const char *path, mdc_motion_t **out, mdc_error_t *err) {
    if (!path || !out) return mdc_error_set(err, MDC_EINVAL, "motion read: no path or output");
    *out = NULL;
    mdc__motion_ext_t kind = mdc__motion_ext(path);
    if (kind == MDC__EXT_BVH) return read_bvh(path, 0, out, err);
    if (kind != MDC__EXT_JSON && kind != MDC__EXT_CSV)
        return mdc_error_set(err, MDC_EUNSUPPORTED,
                             "%s: unknown motion file extension '.%s' (use .bvh, .json or .csv)",
                             path, mdc__motion_ext_name(path));
    char *text = NULL;
    size_t len = 0;
    int rc = mdc__read_file(path, (size_t) 1 << 31, &text, &len, err);
    if (rc < 0) return rc;
    rc = kind == MDC__EXT_JSON ? mdc_motion_parse_json(text, len, out, err)
                               : mdc_motion_parse_csv(text, len, out, err);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    free(text);
    return rc;
}

int mdc_motion_read_rate(const char *path, double rate, mdc_motion_t **out, mdc_error_t *err) {
    if (!path || !out) return mdc_error_set(err, MDC_EINVAL, "motion read: no path or output");
    *out = NULL;
    if (!(rate >= 0) || !isfinite(rate))
        return mdc_error_set(err, MDC_EINVAL, "%s: invalid target rate %g", path, rate);
    if (mdc__motion_ext(path) == MDC__EXT_BVH) return read_bvh(path, rate, out, err);
    mdc_motion_t *m = NULL;
    int rc = mdc_motion_read(path, &m, err);
    if (rc < 0) return rc;
    if (rate == 0 || fabs(m->rate - rate) < 1e-9) {
        *out = m;
        return MDC_OK;
    }
    rc = mdc_motion_resample(m, rate, out, err);
    mdc_motion_free(m);
    if (rc < 0) mdc_error_prefix(err, rc, "%s", path);
    return rc;
}
