#!/usr/bin/env bash
# Blender round trip of rig outputs: mdc complete writes a transition on clip A's own rig
# (Bandai, 22 joints; CMU, 38 joints with fingers), Blender's BVH importer reads it, and every
# joint's world position per frame is compared with mdc's own (mdc complete --rig-joints),
# mapped and unmapped joints listed apart. Skipped without blender (Debian: apt-get install
# blender), the shared data or the bundled model.
set -u
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
data=${MDC_SHARED_DIR:-$src/../shared}/data
model=${MDC_MODEL:-$src/models/default.safetensors}
d1=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
cmu=$data/cmu/train
if ! command -v blender >/dev/null 2>&1; then
    echo "SKIP: blender is absent (apt-get install blender)"
    exit 77
fi
if [[ ! -f $d1/dataset-1_walk_normal_001.bvh || ! -f $cmu/03/03_01.bvh || ! -f $model ]]; then
    echo "SKIP: needs ../shared/data (Bandai and CMU clips) and $model"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi; }

round_trip() { # name A B
    local name=$1 a=$2 b=$3
    mdc complete --model "$model" --from "$a" --to "$b" --gap 60 --seed 1 --out "$tmp/$name.bvh" \
        --rig-joints "$tmp/$name.json" --quiet >"$tmp/$name.log" 2>&1
    check "$name: mdc complete on A's rig" "[[ \$? == 0 && -s $tmp/$name.bvh ]]"
    head -n 2 "$tmp/$name.log"
    blender -b --factory-startup --python "$here/rig_blender.py" -- dump "$tmp/$name.bvh" \
        "$tmp/$name.blender.json" >"$tmp/$name.blog" 2>&1
    check "$name: Blender imports it" "grep -q '^blender: ' $tmp/$name.blog"
    grep '^blender: ' "$tmp/$name.blog"
    python3 - "$tmp/$name.blender.json" "$tmp/$name.json" >"$tmp/$name.cmp" <<'PY'
import json, math, sys
b = json.load(open(sys.argv[1])); m = json.load(open(sys.argv[2]))
idx = {n: i for i, n in enumerate(m["joints"])}
worst = {}
for bf, mf in zip(b["frames"], m["positions"]):
    for n, p in zip(b["names"], bf):
        q = mf[idx[n]]
        # Blender world (Z up) -> the file's axes (the importer's axis_forward=-Z, axis_up=Y)
        e = math.dist([p[0], p[2], -p[1]], q) * m["scale"] * 1000
        worst[n] = max(worst.get(n, 0), e)
for kind in (1, 0):
    js = sorted([n for n in b["names"] if m["mapped"][idx[n]] == kind], key=lambda n: -worst[n])
    print("%s joints (%d), worst per joint (mm): %s" % ("mapped" if kind else "unmapped", len(js),
          ", ".join("%s %.4f" % (n, worst[n]) for n in js)))
# For the record: the 17 points of the generated frames (mdc's, which Blender's joints match
# to the figure above) against the positions the solve aimed at.
names = "pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder l_elbow l_wrist r_shoulder r_elbow r_wrist".split()
err = [[] for _ in names]
for P, T in zip(m["points17"], m["target17"]):
    if T is None:
        continue
    for j in range(17):
        err[j].append(1000 * math.dist(P[j], T[j]))
if err[0]:
    print("generated frames (%d), 17 points against their targets, mean/worst (mm): %s" % (
        len(err[0]), ", ".join("%s %.1f/%.1f" % (n, sum(e) / len(e), max(e))
                               for n, e in zip(names, err))))
print("frames %d vs %d; worst %.4f mm" % (len(b["frames"]), len(m["positions"]),
      max(worst.values())))
PY
    cat "$tmp/$name.cmp"
    local worst
    worst=$(sed -n 's/.*worst \([0-9.]*\) mm$/\1/p' "$tmp/$name.cmp")
    check "$name: same frame count in Blender" \
        "grep -q 'frames \([0-9]*\) vs \1;' $tmp/$name.cmp"
    check "$name: every joint within 0.05 mm of mdc's own (${worst:-?} mm)" \
        "[[ -n '$worst' ]] && awk -v w='$worst' 'BEGIN { exit !(w < 0.05) }'"
}
round_trip bandai "$d1/dataset-1_walk_normal_001.bvh" "$d1/dataset-1_bow_normal_001.bvh"
round_trip cmu "$cmu/03/03_01.bvh" "$cmu/13/13_10.bvh"
echo "$fail failed"
[[ $fail == 0 ]]
