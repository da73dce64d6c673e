#!/usr/bin/env bash
# The contact-aware foot solve end to end (core/footfix.h): `mdc compose` of two halves of a
# real walk with the bundled model, the default against --no-foot-fix. Off and on differ only
# in the knees and ankles of generated frames; the known frames and every other joint are the
# same bytes; no generated ankle ends more than 1 cm under the clip's lowest ankle; thigh and
# shin keep their lengths; and `mdc complete` and `mdc eval` take the flag too.
set -u
src=$(cd "$(dirname "$0")/../.." && pwd)
data=${MDC_SHARED_DIR:-$src/../shared}/data
clip=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_giant_002.bvh
model=${MDC_MODEL:-$src/models/default.safetensors}
if [[ ! -f $clip || ! -f $model ]]; then
    echo "SKIP: needs $clip and $model"
    exit 77
fi
py=/usr/bin/python3
[[ -x $py ]] || py=python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() {
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi
}

run() { # OUT FLAGS...: 139 frames, 90 generated, the rest of the same walk
    local out=$1
    shift
    mdc compose --model "$model" "$clip" --trim :139 --gap 90 "$clip" --trim 229: \
        --place none --seed 0 --quiet --out "$out" "$@" >/dev/null 2>"$out.err"
}
run "$tmp/on.csv"
rc_on=$?
run "$tmp/off.csv" --no-foot-fix
rc_off=$?
check "compose with and without --no-foot-fix exits 0" "[[ $rc_on == 0 && $rc_off == 0 ]]"

$py - "$tmp/on.csv" "$tmp/off.csv" >"$tmp/cmp" 2>&1 <<'PY'
import math, sys
def load(p):
    rows = [l.rstrip("\n").split(",") for l in open(p) if not l.startswith("#")]
    return rows[0], rows[1:]
h, on = load(sys.argv[1])
_, off = load(sys.argv[2])
assert len(on) == len(off) == 369, (len(on), len(off))
legs = {"r_knee", "r_ankle", "l_knee", "l_ankle"}
moved = set()
for t, (a, b) in enumerate(zip(on, off)):
    for k, (x, y) in enumerate(zip(a, b)):
        if x != y:
            joint = h[k].rsplit("_", 1)[0]
            assert 139 <= t < 229, ("known frame changed", t, h[k])
            assert joint in legs, ("joint other than a knee or ankle changed", t, h[k])
            moved.add(joint)
col = lambda n: [h.index(n + "_x"), h.index(n + "_y"), h.index(n + "_z")]
P = lambda r, n: [float(r[i]) for i in col(n)]
floor = min(min(P(r, "r_ankle")[1], P(r, "l_ankle")[1]) for r in off[:139] + off[229:])
def depth(rows):
    return max(floor - min(P(r, "r_ankle")[1], P(r, "l_ankle")[1]) for r in rows[139:229])
worst = 0
for a, b in zip(on[139:229], off[139:229]):
    for s in "rl":
        for p, c in ((s + "_hip", s + "_knee"), (s + "_knee", s + "_ankle")):
            worst = max(worst, abs(math.dist(P(a, p), P(a, c)) - math.dist(P(b, p), P(b, c))))
print("joints moved: %s; deepest ankle under the floor: %.4f m off, %.4f m on; worst thigh/shin "
      "length change %.2e m" % (sorted(moved), depth(off), depth(on), worst))
assert moved, "the foot solve changed nothing"
assert depth(on) <= 0.01, depth(on)
assert worst < 1e-4, worst
print("foot solve holds")
PY
cat "$tmp/cmp"
check "only generated knees/ankles move, feet above the floor, leg lengths kept" \
    "grep -q 'foot solve holds' $tmp/cmp"

# the shared flag on mdc complete, and mdc eval's own
mdc complete --help 2>&1 | grep -q -- --no-foot-fix
check "mdc complete --help lists --no-foot-fix" "[[ $? == 0 ]]"
mdc eval --help 2>&1 | grep -q -- --no-foot-fix
check "mdc eval --help lists --no-foot-fix" "[[ $? == 0 ]]"

echo "$fail failed"
[[ $fail == 0 ]]
