#!/usr/bin/env bash
# tests/cli/quality.sh - `mdc quality`, the real-motion reference of mdcd's quality figures,
# on clips made here (the run on ../shared/data is tests/cli/prometheus.sh's):
#   - a motionless clip: every figure 0 in every window; the window count is the layout's
#     (tiny model: his 4 + gap 9 + fut 3 frames, one window every 9 frames);
#   - a walk whose feet slide along the floor: skating 1 in every window, seams > 0;
#   - --gap/--stride change the windows; a layout no clip holds fails (exit 1);
#   - usage errors exit 2, an unreadable model 1, --help 0.
set -u
fail=0 passed=0 failed=0
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
for tool in mdc /usr/bin/python3; do
    if ! command -v $tool >/dev/null; then
        echo "SKIP: $tool not found"
        exit 77
    fi
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# gen_clip N SPEED: 17 joints at 50 Hz, every joint moving forward at SPEED m/s, feet at 0.08 m
gen_clip() {
    awk -v n="$1" -v speed="$2" 'BEGIN {
      split("0 0.90 0 -0.13 0.90 0 -0.13 0.50 0 -0.13 0.08 0 0.13 0.90 0 0.13 0.50 0 0.13 0.08 0 0 1.10 0 0 1.35 0 0 1.50 0.05 0 1.65 0 0.18 1.35 0 0.20 1.10 0 0.22 0.85 0 -0.18 1.35 0 -0.20 1.10 0 -0.22 0.85 0", r, " ");
      printf "{\"rate\":50,\"frames\":[";
      for (i = 0; i < n; i++) {
        printf "%s[", i ? "," : "";
        for (j = 0; j < 17; j++)
          printf "%s[%.5f,%.5f,%.5f]", j ? "," : "", r[j*3+1], r[j*3+2], r[j*3+3] + speed * i / 50.0;
        printf "]";
      }
      printf "]}\n";
    }'
}
mkdir -p "$tmp/still" "$tmp/walk"
gen_clip 60 0 >"$tmp/still/still.json"
gen_clip 60 1.0 >"$tmp/walk/walk.json"
mdc init --config tiny --out "$tmp/m.safetensors" >/dev/null
get() { # get FILE KEY [SUB]: a value of the JSON report
    /usr/bin/python3 -c 'import json, sys
v = json.load(open(sys.argv[1]))
for k in sys.argv[2:]: v = v[k]
print(v)' "$@" 2>/dev/null
}

mdc quality --model "$tmp/m.safetensors" --data "$tmp/still/still.json" --json >"$tmp/still.txt" 2>"$tmp/err"
check "motionless clip: runs" test $? -eq 0
cat "$tmp/still.txt"
check "motionless clip: (60 - 16) / 9 + 1 = 5 windows of 4 + 9 + 3" \
    test "$(get "$tmp/still.txt" windows) $(get "$tmp/still.txt" his) $(get "$tmp/still.txt" gap) $(get "$tmp/still.txt" fut)" = "5 4 9 3"
zero=1
for f in seam_pos seam_vel seam_acc floor_depth floor_below skating; do
    [[ $(get "$tmp/still.txt" $f max) == 0 ]] || zero=0
done
check "motionless clip: every figure 0" test $zero = 1
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" --json >"$tmp/walk.txt" 2>"$tmp/err"
check "sliding walk: runs" test $? -eq 0
check "sliding walk: skating 1 in every window (p50 and max)" \
    test "$(get "$tmp/walk.txt" skating p50) $(get "$tmp/walk.txt" skating max)" = "1 1"
check "sliding walk: no floor penetration" test "$(get "$tmp/walk.txt" floor_depth max)" = 0
# 1 m/s at 50 Hz: 2 cm a frame, the position jump at a seam; velocity and acceleration constant
check "sliding walk: seam position jump 0.02 m (p95)" \
    /usr/bin/python3 -c "import sys; sys.exit(abs($(get "$tmp/walk.txt" seam_pos p95) - 0.02) > 1e-4)"
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" --gap 20 --stride 5 --json >"$tmp/g.txt" 2>&1
check "--gap 20 --stride 5: (60 - 27) / 5 + 1 = 7 windows" test "$(get "$tmp/g.txt" windows)" = 7
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" >"$tmp/table.txt" 2>&1
check "table output ends with the six quality_p95_* config lines" \
    test "$(grep -c '^quality_p95_[a-z_]* = ' "$tmp/table.txt")" = 6
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" --gap 60 >"$tmp/out" 2>"$tmp/err"
code=$?
check "a layout no clip holds: exit 1 ($(head -1 "$tmp/err"))" test $code -eq 1
mdc quality --model "$tmp/m.safetensors" >/dev/null 2>&1
check "no --data: exit 2" test $? -eq 2
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" --split nope >/dev/null 2>&1
check "bad --split: exit 2" test $? -eq 2
mdc quality --model "$tmp/m.safetensors" --data "$tmp/walk/walk.json" --frobnicate 1 >/dev/null 2>&1
check "unknown option: exit 2" test $? -eq 2
mdc quality --model "$tmp/none.safetensors" --data "$tmp/walk/walk.json" >/dev/null 2>&1
check "missing model: exit 1" test $? -eq 1
mdc quality --help >/dev/null
check "--help: exit 0" test $? -eq 0
echo "$passed passed, $failed failed"
exit $fail
