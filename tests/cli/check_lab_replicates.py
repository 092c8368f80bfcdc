#!/usr/bin/python3
"""Replicates of a lab test through the `sigran` program: two samples of a small oedometer or triaxial
test, run as child processes, whose replicates.csv must hold the mean and standard deviation of what
each replicate's own results file (oedometer.json, triaxial.json) reports, to 1e-6 (the replicates run
reduces again from the records, written with 10 significant digits, which the results file's numbers were
not: measured differences up to 2e-9); and a resume of the finished run must run nothing again.

Usage: check_lab_replicates.py SIGRAN CONFIG WORKDIR KIND    (KIND: oedometer or triaxial)
"""

import csv
import json
import math
import os
import statistics
import subprocess
import sys

from lab_check import LabCheck

SETS = {
    "oedometer": ["box.width=0.01", "grain.youngs_modulus=5e8", "box.length=0.02", "box.lower_height=0.006",
                  "sample.height=0.012", "oedometer.stresses=[50e3, 200e3, 100e3]"],
    "triaxial": ["box.length=0.012", "box.width=0.012", "box.lower_height=0.018", "sample.height=0.012",
                 "sample.size_scale=1.0", "grain.youngs_modulus=5e8", "triaxial.axial_strain=0.03"],
}


def main():
    sigran, config, work, kind = sys.argv[1:5]
    check = LabCheck("check_lab_replicates", SETS[kind])
    fail = check.fail
    env = check.start(work)
    out = os.path.join(work, "run")
    cmd = check.command(sigran, config, out, ["--replicates", "2", "--jobs", "2", "--quiet"])
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"run: exit {r.returncode}\n{r.stdout}{r.stderr}")
    table = {(row["name"], float(row["stress_Pa"]) if row["stress_Pa"] != "nan" else None): row
             for row in csv.DictReader(open(os.path.join(out, "replicates.csv")))}
    own = [json.load(open(os.path.join(out, f"replicate_{k}", f"{kind}.json"))) for k in (1, 2)]
    if kind == "oedometer":
        checks = {("compression_index", 0.0): [o["compression_index"] for o in own],
                  ("swelling_index", 0.0): [o["swelling_index"] for o in own]}
        for i in range(1, len(own[0]["constrained_modulus_pa"]) + 1):
            target = [50e3, 200e3, 100e3][i]
            checks[(f"constrained_modulus_Pa_step_{i}_at_{target / 1e3:g}kPa", target)] = \
                [o["constrained_modulus_pa"][i - 1] for o in own]
    else:
        s3 = own[0]["confining_stress_pa"]
        checks = {(name, s3): [o[key] for o in own] for name, key in
                  [("phi_peak_deg", "phi_peak_deg"), ("phi_final_deg", "phi_final_deg"),
                   ("max_dilatancy", "max_dilatancy"), ("e50_Pa", "e50_pa")]}
    for key, values in checks.items():
        if key not in table:
            fail(f"replicates.csv has no row {key}")
        row = table[key]
        mean, sd = statistics.mean(values), statistics.stdev(values)
        if abs(float(row["mean"]) - mean) > 1e-6 * abs(mean) or abs(float(row["sd"]) - sd) > 1e-6 * abs(mean):
            fail(f"{key}: replicates.csv {row['mean']} +- {row['sd']}, the replicates' own {mean} +- {sd}")
        for k, v in enumerate(values, 1):
            if abs(float(row[f"replicate_{k}"]) - v) > 1e-6 * abs(v):
                fail(f"{key}: replicate {k} {row[f'replicate_{k}']} against its own {v}")
    r = subprocess.run([sigran, "resume", out, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0 or r.stdout.count("complete before the stop") != 2:
        fail(f"resume of a finished run: exit {r.returncode}\n{r.stdout}{r.stderr}")
    print(f"check_lab_replicates: {kind}: {len(checks)} numbers of 2 replicates as their own files give them")


if __name__ == "__main__":
    main()
