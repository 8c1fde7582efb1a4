#!/bin/bash
# One shard of a zedi survey per task of a Slurm job array (docs/cluster.md).
#
#   sbatch --array=1-N tools/cluster/survey.sbatch CATALOG OUTROOT MOSAIC...
#
# Task I of the array measures the I-th of N disjoint parts of the catalog (`--shard I/N`) into
# OUTROOT/shard-I; a merge job run after the array (afterany) combines them:
#
#   zedi survey-merge OUTROOT/shard-* --out OUTROOT/all
#
# The array must be numbered 1..N (not 0..N-1). ZEDI names the binary [default: zedi on PATH].
#SBATCH --job-name=zedi-survey
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --output=zedi-survey-%A_%a.log
set -uo pipefail
[[ $# -ge 3 ]] || { echo "usage: sbatch --array=1-N $0 CATALOG OUTROOT MOSAIC..." >&2; exit 2; }
catalog=$1
outroot=$2
shift 2
i=${SLURM_ARRAY_TASK_ID:?not in a job array}
n=${SLURM_ARRAY_TASK_COUNT:?not in a job array}
exec "${ZEDI:-zedi}" --threads "${SLURM_CPUS_PER_TASK:-1}" survey "$catalog" "$@" \
    --out "$outroot/shard-$i" --shard "$i/$n" --log-format json
