#!/bin/bash
# One piece of a limn-slurm job (an array task): the plan's line
# $SLURM_ARRAY_TASK_ID of JOBDIR/plan.tsv, rendered to its file. A file
# already there is the checkpoint of an earlier run of this piece (it was
# preempted, requeued or cancelled), and is resumed, not started over.
# Usage (by limn-slurm): sbatch --array=... piece.sbatch JOBDIR
set -euo pipefail
dir=$1
# shellcheck disable=SC1091
source "$dir/job.env"
i=${SLURM_ARRAY_TASK_ID:?not an array task}
line=$(awk -F'\t' -v i="$i" '$1 == i' "$dir/plan.tsv")
[ -n "$line" ] || { echo "piece $i is not in $dir/plan.tsv" >&2; exit 2; }
IFS=$'\t' read -r _ samples crop file <<<"$line"
resume=()
if [ -f "$file" ]; then
    # Done already (requeued after it finished)? Then nothing of its own
    # samples in its own crop is missing.
    a=${samples%..*} b=${samples#*..}
    lacking=$("$RENDER" merge --check --spp "$b" "$file" | awk -v c="$crop" -v a="$a" -v b="$b" '
        $1 == "missing" && $5 == c { split($3, s, "\\.\\."); if (s[1] + 0 < b + 0 && a + 0 < s[2] + 0) n++ }
        END { print n + 0 }')
    if [ "$lacking" -eq 0 ]; then
        echo "piece $i: $file is complete"
        exit 0
    fi
    echo "piece $i: resuming $file"
    resume=(--resume "$file")
fi
cache=()
[ -z "${GEOMETRY_CACHE:-}" ] || cache=(--geometry-cache "$GEOMETRY_CACHE")
echo "piece $i: samples $samples, crop $crop, on $(hostname -s), $(date -u +%FT%TZ)"
# exec: Slurm's SIGTERM (preemption, scancel, the time limit) reaches the
# render, which finishes its pass, writes the checkpoint and exits non-zero.
exec "$RENDER" "$SCENE" -o "$file" --spp "$SPP" --samples "$samples" --crop "$crop" \
    --threads "${SLURM_CPUS_PER_TASK:-$CPUS}" --checkpoint-every "$CHECKPOINT" -q "${resume[@]}" "${cache[@]}"
