#!/usr/bin/python3
"""Pictures of the micro-scale results of one direct shear test (the seed paper's Figures 4-8).

Usage (Debian's python3 with matplotlib and numpy; headless):

    /usr/bin/python3 scripts/plot_micro.py TEST_DIR [--out DIR]

TEST_DIR is a test's directory of a series (e.g. runs/direct_shear_quick/test_200kPa); it reads the CSV
files that `sigran shear` writes into TEST_DIR/micro/ (columns picked by name, see README "Micro-scale
results") and writes PNGs into DIR (default TEST_DIR/micro):

- force_network.png: the contact network at the states O-E, projected on the shearing plane x-z, one
  line per particle contact between the centres, width and colour by normal force (Figures 4, 5);
- velocity_maps.png, rotation_maps.png: horizontal velocity and rotation rate about y on the x-z grid at
  each state (Figures 6, 7);
- band_profiles.png: horizontal velocity (over the shear velocity) and rotation rate over the height at
  each state, with the measured band centre and edges;
- band_extent.png: the localised columns along x at each state (growth of the band from the walls);
- energy_budget.png: boundary work and where it went against shear displacement, with the closure error;
- energy_maps.png: total, frictional and rotational energy density over the box at state E (Figure 8).
"""

import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

STATES = "OABCDE"


def fail(message):
    print(f"plot_micro: error: {message}", file=sys.stderr)
    sys.exit(2)


def read_csv(path, required=()):
    """Columns of a CSV as float arrays (strings kept where a column is not numeric)."""
    if not os.path.isfile(path):
        fail(f"{path}: missing")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        fail(f"{path}: empty")
    header, body = rows[0], rows[1:]
    for name in required:
        if name not in header:
            fail(f"{path}: no column '{name}'")
    columns = {}
    for k, name in enumerate(header):
        values = [r[k] for r in body]
        try:
            columns[name] = np.array([float(v) for v in values])
        except ValueError:
            columns[name] = values
    return columns


def grid(columns, name):
    """A plane-field column as a 2D array (z rows, x columns) and its extent."""
    x, z = columns["x_m"], columns["z_m"]
    xs, zs = np.unique(x), np.unique(z)
    a = np.full((len(zs), len(xs)), np.nan)
    ix = np.searchsorted(xs, x)
    iz = np.searchsorted(zs, z)
    a[iz, ix] = columns[name]
    dx = xs[1] - xs[0] if len(xs) > 1 else 1.0
    dz = zs[1] - zs[0] if len(zs) > 1 else 1.0
    extent = [1e3 * (xs[0] - dx / 2), 1e3 * (xs[-1] + dx / 2), 1e3 * (zs[0] - dz / 2), 1e3 * (zs[-1] + dz / 2)]
    return a, extent


def state_label(summary, s):
    st = summary["states"][s]
    return f"{s}: d = {1e3 * st['shear_displacement_m']:.2f} mm"


def panels(n=6):
    fig, axes = plt.subplots(3, 2, figsize=(11, 10), sharex=True, sharey=True, constrained_layout=True)
    return fig, axes.ravel()[:n]


def plot_network(micro, summary, out):
    fig, axes = panels()
    fmax = 0.0
    data = {}
    for s in STATES:
        c = read_csv(os.path.join(micro, f"network_{s}.csv"), ("x_i_m", "z_i_m", "x_j_m", "z_j_m", "normal_force_N"))
        data[s] = c
        if len(c["normal_force_N"]):
            fmax = max(fmax, float(np.percentile(c["normal_force_N"], 99.5)))
    fmax = fmax or 1.0
    for ax, s in zip(axes, STATES):
        c = data[s]
        f = c["normal_force_N"]
        mean = float(np.mean(f)) if len(f) else 1.0
        order = np.argsort(f)  # strong chains drawn last, on top
        segs = np.stack([np.column_stack([c["x_i_m"], c["z_i_m"]]), np.column_stack([c["x_j_m"], c["z_j_m"]])], axis=1)
        segs = 1e3 * segs[order]
        lc = LineCollection(segs, linewidths=np.clip(0.3 + 1.2 * f[order] / mean, 0.2, 4.0), cmap="inferno_r",
                            norm=plt.Normalize(0.0, fmax))
        lc.set_array(f[order])
        ax.add_collection(lc)
        ax.set_title(state_label(summary, s) + f", mean {mean:.3g} N", fontsize=9)
        ax.set_aspect("equal")
        ax.axhline(1e3 * summary["lower_height_m"], color="0.6", lw=0.5, ls="--")
        ax.autoscale()
    fig.colorbar(lc, ax=axes, shrink=0.6, label="normal force (N)")
    for ax in axes[-2:]:
        ax.set_xlabel("x (mm)")
    for ax in axes[::2]:
        ax.set_ylabel("z (mm)")
    fig.suptitle("Contact force network (x-z projection, particle contacts)")
    fig.savefig(os.path.join(out, "force_network.png"), dpi=130)
    plt.close(fig)


def plot_maps(micro, summary, out, column, name, label, cmap, symmetric=False):
    fig, axes = panels()
    fields = {s: read_csv(os.path.join(micro, f"fields_{s}.csv"), ("x_m", "z_m", column)) for s in STATES}
    values = np.concatenate([fields[s][column] for s in STATES])
    values = values[np.isfinite(values)]
    vmax = float(np.percentile(np.abs(values), 99)) if len(values) else 1.0
    vmin = -vmax if symmetric else 0.0
    for ax, s in zip(axes, STATES):
        a, extent = grid(fields[s], column)
        im = ax.imshow(a, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax, aspect="equal")
        ax.set_title(state_label(summary, s), fontsize=9)
        ax.axhline(1e3 * summary["lower_height_m"], color="0.5", lw=0.5, ls="--")
    fig.colorbar(im, ax=axes, shrink=0.6, label=label)
    for ax in axes[-2:]:
        ax.set_xlabel("x (mm)")
    for ax in axes[::2]:
        ax.set_ylabel("z (mm)")
    fig.suptitle(f"{label}, averaged across the width")
    fig.savefig(os.path.join(out, name), dpi=130)
    plt.close(fig)


def plot_profiles(micro, summary, out):
    band = read_csv(os.path.join(micro, "band.csv"), ("state", "velocity_centre_m", "rotation_centre_m"))
    v = summary["shear_velocity_m_s"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 6), sharey=True, constrained_layout=True)
    colors = plt.cm.viridis(np.linspace(0, 1, len(STATES)))
    for k, s in enumerate(STATES):
        p = read_csv(os.path.join(micro, f"profile_{s}.csv"), ("z_m", "velocity_x_m_s", "rotation_rate_y_rad_s"))
        z = 1e3 * p["z_m"]
        a1.plot(p["velocity_x_m_s"] / v, z, color=colors[k], label=state_label(summary, s))
        a2.plot(np.abs(p["rotation_rate_y_rad_s"]), z, color=colors[k], label=s)
        row = band["state"].index(s) if s in band["state"] else None
        if row is not None:
            for ax, key in ((a1, "velocity"), (a2, "rotation")):
                c = band[f"{key}_centre_m"][row]
                t = band[f"{key}_thickness_m"][row]
                if math.isfinite(c):
                    ax.axhline(1e3 * c, color=colors[k], lw=0.8, ls="--")
                    if math.isfinite(t):
                        ax.axhspan(1e3 * (c - t / 2), 1e3 * (c + t / 2), color=colors[k], alpha=0.06)
    for ax in (a1, a2):
        ax.axhline(1e3 * summary["lower_height_m"], color="0.3", lw=0.6, ls=":")
    a1.set_xlabel("horizontal velocity / shear velocity")
    a1.set_ylabel("z (mm)")
    a2.set_xlabel("|mean rotation rate about y| (rad/s)")
    a1.legend(fontsize=8)
    fig.suptitle("Profiles over the height (overlap of the halves); dashed: band centre, shaded: thickness")
    fig.savefig(os.path.join(out, "band_profiles.png"), dpi=130)
    plt.close(fig)


def plot_extent(micro, summary, out):
    e = read_csv(os.path.join(micro, "band_extent.csv"), ("state", "x0_m", "x1_m", "localised"))
    fig, ax = plt.subplots(figsize=(9, 3.5), constrained_layout=True)
    for k, s in enumerate(STATES):
        rows = [i for i, st in enumerate(e["state"]) if st == s]
        for i in rows:
            ax.barh(k, 1e3 * (e["x1_m"][i] - e["x0_m"][i]), left=1e3 * e["x0_m"][i], height=0.7,
                    color="tab:red" if e["localised"][i] > 0.5 else "0.85", edgecolor="white")
    ax.set_yticks(range(len(STATES)))
    ax.set_yticklabels([state_label(summary, s) for s in STATES], fontsize=8)
    ax.set_xlabel("x (mm)")
    ax.invert_yaxis()
    ax.set_title("Localised columns (red) along the shear direction, by state")
    fig.savefig(os.path.join(out, "band_extent.png"), dpi=130)
    plt.close(fig)


def plot_energy(micro, out):
    e = read_csv(os.path.join(micro, "energy_budget.csv"), ("shear_displacement_m", "boundary_work_J"))
    d = 1e3 * e["shear_displacement_m"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [3, 1]})
    a1.plot(d, e["boundary_work_J"] + e["gravity_work_J"], "k", lw=2, label="work in (boundaries + gravity)")
    terms = ["dissipated_sliding_J", "dissipated_rolling_J", "dissipated_damping_J", "elastic_change_J",
             "kinetic_change_J"]
    labels = ["sliding friction", "rolling resistance", "viscous damping", "stored elastic (change)",
              "kinetic (change)"]
    a1.stackplot(d, *[e[t] for t in terms], labels=labels, alpha=0.75)
    a1.set_ylabel("energy since the start of shearing (J)")
    a1.legend(fontsize=8, loc="upper left")
    a2.plot(d, 100 * e["relative_closure_error"], "tab:red")
    a2.set_ylabel("closure error (%)")
    a2.set_xlabel("shear displacement (mm)")
    fig.suptitle("Energy budget of the shearing stage")
    fig.savefig(os.path.join(out, "energy_budget.png"), dpi=130)
    plt.close(fig)


def plot_energy_maps(micro, summary, out):
    f = read_csv(os.path.join(micro, "fields_E.csv"),
                 ("x_m", "z_m", "dissipated_sliding_density_j_m3", "dissipated_rolling_density_j_m3",
                  "rotational_energy_density_j_m3"))
    f["total_j_m3"] = (np.nan_to_num(f["dissipated_sliding_density_j_m3"]) +
                       np.nan_to_num(f["dissipated_rolling_density_j_m3"]) +
                       np.nan_to_num(f["rotational_energy_density_j_m3"]))
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    for ax, (col, title) in zip(axes, (("total_j_m3", "total: friction + rolling dissipated + rotational kinetic"),
                                       ("dissipated_sliding_density_j_m3", "frictional: dissipated by sliding"),
                                       ("rotational_energy_density_j_m3", "rotational kinetic energy"))):
        a, extent = grid(f, col)
        im = ax.imshow(a, origin="lower", extent=extent, cmap="magma", aspect="equal")
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("z (mm)")
        ax.axhline(1e3 * summary["lower_height_m"], color="0.6", lw=0.5, ls="--")
        fig.colorbar(im, ax=ax, label="J/m^3")
    axes[-1].set_xlabel("x (mm)")
    fig.suptitle(f"Energy over the box at state E (since the start of shearing), {state_label(summary, 'E')}")
    fig.savefig(os.path.join(out, "energy_maps.png"), dpi=130)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("test_dir")
    ap.add_argument("--out")
    args = ap.parse_args()
    micro = os.path.join(args.test_dir, "micro")
    path = os.path.join(micro, "micro.json")
    if not os.path.isfile(path):
        fail(f"{path}: missing (was the test run with [micro] enabled?)")
    with open(path) as f:
        summary = json.load(f)
    out = args.out or micro
    os.makedirs(out, exist_ok=True)
    plot_network(micro, summary, out)
    plot_maps(micro, summary, out, "velocity_x_m_s", "velocity_maps.png", "horizontal velocity (m/s)", "viridis")
    plot_maps(micro, summary, out, "rotation_rate_y_rad_s", "rotation_maps.png", "rotation rate about y (rad/s)",
              "RdBu_r", symmetric=True)
    plot_profiles(micro, summary, out)
    plot_extent(micro, summary, out)
    plot_energy(micro, out)
    plot_energy_maps(micro, summary, out)


if __name__ == "__main__":
    main()
