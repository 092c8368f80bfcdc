#!/usr/bin/python3
"""A triaxial series through the `sigran` program: a small cubical cell at two confining stresses on one
sample, its envelope checked against an independent fit, then the same series stopped with SIGTERM in its
second test and resumed, which must give every result file byte for byte.

Usage: check_triaxial_series.py SIGRAN CONFIG WORKDIR

Checks: each test in test_<stress>kPa/ holds its own sigma_3 (side walls within 2 % on every row); both
tests start from the same sample (the series' sample.json and theirs agree); triaxial_series.csv's s and
t are those of its peak ratios; the envelope in triaxial_envelope.json is the line through the two peaks
in the s-t plane (numpy's fit: phi' = asin(slope), c' = intercept / cos(phi'), to 1e-9). Exit 1 on a
failure.
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy

from lab_check import LabCheck

STRESSES = [50e3, 200e3]
SETS = ["box.length=0.012", "box.width=0.012", "box.lower_height=0.018", "sample.height=0.012",
        "sample.size_scale=1.0", "grain.youngs_modulus=5e8", "triaxial.axial_strain=0.03",
        "triaxial.confining_stress=[%g, %g]" % tuple(STRESSES)]
CHECK = LabCheck("check_triaxial_series", SETS)
FILES = ["triaxial_series.csv", "test_50kPa/triaxial.csv", "test_200kPa/triaxial.csv",
         "test_200kPa/triaxial_consolidation.csv"]




def main():
    sigran, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
    env = CHECK.start(work)
    ref = CHECK.reference(sigran, config, work, env)
    sample = json.load(open(os.path.join(ref, "sample.json")))
    for s3 in STRESSES:
        folder = os.path.join(ref, "test_%gkPa" % (s3 / 1e3))
        if json.load(open(os.path.join(folder, "sample.json"))) != sample:
            CHECK.fail(f"{folder} did not start from the series' sample")
        for row in list(csv.DictReader(open(os.path.join(folder, "triaxial.csv"))))[1:]:
            if abs(float(row["sigma_3_Pa"]) / s3 - 1) > 0.02:
                CHECK.fail(f"{folder}: sigma_3 {row['sigma_3_Pa']} Pa at eps_a {row['axial_strain']}")
    tests = list(csv.DictReader(open(os.path.join(ref, "triaxial_series.csv"))))
    if [float(t["sigma_3_Pa"]) for t in tests] != STRESSES:
        CHECK.fail(f"triaxial_series.csv lists {[t['sigma_3_Pa'] for t in tests]}")
    s = numpy.array([float(t["s_peak_Pa"]) for t in tests])
    t_ = numpy.array([float(t["t_peak_Pa"]) for t in tests])
    for t, si, ti in zip(tests, s, t_):
        ratio, s3 = float(t["peak_ratio"]), float(t["sigma_3_Pa"])
        if abs(si - 0.5 * s3 * (ratio + 1)) > 1e-6 * si or abs(ti - 0.5 * s3 * (ratio - 1)) > 1e-6 * si:
            CHECK.fail(f"s, t of {s3} Pa are not those of its peak ratio {ratio}")
    slope, intercept = numpy.polyfit(s, t_, 1)
    phi = math.asin(slope)
    env_json = json.load(open(os.path.join(ref, "triaxial_envelope.json")))
    peak = env_json["peak"]
    if abs(peak["friction_angle_deg"] - math.degrees(phi)) > 1e-9 * 30 or \
            abs(peak["cohesion_pa"] - intercept / math.cos(phi)) > 1e-6 * abs(s[0]):
        CHECK.fail(f"peak envelope {peak} against phi' {math.degrees(phi)} deg, c' {intercept / math.cos(phi)} Pa")

    stopped = os.path.join(work, "sigterm")
    log = open(os.path.join(work, "sigterm.log"), "w")
    p = subprocess.Popen(CHECK.command(sigran, config, stopped, ["--checkpoint-minutes", "0.001", "--quiet"]), env=env,
                         stdout=log, stderr=subprocess.STDOUT)
    mark = os.path.join(stopped, "test_200kPa", "checkpoint", "triaxial.ckpt")
    while p.poll() is None and not os.path.exists(mark):
        time.sleep(0.05)
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=600)
    if p.returncode != 128 + signal.SIGTERM:
        CHECK.fail(f"SIGTERM in the second test: exit {p.returncode}, expected {128 + signal.SIGTERM}")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0 or "triaxial: resuming from" not in r.stdout:
        CHECK.fail(f"resume: exit {r.returncode}\n{r.stdout}{r.stderr}")
    CHECK.same_bytes(ref, stopped, FILES)
    print(f"check_triaxial_series: peak envelope phi' {peak['friction_angle_deg']:.2f} deg, "
          f"c' {peak['cohesion_pa'] / 1e3:.2f} kPa; resumed to the same bytes")


if __name__ == "__main__":
    main()
