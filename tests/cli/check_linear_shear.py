#!/usr/bin/python3
"""A direct shear test with the linear spring-dashpot contacts (contact.model = "linear") through the
`sigran` program: a tiny sample consolidated to 100 kPa and sheared 1 mm. Checks what must hold whatever
the contact law: the consolidation held, no particle lost, the stress ratio rising above 0.3 (a sheared
granular sample), and the energy books closing within 0.1 % of the boundary work at every row (they close
to round-off in the integrator's arithmetic: docs/physics.md). Exit 1 on a failure.

Usage: check_linear_shear.py SIGRAN CONFIG WORKDIR
"""

import csv
import json
import os
import shutil
import subprocess
import sys

SETS = ["box.width=0.01", "box.length=0.02", "box.lower_height=0.006", "sample.height=0.012",
        "shear.displacement=1e-3", "test.normal_stresses=[100e3]", 'contact.model="linear"',
        "contact.normal_stiffness=2e5", "sample.deposition_youngs_modulus=0", "contact.damping_ratio=0.5",
        "micro.enabled=false"]


def fail(message):
    print(f"check_linear_shear: {message}", file=sys.stderr)
    sys.exit(1)


def main():
    sigran, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
    shutil.rmtree(work, ignore_errors=True)
    cmd = [sigran, "shear", config, "--quiet", "--replicates", "1", "--threads", "1", "--out", work]
    for s in SETS:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    if r.returncode != 0:
        fail(f"exit {r.returncode}\n{r.stderr}")
    result = json.load(open(os.path.join(work, "test_100kPa", "result.json")))
    if result.get("lost_particles", 0) != 0:
        fail(f"lost particles: {result}")
    windows = list(csv.DictReader(open(os.path.join(work, "test_100kPa", "consolidation.csv"))))
    if abs(float(windows[-1]["mean_stress_Pa"]) / 100e3 - 1) > 0.01:
        fail(f"consolidation ended at {windows[-1]['mean_stress_Pa']} Pa")
    rows = list(csv.DictReader(open(os.path.join(work, "test_100kPa", "shear.csv"))))
    worst = 0.0
    for row in rows[1:]:
        work_j = abs(float(row["boundary_work_J"]))
        if work_j > 0:
            worst = max(worst, abs(float(row["closure_error_J"])) / work_j)
    if worst > 1e-3:
        fail(f"energy books close only within {worst:.2e} of the boundary work")
    peak = max(float(row["stress_ratio"]) for row in rows)
    if peak < 0.3:
        fail(f"stress ratio at most {peak}")
    print(f"check_linear_shear: {len(rows)} rows, peak stress ratio {peak:.3f}, closure within {worst:.1e}")


if __name__ == "__main__":
    main()
