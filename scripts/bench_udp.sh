#!/usr/bin/env bash
# Loopback ingest benchmark: the scanner emulator sends two sensors' profiles at RATE travel steps
# a second for SECONDS; `seamstream run` receives, reassembles and simplifies them on the same
# machine (the two share its cores). Prints the receiver's counters.
#   scripts/bench_udp.sh RATE [SECONDS=60] [POINTS=1280] [PORT=47200]
set -euo pipefail
cd "$(dirname "$0")/.."
rate=${1:?rate}; seconds=${2:-60}; points=${3:-1280}; port=${4:-47200}
bin=build/bin/seamstream
# One pass of the default scan is 2001 steps; loop it for the duration.
loops=$(( (rate * seconds + 2000) / 2001 ))
out=$(mktemp)
source scripts/listen.sh
start_listener "$out.err" $bin run --source udp://127.0.0.1:$port --idle-ms 3000 --stats --target-keep 0.15 >"$out"
rx=$listener
$bin sim --udp 127.0.0.1:$port --rate "$rate" --points-per-profile "$points" --loops "$loops"
wait $rx
python3 - "$out" "$rate" "$points" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); dr = d["driver"]; u = d["udp"]
rate, pts = float(sys.argv[2]), int(sys.argv[3])
print(json.dumps({"rate_steps_per_s": rate, "points_per_profile": pts, "mpts_per_s_offered": 2 * rate * pts / 1e6,
                  "profiles_complete": dr["profiles_complete"], "lost": dr["lost"], "incomplete": dr["profiles_incomplete"],
                  "kernel_drops": u["kernel_drops"], "ring_full": u["ring_full"], "rcvbuf_granted": u["rcvbuf_granted"],
                  "receive_cpu_ms_per_mpt": u["receive_cpu_ns_per_mpt"] / 1e6, "core_mpts_per_s": d["mpts_per_s"],
                  "balanced": d["balanced"]}))
PY
rm -f "$out"
