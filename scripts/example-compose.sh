#!/usr/bin/env bash
# The README's composition example: five fragments of five different actions from
# ../shared/data (walk, wave, bow, kick, run) become one continuous performance with the
# bundled model. Writes, under ${MDC_OUT_DIR:-out}/compose/:
#   show.bvh        the whole sequence (opens in Blender, MotionBuilder, any BVH viewer)
#   show_imu.csv    accelerometer + gyroscope at the right wrist and left ankle (bmi160 model)
#   show-imu.svg    their plot, every generated junction shaded
#   show-strip.svg  a strip of skeleton frames, generated frames in orange
# With --docs it also copies the two pictures to docs/img/ (what the README shows).
# Expects a build (bash scripts/build.sh) and models/default.safetensors.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
model=${MDC_MODEL:-models/default.safetensors}
data=${MDC_SHARED_DIR:-../shared}/data
d1=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
d2=$data/bandai/Bandai-Namco-Research-Motiondataset-2/data
out=${MDC_OUT_DIR:-out}/compose
[[ -x $mdc ]] || { echo "example-compose: build first (bash scripts/build.sh)" >&2; exit 1; }
[[ -f $model ]] || { echo "example-compose: $model is absent" >&2; exit 1; }
[[ -d $d1 && -d $d2 ]] || { echo "example-compose: $data is absent" >&2; exit 1; }
mkdir -p "$out"

"$mdc" compose --model "$model" --seed 3 \
    "$d2/dataset-2_walk_normal_001.bvh" --trim :4s --gap 50 \
    "$d2/dataset-2_wave-right-hand_normal_001.bvh" --trim 1s:5s --gap 60 \
    "$d1/dataset-1_bow_normal_001.bvh" --gap 60 \
    "$d1/dataset-1_kick_normal_001.bvh" --trim 1s:6s --gap 50 \
    "$d1/dataset-1_run_proud_001.bvh" \
    --sensor r_wrist:bmi160 --sensor l_ankle:bmi160 --plot "$out/show-imu.svg" --out "$out/show.bvh" | tee "$out/log.txt"

# show.bvh is on the first clip's rig (mdc compose's default for BVH); the layout of its parts
# is in show_layout.json beside it, which mdc render reads.
"$mdc" render "$out/show.bvh" --frames 24 --trail \
    --title "mdc compose: walk, wave, bow, kick, run (orange: generated junctions)" \
    --out "$out/show-strip.svg"

if [[ ${1:-} == --docs ]]; then
    mkdir -p docs/img
    cp "$out/show-strip.svg" docs/img/compose-strip.svg
    cp "$out/show-imu.svg" docs/img/compose-imu.svg
    echo "example-compose: pictures copied to docs/img/"
fi
echo "example-compose: outputs in $out/"
