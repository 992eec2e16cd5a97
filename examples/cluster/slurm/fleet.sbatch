#!/usr/bin/env bash
# One shard of a vical batch: task $SLURM_ARRAY_TASK_ID of the array submit.sh made.
# Environment: MANIFEST, OUT, SHARDS (submit.sh passes them with --export); VICAL (default: vical).
#SBATCH --job-name=vical-fleet
#SBATCH --cpus-per-task=2
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
"${VICAL:-vical}" batch --manifest "$MANIFEST" --out "$OUT" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet ||
  [ $? -eq 4 ]  # 4: the shard ran, some datasets failed (each recorded): not a failed task
