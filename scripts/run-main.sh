#!/usr/bin/env bash
# The main job of the README: installs missing Debian packages (as root), builds the release preset and
# runs the quick default direct shear series (50, 200, 400 kPa, four replicates; examples/direct_shear_quick.toml,
# about 20 minutes on 2 cores with the build) into a new run directory under runs/ (never over an earlier one).
# Extra arguments go to `sigran shear` (e.g. --threads 1, --set shear.displacement=4e-3).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
# The program, and the Python interface beside it (PYTHONPATH=build/release/python; docs/python.md).
cmake --build --preset release -j "$(nproc)" --target sigran_cli sigran_python
# Installed for this user as a path file in Debian Python's user site-packages, so that `import sigran`
# finds this build (remove the file to uninstall; PYTHONPATH=build/release/python works without it).
site=$(/usr/bin/python3 -m site --user-site)
mkdir -p "$site" && echo "$PWD/build/release/python" > "$site/sigran.pth"
echo "Python: import sigran (this build, via $site/sigran.pth)"
out="runs/direct_shear_quick-$(date +%Y%m%d-%H%M%S)"
build/release/sigran shear examples/direct_shear_quick.toml --out "$out" "$@"
echo "results in $out: table3.md (mean and spread over the replicates), replicates.json, figure2_stress_ratio_dilation.png, figure3_failure_envelope.png; each replicate in replicate_<k>/, its tests' micro/ in replicate_<k>/test_<stress>kPa/micro/ (states.pvd for ParaView, band.csv, fabric.csv, energy_budget.csv, PNGs)"
