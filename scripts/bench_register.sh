#!/usr/bin/env bash
# Registration and inspection figures (issue #13; docs/registration.md, docs/inspection.md):
#   1. sac-ia+icp's accuracy over the simulator's range, scans turned and moved at random onto the nominal;
#   2. paper 003's Tables 5 and 6 shape: error and time against the iteration count;
#   3. ICP's time against PCL 1.13's IterativeClosestPoint, the same files and settings, best of 3;
#   4. inspect's dimensions against the simulator's truth over a range of plates and scanners;
#   5. paper 003's Table 4: the improved voxel grid's reduction on a cloud like the paper's.
# Installs libpcl-dev if it is missing (scripts/setup.sh --pcl; a benchmark and test dependency only, never of lib/).
#   bash scripts/bench_register.sh [range] [iterations] [pcl] [inspect] [table4]   (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
parts=${*:-range iterations pcl inspect table4}
if [[ " $parts " == *" pcl "* ]]; then bash scripts/setup.sh --pcl >&2; fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
targets="seamstream seamstream_bench_register"
[[ " $parts " == *" pcl "* ]] && targets="$targets seamstream_pcl_register"
# shellcheck disable=SC2086
cmake --build build -j"$(nproc)" --target $targets >/dev/null
bin=build/bin/seamstream
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores; one thread"

if [[ " $parts " == *" range "* ]]; then
  echo; echo "## 1. sac-ia+icp over the simulator's range (scan onto the nominal, 30 deg / 50 mm at random)"; echo
  build/bin/seamstream_bench_register range
fi

if [[ " $parts " == *" iterations "* ]]; then
  echo; echo "## 2. paper 003's Tables 5 and 6, shape"
  build/bin/seamstream_bench_register iterations
fi

if [[ " $parts " == *" pcl "* ]]; then
  echo; echo "## 3. ICP point to point against PCL's IterativeClosestPoint (same files, same distance, until the steps stop; best of 3)"; echo
  build/bin/seamstream_bench_register pair "$tmp" tests/data/bun0.pcd
  best() {  # best of 3 of a command's JSON field (python expression over d)
    local expr=$1; shift
    for _ in 1 2 3; do "$@" | python3 -c "import json, sys; d = json.load(sys.stdin); print($expr)"; done | sort -g | head -1
  }
  echo "| clouds | points | seamstream | PCL | PCL / seamstream | largest difference in the matrix |"
  echo "|---|---:|---:|---:|---:|---:|"
  for c in "bun bun_source bun_target 0.05" "plate source target 0.01"; do
    read -r name s t d <<<"$c"
    ours=$($bin register "$tmp/$s.pcd" "$tmp/$t.pcd" --method icp --units m --fine-leaf 0 --max-distance "$d" --max-iterations 200 --stats --quiet)
    theirs=$(build/bin/seamstream_pcl_register "$tmp/$s.pcd" "$tmp/$t.pcd" "$d" 200)
    t_ours=$(best "d['seconds']['fine']" $bin register "$tmp/$s.pcd" "$tmp/$t.pcd" --method icp --units m --fine-leaf 0 --max-distance "$d" --max-iterations 200 --stats --quiet)
    t_pcl=$(best "d['seconds']" build/bin/seamstream_pcl_register "$tmp/$s.pcd" "$tmp/$t.pcd" "$d" 200)
    python3 - "$name" "$ours" "$theirs" "$t_ours" "$t_pcl" <<'PY'
import json, sys
name, ours, theirs, to, tp = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
a = [x for row in ours["transform"] for x in row]
diff = max(abs(x - y) for x, y in zip(a, theirs["transform"]))
print(f"| {name} | {ours['source_points']:,} onto {ours['target_points']:,} | {to * 1e3:.2f} ms | {tp * 1e3:.2f} ms | {tp / to:.1f}x | {diff:.1e} |")
PY
  done
fi

if [[ " $parts " == *" inspect "* ]]; then
  echo; echo "## 4. inspect against the simulator's truth (plates 0.2-0.6 mm off the drawing; errors in mm, degrees for perpendicularity)"; echo
  # name | sim options (the truth) ; the drawing is always tprofile:flange_width=120 (and the defaults)
  cases=(
    "0.02 mm noise, 1.5 deg tilt|--noise-mm 0.02 --tilt-deg 1.5 --warp-mm 0"
    "0.05 mm noise, seed 23|--noise-mm 0.05 --tilt-deg 0.5 --warp-mm 0 --seed 23"
    "warped 0.4 mm|--noise-mm 0.02 --tilt-deg 0.5 --warp-mm 0.4"
    "3 deg tilt, 1% outliers|--noise-mm 0.02 --tilt-deg 3 --warp-mm 0 --outlier 0.01"
    "400 points a profile|--noise-mm 0.02 --tilt-deg 0.5 --warp-mm 0 --points-per-profile 400"
    "sensors at 30 deg|--noise-mm 0.02 --tilt-deg 0.5 --warp-mm 0 --sensor-tilt-deg 30"
  )
  truth="--flange-width-mm 120.5 --flange-thickness-mm 12.2 --web-height-mm 80.4 --web-thickness-mm 10.3 --weld-leg-mm 6.3"
  echo "| case | web height | web thickness | flange width | flange thickness (lower bound) | legs (worst of 4) | perpendicularity | deviation rms (within 1 mm) | beyond 1 mm | seconds |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  for c in "${cases[@]}"; do
    name=${c%%|*}; opts=${c#*|}
    # shellcheck disable=SC2086
    $bin sim "$tmp/plate.ply" --length-mm 200 --step-mm 0.5 --standoff-mm 300 $truth $opts >/dev/null 2>&1
    $bin inspect "$tmp/plate.ply" --nominal tprofile:flange_width=120 --out "$tmp/dev.ply" --report "$tmp/report.json" --quiet
    python3 - "$name" "$tmp/report.json" <<'PY'
import json, sys
name, rep = sys.argv[1], json.load(open(sys.argv[2]))
truth = {"web_height": 80.4, "web_thickness": 10.3, "flange_width": 120.5, "flange_thickness": 12.2}
d = {x["name"]: x for x in rep["dimensions_mm"]}
def err(n, t):
    m = d[n]["measured"]
    return "n/a" if m is None else f"{m - t:+.3f}"
legs = [d[n]["measured"] for n in d if n.startswith("weld_leg")]
legs = "n/a" if None in legs else f"{max(legs, key=lambda v: abs(v - 6.3)) - 6.3:+.3f}"
perp = [d[n]["measured"] for n in d if n.startswith("web_perp")]
perp = "n/a" if None in perp else f"{max(perp, key=abs):+.4f}"
print(f"| {name} | {err('web_height', 80.4)} | {err('web_thickness', 10.3)} | {err('flange_width', 120.5)} | "
      f"{err('flange_thickness', 12.2)} | {legs} | {perp} | {rep['deviation_mm']['rms_within_1']:.3f} | {rep['deviation_mm']['beyond_1'] / rep['points_inspected']:.2%} | {rep['seconds']:.1f} |")
PY
  done
fi

if [[ " $parts " == *" table4 "* ]]; then
  echo; echo "## 5. paper 003's Table 4: 17,617 -> 3,359 points (80.9%) with a 1.3 mm grid; here a plate crop of about as many points 0.57 mm apart"; echo
  $bin sim "$tmp/t4.ply" --length-mm 22.8 --step-mm 0.57 --points-per-profile 220 --outlier 0 --dropout 0 >/dev/null 2>&1
  echo "| grid | points in | points out | reduction |"
  echo "|---|---:|---:|---:|"
  for g in 1.3 1.3:nearest; do
    $bin filter "$tmp/t4.ply" "$tmp/t4_out.ply" --voxel "$g" --stats |
      python3 -c "import json, sys; d = json.load(sys.stdin); print(f\"| $g | {d['points_in']:,} | {d['points_out']:,} | {1 - d['points_out'] / d['points_in']:.1%} |\")"
  done
fi
