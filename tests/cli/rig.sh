#!/usr/bin/env bash
# mdc complete / compose --rig: the output on a full BVH rig. Clip A's own skeleton by default
# (hierarchy, names, channel orders, frame rate), its clip frames the files' own rows, --rig b,
# --rig FILE (retargeted), --rig none, the rotation-seam report, and the refusals (exit 2,
# nothing written, a message naming the joint or chain and what to pass instead).
set -u
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
data=${MDC_SHARED_DIR:-$src/../shared}/data
model=${MDC_MODEL:-$src/models/default.safetensors}
d1=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
a=$d1/dataset-1_walk_normal_001.bvh
b=$d1/dataset-1_bow_normal_001.bvh
cmu=$data/cmu/train/03/03_01.bvh
if [[ ! -f $a || ! -f $b || ! -f $cmu || ! -f $model ]]; then
    echo "SKIP: needs ../shared/data (Bandai and CMU clips) and $model"
    exit 77
fi
if ! command -v python3 >/dev/null 2>&1; then
    echo "SKIP: python3 is absent (used to compare channel values)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi; }
run() { mdc complete --model "$model" --from "$a" --to "$b" --gap 60 --steps 10 --seed 1 "$@"; }
hier() { sed -n '1,/^MOTION/p' "$1" | grep -E 'ROOT|JOINT|CHANNELS' | sed 's/^[[:space:]]*//'; }

# Default: clip A's rig.
run --out "$tmp/t.bvh" --quiet >"$tmp/log" 2>&1
rc=$?
cat "$tmp/log"
check "default rig output exits 0" "[[ $rc == 0 && -s $tmp/t.bvh ]]"
check "A's hierarchy, names and channel orders" "diff <(hier $a) <(hier $tmp/t.bvh) >/dev/null"
check "A's frame rate (30 Hz)" "grep -q 'Frame Time: 0.0333333' $tmp/t.bvh"
check "report has rotation seams against the clips' p95" \
    "grep -q 'rig seams (rotation, every joint).*own p95' $tmp/log"
layout=$(sed -n 's/^rig layout \([0-9,]*\) .*/\1/p' "$tmp/log")
check "layout sums to the frames (${layout:-?})" \
    "[[ \$(( ${layout//,/+} )) == \$(sed -n 's/^Frames: *//p' $tmp/t.bvh) ]]"
# The clip frames are the files' own rows: A's last rows before the gap, B's first after it.
python3 - "$a" "$b" "$tmp/t.bvh" "$layout" >"$tmp/rows" <<'PY'
import sys
def rows(p):
    t = open(p).read().split("MOTION")[1].split("\n")
    i = next(k for k, l in enumerate(t) if l.startswith("Frame Time"))
    return [[float(x) for x in l.split()] for l in t[i + 1:] if l.strip()]
A, B, T = rows(sys.argv[1]), rows(sys.argv[2]), rows(sys.argv[3])
na, ng, nb = [int(x) for x in sys.argv[4].split(",")]
def same(r, s): return len(r) == len(s) and all(abs(x - y) <= 1e-6 * max(1, abs(y)) for x, y in zip(r, s))
# A's part is a run of consecutive rows of A; find where it starts.
start = next((k for k in range(len(A)) if same(T[0], A[k])), -1)
okA = start >= 0 and all(same(T[i], A[start + i]) for i in range(na))
# B is placed after A (--place align, the default): its root's six channels move, the rest not
okB = all(same(T[na + ng + i][6:], B[i][6:]) for i in range(nb))
print("A rows %s (from row %d), B rows %s" % ("equal" if okA else "differ", start, "equal" if okB else "differ"))
PY
cat "$tmp/rows"
check "clip frames are the files' own rows (B's root placed)" "grep -q 'A rows equal .* B rows equal' $tmp/rows"
# --place none: B's rows as they are, its root too.
run --place none --out "$tmp/tn.bvh" --quiet >"$tmp/nlog" 2>&1
nlayout=$(sed -n 's/^rig layout \([0-9,]*\) .*/\1/p' "$tmp/nlog")
python3 - "$b" "$tmp/tn.bvh" "$nlayout" >"$tmp/nrows" <<'PY'
import sys
def rows(p):
    t = open(p).read().split("MOTION")[1].split("\n")
    i = next(k for k, l in enumerate(t) if l.startswith("Frame Time"))
    return [[float(x) for x in l.split()] for l in t[i + 1:] if l.strip()]
B, T = rows(sys.argv[1]), rows(sys.argv[2])
na, ng, nb = [int(x) for x in sys.argv[3].split(",")]
same = lambda r, s: len(r) == len(s) and all(abs(x - y) <= 1e-6 * max(1, abs(y)) for x, y in zip(r, s))
print("B rows %s" % ("equal" if all(same(T[na + ng + i], B[i]) for i in range(nb)) else "differ"))
PY
check "--place none: B's rows are its file's own, root included" "grep -q 'B rows equal' $tmp/nrows"
start=$(sed -n 's/.*(from row \([0-9]*\)).*/\1/p' "$tmp/rows")
check "the report names those rows (A from row ${start:-?})" \
    "grep -q 'clip 0 = rows $start\.\.' $tmp/log && grep -q 'clip 1 = rows 0\.\.' $tmp/log"

# --rig b, --rig none, --rig FILE (another skeleton: retargeted).
run --rig b --out "$tmp/b.bvh" --quiet >"$tmp/blog" 2>&1
check "--rig b writes B's rig" "[[ \$? == 0 ]] && diff <(hier $b) <(hier $tmp/b.bvh) >/dev/null"
run --rig none --out "$tmp/n.bvh" --quiet >/dev/null 2>&1
check "--rig none writes the 17-joint skeleton" "grep -q '^ROOT pelvis' $tmp/n.bvh"
run --rig "$cmu" --out "$tmp/c.bvh" --quiet >"$tmp/clog" 2>&1
rc=$?
head -n 2 "$tmp/clog"
check "--rig CMU file: its hierarchy at 120 Hz, clips retargeted" \
    "[[ $rc == 0 ]] && diff <(hier $cmu) <(hier $tmp/c.bvh) >/dev/null && grep -q 'Frame Time: 0.00833333' $tmp/c.bvh && grep -q 'clip 0 retargeted' $tmp/clog"
mdc convert --in "$tmp/c.bvh" --out "$tmp/c.json" >/dev/null 2>&1
check "the retargeted output reads back through mdc" "[[ -s $tmp/c.json ]]"

# Refusals: exit 2, nothing written, a message saying what to pass instead.
refuse() { # name expected-text args...
    local name=$1 want=$2
    shift 2
    rm -f "$tmp/x.bvh" "$tmp/x.json"
    "$@" 2>"$tmp/err" >/dev/null
    local rc=$?
    check "$name: exit 2 ($rc), nothing written, says '$want'" \
        "[[ $rc == 2 && ! -e $tmp/x.bvh && ! -e $tmp/x.json ]] && grep -q -- '$want' $tmp/err"
    sed 's/^/        /' "$tmp/err"
}
mdc convert --in "$b" --out "$tmp/b.json" >/dev/null 2>&1
refuse "--rig b when B has no rig" "--rig a" mdc complete --model "$model" --from "$a" \
    --to "$tmp/b.json" --gap 30 --steps 2 --rig b --out "$tmp/x.bvh"
refuse "--rig with a JSON output" "--rig none" run --rig a --out "$tmp/x.json"
refuse "--rig not a BVH" "expected a, b, none" run --rig "$tmp/b.json" --out "$tmp/x.bvh"
# A rig without legs: every leg joint (and what hangs below) removed from the hierarchy.
python3 - "$a" "$tmp/legless.bvh" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
head, motion = text.split("MOTION", 1)
lines, out, skip, depth = head.split("\n"), [], False, 0
for l in lines:
    s = l.strip()
    if not skip and re.match(r"JOINT (UpperLeg|LowerLeg|Foot|Toes)_", s):
        skip, depth = True, 0
        continue
    if skip:
        depth += s.count("{") - s.count("}")
        if depth <= 0 and "}" in s:
            skip = False
        continue
    out.append(l)
# one frame, every channel 0: the rows of the original no longer fit the hierarchy
n = sum(int(m.group(1)) for m in re.finditer(r"CHANNELS (\d+)", "\n".join(out)))
open(sys.argv[2], "w").write("\n".join(out) + "MOTION\nFrames: 1\nFrame Time: 0.0333333\n" + " ".join(["0"] * n) + "\n")
PY
refuse "--rig without legs" "pass" run --rig "$tmp/legless.bvh" --out "$tmp/x.bvh"

# compose --rig a: the composition on clip 1's rig.
mdc compose --model "$model" "$a" --trim :3s "$b" --gap 40 --steps 10 --rig a \
    --out "$tmp/s.bvh" --quiet >"$tmp/slog" 2>&1
rc=$?
layout=$(sed -n 's/^rig layout \([0-9,]*\) .*/\1/p' "$tmp/slog")
check "compose --rig a: A's rig, layout ${layout:-?} sums to the frames" \
    "[[ $rc == 0 && -n '$layout' ]] && diff <(hier $a) <(hier $tmp/s.bvh) >/dev/null && [[ \$(( ${layout//,/+} )) == \$(sed -n 's/^Frames: *//p' $tmp/s.bvh) ]]"

# Positions: the 17 points of the solved frames against the generated motion they were solved
# for (--rig-joints), at the default steps. When A and B share the rig (the Bandai walk -> bow;
# CMU 03_01 -> 03_02 and 13_10 -> 13_11, one subject each) every point is within 1 cm
# (docs/RIGS.md): the torso is one least-squares fit of the rig's torso joints (core/rig.c),
# the limbs' directions are exact. Measured 2026-12-22 with the bundled model: Bandai 2.8 mm,
# CMU 9.9 and 3.7 mm at worst (03_01 -> 03_02 is the least-squares optimum there: the network
# bends the spine off the hip line where the rig can only bend at the abdomen; 21.9 mm with
# one driver fitted at a time). CMU 03_01 -> 13_10 (another subject, B retargeted): every
# point within 1.5 cm (9.2 mm measured; 14.5 mm before the joint fit).
points() { # name A B
    mdc complete --model "$model" --from "$2" --to "$3" --gap 60 --seed 1 --out "$tmp/$1.bvh" \
        --rig-joints "$tmp/$1.json" --quiet >/dev/null 2>&1 || return 1
    python3 - "$tmp/$1.json" <<'PY'
import json, math, sys
m = json.load(open(sys.argv[1]))
names = ("pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder "
         "l_elbow l_wrist r_shoulder r_elbow r_wrist").split()
worst = [0.0] * 17
for P, T in zip(m["points17"], m["target17"]):
    if T is not None:
        for j in range(17):
            worst[j] = max(worst[j], 1000 * math.dist(P[j], T[j]))
print(" ".join("%s=%.1f" % (n, w) for n, w in zip(names, worst)))
PY
}
pb=$(points bandai "$a" "$b")
echo "bandai walk -> bow, worst per point (mm): $pb"
worst_of() { echo "$1" | tr ' ' '\n' | awk -F= -v keep="$2" '$1 ~ keep { if ($2 > w) w = $2 } END { print w + 0 }'; }
check "Bandai rig: hips and legs within 1 cm ($(worst_of "$pb" 'hip|knee|ankle') mm)" \
    "[[ -n '$pb' ]] && awk 'BEGIN { exit !($(worst_of "$pb" 'hip|knee|ankle') < 10) }'"
check "Bandai rig: every point within 1 cm ($(worst_of "$pb" '.') mm)" \
    "[[ -n '$pb' ]] && awk 'BEGIN { exit !($(worst_of "$pb" '.') < 10) }'"
c1=$data/cmu/train/03/03_02.bvh c2=$data/cmu/train/13/13_10.bvh c3=$data/cmu/train/13/13_11.bvh
if [[ -f $c1 ]]; then
    pc=$(points cmu_same "$cmu" "$c1")
    echo "CMU 03_01 -> 03_02 (one subject), worst per point (mm): $pc"
    check "CMU rig, one subject (03_01 -> 03_02): every point within 1 cm ($(worst_of "$pc" '.') mm)" \
        "[[ -n '$pc' ]] && awk 'BEGIN { exit !($(worst_of "$pc" '.') < 10) }'"
fi
if [[ -f $c2 && -f $c3 ]]; then
    pc=$(points cmu_same2 "$c2" "$c3")
    echo "CMU 13_10 -> 13_11 (one subject), worst per point (mm): $pc"
    check "CMU rig, one subject (13_10 -> 13_11): every point within 1 cm ($(worst_of "$pc" '.') mm)" \
        "[[ -n '$pc' ]] && awk 'BEGIN { exit !($(worst_of "$pc" '.') < 10) }'"
fi
if [[ -f $c2 ]]; then
    pc=$(points cmu "$cmu" "$c2")
    echo "CMU 03_01 -> 13_10 (two subjects), worst per point (mm): $pc"
    check "CMU rig, two subjects: hips and legs within 1 cm ($(worst_of "$pc" 'hip|knee|ankle') mm)" \
        "[[ -n '$pc' ]] && awk 'BEGIN { exit !($(worst_of "$pc" 'hip|knee|ankle') < 10) }'"
    check "CMU rig, two subjects: every point within 1.5 cm ($(worst_of "$pc" '.') mm)" \
        "[[ -n '$pc' ]] && awk 'BEGIN { exit !($(worst_of "$pc" '.') < 15) }'"
fi
echo "$fail failed"
[[ $fail == 0 ]]
