#!/bin/bash
# One shard of a heli sweep, as a task of a Slurm job array: task I of N
# flies the cases i with i % N == I (see `heli sweep run --help`).
#
#   sbatch --array=0-3 scripts/slurm/sweep.sbatch SWEEP_FILE OUT_DIR [heli sweep run options]
#
# scripts/slurm/submit submits this array and the merge job together. The
# array's task ids must be 0..N-1: SLURM_ARRAY_TASK_COUNT is N. The shard
# uses the task's CPUs (--cpus-per-task, default 1) for its cases; a task
# re-run (requeued, or submitted again) flies only the cases still missing
# from OUT_DIR. HELI names the heli binary (default: heli on PATH).
#SBATCH --job-name=heli-sweep
set -euo pipefail
if [[ $# -lt 2 ]]; then
    echo "usage: sbatch --array=0-N scripts/slurm/sweep.sbatch SWEEP_FILE OUT_DIR [options]" >&2
    exit 2
fi
if [[ -z "${SLURM_ARRAY_TASK_ID:-}" || -z "${SLURM_ARRAY_TASK_COUNT:-}" ]]; then
    echo "sweep.sbatch: not a job array task (submit with sbatch --array=0-N)" >&2
    exit 2
fi
sweep=$1
out=$2
shift 2
exec "${HELI:-heli}" sweep run "$sweep" --out "$out" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" "$@"
