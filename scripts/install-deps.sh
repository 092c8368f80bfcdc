#!/usr/bin/env bash
# Installs the Debian 12 packages SiGran builds and runs with, if any is missing.
# Needs root (or sudo) only when something is missing; safe to run again.
set -euo pipefail

packages=(cmake g++ make pkg-config libtomlplusplus-dev libcli11-dev libfmt-dev libgtest-dev
          libbenchmark-dev python3 python3-matplotlib python3-numpy python3-vtk9
          pybind11-dev python3-dev  # the Python interface (python/)
          xvfb xauth  # an X server for VTK's headless rendering (scripts/render_states.py)
          clang-14 libclang-rt-14-dev libomp-14-dev  # the fuzz target: clang, its libFuzzer and OpenMP runtimes
          liggghts openmpi-bin time)  # the peer code of bench/compare_liggghts.py (and its test)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "sigran: installing missing Debian packages: ${missing[*]}" >&2
if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null; then
  sudo=(sudo)
else
  echo "sigran: missing packages ${missing[*]}; run this script as root to install them" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null ||
  { "${sudo[@]}" apt-get update >/dev/null && "${sudo[@]}" apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null; }
