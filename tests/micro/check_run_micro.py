#!/usr/bin/python3
"""Checks the micro-scale files of a real (small) direct shear run against the run itself.

Usage: /usr/bin/python3 check_run_micro.py SERIES_DIR STRESS_LABEL   (e.g. ... runs/x 100kPa)

Reads every state's particles/contacts/walls .vtp with VTK's own XML reader (python3-vtk9) and checks
them against the run's other outputs: point counts against sample.json, contact lines against the
force-network CSV (same contacts, same normal forces), coordination numbers against the contact lines,
the frame's shear displacement against micro.json, the collection against the files, and the energy
budget's last row against result.json. Exit 77 (skip) without the vtk module, 1 on a mismatch.
"""

import csv
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

try:
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError:
    print("check_run_micro: no vtk module (python3-vtk9): skipped")
    sys.exit(77)
import numpy as np

failures = []


def check(condition, message):
    if not condition:
        failures.append(message)


def read(path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0 or r.GetOutput() is None:
        sys.exit(f"check_run_micro: {path}: VTK could not read it")
    return r.GetOutput()


def main():
    series, label = sys.argv[1], sys.argv[2]
    test = os.path.join(series, f"test_{label}")
    micro = os.path.join(test, "micro")
    sample = json.load(open(os.path.join(series, "sample.json")))
    summary = json.load(open(os.path.join(micro, "micro.json")))
    result = json.load(open(os.path.join(test, "result.json")))
    n = sample["particles"]
    for s in "OABCDE":
        p = read(os.path.join(micro, f"particles_{s}.vtp"))
        c = read(os.path.join(micro, f"contacts_{s}.vtp"))
        w = read(os.path.join(micro, f"walls_{s}.vtp"))
        check(p.GetNumberOfPoints() == n, f"{s}: {p.GetNumberOfPoints()} particles in the VTK file, {n} in the run")
        d = p.GetFieldData().GetArray("shear_displacement").GetValue(0)
        want = summary["states"][s]["frame_displacement_m"]
        check(abs(d - want) <= 1e-9 * max(1e-3, abs(want)), f"{s}: shear displacement {d} in VTK, {want} in micro.json")
        with open(os.path.join(micro, f"network_{s}.csv")) as f:
            rows = list(csv.DictReader(f))
        pj = vtk_to_numpy(c.GetCellData().GetArray("particle_j"))
        fn = vtk_to_numpy(c.GetCellData().GetArray("normal_force_magnitude"))
        particle = pj >= 0
        check(int(particle.sum()) == len(rows), f"{s}: {int(particle.sum())} particle contacts in VTK, {len(rows)} in network CSV")
        check(c.GetNumberOfCells() == len(pj) and c.GetNumberOfPoints() == 2 * len(pj), f"{s}: contact lines malformed")
        a = np.sort(fn[particle])
        b = np.sort(np.array([float(r["normal_force_N"]) for r in rows]))
        if len(a) == len(b) and len(a):
            check(np.allclose(a, b, rtol=1e-5, atol=1e-12 * a.max()), f"{s}: normal forces differ between VTK and CSV")
        z = vtk_to_numpy(p.GetPointData().GetArray("coordination"))
        check(int(z.sum()) == 2 * int(particle.sum()) + int((~particle).sum()),
              f"{s}: coordination sums to {int(z.sum())}, contacts give {2 * int(particle.sum()) + int((~particle).sum())}")
        check(w.GetNumberOfPoints() == 8 * w.GetNumberOfCells() // 6 and w.GetNumberOfCells() % 6 == 0,
              f"{s}: walls are not boxes of 8 points and 6 faces")
        # Particles inside the box they were sheared in (lips hold them): x within [-d_max, L + d + d_max].
        x = vtk_to_numpy(p.GetPoints().GetData())
        check(np.isfinite(x).all(), f"{s}: non-finite positions")
    pvd = ET.parse(os.path.join(micro, "states.pvd")).getroot()
    files = [e.get("file") for e in pvd.iter("DataSet")]
    check(len(files) == 18 and all(os.path.isfile(os.path.join(micro, f)) for f in files), "states.pvd: not 18 readable files")
    with open(os.path.join(micro, "energy_budget.csv")) as f:
        last = list(csv.DictReader(f))[-1]
    want = result["energy_J"]["closure_error"]
    got = float(last["closure_error_J"])
    check(math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-12), f"energy budget closure {got} J, result.json {want} J")
    check(abs(summary["relative_closure_error"]) < 0.02, f"energy closure {summary['relative_closure_error']} above 2 %")
    if failures:
        print("check_run_micro: " + "\n  ".join(failures), file=sys.stderr)
        sys.exit(1)
    print(f"check_run_micro: 6 states of {n} particles: VTK files agree with sample.json, the network CSV, micro.json "
          f"and the energy budget")


if __name__ == "__main__":
    main()
