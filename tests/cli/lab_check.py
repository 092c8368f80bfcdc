"""What the command-line checks of the lab tests share (check_oedometer.py, check_triaxial.py,
check_triaxial_series.py, check_lab_replicates.py): the one-line failure, the `sigran test` command
with a check's overrides, a fresh work folder with its single-threaded environment, and the
uninterrupted reference run, and the byte comparison of a resumed run's files."""

import os
import shutil
import subprocess
import sys


class LabCheck:
    def __init__(self, name, sets):
        self.name, self.sets = name, list(sets)

    def fail(self, message):
        print(f"{self.name}: {message}", file=sys.stderr)
        sys.exit(1)

    def command(self, sigran, config, out, extra=()):
        cmd = [sigran, "test", config, "--threads", "1", "--out", out]
        for s in self.sets:
            cmd += ["--set", s]
        return cmd + list(extra)

    def start(self, work):
        """A fresh work folder; the environment of every run (one OpenMP thread)."""
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        return dict(os.environ, OMP_NUM_THREADS="1")

    def reference(self, sigran, config, work, env, extra=()):
        """The uninterrupted run into WORK/uninterrupted; fails the check when it fails."""
        ref = os.path.join(work, "uninterrupted")
        r = subprocess.run(self.command(sigran, config, ref, ["--quiet"] + list(extra)), env=env,
                           capture_output=True, text=True)
        if r.returncode != 0:
            self.fail(f"run: exit {r.returncode}\n{r.stdout}{r.stderr}")
        return ref

    def same_bytes(self, a, b, files):
        for f in files:
            with open(os.path.join(a, f), "rb") as x, open(os.path.join(b, f), "rb") as y:
                if x.read() != y.read():
                    self.fail(f"{f} differs between the uninterrupted and the resumed run")
