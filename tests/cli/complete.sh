#!/usr/bin/env bash
# mdc init + mdc complete end to end on real clips: output frame counts, the known frames of A
# and B reproduced, sample files, and the error paths (missing file, gap too long, bad flag).
set -u
data=${MDC_SHARED_DIR:-../shared}/data
a=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh
b=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_normal_001.bvh
if [[ ! -f $a || ! -f $b ]]; then
    echo "SKIP: $data is absent (needs the Bandai clips)"
    exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
total=0
check() {
    total=$((total + 1))
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi
}

mdc init --config tiny --seed 3 --out "$tmp/tiny.safetensors" >/dev/null 2>&1
# The tiny config has its own window; use the paper window for realistic frame counts.
mdc init --config paper --seed 3 --out "$tmp/paper.safetensors" >/dev/null
check "init wrote a model" "[[ -s $tmp/paper.safetensors ]]"

mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap 40 --steps 5 \
    --samples 2 --seed 9 --out "$tmp/t.csv" --quiet >"$tmp/log" 2>&1
rc=$?
check "complete exits 0" "[[ $rc == 0 ]]"
check "sample 0 written" "[[ -s $tmp/t.csv ]]"
check "sample 1 written" "[[ -s $tmp/t_s1.csv ]]"
# 20 frames of A + 40 generated + 15 of B = 75 data rows plus a header.
check "75 frames in the CSV" "[[ \$(grep -vc '^#' $tmp/t.csv) == 76 ]]"
# The first 20 rows are A's frames: convert A to CSV at 50 Hz and compare its last 20 rows.
mdc convert --in "$a" --rate 50 --out "$tmp/a.csv" >/dev/null 2>&1
check "A's tail reproduced" "diff <(grep -v '^#' $tmp/a.csv | tail -n 20 | cut -d, -f3-) \
    <(grep -v '^#' $tmp/t.csv | sed -n '2,21p' | cut -d, -f3-) >/dev/null"
# Same seed, same bits.
mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap 40 --steps 5 \
    --seed 9 --out "$tmp/u.csv" --quiet >/dev/null 2>&1
check "same seed reproduces sample 0" "cmp -s $tmp/t.csv $tmp/u.csv"

mdc complete --model "$tmp/paper.safetensors" --from "$tmp/none.bvh" --to "$b" --gap 10 \
    --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "missing input: exit 1" "[[ $rc == 1 ]]"
check "missing input: message names the file" "grep -q none.bvh $tmp/err"
# Gaps longer than one window chain windows: 500 frames -> 6 stages of 5 steps.
mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap 500 --steps 5 \
    --out "$tmp/long.csv" >"$tmp/log" 2>&1
rc=$?
check "chained gap of 500: 535 frames, 30 steps" "[[ $rc == 0 ]] && [[ \$(grep -vc '^#' $tmp/long.csv) == 536 ]] && grep -q '30 steps' $tmp/log"
mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap 5000 \
    --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "gap beyond the limit: exit 1 with a reason" "[[ $rc == 1 ]] && grep -q 'out of range' $tmp/err"
mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap x --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "bad flag value: exit 2" "[[ $rc == 2 ]] && grep -q 'expected an integer' $tmp/err"
mdc complete --model "$tmp/none.safetensors" --from "$a" --to "$b" --gap 10 --out "$tmp/x.csv" 2>"$tmp/err"
rc=$?
check "missing model: exit 1" "[[ $rc == 1 ]]"


# Placement of B (--place, as mdc compose): a CMU walk into a Bandai walk, two recordings whose
# worlds have nothing to do with each other.
cmu=$data/cmu/train/07/07_01.bvh
if [[ -f $cmu ]]; then
    pc() { mdc complete --model "$tmp/paper.safetensors" --from "$cmu" --to "$a" --gap 40 --steps 3 \
        --seed 1 "$@"; }
    pc --place none --out "$tmp/pn.json" --report "$tmp/pn.report.json" --quiet >"$tmp/pn.log" 2>&1
    rc=$?
    check "--place none: exit 0, a warning that B starts far from A's end" \
        "[[ $rc == 0 ]] && grep -q 'warning: clip B starts .* m from where A ends.*--place align' $tmp/pn.log"
    pc --out "$tmp/pa.json" --report "$tmp/pa.report.json" --quiet >"$tmp/pa.log" 2>&1
    rc=$?
    check "default (align): exit 0, no warning" "[[ $rc == 0 ]] && ! grep -q warning $tmp/pa.log"
    check "reports are JSON with placement, distance and layout" "python3 - $tmp/pn.report.json $tmp/pa.report.json <<'PY'
import json, sys
n, a = (json.load(open(p)) for p in sys.argv[1:3])
assert n['place'] == 'none' and a['place'] == 'align', (n['place'], a['place'])
assert n['warning'] and a['warning'] is None
assert a['apart']['distance_m'] < 2.0 < n['apart']['distance_m'], (a['apart'], n['apart'])
assert a['samples'][0]['layout'] == [20, 40, 15], a['samples'][0]['layout']
PY"
    check "layout beside the output" "grep -q '\"counts\": \\[20, 40, 15\\]' $tmp/pa_layout.json"
    pc --whole --out "$tmp/pw.csv" --quiet >"$tmp/pw.log" 2>&1
    nw=$(grep -vc '^#' "$tmp/pw.csv")
    na=$(mdc convert --in "$cmu" --rate 50 --out "$tmp/cmu50.csv" >/dev/null 2>&1; grep -vc '^#' "$tmp/cmu50.csv")
    nb=$(mdc convert --in "$a" --rate 50 --out "$tmp/a50.csv" >/dev/null 2>&1; grep -vc '^#' "$tmp/a50.csv")
    check "--whole: all of A, the gap and all of B ($nw rows = $na + 40 + $nb - 1 headers)" \
        "[[ $nw == \$(( na + 40 + nb - 1 )) ]]"
    mdc render "$tmp/pw.csv" --frames 8 --out "$tmp/pw.svg" >"$tmp/pwr.log" 2>&1
    check "mdc render takes the layout from beside the motion" "grep -q 'layout coloured from .*pw_layout.json' $tmp/pwr.log"
fi
pc2() { mdc complete --model "$tmp/paper.safetensors" --from "$a" --to "$b" --gap 40 --steps 3 "$@"; }
pc2 --place sideways --out "$tmp/bad1.json" >"$tmp/bad.log" 2>&1
rc=$?
check "--place sideways: exit 2, names the choices, nothing written" \
    "[[ $rc == 2 && ! -e $tmp/bad1.json ]] && grep -q 'expected align, translate or none' $tmp/bad.log"
pc2 --report "$tmp/no/such/r.json" --out "$tmp/bad2.json" >"$tmp/bad.log" 2>&1
rc=$?
check "--report in a missing folder: exit 2, nothing written" \
    "[[ $rc == 2 && ! -e $tmp/bad2.json ]] && grep -q 'report' $tmp/bad.log"
passed=$(( total - fail ))
echo "$passed passed, $fail failed"
[[ $fail == 0 ]]
