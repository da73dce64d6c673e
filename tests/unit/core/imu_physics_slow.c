/*
 * imu_physics_slow.c - imu_physics.c with the clip-end check on every clip of ../shared/data
 * (about 1,500 clips; label slow).
 */
#define ENDS_STRIDE 1
#include "imu_physics.c"
