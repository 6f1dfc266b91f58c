#!/usr/bin/env bash
# The seam from the reduced cloud (the robot's side) over a range of independent T-profile scans
# (tests/tools/gen_tprofile: line spacing 0.1-0.5 mm, one and two sensors, tilt, yaw, drift, warp,
# concave, convex and flat beads, tacks): gen_tprofile -> seamstream simplify (15%) -> seamstream seam
# -> scripts/seam_vs_truth.py. Prints a table, worst root RMS first. docs/performance.md has the figures.
#
# usage: bash scripts/bench_seam_reduced.sh [--raw] [--no-profile] [--keep 0.15] [--length 200] [--build build]
#                                           [--seam-args "..."]
#   --raw         the seam of the raw scan instead (no simplify)
#   --no-profile  the scans written without the profile/sensor properties (simplify and seam slice them;
#                 give --length over the flange's 200 mm width, or the longest axis is not the travel)
#   --seam-args   more options for seamstream seam (e.g. "--slice-mm 1": the seam of the same reduced
#                 points without the profile index)
set -euo pipefail
cd "$(dirname "$0")/.."
build=build keep=0.15 length=200 raw=0 noprof="" seam_args=""
while [ $# -gt 0 ]; do
  case "$1" in
    --raw) raw=1 ;;
    --no-profile) noprof="--no-profile" ;;
    --keep) keep="$2"; shift ;;
    --length) length="$2"; shift ;;
    --build) build="$2"; shift ;;
    --seam-args) seam_args="$2"; shift ;;
    *) echo "bench_seam_reduced.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
gen=$build/bin/gen_tprofile bin=$build/bin/seamstream
[ -x "$gen" ] && [ -x "$bin" ] || { echo "build gen_tprofile and seamstream first (cmake --build $build --target gen_tprofile seamstream)" >&2; exit 2; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

# name | sides seen | gen_tprofile options (--noise 0.02 unless given)
scans=(
  "one_default|-1|--sensors 1"
  "two_dense_0.1|-1,1|--sensors 2 --line-spacing 0.1"
  "two_tilt8_0.5|-1,1|--sensors 2 --line-spacing 0.5 --noise 0.05 --point-spacing 0.3 --leg 6 --sag 0.9 --tilt-deg -8"
  "two_flat_0.3|-1,1|--sensors 2 --line-spacing 0.3 --point-spacing 0.3 --bead flat --leg 6 --seed 5"
  "one_concave10_yaw_drift|-1|--sensors 1 --line-spacing 0.4 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 --tilt-deg -3 --yaw-deg -6 --drift-mm 3"
  "one_tilt_yaw_warp|-1|--sensors 1 --tilt-deg 5 --yaw-deg 3 --warp-mm 2"
  "two_ramp_flat8_ps0.4|-1,1|--sensors 2 --point-spacing 0.4 --bead flat --leg 8 --warp-mm 2 --web-y 40 --ramp --seed 6"
  "two_concave_0.5|-1,1|--sensors 2 --line-spacing 0.5 --bead concave"
  "two_tacks_50|-1,1|--sensors 2 --tack-every-mm 50"
  "two_concave10_yaw_chamfer|-1,1|--sensors 2 --line-spacing 0.4 --noise 0 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 --tilt-deg 3 --yaw-deg -6 --drift-mm 3 --chamfer 1"
  "one_concave_0.5_chamfer|-1|--sensors 1 --line-spacing 0.5 --bead concave --chamfer 2 --noise 0.05"
  "one_legs_5_8_yaw5_0.15|-1|--sensors 1 --line-spacing 0.15 --leg 5 --leg-web 8 --yaw-deg 5"
)

what="reduced to $keep"
[ $raw = 1 ] && what="raw"
[ -n "$noprof" ] && what="$what, no profile property"
[ -n "$seam_args" ] && what="$what, seam $seam_args"
echo "# seam from the $what cloud; $length mm scans; $(date -u +%Y-%m-%d)"
printf "%-28s %8s %8s %8s %7s %7s %6s %5s %7s %6s\n" scan root_rms root_max toe_rms cov_-1 cov_+1 inv_tk edge tacks other
for s in "${scans[@]}"; do
  IFS='|' read -r name sides opts <<<"$s"
  case " $opts " in *" --noise "*) ;; *) opts="$opts --noise 0.02" ;; esac
  # shellcheck disable=SC2086
  "$gen" --out "$dir/$name.ply" --truth-seam "$dir/$name.csv" --length "$length" $opts $noprof >/dev/null 2>&1
  in="$dir/$name.ply"
  if [ $raw = 0 ]; then
    "$bin" simplify "$in" "$dir/${name}_red.ply" --target-keep "$keep" --quiet
    in="$dir/${name}_red.ply"
  fi
  # shellcheck disable=SC2086
  "$bin" seam "$in" --out "$dir/$name.seam.csv" --quiet $seam_args || true
  python3 scripts/seam_vs_truth.py "$dir/$name.seam.csv" "$dir/$name.csv" --sides="$sides" --label "$name"
done | sort -k2,2 -g -r
