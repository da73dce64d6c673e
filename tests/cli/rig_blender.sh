#!/usr/bin/env bash
# Blender round trip of rig outputs: mdc complete writes a transition on clip A's own rig
# (Bandai, 22 joints; CMU, 38 joints with fingers), Blender's BVH importer reads it, and every
# joint's world position per frame is compared with mdc's own (mdc complete --rig-joints),
# mapped and unmapped joints listed apart. Where A and B share the rig, the 17 points are also
# computed from Blender's own import (its joints and, for the head top, its bone rotations,
# through the rig's table) and checked against the generated motion the solve aimed at: every
# point within 1 cm (docs/RIGS.md). Skipped without blender (Debian: apt-get install blender),
# the shared data or the bundled model.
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

# Blender side of the 17-point check: every bone's head and its rotation from the rest pose
# (a BVH rest pose has every joint unrotated, so that is the joint's world rotation), per frame.
cat >"$tmp/rot.py" <<'PY'
import builtins, json, sys
import bpy
import io_anim_bvh.import_bvh as ib
src, out = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.wm.read_factory_settings(use_empty=True)
# Blender 3.4.1 on Python 3.11: its BVH importer asks for open(..., 'rU') (rig_blender.py)
ib.open = lambda f, m="r", *a, **k: builtins.open(f, m.replace("U", ""), *a, **k)
bpy.ops.import_anim.bvh(filepath=src, global_scale=1.0, frame_start=1, use_fps_scale=False,
                        update_scene_fps=True, rotate_mode='NATIVE', axis_forward='-Z', axis_up='Y')
arm = [o for o in bpy.context.scene.objects if o.type == 'ARMATURE'][0]
sc, mw = bpy.context.scene, arm.matrix_world.to_3x3()
f0, f1 = [int(round(x)) for x in arm.animation_data.action.frame_range]
names, heads, rots = [b.name for b in arm.pose.bones], [], []
for f in range(f0, f1 + 1):
    sc.frame_set(f)
    heads.append([list(arm.matrix_world @ arm.pose.bones[n].head) for n in names])
    rots.append([[list(r) for r in mw @ pb.matrix.to_3x3() @ pb.bone.matrix_local.to_3x3().inverted()
                  @ mw.inverted()] for pb in (arm.pose.bones[n] for n in names)])
json.dump({"names": names, "heads": heads, "rots": rots}, open(out, "w"))
print("blender: rotations of %d bones over %d frames" % (len(names), len(heads)))
PY

# The 17 points from Blender's import (through the table file) against the solve's targets:
# every point within 1 cm. name table
blender_points() {
    local name=$1 table=$2
    blender -b --factory-startup --python "$tmp/rot.py" -- "$tmp/$name.bvh" "$tmp/$name.rot.json" \
        >"$tmp/$name.rlog" 2>&1
    python3 - "$tmp/$name.rot.json" "$tmp/$name.json" "$table" >"$tmp/$name.pts" <<'PY'
import json, math, sys
b, m = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
rules, scale = {}, 1.0
for line in open(sys.argv[3]):
    w = line.split("#")[0].split()
    if len(w) >= 2 and w[0] == "scale":
        scale = float(w[1])
    elif len(w) >= 2 and w[0] == "axes":
        assert w[1:4] == ["X", "Y", "Z"], "table axes other than X Y Z"
    elif len(w) >= 3 and w[1] in ("joint", "mean", "lerp", "offset"):
        rules[w[0]] = (w[1], w[2:])
idx = {n: i for i, n in enumerate(b["names"])}
f = lambda p: [p[0], p[2], -p[1]]  # Blender world (Z up) -> the file's axes
names = ("pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder "
         "l_elbow l_wrist r_shoulder r_elbow r_wrist").split()
def point(H, R, n):
    kind, a = rules[n]
    if kind == "joint":
        return f(H[idx[a[0]]])
    if kind == "mean":
        ps = [f(H[idx[j]]) for j in a]
        return [sum(p[c] for p in ps) / len(ps) for c in range(3)]
    if kind == "lerp":
        p, q, t = f(H[idx[a[0]]]), f(H[idx[a[1]]]), float(a[2])
        return [p[c] + t * (q[c] - p[c]) for c in range(3)]
    v = [float(x) for x in a[1:4]]
    vb, r = [v[0], -v[2], v[1]], R[idx[a[0]]]  # the offset in Blender's world axes
    rv = [sum(r[i][k] * vb[k] for k in range(3)) for i in range(3)]
    return [x + y for x, y in zip(f(H[idx[a[0]]]), f(rv))]
err = [[] for _ in names]
for H, R, T in zip(b["heads"], b["rots"], m["target17"]):
    if T is None:
        continue
    for j, n in enumerate(names):
        p = [scale * x for x in point(H, R, n)]
        err[j].append(1000 * math.dist(p, T[j]))
print("Blender's 17 points of the generated frames (%d) against their targets, mean/worst (mm): "
      "%s" % (len(err[0]), ", ".join("%s %.1f/%.1f" % (n, sum(e) / len(e), max(e))
                                     for n, e in zip(names, err))))
print("worst point %.1f mm" % max(max(e) for e in err))
PY
    cat "$tmp/$name.pts"
    local w
    w=$(sed -n 's/^worst point \([0-9.]*\) mm$/\1/p' "$tmp/$name.pts")
    check "$name: one rig, every point within 1 cm in Blender's import (${w:-?} mm)" \
        "[[ -n '$w' ]] && awk -v w='$w' 'BEGIN { exit !(w < 10) }'"
}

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
blender_points bandai "$src/skeletons/bandai.map"
round_trip cmu "$cmu/03/03_01.bvh" "$cmu/13/13_10.bvh"
for p in "03/03_01 03/03_02" "13/13_10 13/13_11"; do
    set -- $p
    [[ -f $cmu/$1.bvh && -f $cmu/$2.bvh ]] || continue
    name=cmu_${1#*/}_${2#*/}
    round_trip "$name" "$cmu/$1.bvh" "$cmu/$2.bvh"
    blender_points "$name" "$src/skeletons/cmu-daz.map"
done
echo "$fail failed"
[[ $fail == 0 ]]
