#!/bin/bash
# Throughput of the GenICam source (docs/genicam.md): 1280 x 256 Mono8 frames from Aravis's fake GigE
# Vision camera on the loopback interface at 100, 300 and 1,000 fps requested, received by
# Aravis's own arv-camera-test-0.8 and by `seamstream run --source gige:` (every frame through the
# laser-line extraction, triangulation and the core), each against a fresh fake camera in the same
# run. Prints one Markdown row a rate and client: frames/s received and extracted, loss, CPU per frame.
#
#   scripts/bench_genicam.sh [SECONDS]        (default 8 s a case; BUILD=build, RATES="100 300 1000",
#                                              PACKET_SIZE=N to set GevSCPSPacketSize, default automatic)
#
# The fake camera is a process of its own on the same 2 cores: its CPU is not in the figures, but it
# competes with the client for them. Loopback only: nothing leaves 127.0.0.1.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-8}
BUILD=${BUILD:-build}
RATES=${RATES:-100 300 1000}
CLI=$BUILD/bin/seamstream
[ -x "$CLI" ] || { echo "bench_genicam: build $CLI first" >&2; exit 1; }
command -v arv-fake-gv-camera-0.8 >/dev/null || { echo "bench_genicam: arv-fake-gv-camera-0.8 missing (apt-get install aravis-tools)" >&2; exit 1; }
tmp=$(mktemp -d)
fake=
cleanup() { [ -n "$fake" ] && kill "$fake" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
# A calibration for 1280 x 256 frames (the simulator's).
"$CLI" sim --frames "$tmp/cal" --frame-width 1280 --frame-height 256 --length-mm 1 >/dev/null 2>&1
ps_arg=() ps_q=
if [ -n "${PACKET_SIZE:-}" ]; then ps_arg=(-i "$PACKET_SIZE"); ps_q="&packet_size=$PACKET_SIZE"; fi

start_fake() {  # a fresh camera (no controller left from the case before), up when it answers
  arv-fake-gv-camera-0.8 -i lo -s "BENCH$1" >"$tmp/fake.log" 2>&1 &
  fake=$!
  for _ in $(seq 50); do "$CLI" genicam-list 2>/dev/null | grep -q "serial BENCH$1 " && return 0; sleep 0.1; done
  echo "bench_genicam: the fake camera did not come up on lo" >&2; exit 1
}
stop_fake() { kill "$fake" 2>/dev/null || true; wait "$fake" 2>/dev/null || true; fake=; }

echo "| client | requested fps | packet size | received fps | extracted fps | frames incomplete | frames lost | underruns | packets missing | CPU ms/frame |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for rate in $RATES; do
  start_fake "A$rate$$"
  /usr/bin/time -f "%U %S" -o "$tmp/time" timeout -s INT "$SECS" stdbuf -oL \
    arv-camera-test-0.8 -n 127.0.0.1 -f "$rate" -w 1280 -h 256 "${ps_arg[@]}" >"$tmp/act.out" 2>&1 || true
  stop_fake
  python3 - "$tmp/act.out" "$tmp/time" "$rate" "$SECS" <<'EOF'
import re, sys
out = open(sys.argv[1]).read()
user, sys_ = map(float, open(sys.argv[2]).read().split()[-2:])
get = lambda k: int(re.search(r"%s\s*=\s*(\d+)" % k, out).group(1)) if re.search(r"%s\s*=\s*(\d+)" % k, out) else 0
ps = re.search(r"gv packet size\s*=\s*(\d+)", out)
done = get("n_completed_buffers")
# Its once-a-second "N frames/s" lines, the first (connection) and last (cut short) left out where
# there are more than two: the median.
lines = [float(r) for r in re.findall(r"^\s*(\d+) frames/s", out, re.M)]
rates = sorted(lines[1:-1] if len(lines) > 2 else lines) or [0.0]
print("| arv-camera-test-0.8 | %s | %s | %.1f | - | %d | %d | %d | %d | %.3f |" % (sys.argv[3], ps.group(1) if ps else "?", rates[len(rates) // 2],
      get("n_failures"), get("n_missing_frames"), get("n_underruns"), get("n_missing_packets"), 1e3 * (user + sys_) / max(done, 1)))
EOF
  start_fake "S$rate$$"
  /usr/bin/time -f "%U %S %e" -o "$tmp/time" "$CLI" run --source \
    "gige:127.0.0.1?calib=$tmp/cal/calib.yml&roi=0,0,1280,256&fps=$rate$ps_q" --seconds "$SECS" --stats --quiet \
    >"$tmp/ss.json" 2>"$tmp/ss.err" || { cat "$tmp/ss.err" >&2; exit 1; }
  stop_fake
  python3 - "$tmp/ss.json" "$tmp/time" "$rate" "$SECS" <<'EOF'
import json, sys
j = json.load(open(sys.argv[1]))
g, f = j["genicam"], j["frames"]
user, sys_, wall = map(float, open(sys.argv[2]).read().split()[-3:])
got = g["frames"] + g["frames_incomplete"]
# Received: between the first and the last frame's arrival; extracted: the same frames, every one
# through the laser-line path (the run reads no faster than it extracts).
print("| seamstream run | %s | %d | %.1f | %.1f | %d | %d | %d | %d | %.3f |" % (sys.argv[3], g["packet_size"], g["frames_per_s"],
      g["frames_per_s"] * f["frames"] / max(g["frames"], 1),
      g["frames_incomplete"], g["frames_lost"], g["underruns"], g["packets_missing"], 1e3 * (user + sys_) / max(got, 1)))
EOF
done
echo
echo "$(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), Aravis $(pkg-config --modversion aravis-0.8), $SECS s a case"
