#!/bin/bash
# The merge of a limn-slurm job: runs after every piece has succeeded, says
# what is missing if anything is, and writes OUT.
# Usage (by limn-slurm): sbatch --dependency=afterok:PIECES merge.sbatch JOBDIR
set -euo pipefail
dir=$1
# shellcheck disable=SC1091
source "$dir/job.env"
files=()
while IFS=$'\t' read -r _ _ _ f; do files+=("$f"); done <"$dir/plan.tsv"
missing=()
for f in "${files[@]}"; do [ -f "$f" ] || missing+=("$f"); done
if [ ${#missing[@]} -gt 0 ]; then
    echo "merge: ${#missing[@]} pieces have no file (${missing[*]}); run limn-slurm rerun $dir" >&2
    exit 2
fi
report=$("$RENDER" merge --check --spp "$SPP" "${files[@]}")
if [ "$report" != "complete" ]; then
    printf 'merge: the pieces are not complete:\n%s\nrun limn-slurm rerun %s\n' "$report" "$dir" >&2
    exit 2
fi
keep=()
[ -z "${KEEP_SUMS:-}" ] || keep=(--keep-sums)
"$RENDER" merge "${keep[@]}" -o "$OUT" "${files[@]}"
