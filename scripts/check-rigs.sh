#!/usr/bin/env bash
# Checks the automatic rig mapping (docs/RIGS.md) on every BVH file in a folder, as a user
# would judge it: is the mapped body a standing adult, on the floor, with its named left on
# its own left?
#
#   bash scripts/check-rigs.sh [--assert] [--skeleton MAP] DIR...
#
# --skeleton MAP is passed to mdc convert (check your own table instead of the automatic
# mapping).
#
# For each DIR/*.bvh it runs `mdc convert FILE --explain` (family, units, up axis, facing as
# the mapper states them, how many of the 17 joints were mapped) and `mdc convert FILE --out
# F.csv` (the 17 joints, metres, +Y up), and measures on the converted frames, independently
# of how the mapper decided:
#
#   height   standing height: head top above the lower ankle, the 95th percentile over the
#            clip (a clip that sits or bends still stands somewhere); ~1.4-1.8 m for an adult
#            (the head top is the point the mapping gives: on CMU-derived skeletons the Head
#            End Site, some 10 cm below a real head top, so 1.36-1.56 m there);
#   facing   the body's front from how the knees bend, not from the hips' left-right line:
#            a bent knee lies ahead of its hip-ankle line (both knees 4 cm or more off it and
#            agreeing, or one 6 cm or more: beyond any overextension), summed over +-0.5 s;
#            from the elbows only in a clip whose knees never bend; printed as the yaw of the
#            front in the first judged frame, from +Z in the output frame;
#   l/r      the fraction of frames where the named left hip and left shoulder lie on the
#            body's left (up x front) of the named right ones, among the frames where the
#            front could be judged ('judged': their share of all frames);
#   ankle    the lower ankle's height above y = 0 over the first second (feet on the floor:
#            ~0.05-0.15 m);
#   joints   how many of the 17 come from the file's joints (the rest are estimated points).
#
# Without --assert it prints the table and exits 0. With --assert a file fails when its
# height is outside 1.3-2.1 m, l/r below 0.9, the lower ankle outside 0.01-0.20 m, or the
# mapping is refused (exit status 1); a file whose knees and elbows never bend (a rest pose)
# is 'unchecked', which --assert counts as a failure too. The bounds catch a wrong unit
# (inches read as centimetres are 2.54 times off), a wrong up axis, a mirrored body and a
# floor that is not y = 0. It exits 77 (skipped) when no BVH file is found in any DIR, and 2
# on bad usage. Needs mdc on PATH (or $MDC) and python3.
set -u
assert=0
dirs=()
skel=()
while [[ $# -gt 0 ]]; do
    a=$1; shift
    case $a in
        --assert) assert=1 ;;
        --skeleton)
            [[ $# -gt 0 ]] || { echo "check-rigs.sh: --skeleton needs a value" >&2; exit 2; }
            skel=(--skeleton "$1"); shift ;;
        -h | --help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
        -*) echo "check-rigs.sh: unknown option $a" >&2; exit 2 ;;
        *) dirs+=("$a") ;;
    esac
done
[[ ${#dirs[@]} -gt 0 ]] || { echo "usage: check-rigs.sh [--assert] [--skeleton MAP] DIR..." >&2; exit 2; }
mdc=${MDC:-mdc}
command -v "$mdc" >/dev/null || { echo "check-rigs.sh: mdc not found (set MDC or PATH)" >&2; exit 2; }
command -v python3 >/dev/null || { echo "check-rigs.sh: python3 not found" >&2; exit 2; }

files=()
for d in "${dirs[@]}"; do
    for f in "$d"/*.bvh; do [[ -f $f ]] && files+=("$f"); done
done
if [[ ${#files[@]} == 0 ]]; then
    echo "check-rigs.sh: no .bvh file in ${dirs[*]}: skipped"
    exit 77
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
bad=0
unchecked=0
printf '%-30s %-40s %-8s %-3s %6s %5s %6s %6s %-16s %6s %s\n' file family units up height l/r judged ankle facing joints verdict
for f in "${files[@]}"; do
    name=$(basename "$f")
    if ! "$mdc" convert "$f" "${skel[@]}" --explain >"$tmp/ex.txt" 2>"$tmp/err.txt" ||
        ! "$mdc" convert "$f" "${skel[@]}" --out "$tmp/m.csv" >/dev/null 2>>"$tmp/err.txt"; then
        printf '%-34s refused: %s\n' "$name" "$(head -c 200 "$tmp/err.txt" | tr '\n' ' ')"
        bad=$((bad + 1))
        continue
    fi
    family=$(sed -n 's/^naming    //p' "$tmp/ex.txt" | sed 's/ (.*//' | tr ' ' '_' | cut -c1-40)
    # a built-in table names itself on its 'table' line, and states no units or up axis
    [[ -n $family ]] || family=$(sed -n 's/^table     \([^ ]*\) (built-in).*/built-in:\1/p' "$tmp/ex.txt")
    units=$(sed -n 's/^units     \([a-zA-Z]*\).*/\1/p' "$tmp/ex.txt")
    [[ $units == CMU ]] && units=ASF
    up=$(sed -n 's/^up        \([+-][XYZ]\).*/\1/p' "$tmp/ex.txt")
    [[ -n $up ]] || up=$(sed -n 's/^up        //p' "$tmp/ex.txt" | cut -c1-3)
    # joints taken from a file joint: 'joint NAME' (automatic) or a one-name table rule
    joints=$(grep -cE '^[a-z_]+ +<- (joint [^ ]+:|[^ ]+ \(table rule\))' "$tmp/ex.txt")
    rate=$(sed -n '1s/.*, \([0-9.]*\) Hz$/\1/p' "$tmp/ex.txt")
    line=$(python3 - "$tmp/m.csv" "${rate:-30}" "$assert" <<'EOF'
import csv, math, sys
rows = list(csv.reader(open(sys.argv[1])))
head, rows = rows[0], [[float(v) for v in r] for r in rows[1:]]
rate = float(sys.argv[2])
col = {n: i for i, n in enumerate(head)}
def P(r, j):
    return [r[col[j + '_x']], r[col[j + '_y']], r[col[j + '_z']]]
def sub(a, b): return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
def dot(a, b): return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
def mix(a, b, t): return [a[i] + (b[i] - a[i]) * t for i in range(3)]
def bend(a, b, c):
    # how far b lies off the line a-c, horizontally (x, z)
    ac = sub(c, a); ab = sub(b, a)
    t = dot(ab, ac) / max(dot(ac, ac), 1e-12)
    d = sub(b, mix(a, c, t))
    return [d[0], d[2]]
heights, kv, ev, ankles = [], [], [], []
for k, r in enumerate(rows):
    la, ra = P(r, 'l_ankle')[1], P(r, 'r_ankle')[1]
    heights.append(P(r, 'head')[1] - min(la, ra))
    if k < max(1, int(rate)):
        ankles.append(min(la, ra))
    # Only a clear bend counts, more than a knee overextends (up to some 10 degrees: a knee
    # L*sin(5 deg) = 4 cm behind the hip-ankle line of 0.43 m bones): both knees 4 cm or more
    # off the line and agreeing within 60 degrees, or one knee 6 cm or more (16 degrees).
    kk, ee = [0.0, 0.0], [0.0, 0.0]
    kd = [bend(P(r, s + '_hip'), P(r, s + '_knee'), P(r, s + '_ankle')) for s in ('l', 'r')]
    km = [math.hypot(*d) for d in kd]
    if min(km) >= 0.04 and kd[0][0] * kd[1][0] + kd[0][1] * kd[1][1] >= 0.5 * km[0] * km[1]:
        kk = [kd[0][0] + kd[1][0], kd[0][1] + kd[1][1]]
    elif max(km) >= 0.06:
        kk = kd[0] if km[0] >= km[1] else kd[1]
    for s in ('l', 'r'):
        # the elbow bends the forearm forward: the elbow lies behind the shoulder-wrist line
        d = bend(P(r, s + '_shoulder'), P(r, s + '_elbow'), P(r, s + '_wrist'))
        if math.hypot(*d) >= 0.03:
            ee[0] -= d[0]; ee[1] -= d[1]
    kv.append(kk); ev.append(ee)
heights.sort()
height = heights[min(len(heights) - 1, int(0.95 * len(heights)))]
n = len(rows)
w = max(1, int(0.5 * rate))
def wsum(v, i):
    a, b = max(0, i - w), min(n, i + w + 1)
    return [sum(x[0] for x in v[a:b]) / (b - a), sum(x[1] for x in v[a:b]) / (b - a)]
# Per frame, the body's front over +-0.5 s: the clearly bent knees (which never bend
# backwards) in that window, else the clearly bent elbows; else the frame is not judged.
fronts, hows = [], set()
# elbows only for a clip whose knees never bend: a raised arm turns the elbow's bend anywhere
knees_anywhere = any(math.hypot(*v) > 0 for v in kv)
for i in range(n):
    f, how = wsum(kv, i), 'knees'
    if math.hypot(*f) < 1e-6 and not knees_anywhere:
        f, how = wsum(ev, i), 'elbows'
    m = math.hypot(*f)
    if m < 1e-6:
        fronts.append(None)
        continue
    fronts.append([f[0] / m, f[1] / m]); hows.add(how)
valid = [i for i in range(n) if fronts[i]]
lr, ok = 'n/a', bool(valid)
if valid:
    good = 0
    for i in valid:
        r, fr = rows[i], fronts[i]
        left = [fr[1], -fr[0]]  # up x front in (x, z): (0,1,0) x (fx,0,fz) = (fz,0,-fx)
        h = sub(P(r, 'l_hip'), P(r, 'r_hip'))
        s = sub(P(r, 'l_shoulder'), P(r, 'r_shoulder'))
        if h[0] * left[0] + h[2] * left[1] > 0 and s[0] * left[0] + s[2] * left[1] > 0:
            good += 1
    lrf = good / len(valid)
    lr = '%.2f' % lrf
    ok = lrf >= 0.9
    fr = fronts[valid[0]]
    yaw = '%+.0f(%s)' % (math.degrees(math.atan2(fr[0], fr[1])), '+'.join(sorted(hows)))
else:
    yaw = 'none'
ankle = min(ankles)
ok = ok and 1.3 <= height <= 2.1 and 0.01 <= ankle <= 0.20
verdict = 'ok' if ok else 'WRONG'
if not valid and 1.3 <= height <= 2.1 and 0.01 <= ankle <= 0.20:
    verdict = 'unchecked'  # knees and elbows straight throughout (a rest pose): sides untested
print('%.2f %s %d%% %.3f %s %s' % (height, lr, round(100 * len(valid) / n), ankle, yaw, verdict))
EOF
)
    read -r height lr judged ankle facing verdict <<<"$line"
    printf '%-30s %-40s %-8s %-3s %6s %5s %6s %6s %-16s %6s %s\n' "$name" "$family" "$units" "$up" \
        "$height" "$lr" "$judged" "$ankle" "$facing" "$joints/17" "$verdict"
    case $verdict in
        ok) ;;
        unchecked) unchecked=$((unchecked + 1)) ;;
        *) bad=$((bad + 1)) ;;
    esac
done
echo "${#files[@]} file(s), $bad wrong or refused, $unchecked with sides unchecked (no bent knee or elbow)"
[[ $assert == 0 || $((bad + unchecked)) == 0 ]]
