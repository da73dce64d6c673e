#!/usr/bin/env bash
# scripts/soak.sh - run mdcd under mixed load for N minutes, sampling memory and latency.
#
#   scripts/soak.sh                       10 minutes, report in a temp folder
#   scripts/soak.sh --minutes 2 --out D   2 minutes, keep samples and report in D
#   options: --minutes N (default 10)  --connections C (default 4)  --depth D (default 2)
#            --out DIR  --build DIR (binaries from DIR/{server,clients}; default: PATH, else
#            build/)  --max-growth PCT (exit 1 at or above it; default 5)
#            --reload-every S (SIGHUP every S seconds: the model is reloaded under load, every
#            third time from a corrupt file, which must fail and keep the old model; 0 = never)
#
# Starts mdcd on a free loopback port (--port 0) with an untrained model of the bundled shape
# (`mdc init --config default`), one worker. Load: mdc-load, closed loop, run in 10-s chunks
# back to back (each chunk stops sending after 10 s and waits for what it has in flight, so a
# chunk lasts 10 s plus the longest request), with a weighted mix: gaps 10-250, steps 10-50,
# samples 1-4, some requests with IMU sensors, JSON and binary replies. Every sixth chunk a
# side client also runs: one that sends long requests with --timeout 1 (mdc-load cancels them:
# server outcome `cancelled`) and one killed with SIGKILL 2 s after it starts (disconnects
# mid-request: outcome `disconnected`). Side clients are not in the served/latency figures.
#
# Sampled every 10 s by a separate loop: mdcd's VmRSS and VmHWM (/proc/PID/status), thread
# count, and its /metrics request counters. Per chunk: p50/p99 of the total latency as mdc-load
# measured it (exact over that chunk's requests). Report (table on stdout, soak.json in the
# out folder): requests served (ok), errors by code, violations and lost requests, RSS
# first/baseline/last/max and growth % = (last - baseline) / baseline with the baseline the
# first sample at >= 60 s (after warm-up: first batches run, first cancels and disconnects
# handled, allocator pools grown; the 2nd sample in runs under 2 minutes), also growth from
# the 2nd sample (with --reload-every, growth compares samples taken with one model resident:
# the median of the first three from the baseline on against the median of the last three,
# since a sample taken while two models are resident is one model size higher), p99 per
# chunk and its drift = median p99 of the last 6 chunks / median p99 of chunks 2-7 - 1 (chunk
# 1 is warm-up), the load average before and after.
#
# Exit status: 0 ok; 1 when growth >= --max-growth, any violation or lost request in the main
# load, a request failed on the server, no reload succeeded (with --reload-every), mdcd died,
# or no request was served; 2 usage; 77 tools not built.
set -u
here=$(cd "$(dirname "$0")/.." && pwd)
minutes=10 conns=4 depth=2 out="" build="" max_growth=5 reload_every=0
while (($#)); do
    case $1 in
        --minutes) minutes=$2; shift 2 ;;
        --connections) conns=$2; shift 2 ;;
        --depth) depth=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        --build) build=$2; shift 2 ;;
        --max-growth) max_growth=$2; shift 2 ;;
        --reload-every) reload_every=$2; shift 2 ;;
        -h | --help) sed -n "2,36p" "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "soak.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
[[ $minutes =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "soak.sh: --minutes wants a number" >&2; exit 2; }
[[ $reload_every =~ ^[0-9]+$ ]] || { echo "soak.sh: --reload-every wants whole seconds" >&2; exit 2; }
if [[ -n $build ]]; then
    PATH=$build/server:$build/clients:$PATH
elif ! command -v mdcd >/dev/null; then
    PATH=$here/build/server:$here/build/clients:$PATH
fi
for tool in mdc mdcd mdc-load; do
    command -v $tool >/dev/null || { echo "SKIP: $tool is not built"; exit 77; }
done
py=/usr/bin/python3
[[ -x $py ]] || py=python3
keep=1
if [[ -z $out ]]; then out=$(mktemp -d); keep=0; fi
mkdir -p "$out/chunks"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
    ((keep)) || rm -rf "$out"
}
trap cleanup EXIT

mdc init --config default --seed 7 --out "$out/model.safetensors" >/dev/null || exit 1
cp "$out/model.safetensors" "$out/good.safetensors"
head -c 1000000 "$out/good.safetensors" >"$out/corrupt.safetensors"
mdcd --listen 127.0.0.1 --port 0 --model "$out/model.safetensors" --web_root "$out" \
    --workers 1 >"$out/mdcd.log" 2>&1 &
mdcd_pid=$!
pids+=($mdcd_pid)
port=
for _ in $(seq 1 400); do
    if grep -q 'msg="model loaded"' "$out/mdcd.log" 2>/dev/null; then
        port=$(grep -o 'msg="listening".* port=[0-9]*' "$out/mdcd.log" | grep -o 'port=[0-9]*' | cut -d= -f2)
        [[ -n $port ]] && break
    fi
    sleep 0.05
done
[[ -n $port ]] || { echo "mdcd did not start:"; cat "$out/mdcd.log"; exit 1; }
srv=127.0.0.1:$port

# Mixed requests. Weights favour short ones so a 10-s chunk holds enough requests for a p99.
cat >"$out/mix.json" <<'EOF'
{"requests":[
 {"weight":6,"gap":10,"steps":10,"samples":1,"encoding":"json"},
 {"weight":4,"gap":30,"steps":10,"samples":1,"encoding":"binary"},
 {"weight":3,"gap":30,"steps":10,"samples":1,"sensors":["l_wrist","r_ankle"],"preset":"bmi160","encoding":"json"},
 {"weight":2,"gap":60,"steps":20,"samples":2,"sensors":["head"],"imu_rate":100,"encoding":"binary"},
 {"weight":1,"gap":120,"steps":30,"samples":4,"encoding":"json"},
 {"weight":1,"gap":250,"steps":50,"samples":1,"sensors":["l_wrist"],"encoding":"binary"}
]}
EOF

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
t_start=$(date +%s.%N)
# Sampler: every 10 s, RSS/HWM/threads, the server's request counters, and how many model
# generations are resident: loaded or reloaded and not yet released (2 while a replaced model
# still serves its last requests), plus 1 while a load runs (file bytes and new parameters);
# -1 when that changed while the sample was taken.
models_now() {
    local l=$out/mdcd.log
    # loaded + reloads started - released - reloads failed (a started reload that succeeded is
    # resident; one still running holds its buffers)
    echo $(($(grep -c 'msg="model loaded"\|msg="reloading the model"' "$l") -
            $(grep -c 'msg="model released"\|msg="model reload failed' "$l")))
}
(
    i=0
    while kill -0 $mdcd_pid 2>/dev/null; do
        sleep 10
        i=$((i + 1))
        st=/proc/$mdcd_pid/status
        g0=$(models_now)
        rss=$(awk '/^VmRSS:/{print $2}' $st 2>/dev/null)
        gens=$(models_now)
        ((gens == g0)) || gens=-1
        hwm=$(awk '/^VmHWM:/{print $2}' $st 2>/dev/null)
        thr=$(awk '/^Threads:/{print $2}' $st 2>/dev/null)
        m=$(curl -s --max-time 5 "http://$srv/metrics" 2>/dev/null |
            grep '^mdcd_requests_total' | sed 's/.*outcome="\([a-z_]*\)"} /\1=/' | paste -sd, -)
        [[ -n $rss ]] && printf '%d\t%s\t%s\t%s\t%s\t%s\t%s\n' $i \
            "$(date +%s.%N)" "$rss" "$hwm" "$thr" "$m" "$gens" >>"$out/samples.tsv"
    done
) &
sampler=$!
pids+=($sampler)
# Reloader: SIGHUP every --reload-every seconds; every third reload finds a truncated file
# (the reload must fail and the old model keep serving), the others the good one.
if ((reload_every > 0)); then
    (
        k=0
        while kill -0 $mdcd_pid 2>/dev/null; do
            sleep "$reload_every"
            k=$((k + 1))
            if ((k % 3 == 0)); then src=corrupt; else src=good; fi
            cp "$out/$src.safetensors" "$out/model.safetensors.tmp" &&
                mv "$out/model.safetensors.tmp" "$out/model.safetensors"
            kill -HUP $mdcd_pid 2>/dev/null
        done
    ) &
    reloader=$!
    pids+=($reloader)
fi

end=$($py -c "print($t_start + $minutes * 60)")
n=0 died=0 side=()
while $py -c "import sys,time; sys.exit(0 if time.time() + 5 < $end else 1)"; do
    n=$((n + 1))
    if ((n % 6 == 3)); then
        # Cancels: long requests with a 1-s client timeout (mdc-load sends cancel).
        mdc-load --server "$srv" --connections 1 --requests 2 --gap 250 --steps 50 --samples 4 \
            --timeout 1 --max-error-rate 1 --quiet --json "$out/chunks/cancel_$n.json" \
            >"$out/chunks/cancel_$n.txt" 2>&1 &
        side+=($!)
        # Disconnects: a client killed mid-request.
        (
            mdc-load --server "$srv" --connections 2 --duration 30 --gap 120 --steps 30 \
                --samples 2 --max-error-rate 1 --quiet >/dev/null 2>&1 &
            kpid=$!
            sleep 2
            kill -KILL $kpid
            wait $kpid
        ) 2>/dev/null &
        side+=($!)
    fi
    mdc-load --server "$srv" --connections "$conns" --depth "$depth" --duration 10 \
        --mix "$out/mix.json" --seed $n --timeout 120 --max-error-rate 1 --quiet \
        --json "$out/chunks/c$(printf %03d $n).json" >"$out/chunks/c$(printf %03d $n).txt" 2>&1
    rc=$?
    if ! kill -0 $mdcd_pid 2>/dev/null; then died=1; echo "mdcd died"; break; fi
    ((rc == 4)) && { echo "chunk $n: no connection"; died=1; break; }
done
for p in "${side[@]}"; do wait "$p" 2>/dev/null; done # side clients (not the sampler)
kill -TERM $sampler 2>/dev/null
((reload_every > 0)) && kill -TERM $reloader 2>/dev/null
reloads_ok=$(grep -c 'msg="model reloaded"' "$out/mdcd.log")
reloads_failed=$(grep -c 'msg="model reload failed' "$out/mdcd.log")
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
t_end=$(date +%s.%N)
metrics=$(curl -s --max-time 5 "http://$srv/metrics" | grep '^mdcd_requests_total' |
    sed 's/.*outcome="\([a-z_]*\)"} /\1=/' | paste -sd, -)

$py - "$out" "$t_start" "$t_end" "$load_before" "$load_after" "$max_growth" "$died" \
    "$minutes" "$metrics" "$reload_every" "$reloads_ok" "$reloads_failed" <<'PY'
import glob, json, os, statistics as st, sys
out, t0, t1, lb, la, maxg, died, minutes, metrics = sys.argv[1:10]
reload_every, reloads_ok, reloads_failed = (int(x) for x in sys.argv[10:13])
t0, t1, maxg, died = float(t0), float(t1), float(maxg), int(died)
chunks = []
for f in sorted(glob.glob(os.path.join(out, "chunks", "c[0-9]*.json"))):
    try:
        chunks.append(json.load(open(f)))
    except Exception:
        chunks.append(None)
served = errors = viol = lost = timeouts = sent = 0
by_code = {}
p99s, p50s, rows = [], [], []
bad_chunks = 0
for i, c in enumerate(chunks, 1):
    if c is None:
        bad_chunks += 1
        continue
    r = c["requests"]
    sent += r["sent"]; served += r["ok"]; errors += r["errors"]
    viol += r["violations"]; lost += r["lost"]; timeouts += r["timeouts"]
    for k, v in c.get("errors_by_code", {}).items():
        by_code[k] = by_code.get(k, 0) + v
    tot = c["latency_ms"]["total"]
    p50s.append(tot["p50"]); p99s.append(tot["p99"])
    rows.append((i, c["throughput"]["seconds"], r["ok"], r["errors"], tot["p50"], tot["p99"]))
samples = []
for line in open(os.path.join(out, "samples.tsv")) if os.path.exists(os.path.join(out, "samples.tsv")) else []:
    p = line.rstrip("\n").split("\t")
    samples.append({"i": int(p[0]), "t": float(p[1]) - t0, "rss_kb": int(p[2]),
                    "hwm_kb": int(p[3]), "threads": int(p[4]), "outcomes": p[5] if len(p) > 5 else "",
                    "models": int(p[6]) if len(p) > 6 and p[6] else 1})
rss = [s["rss_kb"] for s in samples]
# Baseline: the first sample at >= 60 s (after warm-up and the first round of side clients,
# whose first cancels/disconnects grow the allocator's pools once); runs shorter than that
# fall back to the 2nd sample. Growth from the 2nd sample is reported too.
growth = growth2 = None
bi = next((k for k, s in enumerate(samples) if s["t"] >= 60.0), 1)
if bi >= len(rss) - 1:
    bi = 1
if len(rss) >= 2:
    growth2 = 100.0 * (rss[-1] - rss[1]) / rss[1]
    growth = 100.0 * (rss[-1] - rss[bi]) / rss[bi]
# With reloads, a sample can fall while the old and the new model are both resident (the old
# one until its last request ends), one model size higher. Growth then compares like with
# like: samples with one model resident, the median of the first three from the baseline on
# against the median of the last three. Not the lowest: requests in flight add to a sample,
# and the sample right after a reload can fall below the steady state (the old model's pages
# just returned to the system, the allocator's arenas not yet grown back: 35.6 MB between
# 37.5-38.7 MB in one loaded run), so one outlier either way moves neither median; a leak
# raises both the middle and the end.
trough = None
one = [s["rss_kb"] for s in samples[bi:] if s["models"] == 1]
if len(one) >= 4:
    t0k, t1k = st.median(one[:3]), st.median(one[-3:])
    trough = 100.0 * (t1k - t0k) / t0k
if reload_every and trough is not None:
    growth = trough
def med(xs):
    return st.median(xs) if xs else None
early = p99s[1:7] if len(p99s) >= 8 else p99s[:len(p99s) // 2]
late = p99s[-6:] if len(p99s) >= 8 else p99s[len(p99s) // 2:]
drift = None
if early and late and med(early) > 0:
    drift = 100.0 * (med(late) / med(early) - 1)
srv_out = dict(kv.split("=") for kv in metrics.split(",") if "=" in kv)
rep = {
    "minutes": float(minutes), "wall_s": round(t1 - t0, 1), "chunks": len(chunks),
    "load_average_before": lb, "load_average_after": la,
    "requests": {"sent": sent, "served": served, "errors": errors, "violations": viol,
                 "lost": lost, "timeouts": timeouts, "errors_by_code": by_code,
                 "unreadable_chunks": bad_chunks},
    "server_outcomes": {k: int(v) for k, v in srv_out.items()},
    "reloads": {"every_s": reload_every, "ok": reloads_ok, "failed": reloads_failed},
    "rss_kb": {"first": rss[0] if rss else None, "second": rss[1] if len(rss) > 1 else None,
               "baseline": rss[bi] if len(rss) > 1 else None,
               "baseline_t_s": round(samples[bi]["t"], 1) if len(rss) > 1 else None,
               "last": rss[-1] if rss else None, "max": max(rss) if rss else None,
               "growth_pct_from_baseline": round(growth, 2) if growth is not None else None,
               "growth_pct_from_2nd_sample": round(growth2, 2) if growth2 is not None else None,
               "growth_pct_one_model": round(trough, 2) if trough is not None else None,
               "hwm_last": samples[-1]["hwm_kb"] if samples else None, "samples": len(rss)},
    "latency_total_ms": {"p50_per_chunk": [round(x, 1) for x in p50s],
                         "p99_per_chunk": [round(x, 1) for x in p99s],
                         "p99_median_early": med(early), "p99_median_late": med(late),
                         "p99_drift_pct": round(drift, 1) if drift is not None else None,
                         "p99_min": min(p99s) if p99s else None, "p99_max": max(p99s) if p99s else None},
    "samples": samples,
}
json.dump(rep, open(os.path.join(out, "soak.json"), "w"), indent=1)
print("soak: %.1f min, %d chunks, load average %s -> %s" % (float(minutes), len(chunks), lb, la))
print("%5s %7s %5s %6s %9s %9s" % ("chunk", "secs", "ok", "errors", "p50 ms", "p99 ms"))
for r in rows:
    print("%5d %7.1f %5d %6d %9.1f %9.1f" % r)
print("%5s %7s %9s %9s %8s %7s" % ("samp", "t s", "RSS kB", "HWM kB", "threads", "models"))
for s in samples:
    print("%5d %7.1f %9d %9d %8d %7d" % (s["i"], s["t"], s["rss_kb"], s["hwm_kb"], s["threads"],
                                          s["models"]))
print("requests served %d of %d sent; errors %d %s; violations %d; lost %d" %
      (served, sent, errors, json.dumps(by_code), viol, lost))
print("server outcomes (incl. side clients): %s" % json.dumps(rep["server_outcomes"]))
if reload_every:
    print("SIGHUP every %d s: %d reloads ok, %d failed as meant (truncated file)" %
          (reload_every, reloads_ok, reloads_failed))
if rss:
    if trough is not None: print("RSS with one model resident, median of 3 (baseline on vs last): growth %.2f%%" % trough)
    print("RSS kB first %d, 2nd sample %s, baseline %s (sample at %s s), last %d, max %d; "
          "growth from baseline %s%% (from the 2nd sample %s%%)" %
          (rss[0], rss[1] if len(rss) > 1 else "-", rss[bi] if len(rss) > 1 else "-",
           "%.0f" % samples[bi]["t"] if len(rss) > 1 else "-", rss[-1], max(rss),
           "%.2f" % growth if growth is not None else "-",
           "%.2f" % growth2 if growth2 is not None else "-"))
if drift is not None:
    print("p99 ms: median early %.1f, late %.1f, drift %+.1f%% (range %.1f..%.1f)" %
          (med(early), med(late), drift, min(p99s), max(p99s)))
fail = []
if died: fail.append("mdcd died or refused connections")
if served == 0: fail.append("no request served")
if viol or lost: fail.append("%d violations, %d lost" % (viol, lost))
if bad_chunks: fail.append("%d chunk reports unreadable" % bad_chunks)
if reload_every and reloads_ok == 0: fail.append("no reload succeeded")
if srv_out.get("failed", "0") != "0": fail.append("%s requests failed on the server" % srv_out["failed"])
if growth is None: fail.append("fewer than 2 RSS samples")
elif growth >= maxg: fail.append("RSS growth %.2f%% >= %.1f%%" % (growth, maxg))
print("report: %s" % os.path.join(out, "soak.json"))
if fail:
    print("SOAK FAILED: " + "; ".join(fail))
    sys.exit(1)
print("SOAK OK")
PY
