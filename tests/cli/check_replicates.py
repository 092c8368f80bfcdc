#!/usr/bin/python3
"""Replicates through the program: a tiny series run as 2 replicates in parallel processes, its statistics
recomputed here from each replicate's own table, and the same replicates stopped (SIGTERM) and resumed.

Usage: check_replicates.py SIGRAN QUICK_TOML WORKDIR. Exit 0 when every check holds.
"""

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time

SIGRAN, CONFIG, WORK = sys.argv[1:4]
TINY = ["--set", "box.width=0.01", "--set", "grain.youngs_modulus=5e8", "--set", "box.length=0.02", "--set", "box.lower_height=0.006", "--set", "sample.height=0.012",
        "--set", "shear.displacement=1.5e-3", "--set", "test.normal_stresses=[50e3,100e3]",
        "--set", "micro.enabled=false"]


def fail(message):
    print(f"check_replicates: {message}", file=sys.stderr)
    sys.exit(1)


def command(out):
    return [SIGRAN, "shear", CONFIG, "--replicates", "2", "--jobs", "2", "--quiet", "--out", out] + TINY


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
straight = os.path.join(WORK, "straight")
done = subprocess.run(command(straight), capture_output=True, text=True, timeout=600)
if done.returncode != 0:
    fail(f"replicate run exited {done.returncode}: {done.stderr.strip()[-400:]}")

# Each replicate is a series of its own with its own seed.
for k in (1, 2):
    with open(os.path.join(straight, f"replicate_{k}", "config.toml")) as f:
        if f"seed = {k}" not in f.read():
            fail(f"replicate_{k}/config.toml does not hold seed = {k}")

# The statistics, recomputed from the replicates' own result.json (8 significant digits).
table = rows(os.path.join(straight, "table3.csv"))
KEYS = {"ratio": "peak_stress_ratio", "phi_max_deg": "phi_max_deg", "psi_max_deg": "psi_max_deg",
        "phi_cv_deg": "phi_cv_deg"}
for stress in ("50", "100"):
    values = []
    for k in (1, 2):
        with open(os.path.join(straight, f"replicate_{k}", f"test_{stress}kPa", "result.json")) as f:
            result = json.load(f)
        values.append({q: float(result[key]) for q, key in KEYS.items()})
    if values[0] == values[1]:
        fail(f"the two replicates at {stress} kPa are identical: the seeds did not differ")
    mean = {r["replicate"]: r for r in table if r["normal_stress_kpa"] == stress}
    for q in ("ratio", "phi_max_deg", "psi_max_deg", "phi_cv_deg"):
        a, b = values[0][q], values[1][q]
        expect_mean, expect_sd = (a + b) / 2, abs(a - b) / math.sqrt(2)
        got_mean, got_sd = float(mean["mean"][q]), float(mean["sd"][q])
        # Rounding to 8 significant digits: errors up to 5e-9 of the value.
        if abs(got_mean - expect_mean) > 1e-7 * max(1.0, abs(expect_mean)):
            fail(f"{stress} kPa {q}: mean {got_mean}, the replicates give {expect_mean}")
        if abs(got_sd - expect_sd) > 1e-7 * max(1.0, abs(expect_mean)):
            fail(f"{stress} kPa {q}: sd {got_sd}, the replicates give {expect_sd}")
# The samples' solid fraction, from each replicate's sample.json (its mean at 10 digits in replicates.json).
fractions = []
for k in (1, 2):
    with open(os.path.join(straight, f"replicate_{k}", "sample.json")) as f:
        fractions.append(float(json.load(f)["solid_fraction"]))
with open(os.path.join(straight, "replicates.json")) as f:
    got = json.load(f)["sample_solid_fraction"]
if abs(got["mean"] - sum(fractions) / 2) > 1e-9 or abs(got["sd"] - abs(fractions[0] - fractions[1]) / math.sqrt(2)) > 1e-9:
    fail(f"replicates.json sample_solid_fraction {got}, the replicates' sample.json give {fractions}")
for name in ("table3.md", "replicates.json", "summary.json", "envelopes.csv"):
    if not os.path.exists(os.path.join(straight, name)):
        fail(f"no {name} in the replicate run")

# Stopped once the first replicate is shearing, then resumed: the same table, byte for byte.
stopped = os.path.join(WORK, "stopped")
proc = subprocess.Popen(command(stopped), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
log = os.path.join(stopped, "replicate_1.log")
deadline = time.time() + 300
while time.time() < deadline:
    if os.path.exists(log) and "sample:" in open(log).read():
        break
    if proc.poll() is not None:
        fail(f"the replicate run ended before it could be stopped (exit {proc.returncode})")
    time.sleep(0.1)
time.sleep(1.0)
proc.send_signal(signal.SIGTERM)
out, err = proc.communicate(timeout=300)
if proc.returncode != 128 + signal.SIGTERM:
    fail(f"stopped replicate run exited {proc.returncode}, expected {128 + signal.SIGTERM}: {err.strip()[-400:]}")
if "sigran resume" not in err:
    fail(f"the stop does not say how to continue: {err.strip()[-400:]}")
resumed = subprocess.run([SIGRAN, "resume", stopped, "--quiet"], capture_output=True, text=True, timeout=600)
if resumed.returncode != 0:
    fail(f"resume exited {resumed.returncode}: {resumed.stderr.strip()[-400:]}")
with open(os.path.join(straight, "table3.csv"), "rb") as a, open(os.path.join(stopped, "table3.csv"), "rb") as b:
    if a.read() != b.read():
        fail("the resumed replicates' table3.csv differs from the uninterrupted one")
print("replicates: statistics and resume checked")
