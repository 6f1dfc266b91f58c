#!/usr/bin/env bash
# Soak benchmark: the scanner emulator streams the default scan in a loop at a steady profile rate
# into a live `seamstream run` that sends its reduced cloud to a `seamstream receive`, for MINUTES.
# The run's resident memory is sampled every 5 s: a live run keeps fixed-size histograms and rings,
# so its RSS after the first 10 s and at the end must be the same (flat).
#   scripts/bench_soak.sh [MINUTES=3] [RATE=1000 steps/s] [PORT=47300]
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=${1:-3}; rate=${2:-1000}; port=${3:-47300}
bin=build/bin/seamstream
source scripts/listen.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
seconds=$((minutes * 60))
loops=$(( (rate * seconds + 2000) / 2001 ))
start_listener "$tmp/rx.err" $bin receive --source udp://127.0.0.1:$((port + 1)) --insecure --idle-ms 5000 --stats >"$tmp/rx.json"
rx=$listener
start_listener "$tmp/run.err" $bin run --source udp://127.0.0.1:$port --idle-ms 5000 --target-keep 0.15 --insecure \
  --sink udp://127.0.0.1:$((port + 1)) --stats >"$tmp/run.json"
run=$listener
$bin sim --udp 127.0.0.1:$port --rate "$rate" --loops "$loops" 2>"$tmp/sim.err" &
sim=$!
rss() { awk '/^VmRSS/ {print $2}' "/proc/$run/status" 2>/dev/null || echo 0; }
t0=$(date +%s)
samples=()
while kill -0 "$sim" 2>/dev/null; do
  sleep 5
  now=$(( $(date +%s) - t0 ))
  r=$(rss)
  samples+=("$now:$r")
  printf '\rsoak: %4d s of %d, run RSS %s KiB   ' "$now" "$seconds" "$r" >&2
done
echo >&2
hwm=$(awk '/^VmHWM/ {print $2}' "/proc/$run/status" 2>/dev/null || echo 0)
wait "$sim" || true
wait "$run" || true
wait "$rx" || true
python3 - "$tmp/run.json" "$tmp/rx.json" "$hwm" "${samples[@]}" <<'PY'
import json, sys
run = json.load(open(sys.argv[1])); rx = json.load(open(sys.argv[2])); hwm = int(sys.argv[3])
s = [tuple(int(v) for v in x.split(":")) for x in sys.argv[4:] if not x.endswith(":0")]
after = [r for t, r in s if t >= 10]
first, last = (after[0], after[-1]) if after else (0, 0)
print(json.dumps({"seconds": s[-1][0] if s else 0, "points_in": run["points_in"], "balanced": run["balanced"],
                  "frames_sent": run["sink"]["frames"], "frames_received": rx["accepted"],
                  "rss_kib_at_10s": first, "rss_kib_at_end": last, "rss_growth_kib": last - first,
                  "peak_rss_kib": hwm, "latency_us": run["sink"]["latency_us"]}))
PY
