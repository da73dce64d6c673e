#!/usr/bin/env bash
# tests/cli/render.sh - `mdc render` end to end. A synthetic stick figure that faces +Z and
# walks 2 m forward (and one that walks 2 m backward, still facing +Z) checks the conventions
# of svg_skeleton.h: the drawn frames are the evenly spaced ones, the side view puts a
# forward walk left to right and a backward walk right to left (world spread), the viewer of
# the side view stands on the character's right (all left bones drawn before all right bones),
# the front view shows the right limbs on the screen's left, and --layout colours exactly the
# poses that fall in a gap. Every SVG must be well-formed XML (python3 xml.dom.minidom).
# A real BVH from ../shared/data (skipped with a message when absent) must give the asked
# number of pose groups, the layout colours, and stay small at 50 poses. Bad inputs exit
# non-zero with a message and leave no file.
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION CONDITION...
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=1; fi
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
PY=python3
command -v "$PY" >/dev/null || PY=/usr/bin/python3

# walker DIR: 101 frames at 50 Hz, pelvis z = DIR * t (m), legs and arms swinging at 1 Hz.
walker() {
    awk -v dir="$1" 'BEGIN {
    split("pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder l_elbow l_wrist r_shoulder r_elbow r_wrist", n, " ")
    # x y z at rest; the last field is the swing: +1 right leg / left arm, -1 the others
    split("0 0.90 0 0  -0.10 0.90 0 0  -0.10 0.50 0 1  -0.10 0.10 0 1  0.10 0.90 0 0  0.10 0.50 0 -1  0.10 0.10 0 -1  0 1.10 0 0  0 1.35 0 0  0 1.47 0.06 0  0 1.62 0 0  0.18 1.35 0 0  0.20 1.10 0 -1  0.20 0.88 0 -1  -0.18 1.35 0 0  -0.20 1.10 0 1  -0.20 0.88 0 1", p, " ")
    printf "frame,time"
    for (j = 1; j <= 17; j++) printf ",%s_x,%s_y,%s_z", n[j], n[j], n[j]
    printf "\n"
    pi = atan2(0, -1)
    for (f = 0; f <= 100; f++) {
        t = f / 50.0; z0 = dir * t; sw = 0.15 * sin(2 * pi * t)
        printf "%d,%.6f", f, t
        for (j = 1; j <= 17; j++) {
            k = 4 * (j - 1)
            printf ",%.6f,%.6f,%.6f", p[k+1], p[k+2], z0 + p[k+3] + p[k+4] * sw
        }
        printf "\n"
    }
}'
}
walker 1 > "$tmp/fwd.csv"
walker -1 > "$tmp/back.csv"

# inspect SVG MODE: prints facts about the pose groups, one per line (python3 minidom)
inspect() {
    "$PY" - "$@" <<'EOF'
import sys, xml.dom.minidom as X
path, mode = sys.argv[1], sys.argv[2]
doc = X.parse(path)
poses = [g for g in doc.getElementsByTagName("g") if g.getAttribute("class") == "pose"]
RIGHT, LEFT = ("#1f3550", "#a84300"), ("#8fa9c4", "#f5b474")
def lines(g):
    return [(l.getAttribute("stroke"), float(l.getAttribute("x1")), float(l.getAttribute("x2")))
            for l in g.getElementsByTagName("line")]
if mode == "count":
    print(len(poses))
elif mode == "frames":
    print(",".join(g.getAttribute("data-frame") for g in poses))
elif mode == "parts":
    print(",".join(g.getAttribute("data-part") for g in poses))
elif mode == "centres":  # mean x of each pose's bones, in order
    print(" ".join("%.1f" % (sum(a + b for _, a, b in lines(g)) / (2 * len(lines(g)))) for g in poses))
elif mode == "scale":  # px per metre, from the legend's scale bar "M x y v4 hW v-4" + "L m"
    import re
    leg = [g for g in doc.getElementsByTagName("g") if g.getAttribute("class") == "legend"][0]
    w = float(re.search(r"h([0-9.]+)", leg.getElementsByTagName("path")[0].getAttribute("d")).group(1))
    txt = [t.firstChild.data for t in leg.getElementsByTagName("text") if t.firstChild.data.endswith(" m")][0]
    print("%.3f" % (w / float(txt.split()[0])))
elif mode == "order":  # per pose: index of the last left bone < index of the first right bone
    ok = all(max(i for i, l in enumerate(lines(g)) if l[0] in LEFT) <
             min(i for i, l in enumerate(lines(g)) if l[0] in RIGHT) for g in poses)
    print("yes" if ok else "no")
elif mode == "sides":  # worst (mean x of right bones - mean x of left bones) over poses
    d = []
    for g in poses:
        r = [(a + b) / 2 for c, a, b in lines(g) if c in RIGHT]
        l = [(a + b) / 2 for c, a, b in lines(g) if c in LEFT]
        d.append(sum(r) / len(r) - sum(l) / len(l))
    print("%.1f" % max(d))
EOF
}

out=$(mdc render "$tmp/fwd.csv" --out "$tmp/fwd.svg" 2>&1)
rc=$?
echo "  $out"
check "mdc render exits 0" test $rc -eq 0
check "well-formed XML" "$PY" -c "import sys, xml.dom.minidom as X; X.parse(sys.argv[1])" "$tmp/fwd.svg"
want=$(awk 'BEGIN { for (i = 0; i < 12; i++) printf "%s%d", i ? "," : "", int(i * 100 / 11 + 0.5) }')
got=$(inspect "$tmp/fwd.svg" frames)
check "12 evenly spaced poses, both ends: $got (expected $want)" test "$got" = "$want"
check "summary line names poses and file" bash -c "echo '$out' | grep -q '12 poses of fwd.csv (frames 0..100 of 101 at 50 Hz, side view)'"
check "side view: every left bone drawn before every right bone (viewer on the right)" \
    test "$(inspect "$tmp/fwd.svg" order)" = yes
check "time labels and timeline ticks" bash -c "grep -q '>2.00 s<' '$tmp/fwd.svg' && grep -q '>time (s)<' '$tmp/fwd.svg'"

mdc render "$tmp/fwd.csv" --every 20 --spread world --quiet --out "$tmp/fw.svg"
got=$(inspect "$tmp/fw.svg" frames)
check "--every 20: frames $got" test "$got" = "0,20,40,60,80,100"
c=$(inspect "$tmp/fw.svg" centres)
ppm=$(inspect "$tmp/fw.svg" scale)
echo "  forward walk, world spread, pose centres (px): $c; scale bar: $ppm px/m"
# 20 frames at 1 m/s = 0.4 m between poses; centres are printed to 0.1 px from 0.1 px coordinates
check "forward walk goes left to right, 0.4 m x $ppm px/m apart (within 1 px)" awk -v c="$c" -v s="$ppm" 'BEGIN {
    n = split(c, x, " "); if (n != 6) exit 1
    for (i = 2; i <= n; i++) { e = x[i] - x[i-1] - 0.4 * s; if (e < -1 || e > 1) exit 1 } }'
mdc render "$tmp/back.csv" --every 20 --spread world --quiet --out "$tmp/bw.svg"
c=$(inspect "$tmp/bw.svg" centres)
echo "  backward walk (facing +Z, moving -Z), world spread, pose centres (px): $c"
check "backward walk goes right to left" awk -v c="$c" 'BEGIN {
    n = split(c, x, " "); for (i = 2; i <= n; i++) if (x[i] >= x[i-1] - 50) exit 1 }'

mdc render "$tmp/fwd.csv" --every 20 --spread world --heading 0 --quiet --out "$tmp/h0.svg"
check "--heading 0 (+Z) draws what the heading from the hips gives" test "$(inspect "$tmp/h0.svg" centres)" = "$(inspect "$tmp/fw.svg" centres)"
mdc render "$tmp/fwd.csv" --every 20 --spread world --heading 180 --quiet --out "$tmp/h180.svg"
c=$(inspect "$tmp/h180.svg" centres)
check "--heading 180: the forward walk goes right to left ($c)" awk -v c="$c" 'BEGIN {
    n = split(c, x, " "); for (i = 2; i <= n; i++) if (x[i] >= x[i-1] - 50) exit 1 }'

mdc render "$tmp/fwd.csv" --view front --frames 5 --quiet --out "$tmp/front.svg"
d=$(inspect "$tmp/front.svg" sides)
check "front view: right limbs on the screen's left in every pose (worst right-left: $d px)" \
    awk -v d="$d" 'BEGIN { exit !(d < -10) }'
mdc render "$tmp/fwd.csv" --view top --frames 5 --trail --quiet --out "$tmp/top.svg"
check "top view with trail: 5 poses and a path" bash -c "test \$(grep -c 'class=\"pose\"' '$tmp/top.svg') -eq 5 &&
    grep -q 'class=\"trail\"' '$tmp/top.svg' && grep -q '<polyline' '$tmp/top.svg'"

# layout 30 clip, 20 gap, 51 clip: poses at frames 30..49 are generated
mdc render "$tmp/fwd.csv" --frames 11 --layout 30,20,51 --quiet --out "$tmp/lay.svg"
got=$(inspect "$tmp/lay.svg" parts)
want=$(awk 'BEGIN { for (i = 0; i < 11; i++) { f = i * 10; printf "%s%s", i ? "," : "", (f >= 30 && f < 50) ? "generated" : "clip" } }')
check "--layout marks the poses in the gap: $got" test "$got" = "$want"
check "layout colours: orange generated, blue-grey clips, legend, timeline parts" bash -c "
    grep -q 'stroke=\"#a84300\"' '$tmp/lay.svg' && grep -q 'stroke=\"#1f3550\"' '$tmp/lay.svg' &&
    grep -q '>generated<' '$tmp/lay.svg' &&
    test \$(grep -c 'class=\"part\"' '$tmp/lay.svg') -eq 3 && grep -q 'data-part=\"generated\" data-frames=\"20\"' '$tmp/lay.svg'"
check "no orange without --layout" bash -c "! grep -q '#e07b24' '$tmp/fwd.svg'"

# a video pose estimator's .npy (frames, 17, 3) float32 in camera axes (x right, y down,
# z forward: ours x, -y, -z) needs --in-rate and --axes camera, and then draws the same frames
if /usr/bin/python3 -c 'import numpy' 2>/dev/null; then
    /usr/bin/python3 - "$tmp/fwd.csv" "$tmp/fwd.npy" <<'EOF2'
import sys, numpy as np
a = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)[:, 2:].reshape(-1, 17, 3)
a[:, :, 1] *= -1; a[:, :, 2] *= -1
np.save(sys.argv[2], a.astype("<f4"))
EOF2
    mdc render "$tmp/fwd.npy" --in-rate 50 --axes camera --every 20 --spread world --quiet --out "$tmp/npy.svg"
    rc=$?
    c1=$(inspect "$tmp/npy.svg" centres); c0=$(inspect "$tmp/fw.svg" centres)
    check "camera-axes .npy with --in-rate 50: same pose centres as the CSV ($c1)" bash -c "test $rc -eq 0 && test '$c1' = '$c0'"
    mdc render "$tmp/fwd.npy" --out "$tmp/bad.svg" 2>"$tmp/err"
    rc=$?
    check "rate-less .npy without --in-rate is refused: $(head -1 "$tmp/err")" bash -c "test $rc -ne 0 && test ! -e '$tmp/bad.svg'"
else
    skip_case ".npy input" "no numpy in /usr/bin/python3 (Debian package python3-numpy)"
fi

# --out - is stdout; an existing non-regular file is written in place, never renamed over
# (a pipe here: renaming over /dev/null as root would replace the device)
mdc render "$tmp/fwd.csv" --frames 4 --out - > "$tmp/stdout.svg"
check "--out - writes the picture (4 poses) to stdout" test "$(inspect "$tmp/stdout.svg" count)" = 4
mkfifo "$tmp/pipe"
cat "$tmp/pipe" > "$tmp/piped.svg" &
mdc render "$tmp/fwd.csv" --frames 3 --quiet --out "$tmp/pipe"
rc=$?
wait
check "a pipe as --out stays a pipe and carries the picture" bash -c "test $rc -eq 0 && test -p '$tmp/pipe' &&
    test ! -e '$tmp/pipe.tmp' && test \$(grep -c 'class=\"pose\"' '$tmp/piped.svg') -eq 3"

# bad inputs: non-zero exit, a message, no file
bad() { # bad DESCRIPTION EXPECTED_RC PATTERN args...
    local what=$1 want=$2 pat=$3; shift 3
    rm -f "$tmp/bad.svg"
    mdc render "$@" 2>"$tmp/err" >/dev/null
    local rc=$?
    check "$what -> exit $rc: $(head -1 "$tmp/err")" bash -c "test $rc -eq $want && grep -q -- '$pat' '$tmp/err' && test ! -e '$tmp/bad.svg'"
}
bad "missing file" 1 "missing.bvh" "$tmp/missing.bvh" --out "$tmp/bad.svg"
bad "--frames 0" 2 "out of range" "$tmp/fwd.csv" --frames 0 --out "$tmp/bad.svg"
bad "more poses than frames" 2 "hold only 11" "$tmp/fwd.csv" --frames 20 --from 10 --to 20 --out "$tmp/bad.svg"
bad "layout sum differs" 2 "layout sums to 100 frames, but the motion has 101" "$tmp/fwd.csv" --layout 30,20,50 --out "$tmp/bad.svg"
bad "layout not numbers" 2 "expected" "$tmp/fwd.csv" --layout 30,x --out "$tmp/bad.svg"
bad "--to past the end" 2 "last frame 101 is outside the .* frames 0..100" "$tmp/fwd.csv" --to 101 --out "$tmp/bad.svg"
bad "bad heading" 2 "expected a number" "$tmp/fwd.csv" --heading east --out "$tmp/bad.svg"
bad "unknown view" 2 "not side, front or top" "$tmp/fwd.csv" --view back --out "$tmp/bad.svg"
bad "--frames with --every" 2 "exclude" "$tmp/fwd.csv" --frames 3 --every 2 --out "$tmp/bad.svg"
bad "no --out" 2 "required" "$tmp/fwd.csv"
bad "unwritable output" 1 "cannot write" "$tmp/fwd.csv" --out "$tmp/no/such/dir/bad.svg"

shared=${MDC_SHARED_DIR:-../shared}
bvh=$(ls "$shared"/data/bandai/*/data/dataset-1_walk_normal_001.bvh "$shared"/data/cmu/train/*/*.bvh 2>/dev/null | head -1)
if [ -n "$bvh" ]; then
    n=$(mdc render "$bvh" --frames 2 --quiet --out "$tmp/probe.svg" && grep -o '[0-9]* frames at 50 Hz' "$tmp/probe.svg" | head -1 | cut -d' ' -f1)
    a=$((n / 3)); b=$((n / 6)); c=$((n - a - b))
    out=$(mdc render "$bvh" --layout $a,$b,$c --trail --out "$tmp/real.svg" 2>&1)
    check "real BVH $(basename "$bvh") ($n frames at 50 Hz), layout $a,$b,$c: $out" test $? -eq 0
    check "real BVH: well-formed XML" "$PY" -c "import sys, xml.dom.minidom as X; X.parse(sys.argv[1])" "$tmp/real.svg"
    check "real BVH: 12 pose groups" test "$(inspect "$tmp/real.svg" count)" -eq 12
    check "real BVH: layout colours in poses and timeline" bash -c "grep -q 'data-part=\"generated\"' '$tmp/real.svg' &&
        grep -q 'stroke=\"#a84300\"' '$tmp/real.svg' && grep -q 'fill=\"#e07b24\"' '$tmp/real.svg'"
    mdc render "$bvh" --frames 50 --layout $a,$b,$c --trail --quiet --out "$tmp/real50.svg"
    kb=$(( $(stat -c %s "$tmp/real50.svg") / 1024 ))
    check "real BVH: 50 poses in $kb kB (< 300 kB), well-formed" bash -c "test $kb -lt 300 &&
        test \$(grep -c 'class=\"pose\"' '$tmp/real50.svg') -eq 50 &&
        $PY -c 'import sys, xml.dom.minidom as X; X.parse(sys.argv[1])' '$tmp/real50.svg'"
else
    skip_case "real BVH" "no $shared/data (set MDC_SHARED_DIR)"
fi
skip_summary
exit $fail
