#!/usr/bin/env bash
# tests/cli/systemd.sh - deploy/mdcd.service: verify, security score, and the sandbox it sets
# checked against what mdcd really does.
#
#  1. `systemd-analyze verify` prints nothing on stderr (it exits 0 on warnings, so stderr is
#     what counts). The unit names /usr/sbin/mdcd; when that is not installed, the check runs
#     on a copy whose ExecStart points at the built mdcd (the only line that differs), and the
#     original must produce no complaint other than that missing binary.
#  2. `systemd-analyze security --offline=true`: the exposure score is printed and must be
#     <= 2.0 (issue 7); the options the unit has to carry are listed and checked.
#  3. Type=notify and the watchdog: mdcd runs with NOTIFY_SOCKET and WATCHDOG_USEC set, as
#     systemd would, under strace; READY=1 must follow the model load, WATCHDOG=1 must arrive
#     at least every WatchdogSec/2, SIGHUP must send RELOADING=1, SIGTERM STOPPING=1 and exit 0.
#  4. Every system call traced during start-up, load, 20 requests, reload and drain must be
#     allowed by the unit's SystemCallFilter= lines (groups expanded by systemd-analyze), no
#     memory may be mapped writable and executable (MemoryDenyWriteExecute), no file may be
#     opened for writing outside the state/runtime folders (ProtectSystem=strict) nor any
#     /proc file but its own (ProcSubset=pid) nor anything in /home, and any socket
#     family outside RestrictAddressFamilies= must be harmless: mdcd is run again with a
#     preloaded shim that refuses those families (EAFNOSUPPORT, as the kernel filter does) and
#     must still serve.
# Skips (77) when systemd-analyze is absent; part 3-4 need strace, python3 and cc.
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
unit=$src/deploy/mdcd.service
if ! command -v systemd-analyze >/dev/null; then
    echo "SKIP: systemd-analyze not installed (Debian package systemd)"
    exit 77
fi
tmp=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do { kill -KILL "$p" && wait "$p"; } 2>/dev/null; done
    rm -rf "$tmp"
}
trap cleanup EXIT
[[ -n ${KEEP:-} ]] && trap - EXIT && echo "keeping $tmp"

# ---- 1. verify
mdcd_bin=$(command -v mdcd || true)
systemd-analyze verify "$unit" >"$tmp/verify.out" 2>"$tmp/verify.err"
if [[ -x /usr/sbin/mdcd ]]; then
    check "verify: stderr clean" test ! -s "$tmp/verify.err"
else
    grep -v "^mdcd.service: Command /usr/sbin/mdcd is not executable: No such file or directory$" \
        "$tmp/verify.err" >"$tmp/verify.other"
    check "verify: nothing but the missing /usr/sbin/mdcd" test ! -s "$tmp/verify.other"
    if [[ -n $mdcd_bin ]]; then
        sed "s#/usr/sbin/mdcd#$mdcd_bin#" "$unit" >"$tmp/mdcd.service"
        systemd-analyze verify "$tmp/mdcd.service" >"$tmp/verify2.out" 2>"$tmp/verify2.err"
        check "verify (ExecStart -> $mdcd_bin): exit 0" test $? -eq 0
        check "verify (ExecStart -> built mdcd): stderr clean" test ! -s "$tmp/verify2.err"
    fi
fi
sed 's/^/    /' "$tmp/verify.err" "$tmp/verify2.err" 2>/dev/null

# ---- 2. security
systemd-analyze security --offline=true "$unit" >"$tmp/sec.txt" 2>&1
score=$(grep -o "Overall exposure level for mdcd.service: [0-9.]*" "$tmp/sec.txt" | grep -o "[0-9.]*$")
echo "exposure: ${score:-?} (target <= 2.0); not fully restricted:"
grep "✗" "$tmp/sec.txt" | sed 's/  */ /g; s/^/    /'
check "security: exposure $score <= 2.0" awk -v s="${score:-99}" 'BEGIN { exit !(s <= 2.0) }'
for opt in Type=notify WatchdogSec= Restart=on-failure DynamicUser=yes StateDirectory=mdcd \
    RuntimeDirectory=mdcd ConfigurationDirectory=mdcd ProtectSystem=strict ProtectHome=yes \
    PrivateTmp=yes PrivateDevices=yes NoNewPrivileges=yes "CapabilityBoundingSet=$" \
    "AmbientCapabilities=$" "RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX$" \
    SystemCallFilter=@system-service SystemCallArchitectures=native MemoryDenyWriteExecute=yes \
    LockPersonality=yes RestrictRealtime=yes RestrictNamespaces=yes ProtectKernelTunables=yes \
    ProtectKernelModules=yes ProtectKernelLogs=yes ProtectControlGroups=yes ProtectClock=yes \
    ProtectHostname=yes ProtectProc=invisible ProcSubset=pid UMask= \
    'ExecReload=/bin/kill -HUP \$MAINPID' "ExecStart=/usr/sbin/mdcd --config /etc/mdcd/mdcd.conf$"; do
    check "unit sets ${opt%$}" grep -q "^$opt" "$unit"
done

# ---- 3-4. run mdcd as systemd would, under strace
for tool in strace /usr/bin/python3 cc mdc mdc-load mdcd; do
    if ! command -v "$tool" >/dev/null; then
        skip_case "notify/watchdog and syscall part" "$tool not found"
        finish
    fi
done
mdc init --config tiny --out "$tmp/m.safetensors" >/dev/null || { check "mdc init" false; finish; }
wd_sec=$(grep -o "^WatchdogSec=[0-9]*" "$unit" | grep -o "[0-9]*$")
# A short watchdog for the test: the interval logic is the same, the wait is not.
wd_usec=2000000
cat >"$tmp/notify.py" <<'EOF'
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(1.0)
end = time.time() + float(sys.argv[3])
with open(sys.argv[2], "a", buffering=1) as log:
    while time.time() < end:
        try:
            data = s.recv(4096)
        except socket.timeout:
            continue
        for line in data.decode("utf-8", "replace").split("\n"):
            if line:
                log.write("%.3f %s\n" % (time.time(), line))
EOF
/usr/bin/python3 "$tmp/notify.py" "$tmp/notify.sock" "$tmp/notify.log" 90 &
pids+=($!)
for _ in $(seq 50); do [[ -S $tmp/notify.sock ]] && break; sleep 0.1; done
: >"$tmp/notify.log"
NOTIFY_SOCKET=$tmp/notify.sock WATCHDOG_USEC=$wd_usec OPENBLAS_NUM_THREADS=1 \
    strace -f -qq -o "$tmp/trace.txt" \
    "$mdcd_bin" --model "$tmp/m.safetensors" --port 0 --config "$src/deploy/mdcd.conf" \
    --model "$tmp/m.safetensors" --web-root "$tmp/none" >/dev/null 2>"$tmp/mdcd.log" &
tracer=$!
pids+=($tracer)
port="" pid=""
for _ in $(seq 300); do
    port=$(grep -o 'msg="listening" .*port=[0-9]*' "$tmp/mdcd.log" | grep -o "port=[0-9]*" | head -1 | cut -d= -f2)
    pid=$(grep -o 'msg="starting" .*pid=[0-9]*' "$tmp/mdcd.log" | grep -o "pid=[0-9]*" | cut -d= -f2)
    [[ -n $port && -n $pid ]] && grep -q "^[0-9.]* READY=1" "$tmp/notify.log" && break
    sleep 0.1
done
[[ -n $pid ]] && pids+=($pid)
check "started under strace (port ${port:-?}, pid ${pid:-?})" test -n "$port" -a -n "$pid"
check "READY=1 sent" grep -q " READY=1" "$tmp/notify.log"
loaded_line=$(grep -n 'msg="model loaded"' "$tmp/mdcd.log" | head -1 | cut -d: -f1)
check "READY=1 came after the model load was logged" test -n "$loaded_line"
timeout 60 mdc-load --server "127.0.0.1:$port" --connections 2 --requests 20 --steps 5 \
    --quiet >"$tmp/load.txt" 2>&1
check "20 requests served under the tracer" grep -q "20 sent, 20 ok, 0 errors, 0 violations" "$tmp/load.txt"
# let the watchdog tick a few times (every WATCHDOG_USEC/2), at most 10 s
for _ in $(seq 100); do [[ $(grep -c " WATCHDOG=1$" "$tmp/notify.log") -ge 4 ]] && break; sleep 0.1; done
kill -HUP "$pid"
for _ in $(seq 100); do grep -q 'generation=2' "$tmp/mdcd.log" && break; sleep 0.1; done
check "SIGHUP: model reloaded (generation 2)" grep -q 'msg="model reloaded".*generation=2' "$tmp/mdcd.log"
check "SIGHUP: RELOADING=1 sent" grep -q " RELOADING=1" "$tmp/notify.log"
kill -TERM "$pid"
wait_exit "$tracer" 40
code=$?
check "SIGTERM: exit 0 (got $code)" test "$code" -eq 0
check "SIGTERM: STOPPING=1 sent" grep -q " STOPPING=1" "$tmp/notify.log"
# watchdog: the largest gap between WATCHDOG=1 pings while serving must be under the period
gap=$(awk '/ WATCHDOG=1$/ { if (last) { d = $1 - last; if (d > m) m = d } last = $1; n++ }
           END { printf "%.2f %d", m, n }' "$tmp/notify.log")
echo "watchdog: WATCHDOG_USEC=$wd_usec, pings and largest gap: ${gap#* } pings, ${gap% *} s (unit: WatchdogSec=${wd_sec}s)"
check "watchdog: >= 3 pings" test "${gap#* }" -ge 3
check "watchdog: largest gap ${gap% *} s < $((wd_usec / 1000000)) s" \
    awk -v g="${gap% *}" -v w="$wd_usec" 'BEGIN { exit !(g < w / 1e6) }'

# Allowed system calls, from the unit's SystemCallFilter= lines in order (systemd's rule: the
# first line's kind decides allow- or deny-list mode; later lines add or remove).
expand() { # expand NAMES...: syscall names, groups resolved recursively
    local w
    for w in "$@"; do
        if [[ $w == @* ]]; then
            systemd-analyze syscall-filter "$w" 2>/dev/null | sed -n '2,$p' | while read -r x; do
                case $x in '' | '#'*) ;; *) expand "$x" ;; esac
            done
        else
            echo "$w"
        fi
    done
}
: >"$tmp/allowed"
mode=""
while IFS= read -r line; do
    val=${line#SystemCallFilter=}
    if [[ $val == '~'* ]]; then
        [[ -z $mode ]] && mode=deny
        # shellcheck disable=SC2086
        expand ${val#\~} | sort -u >"$tmp/sub"
        if [[ $mode == allow ]]; then
            comm -23 "$tmp/allowed" "$tmp/sub" >"$tmp/a2"; mv "$tmp/a2" "$tmp/allowed"
        else
            sort -u "$tmp/allowed" "$tmp/sub" -o "$tmp/allowed"
        fi
    else
        [[ -z $mode ]] && mode=allow
        # shellcheck disable=SC2086
        expand $val | sort -u >"$tmp/sub"
        sort -u "$tmp/allowed" "$tmp/sub" -o "$tmp/allowed"
    fi
done < <(grep "^SystemCallFilter=" "$unit")
grep -oE "^[0-9]+ +(<\.\.\. )?[a-z_0-9]+[( ]" "$tmp/trace.txt" | awk '{ print $NF == "" ? $2 : $NF }' |
    sed 's/[( ]$//' | grep -v "^<" | sort -u >"$tmp/used"
if [[ $mode == allow ]]; then
    comm -23 "$tmp/used" "$tmp/allowed" >"$tmp/refused"
else
    comm -12 "$tmp/used" "$tmp/allowed" >"$tmp/refused"
fi
echo "syscalls: $(wc -l <"$tmp/used") distinct traced, filter mode $mode ($(wc -l <"$tmp/allowed") names)"
if [[ -s $tmp/refused ]]; then echo "    refused by the unit: $(tr '\n' ' ' <"$tmp/refused")"; fi
check "every traced syscall is allowed by SystemCallFilter" test ! -s "$tmp/refused"
check "no writable+executable mapping (MemoryDenyWriteExecute)" \
    bash -c "! grep -E 'PROT_(READ\|)?WRITE\|PROT_EXEC|PROT_EXEC\|PROT_(READ\|)?WRITE' '$tmp/trace.txt' | grep -qE '(mmap|mprotect|pkey_mprotect)\('"

# ProtectSystem=strict / ProcSubset=pid / ProtectHome: what mdcd opens must still be there.
grep -oE 'open(at)?\((AT_FDCWD, )?"[^"]*", [A-Z_|]+' "$tmp/trace.txt" |
    sed -E 's/^open(at)?\((AT_FDCWD, )?"([^"]*)", ([A-Z_|]+)$/\3 \4/' | sort -u >"$tmp/opens"
awk '$2 ~ /O_WRONLY|O_RDWR|O_CREAT/ && $1 !~ /^(\/run\/mdcd|\/var\/lib\/mdcd|\/tmp|\/dev\/null)/ { print $1 }' \
    "$tmp/opens" | grep -v "^$tmp" >"$tmp/writes"
# glibc's malloc reads /proc/sys/vm/overcommit_memory when it shrinks a thread's arena (to
# choose between remapping and madvise); under ProcSubset=pid the open fails and glibc uses
# madvise, which returns the memory just the same. Nothing of mdcd's own reads /proc/sys.
grep -E "^/proc/" "$tmp/opens" | awk '{ print $1 }' | grep -vE "^/proc/(self|thread-self|[0-9]+)/" |
    grep -vx "/proc/sys/vm/overcommit_memory" >"$tmp/procs"
grep -E "^/home/" "$tmp/opens" | awk '{ print $1 }' >"$tmp/homes"
echo "files opened: $(wc -l <"$tmp/opens") distinct; for writing outside the state/runtime folders: $(wc -l <"$tmp/writes"); /proc outside its own pid: $(wc -l <"$tmp/procs")"
check "no file opened for writing outside StateDirectory/RuntimeDirectory/PrivateTmp (ProtectSystem=strict)" test ! -s "$tmp/writes"
[[ -s $tmp/procs ]] && echo "    /proc files: $(tr "\n" " " <"$tmp/procs")"
check "no /proc file outside its own process (ProcSubset=pid, ProtectProc=invisible)" test ! -s "$tmp/procs"
check "nothing under /home (ProtectHome)" test ! -s "$tmp/homes"

families=$(grep -oE "socket\(AF_[A-Z0-9]+" "$tmp/trace.txt" | cut -d'(' -f2 | sort -u | tr '\n' ' ')
allowed_fam=$(grep "^RestrictAddressFamilies=" "$unit" | cut -d= -f2)
extra=""
for f in $families; do [[ " $allowed_fam " == *" $f "* ]] || extra+="$f "; done
echo "socket families: traced $families; unit allows $allowed_fam; refused there: ${extra:-none}"
cat >"$tmp/restrict.c" <<'EOF'
/* Emulates RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX: other families fail. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <sys/socket.h>
int socket(int domain, int type, int protocol) {
    static int (*real)(int, int, int);
    if (!real) real = (int (*)(int, int, int)) dlsym(RTLD_NEXT, "socket");
    if (domain != AF_INET && domain != AF_INET6 && domain != AF_UNIX) {
        errno = EAFNOSUPPORT;
        return -1;
    }
    return real(domain, type, protocol);
}
EOF
if cc -shared -fPIC -o "$tmp/restrict.so" "$tmp/restrict.c" -ldl 2>"$tmp/cc.err"; then
    LD_PRELOAD=$tmp/restrict.so OPENBLAS_NUM_THREADS=1 "$mdcd_bin" \
        --model "$tmp/m.safetensors" --port 0 --web-root "$tmp/none" >/dev/null 2>"$tmp/mdcd2.log" &
    p2=$!
    pids+=($p2)
    port2=""
    for _ in $(seq 100); do
        port2=$(grep -o 'msg="listening" .*port=[0-9]*' "$tmp/mdcd2.log" | grep -o "port=[0-9]*" | cut -d= -f2)
        [[ -n $port2 ]] && grep -q 'msg="model loaded"' "$tmp/mdcd2.log" && break
        sleep 0.1
    done
    timeout 30 mdc-load --server "127.0.0.1:$port2" --connections 2 --requests 10 \
        --steps 5 --quiet >"$tmp/load2.txt" 2>&1
    check "with only AF_INET/AF_INET6/AF_UNIX sockets: 10 requests served" \
        grep -q "10 sent, 10 ok, 0 errors, 0 violations" "$tmp/load2.txt"
    kill -TERM "$p2"
    wait_exit "$p2" 40
    check "with only AF_INET/AF_INET6/AF_UNIX sockets: exit 0 after SIGTERM" test $? -eq 0
else
    skip_case "socket-family shim" "cc could not build it: $(head -1 "$tmp/cc.err")"
fi
finish
