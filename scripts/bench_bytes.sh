#!/usr/bin/env bash
# Bytes per point on the robot link, the simulator's default scan at a 15% keep rate: SSRF frames,
# packed and varint (UDP- and ISO-TP-sized, with and without the MAC), beside raw float xyz and
# Draco (draco_encoder -point_cloud on the same kept points, at the same quantization); then the
# packed frames over the simulator's range (other seeds, one sensor, line spacing, noise, profile
# density, tilt and warp), the worst case last. Needs build/.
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
for coding in packed varint; do
  for frame in 1400 4095; do
    for key in none key; do
      extra=""; [ "$key" = key ] && extra="--key $tmp/k.key"
      $bin run --source pcap:"$tmp/scan.pcap" --speed 0 --target-keep 0.15 --insecure --sink udp://127.0.0.1:9 --frame-bytes $frame \
        --frame-coding $coding $extra --stats --out "$tmp/kept.ply" 2>/dev/null | python3 -c "
import json, sys
d = json.load(sys.stdin)['sink']
print('ssrf %s frame<=%s mac=%s: %.3f bytes/point (%d points)' % ('$coding', '$frame', '$key', d['bytes_per_point'], d['points']))"
    done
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
# Packed frames (1400 bytes, no MAC) over the simulator's range at 15%: none of these scans was used
# to choose the coder's contexts.
worst=0
while read -r name args; do
  # shellcheck disable=SC2086
  $bin sim "$tmp/r.ply" $args >/dev/null 2>&1
  bpp=$($bin run --source file:"$tmp/r.ply" --target-keep 0.15 --insecure --sink udp://127.0.0.1:9 --stats 2>/dev/null |
        python3 -c "import json, sys; print('%.3f' % json.load(sys.stdin)['sink']['bytes_per_point'])")
  echo "range $name: $bpp bytes/point"
  worst=$(python3 -c "print(max($worst, $bpp))")
done <<'CASES'
seed-7 --seed 7
seed-23 --seed 23
one-sensor --sensors 1 --seed 2
step-0.1mm --step-mm 0.1 --length-mm 200 --seed 3
step-1mm --step-mm 1.0 --seed 4
noise-0.05mm --noise-mm 0.05 --seed 5
profile-300-points --points-per-profile 300 --seed 6
profile-2000-points --points-per-profile 2000 --length-mm 200 --seed 8
tilt-20deg-warp-2mm --tilt-deg 20 --warp-mm 2 --seed 9
CASES
echo "range worst: $worst bytes/point"
