#!/usr/bin/env bash
# A digest of what `seamstream run` gives: the reduced cloud, the raw cloud, the seam CSV, the
# robot link's frames as a receiver decodes them, stderr, and --stats without its timings, for the
# shared captures (tests/data/*.pcap), a simulated scan replayed as a capture and as camera frames,
# and a file. For changes meant to keep the output: run it with the binary before and after, and
# diff the two lists.
#   bash scripts/run_digest.sh [BIN] > digest.txt     (BIN: build/bin/seamstream)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-build/bin/seamstream}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# --stats without what depends on the clock.
untimed() { python3 -c '
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not any(t in k for t in ("seconds", "_per_s", "_us", "latency", "cpu", "wall", "scan_id", "mpts", "per_profile", "heartbeats", "ms"))}
    return v
txt = sys.stdin.read()
print(json.dumps(strip(json.loads(txt)), sort_keys=True) if txt.strip() else "")'; }
h() { if [ -s "$1" ]; then md5sum < "$1" | cut -c1-16; else echo none; fi; }
one() {  # name, then run's arguments
  local name=$1; shift
  rm -f "$work"/out.ply "$work"/raw.ply "$work"/seam.csv
  local rc=0
  "$bin" run "$@" --stats --quiet >"$work/stats.json" 2>"$work/err.txt" || rc=$?
  echo "$name exit $rc out $(h "$work/out.ply") raw $(h "$work/raw.ply") seam $(h "$work/seam.csv")" \
       "err $(sed "s|$work|WORK|g" "$work/err.txt" | md5sum | cut -c1-16) stats $(sed "s|$work|WORK|g" "$work/stats.json" | untimed | md5sum | cut -c1-16)"
}
"$bin" sim --udp 127.0.0.1:1 --rate 0 --pcap "$work/sim.pcap" --quiet >/dev/null 2>&1 || true
"$bin" sim --frames "$work/frames" --length-mm 30 --quiet >/dev/null 2>&1 || true
"$bin" sim "$work/sim.ply" --length-mm 60 --quiet 2>/dev/null
caps=(tests/data/*.pcap)
[ -s "$work/sim.pcap" ] && caps+=("$work/sim.pcap")
for cap in "${caps[@]}"; do
  for c in "" "--seam" "--target-keep 0.2 --mode curvature" "--pass-through z:-100:100 --sor 8:2"; do
    # shellcheck disable=SC2086  # the configuration is a list of options
    one "$(basename "$cap") [$c]" --source "pcap:$cap" --speed 0 --out "$work/out.ply" --raw-out "$work/raw.ply" \
        --seam-out "$work/seam.csv" $c
  done
done
[ -d "$work/frames" ] && one "frames" --source "frames:$work/frames" --out "$work/out.ply" --seam-out "$work/seam.csv"
one "file" --source "file:$work/sim.ply" --out "$work/out.ply"
one "bad source" --source "nope:x"
# The robot link: frames over loopback UDP to a receiver.
for cap in tests/data/sspf_clean.pcap tests/data/velodyne_vlp16.pcap; do
  port=$((20000 + RANDOM % 20000))
  rm -f "$work/rx.ply" "$work/rx.csv"
  "$bin" receive --source "udp://127.0.0.1:$port" --insecure --idle-ms 3000 --out "$work/rx.ply" --seam-out "$work/rx.csv" \
    >/dev/null 2>&1 &
  rx=$!
  sleep 0.5
  one "$(basename "$cap") --sink" --source "pcap:$cap" --speed 0 --sink "udp://127.0.0.1:$port" --insecure --seam \
      --out "$work/out.ply"
  wait "$rx" || true
  echo "  received cloud $(h "$work/rx.ply") seam $(h "$work/rx.csv")"
done
