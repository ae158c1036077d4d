#!/bin/bash
# Merges a sweep's shards into OUT_DIR/sweep.md, sweep.json and figures
# (`heli sweep report`); scripts/slurm/submit runs it after the array.
# It exits 1 when a case fails the criteria or is missing, as the report does.
#
#   sbatch scripts/slurm/merge.sbatch OUT_DIR
#SBATCH --job-name=heli-sweep-merge
set -euo pipefail
if [[ $# -ne 1 ]]; then
    echo "usage: sbatch scripts/slurm/merge.sbatch OUT_DIR" >&2
    exit 2
fi
exec "${HELI:-heli}" sweep report "$1"
