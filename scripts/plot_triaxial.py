#!/usr/bin/python3
"""The triaxial test's figure: stress ratio sigma_1 / sigma_3 and volumetric strain against axial strain,
from RUNDIR/triaxial.csv and triaxial.json. Usage: plot_triaxial.py RUNDIR"""

import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    run = sys.argv[1]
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
