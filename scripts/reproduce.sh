#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the paper reproduction on its
# built-in default configuration. Extra arguments go to `tunebench reproduce` (e.g. --out DIR,
# --config FILE, --calibrate); without --out the results go to notebooks-data/results/reproduce.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/bootstrap.sh tunebench
BUILD_DIR="${TUNEBENCH_BUILD_DIR:-build}"
OUT=(--out notebooks-data/results/reproduce)
for arg in "$@"; do
  case "$arg" in --out|--out=*) OUT=() ;; esac
done
"$BUILD_DIR/tunebench" reproduce "${OUT[@]}" "$@"
