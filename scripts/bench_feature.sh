#!/usr/bin/env bash
# Paper 002's figures for the feature mode (README "Feature mode (issue #14)"):
#   1. its Tables 1 and 2 as offline data allow: the npm bunny (1,839 points), PCL's bunny sample
#      (397 points, metres) at the paper's bunny rates, PCL's stereo mug scan (209,280 points, metres)
#      at its Mask A rates; five methods each, error = distance from every original point to the
#      nearest kept one (tests/bench/bench_feature.cpp);
#   2. the feature mode over the simulator's range against the bounding box and the octree mode
#      (the Table 2 range test prints one line a scan);
#   3. its throughput beside the octree mode's (Google Benchmark).
# Needs the Release build in build/.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --build build -j"$(nproc)" --target seamstream seamstream_bench seamstream_bench_feature seamstream_tests >/dev/null
echo "\$ build/bin/seamstream_bench_feature build/bin/seamstream tests/data/bunny_npm.ply tests/data/bun0.pcd:17.6,53,71.4:m tests/data/table_scene_mug_stereo_textured.pcd:35.9,79.8,89.9:m"
build/bin/seamstream_bench_feature build/bin/seamstream tests/data/bunny_npm.ply tests/data/bun0.pcd:17.6,53,71.4:m \
  tests/data/table_scene_mug_stereo_textured.pcd:35.9,79.8,89.9:m 2>/dev/null
echo "\$ build/bin/seamstream_tests --gtest_filter='SimulatorRange*' | grep feature:"
build/bin/seamstream_tests --gtest_filter='SimulatorRange*' | grep 'feature:'
echo "\$ build/bin/seamstream_bench --benchmark_filter='Octree_Target15|Feature' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
build/bin/seamstream_bench --benchmark_filter='Octree_Target15|Feature' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 |
  grep -E 'median|Benchmark'
