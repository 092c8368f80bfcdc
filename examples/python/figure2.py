#!/usr/bin/python3
"""The seed paper's figure 2 from Python: a direct shear series run (or read) through the sigran
package, then the stress ratio tau/sigma_n and the vertical displacement of the platen against the shear
displacement, one curve per normal stress, the states O-E marked and the critical-state window shaded.

    PYTHONPATH=build/release/python python3 examples/python/figure2.py runs/direct_shear_quick
    PYTHONPATH=build/release/python python3 examples/python/figure2.py --run examples/direct_shear_quick.toml runs/quick

Prints each test's peak ratio and friction angles as the series computed them (summary.json).
"""

import argparse
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import sigran  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", help="a direct shear series' run directory")
    ap.add_argument("--run", metavar="CONFIG", help="run this test file into RESULTS first")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override (with --run)")
    ap.add_argument("--replicates", type=int, default=1, help="with --run (one series is plotted)")
    ap.add_argument("--png", default=None, help="the figure (default RESULTS/figure2_from_python.png)")
    a = ap.parse_args()
    if a.run:
        sigran.run_test(a.run, a.results, overrides=a.set, replicates=a.replicates, force=True)
    series = sigran.read_series(a.results)

    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 7.2))
    for stress_kpa, test in sorted(series["tests"].items()):
        shear = test["shear"]
        x_mm = 1e3 * shear["shear_displacement_m"]
        line, = top.plot(x_mm, shear["stress_ratio"], label="%g kPa" % stress_kpa)
        bottom.plot(x_mm, 1e3 * shear["vertical_displacement_m"], color=line.get_color())
        for state in test["summary"]["states"]:
            k = state["index"]
            top.annotate(state["name"], (x_mm[k], shear["stress_ratio"][k]), fontsize=7,
                         xytext=(0, 4), textcoords="offset points", ha="center", color=line.get_color())
        window = test["summary"]["windows"]
        top.axvspan(window["cv_window_start_mm"], window["cv_window_end_mm"], color=line.get_color(), alpha=0.08)
        s = test["summary"]["sigran"]
        print("%g kPa: peak ratio %.3f, phi'_max %.1f deg, psi_max %.1f deg, phi'_cv %.1f deg"
              % (stress_kpa, s["ratio"], s["phi_max_deg"], s["psi_max_deg"], s["phi_cv_deg"]))
    top.set_ylabel("stress ratio tau / sigma_n")
    top.legend()
    bottom.set_ylabel("vertical displacement (mm, up = dilation)")
    bottom.set_xlabel("shear displacement (mm)")
    top.set_title("Direct shear (shaded: the critical-state window)")
    out = a.png or str(pathlib.Path(a.results) / "figure2_from_python.png")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print("figure:", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
