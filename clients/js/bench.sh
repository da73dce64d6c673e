#!/usr/bin/env bash
# Starts mdcd on 127.0.0.1 (a free port) with the bundled model (models/default.safetensors,
# or $MDC_MODEL) and runs bench.mjs against it: bundle size, decode rate, and the time from
# `complete` to the first frame at 20 and 100 steps as the library measures it.
#   MDC_BUILD_DIR=build bash clients/js/bench.sh [bench.mjs options, e.g. --reps 5 --json]
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../../tests/cli/lib/mdcd.sh"
root=$(cd "$here/../.." && pwd)
bd=${MDC_BUILD_DIR:-$root/build}
[[ $bd = /* ]] || bd=$root/$bd
mdcd=$(command -v mdcd || echo "$bd/server/mdcd")
model=${MDC_MODEL:-$root/models/default.safetensors}
[[ -x $mdcd ]] || { echo "bench.sh: mdcd is not built ($mdcd)" >&2; exit 2; }
[[ -f $model ]] || { echo "bench.sh: no model at $model" >&2; exit 2; }
[[ -d $here/node_modules/ws ]] || { echo "bench.sh: cd clients/js && npm ci (the ws package)" >&2; exit 2; }
tmp=$(mktemp -d)
pid=
trap '[[ -n $pid ]] && kill -TERM $pid 2>/dev/null && wait $pid; rm -rf "$tmp"' EXIT
"$mdcd" --listen 127.0.0.1 --port 0 --model "$model" --web_root "$tmp" --workers 1 >"$tmp/log" 2>&1 &
pid=$!
port=$(mdcd_port "$tmp/log" 400)
[[ -n $port ]] || { echo "mdcd did not start:"; cat "$tmp/log"; exit 1; }
echo "mdcd on 127.0.0.1:$port, model $model; load average $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
node "$here/bench.mjs" --url "ws://127.0.0.1:$port/" "$@"
