#!/usr/bin/env bash
# tests/cli/train.sh - `mdc train`: log and files, exact resume, SIGINT checkpoint, bench.
#
# On the tiny config over two CMU subjects (skipped when ../shared/data is absent):
#  - 40 steps straight vs 20 steps + `--resume` + 20 more: the step,loss columns of log.csv
#    and the final ckpt.safetensors / model.safetensors are byte-identical;
#  - model.safetensors loads with `mdc info --model`;
#  - SIGINT during a long run: exit 0, a checkpoint at a step boundary, resume finishes;
#  - bad usage exits 2 with a message; `--bench` prints samples_per_s.
# First (no shared data needed): scripts/h36m_to_csv.py on a synthetic data_3d_h36m.npz
# (pickled dict, as VideoPose3D writes it), then a 4-step run on the converted S1 / S9+S11.
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=1; fi
}
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

if /usr/bin/python3 -c "import numpy" 2>/dev/null; then
    /usr/bin/python3 - "$tmp/h36m.npz" <<'PY'
import sys
import numpy as np
rng = np.random.default_rng(0)
def clip(n):
    t = np.arange(n)[:, None, None] / 50.0
    p = rng.normal(0, 0.2, (1, 32, 3)) + 0.05 * np.sin(3 * t + np.arange(32)[None, :, None])
    p[..., 2] += 0.9
    return p.astype(np.float32)
d = {"S1": {"Walking": clip(300), "Walking 1": clip(200)}, "S9": {"Eating": clip(250)},
     "S11": {"Sitting": clip(180)}, "S2": {"Junk": clip(50)}}
np.savez_compressed(sys.argv[1], positions_3d=d)
PY
    /usr/bin/python3 "$src/scripts/h36m_to_csv.py" "$tmp/h36m.npz" "$tmp/h36m" >"$tmp/h36m.txt"
    check "h36m converter: exit 0" test $? -eq 0
    check "h36m converter: S1 in train, S9/S11 in val" \
        test -s "$tmp/h36m/train/S1/Walking 1.csv" -a -s "$tmp/h36m/val/S9/Eating.csv" -a -s "$tmp/h36m/val/S11/Sitting.csv"
    check "h36m converter: Z-up -> Y-up (pelvis y ~ 0.9)" \
        awk -F, 'NR == 2 { exit !($4 > 0.5 && $4 < 1.3) }' "$tmp/h36m/train/S1/Walking.csv"
    mdc train --config tiny --data "$tmp/h36m/train" --val-data "$tmp/h36m/val" --out "$tmp/h" \
        --steps 4 --batch 4 --threads 1 --log-every 2 2>"$tmp/h.err"
    check "h36m: mdc train reads the converted clips" grep -q "2 training clips (500 frames" "$tmp/h.err"
else
    skip_case "h36m converter" "no numpy (Debian package python3-numpy)"
fi

shared=${MDC_SHARED_DIR:-$(cd "$(dirname "$0")/../../.." && pwd)/shared}
data=$shared/data/cmu/train
if [[ ! -d $data/07 || ! -d $data/08 ]]; then
    skip_case "training on CMU subjects 07 and 08" "$data/07 and 08 absent (shared data not installed)"
    skip_summary
    exit $fail
fi
common=(--config tiny --data "$data/07" --val-data "$data/08" --batch 8 --threads 2
        --log-every 1 --val-every 10 --ckpt-every 15 --seed 3 --ema-start 10)

mdc train "${common[@]}" --out "$tmp/a" --steps 40 2>"$tmp/a.err"
check "straight run: exit 0" test $? -eq 0
check "progress line has step, loss, samples/s, ETA" \
    grep -qE "^step 40/40  loss [0-9.]+  val [0-9.]+  [0-9.]+ samples/s  lr [0-9.e-]+  ETA" "$tmp/a.err"
check "log.csv header" grep -qx "step,loss,val_loss,lr,samples_per_s,elapsed_s" "$tmp/a/log.csv"
check "log.csv has 40 rows" test "$(tail -n +2 "$tmp/a/log.csv" | wc -l)" -eq 40
mdc info --model "$tmp/a/model.safetensors" >"$tmp/info.txt" 2>&1
check "model.safetensors loads with mdc info" grep -q "mdc.latent *32" "$tmp/info.txt"

mdc train "${common[@]}" --out "$tmp/b" --steps 20 2>"$tmp/b1.err"
check "first half: exit 0" test $? -eq 0
mdc train "${common[@]}" --resume "$tmp/b" --steps 40 2>"$tmp/b2.err"
check "resume: says where it resumed" grep -q "resumed .* at step 20" "$tmp/b2.err"
cut -d, -f1,2 "$tmp/a/log.csv" >"$tmp/a.loss"
cut -d, -f1,2 "$tmp/b/log.csv" >"$tmp/b.loss"
check "resumed losses equal the straight run's" cmp -s "$tmp/a.loss" "$tmp/b.loss"
check "resumed checkpoint is byte-identical" cmp -s "$tmp/a/ckpt.safetensors" "$tmp/b/ckpt.safetensors"
check "resumed model is byte-identical" cmp -s "$tmp/a/model.safetensors" "$tmp/b/model.safetensors"

# SIGINT: checkpoint at the next step boundary, exit 0, then resume to the end
mdc train "${common[@]}" --out "$tmp/c" --steps 1000000 --ckpt-every 1000000 2>"$tmp/c.err" &
pid=$!
for _ in $(seq 100); do
    [[ -s $tmp/c/log.csv ]] && [[ $(wc -l <"$tmp/c/log.csv") -gt 5 ]] && break
    sleep 0.1
done
kill -INT $pid
wait $pid
check "SIGINT: exit 0" test $? -eq 0
check "SIGINT: message" grep -q "stopped by signal at step" "$tmp/c.err"
check "SIGINT: checkpoint written" test -s "$tmp/c/ckpt.safetensors"
stopped=$(grep -o "stopped by signal at step [0-9]*" "$tmp/c.err" | grep -o "[0-9]*$")
mdc train --data "$data/07" --val-data "$data/08" --batch 8 --threads 1 --log-every 1 \
    --resume "$tmp/c" --steps $((stopped + 3)) 2>"$tmp/c2.err"
check "SIGINT: resume continues" grep -q "done: $((stopped + 3)) steps (3 in this run" "$tmp/c2.err"

mdc train --config tiny --out "$tmp/d" 2>"$tmp/d.err"
check "no --data: exit 2" test $? -eq 2
mdc train "${common[@]}" --out "$tmp/a" --steps 1 2>"$tmp/e.err"
check "existing run without --resume: exit 2" test $? -eq 2
check "existing run: message" grep -q "already holds a checkpoint" "$tmp/e.err"
mdc train --bench --config tiny --batch 4 --steps 3 --threads 1 >"$tmp/bench.txt" 2>&1
check "bench: samples_per_s line" grep -qE "^samples_per_s [0-9.]+$" "$tmp/bench.txt"
mdc train --bench --config tiny --set latent=48 --set ffn=96 --batch 4 --steps 1 --threads 1 >"$tmp/set.txt" 2>&1
check "--set resizes the named config" grep -q "config tiny, 94224 params" "$tmp/set.txt"
mdc train --bench --config tiny --set heads=5 --steps 1 >"$tmp/set2.txt" 2>&1
check "--set: invalid config exits 2" test $? -eq 2
check "--set: message names the fields" grep -q "not a multiple of mdc.heads = 5" "$tmp/set2.txt"
skip_summary
exit $fail
