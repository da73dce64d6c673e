#!/usr/bin/env bash
# The viewer's motion code and exports (clients/web/motion.js, run under node) against core:
# real CMU and Bandai clips as core's motion JSON read to the same 17 joint positions as
# `mdc convert` writes in CSV (within 1e-5 m; CSV prints 6 decimals), and the page's BVH export
# reads back through core unchanged. The page maps no BVH itself (core does: web_bvh.sh).
set -u
command -v node >/dev/null || { echo "SKIP: node is not installed"; exit 77; }
command -v mdc >/dev/null || { echo "SKIP: mdc is not built"; exit 77; }
data=${MDC_SHARED_DIR:-../shared}/data
cmu=$data/cmu/train/03/03_01.bvh
ban=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh
t=$(dirname "$0")/../e2e/motion.test.mjs
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
. "$(dirname "$0")/lib/skips.sh"
total=0
check() {
    total=$((total + 1))
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi
}
check "built-in synthetic clips" "node $t synthetic"
if [[ -f $cmu && -f $ban ]]; then
    for clip in "$cmu" "$ban"; do
        name=$(basename "$clip" .bvh)
        mdc convert --in "$clip" --out "$tmp/$name.core.json" >/dev/null 2>&1 &&
            mdc convert --in "$clip" --out "$tmp/$name.core.csv" >/dev/null 2>&1 &&
            node "$t" convert "$tmp/$name.core.json" "$tmp/$name.js"
        check "$name: page reads core's JSON to core's positions" "node $t compare $tmp/$name.core.csv $tmp/$name.js.csv 1e-5"
        mdc convert --in "$tmp/$name.js.bvh" --out "$tmp/$name.rt.csv" >/dev/null 2>&1
        check "$name: page BVH export read back by core" "node $t compare $tmp/$name.js.csv $tmp/$name.rt.csv 1e-5"
    done
else
    skip_case "real clips (page reader = core)" "$data is absent"
fi
skip_summary "$total"
echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
