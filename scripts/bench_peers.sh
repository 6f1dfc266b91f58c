#!/usr/bin/env bash
# seamstream against PCL 1.13 (VoxelGrid at the same keep rate, UniformSampling, NormalEstimation
# k = 20) on the same clouds in the same process, one thread, the computation alone; and the cell
# window's floor: the same window with random sampling (no fit, no sub-cubes) against VoxelGrid.
# On clouds of two sensors also the two-thread SplitSimplifier (two lanes by sensor, this thread pushing
# and merging and stepping whichever lane is free when a push finds its input full, a second thread
# stepping whichever lane is free; wall clock, best of 3) with its ratio to
# one thread, and the one thread's CPU time over the busier thread's busy CPU time (its CPU less its
# yields: what two free cores would give, where the wall clock waits for a loaded machine's scheduler).
# After each cloud's JSON line a '#' line: the 1-minute load average before it and the figures.
# Installs libpcl-dev if it is missing (scripts/setup.sh --pcl; a benchmark dependency only, never of lib/).
#   bash scripts/bench_peers.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --pcl >&2
cmake -S . -B build-peers -DCMAKE_BUILD_TYPE=Release -DSEAMSTREAM_PEERS=ON -DSEAMSTREAM_TESTS=ON >/dev/null
cmake --build build-peers -j"$(nproc)" --target seamstream_peers >&2
p=build-peers/bin/seamstream_peers
rep=3; [ "${1:-}" = "--quick" ] && rep=1
# One cloud: its JSON line, then a summary line with the load average it ran under.
peer() {
  local l0 j
  l0=$(cut -d' ' -f1 /proc/loadavg)
  j=$($p "$@")
  echo "$j"
  python3 -c '
import json, sys
j = json.loads(sys.argv[1]); t1 = j["seamstream"]
s = "# load %s: %s, %d points: 1 thread %.1f Mpts/s" % (sys.argv[2], j["cloud"], j["points"], t1["mpts_per_s"])
for k, name in (("seamstream_threads2", "2 threads"), ("seamstream_threads2_borrowed", "2 threads borrowed")):
    if k in j:
        s += "; %s %.1f Mpts/s (%.2fx 1 thread; busier thread CPU %.2fx)" % (name, j[k]["mpts_per_s"], j[k]["ratio_to_1thread"], j[k]["cpu_ratio_to_1thread"])
if "pcl_voxel_grid" in j:
    s += "; VoxelGrid %.2fx" % j["pcl_voxel_grid"]["ratio"]
    s += "".join(" (2 threads %.2fx)" % j[k]["voxel_grid_ratio"] for k in ("seamstream_threads2",) if k in j)
print(s)' "$j" "$l0"
}
# The simulator's default scan; a scan of 0.25 mm line spacing on other seeds (not tuned on);
# one sensor; and the real stereo scan in tests/data.
peer --sim --repeat $rep
peer --sim points=520 step=0.25 seed=1234 --repeat $rep
peer --sim points=520 step=0.25 seed=4321 sensors=1 noise=0.04 warp=3 --repeat $rep
peer tests/data/table_scene_mug_stereo_textured.pcd --units m --repeat $rep
