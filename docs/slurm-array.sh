#!/usr/bin/env bash
# Run scenarios/paper-table4.toml as a Slurm job array of 8 shards, then merge.
#
#   sbatch --array=0-7 docs/slurm-array.sh          # one shard per array task
#   graspbench merge results/runs/paper-shard-* --out results/runs/paper-merged
#
# `--shard auto` reads SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (Slurm sets both for
# arrays numbered from 0). Trials do not depend on the sharding: the merged folder equals a
# single run's (modulo wall times).
#SBATCH --job-name=graspbench
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=graspbench-%A_%a.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
BIN=${GRASPBENCH:-target/release/graspbench}
"$BIN" run scenarios/paper-table4.toml --grounding oracle --grasps oracle \
  --shard auto --jobs "${SLURM_CPUS_PER_TASK:-2}" \
  --out "results/runs/paper-shard-${SLURM_ARRAY_TASK_ID}"
