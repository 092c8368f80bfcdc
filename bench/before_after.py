#!/usr/bin/python3
"""SiGran against itself: particle-steps per second of several sigran_bed builds (or flags) on the same beds.

Each variant is `NAME=COMMAND`, COMMAND a sigran_bed binary with optional extra `run` flags, for example
`before=/tmp/sigran_bed_before` `unsorted="build/release/bench/sigran_bed --unsorted"`
`after=build/release/bench/sigran_bed`. Runs are interleaved (variant after variant, --repeats rounds) so
that a drift of the machine hits every variant alike; the medians go to stdout as a Markdown table, with
the ratio of each variant to the first, and to --out with the date, CPU and compiler. Run it on a quiet
machine. Usage:
  bench/before_after.py --bed 20000=BED.csv [--bed ...] [--steps 1000] [--repeats 3] [--threads 1,2] VARIANT...
"""

import argparse
import datetime
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def run_once(command, bed, steps, threads):
    cmd = shlex.split(command)
    cmd = [cmd[0], "run", "--bed", bed, "--steps", str(steps), "--warmup", "50", "--threads", str(threads)] + cmd[1:]
    # Thread k bound to core k, as bench/compare_liggghts.py runs both codes: the cores of a shared VM need
    # not be equal, and an unbound 1-thread run lands on either.
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PLACES="cores", OMP_PROC_BIND="close")
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        sys.exit("before_after: %s failed: %s" % (" ".join(cmd), r.stderr.strip()[-500:]))
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", nargs="+", metavar="NAME=COMMAND")
    ap.add_argument("--bed", action="append", required=True, metavar="LABEL=CSV")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--label", default="")
    ap.add_argument("--out")
    a = ap.parse_args()
    variants = []
    for v in a.variants:
        name, sep, command = v.partition("=")
        if not sep or not command:
            ap.error("variant %r is not NAME=COMMAND" % v)
        variants.append((name, command))
    threads = [int(t) for t in a.threads.split(",")]
    lines = ["# SiGran builds side by side, %s" % datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
             "# CPU: %s, %d cores; compiler: %s" % (cpu_model(), os.cpu_count() or 0,
                                                     subprocess.run(["c++", "--version"], capture_output=True,
                                                                    text=True).stdout.splitlines()[0]),
             "# %d timed steps per run after 50 untimed, median of %d interleaved runs" % (a.steps, a.repeats)]
    if a.label:
        lines.append("# " + a.label)
    for v in variants:
        lines.append("# %s: %s" % v)
    for bed_arg in a.bed:
        label, _, bed = bed_arg.partition("=")
        lines += ["", "## bed %s (%s)" % (label, os.path.basename(bed)),
                  "| variant | threads | particle-steps/s | vs %s | contacts/particle | peak memory (MB) |" % variants[0][0],
                  "|---|---|---|---|---|---|"]
        for t in threads:
            samples = {name: [] for name, _ in variants}
            last = {}
            for _ in range(a.repeats):
                for name, command in variants:
                    out = run_once(command, bed, a.steps, t)
                    samples[name].append(out["particle_steps_per_s"])
                    last[name] = out
            base = statistics.median(samples[variants[0][0]])
            for name, _ in variants:
                med = statistics.median(samples[name])
                lines.append("| %s | %d | %.3g | %.2fx | %.2f | %.0f |" % (
                    name, t, med, med / base, last[name]["contacts_per_particle"], last[name]["peak_rss_bytes"] / 1e6))
            print("\n".join(lines[-len(variants):]), file=sys.stderr)
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
