#!/usr/bin/env bash
# The viewer's IMU plots of a transition between two real clips (tests/e2e/imu.test.mjs):
# mdcd with the bundled model and the real web root; the clips are the first 1.2 s and the
# last 1.4 s of the CMU walk 12_01 at the model rate (so B stands where the walk takes the
# actor: `complete` does not move clips, and two takes would stand metres apart), and the
# 90 frames between them are generated; Debian's chromium through playwright-core. Skips (77) when
# chromium, node, tests/e2e/node_modules, ../shared/data or the model is missing.
# Screenshot: tests/e2e/artifacts/viewer-imu-real.png (or $MDC_E2E_ARTIFACTS).
set -u
here=$(cd "$(dirname "$0")" && pwd)
. "$(dirname "$0")/lib/mdcd.sh"
root=$(cd "$here/../.." && pwd)
chromium=${MDC_CHROMIUM:-/usr/bin/chromium}
skip() { echo "SKIP: $1"; exit 77; }
[[ -x $chromium ]] || skip "no chromium at $chromium"
command -v node >/dev/null || skip "node is not installed"
[[ -d $root/tests/e2e/node_modules/playwright-core ]] || skip "tests/e2e/node_modules is absent (cd tests/e2e && npm ci)"
shared=${MDC_SHARED_DIR:-$root/../shared}
a=$shared/data/cmu/train/12/12_01.bvh
[[ -f $a ]] || skip "no $a (MDC_SHARED_DIR)"
model=$root/models/default.safetensors
[[ -f $model ]] || skip "no bundled model $model"
bd=${MDC_BUILD_DIR:-$root/build}
mdcd=$(command -v mdcd || echo "$bd/server/mdcd")
mdc=$(command -v mdc || echo "$bd/clients/mdc")
[[ -x $mdcd && -x $mdc ]] || skip "mdcd or mdc is not built"

tmp=$(mktemp -d)
pid=
cleanup() {
    [[ -n $pid ]] && kill -TERM "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT
"$mdc" convert "$a" --rate 50 --out "$tmp/walk.json" >/dev/null || exit 1
# frames [0, 60) and [150, end) of the walk (218 frames at 50 Hz)
node -e '
const fs = require("fs"), m = JSON.parse(fs.readFileSync(process.argv[1]));
const part = (a, b) => ({ ...m, frames: m.frames.slice(a, b) });
fs.writeFileSync(process.argv[2], JSON.stringify(part(0, 60)));
fs.writeFileSync(process.argv[3], JSON.stringify(part(150, m.frames.length)));
' "$tmp/walk.json" "$tmp/walk_a.json" "$tmp/walk_b.json" || exit 1
"$mdcd" --listen 127.0.0.1 --port 0 --model "$model" --web_root "$root/clients/web" \
    --workers 1 >"$tmp/mdcd.log" 2>&1 &
pid=$!
port=$(mdcd_port "$tmp/mdcd.log" 200)
[[ -n $port ]] || { echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1; }
MDC_VIEWER_URL="http://127.0.0.1:$port/" MDC_CHROMIUM=$chromium MDC_CLIP_A="$tmp/walk_a.json" \
    MDC_CLIP_B="$tmp/walk_b.json" timeout 180 node "$root/tests/e2e/imu.test.mjs"
rc=$?
kill -TERM "$pid"
wait "$pid"
code=$?
pid=
[[ $code == 0 ]] || { echo "not ok  mdcd exited with $code"; tail -20 "$tmp/mdcd.log"; rc=1; }
exit $rc
