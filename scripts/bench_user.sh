#!/usr/bin/env bash
# Issue #38, section 1: seamstream's throughput against PCL 1.13's VoxelGrid as a user measures it, each
# in its own process. Per scan of scripts/tprofile_scans.sh (gen_tprofile, the wider range; the scans of
# scripts/bench_holes.sh):
#  - `seamstream simplify SCAN OUT --stats --target-keep KEEP` REPEAT times, `--threads 2` as well on the
#    two-sensor scans (the runs alternate 1, 2, 1, 2, ...): the median of --stats' mpts_per_s (points in
#    over `seconds`, the pipeline's wall clock with file I/O excluded; docs/cli.md);
#  - `seamstream_hole_bench --time SCAN KEPT REPEAT` (tests/peers/hole_bench.cpp): VoxelGrid's leaf searched
#    to the count the one-thread run kept (as bench_holes.sh does), then the median wall clock of REPEAT
#    runs of the filter alone (file I/O and the search excluded).
# Beside each wall-clock figure, one thread's and VoxelGrid's rate in CPU time (a loaded VM's scheduler
# stretches the wall clock, not the CPU time). One line a scan with the 1-minute load average around it, then the worst ratios against the issue's
# targets (>= 4x VoxelGrid; >= 1.7x the one-thread throughput with --threads 2 on two-sensor scans).
# The two-thread figures need two free cores: on a shared VM they are understated (see the load column).
#   bash scripts/bench_user.sh [--quick] [--keep 0.15] [--length 200] [--repeat 3] [--build build] [--only NAME]
# --quick: three scans (one one-sensor, two two-sensor), 100 mm long, REPEAT 3.
# Needs PCL (bash scripts/setup.sh --pcl); builds gen_tprofile, seamstream and seamstream_hole_bench.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build keep=0.15 length=200 repeat=3 quick=0 only=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 length=100 ;;
    --keep) keep="$2"; shift ;;
    --length) length="$2"; shift ;;
    --repeat) repeat="$2"; shift ;;
    --build) build="$2"; shift ;;
    --only) only="$2"; shift ;;
    *) echo "bench_user.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
cmake --build "$build" -j"$(nproc)" --target gen_tprofile seamstream seamstream_hole_bench >/dev/null
gen=$build/bin/gen_tprofile bin=$build/bin/seamstream hb=$build/bin/seamstream_hole_bench
for x in "$gen" "$bin" "$hb"; do
  [ -x "$x" ] || { echo "build $(basename "$x") first (cmake --build $build --target $(basename "$x"); the hole bench needs PCL)" >&2; exit 2; }
done
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
# shellcheck source=scripts/tprofile_scans.sh
source scripts/tprofile_scans.sh
if [ "$quick" = 1 ]; then scans=("${scans[0]}" "${scans[1]}" "${scans[4]}"); fi

lt() { python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)' "$1" "$2"; }
load() { cut -d' ' -f1 /proc/loadavg; }
# The median of the numbers on stdin.
median() { python3 -c 'import sys; v=sorted(float(x) for x in sys.stdin.read().split()); print(v[len(v)//2])'; }
# One `simplify --stats` run: "mpts_per_s points_in points_out cpu_mpts_per_s" (the last: points in over
# stage_cpu_seconds, the CPU time of the stage's work, which a loaded machine's scheduler does not stretch).
simplify() {
  "$bin" simplify "$1" "$dir/out.ply" --stats --target-keep "$keep" --threads "$2" --quiet 2>"$dir/err" >"$dir/stats.json" \
    || { cat "$dir/err" >&2; exit 1; }
  python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(j["mpts_per_s"], j["points_in"], j["points_out"], j["points_in"] / j["stage_cpu_seconds"] / 1e6)' "$dir/stats.json"
}

echo "# seamstream simplify --stats --target-keep $keep (median of $repeat, mpts_per_s) against PCL VoxelGrid at equal keep in its own"
echo "# process (median of $repeat, the filter alone); $length mm scans; $(date -u '+%Y-%m-%d %H:%M UTC'); $(nproc) CPUs; $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
printf "%-26s %9s %8s %8s %8s %6s %8s %7s %7s %7s %7s %7s %5s\n" scan points kept ss_1thr ss_2thr 2/1 vg ss1/vg ss2/vg cpu_ss1 cpu_vg cpu1/vg load
worst1=1e9 worst2=1e9 worst21=1e9 worstc=1e9 w1="" w2="" w21="" wc=""
for s in "${scans[@]}"; do
  IFS='|' read -r name _sag opts <<<"$s"
  [ -z "$only" ] || [ "$only" = "$name" ] || continue
  # shellcheck disable=SC2086
  "$gen" --out "$dir/$name.ply" --length "$length" $opts >/dev/null 2>&1
  two=0; case " $opts " in *" --sensors 2 "*) two=1 ;; esac
  l0=$(load)
  : >"$dir/m1"; : >"$dir/m2"; : >"$dir/c1"
  for ((r = 0; r < repeat; ++r)); do
    read -r m pts kept1 c < <(simplify "$dir/$name.ply" 1)
    echo "$m" >>"$dir/m1"
    echo "$c" >>"$dir/c1"
    if [ "$two" = 1 ]; then read -r m _ _ < <(simplify "$dir/$name.ply" 2); echo "$m" >>"$dir/m2"; fi
  done
  s1=$(median <"$dir/m1") c1=$(median <"$dir/c1")
  j=$("$hb" --time "$dir/$name.ply" "$kept1" "$repeat")
  read -r vg vgc < <(python3 -c 'import json,sys; j=json.loads(sys.argv[1]); print(j["mpts_per_s"], j["cpu_mpts_per_s"])' "$j")
  l1=$(load)
  if [ "$two" = 1 ]; then
    s2=$(median <"$dir/m2")
    read -r r21 r2 < <(python3 -c "print('%.2f %.2f' % ($s2/$s1, $s2/$vg))")
  else
    s2=- r21=- r2=-
  fi
  r1=$(python3 -c "print('%.2f' % ($s1/$vg))") rc1=$(python3 -c "print('%.2f' % ($c1/$vgc))")
  printf "%-26s %9s %8s %8.1f %8s %6s %8.1f %7s %7s %7.1f %7.1f %7s %5s\n" "$name" "$pts" "$kept1" "$s1" \
    "$([ "$two" = 1 ] && printf '%.1f' "$s2" || echo -)" "$r21" "$vg" "$r1" "$r2" "$c1" "$vgc" "$rc1" "$(python3 -c "print('%.1f' % max($l0, $l1))")"
  if lt "$r1" "$worst1"; then worst1=$r1 w1=$name; fi
  if lt "$rc1" "$worstc"; then worstc=$rc1 wc=$name; fi
  if [ "$two" = 1 ] && lt "$r2" "$worst2"; then worst2=$r2 w2=$name; fi
  if [ "$two" = 1 ] && lt "$r21" "$worst21"; then worst21=$r21 w21=$name; fi
  rm -f "$dir/$name.ply"
done
met() { python3 -c "import sys; print('met' if float(sys.argv[1]) >= float(sys.argv[2]) else 'NOT met')" "$1" "$2"; }
echo "# worst, 1 thread against VoxelGrid: ${worst1}x ($w1; target 4x: $(met "$worst1" 4))"
echo "# worst, 1 thread against VoxelGrid in CPU time (cpu_ss1: points over the stage's CPU seconds; cpu_vg: over the filter's): ${worstc}x ($wc)"
[ -z "$w2" ] || echo "# worst, --threads 2 against VoxelGrid: ${worst2}x ($w2; target 4x: $(met "$worst2" 4))"
[ -z "$w21" ] || echo "# worst, --threads 2 against 1 thread: ${worst21}x ($w21; target 1.7x: $(met "$worst21" 1.7))"
