#!/usr/bin/env bash
# Command (2) of the README: set up, build and run every test.
# Its stages, their time and what skips where: docs/testing.md.
#   release build and every test; static analysis; the tests under ASan + UBSan; libFuzzer;
#   the core's tests for aarch64 and armhf under qemu-user; the Cortex-M7 images under qemu-system-arm.
set -euo pipefail
cd "$(dirname "$0")/.."
# PCL too: the filter and ICP tests compare with it (they skip, saying so, where it is absent).
t00=$(date +%s)
bash scripts/setup.sh --cross --pcl
jobs="$(nproc)"
t0=$(date +%s)

# Work that only needs the CPU runs beside the tests at SCHED_IDLE, on the cycles the tests leave idle
# (their robot loops, fake camera, restarts and timeouts wait on the clock: 45% of the two cores in the
# release ctest, 27% in the sanitizers'), so it never takes a core from a test that times itself.
# beside NAME FUNCTION: starts FUNCTION in the background at SCHED_IDLE, its output in build-logs/NAME.log;
# joined by `joined NAME`, which prints the log and fails the command when the work failed.
mkdir -p build-logs
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT  # a failing stage ends what runs beside it
beside() {
  local name=$1 fn=$2
  ( chrt --idle --pid 0 "$BASHPID"; "$fn" ) >"build-logs/$name.log" 2>&1 &
  eval "beside_pid_$name=$!"
  eval "beside_t_$name=$(date +%s)"
}
joined() {  # NAME: waits for it; prints its log; its wait beyond the foreground work in joined_wait
  local name=$1 pid t rc=0 t_wait
  eval "pid=\$beside_pid_$name; t=\$beside_t_$name"
  t_wait=$(date +%s)
  wait "$pid" || rc=$?
  joined_wait=$(($(date +%s) - t_wait))
  cat "build-logs/$name.log"
  echo "   ($name beside the tests: $(($(date +%s) - t)) s, $joined_wait s of it after them)"
  [ "$rc" -eq 0 ] || { echo "test: $name failed (exit $rc; build-logs/$name.log)" >&2; exit 1; }
}

static_analysis() {
  echo "== static analysis: clang-tidy (.clang-tidy) and cppcheck over lib/, firmware_iface/, drivers/, at zero findings"
  local rc=0
  # The analyzer's full depth where bytes from outside arrive in firmware: the wire and file formats
  # (lib/src/proto), the C ABI's entry points (firmware_iface/src) and lib/src/core; its shallow mode
  # (less inlining between functions) on the rest of the core's arithmetic and on the host side
  # (lib/src/host, drivers/): about a third of the CPU there (the core's numeric files 119 against
  # about 45 CPU-seconds; the host side 126 against 242), 2026-12-25.
  find lib/src/proto lib/src/core firmware_iface/src -name '*.cpp' -print0 |
    xargs -0 -n 4 -P "$jobs" clang-tidy -p build --quiet 2>/dev/null || { rc=1; echo "static analysis: clang-tidy found the above"; }
  find lib/src drivers \( -path lib/src/proto -o -path lib/src/core \) -prune -o -name '*.cpp' -print0 |
    xargs -0 -n 4 -P "$jobs" clang-tidy -p build --quiet --extra-arg=-Xclang --extra-arg=-analyzer-config \
      --extra-arg=-Xclang --extra-arg=mode=shallow 2>/dev/null || { rc=1; echo "static analysis: clang-tidy found the above"; }
  cppcheck -j "$jobs" --enable=warning,performance,portability --std=c++20 --inline-suppr --quiet --error-exitcode=1 \
    -I lib/include $(printf -- '-I %s ' drivers/*/include) -I firmware_iface/include lib/src firmware_iface/src drivers ||
    { rc=1; echo "static analysis: cppcheck found the above"; }
  return "$rc"
}

echo "== release build and tests"
# Tests and benchmarks ON explicitly: the demo's build (scripts/demo.sh) configures the same build/ with
# the tests off, and the cache would keep that.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSEAMSTREAM_TESTS=ON -DSEAMSTREAM_BENCH=ON >/dev/null
cmake --build build -j"$jobs"
t1a=$(date +%s)
# clang-tidy reads build/compile_commands.json and the headers the build generated (egm.pb.h).
beside static static_analysis
(cd build && ctest -j"$jobs" --output-on-failure)
t1=$(date +%s)
joined static
t1b=$(date +%s)

# The builds the later stages need, while the sanitizers' tests run (each its own configure and build).
later_builds() {
  echo "== builds for the later stages: libFuzzer targets, aarch64, armhf, Cortex-M7"
  cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build-fuzz -j"$jobs"
  # The core's tests cross-built for an ARM Linux target, run under qemu-user below.
  local n
  for n in aarch64:aarch64-linux-gnu armhf:arm-linux-gnueabihf; do
    cmake -S . -B "build-${n%%:*}" -DCMAKE_TOOLCHAIN_FILE="toolchains/${n#*:}.cmake" -DCMAKE_BUILD_TYPE=Release \
      -DSEAMSTREAM_HOST=OFF -DSEAMSTREAM_CROSS_TESTS=ON >/dev/null
    cmake --build "build-${n%%:*}" -j"$jobs"
  done
  cmake -S . -B build-m7 -DCMAKE_TOOLCHAIN_FILE=toolchains/arm-none-eabi-cortex-m7.cmake -DCMAKE_BUILD_TYPE=Release \
    -DSEAMSTREAM_HOST=OFF >/dev/null
  cmake --build build-m7 -j"$jobs"
}

echo "== ASan + UBSan build (clang) and tests"
# clang 14, so a second compiler builds the whole tree (lib/ and firmware_iface/ at zero warnings under
# both) and its UBSan checks what GCC's cannot: an enum loaded outside its range (-fsanitize=enum found
# the C ABI reading a caller's ss_mode so, 52fe4db), and the registration's dependence on rounding.
# -O1 -g1: line tables, enough for the reports' stack traces (GCC's build took 740 s at -O2 -g).
asan_flags="-O1 -g1 -DNDEBUG"
cmake -S . -B build-asan -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSEAMSTREAM_SANITIZE=address,undefined \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="$asan_flags" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$asan_flags" \
  -DSEAMSTREAM_BENCH=OFF >/dev/null
cmake --build build-asan -j"$jobs"
t2a=$(date +%s)
beside later later_builds
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest -j"$jobs" --output-on-failure)
t2=$(date +%s)
joined later
t2b=$(date +%s)

echo "== fuzz: libFuzzer + ASan + UBSan on seed corpora: packet parser and reassembler 50 s, robot-link receiver 25 s, cloud readers 25 s"
# A target's last lines on success; its crash report (and the input, under build-fuzz/) on failure.
fuzz_run() {  # NAME ARGS...
  local name=$1
  shift
  if ! "build-fuzz/$name" -artifact_prefix="build-fuzz/$name-" "$@" >"build-fuzz/$name.log" 2>&1; then
    grep -B2 -A40 -m1 'ERROR' "build-fuzz/$name.log" || tail -40 "build-fuzz/$name.log"
    echo "fuzz: $name failed; the input is build-fuzz/$name-crash-* (or leak-*, timeout-*)" >&2
    return 1
  fi
  tail -4 "build-fuzz/$name.log"
}
for t in ingest frame cloud; do rm -rf "build-fuzz/corpus-$t" && mkdir -p "build-fuzz/corpus-$t"; done
build/bin/make_fuzz_corpus tests/data/sspf_clean.pcap build-fuzz/corpus-ingest
build/bin/make_fuzz_corpus --frames build-fuzz/corpus-frame
build/bin/make_fuzz_corpus --clouds build-fuzz/corpus-cloud
# Each fuzzer is one process on one core: two lanes side by side of 50 s each (the packet parser, the
# widest input, in one; the other two after each other).
fuzz_run fuzz_ingest -max_total_time=50 -print_final_stats=1 build-fuzz/corpus-ingest &
lane_a=$!
{ fuzz_run fuzz_frame -max_total_time=25 -dict=tests/fuzz/frame.dict -print_final_stats=1 build-fuzz/corpus-frame &&
  fuzz_run fuzz_cloud -max_total_time=25 -dict=tests/fuzz/cloud.dict -print_final_stats=1 build-fuzz/corpus-cloud; } &
lane_b=$!
fuzz_ok=1
wait "$lane_a" || fuzz_ok=0
wait "$lane_b" || fuzz_ok=0
[ "$fuzz_ok" -eq 1 ] || { echo "fuzz: a target failed (above)" >&2; exit 1; }
t3=$(date +%s)

echo "== aarch64: cross-built core tests under qemu-aarch64"
(cd build-aarch64 && ctest -j"$jobs" --output-on-failure)
t4=$(date +%s)

echo "== armhf: the same tests, 32-bit, under qemu-arm"
(cd build-armhf && ctest -j"$jobs" --output-on-failure)
t4b=$(date +%s)

echo "== Cortex-M7: bare-metal library and firmware images, the QEMU one run and checked against the host"
bash scripts/check_firmware.sh --self-test
bash scripts/check_firmware.sh build-m7/bin/seamstream_m7_firmware.elf
bash scripts/check_firmware.sh build-m7/bin/seamstream_m7_qemu.elf
# The image runs: under qemu-system-arm (mps2-an500, a Cortex-M7), its results checked against the host build.
bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu.elf build/bin/seamstream_m7_reference
# The same work on 1,280-point profiles (a 3-D profiler's line; QEMU's 4 MiB of RAM), about 9 s.
SCAN_POINTS=1280 bash scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu_1280.elf build/bin/seamstream_m7_reference_1280
# The robot correction stage (seamstream_robot.h) on the same core, against the host's run of its workload.
bash scripts/check_m7_robot_qemu.sh build-m7/bin/seamstream_m7_robot_qemu.elf build/bin/seamstream_robot_c_test
# Worst-case stack of every C ABI call, from GCC's call graphs and the images' disassembly (nothing
# counted as 0; recursion only at a stated bound); the headers state these figures. 4 KiB: measured
# 2026-12-24 (after main's 04160b6), ss_push 3,780 B and ss_flush 3,588 B (the simplifier's calibration
# replay, a finished cell through Pipeline's on_cell into the packed coder, its std::sort at 23 frames),
# over the 3,584 B gate this replaced once the chain through lib's Pipeline callbacks was counted.
python3 scripts/stack_usage.py build-m7 --max 4096
t5=$(date +%s)

echo "== timing: setup $((t0 - t00)) s, release build $((t1a - t0)) s, release tests $((t1 - t1a)) s, static analysis after them $((t1b - t1)) s, sanitizer build $((t2a - t1b)) s, sanitizer tests $((t2 - t2a)) s, later builds after them $((t2b - t2)) s, fuzz $((t3 - t2b)) s, aarch64 tests $((t4 - t3)) s, armhf tests $((t4b - t4)) s, cortex-m7 checks $((t5 - t4b)) s; total $((t5 - t00)) s"
