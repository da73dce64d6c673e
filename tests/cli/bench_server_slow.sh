#!/usr/bin/env bash
# Smoke run of scripts/bench-server.sh (label slow, about 30-70 s): a bounded version of the
# serving benchmark (5 steps, 8 measured requests per case, 200 idle connections) must run
# end to end and write a summary.json whose figures are consistent: every request ok, the
# 1/8/32 cases with positive rates, 4 chunks each with in-process samples around them and
# the median paired ratio judged, the server's mean batch within 1..C and growing with the
# clients, queue <= first frame <= total at p50, every idle connection answered, the drain
# exiting 0 and a PASS/MISS per target. It checks the benchmark works, not the speed
# targets (those need the full run on a quiet machine: docs/PERFORMANCE.md).
set -u
here=$(cd "$(dirname "$0")" && pwd)
mdc_path=$(command -v mdc) || { echo "SKIP: mdc is not on PATH (run through ctest)"; exit 77; }
export MDC_BUILD_DIR=$(cd "$(dirname "$mdc_path")/.." && pwd)
command -v python3 >/dev/null || { echo "SKIP: needs python3"; exit 77; }
command -v curl >/dev/null || { echo "SKIP: needs curl"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

bash "$here/../../scripts/bench-server.sh" --steps 5 --requests 8 --idle 200 \
    --out "$tmp/out" >"$tmp/table.md" 2>"$tmp/log"
rc=$?
cat "$tmp/table.md"
if [[ $rc != 0 ]]; then
    echo "not ok  bench-server.sh exited $rc"
    tail -n 30 "$tmp/log"
    exit 1
fi
python3 - "$tmp/out/summary.json" "$tmp/table.md" <<'EOF'
import json, math, sys
s = json.load(open(sys.argv[1]))
table = open(sys.argv[2]).read()
fails = 0
def check(name, cond, detail=""):
    global fails
    print(("ok      " if cond else "not ok  ") + name + (f" ({detail})" if detail else ""))
    fails += 0 if cond else 1

check("OpenBLAS core named", s["openblas_core"] not in ("", "?"), s["openblas_core"])
runs = s["complete_runs"]
check("mdc complete sampled before and after every chunk", len(runs) == 5 and all(r["sampling_s"] > 0 for r in runs),
      f"{len(runs)} runs")
cases = {c["connections"]: c for c in s["served"]}
check("cases 1, 8, 32", sorted(cases) == [1, 8, 32])
for n, c in sorted(cases.items()):
    check(f"{n} clients: every request ok", c["errors"] == 0 and c["requests_ok"] >= 8,
          f"{c['requests_ok']} ok, {c['errors']} errors")
    check(f"{n} clients: rate positive and finite",
          c["transitions_per_s"] > 0 and math.isfinite(c["transitions_per_s"]),
          f"{c['transitions_per_s']:.2f}/s")
    pr = c["paired_ratios"]
    check(f"{n} clients: {c['chunks']} paired ratios, the median judged",
          len(pr) == c["chunks"] == 4 and all(r > 0 and math.isfinite(r) for r in pr)
          and abs(c["ratio"] - sorted(pr)[1] / 2 - sorted(pr)[2] / 2) < 1e-9,
          " ".join(f"{r:.2f}" for r in pr))
    check(f"{n} clients: in-process samples around every chunk",
          len(c["reference_transitions_per_s_samples"]) == 5 and len(c["bench_ms_per_step_samples"]) == 5)
    check(f"{n} clients: mean batch in 1..{n}", 1 <= c["server_mean_batch"] <= n + 1e-9,
          f"{c['server_mean_batch']:.2f}")
    L = c["latency_ms_median_over_chunks"]
    check(f"{n} clients: queue <= first frame <= total (p50)",
          L["queue_wait"]["p50"] <= L["first_frame"]["p50"] + 1 and
          L["first_frame"]["p50"] <= L["total"]["p50"] + 1e-9,
          f"{L['queue_wait']['p50']} / {L['first_frame']['p50']} / {L['total']['p50']} ms")
check("batching forms: mean batch at 32 clients > at 1",
      cases[32]["server_mean_batch"] > cases[1]["server_mean_batch"],
      f"{cases[1]['server_mean_batch']:.2f} -> {cases[32]['server_mean_batch']:.2f}")
i = s["idle"]
check("idle: all connected and answered", i["connected"] == i["wanted"] == 200 and i["hello_replies"] == 200,
      f"{i['connected']} connected, {i['hello_replies']} hellos")
check("idle: the server saw them and released them",
      i["server_connections_seen"] == 200 and i["server_connections_after_close"] == 0,
      f"{i['server_connections_seen']} then {i['server_connections_after_close']}")
check("idle: RSS figures read", i["rss_kb_before"] > 0 and i["rss_kb_open"] > 0,
      f"{i['rss_kb_before']} -> {i['rss_kb_open']} kB")
check("drain exits 0", s["drain_exit"] == 0, str(s["drain_exit"]))
for n, c in sorted(cases.items()):
    e = c["early"]
    check(f"{n} clients, early frames: every request ok", e["errors"] == 0 and e["requests_ok"] >= 8,
          f"{e['requests_ok']} ok, {e['errors']} errors")
    L = e["latency_ms_median_over_chunks"]
    check(f"{n} clients, early frames: first frame before the total (p50)",
          L["first_frame"]["p50"] <= L["total"]["p50"] + 1e-9,
          f"{L['first_frame']['p50']} / {L['total']['p50']} ms")
    f = c["early_fifo"]
    check(f"{n} clients, early frames without latency scheduling: every request ok",
          f["errors"] == 0 and f["requests_ok"] >= 8, f"{f['requests_ok']} ok, {f['errors']} errors")
check("six targets judged", len(s["targets"]) == 6 and all(isinstance(t["ok"], bool) for t in s["targets"]))
check("table has a verdict per target", table.count("PASS") + table.count("MISS") >= 6)
sys.exit(1 if fails else 0)
EOF
