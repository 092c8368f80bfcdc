#!/usr/bin/python3
"""The triaxial test's figure: stress ratio sigma_1 / sigma_3 and volumetric strain against axial strain,
from RUNDIR/triaxial.csv and triaxial.json; for a series (RUNDIR/triaxial_series.csv), every test's curves
and the s-t diagram of the peaks and final states with their Mohr-Coulomb envelopes
(triaxial_series.png). Usage: plot_triaxial.py RUNDIR"""

import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def series(run):
    tests = list(csv.DictReader(open(os.path.join(run, "triaxial_series.csv"))))
    env = json.load(open(os.path.join(run, "triaxial_envelope.json")))
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(6, 10))
    for t in tests:
        s3 = float(t["sigma_3_Pa"])
        label = "%g kPa" % (s3 / 1e3)
        rows = list(csv.DictReader(open(os.path.join(run, "test_%gkPa" % (s3 / 1e3), "triaxial.csv"))))
        ea = [100 * float(r["axial_strain"]) for r in rows]
        a.plot(ea, [float(r["stress_ratio"]) for r in rows], label=label)
        b.plot(ea, [100 * float(r["volumetric_strain"]) for r in rows], label=label)
    a.set_ylabel("sigma_1 / sigma_3")
    a.legend(fontsize=8)
    b.set_xlabel("axial strain (%)")
    b.set_ylabel("volumetric strain (%, compression +)")
    for axis in (a, b):
        axis.grid(alpha=0.3)
    s_max = 0.0
    for key, marker, name in (("peak", "o", "peak"), ("final", "s", "final")):
        s_pts, t_pts = [], []
        for t in tests:
            s3, ratio = float(t["sigma_3_Pa"]), float(t[key + "_ratio"])
            s_pts.append(0.5 * s3 * (ratio + 1) / 1e3)
            t_pts.append(0.5 * s3 * (ratio - 1) / 1e3)
        s_max = max(s_max, max(s_pts))
        e = env[key]
        line, = c.plot(s_pts, t_pts, marker, label="%s: phi' %.1f deg, c' %.1f kPa" % (
            name, e["friction_angle_deg"] or float("nan"), (e["cohesion_pa"] or float("nan")) / 1e3))
        if e["friction_angle_deg"] is not None:
            phi = math.radians(e["friction_angle_deg"])
            xs = [0.0, 1.1 * s_max]
            c.plot(xs, [e["cohesion_pa"] / 1e3 * math.cos(phi) + x * math.sin(phi) for x in xs], "-",
                   color=line.get_color(), lw=0.8)
    c.set_xlabel("s = (sigma_1 + sigma_3) / 2 (kPa)")
    c.set_ylabel("t = (sigma_1 - sigma_3) / 2 (kPa)")
    c.set_xlim(0, None)
    c.set_ylim(0, None)
    c.legend(fontsize=8)
    c.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(run, "triaxial_series.png"), dpi=120)


def main():
    run = sys.argv[1]
    if os.path.exists(os.path.join(run, "triaxial_series.csv")):
        series(run)
        return
    rows = list(csv.DictReader(open(os.path.join(run, "triaxial.csv"))))
    summary = json.load(open(os.path.join(run, "triaxial.json")))
    ea = [100 * float(r["axial_strain"]) for r in rows]
    ratio = [float(r["stress_ratio"]) for r in rows]
    ev = [100 * float(r["volumetric_strain"]) for r in rows]
    fig, (a, b) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    a.plot(ea, ratio)
    a.set_ylabel("sigma_1 / sigma_3")
    a.set_title("sigma_3 = %.0f kPa: phi'_peak %.1f deg, final %.1f deg" % (
        summary["confining_stress_pa"] / 1e3, summary["phi_peak_deg"] or 0, summary["phi_final_deg"] or 0))
    a.grid(alpha=0.3)
    b.plot(ea, ev)
    b.set_xlabel("axial strain (%)")
    b.set_ylabel("volumetric strain (%, compression +)")
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(run, "triaxial.png"), dpi=120)


if __name__ == "__main__":
    main()
