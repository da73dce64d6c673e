#!/usr/bin/env bash
# tests/cli/convert.sh - `mdc convert` end to end: error paths (always), then a real CMU and
# a real Bandai clip to .json, .csv and .bvh and back (skipped with 77 when ../shared/data is
# absent). Needs the built `mdc` on PATH (ctest sets it).
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "FAIL    $what"; fail=1; fi
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# ---- error paths ------------------------------------------------------------------------
mdc convert --help | grep -q "usage: mdc convert"
check "--help prints usage" test $? -eq 0

mdc convert --in x.bvh 2>"$tmp/err"; rc=$?
check "missing --out is a usage error (2)" test $rc -eq 2
mdc convert --in x.bvh --out y.json --bogus 2>"$tmp/err"; rc=$?
check "unknown option is a usage error (2)" test $rc -eq 2
mdc convert --in x.txt --out y.json 2>"$tmp/err"; rc=$?
check "unknown extension is a usage error (2)" test $rc -eq 2 -a -n "$(grep "unknown extension '.txt'" "$tmp/err")"
mdc convert --in x.json --out y.json --rate -3 2>"$tmp/err"; rc=$?
check "bad --rate is a usage error (2)" test $rc -eq 2
mdc convert --in "$tmp/none.bvh" --out "$tmp/y.json" 2>"$tmp/err"; rc=$?
check "missing input is a runtime error (1)" test $rc -eq 1 -a -n "$(grep "cannot open" "$tmp/err")"

printf 'HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n  JOINT b\n  OFFSET 1 0 0\n' >"$tmp/bad.bvh"
mdc convert --in "$tmp/bad.bvh" --out "$tmp/y.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "malformed BVH: exit 1, message names line 7" \
    test $rc -eq 1 -a -n "$(grep "bvh line 7: expected '{' after JOINT name, got 'OFFSET'" "$tmp/err")"

printf 'HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3\n' >"$tmp/tiny.bvh"
mdc convert --in "$tmp/tiny.bvh" --out "$tmp/y.json" 2>"$tmp/err"; rc=$?
cat "$tmp/err"
check "BVH that no table or automatic mapping fits: exit 2, says what is missing and --skeleton FILE" \
    test $rc -eq 2 -a -n "$(grep "not a humanoid skeleton: .*--skeleton FILE" "$tmp/err")" -a ! -e "$tmp/y.json"
printf '{"rate": 50, "frames": [[[1, 2, NaN]]]}\n' >"$tmp/nan.json"
mdc convert --in "$tmp/nan.json" --out "$tmp/y.csv" 2>"$tmp/err"; rc=$?
check "NaN in JSON refused (1)" test $rc -eq 1 -a -n "$(grep "NaN" "$tmp/err")"

# ---- real data --------------------------------------------------------------------------
shared=${MDC_SHARED_DIR:-../shared}
cmu="$shared/data/cmu/train/07/07_01.bvh"
bandai="$shared/data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh"
if [ ! -f "$cmu" ] || [ ! -f "$bandai" ]; then
    skip_case "real clips" "absent under $shared/data"
    skip_summary
    exit $fail
fi

frames_of_json() { grep -c '^    \[\[' "$1"; }
frames_of_csv() { echo $(( $(wc -l <"$1") - 1 )); }

# CMU: 317 frames at 120 fps, T-pose and its 4 blend frames dropped -> 312; at 50 Hz
# floor(311 * 50 / 120) + 1 = 130.
# Bandai: 195 frames at 30 fps -> floor(194 * 50 / 30) + 1 = 324.
for spec in "cmu:$cmu:130:cmu-daz" "bandai:$bandai:324:bandai"; do
    IFS=: read -r name file want table <<<"$spec"
    for ext in json csv bvh; do
        out="$tmp/$name.$ext"
        line=$(mdc convert --in "$file" --rate 50 --out "$out"); rc=$?
        echo "        $line"
        check "$name -> .$ext (exit 0, skeleton $table, $want frames)" \
            test $rc -eq 0 -a -s "$out" -a -n "$(echo "$line" | grep "skeleton $table" | grep "($want frames, 17 joints, 50 Hz)")"
    done
    check "$name.json has $want frames and rate 50" test "$(frames_of_json "$tmp/$name.json")" -eq "$want" -a \
        -n "$(grep '"rate": 50,' "$tmp/$name.json")"
    check "$name.csv has $want rows" test "$(frames_of_csv "$tmp/$name.csv")" -eq "$want"
    # 17 joints + 6 zero-length links under pelvis and thorax.
    check "$name.bvh: 17 joints + 6 links, 50 Hz frames" \
        test "$(grep -c -E '^ *(ROOT|JOINT)' "$tmp/$name.bvh")" -eq 23 -a -n "$(grep 'Frame Time: 0.02$' "$tmp/$name.bvh")" \
        -a -n "$(grep "^Frames: $want$" "$tmp/$name.bvh")"
    # Back: CSV -> JSON equals the direct JSON (same numbers, same printing).
    mdc convert --in "$tmp/$name.csv" --out "$tmp/$name.back.json" >/dev/null
    check "$name: csv -> json equals the direct json" cmp -s "$tmp/$name.json" "$tmp/$name.back.json"
    # BVH we wrote reads back (mdc17 table) to the same frame count at 50 Hz.
    line=$(mdc convert --in "$tmp/$name.bvh" --out "$tmp/$name.bvh.json"); rc=$?
    check "$name: our .bvh reads back with skeleton mdc17" \
        test $rc -eq 0 -a -n "$(echo "$line" | grep "skeleton mdc17" | grep "($want frames, 17 joints, 50 Hz)")"
done

# An explicit table file and the plain 17-joint writer.
mdc convert --print-skeleton cmu-daz >"$tmp/my.map"
line=$(mdc convert --in "$cmu" --skeleton "$tmp/my.map" --no-links --out "$tmp/plain.bvh"); rc=$?
check "--skeleton FILE and --no-links (exactly 17 joints)" \
    test $rc -eq 0 -a "$(grep -c -E '^ *(ROOT|JOINT)' "$tmp/plain.bvh")" -eq 17
mdc convert --in "$bandai" --skeleton cmu-daz --out "$tmp/x.json" 2>"$tmp/err"; rc=$?
check "wrong --skeleton: exit 2, names the missing joints" test $rc -eq 2 -a -n "$(grep "missing" "$tmp/err")"

exit $fail
