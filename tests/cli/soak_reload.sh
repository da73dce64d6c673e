#!/usr/bin/env bash
# Soak with reloads (in the default run, 2.5 minutes): scripts/soak.sh under mixed load with a
# SIGHUP every 30 s (every third one finds a truncated model file, which must fail and keep
# the old model). Fails when resident memory grows by 5% or more after the first minute, when
# any request of the main load is lost or violates the protocol, when a request fails on the
# server, when no reload succeeds or the corrupt one is not refused, or when mdcd dies.
# MDC_SOAK_RELOAD_MINUTES changes the length.
set -u
here=$(cd "$(dirname "$0")/../.." && pwd)
for tool in mdc mdcd mdc-load curl; do
    command -v $tool >/dev/null || { echo "SKIP: $tool not found (needs the server build)"; exit 77; }
done
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
bash "$here/scripts/soak.sh" --minutes "${MDC_SOAK_RELOAD_MINUTES:-2.5}" --reload-every 30 \
    --max-growth 5 --out "$out/soak"
rc=$?
if ((rc == 0)); then
    /usr/bin/python3 - "$out/soak/soak.json" <<'PY' || rc=1
import json, sys
d = json.load(open(sys.argv[1]))
r, m, rl = d["requests"], d["rss_kb"], d["reloads"]
ok = r["served"] > 0 and r["violations"] == 0 and r["lost"] == 0
ok = ok and m["samples"] >= 8 and m["baseline_t_s"] >= 60 and m["growth_pct_one_model"] is not None
ok = ok and m["growth_pct_one_model"] < 5.0
ok = ok and rl["ok"] >= 2 and rl["failed"] >= 1
print("check: served %d, lost %d, reloads %d ok / %d refused, RSS growth after %.0f s %.2f%% "
      "(samples with one model alive)" % (r["served"], r["lost"], rl["ok"], rl["failed"], m["baseline_t_s"],
                     m["growth_pct_one_model"] or 0.0))
sys.exit(0 if ok else 1)
PY
fi
((rc == 0)) && echo "ok      soak with reloads" || echo "not ok  soak with reloads (rc $rc)"
exit $rc
