#!/usr/bin/env python3
"""Table 3 of several direct shear series, grouped (e.g. by time step), as mean and standard deviation
over each group's replicates, and each group's difference from the first in units of the replicate spread.
Where a group's k-th series sheared the same sample as the first group's k-th (identical sample.json: the
same seed and preparation), the paired differences are reported too: they are free of the sample scatter.

Usage: scripts/timestep_study.py OUT_PREFIX LABEL=DIR[,DIR...] [LABEL=DIR[,DIR...] ...]
Writes OUT_PREFIX.csv (every replicate's values and the group statistics) and OUT_PREFIX.md.
"""
import csv
import math
import sys

QUANTITIES = [("ratio", "tau_max/sigma_n"), ("phi_max_deg", "phi'_max (deg)"), ("psi_max_deg", "psi_max (deg)"),
              ("phi_cv_deg", "phi'_cv (deg)")]


def read_table3(directory):
    rows = {}
    with open(f"{directory}/table3.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["source"] == "sigran":
                rows[float(row["normal_stress_kpa"])] = {q: float(row[q]) for q, _ in QUANTITIES}
    return rows


def mean_sd(values):
    m = sum(values) / len(values)
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else float("nan")
    return m, sd


def main(argv):
    if len(argv) < 3 or any("=" not in a for a in argv[2:]):
        sys.exit(__doc__)
    prefix = argv[1]
    groups = []
    for arg in argv[2:]:
        label, dirs = arg.split("=", 1)
        groups.append((label, dirs.split(","), [read_table3(d) for d in dirs.split(",")]))
    stresses = sorted(groups[0][2][0])
    stats = {}  # (label, stress, quantity) -> (mean, sd, values)
    with open(prefix + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["group", "normal_stress_kpa", "quantity", "mean", "sd", "n", "replicates"])
        for label, _, tables in groups:
            for s in stresses:
                for q, _ in QUANTITIES:
                    values = [t[s][q] for t in tables]
                    m, sd = mean_sd(values)
                    stats[(label, s, q)] = (m, sd, values)
                    w.writerow([label, s, q, f"{m:.5g}", f"{sd:.3g}", len(values), " ".join(f"{v:.5g}" for v in values)])
    base = groups[0][0]
    lines = [f"| group | stress | " + " | ".join(name for _, name in QUANTITIES) + " |",
             "|---|---|" + "---|" * len(QUANTITIES)]
    for label, _, tables in groups:
        for s in stresses:
            cells = []
            for q, _ in QUANTITIES:
                m, sd, _ = stats[(label, s, q)]
                cell = f"{m:.3f} ± {sd:.3f}" if q == "ratio" else f"{m:.2f} ± {sd:.2f}"
                if label != base:
                    bm, bsd, _ = stats[(base, s, q)]
                    pooled = math.sqrt(0.5 * (sd * sd + bsd * bsd))
                    cell += f" ({(m - bm) / pooled:+.1f} sd)" if pooled > 0 else ""
                cells.append(cell)
            lines.append(f"| {label} (n = {len(tables)}) | {s:g} kPa | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"Mean ± standard deviation over the replicates (different seeds); in brackets, the difference from "
                 f"'{base}' in units of the pooled standard deviation of the two groups.")
    # Paired differences: the same prepared sample sheared in two ways.
    def sample_of(d):
        with open(f"{d}/sample.json") as f:
            return f.read()
    base_dirs, base_tables = groups[0][1], groups[0][2]
    paired = []
    for label, dirs, tables in groups[1:]:
        pairs = [(bt, t) for bd, bt, d, t in zip(base_dirs, base_tables, dirs, tables) if sample_of(bd) == sample_of(d)]
        if len(pairs) < 2:
            continue
        for s_kpa in stresses:
            cells = []
            for q, _ in QUANTITIES:
                m, sd = mean_sd([t[s_kpa][q] - bt[s_kpa][q] for bt, t in pairs])
                cells.append(f"{m:+.3f} ± {sd:.3f}" if q == "ratio" else f"{m:+.2f} ± {sd:.2f}")
            paired.append(f"| {label} - {base} (n = {len(pairs)}) | {s_kpa:g} kPa | " + " | ".join(cells) + " |")
    if paired:
        lines += ["", "Paired differences (the same prepared sample in both groups), mean ± standard deviation:", "",
                  "| pair | stress | " + " | ".join(name for _, name in QUANTITIES) + " |",
                  "|---|---|" + "---|" * len(QUANTITIES)] + paired
    with open(prefix + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv)
