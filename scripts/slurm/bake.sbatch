#!/usr/bin/env bash
# One step of a sharded clearroute bake on Slurm (README "Sharded bakes"); scripts/slurm/submit-bake
# submits it twice: as an array job of the shards, and as the merge that depends on them.
#
#   sbatch --array=0-(N-1) bake.sbatch tiles PLAN.json   # task I bakes shard I into DIR.shards/I
#   sbatch --dependency=afterok:JOB bake.sbatch merge PLAN.json
#
# CLEARROUTE_BAKE names the clearroute-bake to run (default: the one on PATH); every node must see
# the plan, the inputs and the bake directory's parent at the same paths (a shared file system).
#SBATCH --job-name=clearroute-bake
#SBATCH --cpus-per-task=1
set -euo pipefail
bake="${CLEARROUTE_BAKE:-clearroute-bake}"
step="${1:?usage: bake.sbatch tiles|merge PLAN.json}"
plan="${2:?usage: bake.sbatch tiles|merge PLAN.json}"
threads="${SLURM_CPUS_PER_TASK:-1}"
case "$step" in
  tiles) exec "$bake" tiles --plan "$plan" --shard "${SLURM_ARRAY_TASK_ID:?tiles runs as an array job (sbatch --array)}" \
              --threads "$threads" --no-progress ;;
  merge) exec "$bake" merge --plan "$plan" --threads "$threads" --no-progress ;;
  *) echo "bake.sbatch: unknown step '$step' (tiles or merge)" >&2; exit 2 ;;
esac
