#!/usr/bin/env python3
"""A seam CSV (seamstream seam) against gen_tprofile's truth seam (tests/tools/README_gen_tprofile.md).

usage: seam_vs_truth.py SEAM.csv TRUTH.csv --sides -1,1 [--label NAME]

Vertices are matched to the truth row of the same side and travel (the truth has a row every 0.5 mm,
the seam a vertex every step). Prints one line:
  label root_rms root_max toe_rms coverage_left coverage_right invented_tacks tack_edge tacks_found/tacks other
root: the distance in the profile plane (y, z) from the truth root; coverage: the share of the truth
rows on the vertex grid (multiples of the seam step, from the first to the last truth travel) that
have a vertex with geometry, for each side the scan sees (--sides; '-' for a side it cannot see);
invented_tacks: vertices flagged tack farther than one seam step from any truth row in a tack (a tack's
end placed within a step is counted apart, as tack_edge); tacks_found: the truth's tacks with at least
one vertex flagged tack in them; other: vertices on a side the scan cannot see, or off the truth's rows.
"""
import argparse
import csv
import math
import sys


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("seam")
    ap.add_argument("truth")
    ap.add_argument("--sides", default="-1,1", help="the sides the scan sees")
    ap.add_argument("--step", type=float, default=1.0, help="the seam step (mm)")
    ap.add_argument("--label", default="")
    a = ap.parse_args()
    seen = {int(s) for s in a.sides.split(",")}
    truth = {}
    for r in rows(a.truth):
        truth[(int(r["side"]), round(float(r["travel_mm"]) * 1000))] = r
    travels = sorted({k[1] for k in truth})
    lo, hi = travels[0] / 1000.0, travels[-1] / 1000.0
    near = [d for d in range(-round(a.step * 1000), round(a.step * 1000) + 1, 500) if d != 0]
    grid = [k * a.step for k in range(math.ceil(lo / a.step - 1e-9), math.floor(hi / a.step + 1e-9) + 1)]
    sq, worst, tsq, n = 0.0, 0.0, 0.0, 0
    covered = {-1: set(), 1: set()}
    invented, edge, unseen, unmatched = 0, 0, 0, 0
    tack_hit = set()
    for r in rows(a.seam):
        if r["joints"] in ("", "0"):
            continue
        side = int(r["side"])
        key = (side, round(float(r["travel_mm"]) * 1000))
        if side not in seen:
            unseen += 1
            continue
        t = truth.get(key)
        if t is None:
            unmatched += 1
            continue
        d = math.hypot(float(r["y"]) - float(t["root_y"]), float(r["z"]) - float(t["root_z"]))
        sq += d * d
        worst = max(worst, d)
        for c in ("toe_flange", "toe_web"):
            tsq += 0.5 * ((float(r[c + "_y"]) - float(t[c + "_y"])) ** 2 + (float(r[c + "_z"]) - float(t[c + "_z"])) ** 2)
        n += 1
        covered[side].add(key[1])
        if "tack" in r["event"]:
            if t["tack"] == "1":
                tack_hit.add((side, key[1]))
            elif any(truth.get((side, key[1] + d), {}).get("tack") == "1" for d in near):
                edge += 1
            else:
                invented += 1
    # The truth's tacks: runs of tack rows per side, on the seen sides.
    tacks, found = 0, 0
    for side in sorted(seen):
        run = []
        for tr in travels + [None]:
            r = truth.get((side, tr)) if tr is not None else None
            if r is not None and r["tack"] == "1":
                run.append(tr)
                continue
            if run:
                tacks += 1
                found += any((side, x) in tack_hit for x in run)
                run = []
    cov = {}
    for side in (-1, 1):
        if side not in seen:
            cov[side] = "-"
            continue
        have = sum(1 for g in grid if round(g * 1000) in covered[side])
        cov[side] = "%.1f" % (100.0 * have / len(grid))
    rms = math.sqrt(sq / n) if n else float("nan")
    trms = math.sqrt(tsq / n) if n else float("nan")
    print("%-28s %8.4f %8.3f %8.4f %7s %7s %6d %5d %7s %6d" % (a.label or a.seam, rms, worst, trms, cov[-1], cov[1], invented, edge,
                                                             "%d/%d" % (found, tacks), unseen + unmatched))
    return 0


if __name__ == "__main__":
    sys.exit(main())
