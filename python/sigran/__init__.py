"""SiGran from Python: scenarios and simulations (the compiled module), and lab tests run and read back.

    import sigran
    scene = sigran.load_scenario("examples/two_sphere_impact.toml")
    sim = scene.simulation
    sim.run(1000)                  # steps
    x = sim.positions              # numpy (n, 3), m
    c = sim.contacts()             # dict of numpy arrays: i, j, normal_force_N, ...
    out = sigran.run_test("examples/direct_shear_quick.toml", "runs/quick")
    series = sigran.read_series(out)   # summary.json and every test's curves as numpy arrays

Units are SI throughout (m, s, kg, N, Pa, J); the files' own units are in their column names.
"""

import json
import os
import pathlib
import shutil
import subprocess

import numpy

from ._sigran import ConfigError, Scenario, Simulation, load_scenario, parse_scenario

try:
    from . import _paths
except ImportError:  # the package copied without the build's paths file
    _paths = None

__all__ = ["ConfigError", "RunError", "Scenario", "Simulation", "load_scenario", "parse_scenario", "program",
           "run_test", "run_scenario", "read_csv", "read_series"]


class RunError(RuntimeError):
    """The sigran program failed; the message is its one-line error."""


def program():
    """The sigran executable: $SIGRAN_PROGRAM, else the one this package was built with, else PATH's."""
    candidates = [os.environ.get("SIGRAN_PROGRAM"), _paths.PROGRAM if _paths else None, shutil.which("sigran")]
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    raise RunError("the sigran program was not found: set SIGRAN_PROGRAM to its path")


def _run(arguments):
    done = subprocess.run([program()] + arguments, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        lines = [l for l in done.stderr.splitlines() if l.strip()]
        raise RunError(lines[-1] if lines else "sigran exited with status %d" % done.returncode)
    return done.stdout


def run_test(config, out, overrides=(), replicates=None, threads=None, force=False, resume=False):
    """Runs a lab test file (direct shear series, oedometer, triaxial: `sigran test`) into the folder out.

    overrides: "key.path=value" strings, as --set. Returns out as a pathlib.Path. Raises RunError with
    the program's one-line reason on bad input or a failed run.
    """
    out = pathlib.Path(out)
    if resume:
        _run(["resume", str(out), "--quiet"])
        return out
    args = ["test", str(config), "--out", str(out), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    if replicates is not None:
        args += ["--replicates", str(int(replicates))]
    if threads is not None:
        args += ["--threads", str(int(threads))]
    if force:
        args.append("--force")
    _run(args)
    return out


def run_scenario(scenario, out, overrides=(), force=False):
    """Runs a scenario file (`sigran run`) into the folder out; returns out as a pathlib.Path."""
    out = pathlib.Path(out)
    args = ["run", str(scenario), "--out", str(out), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    if force:
        args.append("--force")
    _run(args)
    return out


def read_csv(path):
    """A CSV file of SiGran's (a header of names with units) as a dict of numpy float arrays."""
    data = numpy.genfromtxt(path, delimiter=",", names=True, dtype=float, encoding="utf-8")
    data = numpy.atleast_1d(data)
    return {name: numpy.asarray(data[name]) for name in data.dtype.names}


def read_series(directory):
    """A direct shear series' results: its summary.json, and per test (by normal stress in kPa) the
    shear and consolidation records as dicts of numpy arrays and its result.json."""
    directory = pathlib.Path(directory)
    summary = json.loads((directory / "summary.json").read_text())
    tests = {}
    for test in summary["tests"]:
        folder = directory / pathlib.Path(test["curve_csv"]).parent
        entry = {"shear": read_csv(directory / test["curve_csv"]), "summary": test}
        if (folder / "consolidation.csv").exists():
            entry["consolidation"] = read_csv(folder / "consolidation.csv")
        if (folder / "result.json").exists():
            entry["result"] = json.loads((folder / "result.json").read_text())
        tests[test["normal_stress_kpa"]] = entry
    return {"summary": summary, "tests": tests}
