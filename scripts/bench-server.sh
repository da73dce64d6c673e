#!/usr/bin/env bash
# Serving benchmark: mdcd over loopback WebSocket against the same work done in-process
# (docs/PERFORMANCE.md "Serving (mdcd)"; issue 5 part 5).
#
#   bash scripts/bench-server.sh [--model M] [--steps 50] [--requests N] [--out DIR]
#                                [--quick] [--threads T] [--idle N] [--strict] [--early K:E|on]
#
#   --model M      weights to serve; default: an untrained `mdc init --config default` model
#                  written into DIR (compute cost is that of a trained model of the same shape)
#   --steps S      DDIM steps per transition, in-process and served alike (default 50, the
#                  daemon's default_steps)
#   --requests N   measured requests per load case (default 64; 32 with --quick), sent in
#                  4 chunks (2 with --quick); each case sends at least 2 requests per
#                  connection per chunk, chunks rounded up to a multiple of C
#   --out DIR      where the logs, per-case JSON and summary.json go (default
#                  BUILD/bench-server, inside the ignored build folder)
#   --quick        about 2 minutes on a busy 2-core machine: fewer requests and chunks
#   --threads T    BLAS threads for every side (default: nproc)
#   --idle N       idle WebSocket connections for the memory case (default 1000)
#   --strict       exit 1 when a target is missed (default: report it, exit 0)
#   --early K:E    the early-frames mode's request field (PROTOCOL.md "Early frames"):
#                  {"steps":K,"frames":E}; default on, the protocol's defaults for "early": true
#
# Builds nothing: expects build/ (or $MDC_BUILD_DIR) with mdc, mdc-load and mdcd
# (scripts/build.sh). In one run on this machine:
#  1. a model (if none is given) and two synthetic clips for `mdc complete`;
#  2. mdcd on a free loopback port (port 0, read back from its log), 1 worker x T BLAS
#     threads, max_batch 32; waits for /readyz;
#  3. N idle WebSocket connections (handshake + hello, from a small stdlib-Python client
#     inlined below) and mdcd's VmRSS before and while they are open; measured first, on the
#     fresh process, so the connections cannot reuse memory freed by the load cases;
#  4. per case C = 1, 8, 32 and per mode (whole window: frames when the transition is done;
#     early: with the "early" field, the first frames after a few steps): mdc-load, closed
#     loop, C connections of back-to-back 90-frame binary transitions at S steps (one warm-up
#     round, not measured), the two modes one after the other in each chunk, in K chunks that
#     alternate with in-process reference samples on the same model and steps: for C = 1
#     `mdc complete` of one 90-frame transition (the sampling time it reports; wall and CPU
#     of the process too) and `mdc bench` at batch 1, for C = 8, 32 `mdc bench` at batch C
#     (transitions/s = C * 1000 / (S * ms_per_step)). Each chunk's rate is divided by the
#     mean of the two samples around it; the median of these paired ratios is judged, so a
#     load that drifts on a shared machine hits both sides alike. Also p50/p90/p99 of queue
#     wait, first frame and total latency (median over the chunks), and the server's own
#     step time and batch size from /metrics;
#  5. SIGTERM (the drain must exit 0), then a table (markdown, on stdout) with PASS/MISS per
#     target and DIR/summary.json.
# Targets (issue 5): 1 client >= 95% of in-process `mdc complete`; 32 clients >= 80% of the
# in-process batch-32 rate; 1,000 idle connections <= 50 MB of resident memory; (issue 18) in
# the early mode the first frame at p50 within 50 ms for 1 client and within 500 ms for 32.
# The throughput targets are judged on the whole-window mode (the early mode's ratio is shown).
# Loopback only; every wait is bounded. Needs python3 (stdlib) and curl.
set -euo pipefail
cd "$(dirname "$0")/.."

model="" steps=50 requests="" out="" quick=0 threads=$(nproc)
idle=1000 strict=0 early=on
while [[ $# -gt 0 ]]; do
    case $1 in
    --model) model=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --requests) requests=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --threads) threads=$2; shift 2 ;;
    --idle) idle=$2; shift 2 ;;
    --strict) strict=1; shift ;;
    --early) early=$2; shift 2 ;;
    -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench-server: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
for v in steps threads idle; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || { echo "bench-server: --$v needs a positive integer" >&2; exit 2; }
done
[[ -n $requests ]] || requests=$((quick ? 32 : 64))
chunks=$((quick ? 2 : 4)) # served chunks per case, each between two in-process samples
rounds=$((2 * chunks))    # at least 2 requests per connection in each chunk
[[ $requests =~ ^[1-9][0-9]*$ ]] || { echo "bench-server: --requests needs a positive integer" >&2; exit 2; }
[[ $early == on || $early =~ ^[1-9][0-9]*:[1-9][0-9]*$ ]] || { echo "bench-server: --early needs K:E (such as 10:30) or on" >&2; exit 2; }

build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc load=$build/clients/mdc-load mdcd=$build/server/mdcd
for b in "$mdc" "$load" "$mdcd"; do
    [[ -x $b ]] || { echo "bench-server: $b is missing: build first (scripts/build.sh, or set MDC_BUILD_DIR)" >&2; exit 2; }
done
command -v python3 >/dev/null || { echo "bench-server: needs python3" >&2; exit 2; }
command -v curl >/dev/null || { echo "bench-server: needs curl" >&2; exit 2; }

[[ -n $out ]] || out=$build/bench-server
mkdir -p "$out"
out=$(cd "$out" && pwd)
rm -f "$out"/*.json "$out"/*.jsonl "$out"/*.log "$out"/loadavg.txt
gap=90
say() { echo "bench-server: $*" >&2; }
loadavg() { echo "$1 $(cut -d' ' -f1-3 /proc/loadavg)" >>"$out/loadavg.txt"; }
t_start=$(date +%s)

if [[ -z $model ]]; then
    model=$out/default.safetensors
    "$mdc" init --config default --seed 1 --out "$model" >/dev/null
    say "no --model given: serving an untrained 'default'-config model ($model); its compute cost equals a trained one's"
fi
[[ -f $model ]] || { echo "bench-server: $model: no such file" >&2; exit 2; }

# Two clips for `mdc complete` (the content does not change the cost): a synthetic 17-joint
# walk at 50 Hz, read at the model's rate.
python3 - "$out" <<'EOF'
import math, sys
names = ["pelvis", "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "spine", "thorax",
         "neck", "head", "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist"]
rest = [(0, .93, 0), (-.1, .93, 0), (-.1, .5, 0), (-.1, .08, 0), (.1, .93, 0), (.1, .5, 0),
        (.1, .08, 0), (0, 1.15, 0), (0, 1.4, 0), (0, 1.5, 0), (0, 1.65, 0), (.18, 1.42, 0),
        (.2, 1.15, 0), (.2, .9, 0), (-.18, 1.42, 0), (-.2, 1.15, 0), (-.2, .9, 0)]
swing = {2: 1, 3: 1, 5: -1, 6: -1, 12: -1, 13: -1, 15: 1, 16: 1}
for name, x0 in (("a", 0.0), ("b", 3.0)):
    with open(f"{sys.argv[1]}/{name}.csv", "w") as f:
        f.write("frame,time," + ",".join(f"{n}_{c}" for n in names for c in "xyz") + "\n")
        for i in range(100):
            t = i / 50
            ph = math.sin(2 * math.pi * 0.9 * t)
            row = []
            for j, (x, y, z) in enumerate(rest):
                z += x0 + 1.2 * t + 0.25 * swing.get(j, 0) * ph * (1 if j < 7 else 0.5)
                row += [x, y, z]
            f.write(f"{i},{t:g}," + ",".join(f"{v:.6f}" for v in row) + "\n")
EOF

# ---- 2. the daemon ---------------------------------------------------------------------
# The idle case needs ~idle+100 descriptors in mdcd and in the client.
ulimit -n "$(ulimit -Hn)" 2>/dev/null || true
[[ $(ulimit -n) == unlimited || $(ulimit -n) -ge $((idle + 200)) ]] ||
    say "open-files limit $(ulimit -n) is below $((idle + 200)): the idle case may not reach $idle"
"$mdcd" --model "$model" --listen 127.0.0.1 --port 0 --workers 1 --threads "$threads" \
    --max_batch 32 --queue_size 256 --max_connections $((idle + 100)) --drain_timeout 10 \
    --log_level info 2>"$out/mdcd.log" &
pid=$!
aux_pids=""
cleanup() {
    for p in $pid $aux_pids; do kill -TERM "$p" 2>/dev/null; done
    sleep 1
    for p in $pid $aux_pids; do kill -KILL "$p" 2>/dev/null; done
    true
}
trap cleanup EXIT
port=""
for _ in $(seq 300); do
    port=$(sed -n 's/.*msg="listening".* port=\([0-9]*\).*/\1/p' "$out/mdcd.log" | head -n 1)
    [[ -n $port ]] && break
    kill -0 "$pid" 2>/dev/null || { cat "$out/mdcd.log" >&2; echo "bench-server: mdcd exited" >&2; exit 1; }
    sleep 0.1
done
[[ -n $port ]] || { echo "bench-server: mdcd did not log its port in 30 s" >&2; exit 1; }
ready=0
for _ in $(seq 600); do
    if [[ $(curl -s -m 2 "http://127.0.0.1:$port/readyz" || true) == ready* ]]; then ready=1; break; fi
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
done
((ready)) || { cat "$out/mdcd.log" >&2; echo "bench-server: mdcd not ready in 60 s" >&2; exit 1; }
say "mdcd pid $pid on 127.0.0.1:$port (1 worker x $threads BLAS threads, max_batch 32)"
grep -m1 'cpu budget' "$out/mdcd.log" >&2 || true

cpu_ticks() { awk '{print $14 + $15}' "/proc/$pid/stat"; }

# Two more daemons for the early-frames mode, idle while the others run: "fifo" with today's
# stepping (every running request steps every time: --latency_rows 0) and "latency" with the
# latency scheduling at 16 rows (docs/SERVER.md), so the mode is measured before and after it in
# the same run. The whole-window mode has no urgent request, so it steps alike in both.
start_aux() { # NAME ARGS...: starts one, sets aux_port
    local name=$1 p="" i
    shift
    "$mdcd" --model "$model" --listen 127.0.0.1 --port 0 --workers 1 --threads "$threads" \
        --max_batch 32 --queue_size 256 --drain_timeout 10 --log_level info "$@" \
        2>"$out/mdcd-$name.log" &
    aux_pids="$aux_pids $!"
    for i in $(seq 300); do
        p=$(sed -n 's/.*msg="listening".* port=\([0-9]*\).*/\1/p' "$out/mdcd-$name.log" | head -n 1)
        [[ -n $p ]] && break
        sleep 0.1
    done
    [[ -n $p ]] || { cat "$out/mdcd-$name.log" >&2; echo "bench-server: mdcd ($name) did not start" >&2; exit 1; }
    for i in $(seq 600); do
        [[ $(curl -s -m 2 "http://127.0.0.1:$p/readyz" || true) == ready* ]] && break
        sleep 0.1
    done
    aux_port=$p
}
start_aux fifo --latency_rows 0
port_fifo=$aux_port
start_aux latency --latency_rows 16
port_lat=$aux_port
say "early-frames mode: mdcd --latency_rows 0 on port $port_fifo (before), --latency_rows 16 on $port_lat (after)"

# ---- 3. idle connections (first, on the fresh process: no freed load buffers to reuse) --
loadavg idle
say "idle: $idle WebSocket connections (handshake + hello), mdcd VmRSS before and while open"
python3 - 127.0.0.1 "$port" "$idle" "$pid" >"$out/idle.json" <<'EOF'
# A minimal RFC 6455 client, enough to hold connections open: upgrade handshake (with the
# Sec-WebSocket-Accept check), one masked text frame (hello), read one reply frame.
import base64, hashlib, json, os, resource, socket, struct, sys, time, urllib.request
host, port, n, pid = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
want = n + 64
if soft != resource.RLIM_INFINITY and soft < want:
    resource.setrlimit(resource.RLIMIT_NOFILE, (want if hard == resource.RLIM_INFINITY else min(want, hard), hard))

def status(key):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return -1

def metric(name):
    txt = urllib.request.urlopen(f"http://{host}:{port}/metrics", timeout=5).read().decode()
    for line in txt.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return None

def recv_exact(s, buf, k):
    while len(buf) < k:
        chunk = s.recv(65536)
        if not chunk:
            raise ConnectionError("closed by the server")
        buf += chunk
    return buf[:k], buf[k:]

def send_frame(s, opcode, payload):
    mask = os.urandom(4)
    L = len(payload)
    hdr = bytes([0x80 | opcode]) + (bytes([0x80 | L]) if L < 126 else bytes([0x80 | 126]) + struct.pack(">H", L))
    s.sendall(hdr + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

def recv_frame(s, buf):
    h, buf = recv_exact(s, buf, 2)
    L = h[1] & 0x7F
    if L == 126:
        e, buf = recv_exact(s, buf, 2); L = struct.unpack(">H", e)[0]
    elif L == 127:
        e, buf = recv_exact(s, buf, 8); L = struct.unpack(">Q", e)[0]
    p, buf = recv_exact(s, buf, L)
    return h[0] & 0x0F, p, buf

GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"
rss0, hwm0 = status("VmRSS"), status("VmHWM")
socks, errors = [], []
t0 = time.time()
for i in range(n):
    try:
        s = socket.create_connection((host, port), timeout=10)
        key = base64.b64encode(os.urandom(16)).decode()
        s.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                   f"Sec-WebSocket-Protocol: mdc.v1\r\n\r\n").encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            chunk = s.recv(4096)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            buf += chunk
        head, buf = buf.split(b"\r\n\r\n", 1)
        lines = head.decode("latin-1").split("\r\n")
        if " 101 " not in lines[0] + " ":
            raise ConnectionError(lines[0])
        hdrs = {l.split(":", 1)[0].strip().lower(): l.split(":", 1)[1].strip() for l in lines[1:] if ":" in l}
        accept = base64.b64encode(hashlib.sha1((key + GUID).encode()).digest()).decode()
        if hdrs.get("sec-websocket-accept") != accept:
            raise ConnectionError("bad Sec-WebSocket-Accept")
        socks.append([s, buf])
    except Exception as e:  # counted and reported; the case then fails on the count
        errors.append(f"connect {i}: {e}")
        break
t_conn = time.time() - t0
hello = json.dumps({"type": "hello", "client": "bench-server-idle/0.1", "version": 1, "minor": 0}).encode()
for c in socks:
    send_frame(c[0], 1, hello)
replies = 0
for c in socks:
    try:
        while True:
            op, p, c[1] = recv_frame(c[0], c[1])
            if op == 9:  # ping: answer, keep reading
                send_frame(c[0], 10, p)
                continue
            if op == 1 and json.loads(p).get("type") == "hello":
                replies += 1
            break
    except Exception as e:
        errors.append(f"hello: {e}")
        break
time.sleep(1.0)
rss1, hwm1 = status("VmRSS"), status("VmHWM")
conns = metric("mdcd_connections")
for c in socks:
    c[0].close()
time.sleep(1.0)
rss2 = status("VmRSS")
left = metric("mdcd_connections")
print(json.dumps({"wanted": n, "connected": len(socks), "hello_replies": replies,
                  "server_connections_seen": conns, "server_connections_after_close": left,
                  "connect_s": round(t_conn, 3), "rss_kb_before": rss0, "rss_kb_open": rss1,
                  "rss_kb_after_close": rss2, "hwm_kb_before": hwm0, "hwm_kb_open": hwm1,
                  "delta_mb": round((rss1 - rss0) / 1024, 2),
                  "kb_per_connection": round((rss1 - rss0) / max(1, len(socks)), 2),
                  "errors": errors[:5]}))
EOF
sed 's/^/  /' "$out/idle.json" >&2

# ---- 4. closed-loop load, interleaved with the in-process reference ---------------------
# The machine may be shared, and its load drifts within minutes. So each case alternates
# in-process samples and served chunks, R0 S1 R1 S2 R2 ... SK RK, and each chunk is compared
# with the mean of the two reference samples around it (paired ratio). mdcd stays warm and
# idle (its worker blocked on a condition variable) while a reference sample runs.
#   complete.txt: "K sampling_s wall_s cpu_s" per `mdc complete` (cpu = user + sys of the
#   whole process, start and model load included)
#   bench-C-K.jsonl: `mdc bench` at batch C, about 1 s of reps (C = 1 runs next to `mdc complete`)
ref_sample() {
    local c=$1 k=$2 s t
    if ((c == 1)); then
        TIMEFORMAT='%3R %3U %3S'
        if ! { time "$mdc" complete --model "$model" --from "$out/a.csv" --to "$out/b.csv" \
            --gap "$gap" --steps "$steps" --seed "$k" --threads "$threads" --quiet \
            --out "$out/complete.csv" >"$out/complete-$k.log" 2>&1; } 2>"$out/time.txt"; then
            cat "$out/complete-$k.log" >&2
            exit 1
        fi
        # "sampling: 100 steps x 1 sample(s) in 1.234 s (2 BLAS threads); load 0.012 s"
        s=$(awk '/^sampling:/ {for (i = 1; i <= NF; i++) if ($i == "in") print $(i + 1)}' "$out/complete-$k.log")
        t=$(awk '{print $1, $2 + $3}' "$out/time.txt")
        echo "$k $s $t" >>"$out/complete.txt"
        rm -f "$out/complete.csv" "$out/time.txt"
        say "    ref $k: mdc complete sampling $s s (wall ${t% *} s, cpu ${t#* } s)"
    fi
    "$mdc" bench --model "$model" --threads "$threads" --batches "$c" --warmup 2 \
        --json "$out/bench-$c-$k.jsonl" >"$out/bench-$c-$k.log" 2>&1 ||
        { cat "$out/bench-$c-$k.log" >&2; exit 1; }
    say "    ref $k: mdc bench B=$c $(sed -n 's/.*"ms_per_step":\([0-9.]*\).*/\1/p' "$out/bench-$c-$k.jsonl") ms/step"
}
: >"$out/complete.txt"
for c in 1 8 32; do
    n=$requests
    ((n >= rounds * c)) || n=$((rounds * c))
    per=$(((n + chunks - 1) / chunks))
    per=$(((per + c - 1) / c * c))
    loadavg "load-$c"
    say "load: $c connection(s): warm-up $c, then $chunks chunks of $per requests between $((chunks + 1)) in-process samples"
    "$load" --server "127.0.0.1:$port" --connections "$c" --requests "$c" --gap "$gap" \
        --steps "$steps" --binary --timeout 600 --quiet --json "$out/warmup-$c.json" \
        >"$out/warmup-$c.log" 2>&1 || { cat "$out/warmup-$c.log" >&2; exit 1; }
    for p in "$port_fifo" "$port_lat"; do
        "$load" --server "127.0.0.1:$p" --connections "$c" --requests "$c" --gap "$gap" \
            --steps "$steps" --early "$early" --binary --timeout 600 --quiet \
            --json "$out/warmup-$c-$p.json" >"$out/warmup-$c-$p.log" 2>&1 ||
            { cat "$out/warmup-$c-$p.log" >&2; exit 1; }
    done
    curl -s -m 5 "http://127.0.0.1:$port/metrics" >"$out/metrics-$c-before.txt"
    ticks=0
    : >"$out/done-$c.log"
    ref_sample "$c" 0
    for k in $(seq "$chunks"); do
        ticks0=$(cpu_ticks) line0=$(wc -l <"$out/mdcd.log")
        "$load" --server "127.0.0.1:$port" --connections "$c" --requests "$per" --gap "$gap" \
            --steps "$steps" --binary --timeout 600 --json "$out/load-$c-$k.json" \
            >"$out/load-$c-$k.log" 2>&1 || { cat "$out/load-$c-$k.log" >&2; exit 1; }
        ticks=$((ticks + $(cpu_ticks) - ticks0))
        # this chunk's "request done" lines (compute_ms over steps: the step time a request saw)
        sed -n "$((line0 + 1)),\$p" "$out/mdcd.log" | grep 'msg="request done"' >>"$out/done-$c.log" || true
        say "    chunk $k, whole window:$(sed -n 's/^  throughput\(.*\) [0-9]* frames.* over \(.*\);.*/\1 over \2/p' "$out/load-$c-$k.log")"
        for m in fifo latency; do
            p=$port_lat
            [[ $m == fifo ]] && p=$port_fifo
            "$load" --server "127.0.0.1:$p" --connections "$c" --requests "$per" --gap "$gap" \
                --steps "$steps" --early "$early" --binary --timeout 600 \
                --json "$out/early-$m-$c-$k.json" >"$out/early-$m-$c-$k.log" 2>&1 ||
                { cat "$out/early-$m-$c-$k.log" >&2; exit 1; }
            say "    chunk $k, early, $m:$(sed -n 's/^  throughput\(.*\) [0-9]* frames.* over \(.*\);.*/\1 over \2/p' "$out/early-$m-$c-$k.log")"
        done
        ref_sample "$c" "$k"
    done
    curl -s -m 5 "http://127.0.0.1:$port/metrics" >"$out/metrics-$c-after.txt"
    echo "$ticks $(getconf CLK_TCK)" >"$out/cpu-$c.txt"
done

# ---- 5. drain and report ----------------------------------------------------------------
loadavg end
for p in $aux_pids; do kill -TERM "$p" 2>/dev/null || true; done
kill -TERM "$pid"
drain_rc=0
for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$pid" 2>/dev/null; then drain_rc=124; else wait "$pid" || drain_rc=$?; fi
trap - EXIT
say "mdcd drained, exit $drain_rc"

python3 - "$out" "$steps" "$threads" "$drain_rc" "$(($(date +%s) - t_start))" "$model" "$strict" "$chunks" "$early" <<'EOF'
import json, os, statistics, sys, time
out, model = sys.argv[1], sys.argv[6]
steps, threads, drain_rc, elapsed, strict, K = map(int, (sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[7], sys.argv[8]))
med = statistics.median

def metrics(path):
    m = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        k, v = line.rsplit(" ", 1)
        m[k] = float(v)
    return m

def bench_ms(c, k):
    for l in open(f"{out}/bench-{c}-{k}.jsonl"):
        j = json.loads(l)
        if j.get("case") == "step" and j["batch"] == c:
            return j["ms_per_step"], j["corename"]
    raise SystemExit(f"bench-server: no batch-{c} line in bench-{c}-{k}.jsonl")

comp = {}
for l in open(f"{out}/complete.txt"):
    k, sampling, wall, cpu = l.split()
    comp[int(k)] = (float(sampling), float(wall), float(cpu))
corename = bench_ms(1, 0)[1]
loadavgs = [l.split() for l in open(f"{out}/loadavg.txt")]
l1 = [float(x[1]) for x in loadavgs]

cases = []
for c in (1, 8, 32):
    chunks = [json.load(open(f"{out}/load-{c}-{k}.json")) for k in range(1, K + 1)]
    bms = [bench_ms(c, k)[0] for k in range(K + 1)]
    bench_rate = [c * 1000.0 / (steps * ms) for ms in bms]
    ref_rate = [1.0 / comp[k][0] for k in range(K + 1)] if c == 1 else bench_rate
    rates = [j["throughput"]["requests_per_s"] for j in chunks]
    paired = [rates[k] / ((ref_rate[k] + ref_rate[k + 1]) / 2) for k in range(K)]
    paired_bench = [rates[k] / ((bench_rate[k] + bench_rate[k + 1]) / 2) for k in range(K)]
    ok = sum(j["requests"]["ok"] for j in chunks)
    span = sum(j["throughput"]["seconds"] for j in chunks)
    b0, b1 = metrics(f"{out}/metrics-{c}-before.txt"), metrics(f"{out}/metrics-{c}-after.txt")
    d = lambda key: b1.get(key, 0) - b0.get(key, 0)
    nsteps = d("mdcd_steps_total")
    ticks, hz = map(int, open(f"{out}/cpu-{c}.txt").read().split())
    per_req = []
    for line in open(f"{out}/done-{c}.log"):
        f = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
        if "compute_ms" in f and "steps" in f:
            per_req.append(float(f["compute_ms"]) / float(f["steps"]))
    lat = {h: {q: round(med(j["latency_ms"][h][q] for j in chunks), 1) for q in ("p50", "p90", "p99")}
           for h in ("queue_wait", "first_frame", "total")}
    # the early-frames mode, in the same chunks (after the whole-window run of each), on the
    # daemon without latency scheduling (fifo, "before") and on the one with it ("after")
    def early_stats(m):
        ech = [json.load(open(f"{out}/early-{m}-{c}-{k}.json")) for k in range(1, K + 1)]
        erates = [j["throughput"]["requests_per_s"] for j in ech]
        eok = sum(j["requests"]["ok"] for j in ech)
        espan = sum(j["throughput"]["seconds"] for j in ech)
        elat = {h: {q: round(med(j["latency_ms"][h][q] for j in ech), 1) for q in ("p50", "p90", "p99")}
                for h in ("queue_wait", "first_frame", "total")}
        e = {
            "scheduling": m, "requests_ok": eok,
            "errors": sum(j["requests"]["errors"] + j["requests"]["violations"] + j["requests"]["lost"] for j in ech),
            "transitions_per_s": eok / espan if espan else 0, "chunk_transitions_per_s": erates,
            "paired_ratios": [erates[k] / ((ref_rate[k] + ref_rate[k + 1]) / 2) for k in range(K)],
            "latency_ms_median_over_chunks": elat,
        }
        e["ratio"] = med(e["paired_ratios"])
        e["ratio_vs_whole"] = med(erates[k] / rates[k] for k in range(K))
        return e
    early_case = early_stats("latency")
    early_fifo = early_stats("fifo")
    early_case["ratio_vs_fifo"] = med(early_case["chunk_transitions_per_s"][k] / early_fifo["chunk_transitions_per_s"][k]
                                      for k in range(K))
    cases.append({
        "connections": c, "chunks": K, "requests_ok": ok,
        "errors": sum(j["requests"]["errors"] + j["requests"]["violations"] + j["requests"]["lost"] for j in chunks),
        "transitions_per_s": ok / span if span else 0, "seconds": span,
        "chunk_transitions_per_s": rates, "reference": "mdc complete" if c == 1 else f"mdc bench B={c}",
        "reference_transitions_per_s_samples": ref_rate, "reference_transitions_per_s": statistics.mean(ref_rate),
        "bench_ms_per_step_samples": bms, "bench_ms_per_step_median": med(bms),
        "paired_ratios": paired, "ratio": med(paired), "ratio_vs_bench": med(paired_bench),
        "latency_ms_median_over_chunks": lat,
        "latency_p99_max_over_chunks_ms": round(max(j["latency_ms"]["total"]["p99"] for j in chunks), 1),
        "server_mean_batch": d("mdcd_rows_total") / nsteps if nsteps else 0,
        "server_ms_per_step": 1000 * d("mdcd_step_seconds_sum") / nsteps if nsteps else 0,
        "server_steps": nsteps,
        "server_request_ms_per_step_median": med(per_req) if per_req else 0,
        "server_cpu_cores": ticks / hz / span if span else 0,
        "server_cpu_s_per_transition": ticks / hz / ok if ok else 0,
        "client_cpu_fraction": max(j["client"]["cpu_fraction"] for j in chunks),
        "client_warnings": sorted({w for j in chunks for w in j["client"]["warnings"]}),
        "early": early_case,
        "early_fifo": early_fifo,
    })
idle = json.load(open(f"{out}/idle.json"))
byc = {c["connections"]: c for c in cases}
targets = [
    {"name": "1 client vs in-process mdc complete (median paired ratio)", "value": byc[1]["ratio"],
     "limit": 0.95, "unit": "ratio", "ok": byc[1]["ratio"] >= 0.95},
    {"name": "32 clients vs in-process batch 32 (median paired ratio)", "value": byc[32]["ratio"],
     "limit": 0.80, "unit": "ratio", "ok": byc[32]["ratio"] >= 0.80},
    {"name": f"{idle['wanted']} idle connections, resident memory", "value": idle["delta_mb"],
     "limit": 50.0, "unit": "MB",
     "ok": idle["connected"] == idle["wanted"] and idle["hello_replies"] == idle["wanted"] and idle["delta_mb"] <= 50.0},
    {"name": "early frames, 1 client: first frame p50 (median over chunks)",
     "value": byc[1]["early"]["latency_ms_median_over_chunks"]["first_frame"]["p50"], "limit": 50.0, "unit": "ms",
     "ok": byc[1]["early"]["latency_ms_median_over_chunks"]["first_frame"]["p50"] <= 50.0},
    {"name": "early frames, 32 clients: first frame p50 (median over chunks)",
     "value": byc[32]["early"]["latency_ms_median_over_chunks"]["first_frame"]["p50"], "limit": 500.0, "unit": "ms",
     "ok": byc[32]["early"]["latency_ms_median_over_chunks"]["first_frame"]["p50"] <= 500.0},
    {"name": "early frames, 32 clients: throughput with latency scheduling / without (median over chunks)",
     "value": byc[32]["early"]["ratio_vs_fifo"], "limit": 0.95, "unit": "ratio",
     "ok": byc[32]["early"]["ratio_vs_fifo"] >= 0.95},
]
cs = [v[0] for v in comp.values()]
summary = {
    "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "nproc": os.cpu_count(),
    "openblas_core": corename, "threads": threads, "steps": steps, "gap": 90, "model": model,
    "early": sys.argv[9],
    "elapsed_s": elapsed, "loadavg_1min": [[x[0], float(x[1])] for x in loadavgs],
    "loadavg_1min_max": max(l1), "loadavg_1min_mean": round(sum(l1) / len(l1), 2),
    "complete_runs": [{"sampling_s": v[0], "wall_s": v[1], "cpu_s": v[2]} for _, v in sorted(comp.items())],
    "served": cases, "idle": idle, "drain_exit": drain_rc, "targets": targets,
}
json.dump(summary, open(f"{out}/summary.json", "w"), indent=1)

f3 = lambda h: f"{h['p50']:.0f} / {h['p90']:.0f} / {h['p99']:.0f}"
rng = lambda v, f="{:.2f}": f"{f.format(min(v))}–{f.format(max(v))}"
print(f"mdcd serving benchmark, {summary['date']}: {summary['nproc']} cores, OpenBLAS {corename}, "
      f"{threads} BLAS threads, 90-frame gap, {steps} DDIM steps, {K} chunks per case, early "
      f"frames mode: --early {summary['early']}, load average (1 min) {min(l1):.2f}–{max(l1):.2f}, {elapsed} s")
print()
print("| case | served transitions/s | in-process transitions/s | paired ratio (chunks) | total p50 / p90 / p99 ms | queue wait p50 / p90 / p99 ms | first frame p50 / p90 / p99 ms | server mean batch; ms/step: step mean / request median (in-process) | target | result |")
print("|---|---:|---|---|---|---|---|---|---|---|")
for c in cases:
    n = c["connections"]
    t = {1: targets[0], 32: targets[1]}.get(n)
    tgt = f"≥ {t['limit']:.2f}" if t else "—"
    res = ("PASS" if t["ok"] else "MISS") if t else ""
    ref = f"{c['reference_transitions_per_s']:.3f} ({c['reference']}, {rng(c['reference_transitions_per_s_samples'], '{:.2f}')})"
    extra = f"; vs bench B=1 {c['ratio_vs_bench']:.2f}" if n == 1 else ""
    print(f"| mdcd, {n} client{'s' if n > 1 else ''} ({c['requests_ok']} ok, {c['errors']} err) | "
          f"{c['transitions_per_s']:.3f} | {ref} | **{c['ratio']:.2f}** ({rng(c['paired_ratios'])}{extra}) | "
          f"{f3(c['latency_ms_median_over_chunks']['total'])} | {f3(c['latency_ms_median_over_chunks']['queue_wait'])} | "
          f"{f3(c['latency_ms_median_over_chunks']['first_frame'])} | {c['server_mean_batch']:.1f}; "
          f"{c['server_ms_per_step']:.1f} / {c['server_request_ms_per_step_median']:.1f} ({c['bench_ms_per_step_median']:.1f} at B={n}) | {tgt} | {res} |")
for c, key in [(c, key) for key in ("early_fifo", "early") for c in cases]:
    n, e = c["connections"], c[key]
    t = {1: targets[3], 32: targets[4]}.get(n) if key == "early" else None
    tgt = f"first frame p50 ≤ {t['limit']:.0f} ms" if t else "—"
    res = ("PASS" if t["ok"] else "MISS") if t else ""
    if key == "early" and n == 32:
        t2 = targets[5]
        tgt += f"; vs without ≥ {t2['limit']:.2f} ({e['ratio_vs_fifo']:.2f})"
        res += " / " + ("PASS" if t2["ok"] else "MISS")
    how = "latency scheduling" if key == "early" else "every request every step"
    print(f"| mdcd, {n} client{'s' if n > 1 else ''}, early frames, {how} ({e['requests_ok']} ok, {e['errors']} err) | "
          f"{e['transitions_per_s']:.3f} | (as above) | **{e['ratio']:.2f}** ({rng(e['paired_ratios'])}; "
          f"vs whole window {e['ratio_vs_whole']:.2f}) | {f3(e['latency_ms_median_over_chunks']['total'])} | "
          f"{f3(e['latency_ms_median_over_chunks']['queue_wait'])} | **{f3(e['latency_ms_median_over_chunks']['first_frame'])}** | | {tgt} | {res} |")
t = targets[2]
print(f"| {idle['connected']} idle connections ({idle['hello_replies']} hello replies) | | | | | | | VmRSS "
      f"{idle['rss_kb_before'] / 1024:.1f} → {idle['rss_kb_open'] / 1024:.1f} MB: "
      f"+{idle['delta_mb']:.1f} MB ({idle['kb_per_connection']:.1f} kB each) | ≤ 50 MB | {'PASS' if t['ok'] else 'MISS'} |")
print()
print(f"in-process `mdc complete` ({len(cs)} runs): sampling {med(cs):.3f} s median ({rng(cs, '{:.3f}')}), "
      f"process wall {med(v[1] for v in comp.values()):.3f} s, CPU {med(v[2] for v in comp.values()):.2f} s (start and model load included)")
for c in cases:
    w = "; ".join(c["client_warnings"])
    print(f"{c['connections']:>2} clients: served {rng(c['chunk_transitions_per_s'], '{:.3f}')} transitions/s per chunk; "
          f"mdcd used {c['server_cpu_cores']:.2f} cores, {c['server_cpu_s_per_transition']:.2f} CPU-s per transition; "
          f"mdc-load at most {100 * c['client_cpu_fraction']:.0f}% of a core{('; client warning: ' + w) if w else ''}")
print("load average (1 min) at each phase: " + ", ".join(f"{x[0]} {x[1]}" for x in loadavgs))
print(f"drain (SIGTERM): exit {drain_rc}; summary: {out}/summary.json")
sys.exit(1 if strict and not all(t["ok"] for t in targets) else 0)
EOF
