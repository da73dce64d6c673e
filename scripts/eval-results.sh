#!/usr/bin/env bash
# Re-runs every evaluation quoted in docs/RESULTS.md and models/MODEL_CARD.md, writing each
# table to ${MDC_OUT_DIR:-out}/results/NAME.txt (and the per-window and per-clip CSV of the
# main run). Expects a build (bash scripts/build.sh) and ../shared/data.
#   scripts/eval-results.sh [MODEL] [RUN...]   default models/default.safetensors, every run
#   RUN: k10 k1 k1_raw sweep gap1000 steps unseen (e.g. `scripts/eval-results.sh MODEL k1 sweep`)
# Environment: MDC_EVAL_SAMPLES (K of the k10 run, 10), MDC_EVAL_WINDOWS (windows of the
# sweep and steps runs, 96), MDC_EVAL_THREADS (2).
#
# The data: a model whose file records its split (train.split, written by mdc train since the
# stratified split) was trained on all of ../shared/data and is scored on all of it with the
# split it records. A model without it (the bundled one) was trained on the 689 BVH clips the
# data held then: CMU, Bandai dataset-1 and dataset-2's style `normal`. Its hash split is a
# ranking of exactly those clip keys, so it is rebuilt here from a folder of links to them;
# ranking the keys of today's larger data would move some of its training clips into
# validation.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MDC_BUILD_DIR:-build}
mdc=$build/clients/mdc
model=${1:-models/default.safetensors}
shift || true
runs=${*:-k10 k1 k1_raw sweep gap1000 steps unseen}
shared=${MDC_SHARED_DIR:-../shared}/data
out=${MDC_OUT_DIR:-out}/results
samples=${MDC_EVAL_SAMPLES:-10}
windows=${MDC_EVAL_WINDOWS:-96}
threads=${MDC_EVAL_THREADS:-2}
mkdir -p "$out"
if head -c 65536 "$model" | grep -aq '"train.split"'; then
    d=(--data "$shared/cmu/train" --data "$shared/bandai")
    echo "eval-results: $model records its split: all of $shared"
else
    old=$out/bundled-data
    rm -rf "$old"
    mkdir -p "$old/bandai1" "$old/bandai2"
    ln -s "$(cd "$shared/cmu/train" && pwd)" "$old/cmu"
    b=$(cd "$shared/bandai" && pwd)
    ln -s "$b"/Bandai-Namco-Research-Motiondataset-1/data/*.bvh "$old/bandai1/"
    ln -s "$b"/Bandai-Namco-Research-Motiondataset-2/data/*_normal_*.bvh "$old/bandai2/"
    d=(--data "$old")
    # The dataset-2 styles it never saw (active, feminine, masculine, youthful), for the
    # unseen run.
    new=$out/unseen-data
    rm -rf "$new"
    mkdir -p "$new"
    for st in active feminine masculine youthful; do
        ln -s "$b"/Bandai-Namco-Research-Motiondataset-2/data/*_"${st}"_*.bvh "$new/"
    done
    echo "eval-results: $model has no train.split: its own data, $(find -L "$old" -name '*.bvh' | wc -l) clips linked in $old"
fi
run() { # NAME ARGS...: the table on stdout and in NAME.txt
    local name=$1
    shift
    case " $runs " in *" $name "*) ;; *) return 0 ;; esac
    echo "== $name: mdc eval --model $model ${d[*]} $*" | tee "$out/$name.txt"
    local t0=$SECONDS
    "$mdc" eval --model "$model" "${d[@]}" --threads "$threads" "$@" 2>"$out/$name.log" |
        tee -a "$out/$name.txt"
    echo "== $name: $((SECONDS - t0)) s (load average $(cut -d' ' -f1-3 /proc/loadavg))" |
        tee -a "$out/$name.txt"
}
# The split itself: strata and clips (summarised in RESULTS.md).
"$mdc" eval --model "$model" "${d[@]}" --list --gaps 10,30,90,250,500,1000 >"$out/list.txt"
tail -2 "$out/list.txt"
# The issue's setting on the whole validation split, a single sample: every method, the
# per-action table and the CSV of every window and clip.
run k1 --his 20 --gap 90 --fut 15 --samples 1 --by-action --no-zero --csv "$out/k1"
# Best of K (the zero model's row is in the K = 1 table of the docs; skipped here for time).
run k10 --his 20 --gap 90 --fut 15 --samples "$samples" --no-zero --no-mmatch
# What seam blending, the bone-length fix and the foot solve contribute (the raw network).
run k1_raw --his 20 --gap 90 --fut 15 --samples 1 --no-blend --no-bone-fix --no-foot-fix \
    --no-zero --no-mmatch
# Gaps from 0.2 s to 10 s on the same clips wherever they fit.
run sweep --gaps 10,30,90,250,500 --samples 1 --windows "$windows" --no-zero
# 20 s on every clip long enough (no validation clip holds 20 + 1000 + 15 frames).
run gap1000 --gap 1000 --samples 1 --windows 24 --split all --no-zero
# Sampler steps against quality at 20 + 90 + 15.
case " $runs " in
*" steps "*)
    for s in 10 20 50 100; do
        runs="$runs steps$s"
        run "steps$s" --his 20 --gap 90 --fut 15 --samples 1 --windows "$windows" --steps "$s" \
            --no-zero --no-mmatch
    done
    ;;
esac
# A model without train.split on the clips of the styles it never saw, every one of them
# scored (--split all; no motion matching, whose database would be those clips' own split).
if [[ -n ${new:-} ]]; then
    case " $runs " in
    *" unseen "*)
        d=(--data "$new")
        run unseen --his 20 --gap 90 --fut 15 --samples 1 --windows 240 --split all --no-zero \
            --no-mmatch --by-action
        ;;
    esac
fi
echo "eval-results: tables in $out/"
