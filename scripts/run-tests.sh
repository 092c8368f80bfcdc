#!/usr/bin/env bash
# The test command of the README: installs missing Debian packages (as root), builds with warnings as
# errors (CMake preset "ci") and runs the whole suite with CTest, two tests at a time.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc)
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$jobs"
ctest --preset ci -j "$jobs"
