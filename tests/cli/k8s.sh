#!/usr/bin/env bash
# tests/cli/k8s.sh - deploy/k8s/mdcd.yaml is consistent with mdcd.
#
# Parsed with PyYAML (no cluster needed): a ConfigMap, a Deployment and a Service; the
# ConfigMap's mdcd.conf is accepted by the built mdcd (--print-config) and its port is the
# container port, the probes' port and the Service's target; readiness and startup probe
# /readyz, liveness probes /healthz; drain_timeout + preStop sleep + 5 s of final-message
# grace fit in terminationGracePeriodSeconds; the pod runs as non-root with no capabilities.
# Then the probes are exercised for real: mdcd started with that config (loopback, port 0, an
# untrained default-size model) answers /readyz 200 and /healthz 200, and /readyz turns 503 once SIGTERM
# arrives while a long request keeps the drain going; the process then exits 0.
# Skips (77) when PyYAML is absent.
set -u
fail=0 passed=0 failed=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { skip_summary $((passed + failed)); echo "$passed passed, $failed failed"; exit $fail; }
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
if ! /usr/bin/python3 -c "import yaml" 2>/dev/null; then
    echo "SKIP: PyYAML not installed (Debian package python3-yaml)"
    exit 77
fi
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do { kill -KILL "$p" && wait "$p"; } 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
cat >"$tmp/facts.py" <<'PY'
import re, sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
kinds = {d["kind"]: d for d in docs}
print("kinds", " ".join(sorted(kinds)))
conf = kinds["ConfigMap"]["data"]["mdcd.conf"]
open(sys.argv[2] + "/mdcd.conf", "w").write(conf)
pod = kinds["Deployment"]["spec"]["template"]["spec"]
c = pod["containers"][0]
ports = {p["name"]: p["containerPort"] for p in c["ports"]}
for n in ("readinessProbe", "startupProbe", "livenessProbe"):
    p = c.get(n, {}).get("httpGet", {})
    print(n, p.get("path"), ports.get(p.get("port"), p.get("port")))
print("containerPort", list(ports.values())[0])
svc = kinds["Service"]["spec"]["ports"][0]
print("serviceTarget", ports.get(svc["targetPort"], svc["targetPort"]))
print("selectorMatch", int(kinds["Service"]["spec"]["selector"] ==
                           kinds["Deployment"]["spec"]["selector"]["matchLabels"]))
m = re.search(r"^drain_timeout\s*=\s*([0-9.]+)", conf, re.M)
print("drain", m.group(1) if m else "30")
pre = c.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
print("prestop", pre[-1] if pre and pre[0].endswith("sleep") else 0)
print("grace", pod.get("terminationGracePeriodSeconds", 30))
sc = c.get("securityContext", {})
print("hardened", int(bool(pod.get("securityContext", {}).get("runAsNonRoot")) and
                      sc.get("capabilities", {}).get("drop") == ["ALL"] and
                      sc.get("allowPrivilegeEscalation") is False))
print("configMount", int(any(v["mountPath"] == "/etc/mdcd" for v in c.get("volumeMounts", []))))
print("args", " ".join(c.get("args", [])))
PY
/usr/bin/python3 "$tmp/facts.py" "$src/deploy/k8s/mdcd.yaml" "$tmp" >"$tmp/facts" 2>&1
check "manifest parses" test $? -eq 0
sed 's/^/    /' "$tmp/facts"
fact() { awk -v k="$1" '$1 == k { $1 = ""; sub(/^ /, ""); print }' "$tmp/facts"; }
port=$(sed -n 's/^port *= *\([0-9]*\).*/\1/p' "$tmp/mdcd.conf" 2>/dev/null)
check "ConfigMap, Deployment and Service" test "$(fact kinds)" = "ConfigMap Deployment Service"
check "readiness probe: /readyz on port $port" test "$(fact readinessProbe)" = "/readyz $port"
check "startup probe: /readyz on port $port" test "$(fact startupProbe)" = "/readyz $port"
check "liveness probe: /healthz on port $port" test "$(fact livenessProbe)" = "/healthz $port"
check "container port = config port = Service target ($port)" \
    test "$(fact containerPort)" = "$port" -a "$(fact serviceTarget)" = "$port"
check "Service selects the Deployment's pods" test "$(fact selectorMatch)" = 1
check "args read the mounted config" \
    test "$(fact args)" = "--config /etc/mdcd/mdcd.conf" -a "$(fact configMount)" = 1
check "drain_timeout $(fact drain) + preStop $(fact prestop) + 5 s grace <= terminationGracePeriodSeconds $(fact grace)" \
    awk -v d="$(fact drain)" -v p="$(fact prestop)" -v g="$(fact grace)" 'BEGIN { exit !(d + p + 5 <= g) }'
check "non-root, no capabilities, no privilege escalation" test "$(fact hardened)" = 1
if ! command -v mdcd >/dev/null || ! command -v mdc >/dev/null; then
    skip_case "live probes" "mdcd or mdc not on PATH"
    finish
fi
mdcd --config "$tmp/mdcd.conf" --print-config >"$tmp/print.txt" 2>&1
check "the ConfigMap's mdcd.conf is accepted by mdcd" test $? -eq 0
# the default config (4.4M parameters): a request lasts long enough to probe the drain
mdc init --config default --out "$tmp/m.safetensors" >/dev/null
status() { # status PORT PATH: the HTTP status code
    timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
        printf "GET %s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" "$1" >&3 &&
        head -1 <&3' "$1" "$2" 2>/dev/null | awk '{ print $2 }'
}
# the pod's config, on loopback and a free port, with a tiny model
OPENBLAS_NUM_THREADS=1 mdcd --config "$tmp/mdcd.conf" --listen 127.0.0.1 --port 0 \
    --model "$tmp/m.safetensors" --web-root "$tmp/none" >/dev/null 2>"$tmp/mdcd.log" &
pid=$!
pids+=($pid)
p=""
for _ in $(seq 100); do
    p=$(grep -o 'msg="listening" .*port=[0-9]*' "$tmp/mdcd.log" | grep -o "port=[0-9]*" | cut -d= -f2)
    [[ -n $p && $(status "$p" /readyz) == 200 ]] && break
    sleep 0.1
done
check "live: /readyz 200 once the model is loaded" test "$(status "${p:-1}" /readyz)" = 200
check "live: /healthz 200" test "$(status "${p:-1}" /healthz)" = 200
lp=""
if command -v mdc-load >/dev/null; then
    # One request in flight through the drain, sized from this machine's own step time now
    # (mdc bench on the same model, under the same load): about 3 s of sampling, well inside
    # drain_timeout (20 s) and far longer than the probes below take. It is in flight when
    # mdcd reports it active (/metrics), not after a fixed sleep.
    ms=$(OPENBLAS_NUM_THREADS=1 mdc bench --model "$tmp/m.safetensors" --batches 1 --reps 3 --threads 1 2>/dev/null |
        sed -n 's/.*"ms_per_step":\([0-9.]*\).*/\1/p' | head -1)
    steps=$(awk -v m="${ms:-2}" 'BEGIN { s = int(3000 / (m > 0 ? m : 2)); print (s < 20 ? 20 : (s > 1000 ? 1000 : s)) }')
    echo "one step ${ms:-?} ms now: the request in flight gets $steps steps"
    timeout 60 mdc-load --server "127.0.0.1:$p" --connections 1 --requests 1 --steps "$steps" \
        --quiet --max-error-rate 1 >"$tmp/load.txt" 2>&1 &
    lp=$!
    active() { # mdcd_active_requests from /metrics
        timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
            printf "GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" >&3 &&
            cat <&3' "$p" 2>/dev/null | awk '$1 == "mdcd_active_requests" { print $2 }'
    }
    for _ in $(seq 200); do [[ $(active) == 1 ]] && break; sleep 0.05; done
else
    skip_case "live drain with a request in flight" "mdc-load not on PATH"
fi
kill -TERM $pid
for _ in $(seq 20); do grep -q 'msg="draining"' "$tmp/mdcd.log" && break; sleep 0.05; done
r=$(status "$p" /readyz) h=$(status "$p" /healthz)
echo "during the drain: /readyz ${r:-no answer}, /healthz ${h:-no answer}"
if [[ -n $lp ]]; then
    check "live: /readyz 503 while draining (the pod leaves the Service)" test "$r" = 503
    check "live: /healthz still 200 while draining (no liveness restart)" test "$h" = 200
    wait "$lp"
    check "live: the request in flight still ended done" grep -q "1 sent, 1 ok" "$tmp/load.txt"
    if ! grep -q "1 sent, 1 ok" "$tmp/load.txt"; then
        echo "mdc-load said:"; sed 's/^/    /' "$tmp/load.txt"
        grep -E 'level=(warn|error)' "$tmp/mdcd.log" | head -5
    fi
fi
for _ in $(seq 300); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
wait $pid
check "live: exits 0 after the drain" test $? -eq 0
finish
