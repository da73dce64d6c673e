/* clients/common/clip.c - reading a motion clip for a request (clip.h). */
#include "clip.h"

#include <stdio.h>
#include <string.h>
#include <strings.h>

#include "proto.h"

int mdcc_read_clip(const char *path, double rate, mdc_motion_t **out, char *why, size_t n) {
    mdc_error_t err = {{0}};
    *out = NULL;
    if (mdc_motion_read_rate(path, rate, out, &err) < 0) {
        snprintf(why, n, "%s: %s", path, err.msg);
        *out = NULL;
        return -1;
    }
    if ((*out)->n_joints != MDC_PROTO_JOINTS) {
        snprintf(why, n, "%s: %d joints, expected the 17-joint Human3.6M layout", path,
                 (*out)->n_joints);
        mdc_motion_free(*out);
        *out = NULL;
        return -1;
    }
    return 0;
}

int mdcc_read_clip_or_say(const char *prog, const char *path, double rate, mdc_motion_t **out) {
    char why[1200];
    if (mdcc_read_clip(path, rate, out, why, sizeof why) == 0) return 0;
    fprintf(stderr, "%s: %s\n", prog, why);
    return -1;
}

int mdcc_is_bvh(const char *path) {
    size_t n = strlen(path);
    return n > 4 && !strcasecmp(path + n - 4, ".bvh");
}
