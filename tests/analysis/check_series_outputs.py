#!/usr/bin/python3
"""Checks of a direct shear series directory written by make_synthetic_series (ctest, tests/CMakeLists.txt).

    check_series_outputs.py json SERIES_DIR          summary.json parses (Python's json) and is complete
    check_series_outputs.py plot SERIES_DIR SCRIPT   SCRIPT makes both figures (non-empty PNGs); exits 77,
                                                     ctest's skip code here, when matplotlib is missing
"""

import json
import os
import subprocess
import sys

SKIP = 77


def check_json(series_dir):
    with open(os.path.join(series_dir, "summary.json")) as f:
        summary = json.load(f)  # raises on invalid JSON: the test fails with the position
    tests = summary["tests"]
    assert [t["normal_stress_kpa"] for t in tests] == [50, 200, 400], tests
    for t in tests:
        assert os.path.isfile(os.path.join(series_dir, t["curve_csv"])), t["curve_csv"]
        for source in ("sigran", "experiment", "paper_dem", "sigran_minus_paper_dem", "sigran_minus_experiment"):
            assert set(t[source]) == {"ratio", "phi_max_deg", "psi_max_deg", "phi_cv_deg"}, (source, t[source])
        assert [s["name"] for s in t["states"]] == list("OABCDE"), t["states"]
        assert t["windows"]["smoothing_window_mm"] == 0.5
    assert summary["tests"][0]["experiment"]["phi_max_deg"] == 32.96
    assert summary["envelopes"]["sigran"]["with_cohesion"]["r_squared"] <= 1.0
    assert len(summary["paper_table3"]["experiment"]) == 3
    print(f"summary.json: valid, {len(tests)} tests")
    return 0


def check_plot(series_dir, script):
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"skipped: {sys.executable} lacks {e.name} (Debian: apt-get install python3-matplotlib)")
        return SKIP
    out = os.path.join(series_dir, "figures")
    subprocess.run([sys.executable, script, series_dir, "--out", out], check=True)
    for name in ("figure2_stress_ratio_dilation.png", "figure3_failure_envelope.png"):
        path = os.path.join(out, name)
        with open(path, "rb") as f:
            head = f.read(8)
        assert head == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
        assert os.path.getsize(path) > 10000, f"{path}: {os.path.getsize(path)} bytes, too small for a figure"
    print("figures written")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "json":
        sys.exit(check_json(sys.argv[2]))
    if len(sys.argv) == 4 and sys.argv[1] == "plot":
        sys.exit(check_plot(sys.argv[2], sys.argv[3]))
    print(__doc__, file=sys.stderr)
    sys.exit(2)
