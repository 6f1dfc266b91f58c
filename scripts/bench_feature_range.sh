#!/usr/bin/env bash
# Paper 002's feature mode against PCL 1.13's pcl::VoxelGrid at the same number of points, over a range of
# independent T-profile scans (tests/tools/gen_tprofile: line spacing 0.1-0.5 mm, noise 0-0.05 mm, one and two
# sensors, tilt, yaw, drift, warp, concave, convex and flat beads, tacks, chamfer): gen_tprofile ->
# seamstream simplify --mode feature --target-keep KEEP -> tests/peers/pcl_weld.cpp (VoxelGrid's leaf searched
# to the same count, both clouds judged against the truth seam in one run). One line a scan, the worst last.
# Weld zone: scan points within 1 mm of the truth's root / flange toe / web toe triangle of either side
# (the bead, and the plates within 1 mm of its toes: the simulator's weld_zone_margin_mm); retention = the
# fraction of them a method keeps (a VoxelGrid centroid counts where it lies). Mean error: every scan point
# to its nearest kept point (paper 002's metric). docs/performance.md has the figures.
#
# usage: bash scripts/bench_feature_range.sh [--keep 0.147] [--length 200] [--build build] [--simplify-args "..."]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build keep=0.147 length=200 sargs=""
while [ $# -gt 0 ]; do
  case "$1" in
    --keep) keep="$2"; shift ;;
    --length) length="$2"; shift ;;
    --build) build="$2"; shift ;;
    --simplify-args) sargs="$2"; shift ;;
    *) echo "bench_feature_range.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
# The weld peer is bench-only (not in the default build): built here, with what it compares.
cmake --build "$build" -j"$(nproc)" --target gen_tprofile seamstream seamstream_pcl_weld >/dev/null
gen=$build/bin/gen_tprofile bin=$build/bin/seamstream weld=$build/bin/seamstream_pcl_weld
for t in "$gen" "$bin" "$weld"; do
  [ -x "$t" ] || { echo "build gen_tprofile, seamstream and seamstream_pcl_weld first (cmake --build $build --target gen_tprofile seamstream seamstream_pcl_weld; the last needs PCL)" >&2; exit 2; }
done
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

# name | gen_tprofile options (--noise 0.02 unless given). Convex sags stay <= 1 mm, inside the zone's margin.
scans=(
  "one_default|--sensors 1"
  "two_default|--sensors 2"
  "two_dense_0.1|--sensors 2 --line-spacing 0.1"
  "two_tilt8_0.5_n05|--sensors 2 --line-spacing 0.5 --noise 0.05 --point-spacing 0.3 --sag 0.9 --tilt-deg -8"
  "two_flat_0.3|--sensors 2 --line-spacing 0.3 --point-spacing 0.3 --bead flat --seed 5"
  "one_concave10_yaw_drift|--sensors 1 --line-spacing 0.4 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 --tilt-deg -3 --yaw-deg -6 --drift-mm 3"
  "one_tilt_yaw_warp|--sensors 1 --tilt-deg 5 --yaw-deg 3 --warp-mm 2"
  "two_ramp_flat8_ps0.4|--sensors 2 --point-spacing 0.4 --bead flat --leg 8 --warp-mm 2 --web-y 40 --ramp --seed 6"
  "two_concave_0.5|--sensors 2 --line-spacing 0.5 --bead concave"
  "two_tacks_50|--sensors 2 --tack-every-mm 50"
  "two_concave10_chamfer_n0|--sensors 2 --line-spacing 0.4 --noise 0 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 --tilt-deg 3 --yaw-deg -6 --drift-mm 3 --chamfer 1"
  "one_concave_0.5_chamfer_n05|--sensors 1 --line-spacing 0.5 --bead concave --chamfer 2 --noise 0.05"
  "one_legs_5_8_yaw5_0.15|--sensors 1 --line-spacing 0.15 --leg 5 --leg-web 8 --yaw-deg 5"
  "two_small_leg4_n05|--sensors 2 --leg 4 --sag 0.5 --noise 0.05 --seed 9"
)

echo "# feature mode (seamstream simplify --mode feature --target-keep $keep $sargs) against pcl::VoxelGrid at the same count; $length mm scans; $(date -u +%Y-%m-%d)"
printf "%-30s %9s %8s %8s %8s %8s %7s %8s %8s\n" scan points kept voxel leaf_mm weld_ft weld_vg ratio err_ft/vg
worst=""
for s in "${scans[@]}"; do
  IFS='|' read -r name opts <<<"$s"
  case " $opts " in *" --noise "*) ;; *) opts="$opts --noise 0.02" ;; esac
  # shellcheck disable=SC2086
  "$gen" --out "$dir/$name.ply" --truth-seam "$dir/$name.csv" --length "$length" $opts >/dev/null 2>&1
  # shellcheck disable=SC2086
  "$bin" simplify "$dir/$name.ply" "$dir/${name}_ft.ply" --mode feature --target-keep "$keep" --quiet $sargs 2>"$dir/err" || { cat "$dir/err" >&2; exit 1; }
  j=$("$weld" "$dir/$name.ply" "$dir/$name.csv" "$dir/${name}_ft.ply")
  line=$(python3 -c 'import json,sys; j=json.loads(sys.argv[2]); print("%-30s %9d %8d %8d %8.3f %7.2f%% %6.2f%% %7.2fx %8.3f/%.3f" % (sys.argv[1], j["points"], j["kept"], j["voxel"], j["leaf_mm"], 100*j["weld_kept"], 100*j["weld_voxel"], j["ratio"], j["mean_err_kept"], j["mean_err_voxel"]))' "$name" "$j")
  echo "$line"
  r=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["ratio"])' "$j")
  if [ -z "$worst" ] || python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)' "$r" "${worst%% *}"; then
    worst="$r $name"
  fi
  rm -f "$dir/$name.ply" "$dir/${name}_ft.ply"
done
echo "worst ratio: ${worst#* } ${worst%% *}x"
