#!/usr/bin/python3
"""Figures of a study (sigran study): every Table 3 number against the swept value, with error bars.

Usage (Debian's python3 with matplotlib; headless):

    /usr/bin/python3 scripts/plot_study.py STUDY_DIR [--out DIR]

Reads STUDY_DIR/study.csv (written by sigran::study_csv, src/sigran/shear/study.cpp) and writes one
figure per sweep, study_<key>.png: four panels (tau_max/sigma_n, phi'_max, psi_max, phi'_cv), one line per
normal stress, each point the mean over its replicates with one standard deviation as its error bar. A
numeric key spanning a factor 10 or more is drawn on a logarithmic axis; other values as categories.
"""

import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = (("ratio", r"$\tau_{max} / \sigma_n$"), ("phi_max_deg", r"$\phi'_{max}$ (deg)"),
          ("psi_max_deg", r"$\psi_{max}$ (deg)"), ("phi_cv_deg", r"$\phi'_{cv}$ (deg)"))


def fail(message):
    print(f"plot_study: error: {message}", file=sys.stderr)
    sys.exit(2)


def numeric(values):
    try:
        return [float(v) for v in values]
    except ValueError:
        return None


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("study_dir", metavar="STUDY_DIR")
    parser.add_argument("--out", metavar="DIR")
    args = parser.parse_args()
    path = os.path.join(args.study_dir, "study.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if not rows:
        fail(f"{path}: no rows")
    out = args.out or args.study_dir
    os.makedirs(out, exist_ok=True)
    for sweep in sorted({r["sweep"] for r in rows}, key=int):
        mine = [r for r in rows if r["sweep"] == sweep]
        key = mine[0]["key"]
        values = list(dict.fromkeys(r["value"] for r in mine))
        x_of = numeric(values)
        categorical = x_of is None
        if categorical:
            x_of = list(range(len(values)))
        position = dict(zip(values, x_of))
        logx = not categorical and min(x_of) > 0 and max(x_of) >= 10 * min(x_of)
        fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
        for ax, (quantity, label) in zip(axes.flat, PANELS):
            for k, stress in enumerate(sorted({float(r["normal_stress_kpa"]) for r in mine})):
                pts = [r for r in mine if float(r["normal_stress_kpa"]) == stress]
                xs = [position[r["value"]] for r in pts]
                ys = [float(r[f"{quantity}_mean"]) for r in pts]
                es = [float(r[f"{quantity}_sd"]) for r in pts]
                ns = sorted({int(r["replicates"]) for r in pts})
                n = str(ns[0]) if len(ns) == 1 else f"{ns[0]}-{ns[-1]}"
                ax.errorbar(xs, ys, yerr=es, fmt="o-", color=f"C{k}", capsize=3, lw=1,
                            label=f"{stress:g} kPa (n = {n})")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if logx:
                ax.set_xscale("log")
            if categorical:
                ax.set_xticks(x_of)
                ax.set_xticklabels(values, rotation=20)
        for ax in axes[1]:
            ax.set_xlabel(key)
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f"Study: {key} (mean ± one standard deviation over the replicates)", fontsize=10)
        fig.tight_layout()
        target = os.path.join(out, f"study_{key}.png")
        fig.savefig(target, dpi=130)
        plt.close(fig)
        print(f"wrote {target}")


if __name__ == "__main__":
    main()
