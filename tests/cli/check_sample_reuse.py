#!/usr/bin/python3
"""A prepared sample reused through the program (`sigran shear --sample DIR`): the tests started from another
run's sample give the same bytes as the tests of one series, and a sample made otherwise, replicates or a
directory without a sample are refused with one line and exit 2, before anything is written.

Usage: check_sample_reuse.py SIGRAN QUICK_TOML WORKDIR. Exit 0 when every check holds.
"""

import os
import shutil
import subprocess
import sys

SIGRAN, CONFIG, WORK = sys.argv[1:4]
TINY = ["--set", "box.width=0.01", "--set", "grain.youngs_modulus=5e8", "--set", "box.length=0.02",
        "--set", "box.lower_height=0.006", "--set", "sample.height=0.012", "--set", "shear.displacement=0.5e-3",
        "--set", "micro.enabled=false", "--quiet", "--threads", "1"]


def fail(message):
    print(f"check_sample_reuse: {message}", file=sys.stderr)
    sys.exit(1)


def run(out, *extra):
    replicates = [] if "--replicates" in extra else ["--replicates", "1"]
    return subprocess.run([SIGRAN, "shear", CONFIG, "--out", out] + TINY + replicates + list(extra),
                          capture_output=True, text=True)


def read(path):
    with open(path, "rb") as f:
        return f.read()


shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
series, first, reused = (os.path.join(WORK, name) for name in ("series", "first", "reused"))
for out, stresses in ((series, "[100e3, 150e3]"), (first, "[100e3]")):
    p = run(out, "--set", f"test.normal_stresses={stresses}")
    if p.returncode != 0:
        fail(f"{out}: exit {p.returncode}: {p.stderr.strip()}")
p = run(reused, "--set", "test.normal_stresses=[150e3]", "--sample", first)
if p.returncode != 0:
    fail(f"--sample: exit {p.returncode}: {p.stderr.strip()}")
if "the prepared sample of" not in p.stdout or "layer" in p.stderr:
    fail(f"--sample prepared a sample of its own:\n{p.stdout}{p.stderr}")
for name in ("sample.json", "test_150kPa/shear.csv", "test_150kPa/consolidation.csv"):
    if read(os.path.join(reused, name)) != read(os.path.join(series, name)):
        fail(f"{name} of the reused sample differs from the series' own")
# A resume of the new run reads its own copy of the sample, not the other directory's.
if not os.path.isfile(os.path.join(reused, "checkpoint", "sample.ckpt")):
    fail("the reused sample is not in the run's own checkpoint/")

refused = os.path.join(WORK, "refused")
for extra, expect in ((["--set", "box.width=0.012", "--sample", first], "key 'box.width': 0.01 there, 0.012 here"),
                      (["--set", "sample.seed=2", "--sample", first], "key 'sample.seed'"),
                      (["--replicates", "2", "--sample", first], "key 'test.replicates'"),
                      (["--sample", os.path.join(WORK, "nothing")], "no prepared sample there"),
                      (["--sample", refused], "this run's own directory")):
    p = run(refused, *extra)
    lines = p.stderr.strip().splitlines()
    if p.returncode != 2 or len(lines) != 1 or expect not in lines[0] or not lines[0].startswith("sigran: error: "):
        fail(f"{extra}: exit {p.returncode}, stderr {p.stderr!r}; expected one line with {expect!r} and exit 2")
    if os.path.exists(refused):
        fail(f"{extra}: refused, but {refused} was written")
# Its own directory as the sample, with --force: refused before its checkpoints are cleared.
p = run(first, "--sample", first, "--force")
if p.returncode != 2 or "this run's own directory" not in p.stderr:
    fail(f"--sample of the run's own directory: exit {p.returncode}, {p.stderr!r}")
if not os.path.isfile(os.path.join(first, "checkpoint", "sample.ckpt")):
    fail("--sample of the run's own directory cleared its prepared sample")
print("check_sample_reuse: the reused sample gives the series' bytes; 6 kinds of bad --sample refused")
