#!/usr/bin/env bash
# A digest of what `seamstream simplify` keeps: three simulated scans (default, one noisy warped
# sensor, coarse steps) and PCL's mug scan, each in nine configurations (every mode, a target, full
# dilation, fixed sub-cubes). For changes meant to keep the output: run it with the binary before and
# after, and diff the two lists.
#   bash scripts/output_digest.sh [BIN] > digest.txt     (BIN: build/bin/seamstream)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-build/bin/seamstream}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" sim "$work/a.ply" --length-mm 80 --quiet
"$bin" sim "$work/b.ply" --length-mm 60 --sensors 1 --seed 77 --noise-mm 0.05 --warp-mm 2 --quiet
"$bin" sim "$work/c.ply" --length-mm 60 --step-mm 0.5 --seed 5 --quiet
configs=("" "--target-keep 0.15" "--dilate full" "--mode bbox --target-keep 0.15" "--mode random --target-keep 0.15"
         "--mode gravity" "--mode curvature --target-keep 0.15" "--mode feature --target-keep 0.15" "--sub-mm 3")
for cloud in "$work/a.ply" "$work/b.ply" "$work/c.ply" tests/data/table_scene_mug_stereo_textured.pcd; do
  for c in "${configs[@]}"; do
    # shellcheck disable=SC2086  # the configuration is a list of options
    rc=0; "$bin" simplify "$cloud" "$work/out.ply" $c --quiet >/dev/null 2>&1 || rc=$?
    echo "$(basename "$cloud") [$c] exit $rc $(md5sum < "$work/out.ply" | cut -c1-16)"
  done
done
