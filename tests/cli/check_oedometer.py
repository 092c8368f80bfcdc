#!/usr/bin/python3
"""The oedometer test through the `sigran` program: a small load path run uninterrupted, then the same run
stopped with SIGTERM in its second load step and resumed, which must give oedometer.csv byte for byte.

Usage: check_oedometer.py SIGRAN CONFIG WORKDIR

Checks on the uninterrupted run (what a granular sample in a rigid ring must do, not reference numbers):
every step held within 1 % of its stress; the void ratio falls at every loading step and rises at the
unloading one, but not back to its value at the same stress on the way up (compaction is irreversible);
the loading moduli grow with the stress; the unloading modulus exceeds the loading one over the same
range; oedometer.json's indices are positive. Exit 1 on a failure.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time

from lab_check import LabCheck

SETS = ["box.width=0.01", "grain.youngs_modulus=5e8", "box.length=0.02", "box.lower_height=0.006",
        "sample.height=0.012", "oedometer.stresses=[50e3, 100e3, 200e3, 100e3]"]
CHECK = LabCheck("check_oedometer", SETS)


def main():
    sigran, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
    env = CHECK.start(work)
    ref = CHECK.reference(sigran, config, work, env)
    rows = list(csv.DictReader(open(os.path.join(ref, "oedometer.csv"))))
    if len(rows) != 4:
        CHECK.fail(f"{len(rows)} rows, expected 4")
    s = [float(x["stress_Pa"]) for x in rows]
    t = [float(x["target_stress_Pa"]) for x in rows]
    e = [float(x["void_ratio"]) for x in rows]
    for k in range(4):
        if abs(s[k] / t[k] - 1) > 0.01:
            CHECK.fail(f"step {k}: {s[k]} Pa held for a target of {t[k]} Pa")
    if not (e[0] > e[1] > e[2]):
        CHECK.fail(f"void ratio does not fall under loading: {e}")
    if not (e[1] > e[3] > e[2]):
        CHECK.fail(f"unloading to 100 kPa should rebound part of the compaction: {e}")
    summary = json.load(open(os.path.join(ref, "oedometer.json")))
    m = summary["constrained_modulus_pa"]
    if not (0 < m[0] < m[1]):
        CHECK.fail(f"loading moduli should grow with the stress: {m}")
    if not m[2] > m[1]:
        CHECK.fail(f"the unloading modulus (200 -> 100 kPa) should exceed the loading one (100 -> 200 kPa): {m}")
    if not (summary["compression_index"] > 0 and summary["swelling_index"] > 0):
        CHECK.fail(f"indices: {summary}")

    # Stopped in its second step (checkpoints every 0.06 s of wall time), then resumed.
    stopped = os.path.join(work, "sigterm")
    p = subprocess.Popen(CHECK.command(sigran, config, stopped, ["--checkpoint-minutes", "0.001"]), env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err = ""
    for line in p.stderr:
        err += line
        if "load to 100 kPa" in line:
            time.sleep(0.3)
            p.send_signal(signal.SIGTERM)
            break
    out, rest = p.communicate(timeout=600)
    if p.returncode != 128 + signal.SIGTERM:
        CHECK.fail(f"SIGTERM: exit {p.returncode}, expected {128 + signal.SIGTERM}\n{err + rest}")
    if not os.path.exists(os.path.join(stopped, "checkpoint", "oedometer.ckpt")):
        CHECK.fail("SIGTERM: no checkpoint of the test in progress")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        CHECK.fail(f"resume: exit {r.returncode}\n{r.stderr}")
    if "oedometer: resuming from" not in r.stdout:
        CHECK.fail(f"resume did not start from the checkpoint:\n{r.stdout}")
    CHECK.same_bytes(ref, stopped, ["oedometer.csv", "oedometer_windows.csv"])
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0 or "complete before" not in r.stdout:
        CHECK.fail(f"a second resume of a complete run: exit {r.returncode}\n{r.stdout}{r.stderr}")
    print(f"check_oedometer: void ratios {', '.join(f'{x:.4f}' for x in e)}; moduli "
          f"{', '.join(f'{x / 1e6:.3g}' for x in m)} MPa; resumed to the same bytes")


if __name__ == "__main__":
    main()
