#!/usr/bin/env bash
# The fleet table of a batch once every shard ran (submit.sh: --dependency=afterany:<array>).
#SBATCH --job-name=vical-merge
#SBATCH --output=%x-%j.log
set -euo pipefail
"${VICAL:-vical}" merge "$OUT"
