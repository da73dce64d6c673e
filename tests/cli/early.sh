#!/usr/bin/env bash
# Early frames on the command line: mdc eval --early K:E[:L] scores the mode (the line that
# says so, the JSON fields, a result that differs from the whole window and equal runs for
# equal seeds), its bad values with their messages and exit codes, and mdc-load's --early.
set -u
data=${MDC_SHARED_DIR:-../shared}/data
dir=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
a=$dir/dataset-1_walk_normal_001.bvh
b=$dir/dataset-1_run_normal_001.bvh
if [[ ! -f $a || ! -f $b ]]; then
    echo "SKIP: $data is absent (needs the Bandai clips)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1
fail=0
check() {
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=1; fi
}
mdc init --config tiny --seed 3 --out "$tmp/tiny.safetensors" >/dev/null
run() { # OUT ARGS...
    local o=$1
    shift
    mdc eval --model "$tmp/tiny.safetensors" --data "$a" --data "$b" --split all --gap 9 \
        --samples 2 --steps 8 --windows 4 --seed 5 --no-mmatch --no-zero --quiet "$@" \
        >"$tmp/$o" 2>"$tmp/$o.err"
}
run whole --json
check "whole window exits 0" "[[ $? == 0 ]]"
run early --json --early 3:4:100
check "early exits 0" "[[ $? == 0 ]]"
run early2 --json --early 3:4:100
check "early JSON names the mode" "grep -q '\"early_steps\": 3, \"early_frames\": 4' '$tmp/early'"
check "whole-window JSON has no early fields" "! grep -q early_steps '$tmp/whole'"
check "early scores differ from the whole window" \
    "! cmp -s <(grep 'method.: .model' '$tmp/whole' | sed 's/\"wall_s\": [0-9.]*//') <(grep 'method.: .model' '$tmp/early' | sed 's/\"wall_s\": [0-9.]*//')"
check "equal seeds, equal early scores" \
    "cmp -s <(sed 's/\"wall_s\": [0-9.e+-]*//' '$tmp/early') <(sed 's/\"wall_s\": [0-9.e+-]*//' '$tmp/early2')"
run table --early 3:4
check "the table says what was committed" \
    "grep -q 'early frames: the first 4 gap frames committed after 3 of 8 steps (level 50 of 1000)' '$tmp/table'"

# bad values: usage errors (2) before anything runs, the transition's own range at run time
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --early 3 >/dev/null 2>"$tmp/e1"
check "--early without a colon: exit 2" "[[ $? == 2 ]]"
check "  and says what it expects" "grep -q 'expected STEPS:FRAMES such as 10:20' '$tmp/e1'"
mdc eval --model "$tmp/tiny.safetensors" --data "$a" --early 0:4 >/dev/null 2>"$tmp/e2"
check "--early 0:4: exit 2" "[[ $? == 2 ]]"
run big --early 8:4
check "--early with K = steps fails" "[[ $? != 0 ]]"
check "  naming the steps left" "grep -q 'no step is left to finish the rest (at most 7)' '$tmp/big.err'"
run wide --early 3:9
check "--early with E = gap fails" "[[ $? != 0 ]]"
check "  naming the frames left" "grep -q 'leave none of the first window' '$tmp/wide.err'"

if command -v mdc-load >/dev/null; then
    mdc-load --early 10 --requests 1 >/dev/null 2>"$tmp/l1"
    check "mdc-load --early 10: exit 2" "[[ $? == 2 ]]"
    check "  with its message" "grep -q 'expected STEPS:FRAMES such as 10:30, or on' '$tmp/l1'"
fi
exit $fail
