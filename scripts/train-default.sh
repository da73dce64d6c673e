#!/usr/bin/env bash
# The next bundled model: the default config trained in C on all of ../shared/data with the
# stratified validation split (core/dataset.h), sized to finish within 150 minutes on the
# 2-core development machine when nothing else runs (docs/RESULTS.md, "Next model").
#   scripts/train-default.sh [RUN]            default runs/next; run it again to resume
# Environment: MDC_TRAIN_STEPS (total steps), MDC_TRAIN_SEGMENT (steps between kept
# snapshots), MDC_TRAIN_THREADS (2), MDC_BUILD_DIR, MDC_SHARED_DIR.
#
# The run is a chain of `mdc train` calls, each continuing the last with --resume up to the
# next multiple of the segment; a resumed run restores the weights, Adam, the EMA and both
# generators, so the chain is the one run its first command describes (models/MODEL_CARD.md).
# After each segment the EMA weights are kept as RUN/snap/model-STEP.safetensors for
# scripts/select-checkpoint.sh, which picks one on the validation split only. Within a
# segment a checkpoint is written every 500 steps (about 2 minutes) and on SIGINT/SIGTERM, so
# an interrupted run loses at most that; starting this script again resumes it.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
data=${MDC_SHARED_DIR:-../shared}/data
run=${1:-runs/next}
threads=${MDC_TRAIN_THREADS:-2}
# Sizing (docs/RESULTS.md, "Next model"): the default config trained at 250-350 samples/s at
# batch 64 on 2 threads of this machine when it was otherwise idle (models/MODEL_CARD.md);
# 26,000 steps are 111 minutes at 250 samples/s and still 150 at 185, a 26% margin for the
# data load (10 s), a validation pass every 500 steps and a checkpoint every 500. Before it
# starts, the script times 10 training steps (`mdc train --bench`, about 10 s) and prints the
# end time that rate gives: if the machine is busy, wait or lower MDC_TRAIN_STEPS. (On
# 2026-12-21, with other sessions running, `mdc train --bench --config default --batch 64
# --threads 2 --steps 250` gave 122 samples/s on average and 371 on its fastest step.)
steps=${MDC_TRAIN_STEPS:-26000}
segment=${MDC_TRAIN_SEGMENT:-2000}
rate=$("$mdc" train --bench --config default --batch 64 --threads "$threads" --steps 10 |
    awk '/^samples_per_s/ {printf "%d", $2}')
# An epoch is fixed at 100 steps so the milestones read as hundreds of steps: the rate
# halves at 62%, 78% and 89% of the run, the shape of the bundled model's schedule
# (11, 14 and 16 of 17.7 epochs).
m1=$((steps * 62 / 10000)) m2=$((steps * 78 / 10000)) m3=$((steps * 89 / 10000))
args=(--data "$data/cmu/train" --data "$data/bandai" --batch 64 --threads "$threads"
    --epoch-steps 100 --milestones "$m1,$m2,$m3" --gamma 0.5 --ckpt-every 500
    --log-every 50 --val-every 500 --split-scheme stratified)
mkdir -p "$run/snap"
now=$(date +%s)
done_steps=0
if [[ -f $run/log.csv ]]; then
    done_steps=$(tail -1 "$run/log.csv" | cut -d, -f1)
    [[ $done_steps =~ ^[0-9]+$ ]] || done_steps=0
fi
left=$(((steps - done_steps) * 64 / (rate > 0 ? rate : 1) + 60))
echo "train-default: $steps steps at batch 64 in $run (from step $done_steps), milestones" \
    "$m1,$m2,$m3 (x100 steps); $rate samples/s now: $((left / 60)) min, ends about" \
    "$(date -u -d "@$((now + left))" +%H:%M) UTC"
((left > 150 * 60)) && echo "train-default: that is over 150 minutes: the machine is busy" >&2
for ((target = segment; ; target += segment)); do
    ((target > steps)) && target=$steps
    if [[ -f $run/snap/model-$target.safetensors ]]; then
        ((target == steps)) && break
        continue
    fi
    if [[ -f $run/ckpt.safetensors ]]; then
        "$mdc" train --resume "$run" "${args[@]}" --steps "$target"
    else
        "$mdc" train --config default --out "$run" "${args[@]}" --steps "$target" --seed 0
    fi
    # mdc train exits 0 when a signal stops it (checkpoint written): keep a snapshot only
    # for a segment that reached its step, and stop the chain otherwise.
    reached=$(tail -1 "$run/log.csv" | cut -d, -f1)
    if [[ $reached != "$target" ]]; then
        echo "train-default: stopped at step $reached of $target; run the script again to resume" >&2
        exit 1
    fi
    cp "$run/model.safetensors" "$run/snap/model-$target.safetensors"
    echo "train-default: step $target of $steps at $(date -u +%H:%M) UTC; snapshot kept"
    ((target == steps)) && break
done
echo "train-default: done; choose a snapshot with scripts/select-checkpoint.sh $run"
