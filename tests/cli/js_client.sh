#!/usr/bin/env bash
# The JavaScript client library (clients/js) with Node's built-in test runner against a real
# mdcd on 127.0.0.1 (a free port, a small untrained model): decoder, requests, error codes,
# cancel, retry, reconnect, keepalive, rigs and rotations, the token as a subprotocol (a second
# mdcd with a token file), npm pack and an offline install (clients/js/test/*.test.mjs). Skips (77) when node or
# clients/js/node_modules (the `ws` package: cd clients/js && npm ci) is missing.
set -u
here=$(cd "$(dirname "$0")" && pwd)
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
port=
for _ in $(seq 1 200); do
    if grep -q 'msg="model loaded"' "$tmp/mdcd.log" 2>/dev/null; then
        port=$(grep -o 'msg="listening".* port=[0-9]*' "$tmp/mdcd.log" | grep -o 'port=[0-9]*' | cut -d= -f2)
        [[ -n $port ]] && break
    fi
    sleep 0.05
done
if [[ -z $port ]]; then
    echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1
fi
echo "mdcd on 127.0.0.1:$port"
# a second daemon that needs a bearer token (the browser form: a subprotocol value)
printf 'js-test-token-%s' "$RANDOM$RANDOM" >"$tmp/token"
"$mdcd" --listen 127.0.0.1 --port 0 --model "$tmp/tiny.safetensors" --web_root "$tmp" \
    --workers 1 --token_file "$tmp/token" >"$tmp/mdcd-token.log" 2>&1 &
tpid=$!
tport=
for _ in $(seq 1 200); do
    if grep -q 'msg="model loaded"' "$tmp/mdcd-token.log" 2>/dev/null; then
        tport=$(grep -o 'msg="listening".* port=[0-9]*' "$tmp/mdcd-token.log" | grep -o 'port=[0-9]*' | cut -d= -f2)
        [[ -n $tport ]] && break
    fi
    sleep 0.05
done
[[ -n $tport ]] || { echo "mdcd (token) did not start:"; cat "$tmp/mdcd-token.log"; exit 1; }
cd "$js" || exit 1
MDC_TOKEN_URL="ws://127.0.0.1:$tport/" MDC_TOKEN=$(cat "$tmp/token") MDC_URL="ws://127.0.0.1:$port/" timeout 180 node --test --test-reporter=spec test/*.test.mjs
rc=$?
kill -TERM "$pid"
wait "$pid"
code=$?
pid=
if [[ $code != 0 ]]; then
    echo "not ok  mdcd exited with $code after the tests"; tail -20 "$tmp/mdcd.log"; rc=1
fi
exit $rc
