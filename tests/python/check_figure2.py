#!/usr/bin/python3
"""examples/python/figure2.py end to end: a small direct shear test run through the Python package, its
figure written, and what the package reads back consistent with the series' own summary (the states'
displacements at their row indices, the printed angles equal to summary.json's).
Usage: check_figure2.py SOURCE_DIR RUN_DIR (PYTHONPATH at the build tree's python/ folder)."""

import json
import os
import pathlib
import subprocess
import sys

import sigran

source, run = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
small = ["box.width=0.01", "grain.youngs_modulus=5e8", "box.length=0.02", "box.lower_height=0.006",
         "sample.height=0.012", "shear.displacement=1e-3", "test.normal_stresses=[100e3]", "test.threads=1"]
args = [sys.executable, str(source / "examples" / "python" / "figure2.py"), str(run),
        "--run", str(source / "examples" / "direct_shear_quick.toml")]
for s in small:
    args += ["--set", s]
out = subprocess.run(args, stdout=subprocess.PIPE, text=True, check=True).stdout
print(out, end="")
png = run / "figure2_from_python.png"
assert png.stat().st_size > 10000, "no figure"
summary = json.loads((run / "summary.json").read_text())
series = sigran.read_series(run)
assert sorted(series["tests"]) == [100], series["tests"].keys()
test = series["tests"][100]
for state in test["summary"]["states"]:
    x_mm = 1e3 * test["shear"]["shear_displacement_m"][state["index"]]
    assert abs(x_mm - state["shear_displacement_mm"]) < 1e-5, (state, x_mm)
s = summary["tests"][0]["sigran"]
expected = "100 kPa: peak ratio %.3f, phi'_max %.1f deg" % (s["ratio"], s["phi_max_deg"])
assert expected in out, (expected, out)
print("figure2.py: the figure written and its numbers those of summary.json")
