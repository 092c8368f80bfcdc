#!/usr/bin/python3
"""A study through the program: two points of one sweep on a tiny sample, 2 replicates each; study.csv
must hold each point's replicate statistics as the point's own table3.csv gives them, and a bad sweep is
refused before anything runs with one line naming the study file and the key.

Usage: check_study.py SIGRAN QUICK_TOML WORKDIR. Exit 0 when every check holds.
"""

import csv
import json
import os
import shutil
import subprocess
import sys

SIGRAN, CONFIG, WORK = sys.argv[1:4]


def fail(message):
    print(f"check_study: {message}", file=sys.stderr)
    sys.exit(1)


def write_study(path, key, values, extra=""):
    base = os.path.relpath(CONFIG, os.path.dirname(path))
    with open(path, "w") as f:
        f.write(f"""[study]
base = "{base}"
replicates = 2
set = ["box.width=0.01", "grain.youngs_modulus=5e8", "box.length=0.02", "box.lower_height=0.006", "sample.height=0.012", "shear.displacement=1.5e-3",
       "test.normal_stresses=[100e3]", "micro.enabled=false"]
[[study.sweep]]
key = "{key}"
values = {values}
{extra}""")


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)

# Refused before anything is written: an unknown key, and a value the configuration does not accept.
for name, key, values, extra, expect in (
        ("typo", "shear.inertial_numbr", "[1e-3]", "", "shear.inertial_numbr"),
        ("bad_value", "shear.inertial_number", "[1e-3, 2.0]", "", "inertial_number"),
        ("bad_reference", "shear.inertial_number", "[1e-3, 2e-3]", "reference = 5e-4", "study.sweep.0.reference")):
    study = os.path.join(WORK, f"{name}.toml")
    write_study(study, key, values, extra)
    out = os.path.join(WORK, f"{name}_run")
    done = subprocess.run([SIGRAN, "study", study, "--out", out], capture_output=True, text=True, timeout=60)
    lines = done.stderr.strip().splitlines()
    if done.returncode != 2 or len(lines) != 1 or f"{name}.toml" not in lines[0] or expect not in lines[0]:
        fail(f"{name}: exit {done.returncode}, stderr {done.stderr!r}; expected exit 2 and one line naming "
             f"{name}.toml and {expect}")
    if os.path.exists(out):
        fail(f"{name}: {out} was created by a refused study")

# A value may set several keys together (the full box with its walls): checked, labelled, not run here.
study = os.path.join(WORK, "walls.toml")
write_study(study, "box.width", "[0.02, {box.width = 0.055, box.periodic_width = false}]")
dry = subprocess.run([SIGRAN, "study", study, "--dry-run"], capture_output=True, text=True, timeout=60)
if dry.returncode != 0 or "box.periodic_width=false_box.width=0.055" not in dry.stderr:
    fail(f"a table of keys as a value: exit {dry.returncode}, stderr {dry.stderr!r}")
write_study(study, "box.width", "[{box.width = 0.055, test.replicates = 2}]")
dry = subprocess.run([SIGRAN, "study", study, "--dry-run"], capture_output=True, text=True, timeout=60)
if dry.returncode != 2 or "test.replicates is set by the study itself" not in dry.stderr:
    fail(f"a reserved key in a table value: exit {dry.returncode}, stderr {dry.stderr!r}")

study = os.path.join(WORK, "rate.toml")
write_study(study, "shear.inertial_number", "[1e-3, 2e-3]")
out = os.path.join(WORK, "rate_run")
done = subprocess.run([SIGRAN, "study", study, "--out", out, "--jobs", "2"], capture_output=True, text=True,
                      timeout=600)
if done.returncode != 0:
    fail(f"study exited {done.returncode}: {done.stderr.strip()[-400:]}")
with open(os.path.join(out, "study.csv"), newline="") as f:
    rows = list(csv.DictReader(f))
if [r["value"] for r in rows] != ["0.001", "0.002"]:
    fail(f"study.csv values {[r['value'] for r in rows]}, expected 0.001 and 0.002")
for r in rows:
    point = os.path.join(out, f"shear.inertial_number={r['value']}")
    with open(os.path.join(point, "table3.csv"), newline="") as f:
        stats = {x["replicate"]: x for x in csv.DictReader(f)}
    for q in ("ratio", "phi_max_deg", "psi_max_deg", "phi_cv_deg"):
        for which in ("mean", "sd"):
            if abs(float(r[f"{q}_{which}"]) - float(stats[which][q])) > 1e-9 * max(1.0, abs(float(stats[which][q]))):
                fail(f"{r['value']}: {q} {which} {r[f'{q}_{which}']} in study.csv, {stats[which][q]} in the point")
    if r["replicates"] != "2":
        fail(f"{r['value']}: {r['replicates']} replicates, expected 2")
    with open(os.path.join(point, "replicates.json")) as f:
        fraction = json.load(f)["sample_solid_fraction"]
    if abs(float(r["solid_fraction_mean"]) - fraction["mean"]) > 1e-9 or not 0.5 < fraction["mean"] < 0.75:
        fail(f"{r['value']}: solid fraction {r['solid_fraction_mean']} in study.csv, {fraction} in the point")
with open(os.path.join(out, "study.md")) as f:
    if "Shift from shear.inertial_number = 0.001" not in f.read():
        fail("study.md has no shift table against the reference 0.001")
for name in ("study.md", "study.toml", "base.toml"):
    if not os.path.exists(os.path.join(out, name)):
        fail(f"no {name} in the study's directory")
if rows[0]["ratio_mean"] == rows[1]["ratio_mean"]:
    fail("the two points gave the same mean: the swept key did not reach the runs")
print("study: refusals, statistics and files checked")
