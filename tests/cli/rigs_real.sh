#!/usr/bin/env bash
# tests/cli/rigs_real.sh - the automatic rig mapping on real exporters' BVH files
# (tests/data/rigs/real, see its README for sources and licences), judged by
# scripts/check-rigs.sh from the converted frames: standing height, the named left on the
# body's own left of its front (from how knees and elbows bend), the feet on the floor, and
# the family and units --explain states. The check can fail: the walk's own table with its
# sides swapped, or read in inches, must be caught. Files that may not be committed are checked too when
# a local folder holds them ($MDC_RIGS_LOCAL, default out/rigs-real in the source tree):
# every one must map (none wrong or refused). Skipped (77) when no file is there at all.
set -u
command -v mdc >/dev/null || { echo "SKIP: mdc is not built"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: python3 is not installed"; exit 77; }
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
real=$src/tests/data/rigs/real
local_dir=${MDC_RIGS_LOCAL:-$src/out/rigs-real}
check_rigs=$src/scripts/check-rigs.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
shopt -s nullglob
committed=("$real"/*.bvh)
local_files=()
[[ -d $local_dir ]] && local_files=("$local_dir"/*.bvh)
if [[ ${#committed[@]} == 0 && ${#local_files[@]} == 0 ]]; then
    echo "SKIP: no real BVH file in $real or $local_dir"
    exit 77
fi
fail=0
total=0
check() { # check DESCRIPTION COMMAND...
    local what=$1; shift
    total=$((total + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=$((fail + 1)); fi
}
row() { grep "^$1 " "$tmp/real.txt"; }

if [[ ${#committed[@]} -gt 0 ]]; then
    bash "$check_rigs" --assert "$real" >"$tmp/real.txt" 2>&1
    rc=$?
    cat "$tmp/real.txt"
    check "check-rigs --assert passes on the ${#committed[@]} committed files" test "$rc" = 0
    check "biovision_example: Biovision names, inches, +Y" bash -c \
        "grep -E '^biovision_example.bvh +Biovision +inches +\\+Y ' '$tmp/real.txt' >/dev/null"
    check "cmu_01_01: CMU MotionBuilder-friendly, ASF units" bash -c \
        "grep -E '^cmu_01_01.bvh +CMU_cgspeed_MotionBuilder-friendly +ASF +\\+Y ' '$tmp/real.txt' >/dev/null"
    check "bvhtoolbox_walk01: centimetres, +Y" bash -c \
        "grep -E '^bvhtoolbox_walk01.bvh +[^ ]+ +centimetres +\\+Y ' '$tmp/real.txt' >/dev/null"
    check "biovision_example: not taken for a mirrored file" bash -c \
        "! mdc convert '$real/biovision_example.bvh' --explain | grep -q mirrored"

    # The check itself can fail: the walk's own automatic table with the sides swapped puts
    # the named left on the body's right; read in inches instead of centimetres, the walker
    # is 2.54 times too tall.
    mdc convert "$real/bvhtoolbox_walk01.bvh" --explain | sed -n '/^# the table/,$p' |
        tail -n +2 >"$tmp/auto.map"
    sed -e 's/^l_/TMP_/' -e 's/^r_/l_/' -e 's/^TMP_/r_/' "$tmp/auto.map" >"$tmp/swapped.map"
    sed -e 's/^scale .*/scale 0.0254/' "$tmp/auto.map" >"$tmp/inches.map"
    mkdir "$tmp/one" && cp "$real/bvhtoolbox_walk01.bvh" "$tmp/one/"
    caught() { # caught MAP PATTERN: check-rigs --assert with MAP exits 1 and prints PATTERN
        bash "$check_rigs" --assert --skeleton "$1" "$tmp/one" >"$tmp/neg.txt" 2>&1
        local rc=$?
        cat "$tmp/neg.txt"
        [[ $rc == 1 ]] && grep -E "$2" "$tmp/neg.txt" >/dev/null
    }
    check "the walk's own table passes" bash "$check_rigs" --assert --skeleton "$tmp/auto.map" "$tmp/one"
    check "sides swapped in the table: caught (l/r 0.00)" caught "$tmp/swapped.map" '^bvhtoolbox_walk01.bvh .* 0\.00 .* WRONG'
    check "inches for centimetres: caught (too tall)" caught "$tmp/inches.map" '^bvhtoolbox_walk01.bvh .* 4\.[0-9]+ .* WRONG'
fi

if [[ ${#local_files[@]} -gt 0 ]]; then
    bash "$check_rigs" "$local_dir" >"$tmp/local.txt" 2>&1
    cat "$tmp/local.txt"
    check "local files in $local_dir: none wrong or refused" grep -q " 0 wrong or refused" "$tmp/local.txt"
else
    echo "note: no local folder $local_dir; only the committed files were checked"
fi

echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
