#!/usr/bin/env bash
# tests/cli/ckpt_full_disk.sh - `mdc train` checkpoints when the disk fills up.
#
# A run of 10 steps (tiny config, CMU subject 07) leaves ckpt.safetensors and
# model.safetensors at step 10. It is then resumed where the next checkpoint cannot be
# written, two ways:
#   a. ENOSPC: the run folder sits on a small tmpfs with room for the existing files but not
#      for another checkpoint (needs mount(2): root; skipped otherwise);
#   b. EFBIG: RLIMIT_FSIZE (`ulimit -f`) below the checkpoint's size, SIGXFSZ ignored so the
#      write fails with an error instead of killing the process.
# Each time: mdc train exits 1 (not by a signal) naming the write failure, the step-10
# checkpoint and model are byte-identical to before, no temporary file is left in the run
# folder, and the intact checkpoint still resumes (on a disk with room) to step 12.
# Skips (77) when ../shared/data is absent.
set -u
fail=0 passed=0 failed=0
. "$(dirname "$0")/lib/skips.sh"
check() { # check DESCRIPTION COMMAND... : the command must succeed
    local what=$1; shift
    if "$@"; then echo "ok      $what"; passed=$((passed + 1))
    else echo "not ok  $what"; fail=1; failed=$((failed + 1)); fi
}
finish() { skip_summary $((passed + failed)); echo "$passed passed, $failed failed"; exit $fail; }
shared=${MDC_SHARED_DIR:-$(cd "$(dirname "$0")/../../.." && pwd)/shared}
data=$shared/data/cmu/train/07
if [[ ! -d $data ]]; then
    echo "SKIP: $data absent (shared data not installed)"
    exit 77
fi
if ! mdc train --help >/dev/null 2>&1; then
    echo "SKIP: this mdc has no train command"
    exit 77
fi
tmp=$(mktemp -d)
mnt=$tmp/small
cleanup() {
    mountpoint -q "$mnt" 2>/dev/null && umount "$mnt"
    rm -rf "$tmp"
}
trap cleanup EXIT
common=(--config tiny --data "$data" --batch 8 --threads 1 --log-every 5 --seed 5)

timeout 120 mdc train "${common[@]}" --steps 10 --ckpt-every 5 --out "$tmp/base" 2>"$tmp/base.err"
check "10-step run: exit 0" test $? -eq 0
check "10-step run: checkpoint and model written" test -s "$tmp/base/ckpt.safetensors" -a -s "$tmp/base/model.safetensors"
ckpt_bytes=$(stat -c %s "$tmp/base/ckpt.safetensors")
echo "checkpoint: $ckpt_bytes bytes; model: $(stat -c %s "$tmp/base/model.safetensors") bytes"
sums() { (cd "$1" && sha256sum ckpt.safetensors model.safetensors); }
sums "$tmp/base" >"$tmp/base.sha"

after_failure() { # after_failure LABEL RUN_DIR EXIT_CODE ERR_FILE
    local label=$1 run=$2 code=$3 errf=$4
    echo "$label: exit $code; $(grep "^mdc train: " "$errf" | tail -1)"
    check "$label: mdc train exits 1 (not killed by a signal)" test "$code" -eq 1
    check "$label: the message names the failed write" \
        grep -qiE "No space left on device|File too large|write" "$errf"
    check "$label: step-10 checkpoint and model byte-identical" \
        bash -c "cd '$run' && sha256sum -c --quiet '$tmp/base.sha'"
    check "$label: no temporary file left ($(ls -A "$run" | tr '\n' ' '))" \
        test "$(ls -A "$run" | grep -cvxE 'ckpt.safetensors|model.safetensors|log.csv')" -eq 0
    rm -rf "$tmp/again"
    cp -r "$run" "$tmp/again"
    timeout 120 mdc train --data "$data" --batch 8 --threads 1 --log-every 1 --resume "$tmp/again" \
        --steps 12 2>"$tmp/again.err"
    check "$label: the intact checkpoint resumes (exit $?)" grep -q "resumed .* at step 10" "$tmp/again.err"
    check "$label: ... and reaches step 12" grep -q "done: 12 steps" "$tmp/again.err"
}

# ---- a. ENOSPC on a small tmpfs
mkdir -p "$mnt"
used_kb=$(du -sk "$tmp/base" | cut -f1)
size_kb=$((used_kb + ckpt_bytes / 1024 / 2)) # existing files + half a checkpoint
if mount -t tmpfs -o size=${size_kb}k,mode=0700 tmpfs "$mnt" 2>"$tmp/mount.err"; then
    cp -r "$tmp/base" "$mnt/run"
    echo "tmpfs: ${size_kb} kB, $(df -k "$mnt" | awk 'NR == 2 { print $4 }') kB free for a ${ckpt_bytes}-byte checkpoint"
    timeout 120 mdc train --data "$data" --batch 8 --threads 1 --log-every 5 --ckpt-every 5 \
        --resume "$mnt/run" --steps 20 2>"$tmp/a.err"
    after_failure "ENOSPC" "$mnt/run" $? "$tmp/a.err"
    umount "$mnt"
else
    skip_case "ENOSPC part" "cannot mount a tmpfs ($(head -1 "$tmp/mount.err"); needs root)"
fi

# ---- b. EFBIG under RLIMIT_FSIZE
cp -r "$tmp/base" "$tmp/b"
limit_kb=$((ckpt_bytes / 1024 / 2))
(
    trap '' XFSZ
    ulimit -f "$limit_kb"
    exec timeout 120 mdc train --data "$data" --batch 8 --threads 1 --log-every 5 --ckpt-every 5 \
        --resume "$tmp/b" --steps 20
) 2>"$tmp/b.err"
after_failure "EFBIG (ulimit -f ${limit_kb} kB)" "$tmp/b" $? "$tmp/b.err"
finish
