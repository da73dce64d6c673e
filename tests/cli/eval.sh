#!/usr/bin/env bash
# mdc eval end to end on real clips with untrained models: the JSON objects (one per method,
# the fields, the layout), the table, the linear baseline's figures recomputed independently
# in Python from `mdc convert`'s frames, untrained model == zero model bit for bit, the
# paper's 20/90/15 layout on the default config, chained long gaps, seeds, and error paths.
set -u
data=${MDC_SHARED_DIR:-../shared}/data
dir=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
a=$dir/dataset-1_walk_normal_001.bvh
b=$dir/dataset-1_bow_normal_001.bvh
if [[ ! -f $a || ! -f $b ]]; then
    echo "SKIP: $data is absent (needs the Bandai clips)"
    exit 77
fi
py=/usr/bin/python3
[[ -x $py ]] || py=python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
total=0
check() {
    total=$((total + 1))
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi
}

mdc init --config tiny --seed 3 --out "$tmp/tiny.safetensors" >/dev/null
mdc init --config default --seed 3 --out "$tmp/default.safetensors" >/dev/null

# Tiny model (16-frame window, his 4 + gap 9 + fut 3), both clips, a few windows, JSON.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 3 --steps 4 --windows 6 --seed 5 --json --quiet >"$tmp/j1" 2>"$tmp/e1"
rc=$?
check "tiny eval --json exits 0" "[[ $rc == 0 ]]"
$py - "$tmp/j1" >"$tmp/c1" 2>&1 <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
names = [r["method"] for r in rows]
assert len(rows) == 4, names
assert names[0] == "linear interpolation" and names[1].startswith("zero model"), names
assert names[2].startswith("model ") and names[3] == "ground truth", names
keys = ["apd", "ade", "fde", "mmade", "mmfde", "pelvis_ade", "pelvis_fde", "bone_error_m",
        "foot_skate_ratio", "peak_jerk", "auj", "seam_pos_m", "seam_vel_ms", "seam_acc_ms2",
        "seam_acc_over_p95", "real_acc_change_p95", "windows", "samples", "his", "gap", "fut",
        "floor_below_transitions", "floor_below_frames", "floor_depth_mean_m", "floor_depth_max_m"]
for r in rows:
    for k in keys:
        assert k in r, (r["method"], k)
    assert (r["his"], r["gap"], r["fut"], r["windows"]) == (4, 9, 3, 6), r
lin, zero, model, gt = rows
assert lin["apd"] == 0 and lin["samples"] == 1 and lin["ade"] > 0, lin
assert zero["samples"] == 3 and zero["apd"] > 0, zero
assert gt["ade"] == 0 and gt["fde"] == 0 and gt["auj"] == 0, gt
assert gt["bone_error_m"] < 1e-3, gt
# The floor is the clip's lowest ankle: the real frames never go under it.
assert gt["floor_depth_max_m"] == 0 and gt["floor_below_frames"] == 0, gt
# An untrained model outputs eps = 0 exactly: it is the zero model, figure for figure.
for k in keys:
    assert zero[k] == model[k], (k, zero[k], model[k])
assert 0 < gt["real_acc_change_p95"] < 1000, gt
print("fields, layout and relations hold")
EOF
check "JSON: 4 methods, fields, relations, untrained == zero model" "grep -q 'relations hold' $tmp/c1 || { cat $tmp/c1; false; }"

# Same seed, same figures (wall times aside).
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 3 --steps 4 --windows 6 --seed 5 --json --quiet >"$tmp/j2" 2>/dev/null
check "same seed reproduces the figures" \
    "diff <(sed 's/\"wall_s\": [^}]*//' $tmp/j1) <(sed 's/\"wall_s\": [^}]*//' $tmp/j2) >/dev/null"

# The linear baseline recomputed from the clip's frames (mdc convert at 50 Hz): every window
# of one clip (his 4, gap 9, fut 3, stride 4), K = 1, pose vectors of 16 joints minus the
# pelvis, L2 over 48 values; multimodal sets on the last observed pose, threshold 0.5.
mdc convert --in "$a" --rate 50 --out "$tmp/a.csv" >/dev/null 2>&1
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gap 9 --samples 1 \
    --steps 2 --json --quiet >"$tmp/j3" 2>"$tmp/e3"
rc=$?
check "single-clip eval exits 0" "[[ $rc == 0 ]]"
$py - "$tmp/a.csv" "$tmp/j3" >"$tmp/c3" 2>&1 <<'EOF'
import csv, json, math, sys
rows = [r for r in csv.reader(open(sys.argv[1])) if r and not r[0].startswith("#")]
frames = [[float(v) for v in r[2:]] for r in rows[1:]]
P = [[f[3 * j:3 * j + 3] for j in range(17)] for f in frames]
his, gap, fut = 4, 9, 3
L = his + gap + fut
starts = list(range(0, len(P) - L + 1, his))
def vec(p):
    return [p[j][a] - p[0][a] for j in range(1, 17) for a in range(3)]
def dist(u, v):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(u, v)))
keys, futs, preds = [], [], []
for s in starts:
    keys.append(vec(P[s + his - 1]))
    futs.append([vec(P[s + t]) for t in range(his, his + gap)])
    a, b = P[s + his - 1], P[s + his + gap]
    pr = []
    for t in range(his, his + gap):
        u = (t - (his - 1)) / (gap + 1)
        pr.append(vec([[a[j][x] + u * (b[j][x] - a[j][x]) for x in range(3)] for j in range(17)]))
    preds.append(pr)
n = len(starts)
ade = sum(sum(dist(p, g) for p, g in zip(preds[i], futs[i])) / gap for i in range(n)) / n
fde = sum(dist(preds[i][-1], futs[i][-1]) for i in range(n)) / n
mmade = 0
for i in range(n):
    m = [j for j in range(n) if j == i or dist(keys[i], keys[j]) < 0.5]
    mmade += sum(sum(dist(p, g) for p, g in zip(preds[i], futs[j])) / gap for j in m) / len(m)
mmade /= n
lin = json.loads(open(sys.argv[2]).readline())
print("windows", n, lin["windows"])
print("ADE %.6g vs %.6g, FDE %.6g vs %.6g, MMADE %.6g vs %.6g" % (
    ade, lin["ade"], fde, lin["fde"], mmade, lin["mmade"]))
assert lin["windows"] == n
for ours, ref in ((lin["ade"], ade), (lin["fde"], fde), (lin["mmade"], mmade)):
    assert abs(ours - ref) <= 1e-4 * ref + 1e-6, (ours, ref)
print("linear baseline matches")
EOF
cat "$tmp/c3"
check "linear ADE/FDE/MMADE match a Python recomputation (1e-4)" "grep -q 'baseline matches' $tmp/c3"

# The table form.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 2 --steps 2 --windows 3 --quiet >"$tmp/t" 2>&1
rc=$?
check "table: exits 0 with the three tables and 4 rows" "[[ $rc == 0 ]] && grep -q 'MMADE' $tmp/t && \
    grep -q 'skate%' $tmp/t && grep -q 'below_tr%' $tmp/t && \
    [[ \$(grep -c '^linear interpolation' $tmp/t) == 3 ]] && \
    grep -q '^ground truth' $tmp/t && grep -q '95th percentile' $tmp/t"

# The paper's layout on the default config (51 features): 20 + 90 + 15.
mdc eval --model "$tmp/default.safetensors" --data "$a" --data "$b" --split all --samples 2 \
    --steps 2 --windows 2 --json --quiet >"$tmp/j4" 2>"$tmp/e4"
rc=$?
check "default config: 20/90/15 layout, 2 windows" "[[ $rc == 0 ]] && \
    head -1 $tmp/j4 | grep -q '\"windows\": 2, \"samples\": 1, \"his\": 20, \"gap\": 90, \"fut\": 15'"

# Long gaps chain windows (tiny: 9 generated frames per window, 40 -> 5 stages).
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 40 \
    --samples 1 --steps 2 --windows 2 --json --quiet >"$tmp/j5" 2>"$tmp/e5"
rc=$?
check "chained gap of 40 frames" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/j5) == 4 ]] && \
    grep -q '\"gap\": 40' $tmp/j5"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gap 1 --samples 2 \
    --steps 2 --windows 2 --json --quiet >"$tmp/j6" 2>/dev/null
rc=$?
check "gap of 1 frame" "[[ $rc == 0 ]] && grep -q '\"gap\": 1,' $tmp/j6"

# A gap sweep: one evaluation per gap and a summary; a gap no clip fits is skipped.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all \
    --gaps 5,20,3000 --samples 1 --steps 2 --windows 2 --quiet >"$tmp/s" 2>"$tmp/se"
rc=$?
check "sweep: 2 gaps evaluated, 3000 skipped, summary table" "[[ $rc == 0 ]] && \
    grep -q '^gap sweep' $tmp/s && [[ \$(grep -cE '^ +(5|20) +2 ' $tmp/s) == 8 ]] && \
    grep -q '1 of 3 gaps had no window' $tmp/se"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gaps 5,20 --samples 1 \
    --steps 2 --windows 2 --json --quiet >"$tmp/sj" 2>/dev/null
rc=$?
check "sweep --json: 8 objects" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/sj) == 8 ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gaps 2999,3000 2>/dev/null
rc=$?
check "sweep where no gap fits: exit 1" "[[ $rc == 1 ]]"

# Errors.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --gap 0 2>"$tmp/err"
rc=$?
check "gap 0: exit 2" "[[ $rc == 2 ]] && grep -q 'out of range' $tmp/err"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --gap 3001 2>"$tmp/err"
rc=$?
check "gap above the limit: exit 2" "[[ $rc == 2 ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split test 2>"$tmp/err"
rc=$?
check "bad split: exit 2" "[[ $rc == 2 ]] && grep -q 'expected val, train or all' $tmp/err"
mdc eval --model "$tmp/tiny.safetensors" 2>"$tmp/err"
rc=$?
check "no data: exit 2" "[[ $rc == 2 ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$tmp/none.bvh" 2>"$tmp/err"
rc=$?
check "missing data: exit 1 naming it" "[[ $rc == 1 ]] && grep -q none.bvh $tmp/err"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gap 3000 2>"$tmp/err"
rc=$?
check "clips too short for the gap: exit 1 with the longest clip" \
    "[[ $rc == 1 ]] && grep -q 'no clip' $tmp/err && grep -q 'frames at 50 Hz' $tmp/err"

echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
