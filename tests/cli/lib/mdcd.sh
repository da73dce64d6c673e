# tests/cli/lib/mdcd.sh - waiting for a daemon the test started (sourced; not a test).
#
#     "$mdcd" --listen 127.0.0.1 --port 0 ... >"$tmp/mdcd.log" 2>&1 &
#     pid=$!
#     port=$(mdcd_port "$tmp/mdcd.log" 200) || { echo "mdcd did not start:"; cat "$tmp/mdcd.log"; exit 1; }
#
# mdcd_port LOG [TRIES]: once the mdcd writing LOG has loaded its model, prints the port its
# "listening" line names (--port 0 picks a free one) and returns 0; after TRIES polls 50 ms
# apart (default 400, 20 s) prints nothing and returns 1.
mdcd_port() {
    local log=$1 tries=${2:-400} p
    for _ in $(seq 1 "$tries"); do
        if grep -q 'msg="model loaded"' "$log" 2>/dev/null; then
            p=$(grep -o 'msg="listening".* port=[0-9]*' "$log" | grep -o 'port=[0-9]*' | cut -d= -f2)
            if [ -n "$p" ]; then
                echo "$p"
                return 0
            fi
        fi
        sleep 0.05
    done
    return 1
}
