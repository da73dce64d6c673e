#!/usr/bin/env bash
# tests/cli/web_bvh.sh - the viewer's BVH upload goes to core's mapper (POST /v1/bvh,
# server/bvhmap.c) and shows its answers; see web_bvh.mjs. Needs node and mdc.
set -u
command -v node >/dev/null || { echo "SKIP: node is not installed"; exit 77; }
command -v mdc >/dev/null || { echo "SKIP: mdc is not built"; exit 77; }
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mdc convert --in "$src/tests/data/rigs/mixamo.bvh" --out "$tmp/core.json" >/dev/null || exit 1
cmu=${MDC_SHARED_DIR:-$src/../shared}/data/cmu/train/03/03_01.bvh
[[ -f $cmu ]] || { echo "note: $cmu absent; the fallback case is not checked"; cmu=; }
node "$here/web_bvh.mjs" "$src/clients/web/motion.js" "$src/tests/data/rigs/mixamo.bvh" "$tmp/core.json" $cmu
