#!/usr/bin/env bash
# Submits a vical batch to Slurm: a job array of SHARDS tasks and the merge after it.
# usage: submit.sh MANIFEST OUT SHARDS     (VICAL: the vical binary, default `vical` on PATH)
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 MANIFEST OUT SHARDS" >&2; exit 2; }
manifest=$(realpath "$1") out=$(realpath -m "$2") shards=$3
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out"
env=ALL,MANIFEST=$manifest,OUT=$out,SHARDS=$shards,VICAL=${VICAL:-vical}
array=$(sbatch --parsable --array=0-$((shards - 1)) --chdir="$out" --export="$env" "$here/fleet.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$array" --chdir="$out" --export="$env" "$here/merge.sbatch")
echo "array job $array ($shards shards), merge job $merge; the fleet table: $out/fleet.json"
