#!/usr/bin/env bash
# tests/cli/scale_in.sh - scale-in behind nginx loses no request: Debian's nginx on loopback
# (deploy/nginx/mdcd.conf) in front of three mdcd, driven by clients that resend what never
# started: mdc-stream exit 5 (busy or shutting_down), exit 4 (no server) or exit 1 with "the
# server closed the connection" before `accepted` (an instance exiting at the end of its
# drain as the request arrives). A request that was accepted is never resent.
#
# 4 clients run 6 requests each, one after another, one mdc-stream (one connection) per
# attempt, at most 8 attempts, 0.2 s apart. Every request has its own id, and each
# instance's done count (its /metrics, or its log once it has exited) must add up to the
# number of requests: nothing lost and nothing done twice.
#
#  1. As Kubernetes scales in (deploy/k8s/hpa.yaml, mdcd.yaml): while C is computing a
#     request, C leaves the balancer (nginx reloaded without it: the endpoint removal), the
#     preStop pause passes (1 s here), then SIGTERM starts C's drain. Expected: every request
#     done (the ones C was computing included), none needed a resend, C exits 0.
#  2. SIGTERM first (no endpoint removal, no preStop: what a too-short preStop gives): B
#     drains while nginx still sends it work. Expected: every request still done; what B
#     refused during its drain (`shutting_down`) or closed as it exited was resent and served
#     by A; B exits 0.
# Skips (77) when nginx, mdc-stream, mdcd or mdc is absent.
set -u
. "$(dirname "$0")/lib/fleet.sh"
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
need_fleet mdc mdcd mdc-stream /usr/bin/python3
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do { kill -KILL "$p" && wait "$p"; } 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
metric() { # metric PORT SERIES: its value from that instance's /metrics
    http "$1" /metrics | awk -v s="$2" '$1 == s { print $2 }'
}
done_count() { metric "$1" 'mdcd_requests_total{outcome="done"}'; }
free_port() {
    /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
start_mdcd() { # start_mdcd NAME PORT: sets pid_NAME once /readyz answers 200
    local name=$1 port=$2
    OPENBLAS_NUM_THREADS=1 mdcd --model "$tmp/m.safetensors" --port "$port" --drain-timeout 10 \
        --web-root "$tmp/none" --log-level info >/dev/null 2>>"$tmp/$name.log" &
    local p=$!
    pids+=($p)
    eval "pid_$name=$p"
    for _ in $(seq 200); do
        http "$port" /readyz | head -1 | grep -q " 200 " && return 0
        kill -0 $p 2>/dev/null || return 1
        sleep 0.1
    done
    return 1
}
# two short walking clips (17 joints, 50 Hz), as tests/cli/stream.sh makes them
gen_clip() { # N T0 SPEED
    awk -v n="$1" -v t0="$2" -v speed="$3" 'BEGIN {
      split("0 0.90 0 -0.13 0.90 0 -0.13 0.50 0 -0.13 0.08 0 0.13 0.90 0 0.13 0.50 0 0.13 0.08 0 0 1.10 0 0 1.35 0 0 1.50 0.05 0 1.65 0 0.18 1.35 0 0.20 1.10 0 0.22 0.85 0 -0.18 1.35 0 -0.20 1.10 0 -0.22 0.85 0", r, " ");
      printf "{\"rate\":50,\"frames\":[";
      for (i = 0; i < n; i++) {
        t = t0 + i / 50.0; s = 0.15 * sin(2 * 3.14159265 * 1.5 * t);
        printf "%s[", i ? "," : "";
        for (j = 0; j < 17; j++) {
          z = r[j*3+3] + speed * t;
          if (j == 2) z += s; if (j == 3) z += 2*s; if (j == 5) z -= s; if (j == 6) z -= 2*s;
          printf "%s[%.5f,%.5f,%.5f]", j ? "," : "", r[j*3+1], r[j*3+2], z;
        }
        printf "]";
      }
      printf "]}\n";
    }'
}
gen_clip 40 0 1.0 >"$tmp/a.json"
gen_clip 40 1.2 0.5 >"$tmp/b.json"
# the default-size network (random weights): 100 steps take long enough to be mid-request
mdc init --config default --out "$tmp/m.safetensors" >/dev/null
pa=$(free_port) pb=$(free_port) pc=$(free_port) pn=$(free_port)
check "instance A on 127.0.0.1:$pa" start_mdcd a "$pa"
check "instance B on 127.0.0.1:$pb" start_mdcd b "$pb"
check "instance C on 127.0.0.1:$pc" start_mdcd c "$pc"

# nginx: the shipped config with the listen line and the upstream rewritten to A, B, C
nginx_conf() { # nginx_conf WITH_C (1/0): the site config, into $tmp/mdcd-nginx.conf
    sed -e "s/^\( *\)listen 80;/\1listen 127.0.0.1:$pn;/" \
        -e "s/server 127\.0\.0\.1:8700 /server 127.0.0.1:$pa /" \
        -e "s/^\( *\)server 127\.0\.0\.1:8701 \(.*\)$/\1server 127.0.0.1:$pb \2\n\1server 127.0.0.1:$pc \2/" \
        "$src/deploy/nginx/mdcd.conf" >"$tmp/mdcd-nginx.conf.new"
    [[ $1 == 1 ]] || sed -i "/server 127\.0\.0\.1:$pc /d" "$tmp/mdcd-nginx.conf.new"
    mv "$tmp/mdcd-nginx.conf.new" "$tmp/mdcd-nginx.conf"
}
nginx_conf 1
check "upstream has A, B and C" test "$(grep -c "server 127.0.0.1:\($pa\|$pb\|$pc\) " "$tmp/mdcd-nginx.conf")" -eq 3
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
check "nginx -t accepts the config" test $? -eq 0
"$nginx" -p "$tmp/ngx" -e "$tmp/ngx/error.log" -c "$tmp/nginx.conf" >/dev/null 2>&1 &
ngx=$!
pids+=($ngx)
up=""
for _ in $(seq 100); do http "$pn" /readyz | head -1 | grep -q " 200 " && up=1 && break; sleep 0.1; done
check "nginx on 127.0.0.1:$pn answers /readyz 200" test -n "$up"

client() { # client NAME N: N requests in turn, retried when that is safe; "ID ATTEMPT END" lines
    # END: 0 done; 5 busy/shutting_down, 4 no server, 1n closed before `accepted` (all three
    # mean the request never started: sent again after 0.2 s); anything else is final (1: the
    # connection was lost after `accepted`, 137: killed by the safety bound; a hang is only
    # possible past mdc-stream's own --timeout of silence)
    local name=$1 n=$2 j a rc
    for ((j = 1; j <= n; j++)); do
        for ((a = 1; a <= 8; a++)); do
            timeout -s KILL 150 mdc-stream --server "127.0.0.1:$pn" --from "$tmp/a.json" \
                --to "$tmp/b.json" --gap 30 --steps 60 --id "$name-$j" --timeout 30 --quiet \
                --out "$tmp/out-$name.json" >/dev/null 2>"$tmp/$name.last"
            rc=$?
            cat "$tmp/$name.last" >>"$tmp/$name.err"
            [[ $rc == 1 && $(tail -1 "$tmp/$name.last") == "mdc-stream: the server closed the connection" ]] &&
                rc=1n
            echo "$name-$j $a $rc"
            [[ $rc == 4 || $rc == 5 || $rc == 1n ]] || break
            sleep 0.2
        done
    done
}
run_load() { # run_load TAG CLIENTS N: starts the clients in the background, pids in $load_pids
    load_pids=()
    local i
    for ((i = 1; i <= $2; i++)); do
        client "$1$i" "$3" >"$tmp/$1$i.log" &
        load_pids+=($!)
    done
}
wait_load() { local p; for p in "${load_pids[@]}"; do wait_exit "$p" 120; done; }
summary() { # summary TAG: requests, done at the end, retries after 5, after 4, after 1n
    cat "$tmp/$1"*.log >"$tmp/$1.all"
    awk '{ last[$1] = $3; retried[$3]++ }
         END { r = 0; ok = 0; for (k in last) { r++; ok += last[k] == "0" }
               printf "%d %d %d %d %d\n", r, ok, retried["5"] + 0, retried["4"] + 0, retried["1n"] + 0 }' "$tmp/$1.all"
}
active_on() { # active_on PORT: waits (10 s) until that instance computes a request
    local v
    for _ in $(seq 200); do
        v=$(metric "$1" mdcd_active_requests)
        [[ ${v:-0} -ge 1 ]] && return 0
        sleep 0.05
    done
    return 1
}

# ---- 1. scale-in in Kubernetes' order: out of the balancer, preStop, SIGTERM
a0=$(done_count "$pa") b0=$(done_count "$pb")
run_load p1- 4 6
check "phase 1: C is computing a request (mid-traffic)" active_on "$pc"
c_before=$(done_count "$pc")
nginx_conf 0
kill -HUP "$ngx"           # the endpoint removal: new connections go to A and B only
sleep 1                    # preStop
kill -TERM "$pid_c"
wait_exit "$pid_c" 20
code=$?
check "phase 1: C exits 0 after its drain (got $code)" test $code -eq 0
wait_load
read -r n ok r5 r4 r1 < <(summary p1-)
c_done=$(grep -c 'msg="request done"' "$tmp/c.log")
a1=$(done_count "$pa") b1=$(done_count "$pb")
echo "phase 1: $n requests, $ok done; retried: $r5 after exit 5, $r4 after exit 4, $r1 closed before accepted; done on A +$((a1 - a0)), B +$((b1 - b0)), C $c_done (C had ${c_before:-?} done when it left the balancer)"
check "phase 1: 24 requests, every one done" test "$n $ok" = "24 24"
check "phase 1: none needed a retry (no shutting_down, no refused or closed connection)" \
    test "$r5 $r4 $r1" = "0 0 0"
check "phase 1: done on A + B + C = requests (nothing lost, nothing twice)" \
    test $((a1 - a0 + b1 - b0 + c_done)) -eq 24
check "phase 1: C served part of the run ($c_done done; ${c_before:-?} when it left the balancer)" \
    test "$c_done" -gt 0
check "phase 1: C drained (log: draining)" grep -q 'msg="draining"' "$tmp/c.log"

# ---- 2. SIGTERM while still in the balancer: the draining instance refuses, clients retry
a2=$(done_count "$pa") b2=$(done_count "$pb")
run_load p2- 4 6
check "phase 2: B is computing a request (mid-traffic)" active_on "$pb"
kill -TERM "$pid_b"
wait_exit "$pid_b" 20
code=$?
check "phase 2: B exits 0 after its drain (got $code)" test $code -eq 0
wait_load
read -r n ok r5 r4 r1 < <(summary p2-)
b_done=$(grep -c 'msg="request done"' "$tmp/b.log")
a3=$(done_count "$pa")
others=$(awk '$3 != "0" && $3 != "4" && $3 != "5" && $3 != "1n"' "$tmp/p2-.all" | wc -l)
echo "phase 2: $n requests, $ok done; retried: $r5 after exit 5 (shutting_down), $r4 after exit 4, $r1 closed before accepted; done on A +$((a3 - a2)), B +$((b_done - b2))"
check "phase 2: 24 requests, every one done" test "$n $ok" = "24 24"
check "phase 2: every failed attempt was one that never started (exit 4, 5, closed before accepted; $others others)" \
    test "$others" = 0
check "phase 2: done on A + B = requests (nothing lost, nothing twice)" \
    test $((a3 - a2 + b_done - b2)) -eq 24
if ((fail)); then
    for f in "$tmp"/p[12]-*.err; do [[ -s $f ]] && sed "s|^|    $(basename "$f" .err): |" "$f"; done
    awk '$3 != "0"' "$tmp"/p[12]-.all | sed 's/^/    attempt: /'
fi
kill -QUIT "$ngx"
wait_exit "$ngx" 20
grep -E "\[(crit|alert|emerg)\]" "$tmp/ngx/error.log" | head -3 | sed 's/^/    nginx: /'
kill -TERM "$pid_a"
wait_exit "$pid_a" 20
code=$?
check "A exits 0 after SIGTERM (got $code)" test $code -eq 0
finish
