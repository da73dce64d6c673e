/*
 * proto keeps its own copies of a few core tables so that it depends on nothing of ours
 * (docs/ARCHITECTURE.md: proto knows nothing of tensors). This test is what keeps the copies
 * honest: joint names and parents (core/skeleton.h), IMU segment names (core/imu.h), padding
 * names and values (core/diffusion.h mdc_pad_t) and sampler values (mdc_sampler_kind_t).
 */
#include <string.h>

#include "diffusion.h"
#include "imu.h"
#include "proto.h"
#include "skeleton.h"
#include "testutil.h"

static void test_joints(void) {
    T_CHECK(MDC_PROTO_JOINTS == MDC_H36M_JOINTS, "%d joints vs %d", MDC_PROTO_JOINTS,
            MDC_H36M_JOINTS);
    int bad = 0;
    for (int j = 0; j < MDC_H36M_JOINTS; j++) {
        if (strcmp(mdc_proto_joint_names[j], mdc_h36m_names[j]) != 0 ||
            mdc_proto_joint_parents[j] != mdc_h36m_parents[j]) {
            printf("  joint %d: proto %s/%d, core %s/%d\n", j, mdc_proto_joint_names[j],
                   mdc_proto_joint_parents[j], mdc_h36m_names[j], mdc_h36m_parents[j]);
            bad++;
        }
        T_CHECK(mdc_proto_joint_index(mdc_h36m_names[j]) == j, "index of %s", mdc_h36m_names[j]);
    }
    printf("  %d joints compared, %d differ\n", MDC_H36M_JOINTS, bad);
    T_CHECK(bad == 0, "%d joints differ", bad);
}

static void test_segments(void) {
    T_CHECK(MDC_PROTO_SEGMENTS == MDC_SEG_COUNT, "%d segments vs %d", MDC_PROTO_SEGMENTS,
            MDC_SEG_COUNT);
    int bad = 0;
    for (int s = 0; s < MDC_SEG_COUNT && s < MDC_PROTO_SEGMENTS; s++)
        if (strcmp(mdc_proto_segment_names[s], mdc_imu_segment_name(s)) != 0) {
            printf("  segment %d: proto %s, core %s\n", s, mdc_proto_segment_names[s],
                   mdc_imu_segment_name(s));
            bad++;
        }
    printf("  %d segments compared, %d differ\n", MDC_SEG_COUNT, bad);
    T_CHECK(bad == 0, "%d segments differ", bad);
}

static void test_enums(void) {
    for (int p = 0; p <= MDC_PROTO_PAD_LINEAR; p++) {
        T_CHECK(mdc_pad_parse(mdc_proto_pad_name(p)) == p, "pad %d '%s' parses to %d in core", p,
                mdc_proto_pad_name(p), mdc_pad_parse(mdc_proto_pad_name(p)));
    }
    /* (int) casts: the enums are distinct types on purpose */
    T_CHECK((int) MDC_PROTO_PAD_BOTH == (int) MDC_PAD_BOTH_ENDS &&
                (int) MDC_PROTO_PAD_LAST == (int) MDC_PAD_LAST_FRAME &&
                (int) MDC_PROTO_PAD_LINEAR == (int) MDC_PAD_LINEAR &&
                (int) MDC_PROTO_PAD_ZERO == (int) MDC_PAD_ZERO &&
                (int) MDC_PROTO_PAD_REPEAT == (int) MDC_PAD_REPEAT,
            "pad values");
    T_CHECK((int) MDC_PROTO_SAMPLER_DDIM == (int) MDC_SAMPLER_DDIM &&
                (int) MDC_PROTO_SAMPLER_DDPM == (int) MDC_SAMPLER_DDPM,
            "sampler values");
    T_CHECK(MDC_PROTO_SENSOR_MAX + 1 == MDC_IMU_NAME_MAX, "sensor names: proto %d + NUL, core %d",
            MDC_PROTO_SENSOR_MAX, MDC_IMU_NAME_MAX);
    /* the default IMU preset name exists in core */
    mdc_imu_hw_t hw;
    mdc_error_t err = {{0}};
    T_CHECK(mdc_imu_hw_preset("ideal", &hw, &err) == 0, "preset ideal: %s", err.msg);
}

int main(void) {
    T_RUN(test_joints);
    T_RUN(test_segments);
    T_RUN(test_enums);
    return T_DONE();
}
