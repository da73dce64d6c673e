#!/usr/bin/env bash
# Runs the browser end-to-end test: vendors three.js if needed (scripts/fetch-web-deps.sh),
# starts mdcd on 127.0.0.1 (a free port) with a small untrained model and the real web root
# (clients/web), drives Debian's chromium with playwright-core (viewer.test.mjs, then the live
# avatar page: avatar.test.mjs), stops mdcd
# and checks it exited cleanly. Screenshots: tests/e2e/artifacts/ (git-ignored).
#
#   bash tests/e2e/run.sh          # mdcd and mdc from PATH, else $MDC_BUILD_DIR (default build)
# Exit: 0 pass, 1 fail, 77 skipped (chromium, node or node_modules missing).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$here/../cli/lib/mdcd.sh"
root=$(cd "$here/../.." && pwd)
chromium=${MDC_CHROMIUM:-/usr/bin/chromium}
skip() { echo "SKIP: $1"; exit 77; }
[[ -x $chromium ]] || skip "no chromium at $chromium (apt-get install -y chromium)"
command -v node >/dev/null || skip "node is not installed (apt-get install -y nodejs npm)"
[[ -d $here/node_modules/playwright-core ]] || skip "tests/e2e/node_modules is absent (cd tests/e2e && npm ci)"
bd=${MDC_BUILD_DIR:-$root/build}
mdcd=$(command -v mdcd || echo "$bd/server/mdcd")
mdc=$(command -v mdc || echo "$bd/clients/mdc")
[[ -x $mdcd && -x $mdc ]] || skip "mdcd or mdc is not built"

bash "$root/scripts/fetch-web-deps.sh" || echo "note: three.js could not be vendored; expecting the 2D fallback"
[[ -s $root/clients/web/vendor/three/three.module.js ]] && export MDC_EXPECT_THREE=1

tmp=$(mktemp -d)
pid=
cleanup() {
    [[ -n $pid ]] && kill -TERM "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
    [[ -n ${apid:-} ]] && kill -TERM "$apid" 2>/dev/null && wait "$apid" 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT
"$mdc" init --config tiny --seed 2 --out "$tmp/tiny.safetensors" >/dev/null || exit 1
"$mdcd" --listen 127.0.0.1 --port 0 --model "$tmp/tiny.safetensors" --web_root "$root/clients/web" \
    --workers 1 >"$tmp/mdcd.log" 2>&1 &
pid=$!
port=$(mdcd_port "$tmp/mdcd.log" 200)
if [[ -z $port ]]; then
    echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1
fi
echo "mdcd on 127.0.0.1:$port serving $root/clients/web"
MDC_VIEWER_URL="http://127.0.0.1:$port/" MDC_CHROMIUM=$chromium timeout 240 node "$here/viewer.test.mjs"
rc=$?
echo "--- the live avatar (clients/web/avatar.html)"
# with the bundled model when present (its motion stays on screen and its seams mean something)
aport=$port
apid=
if [[ -f $root/models/default.safetensors ]]; then
    "$mdcd" --listen 127.0.0.1 --port 0 --model "$root/models/default.safetensors" --web_root "$root/clients/web" \
        --workers 1 >"$tmp/mdcd-avatar.log" 2>&1 &
    apid=$!
    aport=$(mdcd_port "$tmp/mdcd-avatar.log" 400)
    [[ -n $aport ]] || { echo "mdcd (bundled model) did not start:"; cat "$tmp/mdcd-avatar.log"; rc=1; aport=$port; }
    export MDC_AVATAR_TRAINED=1
fi
MDC_VIEWER_URL="http://127.0.0.1:$aport/" MDC_CHROMIUM=$chromium timeout 240 node "$here/avatar.test.mjs" || rc=1
if [[ -n $apid ]]; then
    kill -TERM "$apid"
    wait "$apid" || { echo "not ok  mdcd (bundled model) exited with $? after the avatar test"; rc=1; }
    apid=
fi
kill -TERM "$pid"
wait "$pid"
code=$?
pid=
if [[ $code != 0 ]]; then
    echo "not ok  mdcd exited with $code after the browser test"; tail -20 "$tmp/mdcd.log"; rc=1
fi
exit $rc
