#!/usr/bin/env bash
# mdc compose end to end on real clips. With an untrained model: layout, clip bodies bit for
# bit (--place none, against mdc convert at 50 Hz), trims, 50 clips in one batch, IMU and plot
# outputs, and every refusal. With the bundled model (models/default.safetensors, when
# present): five clips of different actions from the validation split, and every junction's
# seam acceleration jump no larger than the 95th percentile of the acceleration change inside
# the clips themselves (the issue's seam target, as mdc eval measures it).
set -u
data=${MDC_SHARED_DIR:-../shared}/data
d1=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
d2=$data/bandai/Bandai-Namco-Research-Motiondataset-2/data
walk=$d1/dataset-1_walk_normal_001.bvh
bow=$d1/dataset-1_bow_normal_001.bvh
run=$d1/dataset-1_run_normal_001.bvh
wave=$d2/dataset-2_wave-right-hand_normal_001.bvh
if [[ ! -f $walk || ! -f $bow || ! -f $wave || ! -f $run ]]; then
    echo "SKIP: $data is absent (needs the Bandai clips)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { cli_ran=$((cli_ran + 1)); if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi; }
rows() { grep -v '^#' "$1" | tail -n +2; } # CSV data rows

mdc init --config default --seed 5 --out "$tmp/m.safetensors" >/dev/null
m=$tmp/m.safetensors

# Three clips, --place none: the output's clip parts are the inputs at 50 Hz, bit for bit.
mdc compose --model "$m" "$walk" --trim 1s:4s --gap 30 "$bow" --gap 45 "$wave" --trim :150 \
    --place none --steps 4 --seed 2 --out "$tmp/c.csv" --quiet >"$tmp/log" 2>&1
rc=$?
check "compose exits 0" "[[ $rc == 0 ]]"
layout=$(sed -n 's/^layout //p' "$tmp/log")
IFS=, read -r l0 g0 l1 g1 l2 <<<"$layout"
check "layout has 5 parts, gaps 30 and 45" "[[ -n \${l2:-} && $g0 == 30 && $g1 == 45 ]]"
check "trim 1s:4s is 150 frames" "[[ $l0 == 150 ]]"
check "trim :150 keeps 150 frames" "[[ $l2 == 150 ]]"
total=$((l0 + g0 + l1 + g1 + l2))
check "frame count is the layout's sum ($total)" "[[ \$(rows $tmp/c.csv | wc -l) == $total ]]"
for f in walk bow wave; do mdc convert --in "${!f}" --rate 50 --out "$tmp/$f.csv" >/dev/null; done
body() { rows "$1" | cut -d, -f3-; }
check "clip 0 body = walk frames [50, 200)" \
    "diff <(body $tmp/walk.csv | sed -n '51,200p') <(body $tmp/c.csv | sed -n '1,150p') >/dev/null"
s1=$((l0 + g0 + 1))
check "clip 1 body = bow, whole" \
    "diff <(body $tmp/bow.csv) <(body $tmp/c.csv | sed -n '$s1,$((s1 + l1 - 1))p') >/dev/null"
s2=$((s1 + l1 + g1))
check "clip 2 body = wave frames [0, 150)" \
    "diff <(body $tmp/wave.csv | head -n 150) <(body $tmp/c.csv | sed -n '$s2,$((s2 + 149))p') >/dev/null"
mdc compose --model "$m" "$walk" --trim 1s:4s --gap 30 "$bow" --gap 45 "$wave" --trim :150 \
    --place none --steps 4 --seed 2 --out "$tmp/c2.csv" --quiet >/dev/null 2>&1
check "same seed reproduces the sequence" "cmp -s $tmp/c.csv $tmp/c2.csv"

# Default placement (align): clips are moved, but each part keeps its shape (heights equal).
mdc compose --model "$m" "$walk" "$bow" "$run" --gap 60 --steps 4 --out "$tmp/a.bvh" \
    --sensor l_wrist --sensor r_ankle:bmi160 --plot "$tmp/imu.svg" --quiet >"$tmp/alog" 2>&1
rc=$?
check "align + IMU exits 0" "[[ $rc == 0 ]]"
check "BVH written" "grep -q '^MOTION' $tmp/a.bvh"
check "IMU CSV written beside it" "[[ -s $tmp/a_imu.csv ]] && grep -q 'l_wrist_ax' $tmp/a_imu.csv"
n_frames=$(grep -m1 '^Frames:' "$tmp/a.bvh" | awk '{print $2}')
ftime=$(grep -m1 '^Frame Time:' "$tmp/a.bvh" | awk '{print $3}')
n_imu=$(grep -v '^#' "$tmp/a_imu.csv" | tail -n +2 | wc -l)
# The BVH is on the first clip's rig (its rate); the IMU is at 100 Hz over the model-rate
# sequence, whose parts the rig output rounds to whole frames of its own rate: the two
# durations agree to within two rig frames (at 30 Hz, 7 samples).
want_imu=$(awk -v n="$n_frames" -v t="$ftime" 'BEGIN { printf "%d", (n - 1) * t * 100 + 0.5 + 1 }')
check "BVH on the first clip's rig by default (Frame Time $ftime)" \
    "grep -q 'on clip A.s skeleton' $tmp/alog && [[ \$(sed -n '1,/^MOTION/p' $tmp/a.bvh | grep -c JOINT) -gt 16 ]]"
check "IMU spans the whole sequence ($n_imu samples for $n_frames frames, want ${want_imu})" \
    "[[ \$(( n_imu - want_imu )) -ge -7 && \$(( n_imu - want_imu )) -le 7 ]]"
check "plot shades both junctions" "[[ \$(grep -c 'f2e6c9' $tmp/imu.svg) == 8 ]]"

# Outputs that are not regular files (a fifo here; /dev/null alike) are written in place, not
# replaced by a renamed temporary file.
mkfifo "$tmp/fifo.csv" "$tmp/fifo_imu.csv"
cat "$tmp/fifo.csv" >"$tmp/fifo.out" &
cat "$tmp/fifo_imu.csv" >"$tmp/fifo_imu.out" &
timeout 60 mdc compose --model "$m" "$walk" "$bow" --steps 2 --out "$tmp/fifo.csv" \
    --sensor l_wrist --imu-out "$tmp/fifo_imu.csv" --quiet >/dev/null 2>&1
rc=$?
wait
check "fifo outputs written in place" "[[ $rc == 0 && -p $tmp/fifo.csv && -p $tmp/fifo_imu.csv ]]"
check "fifo readers got the data" "[[ -s $tmp/fifo.out && -s $tmp/fifo_imu.out ]]"
mkfifo "$tmp/fifo.json" "$tmp/fifo.safetensors"
cat "$tmp/fifo.json" >"$tmp/fifo_json.out" &
timeout 60 mdc imu --in "$walk" --sensor l_wrist --out "$tmp/fifo.json" --quiet >/dev/null 2>&1
rc=$?
wait
check "mdc imu JSON into a fifo, in place" "[[ $rc == 0 && -p $tmp/fifo.json && -s $tmp/fifo_json.out ]]"
timeout 60 mdc init --config tiny --out "$tmp/fifo.safetensors" >/dev/null 2>"$tmp/ferr"
rc=$?
check "model weights into a fifo refused, fifo kept" \
    "[[ $rc != 0 && -p $tmp/fifo.safetensors ]] && grep -q 'not a regular file' $tmp/ferr"

# 50 clips: every junction in one batch.
args=()
for i in $(seq 1 50); do
    case $((i % 4)) in 0) c=$walk ;; 1) c=$bow ;; 2) c=$wave ;; 3) c=$run ;; esac
    args+=("$c" --trim :60 --gap $((10 + i)))
done
mdc compose --model "$m" "${args[@]}" --steps 2 --out "$tmp/fifty.json" --quiet >"$tmp/flog" 2>&1
rc=$?
check "50 clips compose" "[[ $rc == 0 ]] && grep -q '50 clips, 49 junctions' $tmp/flog"
check "50 clips: 49 junctions batched" "grep -q '49 junctions x 1 sample(s) batched' $tmp/flog"

# Refusals: clear message, exit 1 or 2, nothing written.
refuse() { # name, expected text, args...
    local name=$1 want=$2
    shift 2
    mdc compose --model "$m" "$@" --steps 2 --out "$tmp/bad.csv" --quiet >"$tmp/bout" 2>&1
    local rc=$?
    check "$name refused" "[[ $rc == 1 || $rc == 2 ]] && grep -q -- '$want' $tmp/bout && [[ ! -e $tmp/bad.csv ]]"
}
refuse "one clip" "at least two clips" "$walk"
refuse "missing file" "clip 1:" "$walk" "$tmp/none.bvh"
refuse "bad trim" "expected A:B" "$walk" --trim 5 "$bow"
refuse "empty trim" "leaves no frames" "$walk" --trim 4s:2s "$bow"
refuse "gap 0" "--gap" "$walk" --gap 0 "$bow"
refuse "unknown placement" "expected align, translate or none" --place sideways "$walk" "$bow"
refuse "trim before any clip" "must follow a clip" --trim 1:2 "$walk" "$bow"
printf '{"rate": 50, "joints": ["a"], "frames": [[[0,0,0]]]}' >"$tmp/one.json"
refuse "one-joint clip" "clip 1" "$walk" "$tmp/one.json"
printf 'frame,time,x\n' >"$tmp/empty.csv"
refuse "malformed CSV" "clip 1" "$walk" "$tmp/empty.csv"

# A clip from a video pose estimator: (frames, 17, 3) .npy in millimetres, camera axes.
if /usr/bin/python3 -c 'import numpy' 2>/dev/null; then
    /usr/bin/python3 - "$tmp/bow.csv" "$tmp/vp.npy" "$tmp/vpnan.npy" <<'PY'
import sys, numpy as np
rows = [l for l in open(sys.argv[1]) if not l.startswith('#')][1:]
a = np.array([[float(v) for v in l.split(',')[2:]] for l in rows]).reshape(-1, 17, 3)
cam = np.stack([a[..., 0], -a[..., 1], -a[..., 2]], -1) * 1000.0  # ours -> camera, mm
np.save(sys.argv[2], cam.astype(np.float32))
cam[40, 3, 1] = np.nan
np.save(sys.argv[3], cam.astype(np.float32))
PY
    mdc compose --model "$m" "$walk" --trim :100 --gap 20 --rate 50 --units mm --axes camera \
        "$tmp/vp.npy" --steps 2 --out "$tmp/vp.csv" --quiet >"$tmp/vlog" 2>&1
    rc=$?
    nb=$(rows "$tmp/bow.csv" | wc -l)
    check "npy clip (mm, camera axes) composes" \
        "[[ $rc == 0 ]] && grep -q '^layout 100,20,$nb\$' $tmp/vlog"
    refuse "NaN in an npy clip" "clip 1" "$walk" --rate 50 --axes camera "$tmp/vpnan.npy"
    refuse "npy without a rate" "--rate" "$walk" "$tmp/vp.npy"
else
    skip_case "npy clip" "numpy is absent (Debian package python3-numpy)"
fi

# Seam quality with the bundled model, on validation clips of five different actions.
src=$(cd "$(dirname "$0")/../.." && pwd)
model=${MDC_MODEL:-$src/models/default.safetensors}
if [[ -f $model ]]; then
    v=(
        "$d2/dataset-2_wave-right-hand_normal_009.bvh"
        "$d1/dataset-1_walk_active_001.bvh"
        "$d1/dataset-1_bye_angry_001.bvh"
        "$d1/dataset-1_walk-left_proud_001.bvh"
        "$d1/dataset-1_byebye_old_001.bvh"
    )
    mdc compose --model "$model" "${v[0]}" --gap 60 "${v[1]}" --gap 90 "${v[2]}" --gap 45 \
        "${v[3]}" --gap 90 "${v[4]}" --seed 1 --out "$tmp/q.bvh" --quiet >"$tmp/qlog" 2>&1
    rc=$?
    cat "$tmp/qlog"
    p95=$(sed -n 's/.*p95 of the acceleration change \([0-9.]*\).*/\1/p' "$tmp/qlog")
    worst=$(sed -n 's/.*worst seam jumps .* acc \([0-9.]*\) m\/s^2.*/\1/p' "$tmp/qlog")
    check "bundled model composes 5 clips" "[[ $rc == 0 && -n $p95 && -n $worst ]]"
    check "every seam's acceleration jump (${worst:-?}) <= p95 inside the clips (${p95:-?})" \
        "[[ -n '$worst' && -n '$p95' ]] && awk -v w='$worst' -v p='$p95' 'BEGIN { exit !(w + 0 <= p + 0) }'"
else
    skip_case "seam quality" "$model is absent"
fi
skip_summary
echo "$fail failed"
[[ $fail == 0 ]]
