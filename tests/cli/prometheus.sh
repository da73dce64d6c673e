#!/usr/bin/env bash
# tests/cli/prometheus.sh - deploy/prometheus/ rules and the quality series of /metrics.
#
#  1. `promtool check rules` accepts deploy/prometheus/mdcd.rules.yml and `promtool test rules`
#     passes its unit tests (mdcd.rules.test.yml: each alert fires on one instance and not on
#     another).
#  2. A real scrape: mdcd (tiny random model, loopback, port 0, quality_generations 2) serves
#     6 requests of 2 samples from mdc-load; /metrics then has generation 1 current, 12
#     transitions scored, every quality histogram with count 12 and cumulative buckets, every
#     above-p95 counter (6 figures) between 0 and 12, the p95 gauges equal to the config's,
#     queue capacity and workers; `promtool check metrics` accepts the exposition; every mdcd_
#     metric the rules name is in it.
#  3. Reloads (SIGHUP, the same file): generation 2 current and 1 previous, new transitions
#     count under 2 only; after a third load generation 1's series are gone (2 kept).
#     Then a live Prometheus (the Debian package's server, loopback, scraping every second)
#     loads the rules: every rule evaluates on the real series without error, the recorded
#     current / previous shares have 6 figures in [0, 1], the current generation's scored
#     count is what was sent.
#  4. The quality_p95_* defaults are what `mdc quality` derives from ../shared/data now
#     (skipped when the data is absent).
# Skips the promtool parts (77 when nothing else could run) when promtool is absent (Debian
# package prometheus).
set -u
fail=0 passed=0 failed=0
. "$(dirname "$0")/lib/skips.sh"
. "$(dirname "$0")/lib/mdcd.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { skip_summary $((passed + failed)); echo "$passed passed, $failed failed"; exit $fail; }
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
rules=$src/deploy/prometheus/mdcd.rules.yml
# MDC_PROMTOOL overrides the lookup (MDC_PROMTOOL= runs the test as on a machine without it)
promtool=${MDC_PROMTOOL-$(command -v promtool || true)}
tmp=$(mktemp -d)
pid=""
ppid=""
cleanup() {
    [[ -n $pid ]] && { kill -KILL "$pid" && wait "$pid"; } 2>/dev/null
    [[ -n $ppid ]] && { kill -KILL "$ppid" && wait "$ppid"; } 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT

# ---- 1. the rules
if [[ -n $promtool ]]; then
    "$promtool" check rules "$rules" >"$tmp/check.txt" 2>&1
    check "promtool check rules deploy/prometheus/mdcd.rules.yml" test $? -eq 0
    sed 's/^/    /' "$tmp/check.txt"
    (cd "$src/deploy/prometheus" && "$promtool" test rules mdcd.rules.test.yml) >"$tmp/test.txt" 2>&1
    check "promtool test rules deploy/prometheus/mdcd.rules.test.yml" test $? -eq 0
    sed 's/^/    /' "$tmp/test.txt"
else
    skip_case "promtool check rules" "promtool not installed (Debian package prometheus)"
    skip_case "promtool test rules" "promtool not installed (Debian package prometheus)"
fi

# ---- 2. a real scrape
for tool in mdc mdcd mdc-load; do
    if ! command -v $tool >/dev/null; then
        skip_case "real scrape" "$tool not on PATH"
        finish
    fi
done
mdc init --config tiny --out "$tmp/m.safetensors" >/dev/null
OPENBLAS_NUM_THREADS=1 mdcd --model "$tmp/m.safetensors" --listen 127.0.0.1 --port 0 \
    --web-root "$tmp/none" --quality-generations 2 --queue-size 77 >/dev/null 2>"$tmp/mdcd.log" &
pid=$!
port=$(mdcd_port "$tmp/mdcd.log" 200) || { echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1; }
scrape() { # scrape FILE: /metrics into FILE
    timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
        printf "GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" >&3 &&
        cat <&3' "$port" 2>/dev/null | tr -d '\r' | sed '1,/^$/d' >"$1"
}
val() { # val FILE SERIES: the value of that exact series, or "absent"
    awk -v s="$2" '$1 == s { print $2; found = 1 } END { if (!found) print "absent" }' "$1"
}
timeout 60 mdc-load --server "127.0.0.1:$port" --requests 6 --samples 2 --steps 5 --quiet \
    --json "$tmp/load.json" >"$tmp/load.txt" 2>&1
ok=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["requests"]["ok"])' \
    "$tmp/load.json" 2>/dev/null)
check "6 requests of 2 samples served (ok: ${ok:-none})" test "$ok" = 6
scrape "$tmp/m1.txt"
check "mdcd_model_generation 1" test "$(val "$tmp/m1.txt" mdcd_model_generation)" = 1
check "generation 1 is current" \
    test "$(val "$tmp/m1.txt" 'mdcd_quality_generation{generation="1",role="current"}')" = 1
check "12 transitions scored under generation 1" \
    test "$(val "$tmp/m1.txt" 'mdcd_transitions_scored_total{generation="1"}')" = 12
check "mdcd_queue_capacity 77, mdcd_workers 1" \
    test "$(val "$tmp/m1.txt" mdcd_queue_capacity) $(val "$tmp/m1.txt" mdcd_workers)" = "77 1"
# every quality histogram: count 12, buckets cumulative and ending at the count, sum >= 0
cat >"$tmp/hist.awk" <<'AWK'
# input: one exposition; checks the histograms named in H (space-separated) for generation G
BEGIN { n = split(H, hs, " ") }
{
    for (i = 1; i <= n; i++) {
        h = hs[i]
        if (index($1, h "_bucket{generation=\"" G "\"") == 1) {
            if ($2 + 0 < last[h]) bad = bad " " h ":not-cumulative"
            last[h] = $2 + 0; nb[h]++
            if ($1 ~ /le="\+Inf"/) inf[h] = $2 + 0
        } else if ($1 == h "_count{generation=\"" G "\"}") cnt[h] = $2 + 0
        else if ($1 == h "_sum{generation=\"" G "\"}") { sum[h] = $2 + 0; hassum[h] = 1 }
    }
}
END {
    for (i = 1; i <= n; i++) {
        h = hs[i]
        if (nb[h] < 5 || cnt[h] != C || inf[h] != C || !hassum[h] || sum[h] < 0)
            bad = bad " " h ":buckets=" nb[h] ",count=" cnt[h] ",inf=" inf[h] ",sum=" sum[h]
        mean = C ? sum[h] / C : 0
        printf "    %s{generation=\"%s\"}: %d buckets, count %d, mean %.4g\n", h, G, nb[h], cnt[h], mean
        if (h ~ /_ratio$/ && (mean < 0 || mean > 1)) bad = bad " " h ":mean-outside-0..1"
    }
    if (bad != "") { print "    bad:" bad; exit 1 }
}
AWK
hists="mdcd_transition_seam_position_meters mdcd_transition_seam_velocity_meters_per_second
mdcd_transition_seam_acceleration_meters_per_second_squared mdcd_transition_floor_depth_meters
mdcd_transition_floor_below_ratio mdcd_transition_skating_ratio"
awk -v H="$(echo $hists)" -v G=1 -v C=12 -f "$tmp/hist.awk" "$tmp/m1.txt" >"$tmp/hist1.txt"
check "6 quality histograms for generation 1: count 12, cumulative buckets, sane means" test $? -eq 0
cat "$tmp/hist1.txt"
above_ok=1
for f in seam_pos seam_vel seam_acc floor_depth floor_below skating; do
    v=$(val "$tmp/m1.txt" "mdcd_transition_above_p95_total{figure=\"$f\",generation=\"1\"}")
    echo "    above p95, $f: $v of 12"
    [[ $v =~ ^[0-9]+$ && $v -le 12 ]] || above_ok=0
done
check "above-p95 counters for all 6 figures, each 0..12" test $above_ok = 1
# the p95 gauges are the config's (the defaults: the effective config says them)
mdcd --print-config >"$tmp/conf.txt"
p95_ok=1
for f in seam_pos seam_vel seam_acc floor_depth floor_below skating; do
    c=$(sed -n "s/^quality_p95_$f = //p" "$tmp/conf.txt")
    g=$(val "$tmp/m1.txt" "mdcd_transition_quality_p95{figure=\"$f\"}")
    awk -v a="$c" -v b="$g" 'BEGIN { exit !(b != "absent" && a + 0 == b + 0) }' || p95_ok=0
done
check "mdcd_transition_quality_p95 gauges = the config's quality_p95_*" test $p95_ok = 1
if [[ -n $promtool ]]; then
    "$promtool" check metrics <"$tmp/m1.txt" >"$tmp/lint.txt" 2>&1
    check "promtool check metrics accepts the exposition" test $? -eq 0 -a ! -s "$tmp/lint.txt"
    sed 's/^/    /' "$tmp/lint.txt"
else
    skip_case "promtool check metrics" "promtool not installed (Debian package prometheus)"
fi
missing=""
for m in $(grep -o 'mdcd_[a-z0-9_]*' "$rules" | sort -u); do
    grep -q "^$m[ {]" "$tmp/m1.txt" || grep -q "^${m}_bucket{" "$tmp/m1.txt" || missing="$missing $m"
done
check "every mdcd_ metric the rules use is exported${missing:+ (missing:$missing)}" test -z "$missing"

# ---- 3. reloads: generations kept and dropped
reloads() { grep -c 'msg="model loaded"\|msg="model reloaded"' "$tmp/mdcd.log"; }
wait_gen() { # wait_gen N: until mdcd_model_generation is N (5 s)
    for _ in $(seq 100); do
        scrape "$tmp/g.txt"
        [[ $(val "$tmp/g.txt" mdcd_model_generation) == "$1" ]] && return 0
        sleep 0.05
    done
    return 1
}
kill -HUP "$pid"
check "SIGHUP: generation 2" wait_gen 2
timeout 60 mdc-load --server "127.0.0.1:$port" --requests 2 --samples 1 --steps 5 --quiet >/dev/null 2>&1
scrape "$tmp/m2.txt"
check "generation 2 current, 1 previous" \
    test "$(val "$tmp/m2.txt" 'mdcd_quality_generation{generation="2",role="current"}') $(val "$tmp/m2.txt" 'mdcd_quality_generation{generation="1",role="previous"}')" = "1 1"
check "new transitions count under generation 2 (2), generation 1 stays at 12" \
    test "$(val "$tmp/m2.txt" 'mdcd_transitions_scored_total{generation="2"}') $(val "$tmp/m2.txt" 'mdcd_transitions_scored_total{generation="1"}')" = "2 12"
kill -HUP "$pid"
check "SIGHUP again: generation 3" wait_gen 3
scrape "$tmp/m3.txt"
check "quality_generations 2: generation 1's series dropped, 2 previous, 3 current" \
    test "$(grep -c 'generation="1"' "$tmp/m3.txt") $(val "$tmp/m3.txt" 'mdcd_quality_generation{generation="2",role="previous"}') $(val "$tmp/m3.txt" 'mdcd_quality_generation{generation="3",role="current"}')" = "0 1 1"
# ---- 3b. the rules on a live Prometheus scraping this mdcd (generation 3 current, 2 previous)
prom=${MDC_PROMETHEUS-$(command -v prometheus || true)}
if [[ -n $prom ]] && command -v curl >/dev/null; then
    pp=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    printf '%s\n' "global: {scrape_interval: 1s, evaluation_interval: 1s}" \
        "rule_files: [\"$rules\"]" "scrape_configs:" "  - job_name: mdcd" \
        "    static_configs: [{targets: [\"127.0.0.1:$port\"]}]" >"$tmp/prometheus.yml"
    "$prom" --config.file="$tmp/prometheus.yml" --storage.tsdb.path="$tmp/tsdb" \
        --web.listen-address="127.0.0.1:$pp" --log.level=warn >"$tmp/prom.log" 2>&1 &
    ppid=$!
    api() { curl -s --max-time 5 "http://127.0.0.1:$pp/api/v1/$1"; }
    value() { # value QUERY: the value of its one series, or nothing
        api "query?query=$1" | /usr/bin/python3 -c '
import json, sys
r = json.load(sys.stdin)["data"]["result"]
print(r[0]["value"][1] if len(r) == 1 else "")' 2>/dev/null
    }
    up=""
    for _ in $(seq 200); do
        curl -sf --max-time 1 "http://127.0.0.1:$pp/-/ready" >/dev/null && up=1 && break
        sleep 0.1
    done
    check "a live Prometheus on 127.0.0.1:$pp loads the rules and scrapes mdcd" test -n "$up"
    timeout 60 mdc-load --server "127.0.0.1:$port" --requests 5 --samples 2 --steps 5 --quiet \
        >/dev/null 2>&1
    # until a scrape and an evaluation have seen generation 3's 10 transitions (20 s)
    cur=""
    for _ in $(seq 100); do
        cur=$(value mdcd:transitions_scored:current)
        [[ $cur == 10 ]] && break
        sleep 0.2
    done
    check "recorded mdcd:transitions_scored:current = 10 (generation 3; got ${cur:-none})" test "$cur" = 10
    sleep 2 # two more evaluations of every group
    api rules >"$tmp/rules.json"
    /usr/bin/python3 -c '
import json, sys
groups = json.load(open(sys.argv[1]))["data"]["groups"]
rules = [r for g in groups for r in g["rules"]]
bad = ["%s: %s" % (r["name"], r.get("lastError")) for r in rules if r.get("health") != "ok"]
print(len(rules), len(bad))
for b in bad: print("   ", b)' "$tmp/rules.json" >"$tmp/health.txt" 2>&1
    read -r n_rules n_bad <"$tmp/health.txt"
    check "all ${n_rules:-?} rules evaluate on the real series without error (failing: ${n_bad:-?})" \
        test "${n_rules:-0}" = 13 -a "${n_bad:-1}" = 0
    tail -n +2 "$tmp/health.txt"
    shares() { # shares RULE: "figure=value" per series, on one line
        api "query?query=$1" | /usr/bin/python3 -c '
import json, sys
for x in json.load(sys.stdin)["data"]["result"]:
    print("%s=%s" % (x["metric"].get("figure"), x["value"][1]))' 2>/dev/null | sort | tr '\n' ' '
    }
    sc=$(shares mdcd:transition_above_p95:share_current)
    sp=$(shares mdcd:transition_above_p95:share_previous)
    echo "    share above p95, current (generation 3): $sc"
    echo "    share above p95, previous (generation 2): $sp"
    check "share_current and share_previous: 6 figures each, in [0, 1]" /usr/bin/python3 -c '
import sys
ok = True
for s in sys.argv[1:]:
    kv = dict(x.split("=") for x in s.split())
    ok &= len(kv) == 6 and all(0 <= float(v) <= 1 for v in kv.values())
sys.exit(not ok)' "$sc" "$sp"
    sat=$(value mdcd:queue_saturation:ratio)
    check "recorded mdcd:queue_saturation:ratio is 0 when idle (got ${sat:-none})" test "$sat" = 0
    kill -TERM "$ppid"
    wait "$ppid"
    ppid=""
else
    skip_case "live Prometheus" "prometheus or curl not installed (Debian packages prometheus, curl)"
fi

kill -TERM "$pid"
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
wait "$pid"
check "mdcd exits 0 after SIGTERM" test $? -eq 0
pid=""

# ---- 4. the defaults are real motion's p95, as `mdc quality` derives them
data=$src/../shared/data
if [[ -d $data/cmu && -d $data/bandai && -f $src/models/default.safetensors ]]; then
    timeout 120 mdc quality --model "$src/models/default.safetensors" --data "$data/cmu" \
        --data "$data/bandai" >"$tmp/q.txt" 2>"$tmp/q.err"
    check "mdc quality on ../shared/data runs" test $? -eq 0
    grep '^#' "$tmp/q.txt" | sed 's/^/    /'
    same=1
    for f in seam_pos seam_vel seam_acc floor_depth floor_below skating; do
        d=$(sed -n "s/^quality_p95_$f = //p" "$tmp/q.txt")
        c=$(sed -n "s/^quality_p95_$f = //p" "$tmp/conf.txt")
        awk -v a="$d" -v b="$c" 'BEGIN { exit !(a != "" && a + 0 == b + 0) }' || { same=0; echo "    $f: derived $d, default $c"; }
    done
    check "the quality_p95_* defaults equal what mdc quality derives from ../shared/data" test $same = 1
else
    skip_case "p95 defaults against ../shared/data" "../shared/data or models/default.safetensors absent"
fi
finish
