#!/usr/bin/env bash
# A Slurm job array that spreads one sweep over many nodes with no coordinator: task K of N runs
# the runs whose index ≡ K (mod N) (tunebench reads SLURM_ARRAY_TASK_ID / _COUNT), skipping
# runs already complete, so resubmitting resumes. Merge afterwards with
#   build/tunebench merge notebooks-data/results/sweeps/step_size
#
#   sbatch --array=0-15 scripts/slurm_sweep.sh experiments/study-files/step_size.toml
#
#SBATCH --job-name=tunebench-sweep
#SBATCH --cpus-per-task=8
#SBATCH --time=01:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
STUDY="${1:?usage: sbatch --array=0-(N-1) scripts/slurm_sweep.sh STUDY.toml [OUT_DIR]}"
OUT="${2:-notebooks-data/results/sweeps/$(basename "$STUDY" .toml)}"
cd "${SLURM_SUBMIT_DIR:-$(dirname "${BASH_SOURCE[0]}")/..}"
exec build/tunebench sweep "$STUDY" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-0}"
