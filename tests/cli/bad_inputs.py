#!/usr/bin/python3
"""Bad inputs to `sigran shear` / `sigran resume`, each refused in one line, and nothing lost.

Usage: bad_inputs.py SIGRAN EXAMPLES_DIR WORKDIR [--markdown]

Every case runs against a run directory that already holds a finished result (a sentinel file): each
must exit non-zero with one line on stderr starting "sigran: error:" and naming what it is about (the
file, key or directory), and afterwards the sentinel directory must hold exactly the bytes it held.
--markdown prints the table of cases, exit statuses and messages (README, issue 6).
"""

import hashlib
import os
import shutil
import subprocess
import sys


def tree_digest(path):
    h = hashlib.sha256()
    for root, _, files in sorted(os.walk(path)):
        for f in sorted(files):
            p = os.path.join(root, f)
            h.update(p.encode())
            h.update(open(p, "rb").read())
    return h.hexdigest()


def main():
    sigran, examples, work = sys.argv[1], sys.argv[2], sys.argv[3]
    markdown = "--markdown" in sys.argv
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    quick = os.path.join(examples, "direct_shear_quick.toml")
    sentinel = os.path.join(work, "finished_run")
    os.makedirs(os.path.join(sentinel, "test_50kPa"))
    with open(os.path.join(sentinel, "test_50kPa", "shear.csv"), "w") as f:
        f.write("a finished result that must survive\n")
    syntax = os.path.join(work, "syntax.toml")
    with open(syntax, "w") as f:
        f.write("[box]\nlength = = 0.05\n")
    wrong_type = os.path.join(work, "wrong_type.toml")
    with open(wrong_type, "w") as f:
        f.write('[test]\nkind = "direct_shear"\n[box]\nlength = "long"\n')
    damaged = os.path.join(work, "damaged_run")
    os.makedirs(os.path.join(damaged, "checkpoint"))
    with open(quick) as src, open(os.path.join(damaged, "config.toml"), "w") as dst:
        # One series (not the example's replicates), whose prepared sample is the damaged file below.
        dst.write(src.read().replace("\nreplicates = 4", "\nreplicates = 1"))
    with open(os.path.join(damaged, "checkpoint", "sample.ckpt"), "wb") as f:
        f.write(b"SIGRANCK\x01\x00\x00\x00" + b"\x00" * 6)

    def shear(*sets, config=quick, out=sentinel, extra=()):
        cmd = [sigran, "shear", config, "--out", out, "--quiet"] + list(extra)
        for s in sets:
            cmd += ["--set", s]
        return cmd

    cases = [
        ("configuration file missing", shear(config=os.path.join(work, "nope.toml")), "nope.toml"),
        ("TOML syntax error", shear(config=syntax), "syntax.toml"),
        ("value of the wrong type", shear(config=wrong_type), "box.length"),
        ("unknown key (typo)", shear("box.lenght=0.05"), "box.lenght"),
        ("unknown section", shear("boxx.length=0.05"), "boxx"),
        ("override without '='", shear("box.length"), "box.length"),
        ("negative box length", shear("box.length=-0.05"), "box.length"),
        ("no normal stress", shear("test.normal_stresses=[]"), "normal_stresses"),
        ("negative normal stress", shear("test.normal_stresses=[-50e3]"), "normal_stresses"),
        ("a normal stress twice", shear("test.normal_stresses=[50e3, 50e3]"), "twice"),
        ("record interval above the displacement", shear("shear.record_interval=1e-2"), "record_interval"),
        ("lips thinner than the displacement", shear("box.wall_thickness=1e-3"), "wall_thickness"),
        ("periodic slice too narrow", shear("box.width=0.004"), "box.width"),
        ("sample lower than the shear plane", shear("sample.height=0.008"), "sample.height"),
        ("count and height both given", shear("sample.count=1000"), "sample.count"),
        ("size table not increasing", shear("sample.sizes={ diameters = [1e-3, 2e-3], passing = [0.5, 0.2] }"),
         "sample.sizes"),
        ("unknown servo", shear('consolidation.servo="pid"'), "consolidation.servo"),
        ("inertial number 1 or more", shear("shear.inertial_number=2"), "inertial_number"),
        ("velocity and inertial number both", shear("shear.velocity=0.1"), "velocity"),
        ("Poisson ratio out of range", shear("grain.poisson_ratio=0.6"), "grain.poisson_ratio"),
        ("pour stiffer than the grain", shear("sample.deposition_youngs_modulus=1e12"), "deposition_youngs_modulus"),
        ("frame interval above the displacement", shear("micro.frame_interval=1"), "micro.frame_interval"),
        ("more memory than the machine has", shear("sample.count=100000000",
                                                   config=os.path.join(examples, "direct_shear_paper.toml")),
         "memory"),
        ("run directory exists (no --force)", shear(), "exists"),
        ("unknown command-line option", [sigran, "shear", quick, "--no-such-option"], "no-such-option"),
        ("thread count out of range", [sigran, "shear", quick, "--threads", "-3"], "threads"),
        ("resume of a directory that is not a run", [sigran, "resume", os.path.join(work, "nowhere")], "config.toml"),
        ("resume from a damaged checkpoint", [sigran, "resume", damaged, "--quiet"], "sample.ckpt"),
    ]
    before = tree_digest(sentinel)
    rows, failures = [], []
    for name, cmd, must_name in cases:
        # A refusal takes well under a second; a bad input that gets through would run a series.
        r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), timeout=120)
        err = r.stderr.strip().splitlines()
        line = err[-1] if err else ""
        ok = r.returncode != 0 and line.startswith("sigran: error:") and must_name in line and \
            sum(1 for l in err if l.startswith("sigran: error:")) == 1
        rows.append((name, r.returncode, line.replace(work + "/", "").replace("|", "\\|")))
        if not ok:
            failures.append(f"{name}: exit {r.returncode}, stderr: {r.stderr!r}")
    if tree_digest(sentinel) != before:
        failures.append("the finished run directory was changed by a refused command")
    if markdown:
        print("| bad input | exit | message |\n|---|---|---|")
        for name, code, line in rows:
            print(f"| {name} | {code} | `{line}` |")
    if failures:
        print("bad_inputs: " + "\n  ".join(failures), file=sys.stderr)
        sys.exit(1)
    print(f"bad_inputs: {len(cases)} bad inputs refused in one line each; the finished run is untouched")


if __name__ == "__main__":
    main()
