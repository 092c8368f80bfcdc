#!/usr/bin/python3
"""End-to-end stop and resume of a direct shear series through the `sigran` program.

Usage: check_resume.py SIGRAN CONFIG WORKDIR

Runs a small two-test series three times on one thread: (1) uninterrupted; (2) stopped with SIGTERM
while its second test runs (expects exit 143 and the "continue with: sigran resume DIR" line), then
`sigran resume DIR`; (3) checkpointing every 0.1 s and killed with SIGKILL at once after the first test
(likely in the middle of writing a checkpoint), then resumed. The curves, the micro-scale band files and
the summary table of (2) and (3) must equal (1) byte for byte. Exit 1 on a difference.
"""

import os
import shutil
import signal
import subprocess
import sys
import time

SETS = ["test.replicates=1", "box.width=0.01", "grain.youngs_modulus=5e8", "box.length=0.02", "box.lower_height=0.006", "sample.height=0.012", "shear.displacement=0.6e-3",
        "test.normal_stresses=[100e3, 150e3]"]
COMPARED = ["test_100kPa/shear.csv", "test_150kPa/shear.csv", "test_100kPa/micro/band.csv",
            "test_150kPa/micro/fabric.csv", "table3.csv"]


def command(sigran, config, out, extra=()):
    cmd = [sigran, "shear", config, "--quiet", "--threads", "1", "--out", out]
    for s in SETS:
        cmd += ["--set", s]
    return cmd + list(extra)


def start_and_stop(cmd, sig, wait_for):
    """Starts the series, waits until stdout shows `wait_for`, sends `sig`; returns (status, stdout, stderr)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, OMP_NUM_THREADS="1"))
    out = ""
    for line in p.stdout:
        out += line
        if wait_for in line:
            time.sleep(0.5)
            p.send_signal(sig)
            break
    rest, err = p.communicate(timeout=600)
    return p.returncode, out + rest, err


def fail(message):
    print(f"check_resume: {message}", file=sys.stderr)
    sys.exit(1)


def same(a, b):
    for f in COMPARED:
        with open(os.path.join(a, f), "rb") as x, open(os.path.join(b, f), "rb") as y:
            if x.read() != y.read():
                fail(f"{f} differs between the uninterrupted run ({a}) and the resumed one ({b})")


def main():
    sigran, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    ref = os.path.join(work, "uninterrupted")
    subprocess.run(command(sigran, config, ref), check=True, env=env, capture_output=True)

    # SIGTERM while the second test shears or consolidates.
    stopped = os.path.join(work, "sigterm")
    status, out, err = start_and_stop(command(sigran, config, stopped), signal.SIGTERM, "100kPa: v =")
    if status != 128 + signal.SIGTERM:
        fail(f"SIGTERM: exit status {status}, expected {128 + signal.SIGTERM}\n{err}")
    if f"continue with: sigran resume {stopped}" not in err:
        fail(f"SIGTERM: no resume hint in stderr:\n{err}")
    if not os.path.exists(os.path.join(stopped, "checkpoint", "test_150kPa.ckpt")):
        fail("SIGTERM: no checkpoint of the test in progress")
    r = subprocess.run([sigran, "resume", stopped, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"resume after SIGTERM: exit {r.returncode}\n{r.stderr}")
    if "100kPa: complete before the stop" not in r.stdout or "150kPa: resuming from" not in r.stdout:
        fail(f"resume after SIGTERM did not skip the finished test and resume the other:\n{r.stdout}")
    same(ref, stopped)

    # SIGKILL while checkpoints are being written every 0.1 s (0.00167 minutes).
    killed = os.path.join(work, "sigkill")
    status, out, err = start_and_stop(command(sigran, config, killed, ["--checkpoint-minutes", "0.00167"]),
                                      signal.SIGKILL, "100kPa: v =")
    if status != -signal.SIGKILL:
        fail(f"SIGKILL: status {status}")
    r = subprocess.run([sigran, "resume", killed, "--quiet"], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"resume after SIGKILL: exit {r.returncode}\n{r.stderr}")
    same(ref, killed)
    print("check_resume: SIGTERM and SIGKILL runs resumed to the same bytes as the uninterrupted series")


if __name__ == "__main__":
    main()
