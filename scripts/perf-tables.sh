#!/usr/bin/env bash
# The tables of docs/PERFORMANCE.md, measured and printed as markdown exactly as they appear
# there: every figure in those tables comes from a run of this script, and every ratio is
# computed here from two numbers measured in the same run (never joined by hand).
#
#   scripts/perf-tables.sh [--quick] [--threads T] [network|train|imu|all]   # default all
#
#   network  mdc bench over batches 1, 8, 32, 64 of the paper config, with the PyTorch peer
#            (tests/ref/bench.py) run right after it when torch is installed
#            (scripts/install-deps.sh --torch); speed-up = PyTorch ms / mdc ms
#   train    scripts/bench-train.sh for default (2 and 1 threads) and paper (C and PyTorch
#            alternating; without torch: the C side alone, mdc train --bench)
#   imu      mdc bench --case imu beside one paper step at batch 1: the IMU share
#   --quick  a check that the script works, in seconds: the tiny config, 2 reps, batches 1
#            and 8, no PyTorch; its figures are not for the document
#
# Each table is preceded by a line naming the date, the machine (cores, CPU, OpenBLAS kernel),
# the load average before and after, and the commands. The serving tables come from
# scripts/bench-server.sh, which prints its own. Needs the build (scripts/build.sh; mdc from
# $MDC_BUILD_DIR, default build/).
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0 threads=2 what=all
while [[ $# -gt 0 ]]; do
    case $1 in
    --quick) quick=1 ;;
    --threads)
        [[ ${2:-} =~ ^[1-9][0-9]*$ ]] || { echo "perf-tables: --threads needs a positive integer" >&2; exit 2; }
        threads=$2
        shift
        ;;
    network | train | imu | all) what=$1 ;;
    -h | --help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "perf-tables: unknown argument '$1' (network, train, imu, all, --quick, --threads T)" >&2; exit 2 ;;
    esac
    shift
done
mdc=${MDC_BIN:-${MDC_BUILD_DIR:-build}/clients/mdc}
[[ -x $mdc ]] || { echo "perf-tables: $mdc is missing: build first (scripts/build.sh, or set MDC_BUILD_DIR)" >&2; exit 2; }
have_torch=0
if ((!quick)) && /usr/bin/python3 -c 'import torch' 2>/dev/null; then have_torch=1; fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

load() { cut -d' ' -f1 /proc/loadavg; }
machine() {
    local cpu
    cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
    echo "$(nproc) cores ($cpu), OpenBLAS kernel $1, $threads threads"
}
# field NAME < JSON line: a number or string field of mdc bench's JSON lines
field() { sed -n "s/.*\"$1\":\"\{0,1\}\([^,\"}]*\).*/\1/p"; }
# ratio A B DIGITS: "A/Bx" with DIGITS decimals, or "—" when either is missing
ratio() { awk -v a="$1" -v b="$2" -v d="$3" 'BEGIN { if (a == "" || b == "" || b + 0 == 0) print "—"; else printf "%.*fx", d, a / b }'; }

network() {
    local cfg=paper batches=1,8,32,64 reps=10
    ((quick)) && cfg=tiny batches=1,8 reps=2
    local l0 cmd1 cmd2=""
    l0=$(load)
    cmd1="mdc bench --config $cfg --threads $threads --batches $batches --reps $reps"
    "$mdc" bench --config "$cfg" --threads "$threads" --batches "$batches" --reps "$reps" \
        2>/dev/null | grep '"case":"step"' >"$tmp/mdc.jsonl"
    if ((have_torch)); then
        cmd2="/usr/bin/python3 tests/ref/bench.py --config $cfg --threads $threads --batch $batches --reps 5 --no-complete"
        OMP_NUM_THREADS=$threads /usr/bin/python3 tests/ref/bench.py --config "$cfg" \
            --threads "$threads" --batch "$batches" --reps 5 --no-complete 2>/dev/null |
            grep '^{' >"$tmp/torch.jsonl" || true
    fi
    local core
    core=$(head -1 "$tmp/mdc.jsonl" | field corename)
    echo "Network step, $(date -u '+%Y-%m-%d %H:%M UTC'), $(machine "$core"), load average $l0 before and $(load) after:"
    echo
    echo '```'
    echo "$cmd1"
    [[ -n $cmd2 ]] && echo "$cmd2"
    echo '```'
    echo
    echo "| batch | mdc ms/step | mdc GFLOP/s | sgemm GFLOP/s (same run, same shapes) | ratio | PyTorch ms/step | mdc speed-up |"
    echo "|---|---|---|---|---|---|---|"
    while read -r line; do
        local b ms gf sg r pt=""
        b=$(field batch <<<"$line") ms=$(field ms_per_step <<<"$line") gf=$(field gflops <<<"$line")
        sg=$(field sgemm_gflops <<<"$line") r=$(field ratio <<<"$line")
        if [[ -s $tmp/torch.jsonl ]]; then
            pt=$(grep "\"batch\": $b," "$tmp/torch.jsonl" | sed -n 's/.*"ms": \([0-9.]*\).*/\1/p' | head -1)
        fi
        printf '| %s | %.2f | %.1f | %.1f | %.2f | %s | %s |\n' "$b" "$ms" "$gf" "$sg" "$r" \
            "${pt:-—}" "$(ratio "$pt" "$ms" 1)"
    done <"$tmp/mdc.jsonl"
    echo
}

train() {
    local rows
    if ((quick)); then
        rows=("tiny 8 1 1 2")
    else
        rows=("default 64 2 3 10" "default 64 1 3 10" "paper 64 2 2 4")
    fi
    local l0 cmds=()
    l0=$(load)
    : >"$tmp/train.md"
    for row in "${rows[@]}"; do
        read -r cfg batch th rounds steps <<<"$row"
        "$mdc" init --config "$cfg" --out "$tmp/t.safetensors" >/dev/null
        local params c t="" spread="" tspread=""
        params=$("$mdc" info --model "$tmp/t.safetensors" 2>/dev/null | sed -n 's/^parameters: //p' | tr -d ,)
        if ((have_torch)); then
            cmds+=("scripts/bench-train.sh $cfg $batch $th $rounds $steps")
            MDC_BIN=$mdc bash scripts/bench-train.sh "$cfg" "$batch" "$th" "$rounds" "$steps" >"$tmp/bt.txt"
            c=$(sed -n 's/^median: C \([0-9.]*\) samples.*/\1/p' "$tmp/bt.txt")
            t=$(sed -n 's/^median: .*PyTorch \([0-9.]*\) samples.*/\1/p' "$tmp/bt.txt")
            spread=$(sed -n 's/^round [0-9]*: C \([0-9.]*\) samples.*/\1/p' "$tmp/bt.txt" | sort -g |
                awk 'NR == 1 { lo = $1 } { hi = $1 } END { if (NR > 1) printf " (%.0f-%.0f)", lo, hi }')
            tspread=$(sed -n 's/^round [0-9]*: .*PyTorch \([0-9.]*\) samples.*/\1/p' "$tmp/bt.txt" | sort -g |
                awk 'NR == 1 { lo = $1 } { hi = $1 } END { if (NR > 1) printf " (%.0f-%.0f)", lo, hi }')
            t=$(awk -v t="$t" 'BEGIN { printf "%.0f", t }')
        else
            cmds+=("mdc train --bench --config $cfg --batch $batch --threads $th --steps $steps (x$rounds, median)")
            local all=()
            for _ in $(seq "$rounds"); do
                all+=("$("$mdc" train --bench --config "$tmp/t.safetensors" --batch "$batch" --threads "$th" \
                    --steps "$steps" 2>/dev/null | awk '/^samples_per_s/ {print $2}')")
            done
            c=$(printf '%s\n' "${all[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}')
        fi
        printf '| %s (%.2fM) | %s | %s | %.0f%s | %s%s | %s |\n' "$cfg" "$(awk -v p="$params" 'BEGIN {print p / 1e6}')" \
            "$batch" "$th" "$c" "$spread" "${t:-—}" "$tspread" "$(ratio "$c" "$t" 2)" >>"$tmp/train.md"
    done
    echo "Training step, $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores ($(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)), load average $l0 before and $(load) after:"
    echo
    echo '```'
    printf '%s\n' "${cmds[@]}"
    echo '```'
    echo
    echo "| config (params) | batch | threads | C samples/s | PyTorch samples/s | C/PyTorch |"
    echo "|---|---|---|---|---|---|"
    cat "$tmp/train.md"
    echo
}

imu() {
    local cfg=paper reps=5
    ((quick)) && cfg=tiny reps=2
    local l0 i s
    l0=$(load)
    i=$("$mdc" bench --case imu 2>/dev/null | grep '"case":"imu"' | head -1)
    s=$("$mdc" bench --config "$cfg" --threads "$threads" --batches 1 --reps "$reps" 2>/dev/null |
        grep '"case":"step"' | head -1)
    local m100 m200 step core
    m100=$(field ms_100hz <<<"$i") m200=$(field ms_200hz <<<"$i") step=$(field ms_per_step <<<"$s")
    core=$(field corename <<<"$s")
    echo "Virtual IMU, $(date -u '+%Y-%m-%d %H:%M UTC'), $(machine "$core"), load average $l0 before and $(load) after:"
    echo
    echo '```'
    echo "mdc bench --case imu"
    echo "mdc bench --config $cfg --threads $threads --batches 1 --reps $reps"
    echo '```'
    echo
    echo "| what | time |"
    echo "|---|---|"
    printf '| 6 sensors (bmi160 with magnetometer), 10 s of 50 Hz motion, 100 Hz output | %.2f ms |\n' "$m100"
    printf '| the same at 200 Hz output | %.2f ms |\n' "$m200"
    awk -v s="$step" -v c="$cfg" 'BEGIN { printf "| one DDIM step of the %s network at batch 1 | %.2f ms, so %.2f s for a 100-step transition |\n", c, s, s * 100 / 1000 }'
    awk -v a="$m100" -v b="$m200" -v s="$step" 'BEGIN { printf "| IMU share of one 100-step transition (100 Hz / 200 Hz) | %.2f%% / %.2f%% (target < 5%%) |\n", 100 * a / (100 * s), 100 * b / (100 * s) }'
    echo
}

case $what in
network) network ;;
train) train ;;
imu) imu ;;
all) network; train; imu ;;
esac
