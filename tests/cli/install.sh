#!/usr/bin/env bash
# tests/cli/install.sh - `cmake --install` into a staging root, then run what was installed.
#
#  1. DESTDIR=$tmp/root cmake --install $MDC_BUILD_DIR --prefix /usr: every file lands in its
#     FHS place (/usr/sbin/mdcd, /usr/bin/mdc, /etc/mdcd/mdcd.conf, the unit under
#     /usr/lib/systemd/system, docs under /usr/share/doc/mdcd, the bundled model under
#     /usr/share/mdcd/models when models/default.safetensors exists); with the prefix /usr the
#     unit and config are the checked-in files byte for byte; the binaries carry no RPATH and
#     every shared library they need resolves.
#  2. The installed programs run from the staging root: `mdc info`, `mdc init --config tiny`,
#     `mdcd --print-config` with the installed config (the shipped config is valid for the
#     shipped binary), then the installed mdcd with that config on a free loopback port:
#     /healthz, /readyz, /metrics (its build-info version is the project's), requests through
#     the installed mdc-load, SIGTERM -> exit 0.
#  3. --prefix /usr/local: the unit and config are rewritten to that layout
#     (/usr/local/sbin/mdcd, /usr/local/etc/mdcd/mdcd.conf, /usr/local/share/mdcd/...).
set -u
fail=0 passed=0 failed=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { skip_summary $((passed + failed)); echo "$passed passed, $failed failed"; exit $fail; }
wait_exit() { # wait_exit PID SECONDS: its exit status, or 124 (and SIGKILL) past SECONDS
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        kill -0 "$1" 2>/dev/null || { wait "$1"; return; }
        sleep 0.1
    done
    kill -KILL "$1" 2>/dev/null
    wait "$1" 2>/dev/null
    return 124
}
src=${MDC_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
build=${MDC_BUILD_DIR:-$src/build}
if [[ ! -f $build/cmake_install.cmake ]]; then
    echo "SKIP: $build is not a configured build folder (set MDC_BUILD_DIR)"
    exit 77
fi
if [[ ! -x $build/server/mdcd ]]; then
    echo "SKIP: $build has no mdcd (built with MDC_BUILD_SERVER=OFF?)"
    exit 77
fi
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do { kill -KILL "$p" && wait "$p"; } 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
http() { # http PORT PATH: the raw response (status line, headers, body)
    timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
        printf "GET %s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" "$1" >&3 &&
        cat <&3' "$1" "$2" 2>/dev/null | tr -d '\r'
}

# ---- 1. layout
root=$tmp/root
DESTDIR=$root timeout 120 cmake --install "$build" --prefix /usr >"$tmp/install.log" 2>&1
check "cmake --install into a staging root: exit 0" test $? -eq 0
grep -v "^-- \(Installing\|Up-to-date\|Set runtime path\)" "$tmp/install.log" | sed 's/^/    /'
echo "installed: $(find "$root" -type f | wc -l) files"
for f in usr/sbin/mdcd usr/bin/mdc etc/mdcd/mdcd.conf usr/lib/systemd/system/mdcd.service \
    usr/share/doc/mdcd/SERVER.md; do
    check "installed /$f" test -s "$root/$f"
done
for f in docs/DEPLOY.md proto/PROTOCOL.md; do
    [[ -f $src/$f ]] && check "installed /usr/share/doc/mdcd/$(basename $f)" \
        test -s "$root/usr/share/doc/mdcd/$(basename $f)"
done
[[ -d $src/clients/mdc-load ]] && check "installed /usr/bin/mdc-load" test -x "$root/usr/bin/mdc-load"
[[ -d $src/clients/web ]] && check "installed /usr/share/mdcd/web/" test -d "$root/usr/share/mdcd/web"
model_src=$src/models/default.safetensors
if [[ -f $model_src ]]; then
    check "bundled model installed, identical" \
        cmp -s "$model_src" "$root/usr/share/mdcd/models/default.safetensors"
else
    echo "note: models/default.safetensors absent: no bundled model to install (issue 3)"
    check "no stray models folder without a model" test ! -e "$root/usr/share/mdcd/models"
fi
check "unit is deploy/mdcd.service byte for byte (prefix /usr)" \
    cmp -s "$src/deploy/mdcd.service" "$root/usr/lib/systemd/system/mdcd.service"
check "config is deploy/mdcd.conf byte for byte (prefix /usr)" \
    cmp -s "$src/deploy/mdcd.conf" "$root/etc/mdcd/mdcd.conf"
for b in usr/sbin/mdcd usr/bin/mdc; do
    check "/$b: no RPATH/RUNPATH" bash -c "! readelf -d '$root/$b' | grep -qE 'RPATH|RUNPATH'"
    check "/$b: every shared library resolves" bash -c "! ldd '$root/$b' | grep -q 'not found'"
done
check "libwebsockets-evlib_uv.so present (dlopen'ed by lws, not in ldd)" \
    bash -c "ls /usr/lib/*/libwebsockets-evlib_uv.so* >/dev/null 2>&1"

# ---- 2. run the installed programs
mdc=$root/usr/bin/mdc mdcd=$root/usr/sbin/mdcd conf=$root/etc/mdcd/mdcd.conf
"$mdc" info --config tiny >"$tmp/info.txt" 2>&1
check "installed mdc info --config tiny: exit 0" test $? -eq 0
check "installed mdc info: parameter count printed" grep -q "^parameters: " "$tmp/info.txt"
"$mdc" init --config tiny --out "$tmp/tiny.safetensors" >"$tmp/init.txt" 2>&1
check "installed mdc init --config tiny" test -s "$tmp/tiny.safetensors"
model=$tmp/tiny.safetensors
[[ -f $root/usr/share/mdcd/models/default.safetensors ]] && model=$root/usr/share/mdcd/models/default.safetensors
"$mdcd" --config "$conf" --print-config >"$tmp/print.txt" 2>&1
check "installed mdcd accepts the installed config (--print-config exit 0)" test $? -eq 0
check "--print-config shows the FHS model path" \
    grep -qx 'model = "/usr/share/mdcd/models/default.safetensors"' "$tmp/print.txt"
"$mdcd" --help >"$tmp/help.txt" 2>&1
check "installed mdcd --help" grep -q "^usage: mdcd" "$tmp/help.txt"

OPENBLAS_NUM_THREADS=1 "$mdcd" --config "$conf" --port 0 --listen 127.0.0.1 \
    --model "$model" --web-root "$root/usr/share/mdcd/web" >/dev/null 2>"$tmp/mdcd.log" &
pid=$!
pids+=($pid)
port=""
for _ in $(seq 300); do
    port=$(grep -o 'msg="listening" .*port=[0-9]*' "$tmp/mdcd.log" | grep -o "port=[0-9]*" | cut -d= -f2)
    [[ -n $port ]] && grep -q 'msg="model loaded"' "$tmp/mdcd.log" && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.1
done
check "installed mdcd listens on loopback (port ${port:-?}) with $(basename "$model")" test -n "$port"
if [[ -n $port ]]; then
    http "$port" /healthz >"$tmp/healthz"
    check "/healthz: 200 ok" bash -c "head -1 '$tmp/healthz' | grep -q ' 200 ' && tail -1 '$tmp/healthz' | grep -qx ok"
    ready=""
    for _ in $(seq 100); do
        http "$port" /readyz >"$tmp/readyz"
        head -1 "$tmp/readyz" | grep -q " 200 " && ready=1 && break
        sleep 0.1
    done
    check "/readyz: 200 ready" test -n "$ready"
    http "$port" /metrics >"$tmp/metrics"
    version=$(sed -n 's/^project(mdcd VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
    check "/metrics: mdcd_build_info{version=\"$version\"} 1" \
        grep -q "^mdcd_build_info{version=\"$version\"} 1" "$tmp/metrics"
    if [[ -x $root/usr/bin/mdc-load ]]; then
        timeout 60 "$root/usr/bin/mdc-load" --server "127.0.0.1:$port" --connections 2 \
            --requests 8 --steps 5 --quiet >"$tmp/load.txt" 2>&1
        check "installed mdc-load through installed mdcd: 8 requests ok" \
            grep -q "8 sent, 8 ok, 0 errors, 0 violations" "$tmp/load.txt"
        sed -n 's/^  requests/    requests/p' "$tmp/load.txt"
    else
        skip_case "installed mdc-load through installed mdcd" "no mdc-load in this build"
    fi
    kill -TERM $pid
    wait_exit $pid 40
    code=$?
    check "SIGTERM: installed mdcd exits 0 (got $code)" test $code -eq 0
else
    sed 's/^/    /' "$tmp/mdcd.log" | tail -5
fi

# ---- 3. another prefix
root2=$tmp/root2
DESTDIR=$root2 timeout 120 cmake --install "$build" --prefix /usr/local >"$tmp/install2.log" 2>&1
check "--prefix /usr/local: exit 0" test $? -eq 0
u2=$root2/usr/local/lib/systemd/system/mdcd.service
check "--prefix /usr/local: ExecStart=/usr/local/sbin/mdcd --config /usr/local/etc/mdcd/mdcd.conf" \
    grep -qx "ExecStart=/usr/local/sbin/mdcd --config /usr/local/etc/mdcd/mdcd.conf" "$u2"
check "--prefix /usr/local: config at /usr/local/etc/mdcd, model under /usr/local/share/mdcd" \
    grep -q '^model = "/usr/local/share/mdcd/models/default.safetensors"' "$root2/usr/local/etc/mdcd/mdcd.conf"
check "--prefix /usr/local: binaries under it" test -x "$root2/usr/local/sbin/mdcd" -a -x "$root2/usr/local/bin/mdc"
check "--prefix /usr/local: nothing outside it" test "$(ls "$root2")" = usr -a "$(ls "$root2/usr")" = local
finish
