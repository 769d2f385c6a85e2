#!/bin/bash
# The Slurm path, end to end, on a private single-node cluster:
#   scripts/slurm/limn-slurm submit   4 sample pieces × 2 crops of a scene
#   scontrol requeue                  one piece mid-render (it resumes itself)
#   scancel                           another piece mid-render
#   limn-slurm rerun                  re-runs only that piece, from its checkpoint
#   the merge job                     writes the image
# and the image must equal a single-machine render of the same scene bit for
# bit. Installs slurm-wlm and munge with apt-get when they are missing;
# needs root. Where either is unavailable it says so loudly and exits 0.
#
#   bash tests/slurm/run.sh [RENDER_BINARY]     (default target/release/render)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
render=${1:-$root/target/release/render}
farm=$root/scripts/slurm/limn-slurm

skip() {
    printf '\n*** SLURM TEST SKIPPED: %s ***\n\n' "$*" >&2
    exit 0
}
fail() {
    echo "SLURM TEST FAILED: $*" >&2
    exit 1
}

[ -x "$render" ] || fail "no render binary at $render (cargo build --release)"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    [ "$(id -u)" -eq 0 ] || skip "Slurm is not installed and installing it needs root"
    command -v apt-get >/dev/null || skip "Slurm is not installed and there is no apt-get"
    echo "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y --no-install-recommends slurm-wlm munge >/tmp/limn-slurm-apt.log 2>&1 ||
        { apt-get update >>/tmp/limn-slurm-apt.log 2>&1 &&
            apt-get install -y --no-install-recommends slurm-wlm munge >>/tmp/limn-slurm-apt.log 2>&1; } ||
        skip "apt-get could not install slurm-wlm and munge (log: /tmp/limn-slurm-apt.log)"
fi
[ "$(id -u)" -eq 0 ] || skip "a private Slurm cluster here needs root (slurmd runs jobs as their user)"

tmp=$(mktemp -d /tmp/limn-slurm-test.XXXXXX)
# shellcheck source=tests/slurm/cluster.sh
source "$root/tests/slurm/cluster.sh"
cleanup() {
    local rc=$?
    if [ -n "${SLURM_CONF:-}" ]; then
        scancel --user=root 2>/dev/null || true
    fi
    cluster_stop
    if [ $rc -ne 0 ] || [ -n "${LIMN_SLURM_KEEP:-}" ]; then
        echo "--- logs in $tmp (kept) ---" >&2
        tail -n 5 "$tmp"/job/logs/*.log "$tmp"/cluster/log/*.log >&2 2>/dev/null || true
    else
        rm -rf "$tmp"
    fi
}
trap cleanup EXIT
cluster_start "$tmp/cluster" || fail "the cluster did not start"
echo "cluster up: $(sinfo -h -N -o '%N %c CPUs %T')"

scene=$root/scenes/cornell-box.toml
# Each piece must still be rendering 2 s after it starts (it is requeued
# or cancelled then): at 384 spp a piece took about 3 s on a quiet 2-core
# machine and could finish its last pass before the requeue took hold.
spp=1536
job=$tmp/job
out=$tmp/out/cornell.exr
mkdir -p "$tmp/out"
"$farm" submit "$scene" "$out" --pieces 4 --crops 2x1 --spp "$spp" --checkpoint 0.05 \
    --dir "$job" --render "$render" | tee "$tmp/submit.txt"
# shellcheck disable=SC1091
source "$job/jobs"
[ "$(wc -l <"$job/plan.tsv")" -eq 8 ] || fail "the plan does not hold 8 pieces"

state_of() { squeue -h -j "${PIECE_JOB}_$1" -o %T 2>/dev/null | head -n 1; }
wait_running() {
    local i=$1
    for _ in $(seq 1 600); do
        [ "$(state_of "$i")" = RUNNING ] && return 0
        sleep 0.1
    done
    fail "piece $i never ran"
}
wait_gone() {
    local id=$1
    for _ in $(seq 1 3000); do
        [ -z "$(squeue -h -j "$id" 2>/dev/null)" ] && return 0
        sleep 0.2
    done
    fail "job $id did not end"
}

# Piece 1 is requeued mid-render (as a preemption would): Slurm stops it
# with SIGTERM and starts it again, and it resumes its checkpoint.
wait_running 1
sleep 2
scontrol requeue "${PIECE_JOB}_1"
echo "requeued piece 1 mid-render"
# Slurm holds a requeued job back for a while (reason BeginTime); a test
# need not wait for that.
for _ in $(seq 1 100); do
    [ "$(state_of 1)" = PENDING ] && break
    sleep 0.1
done
scontrol update JobId="${PIECE_JOB}_1" StartTime=now || true
# Piece 5 is cancelled mid-render: it fails, and the merge never runs.
wait_running 5
sleep 2
scancel "${PIECE_JOB}_5"
echo "cancelled piece 5 mid-render"

# Wait for the array to end (the merge then waits for ever).
for _ in $(seq 1 3000); do
    [ -z "$(squeue -h -j "$PIECE_JOB" -t PD,R,CG,S,RQ 2>/dev/null)" ] && break
    sleep 0.2
done
[ -z "$(squeue -h -j "$PIECE_JOB" -t PD,R,CG,S,RQ 2>/dev/null)" ] || fail "the array did not end"
[ ! -e "$out" ] || fail "the merge ran although piece 5 was cancelled"
grep -q "resuming" "$job/logs/piece-1.log" || fail "requeued piece 1 did not resume its checkpoint"
[ -f "$job/pieces/piece-5.exr" ] || fail "cancelled piece 5 left no checkpoint"

before=$(for i in 0 1 2 3 4 6 7; do stat -c '%Y.%N' "$job/pieces/piece-$i.exr"; done)
"$farm" rerun "$job" | tee "$tmp/rerun.txt"
grep -q "^re-running pieces 5 " "$tmp/rerun.txt" || fail "rerun did not re-run exactly piece 5"
# shellcheck disable=SC1091
source "$job/jobs"
wait_gone "$PIECE_JOB"
wait_gone "$MERGE_JOB"
[ -f "$out" ] || { cat "$job/logs/merge.log" >&2; fail "no merged image"; }
grep -c "resuming" "$job/logs/piece-5.log" | grep -q 1 || fail "piece 5 did not resume its checkpoint"
after=$(for i in 0 1 2 3 4 6 7; do stat -c '%Y.%N' "$job/pieces/piece-$i.exr"; done)
[ "$before" = "$after" ] || fail "rerun touched pieces that were complete"

# The same render on one machine, in one run.
"$render" "$scene" -o "$tmp/single.exr" --spp "$spp" -q
cmp=$("$render" compare "$out" "$tmp/single.exr" --json)
echo "merged against single-machine: $cmp"
# The geometry was built once, at submit, and every piece read it.
[ "$(find "$job/cache" -name '*.limn-geometry' | wc -l)" -eq 1 ] || fail "the job's geometry cache is not one file"
if grep -l "geometry cache" "$job"/logs/piece-*.log; then fail "a piece did not read the geometry cache"; fi
# An MSE of exactly 0 is a sum of squared differences of 0: every pixel.
case $cmp in
    *'"mse": 0e0'*) ;;
    *) fail "the merged image differs from the single-machine render" ;;
esac
echo "SLURM TEST PASSED: 8 pieces through Slurm from one geometry cache, one requeued and one cancelled and re-run, merge equals the single-machine render bit for bit"
