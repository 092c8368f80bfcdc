#!/usr/bin/python3
"""`sigran run` stopped and resumed: a scenario run uninterrupted, then the same run stopped with SIGTERM
(expects exit 143, the "continue with: sigran resume DIR" line and checkpoint/run.ckpt), resumed with
`sigran resume DIR`: series.csv, trajectory.csv and final_particles.csv must equal the uninterrupted
run's byte for byte, and the checkpoint must be gone. A resume of a complete run is refused (exit 2), and
a fresh run forced (--force) into a stopped run's directory removes that run's checkpoint.

Usage: check_run_resume.py SIGRAN SCENARIO WORKDIR [--set key=value ...]
"""

import os
import shutil
import signal
import subprocess
import sys
import time


def fail(message):
    print(f"check_run_resume: {message}", file=sys.stderr)
    sys.exit(1)


def main():
    sigran, scenario, work = sys.argv[1], sys.argv[2], sys.argv[3]
    sets = sys.argv[4:]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    ref, stopped = os.path.join(work, "uninterrupted"), os.path.join(work, "sigterm")
    base = [sigran, "run", scenario, "--threads", "1"] + sets
    t0 = time.time()
    r = subprocess.run(base + ["--out", ref, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"run: exit {r.returncode}\n{r.stderr}")
    took = time.time() - t0
    p = subprocess.Popen(base + ["--out", stopped, "--checkpoint-minutes", "0.001"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5 * took)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=600)
    if p.returncode != 128 + signal.SIGTERM:
        fail(f"SIGTERM after {0.5 * took:.1f} s: exit {p.returncode}, expected {128 + signal.SIGTERM}\n{err}")
    if f"continue with: sigran resume {stopped}" not in err:
        fail(f"no resume hint:\n{err}")
    if not os.path.exists(os.path.join(stopped, "checkpoint", "run.ckpt")):
        fail("no checkpoint/run.ckpt after the stop")
    # A fresh run forced into a stopped run's directory must not leave that run's checkpoint behind.
    forced = os.path.join(work, "forced")
    shutil.copytree(stopped, forced)
    r = subprocess.run(base + ["--out", forced, "--force", "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0 or os.path.exists(os.path.join(forced, "checkpoint")):
        fail(f"a run forced into a stopped run's directory: exit {r.returncode}, its checkpoint left behind?\n{r.stderr}")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"resume: exit {r.returncode}\n{r.stderr}")
    compared = [f for f in ["series.csv", "trajectory.csv", "final_particles.csv"]
                if os.path.exists(os.path.join(ref, f))]
    for f in compared:
        with open(os.path.join(ref, f), "rb") as a, open(os.path.join(stopped, f), "rb") as b:
            if a.read() != b.read():
                fail(f"{f} differs between the uninterrupted and the resumed run")
    if os.path.exists(os.path.join(stopped, "checkpoint")):
        fail("the checkpoint of a complete run is left behind")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 2 or "nothing to resume" not in r.stderr:
        fail(f"a resume of a complete run: exit {r.returncode}\n{r.stderr}")
    print(f"check_run_resume: stopped after {0.5 * took:.1f} s and resumed to the same bytes ({', '.join(compared)})")


if __name__ == "__main__":
    main()
