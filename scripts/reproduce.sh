#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the paper reproduction on its
# built-in default configuration. Extra arguments go to `tunebench reproduce`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/bootstrap.sh tunebench
BUILD_DIR="${TUNEBENCH_BUILD_DIR:-build}"
"$BUILD_DIR/tunebench" reproduce --out notebooks-data/results/reproduce "$@"
