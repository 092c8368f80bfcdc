#!/usr/bin/python3
"""Figures of a direct shear test series in the form of the seed paper's Figures 2 and 3.

Usage (Debian's python3, which has matplotlib and numpy; runs headless):

    /usr/bin/python3 scripts/plot_direct_shear.py SERIES_DIR [--out DIR]

SERIES_DIR holds summary.json (written by sigran::table3_json, src/sigran/analysis/) and, for every test,
the curve CSV named by its "curve_csv" entry (relative to SERIES_DIR), comma separated with a header row
and at least the columns shear_displacement_m, stress_ratio and vertical_displacement_m (picked by name;
other columns are ignored). Writes into DIR (default SERIES_DIR):

- figure2_stress_ratio_dilation.png: stress ratio and vertical displacement of the platen against shear
  displacement, one curve per test, the peak (state C) marked on both panels and state A (the end of
  contraction, or the onset of dilation of a sample that does not contract) on the lower one; replicates (several tests at one normal stress, from different
  seeds) share their stress's colour, thinner, so that their spread shows as the width of the bundle;
- figure3_failure_envelope.png: tau_peak against sigma_n, our tests with our Mohr-Coulomb envelopes (with
  a cohesion and through the origin) and the paper's Table 3 points, experiment and DEM.
"""

import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")  # headless: no display on the machines that run series
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

REQUIRED_COLUMNS = ("shear_displacement_m", "stress_ratio", "vertical_displacement_m")


def fail(message):
    print(f"plot_direct_shear: error: {message}", file=sys.stderr)
    sys.exit(2)


def read_curve(path):
    """The required columns of a curve CSV as float arrays, picked by name."""
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = [h.strip() for h in next(reader)]
            missing = [c for c in REQUIRED_COLUMNS if c not in header]
            if missing:
                fail(f"{path}: no column {', '.join(missing)} (has {', '.join(header)})")
            cols = [header.index(c) for c in REQUIRED_COLUMNS]
            rows = [[float(r[k]) for k in cols] for r in reader if r]
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except (StopIteration, ValueError, IndexError) as e:
        fail(f"{path}: not a curve CSV ({e or 'empty'})")
    data = np.array(rows, dtype=float).reshape(-1, 3)
    return {name: data[:, k] for k, name in enumerate(REQUIRED_COLUMNS)}


def state(test, name):
    for s in test.get("states", []):
        if s["name"] == name:
            return s
    return None


def state_index(test, name, x_mm):
    """Sample of a state: its index when the curve is the one analysed, else the nearest displacement."""
    s = state(test, name)
    if s is None:
        return None
    i = s["index"]
    if 0 <= i < len(x_mm) and abs(x_mm[i] - s["shear_displacement_mm"]) <= 1e-6 * max(1.0, abs(x_mm[-1])):
        return i
    return int(np.argmin(np.abs(x_mm - s["shear_displacement_mm"])))


def figure2(series_dir, tests, out_path):
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 7.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    stresses = sorted({t["normal_stress_kpa"] for t in tests})
    replicated = len(stresses) < len(tests)
    labelled = set()
    for k, test in enumerate(tests):
        if not test.get("curve_csv"):
            fail(f"test at {test['normal_stress_kpa']} kPa: summary.json names no curve_csv")
        curve = read_curve(os.path.join(series_dir, test["curve_csv"]))
        x = curve["shear_displacement_m"] * 1e3
        r = curve["stress_ratio"]
        z = curve["vertical_displacement_m"] * 1e3
        sigma = test["normal_stress_kpa"]
        colour = colours[stresses.index(sigma) % len(colours)]
        label = None
        if sigma not in labelled:
            count = sum(1 for t in tests if t["normal_stress_kpa"] == sigma)
            label = f"{sigma:g} kPa" + (f" ({count} replicates)" if count > 1 else "")
            labelled.add(sigma)
        lw, ms = (0.8, 5) if replicated else (1.2, 7)
        top.plot(x, r, color=colour, lw=lw, label=label)
        bottom.plot(x, z, color=colour, lw=lw, label=label)
        ic = state_index(test, "C", x)
        if ic is not None:
            first = k == 0
            top.plot(x[ic], r[ic], "o", mfc=colour, mec="k", ms=ms, zorder=5, label="C (peak)" if first else None)
            bottom.plot(x[ic], z[ic], "o", mfc=colour, mec="k", ms=ms, zorder=5)
            if not replicated:
                top.annotate("C", (x[ic], r[ic]), textcoords="offset points", xytext=(4, 6), fontsize=8)
        ia = state_index(test, "A", x)
        if ia is not None:
            bottom.plot(x[ia], z[ia], "v", mfc="none", mec=colour, ms=ms, zorder=5,
                        label="A (end of contraction, or onset of dilation)" if k == 0 else None)
    top.set_ylabel(r"stress ratio $\tau / \sigma_n$")
    top.set_ylim(bottom=0.0)
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="lower right")
    bottom.set_xlabel("shear displacement (mm)")
    bottom.set_ylabel("vertical displacement (mm)\n(+ = dilation)")
    bottom.axhline(0.0, color="k", lw=0.5)
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=8, loc="upper left")
    top.set_title("Stress ratio and dilation (paper's Figure 2)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_path, dpi=150)
    plt.close(fig)


def envelope_line(ax, env, s_max, style, colour, label):
    if not env:
        return
    s = np.array([0.0, s_max])
    tau = env["cohesion_kpa"] + s * np.tan(np.radians(env["friction_angle_deg"]))
    text = f"{label}: $\\phi$ = {env['friction_angle_deg']:.2f}$^\\circ$, c = {env['cohesion_kpa']:.1f} kPa"
    ax.plot(s, tau, style, color=colour, lw=1.0, label=text)


def figure3(summary, out_path):
    tests = summary["tests"]
    paper = summary.get("paper_table3", {})
    env = summary.get("envelopes", {})
    sig = np.array([t["normal_stress_kpa"] for t in tests], dtype=float)
    tau = np.array([t["sigran"]["ratio"] * t["normal_stress_kpa"] for t in tests], dtype=float)
    all_sig = list(sig) + [p["normal_stress_kpa"] for rows in paper.values() for p in rows]
    s_max = 1.1 * max(all_sig) if all_sig else 1.0

    fig, ax = plt.subplots(figsize=(6.5, 5.0))
    ax.plot(sig, tau, "o", color="C0", ms=7, label="SiGran")
    ours = env.get("sigran", {})
    envelope_line(ax, ours.get("with_cohesion"), s_max, "-", "C0", "SiGran")
    envelope_line(ax, ours.get("through_origin"), s_max, "--", "C0", "SiGran, c = 0")
    for key, marker, colour, name in (("experiment", "s", "C3", "experiment"), ("paper_dem", "^", "C2", "paper's DEM")):
        rows = paper.get(key, [])
        if rows:
            ps = np.array([p["normal_stress_kpa"] for p in rows])
            pt = np.array([p["ratio"] * p["normal_stress_kpa"] for p in rows])
            ax.plot(ps, pt, marker, mfc="none", mec=colour, ms=8, mew=1.3, label=f"{name} (Table 3)")
        envelope_line(ax, env.get(key, {}).get("with_cohesion"), s_max, ":", colour, name)
    ax.set_xlim(0.0, s_max)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel(r"normal stress $\sigma_n$ (kPa)")
    ax.set_ylabel(r"peak shear stress $\tau_{peak}$ (kPa)")
    ax.set_title("Failure envelopes (paper's Figure 3)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out_path, dpi=150)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("series_dir", metavar="SERIES_DIR")
    parser.add_argument("--out", metavar="DIR", help="where the figures go (default SERIES_DIR)")
    args = parser.parse_args()
    summary_path = os.path.join(args.series_dir, "summary.json")
    try:
        with open(summary_path) as f:
            summary = json.load(f)
    except OSError as e:
        fail(f"{summary_path}: {e.strerror}")
    except json.JSONDecodeError as e:
        fail(f"{summary_path}: not valid JSON ({e})")
    tests = sorted(summary.get("tests", []), key=lambda t: t["normal_stress_kpa"])
    if not tests:
        fail(f"{summary_path}: no tests")
    out = args.out or args.series_dir
    os.makedirs(out, exist_ok=True)
    f2 = os.path.join(out, "figure2_stress_ratio_dilation.png")
    f3 = os.path.join(out, "figure3_failure_envelope.png")
    figure2(args.series_dir, tests, f2)
    figure3(dict(summary, tests=tests), f3)
    print(f"wrote {f2}\nwrote {f3}")


if __name__ == "__main__":
    main()
