#!/usr/bin/env python3
"""The seam from the 15% reduced cloud over random gen_tprofile scans (docs/performance.md).

usage: python3 scripts/bench_seam_reduced_random.py [SEED [COUNT [LENGTH_MM]]]   (defaults 2 30 300)

Each scan draws one or two sensors, line spacing 0.1-0.5 mm, range noise 0-0.1 mm, point spacing
0.1-0.4 mm, a convex, concave or flat bead with legs 4-10 mm (sag within the generator's bound), and at
random tilt, yaw, warp, drift, a chamfer, the web off centre and a ramp; gen_tprofile -> seamstream
simplify --target-keep 0.15 -> seamstream seam -> scripts/seam_vs_truth.py. One line a scan (the
script's columns, then the options), worst root RMS first. About 10 s a scan on the 2-core VM.
"""
import os
import random
import subprocess
import sys
import tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
G = os.path.join(root, "build/bin/gen_tprofile")
B = os.path.join(root, "build/bin/seamstream")
C = os.path.join(root, "scripts/seam_vs_truth.py")
seed = int(sys.argv[1]) if len(sys.argv) > 1 else 2
count = int(sys.argv[2]) if len(sys.argv) > 2 else 30
length = sys.argv[3] if len(sys.argv) > 3 else "300"
random.seed(seed)
out = []
with tempfile.TemporaryDirectory() as d:
    ply, truth, red, seam = (os.path.join(d, n) for n in ("s.ply", "s.csv", "s_red.ply", "s.seam.csv"))
    for i in range(count):
        s = random.choice([1, 2])
        o = ["--sensors", str(s), "--length", length]
        o += ["--line-spacing", str(random.choice([0.1, 0.2, 0.25, 0.3, 0.4, 0.5]))]
        o += ["--noise", str(random.choice([0, 0.02, 0.05, 0.1]))]
        o += ["--point-spacing", str(random.choice([0.1, 0.2, 0.3, 0.4]))]
        b = random.choice(["convex", "concave", "flat"])
        o += ["--bead", b]
        leg = random.choice([4, 6, 8, 10])
        o += ["--leg", str(leg)]
        if b != "flat":
            o += ["--sag", str(round(random.uniform(0.2, 0.7) * leg * 0.707 * 0.414, 2))]
        if random.random() < 0.5:
            o += ["--tilt-deg", str(random.choice([-8, -4, 3, 6]))]
        if random.random() < 0.5:
            o += ["--yaw-deg", str(random.choice([-6, -3, 2, 5]))]
        if random.random() < 0.4:
            o += ["--warp-mm", str(random.choice([1, 2, 4]))]
        if random.random() < 0.3:
            o += ["--drift-mm", str(random.choice([1, 3]))]
        if random.random() < 0.3:
            o += ["--chamfer", str(random.choice([1, 3]))]
        if random.random() < 0.3:
            o += ["--web-y", str(random.choice([-30, 15, 40]))]
        if random.random() < 0.2:
            o += ["--ramp"]
        subprocess.run([G, "--out", ply, "--truth-seam", truth, "--seed", str(i + 1)] + o, capture_output=True, check=True)
        subprocess.run([B, "simplify", ply, red, "--quiet", "--target-keep", "0.15"], check=True)
        subprocess.run([B, "seam", red, "--out", seam, "--quiet"])
        r = subprocess.run(["python3", C, seam, truth, "--sides=" + ("-1" if s == 1 else "-1,1"), "--label", str(i)],
                           capture_output=True, text=True).stdout.strip()
        out.append((r, " ".join(o[:2] + o[4:])))
for r, o in sorted(out, key=lambda x: -float(x[0].split()[1]) if x[0].split()[1] != "nan" else 0):
    print(r, o)
