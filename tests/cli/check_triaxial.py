#!/usr/bin/python3
"""The triaxial test through the `sigran` program: a small cubical cell compressed to 4 % axial strain,
then the same run stopped with SIGTERM during its compression and resumed, which must give triaxial.csv
byte for byte.

Usage: check_triaxial.py SIGRAN CONFIG WORKDIR

Checks on the uninterrupted run (the control and the signs of a drained compression, not reference
numbers): the isotropic stage held every wall within 1 % of sigma_3; the side walls' mean stress within
2 % of sigma_3 at every row of the compression; the stress ratio starting at 1 (within 2 %) and rising
above 1.8; the sample contracting first (positive volumetric strain at 0.5 % axial strain); every
reduction in triaxial.json a number. Exit 1 on a failure.
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

from lab_check import LabCheck

SETS = ["box.length=0.012", "box.width=0.012", "box.lower_height=0.018", "sample.height=0.012",
        "sample.size_scale=1.0", "grain.youngs_modulus=5e8", "triaxial.axial_strain=0.04"]
CHECK = LabCheck("check_triaxial", SETS)


def main():
    sigran, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
    env = CHECK.start(work)
    ref = CHECK.reference(sigran, config, work, env)
    iso = list(csv.DictReader(open(os.path.join(ref, "triaxial_consolidation.csv"))))
    for w in iso[-2:]:
        for k in ["platen_Pa", "x0_Pa", "x1_Pa", "y0_Pa", "y1_Pa"]:
            if abs(float(w[k]) / 1e5 - 1) > 0.01:
                CHECK.fail(f"isotropic stage: {k} {w[k]} in a window that counted as held")
    rows = list(csv.DictReader(open(os.path.join(ref, "triaxial.csv"))))
    if len(rows) != 41:
        CHECK.fail(f"{len(rows)} rows, expected 41 (0 to 4 % every 0.1 %)")
    for row in rows[1:]:
        if abs(float(row["sigma_3_Pa"]) / 1e5 - 1) > 0.02:
            CHECK.fail(f"sigma_3 {row['sigma_3_Pa']} Pa at eps_a {row['axial_strain']}")
    ratio = [float(x["stress_ratio"]) for x in rows]
    if abs(ratio[0] - 1) > 0.02 or max(ratio) < 1.8:
        CHECK.fail(f"stress ratio from {ratio[0]} to at most {max(ratio)}")
    if not float(rows[5]["volumetric_strain"]) > 0:
        CHECK.fail(f"no contraction at the start: eps_v {rows[5]['volumetric_strain']} at eps_a {rows[5]['axial_strain']}")
    summary = json.load(open(os.path.join(ref, "triaxial.json")))
    for k in ["phi_peak_deg", "phi_final_deg", "max_dilatancy", "e50_pa"]:
        if summary[k] is None or not math.isfinite(summary[k]):
            CHECK.fail(f"triaxial.json: {k} is {summary[k]}")

    stopped = os.path.join(work, "sigterm")
    p = subprocess.Popen(CHECK.command(sigran, config, stopped, ["--checkpoint-minutes", "0.001"]), env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err = ""
    for line in p.stderr:
        err += line
        if "eps_a" in line:  # a progress line of the compression stage
            time.sleep(0.5)
            p.send_signal(signal.SIGTERM)
            break
    out, rest = p.communicate(timeout=600)
    if p.returncode != 128 + signal.SIGTERM:
        CHECK.fail(f"SIGTERM: exit {p.returncode}, expected {128 + signal.SIGTERM}\n{err + rest}")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0 or "triaxial: resuming from" not in r.stdout:
        CHECK.fail(f"resume: exit {r.returncode}\n{r.stdout}{r.stderr}")
    CHECK.same_bytes(ref, stopped, ["triaxial.csv", "triaxial_consolidation.csv"])
    print(f"check_triaxial: phi'_peak {summary['phi_peak_deg']:.2f} deg, final {summary['phi_final_deg']:.2f} deg; "
          f"resumed to the same bytes")


if __name__ == "__main__":
    main()
