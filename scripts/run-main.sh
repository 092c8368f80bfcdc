#!/usr/bin/env bash
# The main job of the README: installs missing Debian packages (as root), builds the release preset and
# runs the default study into a new run directory under runs/ (never over an earlier one).
# Until the direct shear test lands, the default study is the deposition example.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target sigran_cli
out="runs/deposition-$(date +%Y%m%d-%H%M%S)"
build/release/sigran run examples/deposition.toml --out "$out" "$@"
echo "results in $out (series.csv, final_particles.csv, summary.json)"
