#!/usr/bin/env bash
# tests/cli/info.sh - `mdc info` parameter counts and file reading, `mdc bench` output shape.
#
# The counts are the published ones: MDC-Net 16,838,704, HumanMAC 28,401,712.
# --model reads a file written by Python (tests/ref fixtures), and refuses a truncated copy
# with a message. `mdc info` with no option describes the default model: in the build tree
# the source's models/default.safetensors, in an installed layout (mdc copied to
# PREFIX/bin) PREFIX/share/mdcd/models/default.safetensors, and with none there it exits 1
# naming the path. `mdc bench` on the tiny config must write one well-formed JSON line per
# batch size.
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    cli_ran=$((cli_ran + 1))
    if "$@"; then echo "ok      $what"; else echo "not ok  $what"; fail=1; fi
}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}

mdc info --config paper >"$tmp/paper.txt" 2>&1
check "paper: exit 0" test $? -eq 0
check "paper: 16,838,704 parameters" grep -q "^parameters: 16,838,704 (summed over 103 tensors; config formula 16,838,704)" "$tmp/paper.txt"
check "paper: breakdown one block 3,940,352" grep -q "one block *3,940,352" "$tmp/paper.txt"
check "paper: non-block 1,077,296" grep -q "non-block total *1,077,296" "$tmp/paper.txt"
mdc info --config humanmac >"$tmp/hm.txt" 2>&1
check "humanmac: 28,401,712 parameters" grep -q "^parameters: 28,401,712" "$tmp/hm.txt"
check "humanmac: one block 3,415,552" grep -q "one block *3,415,552" "$tmp/hm.txt"
check "humanmac: 8 blocks" grep -q "mdc.n_blocks *8" "$tmp/hm.txt"
mdc info --config default >"$tmp/def.txt" 2>&1
check "default: traj51 layout" grep -q "mdc.layout *traj51" "$tmp/def.txt"
mdc info --config paper --tensors >"$tmp/t.txt" 2>&1
check "--tensors lists the gate" grep -q "temporal_decoder_blocks.3.feature_fusion_gate.0.weight *(512, 1024)" "$tmp/t.txt"

mdc info --config nosuch >"$tmp/bad.txt" 2>&1
check "unknown config: exit 2" test $? -eq 2
check "unknown config: names it" grep -q "unknown config 'nosuch'" "$tmp/bad.txt"

fx="$src/tests/ref/fixtures/tiny_weights.safetensors"
if [ -f "$fx" ]; then
    mdc info --model "$fx" >"$tmp/m.txt" 2>&1
    check "--model fixture: exit 0" test $? -eq 0
    check "--model fixture: tiny count" grep -q "^parameters: 46,448" "$tmp/m.txt"
    head -c 3000 "$fx" >"$tmp/trunc.safetensors"
    mdc info --model "$tmp/trunc.safetensors" >"$tmp/tr.txt" 2>&1
    check "--model truncated: exit 1" test $? -eq 1
    check "--model truncated: says so" grep -q "truncated" "$tmp/tr.txt"
else
    skip_case "--model checks" "$fx absent"
fi

# No option: the default model, where the build tree or the install layout puts it.
model="$src/models/default.safetensors"
if [ -f "$model" ]; then
    mdc info >"$tmp/none.txt" 2>&1
    check "no option: exit 0" test $? -eq 0
    check "no option: the source tree's models/default.safetensors" \
        grep -qx "model: $(realpath "$model")" "$tmp/none.txt"
    check "no option: the bundled model's 4,373,043 parameters, not the paper's" \
        grep -q "^parameters: 4,373,043 " "$tmp/none.txt"
    mkdir -p "$tmp/prefix/bin" "$tmp/prefix/share/mdcd/models"
    cp "$(command -v mdc)" "$tmp/prefix/bin/mdc"
    "$tmp/prefix/bin/mdc" info >"$tmp/noinst.txt" 2>&1
    check "installed, no model: exit 1" test $? -eq 1
    check "installed, no model: names the path and --config paper" \
        grep -q "no installed default model at $tmp/prefix/bin/../share/mdcd/models/default.safetensors; .*--config paper" "$tmp/noinst.txt"
    cp "$src/tests/ref/fixtures/tiny_weights.safetensors" "$tmp/prefix/share/mdcd/models/default.safetensors" 2>/dev/null ||
        cp "$model" "$tmp/prefix/share/mdcd/models/default.safetensors"
    "$tmp/prefix/bin/mdc" info >"$tmp/inst.txt" 2>&1
    check "installed: exit 0" test $? -eq 0
    check "installed: PREFIX/share/mdcd/models/default.safetensors" \
        grep -qx "model: $(realpath "$tmp/prefix/share/mdcd/models/default.safetensors")" "$tmp/inst.txt"
else
    skip_case "no-option checks" "$model absent"
fi
mdc info --config paper >"$tmp/p2.txt" 2>&1
check "--config paper: unchanged (config: paper, 16,838,704)" \
    bash -c "grep -qx 'config: paper' '$tmp/p2.txt' && cmp -s '$tmp/p2.txt' '$tmp/paper.txt'"

mdc bench --config tiny --batches 1,3 --reps 2 --warmup 1 --threads 1 --json "$tmp/b.json" >"$tmp/b.txt" 2>&1
check "bench: exit 0" test $? -eq 0
check "bench: two JSON lines" test "$(wc -l <"$tmp/b.json")" -eq 2
check "bench: fields" grep -q '"case":"step".*"batch":3.*"ms_per_step":.*"sgemm_gflops":.*"ratio"' "$tmp/b.json"
check "bench: table" grep -q "sgemm GFLOP/s" "$tmp/b.txt"
mdc bench --case nosuch >/dev/null 2>&1
check "bench: unknown case exit 2" test $? -eq 2

skip_summary
exit $fail
