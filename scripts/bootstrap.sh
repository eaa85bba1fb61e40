#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages only), then configures and builds tunebench.
# Safe to run again: installs nothing that is present and rebuilds incrementally.
#
#   scripts/bootstrap.sh [cmake --build target ...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PACKAGES=(
  g++ cmake make git
  libeigen3-dev libboost-dev libnlopt-cxx-dev libceres-dev
  libbenchmark-dev libgtest-dev libgmock-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev libtbb-dev
  python3 python3-matplotlib python3-pandas
  # tests/notebook_test.sh executes notebooks-data/tunebench.ipynb headless (skipped without them)
  jupyter-nbconvert python3-ipykernel python3-nbformat
  libpagmo-dev
  # lib/model/kdl_manipulator.h: serial manipulators from URDF (Orocos KDL, kdl_parser, urdfdom)
  liborocos-kdl-dev libkdl-parser-dev liburdfdom-dev
  # python/: the `tunebench` Python module (pybind11, NumPy); examples/ and their tests drive it
  # from SciPy and Optuna; zlib compresses compare's per-experiment table
  pybind11-dev python3-pybind11 python3-dev python3-numpy python3-scipy python3-optuna zlib1g-dev
  # tests/report_browser_test.sh opens report.html in headless Chromium (skipped without it)
  chromium
  # tests/slurm_test.sh starts its own single-node cluster from these (no system service is used)
  slurmctld slurmd slurm-client munge
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "tunebench: installing missing packages: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

BUILD_DIR="${TUNEBENCH_BUILD_DIR:-build}"
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  # TUNEBENCH_CONFIGURE_ARGS: extra cmake arguments for a new build folder (scripts/sanitize.sh).
  read -r -a extra <<< "${TUNEBENCH_CONFIGURE_ARGS:-}"
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "${extra[@]}"
fi
JOBS="${TUNEBENCH_JOBS:-$(nproc)}"
if (($#)); then
  cmake --build "$BUILD_DIR" -j "$JOBS" --target "$@"
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
