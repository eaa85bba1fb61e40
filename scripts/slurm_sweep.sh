#!/usr/bin/env bash
# A Slurm job array that spreads one sweep over many nodes with no coordinator: task K of N runs
# the runs whose index ≡ K (mod N) (tunebench reads SLURM_ARRAY_TASK_ID / _COUNT / _MIN / _STEP,
# so --array=0-15, --array=1-16 and --array=0-30:2 all work), skipping runs already complete and
# re-running damaged ones, so resubmitting resumes. Merge afterwards with
#   build/tunebench merge notebooks-data/results/sweeps/step_size
#
#   sbatch --array=0-15 scripts/slurm_sweep.sh experiments/study-files/step_size.toml [OUT_DIR]
#
# Resubmitting one task of a finished or cancelled array (say task 3 of --array=0-15): a lone
# task would see an array of 1, so give its shard explicitly; arguments after OUT_DIR go to
# `tunebench sweep`:
#   sbatch --array=3 scripts/slurm_sweep.sh STUDY.toml OUT_DIR --shard 3/16
#
# The program is build/tunebench under the submit folder, or $TUNEBENCH (sbatch exports the
# submitting environment by default).
#
#SBATCH --job-name=tunebench-sweep
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
STUDY="${1:?usage: sbatch --array=0-(N-1) scripts/slurm_sweep.sh STUDY.toml [OUT_DIR [tunebench sweep flags]]}"
OUT="${2:-notebooks-data/results/sweeps/$(basename "$STUDY" .toml)}"
shift $(($# < 2 ? $# : 2))
cd "${SLURM_SUBMIT_DIR:-$(dirname "${BASH_SOURCE[0]}")/..}"
BIN="${TUNEBENCH:-build/tunebench}"
exec "$BIN" sweep "$STUDY" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}" "$@"
