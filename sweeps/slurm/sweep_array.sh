#!/bin/bash
# A sweep split over a SLURM array: one shard per task, then one merge.
#
#   sbatch --array=1-16 sweeps/slurm/sweep_array.sh sweeps/kinematic_uncertainty.toml
#   # when every task has finished (or: sbatch --dependency=afterok:JOBID ...):
#   parallel-npd merge --out out/sweeps/kinematic_uncertainty out/shards/kinematic_uncertainty/*
#
# From Python, parallel_npd.dask.sweep_on_dask runs the same shards as Dask tasks (docs/python.md).
#
# Every sample's random stream depends on (seed, sample id) only, so the merged samples.csv and
# summary.json equal those of one run on one machine. A task that is killed (time limit,
# preemption) keeps its finished samples; `--requeue` reruns it and `--resume` finishes it.
#SBATCH --job-name=parallel-npd-sweep
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=out/shards/%x_%A_%a.log
set -euo pipefail

sweep=${1:?usage: sbatch --array=1-N sweep_array.sh SWEEP.toml}
name=$(basename "$sweep" .toml)
count=${SLURM_ARRAY_TASK_COUNT:?run as an array job}
index=${SLURM_ARRAY_TASK_ID:?run as an array job}
out=out/shards/$name/$index

# --resume only when this task ran before (a requeue); a fresh directory starts clean.
resume=()
[ -f "$out/sweep.json" ] && resume=(--resume)
exec parallel-npd sweep "$sweep" --shard "$index/$count" --threads "${SLURM_CPUS_PER_TASK:-0}" \
    --out "$out" "${resume[@]}"
