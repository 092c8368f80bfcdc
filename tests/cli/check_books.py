#!/usr/bin/env python3
"""Runs `sigran run` on a shipped example and checks its energy books (series.csv, last row): every
dissipation book non-negative (a negative damping book means unstable dashpots) and the closure within
1 % of the work put in (boundary work plus gravity work; for a scene with no work, of the initial
kinetic energy, which sigran reports as the relative closure's reference).

Usage: check_books.py SIGRAN EXAMPLE.toml OUT_DIR [--set KEY=VALUE ...]
"""
import csv
import subprocess
import sys


def main(argv):
    if len(argv) < 4:
        sys.exit(__doc__)
    sigran, example, out = argv[1], argv[2], argv[3]
    subprocess.run([sigran, "run", example, "--quiet", "--force", "--threads", "1", "--out", out] + argv[4:],
                   check=True)
    with open(f"{out}/series.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    books = {k: float(last[k]) for k in ("dissipated_sliding", "dissipated_rolling", "dissipated_damping")}
    closure = float(last["relative_closure_error"])
    print(f"{example}: {books}, relative closure {closure:.2e}")
    bad = [k for k, v in books.items() if v < 0.0]
    if bad:
        sys.exit(f"negative books: {bad}")
    if not abs(closure) < 0.01:
        sys.exit(f"closure {closure:.3e} beyond 1 %")


if __name__ == "__main__":
    main(sys.argv)
