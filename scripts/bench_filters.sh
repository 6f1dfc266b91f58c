#!/usr/bin/env bash
# The whole-cloud filters (seamstream filter) against PCL 1.13's on the same PCD files, in one run:
# the points each keeps (they must agree) and the time each takes, the best of 3, one thread.
# Installs libpcl-dev if it is missing (scripts/setup.sh --pcl; a benchmark and test dependency only, never of lib/).
#   bash scripts/bench_filters.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --pcl >&2
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target seamstream seamstream_pcl_filters >/dev/null
bin=build/bin/seamstream
pcl=build/bin/seamstream_pcl_filters
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The simulator's default scan (not a PCL scan), as PCD, in metres like PCL's data.
$bin sim "$tmp/scan.ply" >/dev/null 2>&1
python3 - "$tmp" <<'PY'
import struct, sys
tmp = sys.argv[1]
d = open(f"{tmp}/scan.ply", "rb").read()
h = d.index(b"end_header\n") + 11
hdr = d[:h].decode().split("\n")
n = int([l for l in hdr if l.startswith("element vertex")][0].split()[2])
size = {"float": 4, "uchar": 1, "uint": 4, "int": 4, "ushort": 2}
rec = sum(size[l.split()[1]] for l in hdr if l.startswith("property"))
out = bytearray()
for i in range(n):
    x, y, z = struct.unpack_from("<fff", d, h + i * rec)
    out += struct.pack("<fff", x / 1000, y / 1000, z / 1000)
head = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA binary\n" % (n, n))
open(f"{tmp}/scan.pcd", "wb").write(head.encode() + out)
PY
best() {  # best of 3 of a command's JSON field (python expression over d)
  local expr=$1; shift
  for _ in 1 2 3; do "$@" | python3 -c "import json, sys; d = json.load(sys.stdin); print($expr)"; done | sort -g | head -1
}
printf '%-44s %-8s %10s %10s %10s %8s\n' cloud filter seamstream_s pcl_s ratio same
while read -r name file axis lo hi k mult leaf; do
  f=tests/data/$file; [ "$file" = sim ] && f=$tmp/scan.pcd
  ref=$($pcl "$f" "$axis" "$lo" "$hi" "$k" "$mult" "$leaf")
  for what in pass sor voxel; do
    case $what in
      pass) opt="--pass-through $axis:$lo:$hi"; key=pass_through; step=0 ;;
      sor) opt="--sor $k:$mult"; key=sor_finite; step=1 ;;
      voxel) opt="--voxel $leaf"; key=voxel; step=1 ;;
    esac
    # shellcheck disable=SC2086
    ours=$($bin filter "$f" "$tmp/out.ply" $opt --units m --quiet --stats)
    # shellcheck disable=SC2086
    t_ours=$(best "d['steps'][$step]['seconds']" $bin filter "$f" "$tmp/out.ply" $opt --units m --quiet --stats)
    t_pcl=$(best "d['seconds']['${key%_finite}']" $pcl "$f" "$axis" "$lo" "$hi" "$k" "$mult" "$leaf")
    n_ours=$(echo "$ours" | python3 -c "import json, sys; print(json.load(sys.stdin)['points_out'])")
    n_pcl=$(echo "$ref" | python3 -c "import json, sys; print(json.load(sys.stdin)['$key'])")
    same=yes; [ "$n_ours" = "$n_pcl" ] || same="NO($n_ours/$n_pcl)"
    printf '%-44s %-8s %10.4f %10.4f %9.2fx %8s\n' "$name" "$what" "$t_ours" "$t_pcl" "$(python3 -c "print($t_pcl / max($t_ours, 1e-9))")" "$same"
  done
done <<'CASES'
mug_stereo_307k(K50,x1,leaf1cm) table_scene_mug_stereo_textured.pcd z 0.5 1.2 50 1.0 0.01
bunny_397(K20,x2,leaf5mm) bun0.pcd y 0.05 0.15 20 2.0 0.005
simulator_default_3.2M(K10,x1,leaf1mm) sim x -0.1 0.1 10 1.0 0.001
CASES
