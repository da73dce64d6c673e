#!/usr/bin/env bash
# Installs dependencies, builds, and runs the main job.
#
# Starts mdcd with the bundled model (models/default.safetensors) on 127.0.0.1:${MDC_PORT:-8080}
# in the foreground (Ctrl-C drains and stops it); extra arguments go to mdcd. Should the model
# file be missing (a checkout without it), it prints the paper configuration
# (`mdc info --config paper`) and runs a completion demo between two real clips from
# ../shared/data with an untrained model.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
mdcd=$build/server/mdcd

if [[ -f models/default.safetensors && -x $mdcd ]]; then
    exec "$mdcd" --model models/default.safetensors --listen 127.0.0.1 --port "${MDC_PORT:-8080}" "$@"
fi

"$mdc" info --config paper
"$mdc" info --config humanmac
out=${MDC_OUT_DIR:-out}
mkdir -p "$out"
"$mdc" init --config paper --seed 1 --out "$out/untrained-paper.safetensors"
data=${MDC_SHARED_DIR:-../shared}/data
a=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh
b=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_normal_001.bvh
if [[ -f $a && -f $b ]]; then
    "$mdc" complete --model "$out/untrained-paper.safetensors" --from "$a" --to "$b" --gap 90 \
        --steps 100 --out "$out/demo-walk-to-bow.bvh"
    "$mdc" convert --in "$out/demo-walk-to-bow.bvh" --out "$out/demo-walk-to-bow.json"
    echo "demo written to $out/ (untrained model: the pipeline runs end to end; quality comes with the trained model)"
else
    echo "run: ../shared/data is absent; skipping the completion demo"
fi
