#!/usr/bin/env bash
# tests/cli/k8s_hpa.sh - deploy/k8s/hpa.yaml and deploy/k8s/prometheus-adapter.yaml, offline.
#
# No cluster here, so this is a schema and consistency check, not a deployment:
#  1. Schema (PyYAML and a hand-written subset of the autoscaling/v2 and policy/v1 schemas:
#     required fields, types, enums, ranges, and no unknown field at any level it knows, as
#     `kubectl --validate=strict` would refuse): a HorizontalPodAutoscaler and a
#     PodDisruptionBudget.
#  2. Against deploy/k8s/mdcd.yaml: the HPA targets that Deployment (apiVersion, kind, name),
#     the Deployment leaves `replicas` to the HPA, the PDB selects its pods; scale-in takes one
#     pod per period and the period is at least the pod's whole termination
#     (terminationGracePeriodSeconds >= preStop + drain_timeout + 5 s, which must hold too),
#     so at most one pod drains at a time; a scale-down stabilization of at least 5 minutes.
#  3. The adapter rule: its name is the HPA's metric; its seriesQuery and metricsQuery name
#     series a real mdcd exports (scraped from one on loopback); the metricsQuery, with the
#     adapter's template filled in as it fills it for a per-pod query, is valid PromQL
#     (`promtool check rules`) and computes the mean queue wait per pod, 0 for an idle pod
#     (`promtool test rules` on series of two pods).
# Skips (77) without PyYAML; the promtool parts are skipped without promtool, the scrape
# without mdcd.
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
if ! /usr/bin/python3 -c "import yaml" 2>/dev/null; then
    echo "SKIP: PyYAML not installed (Debian package python3-yaml)"
    exit 77
fi
tmp=$(mktemp -d)
pid=""
cleanup() {
    [[ -n $pid ]] && { kill -KILL "$pid" && wait "$pid"; } 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT

cat >"$tmp/schema.py" <<'PY'
# Prints "ok NAME" or "bad NAME: why" per check; the shell counts them.
import re, sys, yaml

hpa_docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
dep_docs = [d for d in yaml.safe_load_all(open(sys.argv[2])) if d]
adapter = yaml.safe_load(open(sys.argv[3]))
out = open(sys.argv[4] + "/adapter.txt", "w")
QTY = re.compile(r"^[0-9]+(\.[0-9]+)?(m|k|M|G|Ki|Mi|Gi)?$")
errs = []

def fail(where, why):
    errs.append(f"{where}: {why}")

def obj(v, where, required=(), optional=(), types=None):
    """v must be a mapping with the required keys and no keys outside required + optional."""
    if not isinstance(v, dict):
        fail(where, f"expected a mapping, got {type(v).__name__}")
        return {}
    for k in required:
        if k not in v:
            fail(where, f"missing required field {k}")
    for k in v:
        if k not in required and k not in optional:
            fail(where, f"unknown field {k}")
    for k, t in (types or {}).items():
        if k in v and not isinstance(v[k], t):
            fail(f"{where}.{k}", f"expected {t}, got {type(v[k]).__name__}")
    return v

def integer(v, where, lo, hi):
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        fail(where, f"expected an integer in [{lo}, {hi}], got {v!r}")

def quantity(v, where):
    if not isinstance(v, str) or not QTY.match(v):
        fail(where, f"not a Kubernetes quantity: {v!r}")
        return 0.0
    m = QTY.match(v)
    mult = {"m": 1e-3, "k": 1e3, "M": 1e6, "G": 1e9, "Ki": 1024, "Mi": 1024**2, "Gi": 1024**3}
    return float(v[: len(v) - len(m.group(2) or "")]) * mult.get(m.group(2), 1)

def meta(d, where):
    m = obj(d.get("metadata"), where + ".metadata", ["name"], ["labels", "namespace", "annotations"])
    if m.get("name") and not re.match(r"^[a-z0-9]([-a-z0-9]*[a-z0-9])?$", m["name"]):
        fail(where + ".metadata.name", "not a DNS-1123 name")

def metric_target(t, where):
    t = obj(t, where, ["type"], ["value", "averageValue", "averageUtilization"])
    if t.get("type") not in ("Value", "AverageValue", "Utilization"):
        fail(where + ".type", f"{t.get('type')!r} not Value, AverageValue or Utilization")
    key = {"Value": "value", "AverageValue": "averageValue", "Utilization": "averageUtilization"}.get(t.get("type"))
    if key and key not in t:
        fail(where, f"type {t['type']} needs {key}")
    return quantity(t[key], where + "." + key) if key in ("value", "averageValue") and key in t else None

def rules(r, where):
    r = obj(r, where, ["policies"], ["stabilizationWindowSeconds", "selectPolicy"])
    if "stabilizationWindowSeconds" in r:
        integer(r["stabilizationWindowSeconds"], where + ".stabilizationWindowSeconds", 0, 3600)
    if r.get("selectPolicy", "Max") not in ("Max", "Min", "Disabled"):
        fail(where + ".selectPolicy", f"{r['selectPolicy']!r}")
    pols = r.get("policies", [])
    if not isinstance(pols, list) or not pols:
        fail(where + ".policies", "expected a non-empty list")
        return r
    for i, p in enumerate(pols):
        p = obj(p, f"{where}.policies[{i}]", ["type", "value", "periodSeconds"])
        if p.get("type") not in ("Pods", "Percent"):
            fail(f"{where}.policies[{i}].type", f"{p.get('type')!r} not Pods or Percent")
        integer(p.get("value"), f"{where}.policies[{i}].value", 1, 10**6)
        integer(p.get("periodSeconds"), f"{where}.policies[{i}].periodSeconds", 1, 1800)
    return r

kinds = {d.get("kind"): d for d in hpa_docs}
print("ok kinds" if sorted(kinds) == ["HorizontalPodAutoscaler", "PodDisruptionBudget"] else
      f"bad kinds: {sorted(kinds)}")
h = kinds.get("HorizontalPodAutoscaler", {})
obj(h, "hpa", ["apiVersion", "kind", "metadata", "spec"])
if h.get("apiVersion") != "autoscaling/v2":
    fail("hpa.apiVersion", f"{h.get('apiVersion')!r}, expected autoscaling/v2")
meta(h, "hpa")
spec = obj(h.get("spec"), "hpa.spec", ["scaleTargetRef", "maxReplicas"],
           ["minReplicas", "metrics", "behavior"])
ref = obj(spec.get("scaleTargetRef"), "hpa.spec.scaleTargetRef", ["kind", "name"], ["apiVersion"])
integer(spec.get("minReplicas", 1), "hpa.spec.minReplicas", 1, 1000)
integer(spec.get("maxReplicas"), "hpa.spec.maxReplicas", 1, 1000)
metric_names, target = [], None
for i, m in enumerate(spec.get("metrics", [])):
    w = f"hpa.spec.metrics[{i}]"
    m = obj(m, w, ["type"], ["pods", "external", "object", "resource", "containerResource"])
    t = m.get("type")
    if t not in ("Pods", "External", "Object", "Resource", "ContainerResource"):
        fail(w + ".type", f"{t!r}")
        continue
    body = obj(m.get(t[0].lower() + t[1:]), f"{w}.{t[0].lower() + t[1:]}",
               ["metric", "target"] if t in ("Pods", "External") else ["target"],
               ["describedObject", "name", "container"])
    if t in ("Pods", "External"):
        mm = obj(body.get("metric"), w + ".metric", ["name"], ["selector"])
        metric_names.append(mm.get("name"))
        target = metric_target(body.get("target"), w + ".target")
        if t == "Pods" and body.get("target", {}).get("type") != "AverageValue":
            fail(w + ".target.type", "a Pods metric takes AverageValue only")
beh = obj(spec.get("behavior"), "hpa.spec.behavior", [], ["scaleUp", "scaleDown"])
up = rules(beh.get("scaleUp"), "hpa.spec.behavior.scaleUp") if "scaleUp" in beh else {}
down = rules(beh.get("scaleDown"), "hpa.spec.behavior.scaleDown") if "scaleDown" in beh else {}

p = kinds.get("PodDisruptionBudget", {})
obj(p, "pdb", ["apiVersion", "kind", "metadata", "spec"])
if p.get("apiVersion") != "policy/v1":
    fail("pdb.apiVersion", f"{p.get('apiVersion')!r}, expected policy/v1")
meta(p, "pdb")
ps = obj(p.get("spec"), "pdb.spec", ["selector"], ["maxUnavailable", "minAvailable",
                                                   "unhealthyPodEvictionPolicy"])
if ("maxUnavailable" in ps) == ("minAvailable" in ps):
    fail("pdb.spec", "exactly one of maxUnavailable and minAvailable")
obj(ps.get("selector"), "pdb.spec.selector", [], ["matchLabels", "matchExpressions"])
print("ok schema" if not errs else "bad schema: " + "; ".join(errs))

# ---- against the Deployment
dk = {d["kind"]: d for d in dep_docs}
dep = dk["Deployment"]
print("ok target" if (ref.get("kind"), ref.get("name"), ref.get("apiVersion")) ==
      ("Deployment", dep["metadata"]["name"], dep["apiVersion"]) else f"bad target: {ref}")
print("ok replicas-left-to-hpa" if "replicas" not in dep["spec"] else
      f"bad replicas-left-to-hpa: the Deployment sets replicas {dep['spec']['replicas']} (each apply would reset the HPA's count)")
lo, hi = spec.get("minReplicas", 1), spec.get("maxReplicas", 0)
print("ok min-max" if 2 <= lo <= hi else f"bad min-max: {lo}..{hi} (2 or more keep serving while one drains)")
print("ok pdb-selects" if ps.get("selector", {}).get("matchLabels") ==
      dep["spec"]["selector"]["matchLabels"] else "bad pdb-selects")
pod = dep["spec"]["template"]["spec"]
c = pod["containers"][0]
conf = dk["ConfigMap"]["data"]["mdcd.conf"]
m = re.search(r"^drain_timeout\s*=\s*([0-9.]+)", conf, re.M)
drain = float(m.group(1)) if m else 30.0
pre = c.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
prestop = float(pre[-1]) if pre and pre[0].endswith("sleep") else 0.0
grace = pod.get("terminationGracePeriodSeconds", 30)
print(f"ok termination {prestop:g}+{drain:g}+5<={grace}" if prestop + drain + 5 <= grace else
      f"bad termination: preStop {prestop} + drain_timeout {drain} + 5 > grace {grace}")
dpol = down.get("policies", [])
one = [q for q in dpol if q.get("type") == "Pods" and q.get("value") == 1]
slow = all(q.get("periodSeconds", 0) >= grace for q in dpol)
only = down.get("selectPolicy") == "Min" or len(dpol) == 1
print(f"ok scale-in-one-at-a-time (period >= grace {grace})" if one and slow and only else
      f"bad scale-in-one-at-a-time: {dpol} selectPolicy {down.get('selectPolicy')}")
print("ok scale-down-stabilized" if down.get("stabilizationWindowSeconds", 300) >= 300 else
      "bad scale-down-stabilized")
print("ok readiness-on-readyz" if c.get("readinessProbe", {}).get("httpGet", {}).get("path") == "/readyz"
      else "bad readiness-on-readyz")

# ---- the adapter rule
ar = [r for r in adapter.get("rules", []) if r.get("name", {}).get("as") in metric_names]
print("ok adapter-serves-the-metric" if len(ar) == 1 and metric_names else
      f"bad adapter-serves-the-metric: HPA wants {metric_names}")
if ar:
    r = ar[0]
    ov = r.get("resources", {}).get("overrides", {})
    print("ok adapter-per-pod" if ov.get("pod", {}).get("resource") == "pod" and
          ov.get("namespace", {}).get("resource") == "namespace" else "bad adapter-per-pod")
    q = r["metricsQuery"].replace("<<.GroupBy>>", "namespace, pod").replace(
        "<<.LabelMatchers>>", 'namespace="default",pod=~"mdcd-.*"')
    out.write(q.strip() + "\n")
    for s in sorted(set(re.findall(r"mdcd_[a-z0-9_]+", r["seriesQuery"] + " " + r["metricsQuery"]))):
        out.write("series " + s + "\n")
print(f"target {target}")
PY
/usr/bin/python3 "$tmp/schema.py" "$src/deploy/k8s/hpa.yaml" "$src/deploy/k8s/mdcd.yaml" \
    "$src/deploy/k8s/prometheus-adapter.yaml" "$tmp" >"$tmp/facts" 2>&1
check "hpa.yaml, mdcd.yaml and prometheus-adapter.yaml parse" test $? -eq 0
while read -r verdict rest; do
    case $verdict in
    ok) check "$rest" true ;;
    bad) check "${rest%%:*}" false; echo "    ${rest#*: }" ;;
    *) echo "    $verdict $rest" ;;
    esac
done <"$tmp/facts"

# ---- 3. the adapter's query against real series and PromQL
query=$(head -1 "$tmp/adapter.txt" 2>/dev/null)
echo "    adapter query, per pod: $query"
if command -v mdcd >/dev/null && command -v mdc >/dev/null; then
    mdc init --config tiny --out "$tmp/m.safetensors" >/dev/null
    OPENBLAS_NUM_THREADS=1 mdcd --model "$tmp/m.safetensors" --listen 127.0.0.1 --port 0 \
        --web-root "$tmp/none" >/dev/null 2>"$tmp/mdcd.log" &
    pid=$!
    port=$(mdcd_port "$tmp/mdcd.log" 200) || { echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1; }
    timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
        printf "GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" >&3 &&
        cat <&3' "$port" 2>/dev/null | tr -d '\r' >"$tmp/metrics.txt"
    kill -TERM "$pid"; wait "$pid"; pid=""
    missing=""
    for s in $(sed -n 's/^series //p' "$tmp/adapter.txt"); do
        grep -q "^$s[ {]" "$tmp/metrics.txt" || missing="$missing $s"
    done
    check "the adapter's series are in a real /metrics${missing:+ (missing:$missing)}" test -z "$missing"
else
    skip_case "adapter series in a real scrape" "mdcd or mdc not on PATH"
fi
if command -v promtool >/dev/null && [[ -n $query ]]; then
    cat >"$tmp/adapter.rules.yml" <<EOF
groups:
  - name: adapter
    rules:
      - record: adapter:mdcd_queue_wait_seconds_mean
        expr: '${query//\'/\'\'}'
EOF
    promtool check rules "$tmp/adapter.rules.yml" >"$tmp/pc.txt" 2>&1
    check "the adapter's metricsQuery is valid PromQL (promtool check rules)" test $? -eq 0
    sed 's/^/    /' "$tmp/pc.txt"
    cat >"$tmp/adapter.test.yml" <<'EOF'
rule_files: [adapter.rules.yml]
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      # mdcd-a: 10 requests a minute waiting 0.25 s each; mdcd-b: idle (no request started)
      - {series: 'mdcd_queue_wait_seconds_sum{namespace="default",pod="mdcd-a",instance="10.0.0.1:8700"}', values: '0+2.5x10'}
      - {series: 'mdcd_queue_wait_seconds_count{namespace="default",pod="mdcd-a",instance="10.0.0.1:8700"}', values: '0+10x10'}
      - {series: 'mdcd_queue_wait_seconds_sum{namespace="default",pod="mdcd-b",instance="10.0.0.2:8700"}', values: '4x10'}
      - {series: 'mdcd_queue_wait_seconds_count{namespace="default",pod="mdcd-b",instance="10.0.0.2:8700"}', values: '30x10'}
    promql_expr_test:
      - expr: adapter:mdcd_queue_wait_seconds_mean
        eval_time: 5m
        exp_samples:
          - {labels: 'adapter:mdcd_queue_wait_seconds_mean{namespace="default",pod="mdcd-a"}', value: 0.25}
          - {labels: 'adapter:mdcd_queue_wait_seconds_mean{namespace="default",pod="mdcd-b"}', value: 0}
EOF
    (cd "$tmp" && promtool test rules adapter.test.yml) >"$tmp/pt.txt" 2>&1
    check "the adapter's query gives the mean wait per pod, 0 when idle (promtool test rules)" test $? -eq 0
    sed 's/^/    /' "$tmp/pt.txt"
else
    skip_case "adapter query as PromQL" "promtool not installed (Debian package prometheus)"
fi
finish
