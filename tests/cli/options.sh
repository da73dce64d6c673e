#!/usr/bin/env bash
# tests/cli/options.sh - the option tables of every `mdc` subcommand and of mdc-load and
# mdc-stream (clients/common/opts.h): the messages and exit codes of bad command lines, and
# that every flag --help lists is one the parser takes.
#
# The cases below were recorded from the hand-written parsers the tables replaced (issue 15):
# unknown options, missing values, non-numbers, out-of-range numbers, bad choices, --flag=VALUE
# where it is accepted (the motion-input flags, mdc convert) and where it is not. Each line is
# EXIT<TAB>first line of stderr<TAB>command line (words without spaces). A case whose program
# is not built (mdc-load and mdc-stream need the server's libraries) is skipped, not passed.
set -u
fail=0
. "$(dirname "$0")/lib/skips.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp" || exit 1
export MDC_THREADS=1 OPENBLAS_NUM_THREADS=1
command -v mdc >/dev/null || { echo "SKIP: mdc is not on PATH (build it first)"; exit 77; }

n_ok=0 n_bad=0 n_skip=0
while IFS=$'\t' read -r want_rc want_line cmdline; do
    [ -n "$cmdline" ] || continue
    read -r -a words <<<"$cmdline"
    if ! command -v "${words[0]}" >/dev/null; then
        n_skip=$((n_skip + 1))
        continue
    fi
    cli_ran=$((cli_ran + 1))
    "${words[@]}" >out.txt 2>err.txt </dev/null
    rc=$?
    got_line=$(head -n 1 err.txt)
    if [ "$rc" = "$want_rc" ] && [ "$got_line" = "$want_line" ]; then
        n_ok=$((n_ok + 1))
    else
        n_bad=$((n_bad + 1))
        fail=1
        echo "not ok  $cmdline"
        echo "        want exit $want_rc: $want_line"
        echo "        got  exit $rc: $got_line"
    fi
done <<'CASES'
2	mdc bench: unknown option '-'	mdc bench - --zzz
2	mdc bench: unknown option '--axes='	mdc bench --axes= --zzz
2	mdc bench: unknown option '--axes=-1'	mdc bench --axes=-1 --zzz
2	mdc bench: --batches needs a value	mdc bench --batches
2	mdc bench: --batches: -1 is out of range [1, 4096]	mdc bench --batches -1 --zzz
2	mdc bench: --batches: 0 is out of range [1, 4096]	mdc bench --batches 0 --zzz
2	mdc bench: unknown case '-1' (mdc bench --list)	mdc bench --case -1 --zzz
2	mdc bench: unknown case '10' (mdc bench --list)	mdc bench --case 10,20 --zzz
2	mdc bench: unknown case 'm' (mdc bench --list)	mdc bench --case m --zzz
2	mdc bench: --reps: 0 is out of range [1, 1000]	mdc bench --reps 0 --zzz
2	mdc bench: unknown option 'a'	mdc bench a b --zzz
2	mdc complete: --model, --from, --to, --gap and --out are required	mdc complete
2	mdc complete: unknown option -	mdc complete - --zzz
2	mdc: --axes needs a value	mdc complete --axes
2	mdc: --axes: expected yup, zup or camera, got '-1'	mdc complete --axes -1 --zzz
2	mdc: --axes: expected yup, zup or camera, got 'm'	mdc complete --axes m --zzz
2	mdc complete: --bogus needs a value	mdc complete --bogus
2	mdc complete: --bogus=1 needs a value	mdc complete --bogus=1
2	mdc complete: unknown option -1	mdc complete --center -1 --zzz
2	mdc complete: 2 needs a value	mdc complete --center 2
2	mdc complete: unknown option m	mdc complete --center m --zzz
2	mdc complete: --eta: -1 is out of range [0, 1]	mdc complete --eta -1 --zzz
2	mdc complete: --eta: expected a number, got '10,20'	mdc complete --eta 10,20 --zzz
2	mdc complete: --eta: 1e+09 is out of range [0, 1]	mdc complete --eta 1e9 --zzz
2	mdc complete: --fut: 0 is out of range [1, 100000]	mdc complete --fut 0 --zzz
2	mdc complete: --fut: expected an integer, got '10,20'	mdc complete --fut 10,20 --zzz
2	mdc complete: --fut: expected an integer, got 'm'	mdc complete --fut m --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '-1'	mdc complete --in-rate -1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '0'	mdc complete --in-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got 'm'	mdc complete --in-rate m --zzz
2	mdc: --key: empty member name	mdc complete --key= --zzz
2	mdc complete: --pad: expected both, last, repeat, zero or linear, got '-1'	mdc complete --pad -1 --zzz
2	mdc complete: --pad: expected both, last, repeat, zero or linear, got 'm'	mdc complete --pad m --zzz
2	mdc complete: --pad: expected both, last, repeat, zero or linear, got 'x'	mdc complete --pad x --zzz
2	mdc complete: --place -1: expected align, translate or none	mdc complete --place -1 --zzz
2	mdc complete: --place m: expected align, translate or none	mdc complete --place m --zzz
2	mdc complete: --place x: expected align, translate or none	mdc complete --place x --zzz
2	mdc complete: --sampler: expected ddim or ddpm, got '-1'	mdc complete --sampler -1 --zzz
2	mdc complete: --sampler: expected ddim or ddpm, got 'm'	mdc complete --sampler m --zzz
2	mdc complete: --sampler: expected ddim or ddpm, got 'x'	mdc complete --sampler x --zzz
2	mdc complete: --samples: 0 is out of range [1, 1024]	mdc complete --samples 0 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got '-1'	mdc complete --units -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got 'x'	mdc complete --units x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got ''	mdc complete --units= --zzz
2	mdc compose: --model, --out and at least two clips are required	mdc compose
2	mdc: --axes needs a value	mdc compose --axes
2	mdc: --axes: expected yup, zup or camera, got '-1'	mdc compose --axes -1 --zzz
2	mdc: --axes: expected yup, zup or camera, got 'm'	mdc compose --axes m --zzz
2	mdc compose: --bogus needs a value	mdc compose --bogus
2	mdc compose: unknown option --bogus	mdc compose --bogus x
2	mdc compose: --bogus=1 needs a value	mdc compose --bogus=1
2	mdc compose: unknown option -1	mdc compose --center -1 --zzz
2	mdc compose: unknown option --center=	mdc compose --center= --zzz
2	mdc compose: unknown option --center=-1	mdc compose --center=-1 --zzz
2	mdc compose: --eta: -1 is out of range [0, 1]	mdc compose --eta -1 --zzz
2	mdc compose: --eta: expected a number, got '10,20'	mdc compose --eta 10,20 --zzz
2	mdc compose: --eta: 1e+09 is out of range [0, 1]	mdc compose --eta 1e9 --zzz
2	mdc compose: --fut: 0 is out of range [1, 100000]	mdc compose --fut 0 --zzz
2	mdc compose: --fut: expected an integer, got '10,20'	mdc compose --fut 10,20 --zzz
2	mdc compose: --fut: expected an integer, got 'm'	mdc compose --fut m --zzz
2	mdc compose: --gap: 0 is out of range [1, 3000]	mdc compose --gap 0 --zzz
2	mdc compose: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got '-1'; --imu-raw turns the estimator off	mdc compose --imu-cutoff -1 --zzz
2	mdc compose: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got '0'; --imu-raw turns the estimator off	mdc compose --imu-cutoff 0 --zzz
2	mdc compose: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got 'm'; --imu-raw turns the estimator off	mdc compose --imu-cutoff m --zzz
2	mdc compose: --imu-rate: 0 is out of range [1, 10000]	mdc compose --imu-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '-1'	mdc compose --in-rate -1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '0'	mdc compose --in-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got 'm'	mdc compose --in-rate m --zzz
2	mdc: --key: empty member name	mdc compose --key= --zzz
2	mdc compose: --pad: expected both, last, repeat, zero or linear, got '-1'	mdc compose --pad -1 --zzz
2	mdc compose: --pad: expected both, last, repeat, zero or linear, got 'm'	mdc compose --pad m --zzz
2	mdc compose: --pad: expected both, last, repeat, zero or linear, got 'x'	mdc compose --pad x --zzz
2	mdc compose: --place: expected align, translate or none, got '-1'	mdc compose --place -1 --zzz
2	mdc compose: --place: expected align, translate or none, got 'm'	mdc compose --place m --zzz
2	mdc compose: --place: expected align, translate or none, got 'x'	mdc compose --place x --zzz
2	mdc compose: --sampler: expected ddim or ddpm, got '-1'	mdc compose --sampler -1 --zzz
2	mdc compose: --sampler: expected ddim or ddpm, got 'm'	mdc compose --sampler m --zzz
2	mdc compose: --sampler: expected ddim or ddpm, got 'x'	mdc compose --sampler x --zzz
2	mdc compose: --trim must follow a clip (once per clip)	mdc compose --trim -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got '-1'	mdc compose --units -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got 'x'	mdc compose --units x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got ''	mdc compose --units= --zzz
2	mdc convert: --in and --out are required (see mdc convert --help)	mdc convert
2	mdc convert: unknown option '-' (see mdc convert --help)	mdc convert - --zzz
2	mdc: --axes needs a value	mdc convert --axes
2	mdc: --axes: expected yup, zup or camera, got '-1'	mdc convert --axes -1 --zzz
2	mdc: --axes: expected yup, zup or camera, got 'm'	mdc convert --axes m --zzz
2	mdc convert: unknown option '--bogus' (see mdc convert --help)	mdc convert --bogus
2	mdc convert: unknown option '--bogus=1' (see mdc convert --help)	mdc convert --bogus=1
2	mdc convert: unknown option '-1' (see mdc convert --help)	mdc convert --center -1 --zzz
2	mdc convert: unknown option '--center=' (see mdc convert --help)	mdc convert --center= --zzz
2	mdc convert: 2: unknown extension '.' (use .bvh, .json, .csv, .npy or .npz)	mdc convert --explain 2
2	mdc convert: unknown option '--help=' (see mdc convert --help)	mdc convert --help= --zzz
2	mdc convert: unknown option '--help=-1' (see mdc convert --help)	mdc convert --help=-1 --zzz
2	mdc convert: --in needs a value	mdc convert --in
2	mdc: --in-rate: expected a number in [0.001, 10000], got '-1'	mdc convert --in-rate -1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '0'	mdc convert --in-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got 'm'	mdc convert --in-rate m --zzz
2	mdc: --key: empty member name	mdc convert --key= --zzz
2	mdc convert: no built-in skeleton table '-1' (see --list-skeletons)	mdc convert --print-skeleton -1 --zzz
2	mdc convert: no built-in skeleton table 'm' (see --list-skeletons)	mdc convert --print-skeleton m --zzz
2	mdc convert: no built-in skeleton table '' (see --list-skeletons)	mdc convert --print-skeleton= --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got '-1'	mdc convert --units -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got 'x'	mdc convert --units x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got ''	mdc convert --units= --zzz
2	mdc eval: --model and --data are required	mdc eval
2	mdc eval: unknown option -	mdc eval - --zzz
2	mdc eval: --axes needs a value	mdc eval --axes
2	mdc eval: unknown option --axes=	mdc eval --axes= --zzz
2	mdc eval: unknown option --axes=-1	mdc eval --axes=-1 --zzz
2	mdc eval: --batch: -1 is out of range [1, 4096]	mdc eval --batch -1 --zzz
2	mdc eval: --batch: 0 is out of range [1, 4096]	mdc eval --batch 0 --zzz
2	mdc eval: --batch: expected an integer, got '10,20'	mdc eval --batch 10,20 --zzz
2	mdc eval: unknown option -1	mdc eval --by-action -1 --zzz
2	mdc eval: 2 needs a value	mdc eval --by-action 2
2	mdc eval: unknown option m	mdc eval --by-action m --zzz
2	mdc eval: --eta: expected a number, got '10,20'	mdc eval --eta 10,20 --zzz
2	mdc eval: --eta: 1e+09 is out of range [0, 1]	mdc eval --eta 1e9 --zzz
2	mdc eval: --eta: expected a number, got 'm'	mdc eval --eta m --zzz
2	mdc eval: --fut: 0 is out of range [1, 100000]	mdc eval --fut 0 --zzz
2	mdc eval: --gap: 0 is out of range [1, 3000]	mdc eval --gap 0 --zzz
2	mdc eval: --sampler: expected ddim or ddpm, got '-1'	mdc eval --sampler -1 --zzz
2	mdc eval: --sampler: expected ddim or ddpm, got 'm'	mdc eval --sampler m --zzz
2	mdc eval: --sampler: expected ddim or ddpm, got 'x'	mdc eval --sampler x --zzz
2	mdc eval: --split: expected val, train or all, got '-1'	mdc eval --split -1 --zzz
2	mdc eval: --split: expected val, train or all, got 'm'	mdc eval --split m --zzz
2	mdc eval: --split: expected val, train or all, got 'x'	mdc eval --split x --zzz
2	mdc eval: --split-scheme: expected stratified or hash, got '-1'	mdc eval --split-scheme -1 --zzz
2	mdc eval: --split-scheme: expected stratified or hash, got 'm'	mdc eval --split-scheme m --zzz
2	mdc eval: --split-scheme: expected stratified or hash, got 'x'	mdc eval --split-scheme x --zzz
2	mdc eval: --stride: 0 is out of range [1, 1000000]	mdc eval --stride 0 --zzz
2	mdc eval: unknown option a	mdc eval a b --zzz
2	mdc imu: --in, --out and at least one --sensor are required	mdc imu
2	mdc imu: unknown option - (see mdc imu --help)	mdc imu - --zzz
2	mdc: --axes needs a value	mdc imu --axes
2	mdc: --axes: expected yup, zup or camera, got '-1'	mdc imu --axes -1 --zzz
2	mdc: --axes: expected yup, zup or camera, got 'm'	mdc imu --axes m --zzz
2	mdc imu: --band needs a value	mdc imu --band
2	mdc imu: --band: expected K,W or K,W,FIRST,COUNT with 1 <= K <= W, got '-1'	mdc imu --band -1 --zzz
2	mdc imu: --band: expected K,W or K,W,FIRST,COUNT with 1 <= K <= W, got 'm'	mdc imu --band m --zzz
2	mdc imu: unknown option --bogus (see mdc imu --help)	mdc imu --bogus x
2	mdc imu: unknown option -1 (see mdc imu --help)	mdc imu --center -1 --zzz
2	mdc imu: 2 needs a value	mdc imu --center 2
2	mdc imu: unknown option m (see mdc imu --help)	mdc imu --center m --zzz
2	mdc imu: unknown option --help= (see mdc imu --help)	mdc imu --help= --zzz
2	mdc imu: unknown option --help=-1 (see mdc imu --help)	mdc imu --help=-1 --zzz
2	mdc imu: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got '-1'; --imu-raw turns the estimator off	mdc imu --imu-cutoff -1 --zzz
2	mdc imu: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got '0'; --imu-raw turns the estimator off	mdc imu --imu-cutoff 0 --zzz
2	mdc imu: --imu-cutoff: the derivative estimator cut-off must be a number of Hz above 0 and below half the motion's frame rate (e.g. 8), got 'm'; --imu-raw turns the estimator off	mdc imu --imu-cutoff m --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '-1'	mdc imu --in-rate -1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '0'	mdc imu --in-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got 'm'	mdc imu --in-rate m --zzz
2	mdc: --key: empty member name	mdc imu --key= --zzz
2	mdc imu: --mag-field: expected X,Y,Z in uT, got '-1'	mdc imu --mag-field -1 --zzz
2	mdc imu: --mag-field: expected X,Y,Z in uT, got 'm'	mdc imu --mag-field m --zzz
2	mdc imu: --mag-field: expected X,Y,Z in uT, got 'x'	mdc imu --mag-field x --zzz
2	mdc imu: --rate: -1 is out of range [1, 100000]	mdc imu --rate -1 --zzz
2	mdc imu: --rate: 0 is out of range [1, 100000]	mdc imu --rate 0 --zzz
2	mdc imu: --rate: expected a number, got '10,20'	mdc imu --rate 10,20 --zzz
2	mdc imu: --seed: expected an integer, got '10,20'	mdc imu --seed 10,20 --zzz
2	mdc imu: --seed: expected an integer, got 'm'	mdc imu --seed m --zzz
2	mdc imu: --seed: expected an integer, got 'x'	mdc imu --seed x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got '-1'	mdc imu --units -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got 'x'	mdc imu --units x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got ''	mdc imu --units= --zzz
2	mdc info: unknown or incomplete option '-'	mdc info - --zzz
2	mdc info: unknown or incomplete option '--axes='	mdc info --axes= --zzz
2	mdc info: unknown or incomplete option '--axes=-1'	mdc info --axes=-1 --zzz
2	mdc info: --config: unknown config '2' (known: paper, humanmac, default, tiny)	mdc info --config 2
2	mdc info: unknown or incomplete option '-1'	mdc info --tensors -1 --zzz
2	mdc info: unknown or incomplete option 'm'	mdc info --tensors m --zzz
2	usage: mdc init --config NAME --out FILE.safetensors [--seed S]	mdc init
2	mdc init: unknown option -	mdc init - --zzz
2	mdc init: --axes needs a value	mdc init --axes
2	mdc init: unknown option --axes=	mdc init --axes= --zzz
2	mdc init: unknown option --axes=-1	mdc init --axes=-1 --zzz
2	mdc init: --seed: -1 is out of range [0, 2147483647]	mdc init --seed -1 --zzz
2	mdc init: --seed: expected an integer, got '10,20'	mdc init --seed 10,20 --zzz
2	mdc init: --seed: expected an integer, got 'm'	mdc init --seed m --zzz
2	usage: mdc quality --model M --data DIR [--data DIR ...] [options]	mdc quality
2	mdc quality: unknown option - (--help lists them)	mdc quality - --zzz
2	mdc quality: --axes: missing value or unknown option	mdc quality --axes
2	mdc quality: unknown option --axes (--help lists them)	mdc quality --axes -1 --zzz
2	mdc quality: unknown option --axes= (--help lists them)	mdc quality --axes= --zzz
2	mdc quality: --fut: -1 is out of range [1, 100000]	mdc quality --fut -1 --zzz
2	mdc quality: --fut: 0 is out of range [1, 100000]	mdc quality --fut 0 --zzz
2	mdc quality: --fut: expected an integer, got '10,20'	mdc quality --fut 10,20 --zzz
2	mdc quality: --gap: 0 is out of range [1, 3000]	mdc quality --gap 0 --zzz
2	mdc quality: unknown option --help= (--help lists them)	mdc quality --help= --zzz
2	mdc quality: unknown option --help=-1 (--help lists them)	mdc quality --help=-1 --zzz
2	mdc quality: unknown option -1 (--help lists them)	mdc quality --json -1 --zzz
2	mdc quality: 2: missing value or unknown option	mdc quality --json 2
2	mdc quality: unknown option m (--help lists them)	mdc quality --json m --zzz
2	mdc quality: --split: expected all, train or val, got '-1'	mdc quality --split -1 --zzz
2	mdc quality: --split: expected all, train or val, got 'm'	mdc quality --split m --zzz
2	mdc quality: --split: expected all, train or val, got 'x'	mdc quality --split x --zzz
2	mdc quality: unknown option a (--help lists them)	mdc quality a b --zzz
2	mdc render: a MOTION file and --out FILE.svg are required	mdc render
2	mdc: --axes needs a value	mdc render --axes
2	mdc: --axes: expected yup, zup or camera, got '-1'	mdc render --axes -1 --zzz
2	mdc: --axes: expected yup, zup or camera, got 'm'	mdc render --axes m --zzz
2	mdc render: --bogus needs a value	mdc render --bogus
2	mdc render: unknown option --bogus (see mdc render --help)	mdc render --bogus x
2	mdc render: --bogus=1 needs a value	mdc render --bogus=1
2	mdc render: unknown option -1 (see mdc render --help)	mdc render --center -1 --zzz
2	mdc render: unknown option --center= (see mdc render --help)	mdc render --center= --zzz
2	mdc render: unknown option --center=-1 (see mdc render --help)	mdc render --center=-1 --zzz
2	mdc render: --every: -1 is out of range [1, 100000000]	mdc render --every -1 --zzz
2	mdc render: --every: 0 is out of range [1, 100000000]	mdc render --every 0 --zzz
2	mdc render: --every: expected an integer, got '10,20'	mdc render --every 10,20 --zzz
2	mdc render: --frames: 0 is out of range [1, 500]	mdc render --frames 0 --zzz
2	mdc render: --heading: expected a number, got '10,20'	mdc render --heading 10,20 --zzz
2	mdc render: --heading: 1e+09 is out of range [-360, 360]	mdc render --heading 1e9 --zzz
2	mdc render: --heading: expected a number, got 'm'	mdc render --heading m --zzz
2	mdc render: --height: 0 is out of range [100, 20000]	mdc render --height 0 --zzz
2	mdc render: --height: 2 is out of range [100, 20000]	mdc render --height 2
2	mdc render: unknown option --help= (see mdc render --help)	mdc render --help= --zzz
2	mdc render: unknown option --help=-1 (see mdc render --help)	mdc render --help=-1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '-1'	mdc render --in-rate -1 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got '0'	mdc render --in-rate 0 --zzz
2	mdc: --in-rate: expected a number in [0.001, 10000], got 'm'	mdc render --in-rate m --zzz
2	mdc: --key: empty member name	mdc render --key= --zzz
2	mdc render: --layout: expected up to 255 frame counts clip,gap,clip,... (e.g. 120,90,200), got '-1'	mdc render --layout -1 --zzz
2	mdc render: --layout: expected up to 255 frame counts clip,gap,clip,... (e.g. 120,90,200), got 'm'	mdc render --layout m --zzz
2	mdc render: --layout: expected up to 255 frame counts clip,gap,clip,... (e.g. 120,90,200), got 'x'	mdc render --layout x --zzz
2	mdc render: --spread: '-1' is not strip or world	mdc render --spread -1 --zzz
2	mdc render: --spread: 'm' is not strip or world	mdc render --spread m --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got '-1'	mdc render --units -1 --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got 'x'	mdc render --units x --zzz
2	mdc: --units: expected m, cm, mm or a positive factor (metres per unit), got ''	mdc render --units= --zzz
2	mdc render: --view: '-1' is not side, front or top	mdc render --view -1 --zzz
2	mdc render: --view: 'm' is not side, front or top	mdc render --view m --zzz
2	mdc render: --width: 2 is out of range [200, 20000]	mdc render --width 2
2	mdc render: one motion only ('a' and 'b')	mdc render a b --zzz
2	usage: mdc train --config C --data DIR [--data DIR ...] --out RUN [options]	mdc train
2	mdc train: unknown option -	mdc train - --zzz
2	mdc train: --axes needs a value	mdc train --axes
2	mdc train: unknown option --axes=	mdc train --axes= --zzz
2	mdc train: unknown option --axes=-1	mdc train --axes=-1 --zzz
2	mdc train: --batch: -1 is out of range [1, 4096]	mdc train --batch -1 --zzz
2	mdc train: --batch: 0 is out of range [1, 4096]	mdc train --batch 0 --zzz
2	mdc train: --batch: expected an integer, got '10,20'	mdc train --batch 10,20 --zzz
2	mdc train: --ckpt-every: 0 is out of range [1, 1000000000]	mdc train --ckpt-every 0 --zzz
2	mdc train: --cond-keep: expected a number, got '10,20'	mdc train --cond-keep 10,20 --zzz
2	mdc train: --cond-keep: 1e+09 is out of range [0, 1]	mdc train --cond-keep 1e9 --zzz
2	mdc train: --cond-keep: expected a number, got 'm'	mdc train --cond-keep m --zzz
2	mdc train: --gamma: -1 is out of range [1e-06, 10]	mdc train --gamma -1 --zzz
2	mdc train: --gamma: 0 is out of range [1e-06, 10]	mdc train --gamma 0 --zzz
2	mdc train: --gamma: 1e+09 is out of range [1e-06, 10]	mdc train --gamma 1e9 --zzz
2	mdc train: --his-max: 0 is out of range [1, 100000]	mdc train --his-max 0 --zzz
2	mdc train: --milestones: expected epochs like 75,150 (at most 16)	mdc train --milestones -1 --zzz
2	mdc train: --set KEY=VALUE (at most 32), got '-1'	mdc train --set -1 --zzz
2	mdc train: --set KEY=VALUE (at most 32), got '2'	mdc train --set 2
2	mdc train: --set KEY=VALUE (at most 32), got 'm'	mdc train --set m --zzz
2	mdc train: --split-scheme: expected stratified or hash, got '-1'	mdc train --split-scheme -1 --zzz
2	mdc train: --split-scheme: expected stratified or hash, got 'm'	mdc train --split-scheme m --zzz
2	mdc train: --split-scheme: expected stratified or hash, got 'x'	mdc train --split-scheme x --zzz
2	mdc train: unknown option a	mdc train a b --zzz
2	mdc-load: -1: unexpected argument (see --help)	mdc-load --binary -1 --zzz
2	mdc-load: unknown option --binary=1 (see --help)	mdc-load --binary=1 --zzz
2	mdc-load: unknown option --bogus (see --help)	mdc-load --bogus
2	mdc-load: --chunk: needs a value (see --help)	mdc-load --chunk
2	mdc-load: --chunk: expected an integer in [1, 1000000], got '-1'	mdc-load --chunk -1 --zzz
2	mdc-load: --connections: expected an integer in [1, 100000], got '-1'	mdc-load --connections -1 --zzz
2	mdc-load: --depth: expected an integer in [1, 4096], got '-1'	mdc-load --depth -1 --zzz
2	mdc-load: --duration: expected a number in [0.01, 1e+07], got '-1'	mdc-load --duration -1 --zzz
2	mdc-load: --imu-rate: expected a number in [1, 100000], got '-1'	mdc-load --imu-rate -1 --zzz
2	mdc-load: --max-error-rate: expected a number in [0, 1], got '-1'	mdc-load --max-error-rate -1 --zzz
2	mdc-load: --motion: expected synthetic or model, got '-1'	mdc-load --motion -1 --zzz
2	mdc-load: --open needs --rate R (arrivals per second)	mdc-load --open
2	mdc-load: --rate: expected a number in [0.001, 1e+06], got '-1'	mdc-load --rate -1 --zzz
2	mdc-load: --requests: expected an integer in [1, 1000000000], got '-1'	mdc-load --requests -1 --zzz
2	mdc-load: --samples: expected an integer in [1, 16], got '-1'	mdc-load --samples -1 --zzz
2	mdc-load: --seed: expected an unsigned integer, got '-1'	mdc-load --seed -1 --zzz
2	mdc-load: --sensor: unknown joint '-1'	mdc-load --sensor -1 --zzz
2	mdc-load: --timeout: expected a number in [0.1, 1e+06], got '-1'	mdc-load --timeout -1 --zzz
2	mdc-load: --warmup: expected an integer in [0, 1000000000], got '-1'	mdc-load --warmup -1 --zzz
2	mdc-load: stray: unexpected argument (see --help)	mdc-load stray
2	mdc-stream: --from, --to, --gap and --out are required (see --help)	mdc-stream --binary
2	mdc-stream: -1: unexpected argument (see --help)	mdc-stream --binary -1 --zzz
2	mdc-stream: unknown option --binary=1 (see --help)	mdc-stream --binary=1 --zzz
2	mdc-stream: unknown option --bogus (see --help)	mdc-stream --bogus
2	mdc-stream: --chunk: needs a value (see --help)	mdc-stream --chunk
2	mdc-stream: --chunk: expected an integer in [1, 1000000], got '-1'	mdc-stream --chunk -1 --zzz
2	mdc-stream: --compose needs at least two clips	mdc-stream --compose
2	mdc-stream: --deadline: expected a number in [0, 1e+09], got '-1'	mdc-stream --deadline -1 --zzz
2	mdc-stream: --eta: expected a number in [0, 1], got '-1'	mdc-stream --eta -1 --zzz
2	mdc-stream: --imu-rate: expected a number in [1, 100000], got '-1'	mdc-stream --imu-rate -1 --zzz
2	mdc-stream: --padding: expected zero, repeat, last, both or linear, got '-1'	mdc-stream --padding -1 --zzz
2	mdc-stream: --place: expected align, translate or none, got '-1'	mdc-stream --place -1 --zzz
2	mdc-stream: --sampler: expected ddim or ddpm, got '-1'	mdc-stream --sampler -1 --zzz
2	mdc-stream: --samples: expected an integer in [1, 4096], got '-1'	mdc-stream --samples -1 --zzz
2	mdc-stream: --seed: expected an unsigned integer, got '-1'	mdc-stream --seed -1 --zzz
2	mdc-stream: --sensor '-1': unknown joint '-1' (joints: pelvis r_hip r_knee r_ankle l_hip l_knee l_ankle spine thorax neck head l_shoulder l_elbow l_wrist r_shoulder r_elbow r_wrist)	mdc-stream --sensor -1 --zzz
2	mdc-stream: --steps: expected an integer in [1, 100000], got '-1'	mdc-stream --steps -1 --zzz
2	mdc-stream: --timeout: expected a number in [0.1, 1e+06], got '-1'	mdc-stream --timeout -1 --zzz
2	mdc-stream: stray: unexpected argument (see --help)	mdc-stream stray
CASES
echo "messages: $n_ok of $((n_ok + n_bad)) command lines as recorded"
[ $n_skip -eq 0 ] || skip_case "$n_skip mdc-load/mdc-stream command lines" \
    "the programs are not built (they need libwebsockets and libuv)"
[ $((n_ok + n_bad)) -gt 200 ] || { echo "not ok  too few cases ran"; fail=1; }

# Every option row --help lists is parsed: `mdc CMD FLAG --zzz-end` must not refuse FLAG as
# unknown (the word after it keeps a value row from reporting a missing value, which the
# commands also print for an unknown option last on the line). --bench runs a benchmark, so
# it is not tried.
# The commands are the ones `mdc --help` lists, so a new one is checked too.
n_rows=0
cmds=$(mdc --help | sed -n '/^commands:/,/^$/p' | awk 'NR > 1 && NF { print $1 }')
[ "$(wc -w <<<"$cmds")" -ge 11 ] || { echo "not ok  mdc --help lists too few commands: $cmds"; fail=1; }
for c in $cmds; do
    mdc "$c" --help >help.txt 2>&1
    rc=$?
    cli_ran=$((cli_ran + 1))
    if [ $rc -ne 0 ] || ! grep -q '^usage: mdc '"$c" help.txt; then
        echo "not ok  mdc $c --help: exit $rc"
        fail=1
        continue
    fi
    for fl in $(grep -oE '^  --[a-z][a-z0-9-]*' help.txt | sort -u); do
        [ "$fl" = --bench ] && continue
        n_rows=$((n_rows + 1))
        timeout 20 mdc "$c" "$fl" --zzz-end >out.txt 2>err.txt </dev/null
        if grep -qE "unknown option '?$fl'?( |$)|unknown or incomplete option '$fl'" err.txt; then
            echo "not ok  mdc $c --help lists $fl but the parser refuses it: $(head -n 1 err.txt)"
            fail=1
        fi
    done
done
echo "help rows: $n_rows flags listed by --help, each taken by its parser"
[ $n_rows -gt 150 ] || { echo "not ok  too few help rows ($n_rows)"; fail=1; }
[ $fail -eq 0 ] && echo "ok      options"
skip_summary
exit $fail
