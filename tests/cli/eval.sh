#!/usr/bin/env bash
# mdc eval end to end on real clips with untrained models: the JSON objects (one per method,
# the fields, the layout), the table, the linear baseline's figures recomputed independently
# in Python from `mdc convert`'s frames, untrained model == zero model bit for bit, the
# paper's 20/90/15 layout on the default config, chained long gaps, seeds, the motion-matching
# row, --no-zero/--no-mmatch, the CSV files, --list, the split scheme read from the model file
# (and written by mdc train), the same clips across a sweep, and error paths.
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
assert len(rows) == 5, names
assert names[0] == "linear interpolation" and names[1] == "motion matching", names
assert names[2].startswith("zero model"), names
assert names[3].startswith("model ") and names[4] == "ground truth", names
keys = ["apd", "ade", "fde", "mmade", "mmfde", "pelvis_ade", "pelvis_fde", "bone_error_m",
        "foot_skate_ratio", "peak_jerk", "auj", "seam_pos_m", "seam_vel_ms", "seam_acc_ms2",
        "seam_acc_over_p95", "real_acc_change_p95", "windows", "samples", "his", "gap", "fut",
        "floor_below_transitions", "floor_below_frames", "floor_depth_mean_m", "floor_depth_max_m",
        "mpjpe_m", "global_mpjpe_m", "float_frames", "lift_mean_m", "angle_out_frames",
        "angle_excess_mean_deg", "angle_excess_max_deg", "knee_back_max_deg", "elbow_min_deg",
        "speed_ratio_mean", "speed_ratio_max", "speed_over_1.25", "split_scheme"]
for r in rows:
    for k in keys:
        assert k in r, (r["method"], k)
    assert (r["his"], r["gap"], r["fut"], r["windows"]) == (4, 9, 3, 6), r
    assert r["split_scheme"] == "hash", r  # a model file without train.split
lin, mm, zero, model, gt = rows
assert lin["apd"] == 0 and lin["samples"] == 1 and lin["ade"] > 0, lin
assert mm["apd"] == 0 and mm["samples"] == 1 and 0 < mm["ade"] < 1, mm
assert gt["mpjpe_m"] == 0 and gt["global_mpjpe_m"] == 0 and lin["mpjpe_m"] > 0, gt
# per frame, the mean of 16 joint distances lies between the 48-d L2 norm / 16 and / 4
for r in (lin, mm, zero):
    assert r["ade"] / 16 - 1e-9 <= r["mpjpe_m"] <= r["ade"] / 4 + 1e-9, r
# A clip's own frames never pass its own top speed.
assert gt["speed_ratio_max"] <= 1 + 1e-9 and gt["speed_over_1.25"] == 0, gt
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
check "JSON: 5 methods, fields, relations, untrained == zero model" "grep -q 'relations hold' $tmp/c1 || { cat $tmp/c1; false; }"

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
check "table: exits 0 with the four tables and 5 rows" "[[ $rc == 0 ]] && grep -q 'MMADE' $tmp/t && \
    grep -q 'skate%' $tmp/t && grep -q 'below_tr%' $tmp/t && grep -q 'MPJPE_mm' $tmp/t && \
    grep -q '^poses and speed' $tmp/t && grep -q 'float%' $tmp/t && \
    [[ \$(grep -c '^linear interpolation' $tmp/t) == 4 ]] && \
    [[ \$(grep -c '^motion matching' $tmp/t) == 4 ]] && \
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
check "chained gap of 40 frames" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/j5) == 5 ]] && \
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
    grep -q '^gap sweep' $tmp/s && [[ \$(grep -cE '^ +(5|20) +2 ' $tmp/s) == 10 ]] && \
    grep -q '1 of 3 gaps had no window' $tmp/se && grep -q '^clips that fit each gap' $tmp/s"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gaps 5,20 --samples 1 \
    --steps 2 --windows 2 --json --quiet >"$tmp/sj" 2>/dev/null
rc=$?
check "sweep --json: 10 objects" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/sj) == 10 ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gaps 2999,3000 2>"$tmp/err"
rc=$?
check "sweep where no gap fits: exit 2 naming the longest gap that would" \
    "[[ $rc == 2 ]] && grep -q 'pass a gap up to' $tmp/err"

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
mkdir "$tmp/csvdir"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gap 3000 \
    --csv "$tmp/csvdir/r" 2>"$tmp/err"
rc=$?
check "clips too short for the gap: exit 2 with the longest clip, no CSV written" \
    "[[ $rc == 2 ]] && grep -q 'no clip' $tmp/err && grep -q 'frames at 50 Hz' $tmp/err && \
     [[ -z \$(ls -A $tmp/csvdir) ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split all --gap 9 \
    --csv "$tmp/nowhere/r" 2>"$tmp/err"
rc=$?
check "--csv in a missing folder: exit 2 naming it, nothing written" \
    "[[ $rc == 2 ]] && grep -q 'nowhere does not exist' $tmp/err && [[ ! -e $tmp/nowhere ]]"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --split-scheme random 2>"$tmp/err"
rc=$?
check "unknown split scheme: exit 2 naming the choices" \
    "[[ $rc == 2 ]] && grep -q 'expected stratified or hash' $tmp/err"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --mm-stride 0 2>"$tmp/err"
rc=$?
check "--mm-stride 0: exit 2" "[[ $rc == 2 ]] && grep -q 'mm-stride' $tmp/err"

# --no-zero and --no-mmatch leave their rows out.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 1 --steps 2 --windows 3 --json --quiet --no-zero >"$tmp/nz" 2>/dev/null
rc=$?
check "--no-zero: 4 objects, no zero model" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/nz) == 4 ]] && \
    ! grep -q 'zero model' $tmp/nz"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 1 --steps 2 --windows 3 --json --quiet --no-zero --no-mmatch >"$tmp/nm" 2>/dev/null
rc=$?
check "--no-zero --no-mmatch: 3 objects" "[[ $rc == 0 ]] && [[ \$(wc -l <$tmp/nm) == 3 ]] && \
    ! grep -q 'motion matching' $tmp/nm"

# CSV per window and per clip, and a sweep over the same clips: with --windows 3 and three
# clips, gaps 5 and 20 score one window of each clip.
c=$dir/dataset-1_run_normal_001.bvh
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --data "$c" --split all \
    --gaps 5,20 --samples 2 --steps 2 --windows 3 --csv "$tmp/csvdir/r" \
    --json >"$tmp/cj" 2>"$tmp/ce"
rc=$?
check "--csv sweep exits 0" "[[ $rc == 0 ]] || { cat $tmp/ce; false; }"
$py - "$tmp/csvdir/r.windows.csv" "$tmp/csvdir/r.clips.csv" "$tmp/cj" >"$tmp/cc" 2>&1 <<'EOF'
import csv, json, sys
win = list(csv.DictReader(open(sys.argv[1])))
clips = list(csv.DictReader(open(sys.argv[2])))
js = [json.loads(l) for l in open(sys.argv[3])]
methods = sorted({r["method"] for r in win})
assert len(methods) == 5, methods
for gap in ("5", "20"):
    rows = [r for r in win if r["gap"] == gap]
    assert len(rows) == 5 * 3, (gap, len(rows))
    # one window of each of the three clips
    assert len({r["clip"] for r in rows if r["method"] == "linear interpolation"}) == 3, rows
    for m in methods:
        rs = [r for r in rows if r["method"] == m]
        j = [o for o in js if o["gap"] == int(gap) and o["method"] == m][0]
        ade = sum(float(r["ade_m"]) for r in rs) / len(rs)
        assert abs(ade - j["ade"]) <= 1e-5 * max(1, j["ade"]), (m, gap, ade, j["ade"])
        sk = sum(float(r["skate"]) for r in rs) / len(rs)
        assert abs(sk - j["foot_skate_ratio"]) <= 1e-5, (m, gap, sk, j["foot_skate_ratio"])
    crs = [r for r in clips if r["gap"] == gap]
    assert len(crs) == 5 * 3 and all(r["windows"] == "1" for r in crs), crs
assert {r["group"] for r in win} == {"bandai1:walk", "bandai1:bow", "bandai1:run"}, win[0]
print("csv rows match the JSON means")
EOF
check "CSV: a row per window and method, means equal the JSON, same clips at both gaps" \
    "grep -q 'match the JSON' $tmp/cc || { cat $tmp/cc; false; }"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --data "$c" --split all \
    --gap 5 --samples 1 --steps 2 --windows 3 --by-action --quiet >"$tmp/ba" 2>&1
check "--by-action: a block per action" "[[ \$(grep -c '^bandai1:' $tmp/ba) == 15 ]] && \
    grep -q '^per action' $tmp/ba"

# Motion matching's frames get the model's foot solve unless --no-foot-fix: the row changes.
for ff in on off; do
    mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --data "$c" --split all \
        --gap 9 --samples 1 --steps 2 --windows 6 --no-zero --json --quiet \
        $([[ $ff == off ]] && echo --no-foot-fix) 2>/dev/null | grep '"motion matching"' \
        >"$tmp/mm_$ff"
done
check "motion matching takes the foot solve (--no-foot-fix changes its row)" \
    "[[ -s $tmp/mm_on && -s $tmp/mm_off ]] && ! cmp -s $tmp/mm_on $tmp/mm_off"

# Pose limits (core/poselimits.h) are on by default, as in mdc complete: the untrained model's
# knees bend backwards and its elbows fold only with --no-limits (at temperature 1: from the
# default 0.8's smaller start its elbows stay open, so there would be nothing to limit).
for lim in on off; do
    mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --data "$c" --split all \
        --gap 9 --samples 1 --steps 2 --windows 6 --no-zero --json --quiet --temperature 1 \
        $([[ $lim == off ]] && echo --no-limits) 2>/dev/null | grep '"model ' >"$tmp/lim_$lim"
done
$py - "$tmp/lim_on" "$tmp/lim_off" >"$tmp/lim" 2>&1 <<'EOF'
import json, sys
on, off = (json.loads(open(p).readline()) for p in sys.argv[1:])
print("knee_back %.1f -> %.1f, elbow_min %.1f -> %.1f" % (off["knee_back_max_deg"],
      on["knee_back_max_deg"], off["elbow_min_deg"], on["elbow_min_deg"]))
assert off["knee_back_max_deg"] > 10 and on["knee_back_max_deg"] < 1e-6, (on, off)
assert on["elbow_min_deg"] >= 36 - 1e-3 > off["elbow_min_deg"], (on, off)
print("limits hold")
EOF
check "pose limits on by default, --no-limits turns them off" \
    "grep -q 'limits hold' $tmp/lim || { cat $tmp/lim; false; }"

# --list: split, stratum, name, key, frames, the gaps each clip fits; a count per stratum.
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --data "$c" --list \
    --split all --gaps 9,3000 --split-scheme stratified >"$tmp/l" 2>"$tmp/le"
rc=$?
check "--list: clips with the gaps they fit, strata" "[[ $rc == 0 ]] && \
    [[ \$(grep -cP '\tdataset-1_\w+_normal_001\t.*\t9$' $tmp/l) == 3 ]] && \
    grep -q '^# strata' $tmp/l && grep -q 'split scheme stratified' $tmp/le"

# mdc train writes its split into the model file; mdc eval then uses it.
mdc train --config tiny --data "$a" --data "$b" --out "$tmp/run" --steps 2 --batch 4 \
    --log-every 1 --val-every 0 --ckpt-every 2 >/dev/null 2>"$tmp/te"
rc=$?
$py - "$tmp/run/model.safetensors" "$tmp/run/ckpt.safetensors" >"$tmp/tm" 2>&1 <<'EOF'
import json, struct, sys
for p in sys.argv[1:]:
    f = open(p, "rb")
    n = struct.unpack("<Q", f.read(8))[0]
    meta = json.loads(f.read(n))["__metadata__"]
    assert meta.get("train.split") == "stratified" and meta.get("train.val_fraction") == "0.1", meta
print("split recorded")
EOF
check "mdc train records train.split in the model and the checkpoint" \
    "[[ $rc == 0 ]] && grep -q 'split recorded' $tmp/tm && grep -q 'stratified split' $tmp/te || \
     { cat $tmp/te $tmp/tm; false; }"
mdc eval --model "$tmp/run/model.safetensors" --data "$a" --data "$b" --split all --gap 9 \
    --samples 1 --steps 2 --windows 2 --no-zero --json >/dev/null 2>"$tmp/se2"
rc=$?
check "eval reads the scheme from the model file" "[[ $rc == 0 ]] && \
    grep -q \"split scheme stratified (the model file's train.split)\" $tmp/se2"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --list 2>&1 >/dev/null | \
    grep -q 'split scheme hash (the model file has no train.split'
check "a model without train.split: the hash split" "[[ ${PIPESTATUS[1]} == 0 ]]"
mdc train --resume "$tmp/run" --data "$a" --data "$b" --steps 3 --split-scheme hash \
    >/dev/null 2>"$tmp/re"
rc=$?
check "--resume with another split scheme: exit 2" "[[ $rc == 2 ]] && grep -q \"split 'stratified'\" $tmp/re"

echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
