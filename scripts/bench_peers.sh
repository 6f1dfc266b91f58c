#!/usr/bin/env bash
# seamstream against PCL 1.13 (VoxelGrid at the same keep rate, UniformSampling, NormalEstimation
# k = 20) on the same clouds in the same process, one thread, the computation alone; and the cell
# window's floor: the same window with random sampling (no fit, no sub-cubes) against VoxelGrid.
# Installs libpcl-dev if it is missing (scripts/setup.sh --pcl; a benchmark dependency only, never of lib/).
#   bash scripts/bench_peers.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --pcl >&2
cmake -S . -B build-peers -DCMAKE_BUILD_TYPE=Release -DSEAMSTREAM_PEERS=ON -DSEAMSTREAM_TESTS=ON >/dev/null
cmake --build build-peers -j"$(nproc)" --target seamstream_peers >&2
p=build-peers/bin/seamstream_peers
rep=3; [ "${1:-}" = "--quick" ] && rep=1
# The simulator's default scan; a scan of 0.25 mm line spacing on other seeds (not tuned on);
# one sensor; and the real stereo scan in tests/data.
$p --sim --repeat $rep
$p --sim points=520 step=0.25 seed=1234 --repeat $rep
$p --sim points=520 step=0.25 seed=4321 sensors=1 noise=0.04 warp=3 --repeat $rep
$p tests/data/table_scene_mug_stereo_textured.pcd --units m --repeat $rep
