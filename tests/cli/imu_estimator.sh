#!/usr/bin/env bash
# tests/cli/imu_estimator.sh - the IMU derivative estimator from the command line: on by
# default (the CSV says so), --imu-raw turns it off, --imu-cutoff sets it; a cut-off of zero,
# below zero, not a number or not below half the motion's frame rate, a clip too short for
# the estimator, and --imu-raw with --imu-cutoff are usage errors (exit 2) that say what is
# allowed and write nothing; the same for `mdc compose --imu-cutoff` against the model rate.
# On a CMU walk (../shared/data, skipped when absent) the estimator brings the pelvis |a|
# median from ~2 g (raw) to within 10 % of g.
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

# A standing stick figure swaying slowly, N frames at 50 Hz.
stick() { # stick N FILE
    awk -v N="$1" 'BEGIN {
        split("pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder l_elbow l_wrist r_shoulder r_elbow r_wrist", n, " ")
        split("0 0.95 0 -0.12 0.95 0 -0.12 0.53 0.02 -0.12 0.11 0 0.12 0.95 0 0.12 0.53 0.02 0.12 0.11 0 0 1.17 0 0 1.41 0 0 1.51 0.04 0 1.67 0 0.17 1.41 0 0.19 1.13 0.02 0.2 0.89 0.05 -0.17 1.41 0 -0.19 1.13 0.02 -0.2 0.89 0.05", p, " ")
        printf "frame,time"
        for (j = 1; j <= 17; j++) printf ",%s_x,%s_y,%s_z", n[j], n[j], n[j]
        printf "\n"
        for (f = 0; f < N; f++) {
            t = f / 50.0; dx = 0.01 * sin(2 * 3.14159265 * 0.5 * t)
            printf "%d,%.6f", f, t
            for (j = 1; j <= 17; j++) printf ",%.7f,%.7f,%.7f", p[3*j-2] + dx, p[3*j-1], p[3*j]
            printf "\n"
        }
    }' > "$2"
}
stick 100 "$tmp/ok.csv"
stick 12 "$tmp/short.csv"

mdc imu --in "$tmp/ok.csv" --in-rate 50 --sensor pelvis --quiet --out "$tmp/d.csv"
check "default run succeeds" test $? -eq 0
check "CSV names the default estimator (cutoff 6 Hz)" grep -q '^# estimator=fir cutoff_hz=6 ' "$tmp/d.csv"
mdc imu --in "$tmp/ok.csv" --in-rate 50 --sensor pelvis --quiet --imu-raw --out "$tmp/r.csv"
check "--imu-raw: CSV says estimator=raw" grep -q '^# estimator=raw' "$tmp/r.csv"
mdc imu --in "$tmp/ok.csv" --in-rate 50 --sensor pelvis --quiet --imu-cutoff 4 --out "$tmp/c.csv"
check "--imu-cutoff 4: CSV says cutoff_hz=4" grep -q '^# estimator=fir cutoff_hz=4 ' "$tmp/c.csv"

bad() { # bad DESCRIPTION PATTERN ARGS...
    local what=$1 pat=$2; shift 2
    rm -f "$tmp/x.csv"
    mdc imu --sensor pelvis --out "$tmp/x.csv" "$@" 2>"$tmp/err"
    local rc=$?
    check "$what: exit 2 (got $rc)" test $rc -eq 2
    check "$what: message ($(head -c 160 "$tmp/err"))" grep -q "$pat" "$tmp/err"
    check "$what: nothing written" test ! -e "$tmp/x.csv"
}
bad "cut-off 0" "above 0" --in "$tmp/ok.csv" --in-rate 50 --imu-cutoff 0
bad "cut-off -3" "above 0" --in "$tmp/ok.csv" --in-rate 50 --imu-cutoff -3
bad "cut-off 'fast'" "above 0" --in "$tmp/ok.csv" --in-rate 50 --imu-cutoff fast
bad "cut-off 25 Hz at 50 Hz (Nyquist)" "below 25 Hz" --in "$tmp/ok.csv" --in-rate 50 --imu-cutoff 25
bad "12-frame clip" "needs at least 26 frames" --in "$tmp/short.csv" --in-rate 50
bad "raw and cut-off together" "exclude each other" --in "$tmp/ok.csv" --in-rate 50 --imu-raw --imu-cutoff 5
mdc imu --sensor pelvis --out "$tmp/x.csv" --in "$tmp/short.csv" --in-rate 50 --imu-cutoff 20 --quiet
check "12-frame clip goes through with a higher cut-off (20 Hz: 9 frames)" test $? -eq 0

src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
model="$src/models/default.safetensors"
if [ -f "$model" ]; then
    rm -f "$tmp/comp.csv" "$tmp/comp_imu.csv"
    mdc compose --model "$model" "$tmp/ok.csv" "$tmp/ok.csv" --gap 20 --steps 2 --sensor pelvis \
        --imu-cutoff 30 --out "$tmp/comp.csv" 2>"$tmp/err" >/dev/null
    rc=$?
    check "compose --imu-cutoff 30 at a 50 Hz model: exit 2 (got $rc)" test $rc -eq 2
    check "compose: message ($(head -c 160 "$tmp/err"))" grep -q "below half the model" "$tmp/err"
    check "compose: nothing written" test ! -e "$tmp/comp.csv" -a ! -e "$tmp/comp_imu.csv"
    b=$(mdc bench --case imu_estimator --model "$model" --reps 3 2>/dev/null | grep '"case":"imu_estimator"')
    echo "  $b"
    pct=$(echo "$b" | sed -n 's/.*"estimator_pct":\([0-9.e+-]*\).*/\1/p')
    check "bench: estimator under 1 % of a transition's wall time ($pct %)" \
        awk -v p="$pct" 'BEGIN { exit !(p != "" && p < 1) }'
else
    skip_case "compose checks" "no $model"
fi

shared=${MDC_SHARED_DIR:-$src/../shared}
walk="$shared/data/cmu/train/07/07_01.bvh"
if [ -f "$walk" ]; then
    med() { # median |a| of the first sensor in an IMU CSV
        grep -v '^#' "$1" | awk -F, 'NR > 1 { print sqrt($2*$2 + $3*$3 + $4*$4) }' | sort -g |
            awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'
    }
    mdc imu --in "$walk" --sensor pelvis --quiet --imu-raw --out "$tmp/wr.csv"
    mdc imu --in "$walk" --sensor pelvis --quiet --out "$tmp/wd.csv"
    mr=$(med "$tmp/wr.csv"); md=$(med "$tmp/wd.csv")
    echo "  07_01 pelvis |a| median: raw $mr, default $md m/s^2"
    check "07_01: raw median over 1.5 g ($mr)" awk -v m="$mr" 'BEGIN { exit !(m > 14.7) }'
    check "07_01: default median within 10 % of g ($md)" awk -v m="$md" 'BEGIN { exit !(m > 8.83 && m < 10.79) }'
else
    skip_case "CMU walk" "no $walk (MDC_SHARED_DIR)"
fi
skip_summary
exit $fail
