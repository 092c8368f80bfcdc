#!/usr/bin/python3
"""Compares two final states written by `sigran_bed run --state-out` (same bed, steps and threads, two
builds): the largest position difference in units of --radius (default 0.25 mm, the seed's smallest
bead), and the largest velocity, spin and (where both files have it) rotation differences relative to
the largest of the reference. Usage: bench/compare_states.py REFERENCE.csv OTHER.csv [--radius M] [--tolerance 1e-6]
Exit status 1 when the position difference exceeds the tolerance (in units of --radius)."""
import argparse
import csv
import math
import sys


def load(path):
    with open(path) as f:
        return [[float(v) for v in row.values()] for row in csv.DictReader(f)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("reference")
    ap.add_argument("other")
    ap.add_argument("--radius", type=float, default=2.5e-4, help="length scale of positions, m (default 0.25 mm)")
    ap.add_argument("--tolerance", type=float, default=1e-6)
    a = ap.parse_args()
    ref, oth = load(a.reference), load(a.other)
    if len(ref) != len(oth):
        print("compare_states: %d beads against %d" % (len(ref), len(oth)), file=sys.stderr)
        return 2
    dx = max(math.dist(r[0:3], o[0:3]) for r, o in zip(ref, oth)) / a.radius
    vmax = max(math.hypot(*r[3:6]) for r in ref) or 1.0
    wmax = max(math.hypot(*r[6:9]) for r in ref) or 1.0
    dv = max(math.dist(r[3:6], o[3:6]) for r, o in zip(ref, oth)) / vmax
    dw = max(math.dist(r[6:9], o[6:9]) for r, o in zip(ref, oth)) / wmax
    same = all(r == o for r, o in zip(ref, oth))
    rotation = ""
    if len(ref[0]) >= 12 and len(oth[0]) >= 12:  # states written with the rotation (rx, ry, rz)
        rmax = max(math.hypot(*r[9:12]) for r in ref) or 1.0
        rotation = ", max |drot| / max |rot| %.2e" % (max(math.dist(r[9:12], o[9:12]) for r, o in zip(ref, oth)) / rmax)
    print("%d beads: %s; max |dx| / r_min %.2e, max |dv| / max |v| %.2e, max |dw| / max |w| %.2e%s"
          % (len(ref), "identical" if same else "differ", dx, dv, dw, rotation))
    return 0 if dx <= a.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
