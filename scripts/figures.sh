#!/usr/bin/env bash
# Regenerates every figure of docs/performance.md (and the README's headline table), each into
# build/figures/NAME.txt with its command line, the machine and the date (and prints them).
#   bash scripts/figures.sh            everything (about 25 minutes on the 2-core machine)
#   bash scripts/figures.sh --quick    the same without the loopback ingest runs and the 3-minute soak
#   bash scripts/figures.sh NAME...    only these (table2 range bench callgrind memory bytes link
#                                      latency replay ingest soak line usb size stack m7 mug peers picture seam
#                                      filters register feature)
# Needs the Release build in build/ (bash scripts/test.sh, or cmake -S . -B build && cmake --build build),
# build-m7/ for the Cortex-M7 figures, and installs PCL for the peer figures (scripts/bench_peers.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/figures
mkdir -p "$out"
bin=build/bin/seamstream
quick=0
names=()
for a in "$@"; do
  if [ "$a" = "--quick" ]; then quick=1; else names+=("$a"); fi
done
[ ${#names[@]} -eq 0 ] && names=(table2 range bench callgrind memory bytes link latency replay ingest soak line usb size stack m7 mug peers picture seam filters register feature)
cmake --build build -j"$(nproc)" --target seamstream seamstream_bench seamstream_usb_bench seamstream_tests seamstream_cli_test seamstream_m7_reference >/dev/null
source scripts/listen.sh

fig() {  # NAME: runs figure_NAME, tees it into build/figures/NAME.txt with the command line
  local n=$1
  echo "== $n ($(date -u +%H:%M:%S))" >&2
  { echo "# $(uname -m) $(nproc) cores, $(date -u +%Y-%m-%d)"; "figure_$n"; } 2>&1 | tee "$out/$n.txt"
}

figure_table2() { echo "\$ $bin table2 --error"; $bin table2 --error 2>/dev/null; }
# The Table 2 ratio and error bounds over the simulator's range (the test prints one line a scan).
figure_range() {
  echo "\$ build/bin/seamstream_tests --gtest_filter='SimulatorRange*'"
  build/bin/seamstream_tests --gtest_filter='SimulatorRange*' | grep -E '^\[[a-z]'
}
figure_bench() {
  echo "\$ build/bin/seamstream_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  build/bin/seamstream_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 | grep -E 'median|Benchmark'
}
# The seam against the simulator's truth over its range, raw and from the cloud kept at 15%, and
# what a profile costs.
figure_seam() {
  echo "\$ build/bin/seamstream_tests --gtest_filter='SeamSimulator*'"
  build/bin/seamstream_tests --gtest_filter='SeamSimulator*' | grep -E '^\[[a-z]'
  echo "\$ build/bin/seamstream_bench --benchmark_filter=Seam --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  build/bin/seamstream_bench --benchmark_filter=Seam --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 | grep -E 'median'
}
figure_callgrind() {
  for t in 0 0.15; do
    echo "\$ valgrind --tool=callgrind --toggle-collect='seamstream::Simplifier::push*' --toggle-collect='seamstream::Simplifier::flush*' $bin bench-memory --scale 0.3 --target-keep $t"
    valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='seamstream::Simplifier::push*' \
      --toggle-collect='seamstream::Simplifier::flush*' $bin bench-memory --scale 0.3 --target-keep $t 2>&1 |
      python3 -c "
import re, sys, json
t = sys.stdin.read()
ir = int(re.search(r'Collected : (\d+)', t).group(1)); pts = json.loads(re.search(r'\{.*\}', t).group(0))['points_in']
print('instructions %d, points %d, per point %.1f' % (ir, pts, ir / pts))"
  done
}
figure_memory() { for s in 1 10; do echo "\$ $bin bench-memory --scale $s"; $bin bench-memory --scale $s; done; }
figure_bytes() { echo "\$ bash scripts/bench_bytes.sh"; bash scripts/bench_bytes.sh; }
figure_link() {
  for args in "" "--budget-bps 500000 --link can --profile-rate 1000" "--budget-bps 500000 --link can --profile-rate 250" \
              "--budget-bps 5000000 --link canfd --profile-rate 1000"; do
    echo "\$ $bin bench-link $args"; $bin bench-link $args
  done
}
# A recording of the default scan, made over loopback (the replay and latency figures use it).
record_scan() {
  [ -s build/figures/scan.pcap ] && return
  start_listener build/figures/record.err $bin record --source udp://127.0.0.1:47400 --out build/figures/scan.pcap --idle-ms 3000
  $bin sim --udp 127.0.0.1:47400 --rate 3000 2>/dev/null
  wait "$listener"
}
figure_replay() {
  record_scan
  echo "\$ $bin run --source pcap:build/figures/scan.pcap --speed 0 --target-keep 0.15 --stats"
  $bin run --source pcap:build/figures/scan.pcap --speed 0 --target-keep 0.15 --stats |
    python3 -c "import json,sys; d=json.load(sys.stdin); print('profiles/s', d['pcap']['profiles_per_s'], 'points', d['points_in'], 'balanced', d['balanced'])"
}
figure_latency() {
  record_scan
  start_listener build/figures/receive.err $bin receive --source udp://127.0.0.1:47700 --insecure --idle-ms 3000
  local rx=$listener
  echo "\$ $bin run --source pcap:build/figures/scan.pcap --speed 1 --target-keep 0.15 --insecure --sink udp://127.0.0.1:47700 --stats"
  $bin run --source pcap:build/figures/scan.pcap --speed 1 --target-keep 0.15 --insecure --sink udp://127.0.0.1:47700 --stats 2>/dev/null |
    python3 -c "import json,sys; d=json.load(sys.stdin)['sink']; print('latency us', d['latency_us'], 'frames', d['frames'], 'dropped', d['dropped'])"
  wait $rx || true
}
figure_ingest() {
  [ $quick -eq 1 ] && { echo "(skipped: --quick)"; return; }
  # bench_udp.sh exits 1 when a run lost anything: the figure is its line, not the exit code.
  for r in 6000 8000 10000; do echo "\$ bash scripts/bench_udp.sh $r 60 1280"; bash scripts/bench_udp.sh $r 60 1280 || true; done
  echo "\$ bash scripts/bench_udp.sh --seam --threads 2 1500 60 1280"; bash scripts/bench_udp.sh --seam --threads 2 1500 60 1280 || true
}
figure_soak() {
  [ $quick -eq 1 ] && { echo "(skipped: --quick)"; return; }
  echo "\$ bash scripts/bench_soak.sh 3 1000"; bash scripts/bench_soak.sh 3 1000 2>/dev/null
}
figure_m7() {
  [ -f build-m7/bin/seamstream_m7_qemu.elf ] || { echo "(no build-m7: run bash scripts/test.sh first)"; return; }
  echo "\$ bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu.elf build/bin/seamstream_m7_reference"
  bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu.elf build/bin/seamstream_m7_reference
  # The same work on 1,280-point profiles (the same scan, 3.2x the points a line; QEMU's 4 MiB of RAM).
  cmake --build build --target seamstream_m7_reference_1280 >/dev/null || return 1
  cmake --build build-m7 --target seamstream_m7_qemu_1280 >/dev/null || return 1
  echo "\$ SCAN_POINTS=1280 bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu_1280.elf build/bin/seamstream_m7_reference_1280"
  SCAN_POINTS=1280 bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu_1280.elf build/bin/seamstream_m7_reference_1280
}
figure_line() {
  echo "\$ build/bin/seamstream bench-line"; $bin bench-line
  echo "\$ build/bin/seamstream_bench --benchmark_filter=LaserLine --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  build/bin/seamstream_bench --benchmark_filter=LaserLine --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 |
    grep -E 'median|Benchmark'
  echo "\$ build/bin/seamstream_cli_test --gtest_filter='*CameraFrames*' (profile error against the simulator's truth)"
  build/bin/seamstream_cli_test --gtest_filter='*CameraFrames*' | grep -E 'profile error|FAILED'
  local fr=build/figures/frames_1280x256
  echo "\$ build/bin/seamstream sim --frames $fr --frame-width 1280 --frame-height 256 --length-mm 150"
  rm -rf "$fr" && $bin sim --frames "$fr" --frame-width 1280 --frame-height 256 --length-mm 150 2>&1 | tail -1
  echo "\$ SEAMSTREAM_BENCH_FRAMES=$fr build/bin/seamstream_bench --benchmark_filter=Frames --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  SEAMSTREAM_BENCH_FRAMES=$fr build/bin/seamstream_bench --benchmark_filter=Frames --benchmark_repetitions=3 \
    --benchmark_report_aggregates_only=true 2>&1 | grep -E 'median|Benchmark'
}
figure_usb() {
  echo "\$ build/bin/seamstream_usb_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true"
  build/bin/seamstream_usb_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 | grep -E 'median|Benchmark'
}
figure_size() {
  echo "\$ size -t build/lib/libseamstream_core.a build/firmware_iface/libseamstream_c.a (x86-64)"
  size -t build/lib/libseamstream_core.a | tail -1
  size -t build/firmware_iface/libseamstream_c.a | tail -1
  for d in build-aarch64 build-armhf build-m7; do
    [ -d $d ] || continue
    local sz=size; [ $d = build-aarch64 ] && sz=aarch64-linux-gnu-size; [ $d = build-armhf ] && sz=arm-linux-gnueabihf-size
    [ $d = build-m7 ] && sz=arm-none-eabi-size
    echo "$d: core $($sz -t $d/lib/libseamstream_core.a | tail -1 | awk '{print $1}') B text, C ABI $($sz -t $d/firmware_iface/libseamstream_c.a | tail -1 | awk '{print $1}') B text"
  done
  [ -f build-m7/bin/seamstream_m7_firmware.elf ] && bash scripts/check_firmware.sh build-m7/bin/seamstream_m7_firmware.elf
}
figure_stack() {
  [ -d build-m7 ] || { echo "(no build-m7: run bash scripts/test.sh first)"; return; }
  echo "\$ python3 scripts/stack_usage.py build-m7"; python3 scripts/stack_usage.py build-m7
}
figure_mug() {
  echo "\$ $bin simplify tests/data/table_scene_mug_stereo_textured.pcd out.pcd --units m --stats"
  $bin simplify tests/data/table_scene_mug_stereo_textured.pcd "$out/mug.pcd" --units m --stats --quiet |
    python3 -c "import json,sys; d=json.load(sys.stdin); print({k: d[k] for k in ['points_in','points_out','kept_flat','kept_steep','represented','rejected','balanced','cell_mm','travel_axis','travel_axis_source']})"
}
figure_peers() { echo "\$ bash scripts/bench_peers.sh"; bash scripts/bench_peers.sh 2>/dev/null | grep -v Leaf; }
figure_filters() { echo "\$ bash scripts/bench_filters.sh"; bash scripts/bench_filters.sh 2>/dev/null; }
figure_register() { echo "\$ bash scripts/bench_register.sh"; bash scripts/bench_register.sh 2>/dev/null; }
figure_feature() { echo "\$ bash scripts/bench_feature.sh"; bash scripts/bench_feature.sh 2>/dev/null; }
figure_picture() { echo "\$ $bin demo --picture docs/demo.png --no-error"; $bin demo --picture docs/demo.png --no-error | tail -3; }

for n in "${names[@]}"; do fig "$n"; done
echo "figures: $out/" >&2
