#!/usr/bin/python3
"""The calibration through the program: two iterations of 2 replicates on a tiny sample at 100 kPa
(targets given, as the paper has no test there), its report, and the series with the chosen friction;
and a stress the paper lacks without targets refused with one line and exit 2.

Usage: check_calibration.py SIGRAN QUICK_TOML WORKDIR. Exit 0 when every check holds.
"""

import csv
import os
import shutil
import subprocess
import sys

SIGRAN, CONFIG, WORK = sys.argv[1:4]
TINY = ["--set", "box.width=0.01", "--set", "grain.youngs_modulus=5e8", "--set", "box.length=0.02", "--set", "box.lower_height=0.006", "--set", "sample.height=0.012",
        "--set", "shear.displacement=1.5e-3", "--set", "test.normal_stresses=[100e3]", "--set",
        "micro.enabled=false", "--set", "test.replicates=1"]


def fail(message):
    print(f"check_calibration: {message}", file=sys.stderr)
    sys.exit(1)


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
refused = subprocess.run([SIGRAN, "calibrate", CONFIG, "--stress", "100e3", "--out", os.path.join(WORK, "r")] + TINY,
                         capture_output=True, text=True, timeout=60)
if refused.returncode != 2 or len(refused.stderr.strip().splitlines()) != 1 or "--psi" not in refused.stderr:
    fail(f"no targets at 100 kPa: exit {refused.returncode}, stderr {refused.stderr!r}")

out = os.path.join(WORK, "run")
done = subprocess.run([SIGRAN, "calibrate", CONFIG, "--stress", "100e3", "--psi", "15", "--phi", "38",
                       "--replicates", "2", "--max-iterations", "2", "--tolerance", "0.01", "--out", out] + TINY,
                      capture_output=True, text=True, timeout=600)
if done.returncode != 0:
    fail(f"calibration exited {done.returncode}: {done.stderr.strip()[-400:]}")
with open(os.path.join(out, "calibration.csv"), newline="") as f:
    rows = list(csv.DictReader(f))
frictions = [float(r["deposition_friction"]) for r in rows]
# The bracket is [0, the sliding friction 0.2]; the first two points are at its thirds.
if len(rows) != 2 or abs(frictions[0] - 0.2 / 3) > 1e-9 or abs(frictions[1] - 0.4 / 3) > 1e-9:
    fail(f"iterations at {frictions}, expected 0.0667 and 0.1333")
for k, r in enumerate(rows, start=1):
    with open(os.path.join(out, f"iteration_{k}", "table3.csv"), newline="") as f:
        mean = [x for x in csv.DictReader(f) if x["replicate"] == "mean"][0]
    expect = (float(mean["psi_max_deg"]) - 15) + (float(mean["phi_max_deg"]) - 38)
    if abs(float(r["mismatch_deg"]) - expect) > 1e-7:
        fail(f"iteration {k}: mismatch {r['mismatch_deg']}, its replicates give {expect}")
chosen = float(min(rows, key=lambda r: abs(float(r["mismatch_deg"])))["deposition_friction"])
with open(os.path.join(out, "series", "config.toml")) as f:
    lines = [l for l in f if l.startswith("deposition_friction")]
if len(lines) != 1 or abs(float(lines[0].split("=")[1]) - chosen) > 1e-9:  # the CSV has 10 digits
    fail(f"the series' config has {lines}, expected the chosen {chosen}")
if not os.path.exists(os.path.join(out, "series", "replicate_1", "test_100kPa", "result.json")):
    fail("no series with the chosen friction")
if not os.path.exists(os.path.join(out, "calibration.md")):
    fail("no calibration.md")
print("calibration: refusal, iterations and series checked")
