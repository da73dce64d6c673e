#!/usr/bin/env bash
# mdc-stream --compose against a real mdcd on loopback, checked against `mdc compose`: four
# Bandai clips of different actions through the daemon (streamed part by part) and through the
# offline command with the same model, seed and gaps give byte-identical motion CSVs, IMU
# rows and BVH; --place reaches the server; a clip too short for the context is refused
# naming it (exit 6); a bad --gaps list is a usage error (exit 2).
set -u
for tool in mdc mdcd mdc-stream; do
    if ! command -v $tool >/dev/null; then
        echo "SKIP: $tool is not built (needs MDC_BUILD_SERVER and libwebsockets)"
        exit 77
    fi
done
data=${MDC_SHARED_DIR:-../shared}/data
d1=$data/bandai/Bandai-Namco-Research-Motiondataset-1/data
d2=$data/bandai/Bandai-Namco-Research-Motiondataset-2/data
walk=$d1/dataset-1_walk_normal_001.bvh
bow=$d1/dataset-1_bow_normal_001.bvh
run=$d1/dataset-1_run_normal_001.bvh
wave=$d2/dataset-2_wave-right-hand_normal_001.bvh
if [[ ! -f $walk || ! -f $bow || ! -f $wave || ! -f $run ]]; then
    echo "SKIP: $data is absent (needs the Bandai clips)"
    exit 77
fi
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
check() { if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi; }

mdc init --config default --seed 5 --out "$tmp/m.safetensors" >/dev/null
mdcd --listen 127.0.0.1 --port 0 --model "$tmp/m.safetensors" --web_root "$tmp" --workers 1 \
    >"$tmp/mdcd.log" 2>&1 &
pids+=($!)
port=
for _ in $(seq 1 200); do
    port=$(grep -o 'msg="listening".* port=[0-9]*' "$tmp/mdcd.log" 2>/dev/null | grep -o 'port=[0-9]*' | cut -d= -f2)
    grep -q 'msg="model loaded"' "$tmp/mdcd.log" && [[ -n $port ]] && break
    sleep 0.05
done
[[ -n $port ]] || { echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1; }
srv=127.0.0.1:$port

# The same composition through the daemon and offline.
mdc-stream --server "$srv" --compose "$walk" "$bow" "$wave" "$run" --gaps 30,45,60 --steps 6 \
    --seed 2 --sensor l_wrist --sensor pelvis --imu-rate 100 --out "$tmp/s.csv" 2>"$tmp/err"
rc=$?
sed 's/^/    /' "$tmp/err"
check "mdc-stream --compose exits 0" "[[ $rc == 0 ]]"
mdc compose --model "$tmp/m.safetensors" "$walk" --gap 30 "$bow" --gap 45 "$wave" --gap 60 "$run" \
    --steps 6 --seed 2 --sensor l_wrist --sensor pelvis --out "$tmp/c.csv" --quiet >"$tmp/log" 2>&1
check "mdc compose exits 0" "[[ $? == 0 ]]"
layout=$(sed -n 's/^layout //p' "$tmp/log")
check "the daemon reports the offline layout ($layout)" "grep -q \"layout (clip, gap, clip, ...) $layout\$\" $tmp/err"
check "motion CSV byte-identical to mdc compose" "cmp -s $tmp/s.csv $tmp/c.csv"
check "IMU rows identical to mdc compose (ideal sensors)" \
    "diff -q <(grep -v '^#' $tmp/s_imu.csv) <(grep -v '^#' $tmp/c_imu.csv) >/dev/null"
mdc-stream --server "$srv" --compose "$walk" "$bow" --gaps 40 --steps 4 --seed 3 --place none \
    --binary --out "$tmp/n.bvh" --quiet 2>"$tmp/err"
rc=$?
mdc compose --model "$tmp/m.safetensors" "$walk" --gap 40 "$bow" --steps 4 --seed 3 --place none \
    --rig none --out "$tmp/o.bvh" --quiet >/dev/null 2>&1
check "--place none, binary encoding, BVH: identical to mdc compose --place none (rc $rc)" \
    "[[ $rc == 0 ]] && cmp -s $tmp/n.bvh $tmp/o.bvh"

# Refusals
head -6 "$tmp/c.csv" >"$tmp/short5.csv" # header + 5 frames at 50 Hz; the model needs 20
mdc-stream --server "$srv" --compose "$walk" "$tmp/short5.csv" "$bow" --gaps 20 --steps 2 \
    --out "$tmp/x.csv" --quiet 2>"$tmp/err"
rc=$?
check "a clip shorter than the context: exit 6 naming clip 1 (got $rc: $(cat $tmp/err))" \
    "[[ $rc == 6 ]] && grep -q 'unsupported: clip 1:' $tmp/err"
mdc-stream --server "$srv" --compose "$walk" "$bow" "$wave" --gaps 20,x --out "$tmp/x.csv" \
    --quiet 2>"$tmp/err"
rc=$?
check "bad --gaps: exit 2 (got $rc: $(cat $tmp/err))" "[[ $rc == 2 ]]"
mdc-stream --server "$srv" --compose "$walk" --gaps 20 --out "$tmp/x.csv" --quiet 2>"$tmp/err"
rc=$?
check "one clip: exit 2 (got $rc)" "[[ $rc == 2 ]]"
check "no output after a refusal" "[[ ! -e $tmp/x.csv ]]"
exit $((fail > 0))
