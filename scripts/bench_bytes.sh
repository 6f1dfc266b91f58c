#!/usr/bin/env bash
# Bytes per point on the robot link, the simulator's default scan at a 15% keep rate: SSRF frames
# (UDP- and ISO-TP-sized, with and without the MAC) beside raw float xyz and Draco
# (draco_encoder -point_cloud on the same kept points, at the same quantization). Needs build/.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/bin/seamstream
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
port=${1:-47950}
# The default scan as packets, recorded over loopback.
source scripts/listen.sh
start_listener "$tmp/record.err" $bin record --source udp://127.0.0.1:$port --out "$tmp/scan.pcap" --idle-ms 3000
$bin sim --udp 127.0.0.1:$port --rate 3000 2>/dev/null
wait "$listener"
$bin keygen "$tmp/k.key" 2>/dev/null
# Frames go to a port nobody reads: the encoder's byte count is what matters here.
for frame in 1400 4095; do
  for key in none key; do
    extra=""; [ "$key" = key ] && extra="--key $tmp/k.key"
    $bin run --source pcap:"$tmp/scan.pcap" --speed 0 --target-keep 0.15 --insecure --sink udp://127.0.0.1:9 --frame-bytes $frame \
      $extra --stats --out "$tmp/kept.ply" | python3 -c "
import json, sys
d = json.load(sys.stdin)['sink']
print('ssrf frame<=%s mac=%s: %.3f bytes/point (%d points)' % ('$frame', '$key', d['bytes_per_point'], d['points']))"
  done
done
python3 - "$tmp" <<'PY'
import os, subprocess, sys
tmp = sys.argv[1]
d = open(f"{tmp}/kept.ply", "rb").read()
h = d.index(b"end_header\n") + 11
hdr = d[:h].decode()
n = int([l for l in hdr.split("\n") if l.startswith("element vertex")][0].split()[2])
size = {"float": 4, "uchar": 1, "uint": 4}
rec = sum(size[l.split()[1]] for l in hdr.split("\n") if l.startswith("property"))
xyz = bytearray(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\nend_header\n" % n)
for i in range(n):
    xyz += d[h + i * rec:h + i * rec + 12]
open(f"{tmp}/xyz.ply", "wb").write(xyz)
print("raw float xyz: 12.000 bytes/point")
for qp in (16, 15):
    subprocess.run(["draco_encoder", "-point_cloud", "-i", f"{tmp}/xyz.ply", "-o", f"{tmp}/c.drc", "-qp", str(qp), "-cl", "10"],
                   check=True, capture_output=True)
    print("draco -qp %d -cl 10, whole cloud at once: %.3f bytes/point" % (qp, os.path.getsize(f"{tmp}/c.drc") / n))
PY
