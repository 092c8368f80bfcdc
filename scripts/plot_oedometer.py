#!/usr/bin/python3
"""The oedometer test's figure: void ratio against log stress (loading and unloading) and the constrained
modulus of each increment, from RUNDIR/oedometer.csv and oedometer.json. Usage: plot_oedometer.py RUNDIR"""

import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    run = sys.argv[1]
    rows = list(csv.DictReader(open(os.path.join(run, "oedometer.csv"))))
    summary = json.load(open(os.path.join(run, "oedometer.json")))
    stress = [float(r["stress_Pa"]) / 1e3 for r in rows]
    e = [float(r["void_ratio"]) for r in rows]
    peak = max(range(len(rows)), key=lambda k: float(rows[k]["target_stress_Pa"]))
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.semilogx(stress[: peak + 1], e[: peak + 1], "o-", label="loading")
    a.semilogx(stress[peak:], e[peak:], "s--", label="unloading")
    a.set_xlabel("vertical stress (kPa)")
    a.set_ylabel("void ratio")
    cc, cs = summary["compression_index"], summary["swelling_index"]
    a.set_title("Cc = %s, Cs = %s" % ("%.4f" % cc if cc is not None else "-", "%.4f" % cs if cs is not None else "-"))
    a.legend()
    a.grid(True, which="both", alpha=0.3)
    moduli = summary["constrained_modulus_pa"]
    mid = [(stress[k] * stress[k + 1]) ** 0.5 for k in range(len(moduli))]
    load = [k for k in range(len(moduli)) if k + 1 <= peak]
    unload = [k for k in range(len(moduli)) if k + 1 > peak]
    b.loglog([mid[k] for k in load], [moduli[k] / 1e6 for k in load if moduli[k]], "o-", label="loading")
    b.loglog([mid[k] for k in unload], [abs(moduli[k]) / 1e6 for k in unload if moduli[k]], "s--", label="unloading")
    b.set_xlabel("vertical stress, geometric mean of the increment (kPa)")
    b.set_ylabel("constrained modulus (MPa)")
    b.legend()
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(run, "oedometer.png"), dpi=120)


if __name__ == "__main__":
    main()
