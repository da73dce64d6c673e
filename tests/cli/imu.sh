#!/usr/bin/env bash
# tests/cli/imu.sh - `mdc imu` end to end: a 50 Hz motion CSV whose left forearm turns on a
# horizontal circle (r = 0.25 m, w = pi rad/s) must give, at 100 Hz, the centripetal force
# w^2 r = 2.4674 m/s^2 on the forearm's y axis, g on z, and -w on the gyro's z (docs/IMU.md
# frames); 200 Hz doubles the samples; --band reports 3.8 Hz; --plot writes an SVG with
# axes and a legend; bad specs are usage errors (exit 2) that name the problem; a real BVH
# from ../shared/data goes through when present.
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION CONDITION...
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=1; fi
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The stick figure of tests/unit/core/imu.c, pelvis at the origin; the wrist circles the elbow.
awk 'BEGIN {
    split("pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder l_elbow l_wrist r_shoulder r_elbow r_wrist", n, " ")
    split("0 0 0 -0.12 0 0 -0.12 -0.42 0 -0.12 -0.84 0 0.12 0 0 0.12 -0.42 0 0.12 -0.84 0 0 0.22 0 0 0.46 0 0 0.56 0 0 0.72 0 0.17 0.46 0 0.17 0.18 0 0.17 -0.06 0 -0.17 0.46 0 -0.17 0.18 0 -0.17 -0.06 0", p, " ")
    printf "frame,time"
    for (j = 1; j <= 17; j++) printf ",%s_x,%s_y,%s_z", n[j], n[j], n[j]
    printf "\n"
    pi = atan2(0, -1); r = 0.25; w = pi
    for (f = 0; f <= 200; f++) {
        t = f / 50.0
        printf "%d,%.6f", f, t
        for (j = 1; j <= 17; j++) {
            x = p[3*j-2]; y = p[3*j-1]; z = p[3*j]
            if (j == 14) { x = 0.17 + r * cos(w * t); y = 0.18; z = r * sin(w * t) }
            printf ",%.7f,%.7f,%.7f", x, y, z
        }
        printf "\n"
    }
}' > "$tmp/circle.csv"

out=$(mdc imu --in "$tmp/circle.csv" --imu-raw --sensor l_wrist --sensor pelvis:bmi160 --rate 100 --seed 1 \
      --band 20,125,20,90 --out "$tmp/imu.csv" --plot "$tmp/imu.svg" 2>&1)
rc=$?
echo "$out"
check "mdc imu exits 0" test $rc -eq 0
check "band limit line in the CSV" grep -q '^# band_limit_hz=3.8 generated_s=0.4000..2.1800' "$tmp/imu.csv"
rows=$(grep -vc '^#' "$tmp/imu.csv")
check "401 samples + header at 100 Hz from 201 frames (got $rows lines)" test "$rows" -eq 402
check "header names the columns" grep -q '^time,l_wrist_ax,l_wrist_ay,l_wrist_az,l_wrist_gx,l_wrist_gy,l_wrist_gz,pelvis_ax' "$tmp/imu.csv"
# worst errors of the ideal wrist sensor over the middle 3 s against the analytic readings
read -r ea eg <<<"$(awk -F, '!/^#/ && $1 != "time" && $1 >= 0.5 && $1 <= 3.5 {
    w = atan2(0, -1); c = w * w * 0.25
    e = $2 < 0 ? -$2 : $2; if (e > ea) ea = e
    e = $3 - c; e = e < 0 ? -e : e; if (e > ea) ea = e
    e = $4 - 9.80665; e = e < 0 ? -e : e; if (e > ea) ea = e
    e = $7 + w; e = e < 0 ? -e : e; if (e > eg) eg = e
    e = $5 < 0 ? -$5 : $5; if (e > eg) eg = e
    e = $6 < 0 ? -$6 : $6; if (e > eg) eg = e
} END { printf "%.3g %.3g\n", ea, eg }' "$tmp/imu.csv")"
echo "  circle through the CLI (CSV text, 7 digits): worst accel error $ea m/s^2, gyro $eg rad/s"
check "accel matches w^2 r and g within 1e-3" awk -v e="$ea" 'BEGIN { exit !(e < 1e-3) }'
check "gyro matches -w within 1e-4" awk -v e="$eg" 'BEGIN { exit !(e < 1e-4) }'

check "svg has axes, units, legend and curves" bash -c "grep -q 'angular velocity (rad/s)' '$tmp/imu.svg' &&
    grep -q 'acceleration (m/s²)' '$tmp/imu.svg' && grep -q 'time (s)' '$tmp/imu.svg' &&
    test \$(grep -c '<polyline' '$tmp/imu.svg') -eq 12 && grep -q 'generated (band limit 3.80 Hz)' '$tmp/imu.svg'"
if command -v xmllint >/dev/null; then
    check "svg is well-formed XML" xmllint --noout "$tmp/imu.svg"
else
    skip_case "svg is well-formed XML" "xmllint not installed (Debian package libxml2-utils)"
fi

mdc imu --in "$tmp/circle.csv" --sensor l_wrist --rate 200 --mag --free-accel --quiet --out "$tmp/imu200.json"
check "200 Hz JSON with free acceleration and magnetometer" bash -c "grep -q '\"rate\":200,\"samples\":801' '$tmp/imu200.json' &&
    grep -q '\"accel\":\"free_world\"' '$tmp/imu200.json' && grep -q '\"mag\":\\[' '$tmp/imu200.json'"

mdc imu --in "$tmp/circle.csv" --sensor l_wrist --orientation --quiet --out "$tmp/q.csv"
check "--orientation adds unit quaternion columns" bash -c "grep -q 'l_wrist_gz,l_wrist_qw,l_wrist_qx,l_wrist_qy,l_wrist_qz$' '$tmp/q.csv' &&
    awk -F, '!/^#/ && \$1 != \"time\" { n = \$8*\$8 + \$9*\$9 + \$10*\$10 + \$11*\$11; if (n < 0.99999 || n > 1.00001) bad = 1 } END { exit bad }' '$tmp/q.csv'"

mdc imu --in "$tmp/circle.csv" --sensor l_wirst --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "bad joint is a usage error (2) that names it: $(cat "$tmp/err")" bash -c "test $rc -eq 2 && grep -q \"unknown joint 'l_wirst'\" '$tmp/err'"
mdc imu --in "$tmp/circle.csv" --sensor l_wrist:nope --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "bad preset lists the presets" bash -c "test $rc -eq 2 && grep -q 'bmi160' '$tmp/err'"
mdc imu --in "$tmp/missing.bvh" --sensor l_wrist --out "$tmp/x.csv" 2>/dev/null
check "missing input is a runtime error (1)" test $? -eq 1

bench=$(mdc imu --bench)
echo "  $bench"
check "bench prints a time" bash -c "echo '$bench' | grep -q 'ms per synthesis'"

shared=${MDC_SHARED_DIR:-../shared}
bvh=$(ls "$shared"/data/cmu/train/*/*.bvh 2>/dev/null | head -1)
if [ -n "$bvh" ]; then
    mdc imu --in "$bvh" --sensor l_wrist:bmi160 --sensor r_ankle:mpu6050 --rate 100 --lowpass 8 --skip 1 \
        --out "$tmp/cmu.csv" --plot "$tmp/cmu.svg"
    check "real CMU BVH ($(basename "$bvh")) to IMU" test $? -eq 0
else
    skip_case "real BVH" "no $shared/data/cmu (MDC_SHARED_DIR)"
fi
skip_summary
exit $fail
