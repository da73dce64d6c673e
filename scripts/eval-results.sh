#!/usr/bin/env bash
# Re-runs every evaluation quoted in docs/RESULTS.md and models/MODEL_CARD.md, writing each
# table to ${MDC_OUT_DIR:-out}/results/NAME.txt. About 25 minutes on the
# 2-core machine. Expects a build (bash scripts/build.sh) and ../shared/data.
#   scripts/eval-results.sh [MODEL]          default models/default.safetensors
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
model=${1:-models/default.safetensors}
data=${MDC_SHARED_DIR:-../shared}/data
out=${MDC_OUT_DIR:-out}/results
mkdir -p "$out"
d=(--data "$data/cmu/train" --data "$data/bandai")
run() { # NAME ARGS...: the table on stdout and in NAME.txt
    local name=$1
    shift
    echo "== $name: mdc eval --model $model ${d[*]} $*" | tee "$out/$name.txt"
    local t0=$SECONDS
    "$mdc" eval --model "$model" "${d[@]}" "$@" --quiet | tee -a "$out/$name.txt"
    echo "== $name: $((SECONDS - t0)) s" | tee -a "$out/$name.txt"
}
# The issue's setting on the whole validation split: best of 10, then a single sample.
run k10 --his 20 --gap 90 --fut 15 --samples 10
run k1 --his 20 --gap 90 --fut 15 --samples 1
# What seam blending and the bone-length fix contribute (the network's raw frames).
run k1_raw --his 20 --gap 90 --fut 15 --samples 1 --no-blend --no-bone-fix
# Gaps from 0.2 s to 5 s on the validation split, then 20 s on every clip long enough (the
# validation clips are all shorter than 20 + 1000 + 15 frames).
run sweep --gaps 10,30,90,250 --samples 1 --windows 96
run gap1000 --gap 1000 --samples 1 --windows 24 --split all
echo "eval-results: tables in $out/"
