#!/usr/bin/env bash
# Two builds of seamstream_peers in turn on the two-sensor clouds, ROUNDS rounds (default 8): the
# one- and two-thread M points/s of each run, and the medians a binary a cloud. The VM's speed swings
# between runs, so only alternating runs compare two drives of the split (docs/performance.md).
#   bash scripts/bench_split_ab.sh OLD/seamstream_peers NEW/seamstream_peers [ROUNDS]
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 OLD_PEERS NEW_PEERS [ROUNDS]" >&2; exit 2; }
old=$1 new=$2 rounds=${3:-8}
out=$(mktemp)
for ((i = 0; i < rounds; ++i)); do
  for who in old new; do
    p=$old; [ "$who" = new ] && p=$new
    for args in "--sim" "--sim points=520 step=0.25 seed=1234"; do
      # shellcheck disable=SC2086
      $p $args --threads 2 --repeat 3 --seamstream-only | python3 -c '
import json, sys
j = json.load(sys.stdin); a = j["seamstream_threads2"]; b = j["seamstream_threads2_borrowed"]
print(sys.argv[1], "default" if "points=800" in j["cloud"] else "0.25mm", sys.argv[2], j["seamstream"]["mpts_per_s"], a["mpts_per_s"], b["mpts_per_s"])' \
        "$who" "$(cut -d' ' -f1 /proc/loadavg)" | tee -a "$out"
    done
  done
done
python3 - "$out" <<'PY'
import statistics as st, sys
d = {}
for l in open(sys.argv[1]):
    who, cloud, load, one, two, bor = l.split()
    d.setdefault((cloud, who), []).append((float(one), float(two), float(bor)))
print("cloud drive: 1 thread median (min-max) | 2 threads copies median (min-max) | borrowed median | wall ratio median")
for (cloud, who), v in sorted(d.items()):
    c = list(zip(*v))
    print("%s %s: %.1f (%.1f-%.1f) | %.1f (%.1f-%.1f) | %.1f | %.2fx" % (cloud, who, st.median(c[0]), min(c[0]), max(c[0]),
          st.median(c[1]), min(c[1]), max(c[1]), st.median(c[2]), st.median([t / o for o, t, _ in v])))
PY
rm -f "$out"
