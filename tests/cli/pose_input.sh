#!/usr/bin/env bash
# tests/cli/pose_input.sh - `mdc convert` and `mdc imu` on the files video 3D pose estimators
# write, made here with NumPy exactly as VideoPose3D (--viz-export: (frames, 17, 3) float32
# .npy in camera space) and MotionBERT (X3D.npy) save them, plus np.savez_compressed archives,
# flat (frames, 51) float64, bare JSON arrays and headerless CSV.
#
# The clean motion is a real CMU walk (07_01, via mdc convert) when ../shared/data is there,
# else a synthetic walk; it is taken into each file's units and axes by the inverse of the
# documented conversion (camera: (x, -y, -z), Z-up: (x, z, -y)) plus a camera offset, and
# what mdc reads back is compared with it in Python. Skips (77) without /usr/bin/python3 +
# numpy. Needs the built `mdc` on PATH (ctest sets it).
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "FAIL    $what"; fail=1; fi
}
PY=/usr/bin/python3
if ! $PY -c 'import numpy' 2>/dev/null; then
    echo "SKIP: $PY with numpy not available (apt-get install python3-numpy)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
shared=${MDC_SHARED_DIR:-../shared}
clip="$shared/data/cmu/train/07/07_01.bvh"

# ---- the clean clip (ours: metres, +Y up) ------------------------------------------------
if [ -f "$clip" ]; then
    mdc convert --in "$clip" --out "$tmp/clean.json" >/dev/null
    check "real clip 07_01 converted" test $? -eq 0
    echo "clean clip: $clip (120 Hz)"
else
    echo "note: $clip absent; using a synthetic walk"
    $PY - "$tmp/synth.json" <<'EOF'
import json, sys, numpy as np
t = np.arange(300) / 120.0
j = np.arange(17)[None, :, None]; a = np.arange(3)[None, None, :]
x = 0.1 * np.sin(2 * np.pi * 1.0 * t[:, None, None] + 0.4 * j + a) + 0.05 * j * (a == 1)
x = x + (a == 2) * 1.4 * t[:, None, None] + (a == 1) * 0.1
json.dump({"rate": 120, "frames": x.tolist()}, open(sys.argv[1], "w"))
EOF
    mdc convert --in "$tmp/synth.json" --out "$tmp/clean.json" >/dev/null # float32 values
    check "synthetic clip written" test $? -eq 0
fi

# ---- the estimator files ------------------------------------------------------------------
$PY - "$tmp" <<'EOF'
import json, sys, numpy as np
d = sys.argv[1]
clean = np.array(json.load(open(d + "/clean.json"))["frames"], np.float32)
n = len(clean)
cam = clean * np.array([1, -1, -1], np.float32) + np.array([0.2, 0.9, 3.5], np.float32)
zup = np.stack([clean[..., 0], -clean[..., 2], clean[..., 1]], -1)
np.save(d + "/vp3d.npy", cam.astype(np.float32))                   # VideoPose3D --viz-export
np.save(d + "/X3D_mm.npy", (cam * 1000).astype(np.float32))         # millimetres
np.save(d + "/flat_zup.npy", zup.reshape(n, 51).astype(np.float64))  # (frames, 51) float64
np.savez_compressed(d + "/poses.npz", positions_3d=cam, scores=np.ones(n))
np.savez(d + "/two.npz", a=cam, b=cam)
json.dump(cam.tolist(), open(d + "/bare.json", "w"))
np.savetxt(d + "/bare.csv", cam.reshape(n, 51), delimiter=",", fmt="%.9g")
rng = np.random.default_rng(7)
np.save(d + "/noisy.npy", (cam + rng.normal(0, 0.015, cam.shape)).astype(np.float32))
np.save(d + "/j25.npy", np.zeros((n, 25, 3), np.float32))
bad = cam.copy(); bad[7, 13, 1] = np.nan
np.save(d + "/nan.npy", bad)
EOF
check "fixtures written with numpy" test -f "$tmp/vp3d.npy" -a -f "$tmp/poses.npz"

# compare OUT.json EXPECT: expected = clean with the lowest ankle at y = 0.1 m (ground) and/or
# the first pelvis at x = z = 0 (center); prints the worst difference.
compare() {
    $PY - "$tmp/clean.json" "$1" "$2" "$3" <<'EOF'
import json, sys, numpy as np
clean = np.array(json.load(open(sys.argv[1]))["frames"], np.float64)
out = json.load(open(sys.argv[2])); got = np.array(out["frames"], np.float64)
mode, tol = sys.argv[3], float(sys.argv[4])
want = clean.copy()
if "ground" in mode: want[..., 1] -= min(clean[:, 3, 1].min(), clean[:, 6, 1].min()) - 0.10
if "center" in mode: want[..., 0] -= clean[0, 0, 0]; want[..., 2] -= clean[0, 0, 2]
if "camoff" in mode: want[..., 0] += 0.2; want[..., 2] -= 3.5
if got.shape != want.shape:
    print("  shape", got.shape, "expected", want.shape); sys.exit(1)
worst = np.abs(got - want).max()
print("  %s: %d frames at %g Hz, worst difference %.3g m (tolerance %g)" % (sys.argv[2].split("/")[-1], len(got), out["rate"], worst, tol))
sys.exit(0 if worst <= tol else 1)
EOF
}

# ---- conversions ----------------------------------------------------------------------------
line=$(mdc convert "$tmp/vp3d.npy" --rate 120 --axes camera --center --out "$tmp/vp3d.json"); rc=$?
echo "$line"
check "VideoPose3D .npy, camera axes, --center: exit 0" test $rc -eq 0
check "  matches the clip (grounded, centred)" compare "$tmp/vp3d.json" ground,center 1e-5

mdc convert --in "$tmp/X3D_mm.npy" --rate 120 --units mm --axes camera --out "$tmp/mm.json" >/dev/null; rc=$?
check "millimetres (--units mm): exit 0" test $rc -eq 0
check "  matches (grounded, camera offset kept)" compare "$tmp/mm.json" ground,camoff 2e-5

mdc convert "$tmp/flat_zup.npy" --rate 120 --axes zup --out "$tmp/zup.json" >/dev/null; rc=$?
check "(frames, 51) float64, --axes zup: exit 0" test $rc -eq 0
check "  matches exactly" compare "$tmp/zup.json" none 0

mdc convert "$tmp/poses.npz" --rate 120 --axes camera --center --out "$tmp/npz.json" >/dev/null; rc=$?
check "np.savez_compressed .npz (member positions_3d picked): exit 0" test $rc -eq 0
check "  matches" compare "$tmp/npz.json" ground,center 1e-5
mdc convert "$tmp/two.npz" --key b --rate 120 --axes camera --center --out "$tmp/two.json" >/dev/null; rc=$?
check ".npz --key b: exit 0 and matches" test $rc -eq 0
check "  matches" compare "$tmp/two.json" ground,center 1e-5

for f in bare.json bare.csv; do
    mdc convert "$tmp/$f" --rate 120 --axes camera --center --out "$tmp/$f.json" >/dev/null; rc=$?
    check "$f: exit 0" test $rc -eq 0
    check "  matches" compare "$tmp/$f.json" ground,center 1e-5
done

# Resampling a rate-less file: --in-rate is its rate, --rate the output rate.
line=$(mdc convert "$tmp/vp3d.npy" --in-rate 120 --rate 50 --axes camera --out "$tmp/r50.json"); rc=$?
echo "$line"
n=$($PY -c "import json,sys; print(len(json.load(open(sys.argv[1]))['frames']))" "$tmp/clean.json")
want=$(( (n - 1) * 50 / 120 + 1 ))
check "--in-rate 120 --rate 50: $want frames at 50 Hz" \
    test $rc -eq 0 -a -n "$(echo "$line" | grep "($want frames, 17 joints, 50 Hz)")"

# BVH output from a video estimator file, read back through the mdc17 table (a real clip: the
# synthetic one has no rigid bones for the BVH skeleton to keep).
[ -f "$clip" ] && {
mdc convert "$tmp/vp3d.npy" --rate 120 --axes camera --center --out "$tmp/vp3d.bvh" >/dev/null; rc=$?
check "camera .npy -> .bvh: exit 0" test $rc -eq 0 -a -n "$(grep -m1 'Frame Time' "$tmp/vp3d.bvh")"
mdc convert "$tmp/vp3d.bvh" --out "$tmp/vp3d.bvh.json" >/dev/null; rc=$?
check "  the .bvh reads back within 2 cm (raw mocap bone lengths vary)" \
    compare "$tmp/vp3d.bvh.json" ground,center 0.02
}

# Smoothing: 15 mm jitter, --smooth 6 at 120 Hz removes at least half of it, without lag.
mdc convert "$tmp/noisy.npy" --rate 120 --axes camera --center --smooth 6 --out "$tmp/sm.json" >/dev/null; rc=$?
mdc convert "$tmp/noisy.npy" --rate 120 --axes camera --center --out "$tmp/raw.json" >/dev/null
check "--smooth 6: exit 0" test $rc -eq 0
$PY - "$tmp/clean.json" "$tmp/raw.json" "$tmp/sm.json" <<'EOF'
import json, sys, numpy as np
L = lambda p: np.array(json.load(open(p))["frames"], np.float64)
clean, raw, sm = L(sys.argv[1]), L(sys.argv[2]), L(sys.argv[3])
# both are grounded/centred from their own (noisy or smoothed) data: align on the means
raw -= (raw - clean).mean(axis=(0, 1)); sm -= (sm - clean).mean(axis=(0, 1))
e = lambda a: np.sqrt(((a - clean) ** 2).mean())
v = lambda a: np.diff(a, axis=0).reshape(len(a) - 1, -1)
def best(a):
    s = range(-5, 6); c = [np.sum(v(a)[5 + k:len(a) - 6 + k] * v(clean)[5:len(a) - 6]) for k in s]
    return list(s)[int(np.argmax(c))]
print("  jitter RMS %.2f mm -> %.2f mm smoothed (%.2fx less); velocity xcorr peak at %+d frames"
      % (1e3 * e(raw), 1e3 * e(sm), e(raw) / e(sm), best(sm)))
sys.exit(0 if e(raw) / e(sm) >= 2 and best(sm) == 0 else 1)
EOF
check "  jitter halved at least, no lag" test $? -eq 0

# ---- refusals -------------------------------------------------------------------------------
mdc convert "$tmp/vp3d.npy" --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "no --rate: exit 1, 'unknown rate', says --rate HZ" \
    test $rc -eq 1 -a -n "$(grep 'unknown rate' "$tmp/err" | grep -e '--rate HZ')"
mdc convert "$tmp/j25.npy" --rate 30 --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "25 joints: exit 1 with the joint count" \
    test $rc -eq 1 -a -n "$(grep 'has 25 joints per frame, expected 17 (Human3.6M layout)' "$tmp/err")"
mdc convert "$tmp/nan.npy" --rate 30 --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "NaN: exit 1 naming frame and joint" \
    test $rc -eq 1 -a -n "$(grep 'frame 7 joint 13 (l_wrist) y is NaN' "$tmp/err")"
mdc convert "$tmp/two.npz" --rate 30 --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check ".npz without a known member name: exit 1, lists members, says --key" \
    test $rc -eq 1 -a -n "$(grep 'holds 2 arrays (a, b)' "$tmp/err" | grep -e '--key')"
head -c 300 "$tmp/vp3d.npy" >"$tmp/cut.npy"
mdc convert "$tmp/cut.npy" --rate 30 --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
check "truncated .npy: exit 1, 'truncated'" test $rc -eq 1 -a -n "$(grep truncated "$tmp/err")"
mdc convert "$tmp/vp3d.npy" --rate 30 --axes sideways --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
check "--axes sideways: usage error (2)" test $rc -eq 2 -a -n "$(grep 'yup, zup or camera' "$tmp/err")"
mdc convert "$tmp/vp3d.npy" --rate 30 --units feet --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
check "--units feet: usage error (2)" test $rc -eq 2
mdc convert "$tmp/vp3d.npy" --rate 30 --smooth 20 --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "--smooth 20 on 30 Hz: exit 1, below half the frame rate" \
    test $rc -eq 1 -a -n "$(grep 'below half the frame rate' "$tmp/err")"
if [ -f "$clip" ]; then
    mdc convert "$clip" --units cm --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
    check "--units on a .bvh: usage error (2)" test $rc -eq 2
else
    skip_case "--units on a .bvh" "$clip absent"
fi

# ---- mdc imu reads the same files (--rate there is the sensor rate) ---------------------------
line=$(mdc imu --in "$tmp/vp3d.npy" --in-rate 120 --axes camera --smooth 6 --sensor l_wrist \
       --sensor pelvis --rate 100 --out "$tmp/imu.csv"); rc=$?
echo "$line"
check "mdc imu on a camera .npy (--in-rate 120, --rate 100 sensors): exit 0" \
    test $rc -eq 0 -a -n "$(echo "$line" | grep 'at 100 Hz from .* frames at 120 Hz')"
mdc imu --in "$tmp/vp3d.npy" --sensor l_wrist --rate 100 --out "$tmp/imu.csv" 2>"$tmp/err"; rc=$?
check "mdc imu without --in-rate: exit 1, unknown rate" \
    test $rc -eq 1 -a -n "$(grep 'unknown rate' "$tmp/err")"

skip_summary
exit $fail
