# tests/cli/lib/fleet.sh - what the tests that run nginx in front of several mdcd share
# (sourced by tests/cli/nginx.sh and tests/cli/scale_in.sh; not a test).
#
#   check DESCRIPTION COMMAND...   the command must succeed (counts passed/failed, sets fail)
#   finish                         prints the counts and exits with fail
#   wait_exit PID SECONDS          its exit status, or 124 (and SIGKILL) past SECONDS
#   http PORT PATH                 the raw HTTP response of 127.0.0.1:PORT
#   need_fleet TOOL...             exits 77 (skipped) unless nginx and every TOOL are there;
#                                  sets nginx to its path
fail=0 passed=0 failed=0
check() {
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { echo "$passed passed, $failed failed"; exit $fail; }
wait_exit() {
    local i
    for ((i = 0; i < $2 * 10; i++)); do
        kill -0 "$1" 2>/dev/null || { wait "$1"; return; }
        sleep 0.1
    done
    kill -KILL "$1" 2>/dev/null
    wait "$1" 2>/dev/null
    return 124
}
http() {
    timeout 5 bash -c 'exec 3<>/dev/tcp/127.0.0.1/$0 &&
        printf "GET %s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n" "$1" >&3 &&
        cat <&3' "$1" "$2" 2>/dev/null | tr -d '\r'
}
need_fleet() {
    local tool
    nginx=$(command -v nginx || ls /usr/sbin/nginx 2>/dev/null || true)
    if [[ -z $nginx ]]; then
        echo "SKIP: nginx not installed (Debian package nginx)"
        exit 77
    fi
    for tool in "$@"; do
        if ! command -v "$tool" >/dev/null; then
            echo "SKIP: $tool not found"
            exit 77
        fi
    done
}
