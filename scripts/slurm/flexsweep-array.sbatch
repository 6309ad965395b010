#!/bin/bash
#SBATCH --job-name=flexsweep
#SBATCH --array=1-8
#SBATCH --gres=gpu:1
#SBATCH --time=02:00:00
# One shard of a sweep per array task (the array must be 1-N: task K runs shard K/N). Submit from
# the repository root; re-submitting the array resumes unfinished shards. Once all tasks are done:
#   flexsweep merge results/shard-* --out results/all
# Settings, from the environment sbatch passes on (defaults in brackets): FLEXSWEEP_SWEEP
# [sweeps/robust_mc.toml], FLEXSWEEP_RESULTS [results], FLEXSWEEP_BACKEND [gpu],
# FLEXSWEEP_PRECISION [f64], FLEXSWEEP_BIN [flexsweep].
set -euo pipefail
out="${FLEXSWEEP_RESULTS:-results}/shard-${SLURM_ARRAY_TASK_ID}"
resume=()
if [ -f "$out/plan.txt" ]; then resume=(--resume); fi
exec "${FLEXSWEEP_BIN:-flexsweep}" run "${FLEXSWEEP_SWEEP:-sweeps/robust_mc.toml}" --out "$out" \
  --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" --backend "${FLEXSWEEP_BACKEND:-gpu}" \
  --precision "${FLEXSWEEP_PRECISION:-f64}" --quiet ${resume[@]+"${resume[@]}"}
