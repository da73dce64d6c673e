#!/usr/bin/env bash
# Picks the model of a training run (scripts/train-default.sh) on the validation split only:
# every kept snapshot RUN/snap/model-STEP.safetensors is scored with `mdc eval` at
# 20 + 90 + 15 frames, one sample, on the same validation windows (the split each file
# records, train.split), and the snapshot with the lowest ADE among those whose foot skating
# is within 5 points of the ground truth's is copied to RUN/best.safetensors (the lowest ADE
# overall when none is). The training split is never scored, so the choice does not look at
# clips the model learnt from, and no test set is touched: the docs' tables are re-run on
# the chosen file afterwards (scripts/eval-results.sh RUN/best.safetensors).
#   scripts/select-checkpoint.sh [RUN]       default runs/next
# Environment: MDC_SELECT_WINDOWS (96), MDC_SELECT_STEPS (DDIM steps, 100), MDC_BUILD_DIR,
# MDC_SHARED_DIR. About 30 s per snapshot on 2 threads.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
data=${MDC_SHARED_DIR:-../shared}/data
run=${1:-runs/next}
windows=${MDC_SELECT_WINDOWS:-96}
steps=${MDC_SELECT_STEPS:-100}
shopt -s nullglob
snaps=("$run"/snap/model-*.safetensors)
if ((${#snaps[@]} == 0)); then
    echo "select-checkpoint: no snapshot in $run/snap (run scripts/train-default.sh $run)" >&2
    exit 2
fi
table=$run/select.tsv
printf 'step\tade\tmmade\tskate\tgt_skate\tbelow_frames\tspeed_over\n' >"$table"
for f in "${snaps[@]}"; do
    step=${f##*/model-}
    step=${step%.safetensors}
    "$mdc" eval --model "$f" --data "$data/cmu/train" --data "$data/bandai" --split val \
        --his 20 --gap 90 --fut 15 --samples 1 --windows "$windows" --steps "$steps" \
        --no-zero --no-mmatch --json --quiet 2>/dev/null |
        python3 -c '
import json, sys
rows = [json.loads(l) for l in sys.stdin]
m = [r for r in rows if r["method"].startswith("model ")][0]
g = [r for r in rows if r["method"] == "ground truth"][0]
print("%s\t%.5f\t%.5f\t%.4f\t%.4f\t%.4f\t%.4f" % (sys.argv[1], m["ade"], m["mmade"],
      m["foot_skate_ratio"], g["foot_skate_ratio"], m["floor_below_frames"], m["speed_over_1.25"]))
' "$step" >>"$table"
    tail -1 "$table"
done
best=$(python3 - "$table" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
ok = [r for r in rows if float(r["skate"]) <= float(r["gt_skate"]) + 0.05] or rows
print(min(ok, key=lambda r: float(r["ade"]))["step"])
EOF
)
cp "$run/snap/model-$best.safetensors" "$run/best.safetensors"
echo "select-checkpoint: step $best -> $run/best.safetensors (table: $table)"
