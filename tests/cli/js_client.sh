#!/usr/bin/env bash
# The JavaScript client library (clients/js) with Node's built-in test runner against a real
# mdcd on 127.0.0.1 (a free port, a small untrained model): decoder, requests, error codes,
# cancel, retry, reconnect, keepalive, rigs and rotations, the token as a subprotocol (a second
# mdcd with a token file), npm pack and an offline install (clients/js/test/*.test.mjs). Skips (77) when node or
# clients/js/node_modules (the `ws` package: cd clients/js && npm ci) is missing.
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$(dirname "$0")/lib/mdcd.sh"
root=$(cd "$here/../.." && pwd)
js=$root/clients/js
skip() { echo "SKIP: $1"; exit 77; }
command -v node >/dev/null || skip "node is not installed (apt-get install -y nodejs npm)"
[[ -d $js/node_modules/ws ]] || skip "clients/js/node_modules is absent (cd clients/js && npm ci)"
bd=${MDC_BUILD_DIR:-$root/build}
mdcd=$(command -v mdcd || echo "$bd/server/mdcd")
mdc=$(command -v mdc || echo "$bd/clients/mdc")
[[ -x $mdcd && -x $mdc ]] || skip "mdcd or mdc is not built"

tmp=$(mktemp -d)
pid=
tpid=
cleanup() {
    [[ -n $pid ]] && kill -TERM "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
    [[ -n $tpid ]] && kill -TERM "$tpid" 2>/dev/null && wait "$tpid" 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT
"$mdc" init --config tiny --seed 3 --out "$tmp/tiny.safetensors" >/dev/null || exit 1
"$mdcd" --listen 127.0.0.1 --port 0 --model "$tmp/tiny.safetensors" --web_root "$tmp" \
    --workers 1 --progress_every 1 >"$tmp/mdcd.log" 2>&1 &
pid=$!
port=$(mdcd_port "$tmp/mdcd.log" 200)
if [[ -z $port ]]; then
    echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1
fi
echo "mdcd on 127.0.0.1:$port"
# a second daemon that needs a bearer token (the browser form: a subprotocol value)
printf 'js-test-token-%s' "$RANDOM$RANDOM" >"$tmp/token"
"$mdcd" --listen 127.0.0.1 --port 0 --model "$tmp/tiny.safetensors" --web_root "$tmp" \
    --workers 1 --token_file "$tmp/token" >"$tmp/mdcd-token.log" 2>&1 &
tpid=$!
tport=$(mdcd_port "$tmp/mdcd-token.log" 200)
[[ -n $tport ]] || { echo "mdcd (token) did not start:"; cat "$tmp/mdcd-token.log"; exit 1; }
cd "$js" || exit 1
MDC_TOKEN_URL="ws://127.0.0.1:$tport/" MDC_TOKEN=$(cat "$tmp/token") MDC_URL="ws://127.0.0.1:$port/" timeout 180 node --test --test-reporter=spec test/*.test.mjs >"$tmp/node.log" 2>&1
rc=$?
cat "$tmp/node.log"
# Cases node:test skipped (three.js not vendored, an older server) are counted, not passed:
# the skip line of tests/cli/lib/skips.sh, and 77 when every case was skipped.
n_tests=$(sed -n 's/^ℹ tests \([0-9]*\)$/\1/p' "$tmp/node.log" | tail -1)
n_skip=$(sed -n 's/^ℹ skipped \([0-9]*\)$/\1/p' "$tmp/node.log" | tail -1)
if [[ ${n_skip:-0} -gt 0 ]]; then
    # the spec reporter marks a skipped case with "﹣ NAME (TIME) # REASON"
    names=$(grep '^ *﹣ ' "$tmp/node.log" | sed 's/^ *﹣ //; s/ ([0-9.]*m\{0,1\}s) # .*//' | paste -sd';' - | sed 's/;/; /g')
    echo "skipped $n_skip of ${n_tests:-?} cases: $names"
    [[ $rc == 0 && $n_skip == "${n_tests:-}" ]] && rc=77
fi
kill -TERM "$pid"
wait "$pid"
code=$?
pid=
if [[ $code != 0 ]]; then
    echo "not ok  mdcd exited with $code after the tests"; tail -20 "$tmp/mdcd.log"; rc=1
fi
exit $rc
