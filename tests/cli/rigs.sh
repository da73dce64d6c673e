#!/usr/bin/env bash
# tests/cli/rigs.sh - any humanoid BVH in, from the command line (docs/RIGS.md): `mdc convert
# --explain` states the naming family, units, up axis, facing and each joint's source for the
# rigs of tests/data/rigs; the automatic mapping's table, saved and passed back with
# --skeleton, gives the same motion; every command that reads motion takes --skeleton (a table
# that does not fit is refused naming its missing joints); a skeleton that is not humanoid
# exits 2 with a message naming the missing chain and --skeleton FILE, and writes nothing, in
# every command that reads motion (convert, render, imu, complete, compose, eval, train,
# mdc-stream).
set -u
command -v mdc >/dev/null || { echo "SKIP: mdc is not built"; exit 77; }
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
rigs=$src/tests/data/rigs
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
. "$(dirname "$0")/lib/skips.sh"
total=0
check() { # check DESCRIPTION COMMAND...
    local what=$1; shift
    total=$((total + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=$((fail + 1)); fi
}

# --explain: family, units, up axis per file.
explain_has() { mdc convert "$rigs/$1" --explain >"$tmp/ex.txt" 2>&1 && grep -q -- "$2" "$tmp/ex.txt"; }
check "mixamo: Mixamo, centimetres" explain_has mixamo.bvh "^naming    Mixamo"
check "mixamo: l_hip from LeftUpLeg" explain_has mixamo.bvh "^l_hip       <- joint mixamorig:LeftUpLeg"
check "xsens: +Z up" explain_has xsens_mvn.bvh "^up        +Z"
check "sfu: inches" explain_has sfu.bvh "^units     inches"
check "unity: mirrored file found" explain_has unity_humanoid.bvh "mirrored"
check "cmu motionbuilder: rest-pose frames dropped" explain_has cmu_motionbuilder.bvh "^frames    dropped 2"
check "unnamed: topology" explain_has unnamed_topology.bvh "two longest bones of the left leg"
check "convert --skeleton mdc17 on a Mixamo rig: refused naming the missing joints" bash -c "mdc convert '$rigs/mixamo.bvh' --skeleton mdc17 --explain 2>&1 | grep -q 'does not fit: missing 17 joint'"

# The printed table is a real table: saved and passed back it gives the same frames.
mdc convert "$rigs/unreal_mannequin.bvh" --explain | sed -n '/^# the table/,$p' | tail -n +2 >"$tmp/ue.map"
mdc convert "$rigs/unreal_mannequin.bvh" --out "$tmp/auto.csv" >/dev/null 2>&1
mdc convert "$rigs/unreal_mannequin.bvh" --skeleton "$tmp/ue.map" --out "$tmp/table.csv" >/dev/null 2>&1
check "explained table = automatic mapping (unreal)" cmp -s "$tmp/auto.csv" "$tmp/table.csv"
check "--skeleton auto = default for a rig no built-in fits" bash -c \
    "mdc convert '$rigs/unreal_mannequin.bvh' --skeleton auto --out '$tmp/a2.csv' >/dev/null && cmp -s '$tmp/auto.csv' '$tmp/a2.csv'"

# --skeleton on the commands that read motion: accepted, and a table that does not fit is
# refused naming what is missing.
check "render takes --skeleton FILE" mdc render "$rigs/unreal_mannequin.bvh" --skeleton "$tmp/ue.map" --out "$tmp/r.svg"
check "imu takes --skeleton auto" bash -c "mdc imu --in '$rigs/xsens_mvn.bvh' --skeleton auto --sensor l_wrist --out '$tmp/i.csv' --quiet"
for cmd in "render $rigs/mixamo.bvh --out $tmp/x.svg" "imu --in $rigs/mixamo.bvh --sensor l_wrist --out $tmp/x.csv"; do
    name=${cmd%% *}
    mdc $cmd --skeleton bandai >/dev/null 2>"$tmp/err.txt"
    check "$name --skeleton bandai on a Mixamo rig: refused naming joint_Root" grep -q "skeleton table 'bandai' does not fit: missing 22 joint(s): joint_Root" "$tmp/err.txt"
done
for cmd in complete compose eval train; do
    mdc $cmd --skeleton no-such-table >/dev/null 2>"$tmp/err.txt"
    check "$cmd knows --skeleton (bad value named)" grep -q "skeleton 'no-such-table' is neither a built-in table" "$tmp/err.txt"
done
for tool in mdc-stream mdc-load; do
    if command -v $tool >/dev/null; then
        $tool --skeleton no-such-table >/dev/null 2>"$tmp/err.txt"
        check "$tool knows --skeleton (bad value named)" grep -q "$tool: --skeleton: skeleton 'no-such-table'" "$tmp/err.txt"
    else
        skip_case "$tool --skeleton" "$tool is not built"
    fi
done

# Not humanoid: exit 2, message names the chain and --skeleton FILE, nothing written.
refused() { # refused FILE TEXT: convert, render and imu each exit 2 naming TEXT, no output
    local ok=0
    mdc convert "$rigs/$1" --out "$tmp/o.json" 2>"$tmp/e1"; [[ $? == 2 ]] || ok=1
    mdc render "$rigs/$1" --out "$tmp/o.svg" 2>"$tmp/e2"; [[ $? == 2 ]] || ok=1
    mdc imu --in "$rigs/$1" --sensor l_wrist --out "$tmp/o.csv" 2>"$tmp/e3"; [[ $? == 2 ]] || ok=1
    for e in "$tmp/e1" "$tmp/e2" "$tmp/e3"; do
        grep -q -- "$2" "$e" && grep -q -- "--skeleton FILE" "$e" || ok=1
    done
    [[ ! -e $tmp/o.json && ! -e $tmp/o.svg && ! -e $tmp/o.csv ]] || ok=1
    return $ok
}
check "no legs: exit 2, names the legs, nothing written" refused bad_no_legs.bvh "no legs found"
check "no arms: exit 2, names the arms, nothing written" refused bad_no_arms.bvh "two arms and a neck"
check "snake: exit 2, no hips, nothing written" refused bad_snake.bvh "found no hips"

# The same for the commands that read clips for the model, and mdc-stream (which tells it
# before connecting): exit 2, the message naming the legs and --skeleton FILE, nothing written.
mdc init --config tiny --seed 3 --out "$tmp/tiny.safetensors" >/dev/null 2>&1
mkdir -p "$tmp/bad" && cp "$rigs/bad_no_legs.bvh" "$tmp/bad/"
model_refuses() { # model_refuses COMMAND...: run with outputs under $tmp/w
    rm -rf "$tmp/w" && mkdir "$tmp/w"
    "$@" >/dev/null 2>"$tmp/err.txt"
    local rc=$?
    [[ $rc == 2 ]] && grep -q "no legs found" "$tmp/err.txt" &&
        grep -q -- "--skeleton FILE" "$tmp/err.txt" && [[ -z $(ls -A "$tmp/w") ]]
}
M=$tmp/tiny.safetensors
check "complete, A without legs: exit 2, nothing written" model_refuses \
    mdc complete --model "$M" --from "$rigs/bad_no_legs.bvh" --to "$rigs/mixamo.bvh" --gap 10 --out "$tmp/w/c.bvh"
check "complete, B without legs: exit 2, nothing written" model_refuses \
    mdc complete --model "$M" --from "$rigs/mixamo.bvh" --to "$rigs/bad_no_legs.bvh" --gap 10 --out "$tmp/w/c.json"
check "compose, a clip without legs: exit 2, nothing written" model_refuses \
    mdc compose --model "$M" "$rigs/mixamo.bvh" --gap 10 "$rigs/bad_no_legs.bvh" --out "$tmp/w/k.json"
check "eval, data without legs: exit 2" model_refuses mdc eval --model "$M" --data "$tmp/bad"
check "train, data without legs: exit 2, no run folder left" model_refuses \
    mdc train --config tiny --data "$tmp/bad" --steps 2 --out "$tmp/w/run"
if command -v mdc-stream >/dev/null; then
    check "mdc-stream, A without legs: exit 2 before connecting, nothing written" model_refuses \
        mdc-stream --server 127.0.0.1:1 --from "$rigs/bad_no_legs.bvh" --to "$rigs/mixamo.bvh" --gap 10 --out "$tmp/w/s.json"
else
    skip_case "mdc-stream, A without legs" "mdc-stream is not built"
fi

skip_summary "$total"
echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
