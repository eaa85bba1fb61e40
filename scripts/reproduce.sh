#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the paper reproduction on its
# built-in default configuration. Extra arguments go to `tunebench reproduce`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/bootstrap.sh tunebench
BUILD_DIR="${TUNEBENCH_BUILD_DIR:-build}"
OUT=notebooks-data/results/canonical
"$BUILD_DIR/tunebench" simulate --out "$OUT/trace.csv" "$@"
echo "tunebench: the canonical experiment's trace is in $OUT/trace.csv (manifest: $OUT/trace.manifest.json)"
