#!/usr/bin/env bash
# The robot interface's answer time with the scan processed in the same process: `seamstream sim
# --udp` streams a T-joint scan at 2,000 profiles a second (one sensor, 400 points a profile) into
# `seamstream run --source udp:// --seam --robot rsi://`, and seamstream_rsi_sim (real-time priority,
# as a controller is) runs CYCLES 4 ms cycles against it while the scan goes on. Prints seamstream's
# robot counters (answer time from the receive timestamp to sendto: p50/p99/max) and the robot's.
#   scripts/bench_robot.sh [BUILD_DIR]         CYCLES=10000 by default; MODE=relative|absolute
# Exit 1 when the answer time misses p99 <= 1 ms, more than 1 answer in 1,000 was late, or one was missing.
set -euo pipefail
build=${1:-build}
cycles=${CYCLES:-10000}
mode=${MODE:-relative}
ss=$build/bin/seamstream
rsi=$build/bin/seamstream_rsi_sim
python3 -c 'import json' 2>/dev/null || { echo "bench_robot: needs python3 with its json module" >&2; exit 2; }
for b in "$ss" "$rsi"; do [ -x "$b" ] || { echo "bench_robot: $b missing (cmake --build $build --target seamstream seamstream_rsi_sim)" >&2; exit 2; }; done
t=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; [ -n "${KEEP:-}" ] || rm -rf "$t"' EXIT
# The robot covers 0.2 mm a cycle (50 mm/s); the scan runs at 0.025 mm a profile x 2,000 a second =
# 50 mm/s too, 100 mm ahead of the robot (started 2 s later), so seamstream extracts the seam all along.
len=$(awk -v c="$cycles" 'BEGIN { printf "%d", 0.2 * c + 150 }')
# A port free now (the kernel's choice), not a guess that may be another program's.
# The scan's source ends after idle_ms without a profile, counted from the start: the scanner emulator
# lays out the whole plate first (about 5-10 ms a millimetre on a loaded 2-core host).
idle_ms=$(( 20000 + len * 10 ))
# The files exist before the background commands start: their redirections are made in the forked
# child, which a loaded host may not have run yet when the loops below first read them (under set -e
# and pipefail a sed on a missing file ended the script, 2026-12-25).
: > "$t/run.err"
: > "$t/scan.err"
scan_port=$(python3 -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$ss" run --source "udp://127.0.0.1:$scan_port" --idle-ms "$idle_ms" --seam --robot "rsi://127.0.0.1:0?side=1&mode=$mode" \
  --robot-idle-ms 1000 --stats --quiet > "$t/run.json" 2> "$t/run.err" &
pids+=($!)
run_pid=$!
port=""
for _ in $(seq 100); do
  port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$t/run.err" | head -1)
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || { cat "$t/run.err" >&2; exit 2; }
# The scanner emulator starts once the scan's socket is bound (a datagram refused before that makes
# its socket report every later one refused too).
for _ in $(seq 100); do grep -q "receiving on udp://" "$t/run.err" && break; sleep 0.05; done
"$ss" sim --udp "127.0.0.1:$scan_port" --rate 2000 --sensors 1 --length-mm "$len" --step-mm 0.025 \
  --points-per-profile 400 --quiet > "$t/scan.out" 2> "$t/scan.err" &
pids+=($!)
# The simulator lays out the whole scan before its first profile (about 10 s for 2 m): the robot
# starts 2 s (100 mm) after the first seam vertex.
for _ in $(seq 1200); do grep -q "first seam vertex" "$t/run.err" && break; sleep 0.05; done
grep -q "first seam vertex" "$t/run.err" || { echo "bench_robot: no seam vertex from the scan" >&2; cat "$t/run.err" "$t/scan.err" >&2; exit 2; }
sleep 2
# The seam (side 1) lies near y = +5, z = 0 of the scan's frame (no --transform: base = scan).
chrt -f 10 "$rsi" --sensor "127.0.0.1:$port" --mode "$mode" --start 0,6.5,1 --dir 1,0,0 --speed 50 --cycles "$cycles" \
  --lag 2 > "$t/sim.json" 2> "$t/sim.err" || true
# The robot is done: the scan's source stops on SIGINT as on its idle time (which allows for the
# emulator's slow start), and seamstream writes its counters.
kill -INT "$run_pid" 2>/dev/null || true
wait "$run_pid" || true
echo "== files: $t"
echo "== $(date -u +%FT%TZ), $(nproc) CPUs, $(uname -r); $cycles RSI cycles (4 ms), scan at 2,000 profiles/s"
echo "== seamstream run --robot (robot counters):"
python3 - "$t/run.json" "$t/sim.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
s = json.load(open(sys.argv[2]))
rb = r["robot"]
print(json.dumps({k: rb[k] for k in ("cycles", "answers", "answer_us", "late", "malformed", "held", "tracking", "lag_cycles",
                                      "largest_correction_mm", "balanced")}, indent=None))
print("seam:", json.dumps({k: r["seam"][k] for k in ("profiles", "vertices", "extract_us_per_profile")}))
print("robot simulator: cycles %d, answers %d, late %d, stale %d, status %d" % (s["cycles"], s["answers"], s["late"], s["stale"], s["status"]))
a = rb["answer_us"]
# The scan must have been processed and the robot tracked it, or the figure is not the one asked for.
# seamstream's own clock decides late: at most 1 answer in 1,000 over the 4 ms cycle (a controller
# tolerates a late answer: KUKA's RSI stops after a configured number in a row). The maximum is
# printed, not bounded: on a VM that is not real-time a vCPU can stall for milliseconds (a fresh
# clone, 2026-12-24: one answer of 1,000 at 4.27 ms, p99 196 us). The simulator's count (its receive
# after its next cycle began) also holds the host's scheduling of the simulator itself: at most 2 in 1,000.
ok = (a["p99"] <= 1000 and rb["late"] * 1000 <= rb["cycles"] and s["late"] * 500 <= s["cycles"] and rb["answers"] == s["sent"]
      and r["seam"]["profiles"] > 0 and rb["tracking"] > 0.9 * rb["cycles"])
print("bench_robot: p99 %.0f us, max %.0f us: %s" % (a["p99"], a["max"], "ok" if ok else "MISSED"))
sys.exit(0 if ok else 1)
PY
