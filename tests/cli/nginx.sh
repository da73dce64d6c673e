#!/usr/bin/env bash
# tests/cli/nginx.sh - Debian's nginx on loopback in front of two mdcd instances
# (deploy/nginx/mdcd.conf), driven by mdc-load.
#
#  1. Both serve: 80 requests over 8 connections through nginx all end `done`; each
#     instance's /metrics shows connections and done requests (least_conn spreads them), and
#     the two done counters add up to what mdc-load counted.
#  2. SIGTERM mid-run: mdc-load runs 8 connections for 6 s; after 2 s instance B gets
#     SIGTERM (drain_timeout 0.3 s). B exits 0; its in-flight and newly sent requests end with
#     an explicit error (`shutting_down`) or, when B closes the connection before taking
#     them, are counted never accepted by the client (none accepted is lost); no protocol
#     violation; the run ends on time (nothing hangs); A keeps
#     serving during and after. Then a fresh run of 40 requests through nginx all go to A
#     (A's done counter grows by exactly 40).
#  3. SIGKILL mid-run: B is started again on its port, nginx sends it work again, then B is
#     killed with SIGKILL during a run: the run still ends on time with B's requests lost
#     (connection closed) and no violation, and a fresh run is served entirely by A.
# nginx's own config is the shipped file with the listen line and the two upstream server
# lines rewritten to loopback ports. Skips (77) when nginx or mdc-load is absent.
set -u
. "$(dirname "$0")/lib/fleet.sh"
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
need_fleet mdc mdcd mdc-load /usr/bin/python3
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do { kill -KILL "$p" && wait "$p"; } 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
done_count() { # done_count PORT: mdcd_requests_total{outcome="done"} of that instance
    http "$1" /metrics | sed -n 's/^mdcd_requests_total{outcome="done"} \([0-9]*\)$/\1/p'
}
gauge() { # gauge PORT NAME
    http "$1" /metrics | sed -n "s/^$2 \([0-9]*\)$/\1/p"
}
free_port() {
    /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
field() { # field REPORT.json KEY...: a value from mdc-load's JSON report
    /usr/bin/python3 - "$@" <<'EOF'
import json, sys
try:
    v = json.load(open(sys.argv[1]))
    for k in sys.argv[2:]:
        v = v.get(k, 0) if isinstance(v, dict) else 0
except Exception:
    v = -1
print(v if not isinstance(v, dict) else json.dumps(v, sort_keys=True))
EOF
}
start_mdcd() { # start_mdcd NAME PORT: starts an instance, sets its pid in pid_NAME
    local name=$1 port=$2
    # no timeout(1) wrapper: the signals below must reach mdcd itself (cleanup kills it)
    OPENBLAS_NUM_THREADS=1 mdcd --model "$tmp/m.safetensors" --port "$port" \
        --drain-timeout 0.3 --web-root "$tmp/none" --log-level info >/dev/null 2>>"$tmp/$name.log" &
    local p=$!
    pids+=($p)
    eval "pid_$name=$p"
    for _ in $(seq 100); do
        http "$port" /readyz | head -1 | grep -q " 200 " && return 0
        kill -0 $p 2>/dev/null || return 1
        sleep 0.1
    done
    return 1
}

mdc init --config tiny --out "$tmp/m.safetensors" >/dev/null
pa=$(free_port) pb=$(free_port) pn=$(free_port)
check "instance A on 127.0.0.1:$pa" start_mdcd a "$pa"
check "instance B on 127.0.0.1:$pb" start_mdcd b "$pb"

# nginx: the shipped config, only the listen and upstream server lines rewritten
sed -e "s/^\( *\)listen 80;/\1listen 127.0.0.1:$pn;/" \
    -e "s/server 127\.0\.0\.1:8700 /server 127.0.0.1:$pa /" \
    -e "s/server 127\.0\.0\.1:8701 /server 127.0.0.1:$pb /" \
    "$src/deploy/nginx/mdcd.conf" >"$tmp/mdcd-nginx.conf"
check "config rewrite touched exactly 3 lines" \
    test "$(diff "$src/deploy/nginx/mdcd.conf" "$tmp/mdcd-nginx.conf" | grep -c '^>')" -eq 3
mkdir -p "$tmp/ngx"
cat >"$tmp/nginx.conf" <<EOF
daemon off;
worker_processes 1;
pid $tmp/ngx/nginx.pid;
error_log $tmp/ngx/error.log info;
events { worker_connections 1024; }
http {
    access_log $tmp/ngx/access.log;
    client_body_temp_path $tmp/ngx/body;
    proxy_temp_path $tmp/ngx/proxy;
    fastcgi_temp_path $tmp/ngx/fastcgi;
    uwsgi_temp_path $tmp/ngx/uwsgi;
    scgi_temp_path $tmp/ngx/scgi;
    include $tmp/mdcd-nginx.conf;
}
EOF
"$nginx" -t -q -p "$tmp/ngx" -e "$tmp/ngx/error.log" -c "$tmp/nginx.conf" 2>"$tmp/nginx-t.err"
check "nginx -t accepts deploy/nginx/mdcd.conf" test $? -eq 0
sed 's/^/    /' "$tmp/nginx-t.err"
"$nginx" -p "$tmp/ngx" -e "$tmp/ngx/error.log" -c "$tmp/nginx.conf" >/dev/null 2>&1 &
ngx=$!
pids+=($ngx)
up=""
for _ in $(seq 100); do http "$pn" /readyz | head -1 | grep -q " 200 " && up=1 && break; sleep 0.1; done
check "nginx on 127.0.0.1:$pn answers /readyz 200 from an instance" test -n "$up"
check "nginx hides /metrics (404)" bash -c "http() { $(declare -f http | tail -n +2); }; http $pn /metrics | head -1 | grep -q ' 404 '"

load() { # load NAME ARGS...: mdc-load through nginx, JSON report in $tmp/NAME.json
    local name=$1; shift
    timeout -s KILL 60 mdc-load --server "127.0.0.1:$pn" --quiet --json "$tmp/$name.json" \
        --max-error-rate 1 "$@" >"$tmp/$name.txt" 2>&1
}

# ---- 1. both instances serve
a0=$(done_count "$pa") b0=$(done_count "$pb")
load both --connections 8 --requests 80 --steps 50
a1=$(done_count "$pa") b1=$(done_count "$pb")
ok=$(field "$tmp/both.json" requests ok)
echo "phase 1: mdc-load ok=$ok; done on A: $((a1 - a0)), on B: $((b1 - b0)); connections A $(gauge "$pa" mdcd_connections_total), B $(gauge "$pb" mdcd_connections_total)"
check "phase 1: 80 requests ok through nginx" test "$ok" = 80
check "phase 1: no violation, nothing lost" test "$(field "$tmp/both.json" requests violations)$(field "$tmp/both.json" requests lost)" = 00
check "phase 1: A served requests" test $((a1 - a0)) -gt 0
check "phase 1: B served requests" test $((b1 - b0)) -gt 0
check "phase 1: A + B done = what the client counted" test $((a1 - a0 + b1 - b0)) -eq "$ok"
check "phase 1: both got connections (least_conn)" \
    test "$(gauge "$pa" mdcd_connections_total)" -gt 0 -a "$(gauge "$pb" mdcd_connections_total)" -gt 0

# ---- 2. SIGTERM to B in the middle of a run
a2=$(done_count "$pa")
t0=$(date +%s.%N)
load term --connections 8 --duration 6 --steps 1000 --timeout 20 &
lp=$!
sleep 2
b_before=$(done_count "$pb")
kill -TERM "$pid_b"
t_kill=$(date +%s.%N)
wait_exit "$pid_b" 20
code=$?
t_exit=$(date +%s.%N)
check "phase 2: B had served this run before the stop (done $((b_before - b1)))" test $((b_before - b1)) -gt 0
check "phase 2: B exits 0 after SIGTERM (got $code)" test $code -eq 0
check "phase 2: B drained within drain_timeout + 5 s ($(awk -v a="$t_kill" -v b="$t_exit" 'BEGIN{printf "%.2f", b-a}') s)" \
    awk -v a="$t_kill" -v b="$t_exit" 'BEGIN { exit !(b - a < 5.3) }'
wait_exit "$lp" 90
t1=$(date +%s.%N)
dur=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
a3=$(done_count "$pa")
ok=$(field "$tmp/term.json" requests ok)
err=$(field "$tmp/term.json" requests errors)
lost=$(field "$tmp/term.json" requests lost)
unacc=$(field "$tmp/term.json" requests never_accepted)
viol=$(field "$tmp/term.json" requests violations)
codes=$(field "$tmp/term.json" errors_by_code)
sent=$(field "$tmp/term.json" requests sent)
b_done=$(grep -c 'msg="request done"' "$tmp/b.log") # B's process is gone: its log counts
echo "phase 2: run of ${dur} s: sent=$sent ok=$ok errors=$err lost=$lost never_accepted=$unacc violations=$viol codes=$codes; done on A +$((a3 - a2)), on B +$((b_done - b1))"
check "phase 2: the run ended on time (${dur} s < 30 s: nothing hung)" awk -v d="$dur" 'BEGIN { exit !(d < 30) }'
check "phase 2: B's requests ended with errors or were never accepted ($err errors, $unacc never accepted, $lost lost)" \
    test $((err + unacc)) -gt 0
check "phase 2: every error is shutting_down" \
    /usr/bin/python3 -c "import json,sys; c=json.load(open('$tmp/term.json'))['errors_by_code']; sys.exit(any(k != 'shutting_down' for k in c))"
check "phase 2: no protocol violation" test "$viol" = 0
check "phase 2: A kept serving (done +$((a3 - a2)))" test $((a3 - a2)) -gt 0
check "phase 2: client's ok = done on A + done on B ($((a3 - a2)) + $((b_done - b1)))" \
    test "$ok" -eq $((a3 - a2 + b_done - b1))
check "phase 2: every request sent is accounted for (ok + errors + lost + never accepted = sent)" \
    test $((ok + err + lost + unacc)) -eq "$sent"
check "phase 2: nothing accepted was lost" test "$lost" = 0
a4=$(done_count "$pa")
load after_term --connections 4 --requests 40 --steps 50
a5=$(done_count "$pa")
check "phase 2: fresh run after B stopped: 40 ok" test "$(field "$tmp/after_term.json" requests ok)" = 40
check "phase 2: ... all served by A (done +$((a5 - a4)))" test $((a5 - a4)) -eq 40

# ---- 3. B back, then SIGKILL in the middle of a run
check "phase 3: B restarted on 127.0.0.1:$pb" start_mdcd b "$pb"
# nginx retries a failed server after fail_timeout (5 s); run until B takes connections.
for _ in $(seq 20); do
    load probe --connections 4 --requests 8 --steps 10
    [[ $(gauge "$pb" mdcd_connections_total) -gt 0 ]] && break
    sleep 1
done
check "phase 3: nginx sends B connections again" test "$(gauge "$pb" mdcd_connections_total)" -gt 0
t0=$(date +%s.%N)
load kill --connections 8 --duration 6 --steps 1000 --timeout 20 &
lp=$!
sleep 2
b_active=$(gauge "$pb" mdcd_connections)
kill -KILL "$pid_b"
wait_exit "$pid_b" 20
wait_exit "$lp" 90
t1=$(date +%s.%N)
dur=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
ok=$(field "$tmp/kill.json" requests ok)
lost=$(field "$tmp/kill.json" requests lost)
err=$(field "$tmp/kill.json" requests errors)
viol=$(field "$tmp/kill.json" requests violations)
echo "phase 3: B had $b_active open connections when killed; run of ${dur} s: ok=$ok errors=$err lost=$lost violations=$viol"
check "phase 3: B had connections of this run when killed" test "${b_active:-0}" -gt 0
check "phase 3: the run ended on time (${dur} s < 30 s: nothing hung)" awk -v d="$dur" 'BEGIN { exit !(d < 30) }'
check "phase 3: B's in-flight requests reported (lost $lost, errors $err)" test $((lost + err)) -gt 0
check "phase 3: no protocol violation" test "$viol" = 0
check "phase 3: requests on A completed (ok $ok)" test "$ok" -gt 0
a6=$(done_count "$pa")
load after_kill --connections 4 --requests 40 --steps 50
a7=$(done_count "$pa")
check "phase 3: fresh run after the kill: 40 ok" test "$(field "$tmp/after_kill.json" requests ok)" = 40
check "phase 3: ... all served by A (done +$((a7 - a6)))" test $((a7 - a6)) -eq 40
check "nginx still up" kill -0 "$ngx"
grep -E "\[(error|crit|alert|emerg)\]" "$tmp/ngx/error.log" | sed 's/^[0-9/: ]*//' | sort | uniq -c | sort -rn | head -5 |
    sed 's/^/    nginx: /'
kill -QUIT "$ngx"
wait_exit "$ngx" 20
kill -TERM "$pid_a"
wait_exit "$pid_a" 20
check "A exits 0 after SIGTERM" test $? -eq 0
finish
