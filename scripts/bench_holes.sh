#!/usr/bin/env bash
# The octree method's (default mode's) surface-error holes against PCL 1.13's VoxelGrid at equal keep,
# on gen_tprofile scans (tests/tools/README_gen_tprofile.md) over a range wider than the simulator's
# defaults: line spacing 0.1-0.5 mm, noise 0-0.05 mm, one and two sensors, tilt, yaw, warp, concave,
# convex and flat beads. Per scan: gen_tprofile -> seamstream simplify (default mode, --target-keep)
# -> seamstream_hole_bench (tests/peers/hole_bench.cpp: VoxelGrid with the leaf searched to the same
# count; weld-zone retention ratio, surface error max and mean ratios, distinct original points, the
# worst hole's place). Ends with the worst case of each column; exit 1 when a goal is missed
# (retention >= 3x, max <= 2x, mean <= 1.5x, distinct originals).
#   bash scripts/bench_holes.sh [--keep 0.147] [--length 200] [--build build] [--seed 1] [--bin SEAMSTREAM]
#                               [--scans scripts/tprofile_scans_heldout.sh]   (another scan list)
# Needs: cmake --build build --target seamstream gen_tprofile seamstream_hole_bench
set -euo pipefail
cd "$(dirname "$0")/.."
build=build keep=0.147 length=200 seed=1 bin="" scans_file=scripts/tprofile_scans.sh
while [ $# -gt 0 ]; do
  case "$1" in
    --keep) keep="$2"; shift ;;
    --length) length="$2"; shift ;;
    --build) build="$2"; shift ;;
    --seed) seed="$2"; shift ;;
    --bin) bin="$2"; shift ;;
    --scans) scans_file="$2"; shift ;;
    *) echo "bench_holes.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
# The hole bench is bench-only (not in the default build): built here, with what it compares.
cmake --build "$build" -j"$(nproc)" --target gen_tprofile seamstream seamstream_hole_bench >/dev/null
gen=$build/bin/gen_tprofile hb=$build/bin/seamstream_hole_bench
[ -n "$bin" ] || bin=$build/bin/seamstream
for x in "$gen" "$bin" "$hb"; do
  [ -x "$x" ] || { echo "build $(basename "$x") first (cmake --build $build --target $(basename "$x"))" >&2; exit 2; }
done
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
# The scans (name | convex sag | gen_tprofile options), shared with scripts/bench_user.sh.
# shellcheck source=scripts/tprofile_scans.sh
source "$scans_file"
echo "# octree (default) at --target-keep $keep against PCL VoxelGrid at equal keep; $length mm scans; $(date -u +%Y-%m-%d)"
printf "%-26s %8s %7s %6s %6s %6s %7s %7s  %s\n" scan points keep% weld_x max_x mean_x max_mm vg_max "worst (x,y,z; weld; spacings; points over vg max)"
worst_w=1e9 worst_max=0 worst_mean=0 fail=0
for s in "${scans[@]}"; do
  IFS='|' read -r name sag opts <<<"$s"
  # shellcheck disable=SC2086
  "$gen" --out "$dir/$name.ply" --truth-seam "$dir/$name.csv" --length "$length" $opts >/dev/null 2>&1
  "$bin" simplify "$dir/$name.ply" "$dir/$name.kept.ply" --target-keep "$keep" --seed "$seed" --quiet 2>"$dir/err" >/dev/null \
    || { cat "$dir/err" >&2; exit 1; }
  j=$("$hb" "$dir/$name.ply" "$dir/$name.csv" "$dir/$name.kept.ply" "$sag") || { echo "$name: $j" >&2; fail=1; }
  read -r pts kept w mx mn mxmm vgmx wx wy wz ww wsp far < <(python3 -c '
import json,sys; j=json.loads(sys.argv[1]); w=j["worst"]
print(j["points"], j["kept"], j["weld_ratio"], j["max_ratio"], j["mean_ratio"], j["max_mm"], j["voxel_max_mm"],
      w["x"], w["y"], w["z"], w["weld"], w["spacings"], w["points_over_voxel_max"])' "$j")
  printf "%-26s %8s %7.2f %6.2f %6.2f %6.2f %7.3f %7.3f  (%s,%s,%s w%s %s sp, %s pts)\n" "$name" "$pts" \
    "$(python3 -c "print(100*$kept/$pts)")" "$w" "$mx" "$mn" "$mxmm" "$vgmx" "$wx" "$wy" "$wz" "$ww" "$wsp" "$far"
  read -r worst_w worst_max worst_mean < <(python3 -c "print(min($worst_w,$w), max($worst_max,$mx), max($worst_mean,$mn))")
done
# PCL's real scans (no weld zone: the surface error only; metres in, so the millimetre columns are metres).
for pcd in tests/data/table_scene_mug_stereo_textured.pcd tests/data/bun0.pcd; do
  name=$(basename "$pcd" .pcd)
  "$bin" simplify "$pcd" "$dir/$name.kept.ply" --target-keep "$keep" --seed "$seed" --quiet 2>"$dir/err" >/dev/null \
    || { cat "$dir/err" >&2; exit 1; }
  j=$("$hb" "$pcd" - "$dir/$name.kept.ply" 0) || { echo "$name: $j" >&2; fail=1; }
  read -r pts kept mx mn mxmm vgmx < <(python3 -c '
import json,sys; j=json.loads(sys.argv[1])
print(j["points"], j["kept"], j["max_ratio"], j["mean_ratio"], j["max_mm"], j["voxel_max_mm"])' "$j")
  printf "%-26s %8s %7.2f %6s %6.2f %6.2f %7.4f %7.4f  (real scan, m)\n" "$name" "$pts" \
    "$(python3 -c "print(100*$kept/$pts)")" "-" "$mx" "$mn" "$mxmm" "$vgmx"
  read -r worst_max worst_mean < <(python3 -c "print(max($worst_max,$mx), max($worst_mean,$mn))")
done
echo "# worst: weld retention ${worst_w}x VoxelGrid, surface error max ${worst_max}x, mean ${worst_mean}x"
python3 -c "import sys; sys.exit(0 if $worst_w >= 3 and $worst_max <= 2 and $worst_mean <= 1.5 else 1)" || fail=1
exit $fail
