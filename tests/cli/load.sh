#!/usr/bin/env bash
# mdc-load against a real mdcd on loopback: closed and open loop, a weighted JSON/binary mix
# with IMU, the JSON report's numbers checked against each other and against the daemon's own
# /metrics counters, errors by code under overload (busy), client timeouts, a server that is
# down, and the histogram's self-test (percentiles within 1/128 of the exact order statistics).
set -u
for tool in mdc mdcd mdc-load; do
    if ! command -v $tool >/dev/null; then
        echo "SKIP: $tool is not built (needs MDC_BUILD_SERVER and libwebsockets)"
        exit 77
    fi
done
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
total=0
check() {
    total=$((total + 1))
    if eval "$2"; then echo "ok      $1"; else echo "not ok  $1"; fail=$((fail + 1)); fi
}
start_mdcd() { # LOG MODEL [flags...]: sets $port
    local log=$1 model=$2
    shift 2
    mdcd --listen 127.0.0.1 --port 0 --model "$model" --web_root "$tmp" "$@" >"$log" 2>&1 &
    pids+=($!)
    port=
    for _ in $(seq 1 200); do
        if grep -q 'msg="model loaded"' "$log" 2>/dev/null; then
            port=$(grep -o 'msg="listening".* port=[0-9]*' "$log" | grep -o 'port=[0-9]*' | cut -d= -f2)
            [[ -n $port ]] && return 0
        fi
        sleep 0.05
    done
    echo "mdcd did not start:"; cat "$log"
    exit 1
}
# jq-free JSON reads with the system python
jget() { /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval('d'+sys.argv[2]))" "$1" "$2"; }

mdc-load --self-test >"$tmp/st" 2>&1
rc=$?
cat "$tmp/st"
check "self-test: histogram within 1/128, checker flags 7 kinds of broken streams" "[[ $rc == 0 ]]"

mdc init --config tiny --seed 4 --out "$tmp/tiny.safetensors" >/dev/null
start_mdcd "$tmp/mdcd.log" "$tmp/tiny.safetensors" --workers 1
srv=127.0.0.1:$port

# --- closed loop: 4 connections, 200 requests, JSON, one sensor
mdc-load --server "$srv" --connections 4 --requests 200 --gap 8 --steps 10 --sensor l_wrist \
    --json "$tmp/c.json" >"$tmp/c.txt" 2>&1
rc=$?
sed 's/^/    /' "$tmp/c.txt"
check "closed loop: exit 0" "[[ $rc == 0 ]]"
check "200 sent, 200 ok, no errors or violations" \
    "[[ \$(jget $tmp/c.json \"['requests']['ok']\") == 200 && \$(jget $tmp/c.json \"['requests']['violations']\") == 0 && \$(jget $tmp/c.json \"['requests']['errors']\") == 0 ]]"
check "200 total-latency samples in the histogram" "[[ \$(jget $tmp/c.json \"['latency_ms']['total']['count']\") == 200 ]]"
check "percentiles ordered p50 <= p90 <= p99 <= p99.9 <= max" "/usr/bin/python3 - $tmp/c.json <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))['latency_ms']
ok = all(h['p50'] <= h['p90'] <= h['p99'] <= h['p99_9'] <= h['max'] and h['min'] <= h['p50'] for h in d.values())
ok = ok and d['first_frame']['p50'] <= d['total']['p50']
sys.exit(0 if ok else 1)
PY"
# Frames: 200 requests x 15 frames (4 + 8 + 3); throughput = ok / seconds.
check "frames counted: 200 x 15 = 3000 (frames/s x seconds)" "/usr/bin/python3 - $tmp/c.json <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))['throughput']
f = t['frames_per_s'] * t['seconds']; r = t['requests_per_s'] * t['seconds']
print('    frames %.1f, requests %.1f' % (f, r))
sys.exit(0 if abs(f - 3000) < 1 and abs(r - 200) < 0.1 else 1)
PY"
# The daemon counted the same requests (ok outcomes and frames).
metrics=$(curl -s "http://$srv/metrics" 2>/dev/null || true)
if [[ -n $metrics ]]; then
    okm=$(echo "$metrics" | grep -E '^mdcd_requests_total\{outcome="done"\}' | awk '{print $2}')
    echo "    server: mdcd_requests_total{outcome=\"done\"} = ${okm:-?}"
    check "the server counted 200 done requests" "[[ ${okm:-0} == 200 ]]"
fi

# --- open loop with a weighted mix: binary + IMU (bmi160) and JSON with 2 samples
cat >"$tmp/mix.json" <<'MIX'
{"requests":[
  {"weight":3,"gap":8,"steps":10,"encoding":"binary","sensors":["l_wrist","pelvis"],"preset":"bmi160","imu_rate":100},
  {"weight":1,"gap":5,"steps":20,"samples":2,"encoding":"json"}]}
MIX
mdc-load --server "$srv" --connections 8 --open --rate 60 --duration 2 --mix "$tmp/mix.json" \
    --json "$tmp/o.json" >"$tmp/o.txt" 2>&1
rc=$?
sed 's/^/    /' "$tmp/o.txt"
check "open loop: exit 0" "[[ $rc == 0 ]]"
check "open loop: about 120 arrivals in 2 s at 60/s (Poisson: 80..160)" "/usr/bin/python3 - $tmp/o.json <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print('    sent %d ok %d, imu rows/s %.0f' % (d['requests']['sent'], d['requests']['ok'], d['throughput']['imu_rows_per_s']))
sys.exit(0 if 80 <= d['requests']['sent'] <= 160 and d['requests']['ok'] == d['requests']['sent'] and d['throughput']['imu_rows_per_s'] > 0 else 1)
PY"
# --- contexts from a motion the model generates itself (no files, no synthetic walk)
mdc-load --server "$srv" --motion model --connections 2 --requests 20 --gap 8 --steps 5 \
    >"$tmp/m.txt" 2>&1
rc=$?
check "--motion model: exit 0, the model's motion used" "[[ $rc == 0 ]] && grep -q 'the model generated a 9-frame motion' $tmp/m.txt && grep -q '20 ok' $tmp/m.txt"
echo '{"requests":[{"gapp":8}]}' >"$tmp/badmix.json"
mdc-load --server "$srv" --mix "$tmp/badmix.json" 2>"$tmp/err"
rc=$?
check "a typo in the mix file: exit 3 naming the field" "[[ $rc == 3 ]] && grep -q \"'gapp'\" $tmp/err"
mdc-load --server "$srv" --open --requests 3 2>"$tmp/err"
rc=$?
check "--open without --rate: exit 2" "[[ $rc == 2 ]]"

# --- errors: a clip shorter than the model's context is refused (unsupported) for every request
printf '{"rate":50,"frames":[%s,%s]}\n' "$(/usr/bin/python3 -c 'print([[0,0.9,0]]*17)')" \
    "$(/usr/bin/python3 -c 'print([[0,0.9,0.01]]*17)')" >"$tmp/short.json"
mdc-load --server "$srv" --requests 5 --gap 8 --from "$tmp/short.json" --to "$tmp/short.json" \
    --json "$tmp/e.json" >/dev/null 2>&1
rc=$?
check "refused requests: exit 1, errors_by_code.unsupported == 5" \
    "[[ $rc == 1 && \$(jget $tmp/e.json \"['errors_by_code'].get('unsupported', 0)\") == 5 ]]"

# --- overload: a slow model, one at a time, a queue of one: busy errors are counted
mdc init --config default --seed 1 --out "$tmp/default.safetensors" >/dev/null
start_mdcd "$tmp/mdcd2.log" "$tmp/default.safetensors" --workers 1 --max_batch 1 \
    --max_samples 1 --queue_size 1
srv2=127.0.0.1:$port
mdc-load --server "$srv2" --connections 6 --requests 12 --gap 20 --steps 200 \
    --max-error-rate 1 --json "$tmp/b.json" >"$tmp/b.txt" 2>&1
rc=$?
sed 's/^/    /' "$tmp/b.txt"
check "overload: exit 0 with --max-error-rate 1" "[[ $rc == 0 ]]"
check "overload: busy errors counted, the rest ok, none lost" "/usr/bin/python3 - $tmp/b.json <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); r = d['requests']
busy = d['errors_by_code'].get('busy', 0)
sys.exit(0 if busy > 0 and r['ok'] > 0 and r['ok'] + r['errors'] == 12 and r['lost'] == 0 and r['violations'] == 0 else 1)
PY"
# --- a client timeout: the request is cancelled and counted as client_timeout
mdc-load --server "$srv2" --requests 1 --gap 60 --steps 1000 --timeout 0.5 --json "$tmp/t.json" \
    >/dev/null 2>&1
rc=$?
check "client timeout: exit 1, errors_by_code.client_timeout == 1" \
    "[[ $rc == 1 && \$(jget $tmp/t.json \"['errors_by_code'].get('client_timeout', 0)\") == 1 ]]"

# --- a drain under load: the server loses nothing. Requests sent while the drain ends get no
# answer before the close; they are "never accepted", not "lost" (which fails the run).
start_mdcd "$tmp/mdcd3.log" "$tmp/default.safetensors" --workers 1 --drain_timeout 5
srv3=127.0.0.1:$port
drain_pid=${pids[-1]}
mdc-load --server "$srv3" --connections 8 --requests 1000000 --gap 8 --steps 20 \
    --max-error-rate 1 --json "$tmp/drain.json" >"$tmp/drain.txt" 2>&1 &
load_pid=$!
sleep 1.5
kill -TERM "$drain_pid"
wait "$load_pid"
rc=$?
wait "$drain_pid"
sed 's/^/    /' "$tmp/drain.txt"
check "drain: none lost, every request ok, refused or never accepted (mdc-load exit $rc)" \
    "[[ $rc == 0 ]] && /usr/bin/python3 - $tmp/drain.json <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))['requests']
sys.exit(0 if r['lost'] == 0 and r['violations'] == 0 and r['ok'] > 0 and
         r['ok'] + r['errors'] + r['never_accepted'] == r['sent'] else 1)
PY"
check "drain: the daemon ended no accepted request as failed" \
    "! grep -q 'outcome=failed' $tmp/mdcd3.log && grep -q 'msg=\"exit\" code=0' $tmp/mdcd3.log"

# --- nobody listening
mdc-load --server 127.0.0.1:1 --requests 3 2>"$tmp/err" >/dev/null
rc=$?
check "server down: exit 4 (got $rc: $(tail -1 $tmp/err))" "[[ $rc == 4 ]] && grep -q 'is mdcd running' $tmp/err"
mdc-load --help | grep -q 'p99.9'
check "--help explains the report" "[[ $? == 0 ]]"

echo "$((total - fail)) passed, $fail failed"
[[ $fail == 0 ]]
